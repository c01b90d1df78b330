"""Optimal probabilistic strategies under perfect information (thesis §3.2.3, §3.12.1).

Two planners for the game in which the robot picks an action knowing the state, the adversary a
row of (state, action), and chance the successor:

* :func:`plan_min_expected`: minimal worst-case expected steps (a stochastic shortest path game).
  First the robot's almost-sure region W is computed as a greatest fixed point (actions are *safe*
  when every row stays in W; W keeps the states that can force a positive-probability path to the
  goal with safe actions).  Starting from uniform choice among the safe actions (proper on W),
  strategy improvement switches a state to the greedy action ``argmin_a max_rows E[v(x')]`` only
  on a strict gain; each strategy is evaluated by the analysis engine
  (:func:`jostle.analysis.expected.expected_steps`, certified).  Improving on a proper strategy
  keeps it proper (unit step costs bound the expected steps of every adversary by the previous
  value), so the values fall monotonically to the optimum; the result records the final
  Bellman residual as a certificate.
* :func:`plan_max_within`: the time-dependent strategy maximising the worst-case probability of
  success within k steps, ``F_t(x) = max_a min_rows E[F_{t-1}(x')]``, exported as a
  :class:`~jostle.strategy.finite.FiniteMemoryStrategy` whose mode is the number of steps left.

Both read the true state (``information="state"``): on a task with imperfect sensing they solve the
perfect-information relaxation, whose values bound every strategy's from below (resp. above);
the plan says so.  Optimal strategies here are deterministic: with the probabilities known,
randomization buys nothing (thesis-ch1.txt L1283-1287).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_int, check_real
from jostle.analysis.expected import expected_steps
from jostle.errors import ConvergenceError, ParameterError
from jostle.induced import InducedModel, induce
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["MaxWithin", "MinExpected", "almost_sure_region", "plan_max_within",
           "plan_min_expected", "region_fixpoint"]


def _pair_tables(task: Task) -> tuple[np.ndarray, np.ndarray]:
    m = task.model
    goal = np.asarray(task.goal, bool)
    real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
    return real, m.pair_state


def almost_sure_region(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """The robot's almost-sure winning region W and the safe pairs (perfect information).

    Returns
    -------
    W : ndarray of bool, shape (n_states,)
    safe : ndarray of bool, shape (n_pairs,)
        Pairs at states of W all of whose rows stay in W (goal states count as in W).
    """
    m = task.model
    real, ps = _pair_tables(task)
    return region_fixpoint(
        np.asarray(task.goal, bool), real, ps, m.pair_ptr,
        leaves=lambda W: (m.rows @ (~W).astype(np.float64)) > 0,
        reaches=lambda A: (m.rows @ A.astype(np.float64)) > 0,
        attractor=_compiled_attractor(task))


def region_fixpoint(goal: np.ndarray, real: np.ndarray, ps: np.ndarray, pair_ptr: np.ndarray, *,
                    leaves: Any, reaches: Any, attractor: Any = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The almost-sure region W (a greatest fixpoint) around a positive-probability attractor.

    ``leaves(W)`` says per row whether it may leave W and ``reaches(A)`` whether it surely gives
    A positive probability (point rows here; every member of an ambiguity set in
    :func:`jostle.planning.robust.robust_almost_sure_region`).  Pairs are *safe* at states of W
    when they are real and no row leaves W; W keeps the states from which safe pairs force a
    positive-probability path to the goal (``attractor(goal, W, safe)`` computes that attractor
    in one pass when given, else it is iterated here), until W is stable.
    """
    ptr = pair_ptr[:-1].astype(np.int64)
    W = np.ones(len(goal), dtype=bool)
    while True:
        leave = np.maximum.reduceat(leaves(W).astype(np.float64), ptr)
        safe = real & (leave < 0.5) & W[ps]
        if attractor is not None:  # the same attractor by one linear-time work-list pass
            A = attractor(goal, W, safe)
        else:  # positive-probability attractor of the goal with safe actions
            A = goal.copy()
            while True:
                allrows = np.minimum.reduceat(reaches(A).astype(np.float64), ptr)
                good = safe & (allrows > 0.5)
                newA = A.copy()
                newA[ps[good]] = True
                if (newA == A).all():
                    break
                A = newA
        if (A == W).all():
            return W, safe
        W = A


@dataclass(frozen=True, eq=False)
class MinExpected:
    """Minimal worst-case expected steps under perfect information.

    Attributes
    ----------
    values : ndarray of float64
        Optimal worst-case expected steps per state (``inf`` outside the almost-sure region).
    strategy : StationaryStrategy
        Deterministic on the almost-sure region.
    n_iter : int
        Strategy-improvement steps.
    residual : float
        ``max_x (v(x) - (1 + min_a max_rows E[v]))`` over the finite non-goal states (a certificate
        of optimality: no action improves by more than this).
    perfect_information_relaxation : bool
        True when the task's sensor is not perfect.
    """

    values: np.ndarray = field(repr=False)
    strategy: StationaryStrategy = field(repr=False)
    n_iter: int
    residual: float
    perfect_information_relaxation: bool


def plan_min_expected(task: Task, *, tol: float = 1e-9, max_iter: int = 200) -> MinExpected:
    """Minimal worst-case expected steps by strategy improvement (see module notes).

    Parameters
    ----------
    task : Task
    tol : float
        Relative gain below which a switch is not made; also the analysis tolerance.
    max_iter : int
        Limit on improvement steps.

    Raises
    ------
    ConvergenceError
        When strategy improvement does not stop within ``max_iter``.

    Examples
    --------
    >>> import jostle.tasks
    >>> r = plan_min_expected(jostle.tasks.three_state(probabilistic=True))
    >>> r.values.tolist()   # A1 at s1, A2 at s2: one step (perfect information)
    [1.0, 1.0, 0.0]
    """
    check_real("tol", tol, positive=True)
    check_int("max_iter", max_iter, minimum=0)
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    real, ps = _pair_tables(task)
    if m.n_rows == m.n_pairs:  # one row per action: the certified best case of its choices
        v, strat, res = _plan_one_level(task, tol, real)
        sensor = task.sensor
        return MinExpected(v, strat, 0, res, sensor is None or sensor.kind != "perfect")
    else:
        W, safe = almost_sure_region(task)
        use = np.where(W[ps], safe, real)
        v, strat, it = _improve(task, W, safe, use, _uniform_weights(ps, use, n), tol=tol,
                                max_iter=max_iter)
    res = _residual(m, v, np.isfinite(v) & ~goal, safe)
    sensor = task.sensor
    relax = sensor is None or sensor.kind != "perfect"
    return MinExpected(v, strat, it, res, relax)


def _plan_one_level(task: Task, tol: float, real: np.ndarray
                    ) -> tuple[np.ndarray, StationaryStrategy, float]:
    """The optimum when every action has one row: the certified best case of a model whose
    choices are the robot's actions.

    With one row per (state, action) no adversary is left, and ``min_a E[v]`` is the best case
    of the induced model whose adversary picks among the state's actions as rows
    (:func:`_pooled`): :func:`jostle.analysis.expected.expected_steps` with ``adversary="best"``
    returns the values, their certified bracket and a minimising policy.  That policy, as a
    deterministic strategy, is the plan: its value lies in the same bracket (the best case's
    upper bound is the value bound of the evaluated, proper policy,
    :func:`jostle.analysis._policy.bracket`), so no further evaluation is needed.  Before, the
    planner solved the game uncertified as a warm start, then evaluated the greedy strategy as
    a chain: about twice the best case's time.  (The actions as sensor choices instead, one
    pair each, gave the same values more slowly: elevators.a-11-9 63 against 35 ms.)
    The almost-sure region W is where the value is finite (the Pmax = 1 set).  Returns the
    values, the strategy and the largest Bellman residual ``v - (1 + min_a E[v])`` on W off
    the goal, over the safe actions (those whose row stays in W), or 0 where none is positive.

    The strategy's table is built by :func:`_table`, canonical by construction (one entry per
    state of W off the goal, weight 1; elsewhere uniform over the state's real actions, in
    action order), and so is not validated again: the validation and a NumPy residual were a
    tenth of the plan's time (firewire_dl.3-200: 1.2 of 3.7 ms).  The residual is the one the best
    case's certificate
    measured on these same values (:attr:`ExpectedSteps.residual`, at least 0): its greedy pass
    over the pooled rows is this residual's pass, which the planner ran a second time before
    (0.04-0.55 ms a plan on the QVBS models, eajs.2-100-5 the most); elsewhere one compiled
    greedy pass where the kernels run, else NumPy.
    """
    from jostle.analysis import _kernels, _topo

    m = task.model
    goal = np.asarray(task.goal, bool)
    ps = m.pair_state
    pooled = _pooled(task)
    res = expected_steps(pooled, adversary="best", tol=tol)
    v = res.values
    W = np.isfinite(v)
    F = W & ~goal
    compiled = _topo.use_kernels(pooled)
    table = _table(m, F, W, real, res.policy.row_choice, compiled=compiled)
    strat = StationaryStrategy._canonical("optimal", "state", table)
    if not F.any():
        return v, strat, 0.0
    if res.residual is not None:  # the certificate's greedy pass measured these values
        return v, strat, float(res.residual[1])
    if compiled:  # v - (1 + best) = -(1 + best - v): the greedy residuals
        _, _, _, _, _, r, _ = _kernels.greedy_residuals(pooled, F, v, 1.0, maximize=False)
        return v, strat, max(0.0, float(np.max(-r[F])))
    safe = real & W[ps] & ~((m.rows @ (~W).astype(np.float64)) > 0)  # one row per pair
    return v, strat, max(0.0, _residual(m, v, F, safe))


def _table(m: Any, F: np.ndarray, W: np.ndarray, real: np.ndarray, chosen: np.ndarray, *,
           compiled: bool) -> sp.csr_array:
    """The plan's strategy table: at F the chosen pair's action (a pooled row is a pair: one
    row per action), weight 1; off W uniform among the real actions (outside the goal, where
    none is real); no entry at the goal (its pairs are not real) nor at any state of W off F
    (none: W \\ F is the goal).  Canonical CSR by construction, in action order.  ``compiled``:
    the same arrays in one pass (:func:`jostle.analysis._kernels_table.strategy_table`)."""
    n = m.n_states
    if compiled:
        from jostle.analysis._kernels import ro
        from jostle.analysis._kernels_table import strategy_table

        i64, b = np.int64, np.bool_  # read-only, fixed types: the one signature warmed
        ptr, idx, wk = strategy_table(ro(F, b), ro(~W, b), ro(real, b), ro(m.state_ptr, i64),
                                      ro(m.pair_action, i64), ro(chosen, i64))
    else:
        ps = m.pair_state
        act = m.pair_action.astype(np.int64)
        off = ~W[ps]
        keep = real & off
        keep[chosen[F]] = True
        ps_k = ps[keep]
        cnt = np.bincount(ps_k, minlength=n)
        wk = np.ones(len(ps_k))
        off_k = off[keep]
        if off_k.any():
            wk[off_k] = 1.0 / cnt[ps_k[off_k]]
        ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(cnt, out=ptr[1:])
        idx = act[keep]
    return sp.csr_array((wk, idx, ptr), shape=(n, m.n_actions))


def _residual(m: Any, v: np.ndarray, fin: np.ndarray, safe: np.ndarray) -> float:
    """The largest ``v - (1 + min over safe pairs of max over rows of E[v])`` on ``fin``."""
    vv = np.where(np.isfinite(v), v, 0.0)
    q = m.rows @ vv
    pv = np.where(safe, np.maximum.reduceat(q, m.pair_ptr[:-1].astype(np.int64)), np.inf)
    bestv = np.minimum.reduceat(pv, m.state_ptr[:-1])  # pairs lie state by state, >= 1 each
    return float(np.max(v[fin] - (1.0 + bestv[fin]))) if fin.any() else 0.0


def _pooled(task: Task) -> InducedModel:
    """The induced model whose adversary picks among every row of every action of a state
    (:meth:`jostle.model.sparse.SparseModel.rows_pooled`; one sensor choice per state): its
    best case is the robot's optimum when every action has one row."""
    m = task.model.rows_pooled()
    n = m.n_states
    W = sp.csr_array((np.ones(n), np.arange(n), np.arange(n + 1)), shape=(n, n))
    return InducedModel(task, "optimal (the actions as rows)", m, W,
                        np.arange(n + 1, dtype=np.int64), np.asarray(task.goal, bool), task.start)


def _uniform_weights(ps: np.ndarray, use: np.ndarray, n: int) -> np.ndarray:
    """Per pair, ``1 / (pairs in use at its state)`` where in use, else 0."""
    cnt = np.bincount(ps[use], minlength=n)
    return np.where(use, 1.0 / np.maximum(cnt[ps], 1), 0.0)


def _improve(task: Task, W: np.ndarray, safe: np.ndarray, use: np.ndarray, w: np.ndarray, *,
             tol: float, max_iter: int
             ) -> tuple[np.ndarray, StationaryStrategy, int]:
    """Strategy improvement from the warm start's greedy strategy, else from uniform choice
    among the safe actions; each strategy evaluated (certified) by the analysis engine."""
    m = task.model
    n = m.n_states
    ps = m.pair_state
    act = m.pair_action.astype(np.int64)
    v = None
    greedy = _greedy_start(task, W, safe, use)
    if greedy is not None:  # the game solved directly: start improvement from its greedy strategy
        use_g = use & (~W[ps] | greedy)  # one action per state of W; elsewhere as before
        w_g = np.where(use_g, 1.0 / np.maximum(np.bincount(ps[use_g], minlength=n)[ps], 1), 0.0)
        strat = StationaryStrategy("optimal", "state", sp.csr_array(
            (w_g[use_g], (ps[use_g], act[use_g])), shape=(n, m.n_actions)))
        v = expected_steps(induce(task, strat), tol=tol).values
        if not np.isfinite(v[W]).all():  # improper somewhere (a stiff component's rough value)
            v = None
    if v is None:  # uniform choice among the safe actions: proper on W
        table = sp.csr_array((w[use], (ps[use], act[use])), shape=(n, m.n_actions))
        strat = StationaryStrategy("optimal", "state", table)
        v = expected_steps(induce(task, strat), tol=tol).values
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        vv = np.where(np.isfinite(v), v, 0.0)
        q = m.rows @ vv
        # rows that may leave the finite set count as infinite
        leave = (m.rows @ (~np.isfinite(v)).astype(np.float64)) > 0
        q = np.where(leave, np.inf, q)
        pv = np.maximum.reduceat(q, m.pair_ptr[:-1].astype(np.int64))
        pv = np.where(safe, pv, np.inf)
        # greedy pair per state: smallest pv (first on ties)
        order = np.lexsort((np.arange(m.n_pairs), pv, ps))
        first = np.ones(m.n_pairs, dtype=bool)
        first[1:] = ps[order][1:] != ps[order][:-1]
        best_pair = order[first]
        bstate = ps[best_pair]
        fin_b = np.isfinite(pv[best_pair]) & np.isfinite(v[bstate])
        gain = np.where(fin_b, (np.where(fin_b, v[bstate], 0.0) - 1.0)
                        - np.where(fin_b, pv[best_pair], 0.0), 0.0)
        switch = fin_b & (gain > tol * np.maximum(1.0, np.where(fin_b, v[bstate], 1.0))) & W[bstate]
        if not switch.any():
            break
        strat = StationaryStrategy("optimal", "state",
                                   _switch_rows(sp.csr_array(strat.table), bstate[switch],
                                                act[best_pair[switch]]))
        v = expected_steps(induce(task, strat), tol=tol).values
    else:
        raise ConvergenceError(f"strategy improvement did not stop in {max_iter} steps",
                               n_iter=max_iter)
    return v, strat, it


def _switch_rows(table: Any, states: np.ndarray, actions: np.ndarray) -> Any:
    """``table`` (CSR, a row per state) with each of ``states`` now choosing its one action.

    Vectorised (one COO rebuild): the LIL round trip it replaces cost 35 ms per improvement on
    wlan.1-0's 8 625 states, most of the planner's time there.
    """
    n = table.shape[0]
    keep = np.ones(n, dtype=bool)
    keep[states] = False
    lens = np.diff(table.indptr)
    ent = np.repeat(keep, lens)
    rows = np.concatenate([np.repeat(np.arange(n), lens)[ent], np.asarray(states, np.int64)])
    cols = np.concatenate([table.indices[ent], np.asarray(actions, np.int64)])
    data = np.concatenate([table.data[ent], np.ones(len(states))])
    return sp.csr_array((data, (rows, cols)), shape=table.shape)


def _compiled_attractor(task: Task) -> Any:
    """``f(goal, W, safe) -> A``: the safe positive-probability attractor of the goal, compiled.

    A state of W joins when one of its safe actions has every row reaching the set with positive
    probability (rows "any", actions "all", states "any" in
    :func:`jostle.analysis._kernels_qual.attractor`'s levels, each action its own choice).  None
    without the compiled kernels.
    """
    from jostle.analysis._topo import use_kernels_for

    m = task.model
    if not use_kernels_for(len(m.succ)):
        return None
    from jostle.analysis import _kernels, _kernels_qual

    i64 = np.int64
    ro = _kernels.ro  # the structure read-only, the counters writable (kernels.attractor's)
    rt_ptr, rt_idx = _kernels_qual._transpose(m.n_states, ro(m.row_ptr, i64), ro(m.succ, i64))
    rt_ptr, rt_idx = ro(rt_ptr), ro(rt_idx)
    row_pair = ro(m.row_pair, i64)
    ident = np.arange(m.n_pairs + 1, dtype=i64)
    wt_ptr, wt_idx = ro(ident, i64), ro(ident[:-1], i64)
    pair_state = ro(m.pair_state, i64)
    ones_rows = np.ones(m.n_rows, i64)
    pair_need = np.diff(np.asarray(m.pair_ptr, i64))
    st_need = np.ones(m.n_states, i64)
    big = np.iinfo(i64).max
    no_simple = ro(np.zeros(0, i64))  # several choices (actions) per state: the generic levels

    def run(goal: np.ndarray, W: np.ndarray, safe: np.ndarray) -> np.ndarray:
        sc_need = np.where(safe, 1, big).astype(i64)
        inside, _, _, _ = _kernels_qual._attractor(m.n_states, np.array(goal, dtype=np.bool_),
                                                   np.array(W, dtype=np.bool_), rt_ptr, rt_idx,
                                                   row_pair, wt_ptr, wt_idx, pair_state,
                                                   no_simple, ones_rows, pair_need, sc_need,
                                                   st_need)
        return inside
    return run


def _greedy_start(task: Task, W: np.ndarray, safe: np.ndarray, use: np.ndarray
                  ) -> np.ndarray | None:
    """Pairs of the robot's greedy strategy from a direct solve of the game, or None.

    The game ``v = 1 + min_a max_rows E[v]`` on W (safe actions only) is solved by the compiled
    topological engine (:mod:`jostle.analysis._kernels`: components in topological order,
    Gauss-Seidel per component) with the actions as the minimising level.  The greedy actions
    w.r.t. that value form a proper strategy when the Bellman residual is below 1 (an end
    component under them would need a residual of at least 1 on it); strategy improvement then
    starts there and, at the optimum, stops after one certified evaluation.  A component the
    sweeps give up on keeps the rough value they reached; if the greedy strategy then proves
    improper somewhere (an infinite certified value on W), the caller starts from uniform choice
    instead.  This is only a warm start: every reported value comes from the analysis engine.
    None without numba or on small tasks.
    """
    from jostle.analysis._topo import use_kernels_for

    m = task.model
    goal = np.asarray(task.goal, bool)
    F = W & ~goal
    if not F.any() or not use_kernels_for(len(m.succ)):
        return None
    from jostle.analysis import _kernels

    ps = m.pair_state.astype(np.int64)
    pairs = np.flatnonzero(use & F[ps])
    cnt = np.bincount(ps[pairs], minlength=m.n_states)
    if (cnt[F] == 0).any():
        return None
    ro = _kernels.ro  # read-only, as the analysis engine's arrays (one kernel signature)
    arrays = (ro(np.concatenate([[0], np.cumsum(cnt)]), np.int64),
              ro(np.arange(len(pairs) + 1), np.int64), ro(pairs, np.int64),
              ro(np.ones(len(pairs)), np.float64), ro(m.pair_ptr, np.int64),
              ro(m.row_ptr, np.int64), ro(m.succ, np.int64), ro(m.prob, np.float64))
    outside = np.where(W, 0.0, np.inf)
    # a stiff component keeps the value its sweeps reached: a rough warm start is still one.
    # Sweep budget 5e5 state updates per component (measured: with the analysis engine's 5e4
    # the rough values cost elevators.a-11-9 20 strategy improvements, 0.95 s; with 5e5 one,
    # 0.15 s; consensus.4-2 0.15 s against 0.44 s with 1e6).  Sweeps stop on changes below
    # 1e-6 relative (only the greedy actions matter; the evaluation certifies): consensus.2-2's
    # plan 10.9 -> 3.9 ms against an absolute 1e-3 tol, with the same single improvement
    v, _ = _kernels.topological_solve(None, F, 1.0, outside, maximize=False, row_max=True,
                                      stop=0.0, rtol=1e-6, arrays=arrays,
                                      stiff=lambda st, vv: vv, big="none", budget=500_000)
    sc, _, _, _, _ = _kernels.greedy_residual(None, F, v, 1.0, maximize=False, row_max=True,
                                              arrays=arrays)
    chosen = np.zeros(m.n_pairs, dtype=bool)
    chosen[pairs[sc[F]]] = True
    return chosen


@dataclass(frozen=True, eq=False)
class MaxWithin:
    """The time-dependent strategy maximising worst-case P[success within k steps].

    Attributes
    ----------
    horizon : int
    values : ndarray of float64, shape (horizon + 1, n_states)
        ``values[t, x]``: the best worst-case probability of success within t steps from x.
    actions : ndarray of int64, shape (horizon + 1, n_states)
        The action with t steps left (-1 at t = 0, at the goal and where none applies).
    strategy : FiniteMemoryStrategy
        Mode j = j steps left (the initial mode is ``horizon``); mode 0 repeats the one-step
        choice.
    perfect_information_relaxation : bool
    """

    horizon: int
    values: np.ndarray = field(repr=False)
    actions: np.ndarray = field(repr=False)
    strategy: FiniteMemoryStrategy = field(repr=False)
    perfect_information_relaxation: bool


def plan_max_within(task: Task, horizon: int) -> MaxWithin:
    """Backward induction ``F_t(x) = max_a min_rows E[F_{t-1}(x')]`` (perfect information).

    Parameters
    ----------
    task : Task
    horizon : int
        k >= 1.

    Examples
    --------
    >>> import jostle.tasks
    >>> r = plan_max_within(jostle.tasks.random_walk(3, "1/2"), 3)
    >>> [round(float(x), 6) for x in r.values[:, 3]]  # from 3: three steps down
    [0.0, 0.0, 0.0, 0.125]
    """
    if not isinstance(horizon, int) or horizon < 1:
        raise ParameterError(f"horizon={horizon!r}: expected an integer >= 1")
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    real, ps = _pair_tables(task)
    act = m.pair_action.astype(np.int64)
    F = np.zeros((horizon + 1, n))
    A = np.full((horizon + 1, n), -1, dtype=np.int64)
    F[0] = goal
    for t in range(1, horizon + 1):  # loop over the horizon, vectorised over the model
        q = m.rows @ F[t - 1]
        pv = np.minimum.reduceat(q, m.pair_ptr[:-1].astype(np.int64))
        pv = np.where(real, pv, -np.inf)
        order = np.lexsort((np.arange(m.n_pairs), -pv, ps))
        first = np.ones(m.n_pairs, dtype=bool)
        first[1:] = ps[order][1:] != ps[order][:-1]
        bp = order[first]
        ok = np.isfinite(pv[bp])
        F[t] = goal.astype(np.float64)
        F[t, ps[bp][ok]] = np.maximum(pv[bp][ok], 0.0)
        A[t, ps[bp][ok]] = act[bp][ok]
        F[t, goal] = 1.0
    # finite-memory export: mode j = steps left; mode 0 reuses the one-step action
    nm = horizon + 1
    rows, cols = [], []
    for j in range(nm):  # loop over modes (the horizon), vectorised over states
        aj = A[max(j, 1)]
        xs = np.flatnonzero(aj >= 0)
        rows.append(j * n + xs)
        cols.append(aj[xs] * nm + max(j - 1, 0))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    table = sp.csr_array((np.ones(len(r)), (r, c)), shape=(nm * n, m.n_actions * nm))
    strat = FiniteMemoryStrategy(f"max-within-{horizon}", "state", nm, n, m.n_actions, table,
                                 horizon, tuple(f"{j}-left" for j in range(nm)))
    sensor = task.sensor
    relax = sensor is None or sensor.kind != "perfect"
    return MaxWithin(horizon, F, A, strat, relax)
