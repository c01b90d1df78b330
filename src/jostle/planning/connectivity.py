"""Connectivity tests (thesis §3.2.7, reconstructed in thesis-notes.md §3.2.7; the tests are ours).

Two polynomial tests on the states themselves (n states, not 2^n knowledge states):

* *probabilistic connectivity*: every state reachable from K0 (any action, any outcome, stopping at
  the goal) can reach the goal along some path of positive probability;
* *non-deterministic connectivity*: every reachable state has a finite perfect-information
  worst-case label (it lies in the goal's attractor, :func:`attractor_plan`).

For tasks whose actions are purely non-deterministic (every row a point mass) the second test
decides exactly where uniform random action selection converges against every adversary: if every
reachable state is in the attractor, the next ``k`` random actions follow the attractor plan with
probability at least ``|A|^{-k}`` whatever the adversary does; if a reachable state ``x`` is not,
turn-based determinacy gives the adversary a way to reach ``x`` with positive probability and keep
the robot outside the goal from there for ever.  The states that block are reported ("why it
cannot where it cannot").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning.guaranteed import attractor_plan

__all__ = ["Connectivity", "connectivity"]


@dataclass(frozen=True, eq=False)
class Connectivity:
    """Result of the connectivity tests of thesis §3.2.7.

    Attributes
    ----------
    reachable : ndarray of bool
        States reachable from K0 (through non-goal states).
    can_reach_goal : ndarray of bool
        States with a positive-probability path to the goal.
    labels : ndarray of float64
        Perfect-information worst-case labels (``inf`` outside the attractor).
    probabilistic, nondeterministic : bool
        The two tests.
    blocking : tuple of str
        Reachable states outside the attractor (the non-deterministic test fails there).
    trapped : tuple of str
        Reachable states with no path to the goal (the probabilistic test fails there).
    """

    task: Task = field(repr=False)
    reachable: np.ndarray = field(repr=False)
    can_reach_goal: np.ndarray = field(repr=False)
    labels: np.ndarray = field(repr=False)
    probabilistic: bool
    nondeterministic: bool
    blocking: tuple[str, ...]
    trapped: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"task": self.task.name, "probabilistic": self.probabilistic,
                "nondeterministic": self.nondeterministic, "blocking": list(self.blocking),
                "trapped": list(self.trapped)}


def connectivity(task: Task) -> Connectivity:
    """Run the connectivity tests of thesis §3.2.7 on ``task``.

    Examples
    --------
    >>> import jostle.tasks
    >>> c = connectivity(jostle.tasks.three_state())
    >>> c.probabilistic, c.nondeterministic, c.blocking
    (True, True, ())
    """
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
    ent_row = np.repeat(np.arange(m.n_rows), np.diff(m.row_ptr).astype(np.int64))
    src = m.pair_state[m.row_pair[ent_row]]
    keep = real[m.row_pair[ent_row]]
    A = sp.csr_array((np.ones(int(keep.sum())), (src[keep], m.succ[keep].astype(np.int64))),
                     shape=(n, n))
    AT = sp.csr_array(A.T)
    reach = np.asarray(task.start, bool).copy()
    frontier = np.flatnonzero(reach & ~goal)
    while len(frontier):
        nxt = np.unique(A[frontier].indices)
        new = nxt[~reach[nxt]]
        reach[new] = True
        frontier = new[~goal[new]]
    back = goal.copy()
    frontier = np.flatnonzero(goal)
    while len(frontier):
        prv = np.unique(AT[frontier].indices)
        new = prv[~back[prv]]
        back[new] = True
        frontier = new
    labels = attractor_plan(task).labels
    names = task.state_names
    blocking = tuple(names[i] for i in np.flatnonzero(reach & ~np.isfinite(labels)))
    trapped = tuple(names[i] for i in np.flatnonzero(reach & ~back))
    return Connectivity(task, reach, back, labels, not trapped, not blocking, blocking, trapped)
