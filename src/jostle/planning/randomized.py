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
  analysis engine's exact worst-case expected time side by side.  The code is generalised to
  guesses from any weighted cover by guaranteed sets (:class:`GuessCover`, run by
  :func:`jostle.planning.select.plan_cover_guessing`); the singleton cover is the special case.
* ``plan_guessing(multi=True, improve=True)``: the multi-guess table with its entries chosen by
  exact evaluation (a local search over the decision points; the rule is ours).
* :func:`evaluate`: the analysis engine's figures for any strategy (reach probability and expected
  steps against the worst and best adversary, the 95th percentile of the time to success, and
  the worst case over every adversary and every coin, :func:`worst_case_steps`).  A planner's own
  estimate is tested against these, never reported in their place.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._segments import ranges as _ranges
from jostle._validate import check_choice
from jostle.analysis.distribution import time_to_success
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError, ParameterError, StateLimitError
from jostle.induced import InducedModel, induce
from jostle.induced_product import induce_product
from jostle.model.task import Task
from jostle.planning.guaranteed import (
    _INF,
    KnowledgeGraph,
    _label,
    explore_knowledge,
    plan_guaranteed,
)
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner, KnowledgeSpace, keys_of
from jostle.strategy.tabular import StationaryStrategy, uniform, weighted

__all__ = ["PLAN_KINDS", "GuessCover", "GuessingInfo", "Plan", "PlanFigures", "evaluate", "make_plan",
           "plan_feedback_loop", "plan_guessing", "plan_optimal", "plan_uniform",
           "worst_case_steps"]

#: Strategy kinds :func:`make_plan` builds.
PLAN_KINDS = ("guaranteed", "optimal", "guess", "multiguess", "cover", "belief", "feedback",
              "uniform")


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
    cover : str
        The cover the guesses are drawn from (``"singletons"`` unless built by
        :func:`jostle.planning.select.plan_cover_guessing`).
    tau : float
        Largest ``1 / c(T)`` over the true knowledge states where a guess is made, ``c(T)`` the
        least probability, over the non-goal states of T, that the guess contains the true state
        (after any inapplicable guess is dropped; ``inf`` when some state can never be guessed).
        Uniform singletons: ``tau = M``.  The bound of a cover strategy is ``k * tau``.
    n_fallback : int
        Guesses ``S ∩ T`` whose plan would be longer than ``ℓ(S)`` (none when applicability is
        monotone, as in this package), replaced by ``S``'s own posterior (ours).
    selection : dict or None
        Multi-guess with ``improve=True``: how the table was chosen (by exact evaluation: the
        candidates and their figures, the number of evaluations, the flipped decision points,
        why the search stopped).
    """

    M: int
    k: int
    bound: float
    n_modes: int
    guaranteed_label: int = 0
    decisions: tuple[dict[str, Any], ...] = field(default=(), repr=False)
    cover: str = "singletons"
    tau: float = 0.0
    n_fallback: int = 0
    selection: dict[str, Any] | None = field(default=None, repr=False)


@dataclass(frozen=True, eq=False)
class Plan:
    """A strategy found for a task, with the analysis engine's figures.

    Attributes
    ----------
    task : Task
    kind : one of :data:`PLAN_KINDS`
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
    belief : dict or None
        ``kind="belief"``: the belief-MDP value at the prior, the analysis engine's prior-weighted
        expectation, the number of beliefs and the prior.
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
    belief: dict[str, Any] | None = None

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
            if self.guessing.cover != "singletons":
                out["guessing"].update(cover=self.guessing.cover, tau=self.guessing.tau,
                                       n_fallback=self.guessing.n_fallback)
            if self.guessing.selection is not None:
                out["guessing"]["selection"] = self.guessing.selection
            if self.kind == "multiguess":
                out["augmented_table"] = list(self.guessing.decisions)
        if self.blocking:
            out["blocking"] = [list(b) for b in self.blocking]
        if self.belief is not None:
            out["belief"] = dict(self.belief)
        return out


def plan_uniform(task: Task, *, tol: float = 1e-9, weights: dict[str, object] | None = None
                 ) -> Plan:
    """Random action selection among the applicable actions, uniform or weighted (thesis §1.3).

    ``weights`` (action name -> weight) draws each applicable action with probability
    proportional to its weight (:func:`jostle.strategy.weighted`); default uniform.

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_uniform(jostle.tasks.three_state())
    >>> round(p.figures.expected_steps_worst, 9), p.figures.worst_case_steps
    (2.0, inf)
    """
    strat = uniform(task) if weights is None else weighted(task, weights)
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
                  multi: bool = False, improve: bool = False,
                  max_evaluations: int = 200) -> Plan:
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
    improve : bool
        With ``multi``: choose the table by *exact* expected times instead of bounds (the rule is
        ours).  The candidates are the two tables above, the all-guarantee table (a guarantee at
        every decision point that has one: the guaranteed plan when K0 has one) and the all-guess
        table (no guarantee entry, no abandoned guess: plain guessing).  Each is evaluated by the
        analysis engine (certified worst-case expected steps at the start, on its induced
        product); from the best, a local search flips the entry (guarantee <-> guess) at one
        decision point at a time, in the order the decision points are met, and accepts a flip
        only when the certified upper end of the new figure lies below the certified lower end
        of the current one (a strict improvement beyond the certified tolerance).  It stops at
        a local optimum (no flip of a decision point of the current table improves) or after
        ``max_evaluations`` evaluations.  The table found is never worse than the best
        candidate, so never worse than plain guessing nor than the guaranteed plan when they
        exist; its bound ``max(L_g, M k)`` still holds (the derivation above does not depend on
        how the entries were chosen) and is reported next to the exact figure.  How it was
        chosen is recorded in ``GuessingInfo.selection``.
    max_evaluations : int
        Budget of exact evaluations of the improvement stage (candidates included).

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
        not non-deterministically connected there, thesis §3.2.7); ``improve`` without
        ``multi``; ``max_evaluations`` not a positive integer.

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_guessing(jostle.tasks.three_state())
    >>> p.guessing.M, p.guessing.k, round(p.figures.expected_steps_worst, 9)
    (2, 1, 2.0)
    """
    kind = "multiguess" if multi else "guess"
    if improve and not multi:
        raise ParameterError("plan_guessing: improve=True applies to the multi-guess table; "
                             "expected multi=True")
    if not isinstance(max_evaluations, int) or isinstance(max_evaluations, bool) \
            or max_evaluations < 1:
        raise ParameterError(f"max_evaluations={max_evaluations!r}; expected an integer >= 1")
    ind: InducedModel | None = None
    if not multi:
        built = _Guesser(task, max_states, multi=False).build()
    else:
        # the table with per-state bounds, and the table with one global threshold (the plain
        # guessing bound M k): the one with the smaller proven bound is kept (ours)
        gs = _Guesser(task, max_states, multi=True)
        cands = [("bounds", gs.build(rule="bounds"))]
        try:
            plain: _Built | None = _Guesser(task, max_states, multi=False).build()
        except ParameterError:
            plain = None
        if plain is not None:
            cands.append(("threshold", gs.build(rule="threshold", threshold=plain.info.bound)))
        if improve:
            built, ind = _improve_table(task, gs, cands, plain, max_states=max_states, tol=tol,
                                        budget=max_evaluations)
        else:
            built = min(cands, key=lambda c: c[1].info.bound)[1]
    if ind is None:
        ind = induce_product(task, built.strategy, max_states=max_states)
    return Plan(task, kind, True, built.strategy, built.info.bound, evaluate(ind, tol=tol),
                built.table, guessing=built.info, induced=ind)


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
class _Built:
    strategy: FiniteMemoryStrategy
    info: GuessingInfo
    table: list[dict[str, Any]]
    flippable: np.ndarray  # decision points where both entries exist (multi), order met


def _lookup(keys: np.ndarray, q: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """``vals`` at the positions of ``q`` in the sorted ``keys`` (-1 where absent)."""
    if not len(keys):
        return np.full(len(q), -1, dtype=np.int64)
    pos = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
    return np.where(keys[pos] == q, vals[pos], -1)


class _Guesser:
    """Guess-and-commit over a cover, and the multi-guess tables (one knowledge graph, many tables).

    The knowledge graph and its labels are computed once; :meth:`build` then makes the strategy
    of one table (plain guessing, or a multi-guess rule with flipped decision points), so the
    improvement stage of :func:`plan_guessing` reuses them across its evaluations.
    """

    def __init__(self, task: Task, max_states: int | None, *, multi: bool,
                 cover: GuessCover | None = None) -> None:
        if cover is not None and multi:
            raise ParameterError("the multi-guess table guesses from singleton covers; expected "
                                 "cover=None with multi=True")
        self.task, self.max_states, self.multi = task, max_states, multi
        if cover is None:
            ks = KnowledgeSpace(task)
            n = ks.n_states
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
        else:
            g = cover.graph
            ks = g.space
            n = ks.n_states
        _, po, pa = _label(g)
        post_keys = keys_of(g.posts)
        post_sort = np.argsort(post_keys)
        self.post_keys_s, self.post_sort = post_keys[post_sort], post_sort
        prior_keys = keys_of(g.priors)
        prior_sort = np.argsort(prior_keys)
        if cover is None:
            single_post = _lookup(self.post_keys_s, keys_of(ks.pack(eye)), post_sort)
            single_label = po[single_post]  # ℓ⁺({x}) for each candidate state
            fin = single_label != _INF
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
        else:
            self.cover_name = cover.name
            self.set_bits = np.ascontiguousarray(cover.bits, dtype=ks.goal_bits.dtype)
            self.set_w = np.asarray(cover.weights, dtype=np.float64)
            self.set_lab = np.asarray(cover.labels, dtype=np.int64)
            self.set_states = np.zeros(0, dtype=np.int64)
            self.set_maskT = ks.unpack(self.set_bits).T.astype(np.float64)
        self.single = cover is None
        self.set_prior = _lookup(prior_keys[prior_sort], keys_of(self.set_bits), prior_sort)
        self.ks, self.g, self.po, self.pa = ks, g, po, pa
        nr, na = ks.n_readings, ks.n_actions
        self.sense_key = np.repeat(np.arange(g.n_priors), np.diff(g.sense_ptr)) * nr + g.sense_reading
        self.act_key = np.repeat(np.arange(g.n_posts), np.diff(g.act_ptr)) * na + g.act_action

    def build(self, *, rule: str | None = None, threshold: float | None = None,
              flips: frozenset[bytes] = frozenset()) -> _Built:
        """The strategy of one table.

        ``rule=None``: plain guessing (no guaranteed entry).  With the multi-guess graph, ``rule``
        is the entry at a decision point: ``"bounds"`` (the guarantee when ℓ⁺(T) <= M(T) k(T)),
        ``"threshold"`` (when ℓ⁺(T) <= ``threshold`` where a guess exists; ``inf`` gives the
        all-guarantee table), ``"guess"`` (never, unless no guess exists; pending guesses are then
        never abandoned, so this is plain guessing).  ``flips``: decision points (``tobytes()``
        of the knowledge state) whose entry is the other one.
        """
        task, ks, g, po, pa = self.task, self.ks, self.g, self.po, self.pa
        multi = rule is not None
        if rule is not None:
            check_choice("rule", rule, ("bounds", "threshold", "guess"))
            if not self.multi:
                raise ParameterError("a multi-guess rule needs the graph explored from K0; "
                                     "expected a _Guesser built with multi=True")
        n, nr, na = ks.n_states, ks.n_readings, ks.n_actions
        goal = np.asarray(task.goal, bool)
        sense_key, act_key = self.sense_key, self.act_key
        post_keys_s, post_sort = self.post_keys_s, self.post_sort
        flip_keys = np.zeros(0, dtype=keys_of(ks.start_bits[None, :]).dtype)
        if flips:
            fb = np.frombuffer(b"".join(sorted(flips)), dtype=ks.goal_bits.dtype)
            flip_keys = np.sort(keys_of(fb.reshape(len(flips), ks.n_words)))
        L_g = 0  # largest label of a guaranteed entry taken at a decision point (multi only)
        dec_bits: list[np.ndarray] = []
        dec_keys: list[np.ndarray] = []
        dec_info: list[np.ndarray] = []
        flip_bits: list[np.ndarray] = []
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
        tau = 0.0  # largest 1 / c(T) over the guesses made (c: least chance of a right guess)
        n_fallback = 0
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
            qpost = np.where(Q >= 0, _lookup(sense_key, np.maximum(Q, 0) * nr + r, g.sense_post),
                             -1)
            valid = (qpost >= 0)
            valid[valid] = (~g.post_goal[qpost[valid]]) & (pa[qpost[valid]] >= 0)
            if multi:
                # the augmented table (§3.11, ours): T⁺ is an explored posterior (the exploration
                # from K0 takes every action); its entry at a decision point is the guaranteed
                # action or a guess (by `rule`, then `flips`).  A pending guess is abandoned for
                # the certain plan only when ℓ⁺(T⁺) <= the guessed plan's remaining label (not
                # under rule "guess"), so a trial still lasts at most k steps (see the bound in
                # plan_guessing).
                tp = _lookup(post_keys_s, keys_of(Tp), post_sort)
                known = (tp >= 0)
                known[known] = pa[tp[known]] >= 0
                tp = np.maximum(tp, 0)
                lab_t = np.where(known, po[tp], _INF)
                allm = ks.unpack(Tp) & self.x_ok[None, :]
                m_t = allm.sum(axis=1)
                k_t = np.where(allm, self.x_label[None, :], 0).max(axis=1, initial=0)
                b_guess = np.where(m_t > 0, m_t * k_t, _INF).astype(np.float64)
                b_guess[b_guess >= _INF] = np.inf
                rem = np.where(valid, po[np.maximum(qpost, 0)], _INF)
                if rule == "threshold":  # one global threshold where a guess is possible
                    b_guess = np.where(m_t > 0, float(threshold if threshold is not None
                                                      else np.inf), np.inf)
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
                    hit[can_flip] = _lookup(flip_keys, keys_of(Tp[can_flip]),
                                            np.arange(len(flip_keys))) >= 0
                    dec_sure = dec_sure ^ hit
                sure = known & np.where(valid, abandon, dec_sure)
                qpost = np.where(sure, tp, qpost)
                decide_sure = sure & ~valid
                if can_flip.any():
                    flip_bits.append(Tp[can_flip])
                if len(dec_keys) < 1000:  # the readable augmented table (decision points)
                    dec_bits.append(Tp[dec])
                    dec_keys.append(keys_of(Tp[dec]))
                    lab_f = np.where(lab_t == _INF, np.inf, lab_t.astype(np.float64))
                    dec_info.append(np.stack([decide_sure[dec].astype(np.float64), lab_f[dec],
                                              b_guess[dec]], axis=1))
                valid = valid | sure
                if decide_sure.any():
                    L_g = max(L_g, int(lab_t[decide_sure].max()))
            # continuing options (one each)
            opt_b = [np.flatnonzero(valid)]
            opt_post = [qpost[valid]]
            opt_w = [np.ones(int(valid.sum()))]
            # guesses: the cover's sets S meeting T⁺, the guessed knowledge state S ∩ T⁺
            gi = np.flatnonzero(~valid)
            n_cont = len(opt_b[0])
            g_b = np.zeros(0, dtype=np.int64)
            g_q = np.zeros(0)
            g_bits = np.zeros((0, ks.n_words), dtype=Tp.dtype)
            if len(gi):
                Tg = Tp[gi]
                Tm = ks.unpack(Tg)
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
                        f"task {task.name!r}: {what} "
                        f"{{{','.join(ks.names(Tp[j:j + 1])[0])}}}"
                        + (" has a guaranteed plan" if self.single else "")
                        + ", so no guess can succeed (the task is not non-deterministically "
                        "connected there, thesis §3.2.7)")
                M = max(M, int(cnt.max()))
                gb, gs = np.nonzero(inter)
                g_bits = self.set_bits[gs] & Tg[gb]
                ipost = _lookup(post_keys_s, keys_of(g_bits), post_sort)
                ok = ipost >= 0
                ok[ok] = po[ipost[ok]] <= self.set_lab[gs[ok]]
                if not ok.all():
                    # a subset of a guaranteed set has a plan no longer than the set's
                    # (applicability and projections are monotone), so this is a safety net:
                    # guess S's own posterior S ∩ Ξ⁻¹(σ) ⊇ S ∩ T⁺ instead (ours)
                    bad = ~ok
                    fpost = _lookup(sense_key, self.set_prior[gs[bad]] * nr + r[gi[gb[bad]]],
                                    g.sense_post)
                    fpost[self.set_prior[gs[bad]] < 0] = -1
                    ipost[bad] = fpost
                    g_bits[bad] = np.where((fpost >= 0)[:, None], g.posts[np.maximum(fpost, 0)],
                                           g_bits[bad])
                    n_fallback += int(bad.sum())
                tot = np.bincount(gb, weights=self.set_w[gs], minlength=len(gi))
                opt_b.append(gi[gb])
                opt_post.append(ipost)
                opt_w.append(self.set_w[gs] / tot[gb])
                got = ipost >= 0
                if got.any():
                    k = max(k, int(po[ipost[got]].max()))
                g_b, g_q = gb, self.set_w[gs]
            ob = np.concatenate(opt_b)
            opost = np.concatenate(opt_post)
            ow = np.concatenate(opt_w)
            have = opost >= 0
            opost_c = np.maximum(opost, 0)
            oa = np.where(have, pa[opost_c], 0)
            have &= oa >= 0
            oa = np.maximum(oa, 0)
            nextQ = _lookup(act_key, opost_c * na + oa, g.act_prior)
            # the guessed action must apply at every state of the true knowledge state
            app = have.copy()
            for a in range(na):
                sel = app & (oa == a)
                if sel.any():
                    app[sel] = ks.applicable(Tp[ob[sel]], a)
            if len(gi):  # least chance of a right guess at each re-guess row, after any drop
                kept = app[n_cont:]
                need = ks.unpack(Tp[gi]) & ~goal[None, :]
                tot_k = np.bincount(g_b[kept], weights=g_q[kept], minlength=len(gi))
                if self.single:
                    # distinct singletons of weight 1: every non-goal state is guessed with
                    # chance 1 / (kept guesses) when each has a kept guess, else never
                    inv = np.where(tot_k == need.sum(axis=1), tot_k, np.inf)
                else:
                    om = ks.unpack(g_bits[kept]) & ~goal[None, :]
                    cov = np.zeros((len(gi), n))
                    np.add.at(cov, g_b[kept], om * g_q[kept][:, None])
                    least = np.where(need, cov, np.inf).min(axis=1)
                    inv = np.where(least > 0, tot_k / np.where(least > 0, least, 1.0), np.inf)
                tau = max(tau, float(inv.max()))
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
            if self.max_states is not None and len(mode_in) > self.max_states:
                raise ParameterError(
                    f"guessing strategy of task {task.name!r}: more than "
                    f"max_states={self.max_states} modes")
        nm = len(mode_in)
        rows = np.concatenate(ent_mode) * nr + np.concatenate(ent_read)
        cols = np.concatenate(ent_act) * nm + np.concatenate(ent_next)
        table = sp.csr_array((np.concatenate(ent_w), (rows, cols)), shape=(nm * nr, na * nm))
        mT = np.concatenate(mode_T)
        mQ = np.concatenate(mode_Q)
        labels = None
        if nm <= 20_000:
            tn = ks.names(T_all)
            uq = np.unique(mQ[mQ >= 0])  # name only the guessed priors the modes use
            qn = dict(zip(uq.tolist(), g.space.names(g.priors[uq]))) if len(uq) else {}
            labels = tuple("T={" + ",".join(tn[int(t)]) + "};guess="
                           + ("-" if q < 0 else "{" + ",".join(qn[int(q)]) + "}")
                           for t, q in zip(mT, mQ))
        kind = "multiguess" if multi else "guess"
        strat = FiniteMemoryStrategy(kind, "reading", nm, nr, na, table, 0, labels)
        if multi:
            bound = float(max(L_g, M * k))
        elif self.single:
            bound = float(M * k) if M else float(k)
        else:
            bound = float(k) * tau if M else float(k)
        decisions: list[dict[str, Any]] = []
        if dec_keys:
            dk = np.concatenate(dec_keys)
            _, first = np.unique(dk, return_index=True)
            first = np.sort(first)[:1000]
            db = np.concatenate(dec_bits)[first]
            di = np.concatenate(dec_info)[first]
            for nm_, (sure_, lg, lq) in zip(ks.names(db), di):
                decisions.append({
                    "knowledge": list(nm_), "entry": "guarantee" if sure_ else "guess",
                    "guaranteed_label": float(lg), "guess_bound": float(lq)})
        flippable = np.zeros((0, ks.n_words), dtype=ks.goal_bits.dtype)
        if flip_bits:
            fb_all = np.concatenate(flip_bits)
            _, first = np.unique(keys_of(fb_all), return_index=True)
            flippable = fb_all[np.sort(first)]
        info = GuessingInfo(M, k, bound, nm, L_g, tuple(decisions), cover=self.cover_name,
                            tau=tau if M else 0.0, n_fallback=n_fallback)
        names = task.state_names
        if self.single:
            tab = [{"guess": names[int(x)], "plan_steps": float(po[self.x_post[x]]),
                    "first_action": task.action_names[int(pa[self.x_post[x]])]}
                   for x in np.flatnonzero(self.x_ok)]
        else:
            wsum = float(self.set_w.sum())
            tab = [{"guess": list(nm_), "weight": float(w) / wsum, "plan_steps": float(lab)}
                   for nm_, w, lab in zip(ks.names(self.set_bits), self.set_w, self.set_lab)]
        return _Built(strat, info, tab, flippable)


@dataclass(frozen=True)
class _Score:
    value: float
    lower: float
    upper: float


def _improve_table(task: Task, gs: _Guesser, cands: list[tuple[str, _Built]],
                   plain: _Built | None, *, max_states: int | None, tol: float,
                   budget: int) -> tuple[_Built, InducedModel]:
    """The exact improvement stage of the multi-guess table (ours; see :func:`plan_guessing`)."""
    memo: dict[tuple[str, float | None, frozenset[bytes]],
               tuple[_Built, InducedModel, _Score] | None] = {}
    n_eval = 0

    def run(rule: str, thr: float | None, flips: frozenset[bytes],
            built: _Built | None = None) -> tuple[_Built, InducedModel, _Score] | None:
        nonlocal n_eval
        key = (rule, thr, flips)
        if key in memo:
            return memo[key]
        n_eval += 1
        try:
            b = built if built is not None else gs.build(rule=rule, threshold=thr, flips=flips)
            ind = induce_product(task, b.strategy, max_states=max_states)
            es = expected_steps(ind, adversary="worst", tol=tol)
        except (ParameterError, ConvergenceError, StateLimitError):
            memo[key] = None
            return None
        start = np.asarray(ind.start, bool)
        out = (b, ind, _Score(float(es.start), float(es.lower[start].max()),
                              float(es.upper[start].max())))
        memo[key] = out
        return out

    specs: list[tuple[str, str, float | None, _Built | None]] = []
    for name, cb in cands:
        specs.append((name, "bounds" if name == "bounds" else "threshold",
                      None if name == "bounds" else (plain.info.bound if plain else None), cb))
    specs.append(("all-guarantee", "threshold", float("inf"), None))
    if plain is not None:
        specs.append(("all-guess", "guess", None, None))
    scored: list[tuple[str, str, float | None, tuple[_Built, InducedModel, _Score]]] = []
    cand_rec: list[dict[str, Any]] = []
    for name, rule, thr, sb in specs:
        res = run(rule, thr, frozenset(), sb)
        if res is None:
            continue
        scored.append((name, rule, thr, res))
        cand_rec.append({"table": name, "bound": res[0].info.bound,
                         "expected_steps_worst": res[2].value})
    if not scored:  # pragma: no cover - the bounds table always builds when multi succeeded
        raise ParameterError(f"task {task.name!r}: no multi-guess table could be evaluated")
    name0, rule, thr, cur = min(scored, key=lambda s: (s[3][2].value, s[3][0].info.bound))
    flips: frozenset[bytes] = frozenset()
    stopped = "local optimum"
    while True:
        improved = False
        for row in cur[0].flippable:
            trial = flips ^ {row.tobytes()}
            if (rule, thr, trial) in memo:
                continue
            if n_eval >= budget:
                stopped = "evaluation budget"
                break
            res = run(rule, thr, trial)
            if res is None:
                continue
            s_new, s_cur = res[2], cur[2]
            if s_new.upper < s_cur.lower or (not np.isfinite(s_cur.value)
                                             and np.isfinite(s_new.value)):
                cur, flips, improved = res, trial, True
                break
        if not improved:
            break
    built, ind, sc = cur
    ks = gs.ks
    flipped = [list(nm) for nm in ks.names(np.frombuffer(b"".join(sorted(flips)),
                                                         dtype=ks.goal_bits.dtype)
                                           .reshape(len(flips), ks.n_words))] if flips else []
    selection = {
        "chosen_by": "exact evaluation",
        "rule": "ours: from the best candidate table by exact worst-case expected steps, flip "
                "guarantee <-> guess at one decision point at a time; accept a flip only when "
                "the certified upper end of the new figure is below the certified lower end of "
                "the current one",
        "start_table": name0, "start_rule": rule, "threshold": thr,
        "candidates": cand_rec, "n_evaluations": n_eval,
        "max_evaluations": budget, "flipped": flipped, "stopped": stopped,
        "expected_steps_worst": sc.value, "certified": [sc.lower, sc.upper],
    }
    return _Built(built.strategy, replace(built.info, selection=selection), built.table,
                  built.flippable), ind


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


def _belief_plan_record(task: Task, *, max_states: int | None, tol: float) -> Plan:
    """:func:`jostle.planning.belief.plan_belief` as a :class:`Plan` (planner bound: its value)."""
    from jostle.planning.belief import plan_belief

    # dense belief rows: the exploration is capped at 10^5 beliefs whatever the product limit
    bp = plan_belief(task, max_beliefs=min(max_states or 100_000, 100_000), tol=tol)
    if not bp.exists or bp.strategy is None:
        return Plan(task, "belief", False, None, float("inf"), None, [])
    return Plan(task, "belief", True, bp.strategy, bp.value, bp.figures, bp.table(limit=1000),
                induced=bp.induced, belief={"value": bp.value, "prior_expected": bp.prior_expected,
                                            "n_beliefs": bp.n_beliefs, "prior": "uniform on K0"})


def make_plan(task: Task, kind: str, *, max_states: int | None = None, tol: float = 1e-9,
              weights: dict[str, object] | None = None) -> Plan:
    """Build the plan of the given kind and its figures (the ``jostle plan`` entry point).

    Parameters
    ----------
    task : Task
    kind : one of :data:`PLAN_KINDS`
        ``multiguess`` is the augmented table improved by exact evaluation
        (``plan_guessing(multi=True, improve=True)``); ``cover`` runs the best budgeted SELECT
        cover (:func:`jostle.planning.select.plan_cover_guessing`, ``"lp-budget"``); ``belief``
        is the Bayes-optimal plan over beliefs from the uniform prior on K0
        (:func:`jostle.planning.belief.plan_belief`; tasks without adversary choices only).
    max_states : int, optional
        Limit on knowledge states / product states.
    tol : float
        Certified relative tolerance of the expected steps.
    weights : dict, optional
        ``kind="uniform"`` only: action weights for weighted random action selection.

    Returns
    -------
    Plan
        For ``"guaranteed"`` without a strategy: ``exists=False``, no figures, and the blocking
        knowledge states.
    """
    check_choice("strategy", kind, PLAN_KINDS)
    if weights is not None and kind != "uniform":
        raise ParameterError(f"weights apply to strategy 'uniform' (random action selection), "
                             f"not to {kind!r}")
    if kind == "uniform":
        return plan_uniform(task, tol=tol, weights=weights)
    if kind == "guess":
        return plan_guessing(task, max_states=max_states, tol=tol)
    if kind == "multiguess":
        return plan_guessing(task, max_states=max_states, tol=tol, multi=True, improve=True)
    if kind == "cover":
        from jostle.planning.select import plan_cover_guessing

        p = plan_cover_guessing(task, "lp-budget", max_states=max_states, tol=tol)
        return dataclasses.replace(p, kind="cover")
    if kind == "belief":
        return _belief_plan_record(task, max_states=max_states, tol=tol)
    if kind == "optimal":
        return plan_optimal(task, tol=tol)
    if kind == "feedback":
        return plan_feedback_loop(task, tol=tol)
    return _guaranteed_plan_record(task, max_states=max_states, tol=tol)
