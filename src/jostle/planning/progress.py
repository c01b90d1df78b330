"""Progress measures and simple feedback loops (thesis §2.5, §3.5-§3.7, §3.12.3).

The expected-progress theorem (thesis-ch1.txt L177-179; statement and proof reconstructed in
thesis-notes.md §3.5-§3.7): for a label ``λ ≥ 0`` vanishing on the goal, if every step from a
non-goal state ``x`` lowers the expected label by at least ``δ > 0`` against every adversary,

    worst over sensor choices of Σ_σ p(σ) Σ_a μ(a | σ) · worst over rows of E[λ(x')]  ≤  λ(x) − δ,

then ``E[T] ≤ λ(x0)/δ ≤ max λ / δ``.  :func:`progress_check` computes the minimum expected velocity
``δ`` of a strategy on the states reachable from K0, the bound, and the analysis engine's exact
worst-case expected time, side by side.  The one-step expectation is one Bellman application of
the induced model (adversary max over rows, the strategy's mixing through ``W``, adversary max over
sensor choices).

:func:`plan_feedback` builds the memoryless sensing loop of §3.12.3 (the rule is the thesis's, the
tie-breaks ours): from the current reading ``σ`` only, take the action that guarantees progress at
every non-goal state that can give ``σ`` (largest worst-case decrease of ``λ``), and where none
does, choose uniformly among the actions applicable at all those states.  Labels default to the
distance to the goal of a nominal plan built as if there were no uncertainty (the robot picking
every outcome), :func:`nominal_labels`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle.analysis.expected import expected_steps
from jostle.errors import ParameterError
from jostle.induced import InducedModel, induce
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning.plan import support_graph
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["ProgressCheck", "nominal_labels", "plan_feedback", "progress_check"]


@dataclass(frozen=True, eq=False)
class ProgressCheck:
    """The expected-progress theorem checked on one strategy (thesis §3.5-§3.7).

    Attributes
    ----------
    labels : ndarray of float64
        The progress measure λ.
    velocity : ndarray of float64
        Worst-case expected decrease ``δ(x)`` per state (NaN on goal and unreachable states; 0 at
        dead ends).
    min_velocity : float
        ``δ = min δ(x)`` over the reachable non-goal states.
    bound : float
        ``max λ / δ`` over the start states when ``δ > 0``, else ``inf`` (the theorem says nothing).
    expected_worst : float
        The analysis engine's worst-case expected steps from the start.
    no_progress : tuple of str
        Reachable states where ``δ(x) ≤ 0``.
    """

    labels: np.ndarray = field(repr=False)
    velocity: np.ndarray = field(repr=False)
    min_velocity: float
    bound: float
    expected_worst: float
    no_progress: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"min_velocity": self.min_velocity, "bound": self.bound,
                "expected_worst": self.expected_worst, "no_progress": list(self.no_progress)}


def nominal_labels(task: Task) -> np.ndarray:
    """Labels of a nominal plan built as if there were no uncertainty (thesis §3.12.3).

    The least number of steps to the goal when the robot could pick every outcome (a backward
    breadth-first search over the support of all rows); states that cannot reach the goal get
    ``n_states`` (ours).
    """
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
    ent_row = np.repeat(np.arange(m.n_rows), np.diff(m.row_ptr).astype(np.int64))
    keep = real[m.row_pair[ent_row]]
    src = m.pair_state[m.row_pair[ent_row[keep]]]
    AT = sp.csr_array((np.ones(len(src)), (m.succ[keep].astype(np.int64), src)), shape=(n, n))
    lab = np.full(n, float(n))
    lab[goal] = 0.0
    seen = goal.copy()
    frontier = np.flatnonzero(goal)
    d = 0
    while len(frontier):
        d += 1
        prv = np.unique(AT[frontier].indices)
        new = prv[~seen[prv]]
        seen[new] = True
        lab[new] = float(d)
        frontier = new
    return lab


def _reachable(ind: InducedModel) -> np.ndarray:
    """States reachable from the start along the support, not through the goal."""
    G = support_graph(ind)
    seen = np.asarray(ind.start, bool).copy()
    frontier = np.flatnonzero(seen & ~ind.goal)
    while len(frontier):
        nxt = np.unique(G[frontier].indices)
        new = nxt[~seen[nxt]]
        seen[new] = True
        frontier = new[~ind.goal[new]]
    return seen


def progress_check(task: Task, strategy: StationaryStrategy, *,
                   labels: np.ndarray | None = None) -> ProgressCheck:
    """Minimum expected velocity, the bound ``max λ / δ`` and the exact expected time (§3.5).

    Parameters
    ----------
    task : Task
    strategy : StationaryStrategy
        State- or reading-indexed.
    labels : ndarray, shape (n_states,), optional
        The progress measure, ``≥ 0``; by default :func:`nominal_labels`.

    Returns
    -------
    ProgressCheck

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> t = jostle.tasks.three_state()
    >>> c = progress_check(t, uniform(t))   # thesis-notes.md §3.6: δ = 1/2, bound 2
    >>> c.min_velocity, c.bound, round(c.expected_worst, 9)
    (0.5, 2.0, 2.0)
    """
    lab = nominal_labels(task) if labels is None else np.asarray(labels, dtype=np.float64)
    if lab.shape != (task.n_states,) or not np.isfinite(lab).all() or (lab < 0).any():
        raise ParameterError(
            f"labels of shape {lab.shape}: expected {task.n_states} finite values >= 0")
    ind = induce(task, strategy)
    m = ind.model
    q = m.rows @ lab
    pv = np.maximum.reduceat(q, m.pair_ptr[:-1].astype(np.int64))
    z = ind.W @ pv
    nxt = np.maximum.reduceat(z, ind.sc_ptr[:-1])
    vel = lab - nxt
    active = _reachable(ind) & ~ind.goal  # dead ends included: their velocity is 0
    vel = np.where(active, vel, np.nan)
    dmin = float(np.nanmin(vel)) if active.any() else float("inf")
    start = np.asarray(task.start, bool)
    lmax = float(lab[start].max())
    bound = lmax / dmin if dmin > 0 else float("inf")
    worst = expected_steps(ind).start
    names = task.state_names
    stuck = tuple(names[i] for i in np.flatnonzero(active & (vel <= 1e-12)))
    return ProgressCheck(lab, vel, dmin, bound, worst, stuck)


def plan_feedback(task: Task, *, labels: np.ndarray | None = None) -> StationaryStrategy:
    """The memoryless sense-and-progress loop of thesis §3.12.3, indexed by the reading.

    Parameters
    ----------
    task : Task
    labels : ndarray, optional
        Progress measure; default :func:`nominal_labels`.

    Returns
    -------
    StationaryStrategy
        ``information="reading"``; readings given only by goal or dead-end states get no action.

    Raises
    ------
    ParameterError
        When some reading is given by non-goal states with no action applicable at all of them.
    """
    lab = nominal_labels(task) if labels is None else np.asarray(labels, dtype=np.float64)
    m = task.model
    sensor = task.sensor
    assert sensor is not None
    goal = np.asarray(task.goal, bool)
    n, na, nr = m.n_states, m.n_actions, len(sensor.readings)
    # worst-case next label of each (state, action); -inf where the action does not apply
    q = m.rows @ lab
    pv = np.maximum.reduceat(q, m.pair_ptr[:-1].astype(np.int64))
    real = m.pair_action != STAY_ACTION
    wnext = np.full((n, na), np.nan)
    wnext[m.pair_state[real], m.pair_action[real].astype(np.int64)] = pv[real]
    active = ~goal & ~np.asarray(m.implicit_stay, bool)
    sup = sensor.support.toarray() > 0  # (n, nr)
    rows: list[int] = []
    cols: list[int] = []
    w: list[float] = []
    for r in range(nr):  # loop over readings (a sensor's alphabet), vectorised over states
        xs = np.flatnonzero(sup[:, r] & active)
        if not len(xs):
            continue
        sub = wnext[xs]  # (|xs|, na)
        ok = ~np.isnan(sub).any(axis=0)
        if not ok.any():
            raise ParameterError(
                f"reading {sensor.readings[r]!r}: no action applies at every non-goal state that "
                f"can give it ({', '.join(task.state_names[i] for i in xs)})")
        dec = np.where(ok, (lab[xs][:, None] - np.nan_to_num(sub)).min(axis=0), -np.inf)
        if dec.max() > 0:
            rows.append(r)
            cols.append(int(np.argmax(dec)))
            w.append(1.0)
        else:
            acts = np.flatnonzero(ok)
            rows += [r] * len(acts)
            cols += acts.tolist()
            w += [1.0 / len(acts)] * len(acts)
    table = sp.csr_array((np.array(w), (np.array(rows, dtype=np.int64),
                                        np.array(cols, dtype=np.int64))), shape=(nr, na))
    return StationaryStrategy("feedback", "reading", table)
