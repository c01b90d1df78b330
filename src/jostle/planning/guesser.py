"""The engine of the guessing strategies: one knowledge graph, many tables (thesis §3.9, §3.11).

:class:`Guesser` explores the knowledge graph once (from every singleton with a guaranteed plan,
or the sets of a :class:`GuessCover`, and from K0 for the multi-guess table), labels it, and builds
the finite-memory strategy of one table per :meth:`Guesser.build` call: guess-and-commit over the
cover, or the augmented multi-guess table under a rule with flipped decision points.  The planners
on top are :func:`jostle.planning.guessing.plan_guessing` and
:func:`jostle.planning.select.plan_cover_guessing`; the construction is described there and in
thesis-notes.md §3.9 (details ours).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_choice
from jostle.errors import ParameterError
from jostle.model.task import Task
from jostle.planning.andor import (
    UNLABELLED,
    intern_batch,
    labels_as_float,
    lookup,
    worst_case_labels,
)
from jostle.planning.guaranteed import KnowledgeGraph, explore_knowledge
from jostle.planning.plan import CoverGuessRow, GuessingInfo, GuessRow
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner, KnowledgeSpace, keys_of

__all__ = ["GuessCover", "GuessTable", "Guesser"]


@dataclass(frozen=True, eq=False)
class GuessCover:
    """A weighted family of guaranteed prior knowledge states used as guesses (ours).

    Attributes
    ----------
    name : str
        Which cover (``"singletons"``, ``"uniform-maximal"``, ``"lp-maximal"``, ``"lp-budget"``).
    bits : ndarray of uint64, shape (n_sets, n_words)
        The sets ``S_i`` (non-goal states).
    weights : ndarray of float64, shape (n_sets,)
        Positive guess weights ``q_i`` (need not sum to one: they are renormalised over the sets
        meeting the true knowledge state).
    labels : ndarray of int64, shape (n_sets,)
        ``ℓ(S_i)``, finite.
    graph : KnowledgeGraph
        An explored graph holding every non-empty subset of every ``S_i`` as a prior (so every
        ``S_i ∩ T`` the strategy may guess is labelled).
    """

    name: str
    bits: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)
    labels: np.ndarray = field(repr=False)
    graph: KnowledgeGraph = field(repr=False)

    def __post_init__(self) -> None:
        c = len(self.bits)
        if c < 1 or len(self.weights) != c or len(self.labels) != c:
            raise ParameterError(
                f"GuessCover {self.name!r}: {c} sets, {len(self.weights)} weights, "
                f"{len(self.labels)} labels; expected equal positive lengths")
        if not (np.asarray(self.weights) > 0).all():
            raise ParameterError(f"GuessCover {self.name!r}: weights must be positive")


@dataclass(frozen=True, eq=False)
class GuessTable:
    """One table built by :meth:`Guesser.build`: the strategy and its §3.9 ingredients.

    Attributes
    ----------
    strategy : FiniteMemoryStrategy
        Modes are (true knowledge state T, pending guess) pairs.
    info : GuessingInfo
    table : tuple of GuessRow or CoverGuessRow
        The guesses, readable.
    flippable : ndarray of uint64, shape (n_points, n_words)
        Multi-guess: the decision points met where both entries exist, in the order met.
    """

    strategy: FiniteMemoryStrategy
    info: GuessingInfo
    table: tuple[GuessRow, ...] | tuple[CoverGuessRow, ...]
    flippable: np.ndarray = field(repr=False)


@dataclass(eq=False)
class _Layer:
    """The rows (mode, reading) of one layer of modes, after the reading (one per row)."""

    bi: np.ndarray  # mode of the layer (index into the frontier)
    r: np.ndarray  # reading
    Tp: np.ndarray  # true posterior knowledge state T⁺
    qpost: np.ndarray  # posterior of the plan followed (-1: none)
    valid: np.ndarray  # the plan followed continues (no new guess)


@dataclass(eq=False)
class _Options:
    """Every (row, posterior plan, weight) option of a layer: continuations, then guesses."""

    ob: np.ndarray  # row of the layer
    opost: np.ndarray  # posterior whose plan is followed (-1: none)
    ow: np.ndarray  # probability
    gi: np.ndarray  # rows where a guess is made
    n_cont: int  # options before the guesses
    g_b: np.ndarray  # per guess: its row among gi
    g_q: np.ndarray  # per guess: the set's weight
    g_bits: np.ndarray  # per guess: the guessed knowledge state


class _Walk:
    """The modes (T, guess) met so far, breadth first, and the strategy's entries (mutable)."""

    def __init__(self, ks: KnowledgeSpace) -> None:
        self.t_in = KeyInterner()
        self.mode_in = KeyInterner()
        self.T_all = ks.start_bits[None, :].copy()
        self.t_in.intern(keys_of(self.T_all))
        self.mode_in.intern(np.array([0], dtype=np.int64))  # mode 0: (T0, no guess)
        # the frontier: mode id, its true knowledge state and pending guess (prior id, -1: none)
        self.fm_T = np.array([0], dtype=np.int64)
        self.fm_Q = np.array([-1], dtype=np.int64)
        self.fm_id = np.array([0], dtype=np.int64)
        self.mode_T = [self.fm_T]
        self.mode_Q = [self.fm_Q]
        self.ent: tuple[list[np.ndarray], ...] = ([], [], [], [], [])  # mode, reading, act, next, w
        self.M = 0
        self.k = 0
        self.tau = 0.0  # largest 1 / c(T) over the guesses made (c: least chance of a right guess)
        self.n_fallback = 0
        self.L_g = 0  # largest label of a guaranteed entry taken at a decision point (multi only)
        self.dec_bits: list[np.ndarray] = []
        self.dec_keys: list[np.ndarray] = []
        self.dec_info: list[np.ndarray] = []
        self.flip_bits: list[np.ndarray] = []


class Guesser:
    """Guess-and-commit over a cover, and the multi-guess tables (one knowledge graph, many tables).

    The knowledge graph and its labels are computed once; :meth:`build` then makes the strategy
    of one table (plain guessing, or a multi-guess rule with flipped decision points), so the
    improvement stage of :func:`~jostle.planning.guessing.plan_guessing` and the covers of
    :func:`jostle.planning.select.plan_cover_guessing` reuse them across their evaluations.

    Parameters
    ----------
    task : Task
    max_states : int, optional
        Limit on explored knowledge states and on modes.
    multi : bool
        Explore from K0 too (the multi-guess table needs T's own guaranteed plan).
    cover : GuessCover, optional
        Guess from this cover instead of the singletons ``{x}`` with a guaranteed plan.
    """

    def __init__(self, task: Task, max_states: int | None, *, multi: bool,
                 cover: GuessCover | None = None) -> None:
        if cover is not None and multi:
            raise ParameterError("the multi-guess table guesses from singleton covers; expected "
                                 "cover=None with multi=True")
        self.task, self.max_states, self.multi = task, max_states, multi
        self.single = cover is None
        if cover is None:
            ks = KnowledgeSpace(task)
            self.ks, self.g = ks, self._singleton_graph(ks)
        else:
            self.ks, self.g = cover.graph.space, cover.graph
        _, self.po, self.pa = worst_case_labels(self.g, self.g.post_goal)
        post_keys = keys_of(self.g.posts)
        self.post_sort = np.argsort(post_keys)
        self.post_keys_s = post_keys[self.post_sort]
        if cover is None:
            self._singleton_cover()
        else:
            self._given_cover(cover)
        prior_keys = keys_of(self.g.priors)
        prior_sort = np.argsort(prior_keys)
        self.set_prior = lookup(prior_keys[prior_sort], keys_of(self.set_bits), prior_sort)

    # -- the graph and the cover -----------------------------------------------------------------
    def _singleton_eye(self, ks: KnowledgeSpace) -> tuple[np.ndarray, np.ndarray]:
        """The candidate states (non-goal) and their singletons as a boolean matrix."""
        cand_states = np.flatnonzero(~np.asarray(self.task.goal, bool))
        eye = np.zeros((len(cand_states), ks.n_states), dtype=bool)
        eye[np.arange(len(cand_states)), cand_states] = True
        return cand_states, eye

    def _singleton_graph(self, ks: KnowledgeSpace) -> KnowledgeGraph:
        """The knowledge graph explored from every singleton (and from K0 with ``multi``)."""
        _, eye = self._singleton_eye(ks)
        starts = ks.pack(eye)
        if self.multi:
            k0 = ks.start_bits[None, :]
            if not (keys_of(starts) == keys_of(k0)[0]).any():
                starts = np.concatenate([starts, k0])
        return explore_knowledge(self.task, space=ks, starts=starts, max_states=self.max_states)

    def _singleton_cover(self) -> None:
        """The §3.9 cover: the singletons ``{x}`` with a guaranteed plan, uniform weights."""
        ks, po = self.ks, self.po
        n = ks.n_states
        cand_states, eye = self._singleton_eye(ks)
        single_post = lookup(self.post_keys_s, keys_of(ks.pack(eye)), self.post_sort)
        single_label = po[single_post]  # ℓ⁺({x}) for each candidate state
        fin = single_label != UNLABELLED
        x_ok = np.zeros(n, dtype=bool)
        x_ok[cand_states[fin]] = True
        self.x_post = np.full(n, -1, dtype=np.int64)
        self.x_post[cand_states] = single_post
        self.x_label = np.zeros(n, dtype=np.int64)  # ℓ⁺({x}) where finite, 0 elsewhere
        self.x_label[x_ok] = po[self.x_post[x_ok]]
        self.x_ok = x_ok
        self.cover_name = "singletons"
        self.set_bits = ks.pack(eye[fin])
        self.set_w = np.ones(int(fin.sum()))  # uniform, renormalised to 1/M(T) exactly
        self.set_lab = single_label[fin]
        self.set_states = cand_states[fin]
        self.set_maskT = np.zeros((0, 0))

    def _given_cover(self, cover: GuessCover) -> None:
        ks = self.ks
        self.cover_name = cover.name
        self.set_bits = np.ascontiguousarray(cover.bits, dtype=ks.goal_bits.dtype)
        self.set_w = np.asarray(cover.weights, dtype=np.float64)
        self.set_lab = np.asarray(cover.labels, dtype=np.int64)
        self.set_states = np.zeros(0, dtype=np.int64)
        self.set_maskT = ks.unpack(self.set_bits).T.astype(np.float64)

    def _post_of(self, bits: np.ndarray) -> np.ndarray:
        """The explored posterior equal to each knowledge state (-1 where none)."""
        return lookup(self.post_keys_s, keys_of(bits), self.post_sort)

    # -- one table -------------------------------------------------------------------------------
    def build(self, *, rule: str | None = None, threshold: float | None = None,
              flips: frozenset[bytes] = frozenset()) -> GuessTable:
        """The strategy of one table.

        ``rule=None``: plain guessing (no guaranteed entry).  With the multi-guess graph, ``rule``
        is the entry at a decision point: ``"bounds"`` (the guarantee when ℓ⁺(T) <= M(T) k(T)),
        ``"threshold"`` (when ℓ⁺(T) <= ``threshold`` where a guess exists; ``inf`` gives the
        all-guarantee table), ``"guess"`` (never, unless no guess exists; pending guesses are then
        never abandoned, so this is plain guessing).  ``flips``: decision points (``tobytes()``
        of the knowledge state) whose entry is the other one.

        The modes (T, pending guess) are explored breadth first from (K0, none); each layer is
        sensed (:meth:`_sense`), given the augmented table's entries (:meth:`_augment`, multi
        only), its options listed (:meth:`_options`: continuations and guesses) and acted on
        (:meth:`_act`); the strategy and its figures are then put together (:meth:`_finish`).
        """
        if rule is not None:
            check_choice("rule", rule, ("bounds", "threshold", "guess"))
            if not self.multi:
                raise ParameterError("a multi-guess rule needs the graph explored from K0; "
                                     "expected a Guesser built with multi=True")
        flip_keys = self._flip_keys(flips)
        w = _Walk(self.ks)
        while len(w.fm_id):
            layer = self._sense(w)
            if rule is not None:
                self._augment(w, layer, rule, threshold, flip_keys)
            opts = self._options(w, layer)
            self._act(w, layer, opts)
        return self._finish(w, multi=rule is not None)

    def _flip_keys(self, flips: frozenset[bytes]) -> np.ndarray:
        ks = self.ks
        if not flips:
            return np.zeros(0, dtype=keys_of(ks.start_bits[None, :]).dtype)
        fb = np.frombuffer(b"".join(sorted(flips)), dtype=ks.goal_bits.dtype)
        return np.sort(keys_of(fb.reshape(len(flips), ks.n_words)))

    def _sense(self, w: _Walk) -> _Layer:
        """The frontier's readings: T⁺ = T ∩ Ξ⁻¹(σ) off the goal, and the pending plan's posterior."""
        ks, g, pa = self.ks, self.g, self.pa
        Tb = w.T_all[w.fm_T]
        bi, r = np.nonzero(ks.possible_readings(Tb))
        Tp = Tb[bi] & ks.reading_bits[r]
        live = ~ks.in_goal(Tp)
        bi, r, Tp = bi[live], r[live], Tp[live]
        qpost = g.sense_target(w.fm_Q[bi], r)
        valid = qpost >= 0
        valid[valid] = (~g.post_goal[qpost[valid]]) & (pa[qpost[valid]] >= 0)
        return _Layer(bi, r, Tp, qpost, valid)

    def _augment(self, w: _Walk, layer: _Layer, rule: str, threshold: float | None,
                 flip_keys: np.ndarray) -> None:
        """The augmented table (§3.11, ours) on one layer: guarantee or guess.

        T⁺ is an explored posterior (the exploration from K0 takes every action); its entry at a
        decision point is the guaranteed action or a guess (by ``rule``, then the flips).  A
        pending guess is abandoned for the certain plan only when ℓ⁺(T⁺) <= the guessed plan's
        remaining label (not under rule "guess"), so a trial still lasts at most k steps (see the
        bound in :func:`~jostle.planning.guessing.plan_guessing`).
        """
        ks, po, pa = self.ks, self.po, self.pa
        Tp, qpost, valid = layer.Tp, layer.qpost, layer.valid
        tp = self._post_of(Tp)
        known = tp >= 0
        known[known] = pa[tp[known]] >= 0
        tp = np.maximum(tp, 0)
        lab_t = np.where(known, po[tp], UNLABELLED)
        allm = ks.unpack(Tp) & self.x_ok[None, :]
        m_t = allm.sum(axis=1)
        k_t = np.where(allm, self.x_label[None, :], 0).max(axis=1, initial=0)
        b_guess = np.where(m_t > 0, m_t * k_t, UNLABELLED).astype(np.float64)
        b_guess[b_guess >= UNLABELLED] = np.inf
        rem = np.where(valid, po[np.maximum(qpost, 0)], UNLABELLED)
        if rule == "threshold":  # one global threshold where a guess is possible
            b_guess = np.where(m_t > 0, float(threshold if threshold is not None else np.inf),
                               np.inf)
        dec = ~valid
        if rule == "guess":
            dec_sure = m_t == 0
            abandon = np.zeros(len(Tp), dtype=bool)
        else:
            dec_sure = np.where(known, lab_t, np.inf) <= b_guess
            abandon = lab_t <= rem
        can_flip = known & dec & (m_t > 0)
        if len(flip_keys) and can_flip.any():
            hit = np.zeros(len(Tp), dtype=bool)
            hit[can_flip] = lookup(flip_keys, keys_of(Tp[can_flip]), np.arange(len(flip_keys))) >= 0
            dec_sure = dec_sure ^ hit
        sure = known & np.where(valid, abandon, dec_sure)
        layer.qpost = np.where(sure, tp, qpost)
        decide_sure = sure & ~valid
        if can_flip.any():
            w.flip_bits.append(Tp[can_flip])
        if len(w.dec_keys) < 1000:  # the readable augmented table (decision points)
            w.dec_bits.append(Tp[dec])
            w.dec_keys.append(keys_of(Tp[dec]))
            lab_f = labels_as_float(lab_t)
            w.dec_info.append(np.stack([decide_sure[dec].astype(np.float64), lab_f[dec],
                                        b_guess[dec]], axis=1))
        layer.valid = valid | sure
        if decide_sure.any():
            w.L_g = max(w.L_g, int(lab_t[decide_sure].max()))

    def _options(self, w: _Walk, layer: _Layer) -> _Options:
        """One option per continuing row; at the others, the cover's sets S meeting T⁺, each
        guessing the knowledge state S ∩ T⁺ with its renormalised weight."""
        ks = self.ks
        valid = layer.valid
        opt_b = [np.flatnonzero(valid)]
        opt_post = [layer.qpost[valid]]
        opt_w = [np.ones(int(valid.sum()))]
        gi = np.flatnonzero(~valid)
        n_cont = len(opt_b[0])
        g_b = np.zeros(0, dtype=np.int64)
        g_q = np.zeros(0)
        g_bits = np.zeros((0, ks.n_words), dtype=layer.Tp.dtype)
        if len(gi):
            Tg = layer.Tp[gi]
            gb, gs = self._meeting_sets(w, layer, gi)
            g_bits = self.set_bits[gs] & Tg[gb]
            ipost = self._guessed_posts(w, layer, gi, gb, gs, g_bits)
            tot = np.bincount(gb, weights=self.set_w[gs], minlength=len(gi))
            opt_b.append(gi[gb])
            opt_post.append(ipost)
            opt_w.append(self.set_w[gs] / tot[gb])
            got = ipost >= 0
            if got.any():
                w.k = max(w.k, int(self.po[ipost[got]].max()))
            g_b, g_q = gb, self.set_w[gs]
        return _Options(np.concatenate(opt_b), np.concatenate(opt_post), np.concatenate(opt_w),
                        gi, n_cont, g_b, g_q, g_bits)

    def _meeting_sets(self, w: _Walk, layer: _Layer, gi: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """(row among ``gi``, set) pairs of the sets meeting T⁺ at the guessing rows; M updated."""
        ks = self.ks
        Tm = ks.unpack(layer.Tp[gi])
        if self.single:  # singleton {x} meets T⁺ iff x ∈ T⁺
            inter = Tm[:, self.set_states]
        else:
            inter = (Tm.astype(np.float64) @ self.set_maskT) > 0
        cnt = inter.sum(axis=1)
        if (cnt == 0).any():
            j = int(gi[np.flatnonzero(cnt == 0)[0]])
            what = ("no state of the knowledge state" if self.single else
                    f"no set of the {self.cover_name!r} cover meets the knowledge state")
            raise ParameterError(
                f"task {self.task.name!r}: {what} "
                f"{{{','.join(ks.names(layer.Tp[j:j + 1])[0])}}}"
                + (" has a guaranteed plan" if self.single else "")
                + ", so no guess can succeed (the task is not non-deterministically "
                "connected there, thesis §3.2.7)")
        w.M = max(w.M, int(cnt.max()))
        gb, gs = np.nonzero(inter)
        return gb, gs

    def _guessed_posts(self, w: _Walk, layer: _Layer, gi: np.ndarray, gb: np.ndarray,
                       gs: np.ndarray, g_bits: np.ndarray) -> np.ndarray:
        """The explored posterior of each guess S ∩ T⁺ (``g_bits`` updated where it falls back)."""
        g = self.g
        ipost = self._post_of(g_bits)
        ok = ipost >= 0
        ok[ok] = self.po[ipost[ok]] <= self.set_lab[gs[ok]]
        if not ok.all():
            # a subset of a guaranteed set has a plan no longer than the set's (applicability
            # and projections are monotone), so this is a safety net: guess S's own posterior
            # S ∩ Ξ⁻¹(σ) ⊇ S ∩ T⁺ instead (ours)
            bad = ~ok
            fpost = g.sense_target(self.set_prior[gs[bad]], layer.r[gi[gb[bad]]])
            ipost[bad] = fpost
            g_bits[bad] = np.where((fpost >= 0)[:, None], g.posts[np.maximum(fpost, 0)],
                                   g_bits[bad])
            w.n_fallback += int(bad.sum())
        return ipost

    def _act(self, w: _Walk, layer: _Layer, o: _Options) -> None:
        """Each option's action (its plan's at its posterior) and next guess, kept where the action
        applies at every state of T⁺; then the next true knowledge states and modes."""
        ks, g, pa = self.ks, self.g, self.pa
        na = ks.n_actions
        Tp = layer.Tp
        have = o.opost >= 0
        opost_c = np.maximum(o.opost, 0)
        oa = np.where(have, pa[opost_c], 0)
        have &= oa >= 0
        oa = np.maximum(oa, 0)
        nextQ = g.act_target(opost_c, oa)
        # the guessed action must apply at every state of the true knowledge state
        app = have.copy()
        for a in range(na):
            sel = app & (oa == a)
            if sel.any():
                app[sel] = ks.applicable(Tp[o.ob[sel]], a)
        if len(o.gi):
            w.tau = max(w.tau, self._guess_chance(Tp[o.gi], o, app[o.n_cont:]))
        ob, ow = o.ob, o.ow
        if not app.all():
            # drop inapplicable options; renormalise per (mode, reading)
            ob, ow, oa, nextQ = ob[app], ow[app], oa[app], nextQ[app]
            tot = np.bincount(ob, weights=ow, minlength=len(layer.bi))
            if (tot[np.unique(np.concatenate([o.gi, np.flatnonzero(layer.valid)]))] <= 0).any():
                raise ParameterError(
                    f"task {self.task.name!r}: at some knowledge state no guessed plan's action "
                    "applies at every state the robot may be in")
            ow = ow / tot[ob]
        Tn = np.empty((len(ob), ks.n_words), dtype=Tp.dtype)
        for a in range(na):
            sel = oa == a
            if sel.any():
                Tn[sel] = ks.forward(Tp[ob[sel]], a)
        self._advance(w, layer, Tn, ob, oa, ow, nextQ)

    def _guess_chance(self, Tg: np.ndarray, o: _Options, kept: np.ndarray) -> float:
        """Largest ``1 / c(T)`` over the guessing rows, ``c(T)`` the least chance over the
        non-goal states of T that the (kept) guess contains the true state."""
        ks = self.ks
        goal = np.asarray(self.task.goal, bool)
        need = ks.unpack(Tg) & ~goal[None, :]
        tot_k = np.bincount(o.g_b[kept], weights=o.g_q[kept], minlength=len(o.gi))
        if self.single:
            # distinct singletons of weight 1: every non-goal state is guessed with chance
            # 1 / (kept guesses) when each has a kept guess, else never
            inv = np.where(tot_k == need.sum(axis=1), tot_k, np.inf)
        else:
            om = ks.unpack(o.g_bits[kept]) & ~goal[None, :]
            cov = np.zeros((len(o.gi), ks.n_states))
            np.add.at(cov, o.g_b[kept], om * o.g_q[kept][:, None])
            least = np.where(need, cov, np.inf).min(axis=1)
            inv = np.where(least > 0, tot_k / np.where(least > 0, least, 1.0), np.inf)
        return float(inv.max())

    def _advance(self, w: _Walk, layer: _Layer, Tn: np.ndarray, ob: np.ndarray, oa: np.ndarray,
                 ow: np.ndarray, nextQ: np.ndarray) -> None:
        """Intern the next (T, guess) modes, record the entries, and move the frontier."""
        big = self.g.n_priors + 1
        tid, new_t, first = intern_batch(w.t_in, keys_of(Tn))
        if len(new_t):
            w.T_all = np.concatenate([w.T_all, Tn[first]])
        mid, new_modes, first = intern_batch(w.mode_in, tid * big + (nextQ + 1))
        for lst, arr in zip(w.ent, (w.fm_id[layer.bi[ob]], layer.r[ob].astype(np.int64), oa, mid,
                                    ow)):
            lst.append(arr)
        w.fm_id = new_modes
        w.fm_T = tid[first]
        w.fm_Q = nextQ[first]
        w.mode_T.append(w.fm_T)
        w.mode_Q.append(w.fm_Q)
        if self.max_states is not None and len(w.mode_in) > self.max_states:
            raise ParameterError(
                f"guessing strategy of task {self.task.name!r}: more than "
                f"max_states={self.max_states} modes")

    # -- the result ------------------------------------------------------------------------------
    def _finish(self, w: _Walk, *, multi: bool) -> GuessTable:
        """The strategy, its §3.9 bound, the decision points met and the readable guesses."""
        strat = self._strategy(w, multi=multi)
        M, k, tau = w.M, w.k, w.tau
        if multi:
            bound = float(max(w.L_g, M * k))
        elif self.single:
            bound = float(M * k) if M else float(k)
        else:
            bound = float(k) * tau if M else float(k)
        info = GuessingInfo(M, k, bound, strat.n_modes, w.L_g, self._decisions(w),
                            cover=self.cover_name, tau=tau if M else 0.0,
                            n_fallback=w.n_fallback)
        return GuessTable(strat, info, self._rows(), self._flippable(w))

    def _strategy(self, w: _Walk, *, multi: bool) -> FiniteMemoryStrategy:
        ks, g = self.ks, self.g
        nr, na = ks.n_readings, ks.n_actions
        nm = len(w.mode_in)
        e_mode, e_read, e_act, e_next, e_w = (np.concatenate(x) for x in w.ent)
        table = sp.csr_array((e_w, (e_mode * nr + e_read, e_act * nm + e_next)),
                             shape=(nm * nr, na * nm))
        labels = None
        if nm <= 20_000:
            mT = np.concatenate(w.mode_T)
            mQ = np.concatenate(w.mode_Q)
            tn = ks.names(w.T_all)
            uq = np.unique(mQ[mQ >= 0])  # name only the guessed priors the modes use
            qn = dict(zip(uq.tolist(), g.space.names(g.priors[uq]))) if len(uq) else {}
            labels = tuple("T={" + ",".join(tn[int(t)]) + "};guess="
                           + ("-" if q < 0 else "{" + ",".join(qn[int(q)]) + "}")
                           for t, q in zip(mT, mQ))
        kind = "multiguess" if multi else "guess"
        return FiniteMemoryStrategy(kind, "reading", nm, nr, na, table, 0, labels)

    def _decisions(self, w: _Walk) -> tuple[dict[str, Any], ...]:
        """The augmented table at the first 1000 distinct decision points met (multi)."""
        if not w.dec_keys:
            return ()
        dk = np.concatenate(w.dec_keys)
        _, first = np.unique(dk, return_index=True)
        first = np.sort(first)[:1000]
        db = np.concatenate(w.dec_bits)[first]
        di = np.concatenate(w.dec_info)[first]
        return tuple({"knowledge": list(nm_), "entry": "guarantee" if sure_ else "guess",
                      "guaranteed_label": float(lg), "guess_bound": float(lq)}
                     for nm_, (sure_, lg, lq) in zip(self.ks.names(db), di))

    def _flippable(self, w: _Walk) -> np.ndarray:
        ks = self.ks
        if not w.flip_bits:
            return np.zeros((0, ks.n_words), dtype=ks.goal_bits.dtype)
        fb_all = np.concatenate(w.flip_bits)
        _, first = np.unique(keys_of(fb_all), return_index=True)
        return fb_all[np.sort(first)]

    def _rows(self) -> tuple[GuessRow, ...] | tuple[CoverGuessRow, ...]:
        task, po, pa = self.task, self.po, self.pa
        if self.single:
            names = task.state_names
            return tuple(GuessRow(names[int(x)], float(po[self.x_post[x]]),
                                  task.action_names[int(pa[self.x_post[x]])])
                         for x in np.flatnonzero(self.x_ok))
        wsum = float(self.set_w.sum())
        return tuple(CoverGuessRow(tuple(nm_), float(wt) / wsum, float(lab))
                     for nm_, wt, lab in zip(self.ks.names(self.set_bits), self.set_w,
                                             self.set_lab))
