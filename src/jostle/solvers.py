"""Small adapters from other layers' data to the foundation's analysis engine.

``jostle.continuous`` may not import the analysis engine (design §1.11), so continuous models that
need an exact chain solve build their discrete abstraction as a :class:`~jostle.model.Task` and
take a solver callable; this module provides it, built from ``induce`` -> ``expected_steps``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.errors import ParameterError
from jostle.model.task import Task

__all__ = ["analyse_navigation", "foundation_solver"]

_QUADRANTS = ("Q1", "Q2", "Q3", "Q4")


def foundation_solver(task: Task) -> np.ndarray:
    """Expected steps to ``IN`` from Q1..Q4 of a quadrant chain, by the foundation's engine.

    ``expected_steps(induce(task, uniform(task)), adversary="worst")``; the chain has one action
    and no adversary choice, so "worst" is the plain expectation.

    Parameters
    ----------
    task : Task
        From :func:`jostle.continuous.peg.markov_chain_task` (states ``Q1..Q4`` and ``IN``).

    Returns
    -------
    ndarray, shape (4,)
        ``inf`` where the hole is not reached with probability 1.

    Raises
    ------
    ParameterError
        When ``task`` is not a :class:`~jostle.model.Task` with states ``Q1..Q4``.

    Examples
    --------
    >>> from jostle.model.builders import from_coo
    >>> m = from_coo(5, 1, [0, 0, 1, 2, 3], [0] * 5, [0] * 5, [1, 4, 4, 4, 4],
    ...              [0.5, 0.5, 1.0, 1.0, 1.0], state_names=["Q1", "Q2", "Q3", "Q4", "IN"],
    ...              action_names=["move"])
    >>> goal = np.array([False, False, False, False, True])
    >>> foundation_solver(Task("chain", m, goal, ~goal)).tolist()
    [1.5, 1.0, 1.0, 1.0]
    """
    from jostle.analysis import expected_steps
    from jostle.induced import induce
    from jostle.strategy import uniform

    if not isinstance(task, Task):
        raise ParameterError(f"task={type(task).__name__}: expected a jostle Task (from "
                             "jostle.continuous.peg.markov_chain_task)")
    missing = [q for q in _QUADRANTS if q not in task.state_names]
    if missing:
        raise ParameterError(f"task {task.name!r} has no state(s) {missing}; expected states "
                             f"{list(_QUADRANTS)} and the goal")
    # a quadrant that never reaches the hole has value inf and the engine's residual check then
    # computes inf - inf (a NumPy "invalid value" warning, reported to the lead): silenced here
    with np.errstate(invalid="ignore"):
        res = expected_steps(induce(task, uniform(task)), adversary="worst")
    vals = np.asarray(res.values, dtype=np.float64)
    return np.array([vals[task.state_index(q)] for q in _QUADRANTS])


def analyse_navigation(params: Any, *, sub: int = 1, trap_raster: np.ndarray | None = None
                       ) -> dict[str, Any]:
    """Trap cells, P(reach) and expected steps of a navigation strategy's discretised task.

    ``params`` is a :class:`jostle.continuous.navigation.NavParams`; the task comes from
    :func:`jostle.continuous.navigation.navigation_task` with ``sub`` sub-cells per cell side and is
    analysed by the certified engine (``qualitative`` for the trap set, ``reach_probability``,
    ``expected_steps``).  Trap cells count the raster cells of the descending phase's trap states;
    a bool array ``trap_raster`` of the world's shape, when given, is marked at those cells.
    """
    from jostle.analysis import expected_steps, qualitative, reach_probability
    from jostle.continuous.navigation.analysis import navigation_task
    from jostle.induced import induce
    from jostle.strategy import uniform

    nt = navigation_task(params, sub=sub)
    ind = induce(nt.task, uniform(nt.task))
    q = qualitative(ind)
    never = ~q.possible
    n_cells = nt.centers.shape[0] // max(1, int(nt.phase.max()) + 1)
    e = expected_steps(ind, adversary="worst")
    pr = reach_probability(ind, qual=q)
    if trap_raster is not None:  # the raster cells holding a trap state (descending phase)
        cr = np.floor(nt.centers[:n_cells, 0]).astype(np.int64)
        cc = np.floor(nt.centers[:n_cells, 1]).astype(np.int64)
        trap_raster[cr[never[:n_cells]], cc[never[:n_cells]]] = True
    return {"p_reach_worst": float(pr.start), "expected_steps_worst": float(e.start),
            "trap_cells": float(never[:n_cells].sum()) / sub**2, "start_trapped": bool(never[nt.start_state]),
            "states": nt.task.n_states, "sub": sub}
