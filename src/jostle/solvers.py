"""Small adapters from other layers' data to the foundation's analysis engine.

``jostle.continuous`` may not import the analysis engine (design §1.11), so continuous models that
need an exact chain solve take a solver callable; this module provides it, built from
``task_from_dict`` -> ``induce`` -> ``expected_steps``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["foundation_solver"]


def foundation_solver(task_dict: dict[str, Any]) -> np.ndarray:
    """Expected steps to ``IN`` from Q1..Q4 of a quadrant chain, by the foundation's engine.

    ``expected_steps(induce(task, uniform(task)), adversary="worst")`` on
    ``task_from_dict(task_dict)``; the chain has one action and no adversary choice.

    Parameters
    ----------
    task_dict : dict
        From :func:`jostle.continuous.peg.markov_chain_task` (``jostle-task/1`` shape).

    Returns
    -------
    ndarray, shape (4,)
        ``inf`` where the hole is not reached with probability 1.
    """
    from jostle.analysis import expected_steps
    from jostle.induced import induce
    from jostle.io.convert import task_from_dict
    from jostle.strategy import uniform

    task = task_from_dict(task_dict)
    # a quadrant that never reaches the hole has value inf and the engine's residual check then
    # computes inf - inf (a NumPy "invalid value" warning, reported to the lead): silenced here
    with np.errstate(invalid="ignore"):
        res = expected_steps(induce(task, uniform(task)), adversary="worst")
    vals = np.asarray(res.values, dtype=np.float64)
    labels = list(task_dict["states"])
    return np.array([vals[labels.index(q)] for q in ("Q1", "Q2", "Q3", "Q4")])

