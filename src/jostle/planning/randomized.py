"""Randomized strategies and the figures every plan is reported with (thesis §1.3, §3.9, §3.10).

* :func:`plan_uniform`: an action drawn uniformly among those that apply, every step (§1.3).
* :func:`plan_guessing`: guess-and-commit (§3.9, reconstructed in thesis-notes.md §3.9; the
  details are ours): at the true knowledge state ``T``, guess one state ``x ∈ T`` uniformly among
  those with a guaranteed plan (a singleton cover), execute the guaranteed knowledge-state plan from
  ``{x}`` while tracking ``T``, and guess again as soon as the guessed knowledge state becomes
  inconsistent (empty after a reading) or claims the goal while the true one does not.  No explicit
  time-out is needed: the guessed plan's labels decrease by at least one per step, so a trial
  ends within ``ℓ({x})`` steps.  A guessed action that does not apply at every state of ``T`` is not
  used (a guess needing it is dropped; ours).  The thesis's bound is ``E[T] ≤ M·k`` with
  ``M`` the largest cover and ``k`` the longest guessed plan; the plan carries ``M``, ``k`` and the
  analysis engine's exact worst-case expected time side by side.
* :func:`evaluate`: the analysis engine's figures for any strategy (reach probability and expected
  steps against the worst and best adversary, the 95th percentile of the time to success, and
  the worst case over every adversary and every coin, :func:`worst_case_steps`).  A planner's own
  estimate is tested against these, never reported in their place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_choice
from jostle.analysis.distribution import time_to_success
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError, ParameterError
from jostle.induced import InducedModel, induce
from jostle.induced_product import induce_product
from jostle.model.task import Task
from jostle.planning.guaranteed import _INF, _label, _ranges, explore_knowledge, plan_guaranteed
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner, KnowledgeSpace, keys_of
from jostle.strategy.tabular import StationaryStrategy, uniform

__all__ = ["PLAN_KINDS", "GuessingInfo", "Plan", "PlanFigures", "evaluate", "make_plan",
           "plan_feedback_loop", "plan_guessing", "plan_optimal", "plan_uniform",
           "worst_case_steps"]

#: Strategy kinds :func:`make_plan` builds.
PLAN_KINDS = ("guaranteed", "optimal", "guess", "multiguess", "feedback", "uniform")


def worst_case_steps(ind: InducedModel) -> np.ndarray:
    """Worst case over every adversary *and every coin* of the robot steps to the goal.

    Every positive-probability outcome (sensor choice and reading, the strategy's draw, the
    adversary's row, chance's successor) is treated as adversarial: ``L(x) = 0`` on the goal and
    ``L(x) = 1 + max`` over the possible successors, finite exactly where no cycle of non-goal
    states is reachable.  Computed by peeling (Kahn's algorithm on the reversed support graph),
    linear in the model.  A guaranteed strategy with bound ``k`` must give ``L ≤ k`` on the start.

    Returns
    -------
    ndarray of float64, shape (n_states,)
    """
    m = ind.model
    n = ind.n_states
    # support graph: state -> pair (W > 0) -> rows -> successors
    Wb = sp.csr_array((np.ones(ind.W.nnz), ind.W.indices, ind.W.indptr), shape=ind.W.shape)
    S = sp.csr_array((np.ones(len(ind.sc_state)), (ind.sc_state, np.arange(len(ind.sc_state)))),
                     shape=(n, len(ind.sc_state)))
    R = sp.csr_array((np.ones(m.n_rows), (m.row_pair, np.arange(m.n_rows))),
                     shape=(m.n_pairs, m.n_rows))
    G = sp.csr_array(S @ Wb @ R @ sp.csr_array((np.ones(m.nnz), m.succ, m.row_ptr),
                                                 shape=(m.n_rows, n)))
    G = sp.csr_array((np.ones(G.nnz), G.indices, G.indptr), shape=G.shape)
    goal = np.asarray(ind.goal, bool)
    # goal states are absorbing: drop their out-edges
    out_deg = np.where(goal, 0, np.diff(G.indptr)).astype(np.int64)
    GT = sp.csr_array(G.T)
    label = np.full(n, _INF, dtype=np.int64)
    label[goal] = 0
    level = np.flatnonzero(goal)
    t = 0
    while len(level):
        _, e = _ranges(GT.indptr[level], GT.indptr[level + 1])
        src = GT.indices[e].astype(np.int64)
        src = src[~goal[src]]
        u, c = np.unique(src, return_counts=True)
        out_deg[u] -= c
        done = u[(out_deg[u] == 0) & (label[u] == _INF)]
        label[done] = t + 1
        level = done
        t += 1
    return np.where(label == _INF, np.inf, label.astype(np.float64))


@dataclass(frozen=True)
class PlanFigures:
    """The analysis engine's figures for a strategy, from the start (the adversary picks it).

    Attributes
    ----------
    p_reach_worst : float
        Probability of reaching the goal against the worst adversary.
    expected_steps_worst, expected_steps_best : float
        Expected robot steps against the worst / best adversary (worst over the start states).
    p95_worst : float
        95th percentile of the time to success under the worst adversary (``inf`` when the goal
        may be missed or the horizon is too short).
    worst_case_steps : float
        Worst case over every adversary and coin (:func:`worst_case_steps`): the guaranteed bound.
    n_induced_states : int
    """

    p_reach_worst: float
    expected_steps_worst: float
    expected_steps_best: float
    p95_worst: float
    worst_case_steps: float
    n_induced_states: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {"p_reach_worst": self.p_reach_worst,
                "expected_steps_worst": self.expected_steps_worst,
                "expected_steps_best": self.expected_steps_best, "p95_worst": self.p95_worst,
                "worst_case_steps": self.worst_case_steps,
                "n_induced_states": self.n_induced_states}


def evaluate(ind: InducedModel, *, tol: float = 1e-9, p95: bool = True) -> PlanFigures:
    """Compute a strategy's figures on its induced model (design §1.6).

    Parameters
    ----------
    ind : InducedModel
        From :func:`jostle.induced.induce` or :func:`jostle.induced_product.induce_product`.
    tol : float
        Certified relative tolerance of the expected steps.
    p95 : bool
        Also compute the 95th percentile of the time to success (worst adversary).

    Returns
    -------
    PlanFigures
    """
    q = qualitative(ind)
    worst = expected_steps(ind, adversary="worst", tol=tol, qual=q)
    best = expected_steps(ind, adversary="best", tol=tol, qual=q)
    reach = reach_probability(ind, tol=tol, qual=q)
    start = np.asarray(ind.start, bool)
    best_start = float(best.values[start].max())
    p = float("inf")
    if p95 and np.isfinite(worst.start):
        try:
            p = time_to_success(ind, qual=q).quantile(0.95)
        except ConvergenceError:  # pragma: no cover - reported as unknown
            p = float("inf")
    wc = float(worst_case_steps(ind)[start].max())
    return PlanFigures(reach.start, worst.start, best_start, p, wc, ind.n_states)


@dataclass(frozen=True, eq=False)
class GuessingInfo:
    """The §3.9 bound ingredients of a guessing strategy.

    Attributes
    ----------
    M : int
        Largest number of guess candidates at a reachable true knowledge state.
    k : int
        Longest guaranteed plan among the guesses (largest ``ℓ({x})``).
    bound : float
        ``M * k``, the thesis's bound on the expected steps; for the multi-guess table
        ``max(L_g, M * k)`` (see :func:`plan_guessing`).
    n_modes : int
    guaranteed_label : int
        Multi-guess only: ``L_g``, the largest label of a guaranteed entry the table takes at a
        decision point (0 when none, and for plain guessing).
    decisions : tuple of dict
        Multi-guess only: the augmented table at the decision points met (first 1000 distinct
        true knowledge states): ``{"knowledge", "entry": "guarantee"|"guess",
        "guaranteed_label", "guess_bound"}`` (the guess bound is ``M(T) k(T)``, or the global
        threshold when that table was kept).
    """

    M: int
    k: int
    bound: float
    n_modes: int
    guaranteed_label: int = 0
    decisions: tuple[dict[str, Any], ...] = field(default=(), repr=False)


@dataclass(frozen=True, eq=False)
class Plan:
    """A strategy found for a task, with the analysis engine's figures.

    Attributes
    ----------
    task : Task
    kind : {"guaranteed", "optimal", "guess", "multiguess", "feedback", "uniform"}
    exists : bool
        Whether a strategy of this kind exists (always True for randomized kinds).
    strategy : StationaryStrategy or FiniteMemoryStrategy or None
    planner_bound : float
        The planner's own estimate (guaranteed: ``ℓ(K0)``; guess: ``M·k``; uniform: ``inf``),
        tested against :attr:`figures`, never reported in their place.
    figures : PlanFigures or None
        ``None`` only when no strategy exists.
    table : list of dict
        The strategy, readable (knowledge state or state -> action).
    guessing : GuessingInfo or None
    blocking : tuple of tuple of str
        Certificate of non-existence (guaranteed only).
    """

    task: Task
    kind: str
    exists: bool
    strategy: StationaryStrategy | FiniteMemoryStrategy | None = field(repr=False)
    planner_bound: float
    figures: PlanFigures | None
    table: list[dict[str, Any]] = field(repr=False)
    guessing: GuessingInfo | None = None
    blocking: tuple[tuple[str, ...], ...] = ()
    induced: InducedModel | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable shape of ``jostle plan --json`` (issue 3)."""
        f = self.figures
        inf = float("inf")
        start = ({"p_reach_worst": f.p_reach_worst, "expected_steps_worst": f.expected_steps_worst,
                  "expected_steps_best": f.expected_steps_best} if f is not None else
                 {"p_reach_worst": 0.0, "expected_steps_worst": inf, "expected_steps_best": inf})
        out: dict[str, Any] = {
            "task": self.task.name, "strategy": self.kind, "exists": self.exists,
            "worst_case_bound": f.worst_case_steps if f is not None else inf,
            "start": start, "table": self.table,
            "planner_bound": self.planner_bound,
        }
        if f is not None:
            out["figures"] = f.to_dict()
        if self.guessing is not None:
            out["guessing"] = {"M": self.guessing.M, "k": self.guessing.k,
                               "bound_Mk": self.guessing.bound, "n_modes": self.guessing.n_modes,
                               "guaranteed_label": self.guessing.guaranteed_label}
            if self.kind == "multiguess":
                out["augmented_table"] = list(self.guessing.decisions)
        if self.blocking:
            out["blocking"] = [list(b) for b in self.blocking]
        return out


def plan_uniform(task: Task, *, tol: float = 1e-9) -> Plan:
    """Uniform random action selection among the applicable actions (thesis §1.3).

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_uniform(jostle.tasks.three_state())
    >>> round(p.figures.expected_steps_worst, 9), p.figures.worst_case_steps
    (2.0, inf)
    """
    strat = uniform(task)
    ind = induce(task, strat)
    return Plan(task, "uniform", True, strat, float("inf"), evaluate(ind, tol=tol),
                _table_of(task, strat), induced=ind)


def _guaranteed_plan_record(task: Task, *, max_states: int | None, tol: float) -> Plan:
    gp = plan_guaranteed(task, max_states=max_states)
    if not gp.exists or gp.strategy is None:
        return Plan(task, "guaranteed", False, None, float("inf"), None, [],
                    blocking=gp.blocking)
    ind = induce_product(task, gp.strategy, max_states=max_states)
    return Plan(task, "guaranteed", True, gp.strategy, gp.bound, evaluate(ind, tol=tol),
                gp.table(limit=1000), induced=ind)


def plan_guessing(task: Task, *, max_states: int | None = None, tol: float = 1e-9,
                  multi: bool = False) -> Plan:
    """Guess-and-commit with singleton covers (thesis §3.9, §3.11; construction details ours).

    Parameters
    ----------
    task : Task
    max_states : int, optional
        Limit on explored knowledge states and on modes.
    tol : float
        Certified tolerance of the analysis.
    multi : bool
        Multi-guess randomization with the augmented dynamic-programming table (§3.11; the
        construction is ours).  Every true knowledge state T has two candidate entries, each with
        an expected-time bound: T's guaranteed action, bound ℓ⁺(T) (when finite), and a guess
        from the singleton cover of T, bound ``M(T) k(T)`` (M(T) candidates in T, k(T) their
        longest plan).  At a decision point (no pending guess, or the guess was refuted) the
        table takes the entry with the smaller bound (ties: the guarantee); a pending guess is
        abandoned for T's certain plan when ℓ⁺(T) is at most the guessed plan's remaining
        label.  So every trial lasts at most k steps and succeeds with probability >= 1/M, and
        a guaranteed entry taken at a decision point ends within L_g steps: by the recursion
        ``W <= max(L_g, k + (1 - 1/M) W)`` the expected time is at most ``max(L_g, M k)``
        (M, k over the guess entries, L_g the largest guaranteed decision label), the
        ``planner_bound``.  Since per-state bounds ignore the states a failed trial leads to,
        the table is also built with one global threshold (a guarantee wherever ℓ⁺(T) is at
        most the plain guessing bound M k), and the table with the smaller bound is kept.
        Knowledge states reachable from K0 are explored too.

    Returns
    -------
    Plan
        ``kind="guess"`` (``"multiguess"`` with ``multi=True``); ``planner_bound`` is ``M·k``
        (see :class:`GuessingInfo`; with ``multi``, ``max(L_g, M k)`` where M and k count only
        the entries where a guess is made).

    Raises
    ------
    ParameterError
        When some reachable true knowledge state has no state with a guaranteed plan (the task is
        not non-deterministically connected there, thesis §3.2.7).

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_guessing(jostle.tasks.three_state())
    >>> p.guessing.M, p.guessing.k, round(p.figures.expected_steps_worst, 9)
    (2, 1, 2.0)
    """
    kind = "multiguess" if multi else "guess"
    if not multi:
        strat, info, tab = _build_guessing(task, max_states, False, None)
    else:
        # the table with per-state bounds, and the table with one global threshold (the plain
        # guessing bound M k): the one with the smaller proven bound is kept (ours)
        cands = [_build_guessing(task, max_states, True, None)]
        try:
            plain = _build_guessing(task, max_states, False, None)
        except ParameterError:
            plain = None
        if plain is not None:
            cands.append(_build_guessing(task, max_states, True, plain[1].bound))
        strat, info, tab = min(cands, key=lambda c: c[1].bound)
    ind = induce_product(task, strat, max_states=max_states)
    return Plan(task, kind, True, strat, info.bound, evaluate(ind, tol=tol),
                tab, guessing=info, induced=ind)


def _build_guessing(task: Task, max_states: int | None, multi: bool, threshold: float | None
                    ) -> tuple[FiniteMemoryStrategy, GuessingInfo, list[dict[str, Any]]]:
    """The guessing / multi-guess table of :func:`plan_guessing` (``threshold``: see there)."""
    ks = KnowledgeSpace(task)
    n, nr, na = ks.n_states, ks.n_readings, ks.n_actions
    goal = np.asarray(task.goal, bool)
    cand_states = np.flatnonzero(~goal)
    eye = np.zeros((len(cand_states), n), dtype=bool)
    eye[np.arange(len(cand_states)), cand_states] = True
    starts = ks.pack(eye)
    if multi:
        k0 = ks.start_bits[None, :]
        if not (keys_of(starts) == keys_of(k0)[0]).any():
            starts = np.concatenate([starts, k0])
    g = explore_knowledge(task, space=ks, starts=starts, max_states=max_states)
    _, po, pa = _label(g)
    post_keys = keys_of(g.posts)
    post_sort = np.argsort(post_keys)
    single_post = post_sort[np.searchsorted(post_keys[post_sort], keys_of(ks.pack(eye)))]
    single_label = po[single_post]  # ℓ⁺({x}) for each candidate state
    x_ok = np.zeros(n, dtype=bool)
    x_ok[cand_states[single_label != _INF]] = True
    x_post = np.full(n, -1, dtype=np.int64)
    x_post[cand_states] = single_post
    x_label = np.zeros(n, dtype=np.int64)  # ℓ⁺({x}) where finite, 0 elsewhere
    x_label[x_ok] = po[x_post[x_ok]]
    L_g = 0  # largest label of a guaranteed entry taken at a decision point (multi only)
    dec_bits: list[np.ndarray] = []
    dec_keys: list[np.ndarray] = []
    dec_info: list[np.ndarray] = []
    sense_src = np.repeat(np.arange(g.n_priors), np.diff(g.sense_ptr))
    sense_key = sense_src * nr + g.sense_reading  # sorted (CSR by prior, then reading)
    act_src = np.repeat(np.arange(g.n_posts), np.diff(g.act_ptr))
    act_key = act_src * na + g.act_action

    def lookup(keys: np.ndarray, q: np.ndarray, vals: np.ndarray) -> np.ndarray:
        pos = np.minimum(np.searchsorted(keys, q), max(len(keys) - 1, 0))
        hit = (keys[pos] == q) if len(keys) else np.zeros(len(q), bool)
        return np.where(hit, vals[pos] if len(keys) else -1, -1)

    t_in = KeyInterner()
    mode_in = KeyInterner()
    T_rows = [ks.start_bits[None, :].copy()]
    t_in.intern(keys_of(T_rows[0]))
    big = g.n_priors + 1
    mode_in.intern(np.array([0 * big + 0], dtype=np.int64))  # (T0, no guess)
    fm_T = np.array([0], dtype=np.int64)
    fm_Q = np.array([-1], dtype=np.int64)
    fm_id = np.array([0], dtype=np.int64)
    ent_mode: list[np.ndarray] = []
    ent_read: list[np.ndarray] = []
    ent_act: list[np.ndarray] = []
    ent_next: list[np.ndarray] = []
    ent_w: list[np.ndarray] = []
    M = 0
    k = 0
    T_all = T_rows[0]
    mode_T = [fm_T]
    mode_Q = [fm_Q]
    while len(fm_id):
        Tb = T_all[fm_T]
        poss = ks.possible_readings(Tb)
        bi, r = np.nonzero(poss)
        Tp = Tb[bi] & ks.reading_bits[r]
        live = ~ks.in_goal(Tp)
        bi, r, Tp = bi[live], r[live], Tp[live]
        Q = fm_Q[bi]
        qpost = np.where(Q >= 0, lookup(sense_key, np.maximum(Q, 0) * nr + r, g.sense_post), -1)
        valid = (qpost >= 0)
        valid[valid] = (~g.post_goal[qpost[valid]]) & (pa[qpost[valid]] >= 0)
        if multi:
            # the augmented table (§3.11, ours): T⁺ is an explored posterior (the exploration
            # from K0 takes every action); its entry is the guaranteed action when
            # ℓ⁺(T⁺) <= the guess bound M(T⁺) k(T⁺) of T⁺, else a guess.  A pending guess is
            # abandoned for the certain plan only when ℓ⁺(T⁺) <= the guessed plan's remaining
            # label, so a trial still lasts at most k steps (see the bound in the docstring).
            tp = post_sort[np.minimum(np.searchsorted(post_keys[post_sort], keys_of(Tp)),
                                      len(post_sort) - 1)]
            known = (keys_of(g.posts[tp]) == keys_of(Tp)) & (pa[tp] >= 0)
            lab_t = np.where(known, po[tp], _INF)
            allm = ks.unpack(Tp) & x_ok[None, :]
            m_t = allm.sum(axis=1)
            k_t = np.where(allm, x_label[None, :], 0).max(axis=1, initial=0)
            b_guess = np.where(m_t > 0, m_t * k_t, _INF)
            rem = np.where(valid, po[np.maximum(qpost, 0)], _INF)
            if threshold is not None:  # one global threshold where a guess is possible
                b_guess = np.where(m_t > 0, threshold, _INF)
            sure = known & np.where(valid, lab_t <= rem, lab_t <= b_guess)
            qpost = np.where(sure, tp, qpost)
            decide_sure = sure & ~valid
            if len(dec_keys) < 1000:  # the readable augmented table (decision points)
                dec = ~valid
                dec_bits.append(Tp[dec])
                dec_keys.append(keys_of(Tp[dec]))
                dec_info.append(np.stack([decide_sure[dec].astype(np.int64), lab_t[dec],
                                          b_guess[dec]], axis=1))
            valid = valid | sure
            if decide_sure.any():
                L_g = max(L_g, int(lab_t[decide_sure].max()))
        # continuing options (one each)
        opt_b = [np.flatnonzero(valid)]
        opt_post = [qpost[valid]]
        opt_w = [np.ones(int(valid.sum()))]
        # guesses: candidates x in T⁺ with a guaranteed plan
        gi = np.flatnonzero(~valid)
        masks = ks.unpack(Tp[gi]) & x_ok[None, :]
        cnt = masks.sum(axis=1)
        if (cnt == 0).any():
            j = int(gi[np.flatnonzero(cnt == 0)[0]])
            raise ParameterError(
                f"task {task.name!r}: no state of the knowledge state "
                f"{{{','.join(ks.names(Tp[j:j + 1])[0])}}} has a guaranteed plan, so no guess can "
                "succeed (the task is not non-deterministically connected there, thesis §3.2.7)")
        if len(cnt):
            M = max(M, int(cnt.max()))
            gb, gx = np.nonzero(masks)
            opt_b.append(gi[gb])
            opt_post.append(x_post[gx])
            opt_w.append(1.0 / cnt[gb])
            k = max(k, int(po[x_post[gx]].max()))
        ob = np.concatenate(opt_b)
        opost = np.concatenate(opt_post)
        ow = np.concatenate(opt_w)
        oa = pa[opost]
        nextQ = lookup(act_key, opost * na + oa, g.act_prior)
        # the guessed action must apply at every state of the true knowledge state
        app = np.ones(len(ob), dtype=bool)
        for a in range(na):
            sel = oa == a
            if sel.any():
                app[sel] = ks.applicable(Tp[ob[sel]], a)
        if not app.all():
            # drop inapplicable options; renormalise per (mode, reading)
            ob, opost, ow, oa, nextQ = ob[app], opost[app], ow[app], oa[app], nextQ[app]
            tot = np.bincount(ob, weights=ow, minlength=len(bi))
            if (tot[np.unique(np.concatenate([gi, np.flatnonzero(valid)]))] <= 0).any():
                raise ParameterError(
                    f"task {task.name!r}: at some knowledge state no guessed plan's action "
                    "applies at every state the robot may be in")
            ow = ow / tot[ob]
        Tn = np.empty((len(ob), ks.n_words), dtype=Tp.dtype)
        for a in range(na):
            sel = oa == a
            if sel.any():
                Tn[sel] = ks.forward(Tp[ob[sel]], a)
        before = len(t_in)
        tid = t_in.intern(keys_of(Tn))
        fresh = tid >= before
        if fresh.any():
            _, first = np.unique(tid[fresh], return_index=True)
            T_all = np.concatenate([T_all, Tn[fresh][first]])
        before = len(mode_in)
        mid = mode_in.intern(tid * big + (nextQ + 1))
        ent_mode.append(fm_id[bi[ob]])
        ent_read.append(r[ob].astype(np.int64))
        ent_act.append(oa)
        ent_next.append(mid)
        ent_w.append(ow)
        fresh = mid >= before
        fm_id, first = np.unique(mid[fresh], return_index=True)
        fm_T = tid[fresh][first]
        fm_Q = nextQ[fresh][first]
        mode_T.append(fm_T)
        mode_Q.append(fm_Q)
        if max_states is not None and len(mode_in) > max_states:
            raise ParameterError(
                f"guessing strategy of task {task.name!r}: more than max_states={max_states} modes")
    nm = len(mode_in)
    rows = np.concatenate(ent_mode) * nr + np.concatenate(ent_read)
    cols = np.concatenate(ent_act) * nm + np.concatenate(ent_next)
    table = sp.csr_array((np.concatenate(ent_w), (rows, cols)), shape=(nm * nr, na * nm))
    mT = np.concatenate(mode_T)
    mQ = np.concatenate(mode_Q)
    labels = None
    if nm <= 20_000:
        tn = ks.names(T_all)
        qn = g.space.names(g.priors)
        labels = tuple("T={" + ",".join(tn[int(t)]) + "};guess="
                       + ("-" if q < 0 else "{" + ",".join(qn[int(q)]) + "}")
                       for t, q in zip(mT, mQ))
    kind = "multiguess" if multi else "guess"
    strat = FiniteMemoryStrategy(kind, "reading", nm, nr, na, table, 0, labels)
    bound = float(max(L_g, M * k)) if multi else (float(M * k) if M else float(k))
    decisions: list[dict[str, Any]] = []
    if dec_keys:
        dk = np.concatenate(dec_keys)
        _, first = np.unique(dk, return_index=True)
        first = np.sort(first)[:1000]
        db = np.concatenate(dec_bits)[first]
        di = np.concatenate(dec_info)[first]
        inf_ = float("inf")
        for nm_, (sure_, lg, lq) in zip(ks.names(db), di):
            decisions.append({
                "knowledge": list(nm_), "entry": "guarantee" if sure_ else "guess",
                "guaranteed_label": inf_ if lg == _INF else float(lg),
                "guess_bound": inf_ if lq == _INF else float(lq)})
    info = GuessingInfo(M, k, bound, nm, L_g, tuple(decisions))
    names = task.state_names
    tab = [{"guess": names[int(x)], "plan_steps": float(po[x_post[x]]),
            "first_action": task.action_names[int(pa[x_post[x]])]}
           for x in np.flatnonzero(x_ok)]
    return strat, info, tab


def _table_of(task: Task, strat: StationaryStrategy) -> list[dict[str, Any]]:
    labels = task.state_names if strat.information == "state" else task.sensor.readings  # type: ignore[union-attr]
    acts = task.action_names
    coo = strat.table.tocoo()
    out: list[dict[str, Any]] = []
    for i in range(strat.n_info):
        sel = coo.row == i
        if sel.any():
            out.append({strat.information: labels[i],
                        "actions": {acts[int(a)]: float(w) for a, w in zip(coo.col[sel],
                                                                           coo.data[sel])}})
    return out


def plan_optimal(task: Task, *, tol: float = 1e-9) -> Plan:
    """Minimal worst-case expected steps under perfect information (thesis §3.2.3).

    See :func:`jostle.planning.optimal.plan_min_expected`; on a task with imperfect sensing this
    is the perfect-information relaxation (its value bounds every strategy's from below).
    """
    from jostle.planning.optimal import plan_min_expected

    r = plan_min_expected(task, tol=tol)
    ind = induce(task, r.strategy)
    return Plan(task, "optimal", True, r.strategy, float(r.values[task.start].max()),
                evaluate(ind, tol=tol), _table_of(task, r.strategy), induced=ind)


def plan_feedback_loop(task: Task, *, tol: float = 1e-9) -> Plan:
    """The memoryless sense-and-progress loop of §3.12.3 (:func:`jostle.planning.progress.plan_feedback`).

    ``planner_bound`` is the progress theorem's bound max λ / δ (``inf`` when δ <= 0).
    """
    from jostle.planning.progress import plan_feedback, progress_check

    strat = plan_feedback(task)
    chk = progress_check(task, strat)
    ind = induce(task, strat)
    return Plan(task, "feedback", True, strat, chk.bound, evaluate(ind, tol=tol),
                _table_of(task, strat), induced=ind)


def make_plan(task: Task, kind: str, *, max_states: int | None = None, tol: float = 1e-9) -> Plan:
    """Build the plan of the given kind and its figures (the ``jostle plan`` entry point).

    Parameters
    ----------
    task : Task
    kind : {"guaranteed", "optimal", "guess", "multiguess", "feedback", "uniform"}
    max_states : int, optional
        Limit on knowledge states / product states.
    tol : float
        Certified relative tolerance of the expected steps.

    Returns
    -------
    Plan
        For ``"guaranteed"`` without a strategy: ``exists=False``, no figures, and the blocking
        knowledge states.
    """
    check_choice("strategy", kind, PLAN_KINDS)
    if kind == "uniform":
        return plan_uniform(task, tol=tol)
    if kind in ("guess", "multiguess"):
        return plan_guessing(task, max_states=max_states, tol=tol, multi=kind == "multiguess")
    if kind == "optimal":
        return plan_optimal(task, tol=tol)
    if kind == "feedback":
        return plan_feedback_loop(task, tol=tol)
    return _guaranteed_plan_record(task, max_states=max_states, tol=tol)
