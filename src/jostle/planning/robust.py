"""Robust optimal strategies on interval tasks: min over actions, max over the sets (issue 17).

A task whose rows carry ambiguity sets (:mod:`jostle.model.ambiguity`, rows parallel to
``task.model``'s rows, as :func:`jostle.learn.learn_task` gives them) is a robust MDP: the robot
picks an action knowing the state, the adversary a row of (state, action) and any distribution
inside that row's set, at every visit.  :func:`plan_robust_min_expected` finds the strategy with
the least worst-case expected steps,

``v(x) = 1 + min_a max_{rows r of (x, a)} max_{p in set_r} p . v``,

the interval counterpart of :func:`jostle.planning.optimal.plan_min_expected`:

1. the robot's almost-sure region W (a greatest fixpoint): an action is *safe* when no member of
   any of its rows' sets puts mass outside W, and W keeps the states from which safe actions
   force a positive-probability step towards the goal (every member of every row of the action
   puts mass on the attractor built so far);
2. strategy improvement from uniform choice among the safe actions (proper against every
   adversary on W), each strategy evaluated by the certified interval engine
   (:func:`jostle.analysis.interval.interval_expected_steps`, worst case), a state switching to
   the greedy action only on a strict gain;
3. a certificate for the optimum itself: the Bellman operator ``T`` of the game is monotone and
   ``T(a v) = 1 + a (T v - 1)``, so ``rho- = max(v - T v, 0)`` gives ``v* >= v / (1 + rho-)``
   (value iteration of a stochastic shortest path game converges from any start when the robot
   has a proper strategy and improper ones cost infinity: Patek and Bertsekas 1999), while the
   final strategy's certified worst case bounds ``v*`` from above.

Reads the true state (``information="state"``): on a task with imperfect sensing the plan solves
the perfect-information relaxation and says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle.analysis.interval import IntervalModel, interval_expected_steps
from jostle.errors import ConvergenceError, ModelValidationError
from jostle.induced import induce
from jostle.model.ambiguity import IntervalSet, L1BallSet, row_expectation
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning.optimal import region_fixpoint
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["RobustMinExpected", "plan_robust_min_expected", "robust_almost_sure_region"]


def _check_sets(task: Task, ambiguity: IntervalSet | L1BallSet) -> None:
    m = task.model
    if ambiguity.n_rows != m.n_rows or ambiguity.n_states != m.n_states:
        raise ModelValidationError(
            f"ambiguity set has {ambiguity.n_rows} rows over {ambiguity.n_states} states; "
            f"expected the task's {m.n_rows} rows over {m.n_states} states")


def _real_pairs(task: Task) -> tuple[np.ndarray, np.ndarray]:
    m = task.model
    goal = np.asarray(task.goal, bool)
    return (m.pair_action != STAY_ACTION) & ~goal[m.pair_state], m.pair_state


def robust_almost_sure_region(task: Task, ambiguity: IntervalSet | L1BallSet
                              ) -> tuple[np.ndarray, np.ndarray]:
    """The robot's almost-sure region W against every member of the sets, and its safe pairs.

    Parameters
    ----------
    task : Task
    ambiguity : IntervalSet or L1BallSet
        Rows parallel to ``task.model``'s rows.

    Returns
    -------
    W : ndarray of bool, shape (n_states,)
        States from which some strategy reaches the goal with probability 1 against every
        adversary (goal states included).
    safe : ndarray of bool, shape (n_pairs,)
        Non-goal pairs at states of W none of whose rows' members can leave W.

    Raises
    ------
    ModelValidationError
        When the sets are not parallel to the task's rows.
    """
    _check_sets(task, ambiguity)
    m = task.model
    goal = np.asarray(task.goal, bool)
    real, ps = _real_pairs(task)
    may = ambiguity.possible_within(np.ones(m.n_states, dtype=bool))  # some member's positives
    rp = ambiguity.row_ptr[:-1]
    return region_fixpoint(
        goal, real, ps, m.pair_ptr,
        # a row may leave W when some member puts mass outside it
        leaves=lambda W: np.add.reduceat((may & ~W[ambiguity.succ]).astype(np.float64), rp) > 0,
        # every member gives A positive mass: no member lies within the rest
        reaches=lambda A: ~ambiguity.feasible_within(~A))


@dataclass(frozen=True, eq=False)
class RobustMinExpected:
    """Least worst-case expected steps over the ambiguity sets, under perfect information.

    Attributes
    ----------
    values : ndarray of float64, shape (n_states,)
        The final strategy's certified worst-case expected steps (``inf`` outside W).
    lower, upper : ndarray of float64, shape (n_states,)
        A bracket of the optimal value ``v*``: ``lower <= v* <= upper``.
    strategy : StationaryStrategy
        Deterministic on W, uniform over the real actions elsewhere.
    n_iter : int
        Strategy-improvement steps.
    residual : float
        ``max_x |v(x) - (1 + min_a max_r max_p p . v)|`` over the finite non-goal states.
    converged : bool
        ``upper - lower <= tol * max(1, lower)`` on every finite state.
    tol : float
    start_mask : ndarray of bool
    state_names, action_names : tuple of str
    perfect_information_relaxation : bool
        True when the task's sensor is not perfect.
    """

    values: np.ndarray = field(repr=False)
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    strategy: StationaryStrategy = field(repr=False)
    n_iter: int
    residual: float
    converged: bool
    tol: float
    start_mask: np.ndarray = field(repr=False)
    state_names: tuple[str, ...] = field(repr=False)
    perfect_information_relaxation: bool
    action_names: tuple[str, ...] = field(default=(), repr=False)

    @property
    def start(self) -> float:
        """Largest value over the start knowledge state (the adversary picks the start)."""
        return float(self.values[self.start_mask].max())

    @property
    def start_bracket(self) -> tuple[float, float]:
        """``(lower, upper)`` of the optimum's largest value over the start knowledge state."""
        return (float(self.lower[self.start_mask].max()),
                float(self.upper[self.start_mask].max()))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (values, bracket and the chosen action per state)."""
        t = sp.csr_array(self.strategy.table)
        names = self.state_names
        acts: dict[str, Any] = {}
        for i, s in enumerate(names):
            cols = t.indices[t.indptr[i]:t.indptr[i + 1]]
            acts[s] = [self.action_names[c] if self.action_names else int(c) for c in cols]
        return {"method": "robust strategy improvement", "n_iter": self.n_iter,
                "residual": self.residual, "converged": self.converged, "tol": self.tol,
                "start": self.start, "start_bracket": list(self.start_bracket),
                "perfect_information_relaxation": self.perfect_information_relaxation,
                "values": dict(zip(names, self.values.tolist(), strict=True)),
                "lower": dict(zip(names, self.lower.tolist(), strict=True)),
                "upper": dict(zip(names, self.upper.tolist(), strict=True)),
                "actions": acts}


def _pair_values(task: Task, ambiguity: IntervalSet | L1BallSet, v: np.ndarray,
                 safe: np.ndarray) -> np.ndarray:
    """``max_r max_p p . v`` per pair (``inf`` for unsafe pairs and rows reaching inf)."""
    m = task.model
    probs = ambiguity.extreme(v, maximize=True)
    q = row_expectation(ambiguity, probs, v)
    pv = np.maximum.reduceat(q, m.pair_ptr[:-1].astype(np.int64))
    return np.where(safe, pv, np.inf)


def plan_robust_min_expected(task: Task, ambiguity: IntervalSet | L1BallSet, *,
                             tol: float = 1e-9, max_iter: int = 200) -> RobustMinExpected:
    """The strategy minimising the worst-case expected steps over the ambiguity sets.

    Parameters
    ----------
    task : Task
    ambiguity : IntervalSet or L1BallSet
        Rows parallel to ``task.model``'s rows (goal and dead-end stay rows included).
    tol : float
        Relative gain below which a state does not switch, the evaluations' tolerance, and the
        certified relative gap required of ``[lower, upper]``.
    max_iter : int
        Limit on strategy-improvement steps.

    Returns
    -------
    RobustMinExpected

    Raises
    ------
    ModelValidationError
        When the sets are not parallel to the task's rows.
    ConvergenceError
        When strategy improvement does not stop within ``max_iter`` steps.

    Notes
    -----
    See the module docstring: W and the safe actions first, strategy improvement evaluated by
    :func:`~jostle.analysis.interval.interval_expected_steps` (``adversary="worst"``), and the
    bracket ``[min(v_lower, v / (1 + rho-)), v_upper]`` of the optimum from the game's Bellman
    residual.  Values fall monotonically: the greedy strategy's worst case is at most the
    current one's (unit step costs make every adversary against it proper).

    Examples
    --------
    >>> import numpy as np
    >>> import jostle.tasks
    >>> task = jostle.tasks.three_state(probabilistic=True)
    >>> m = task.model
    >>> wide = IntervalSet(m.n_states, m.row_ptr, m.succ, np.maximum(m.prob - 0.1, 0),
    ...                    np.minimum(m.prob + 0.1, 1))
    >>> r = plan_robust_min_expected(task, wide)
    >>> r.values.tolist()
    [1.0, 1.0, 0.0]
    """
    _check_sets(task, ambiguity)
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    W, safe = robust_almost_sure_region(task, ambiguity)
    real, ps = _real_pairs(task)
    use = np.where(W[ps], safe, real)
    act = m.pair_action.astype(np.int64)
    cnt = np.bincount(ps[use], minlength=n)
    w = np.where(use, 1.0 / np.maximum(cnt[ps], 1), 0.0)
    table = sp.csr_array((w[use], (ps[use], act[use])), shape=(n, m.n_actions))

    def evaluate(tab: sp.csr_array) -> tuple[StationaryStrategy, Any]:
        st = StationaryStrategy("robust-optimal", "state", tab)
        return st, interval_expected_steps(IntervalModel(induce(task, st), ambiguity),
                                           adversary="worst", tol=tol)

    strat, res = evaluate(table)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        v = res.values
        pv = _pair_values(task, ambiguity, v, safe)
        # greedy pair per state: the smallest worst-case continuation (first on ties)
        order = np.lexsort((np.arange(m.n_pairs), pv, ps))
        first = np.ones(m.n_pairs, dtype=bool)
        first[1:] = ps[order][1:] != ps[order][:-1]
        best_pair = order[first]
        bstate = ps[best_pair]
        fin_b = np.isfinite(pv[best_pair]) & np.isfinite(v[bstate]) & W[bstate]
        cur = np.where(fin_b, v[bstate], 1.0)
        gain = np.where(fin_b, cur - 1.0 - np.where(fin_b, pv[best_pair], 0.0), 0.0)
        switch = fin_b & (gain > tol * np.maximum(1.0, cur))
        if not switch.any():
            break
        lil = table.tolil()
        for s, p in zip(bstate[switch], best_pair[switch], strict=True):  # switched states only
            lil.rows[int(s)] = [int(act[p])]
            lil.data[int(s)] = [1.0]
        table = sp.csr_array(lil.tocsr())
        strat, res = evaluate(table)
    else:
        raise ConvergenceError(f"robust strategy improvement did not stop in {max_iter} steps",
                               n_iter=max_iter, gap=float("inf"), tol=tol)
    v = res.values
    fin = np.isfinite(v) & ~goal
    pv = _pair_values(task, ambiguity, v, safe)
    bestv = np.full(n, np.inf)
    np.minimum.at(bestv, ps, pv)
    tv = np.where(goal, 0.0, 1.0 + bestv)
    d = tv[fin] - v[fin]
    residual = float(np.abs(d).max()) if fin.any() else 0.0
    rm = max(float(-d.min()), 0.0) if fin.any() else 0.0
    lower = res.lower.copy()
    lower[fin] = np.minimum(res.lower[fin], v[fin] / (1.0 + rm))
    upper = res.upper.copy()
    gap = float(((upper[fin] - lower[fin]) / np.maximum(1.0, lower[fin])).max()) if fin.any() else 0.0
    sensor = task.sensor
    relax = sensor is not None and sensor.kind != "perfect"
    return RobustMinExpected(v, lower, upper, strat, it, residual, gap <= tol, tol,
                             np.asarray(task.start, bool), task.state_names, relax,
                             tuple(task.action_names))
