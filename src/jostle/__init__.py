"""jostle: randomized strategies for robot tasks under uncertainty (after Erdmann, 1989).

State a task (states, goal, initial knowledge, imperfect actions and sensing), pick or plan a
strategy, and get its convergence figures, certified::

    >>> import jostle
    >>> task = jostle.tasks.three_state()                 # thesis figure 1.17
    >>> ind = jostle.induce(task, jostle.uniform(task))   # all remaining choices: the adversary's
    >>> jostle.expected_steps(ind).start                  # worst case over adversaries and starts
    2.0

Importing jostle imports numpy and scipy only; plotting (matplotlib), geometry (shapely), Dask and
Gymnasium are imported inside the functions that need them.
"""

from __future__ import annotations

import importlib
from typing import Any

from jostle import errors, tasks
from jostle.analysis import (
    AdversaryPolicy,
    Analysis,
    ExpectedSteps,
    Qualitative,
    ReachProbability,
    analyze,
    expected_steps,
    qualitative,
    reach_probability,
    worst_adversary,
)
from jostle.analysis.distribution import TimeToSuccess, time_to_success
from jostle.errors import (
    ConvergenceError,
    InfeasibleError,
    JostleError,
    MissingDependencyError,
    ModelValidationError,
    ParameterError,
    StateLimitError,
    TaskFileError,
)
from jostle.induced import InducedModel, induce
from jostle.io import load_strategy, load_task, save_task, task_from_dict, task_to_dict
from jostle.model import Sensor, SparseModel, Task, from_coo, from_outcomes
from jostle.sim import SimulationResult, simulate
from jostle.strategy import StationaryStrategy, strategy_from_table, uniform

__version__ = "0.1.0"

__all__ = [
    "AdversaryPolicy",
    "Analysis",
    "ConvergenceError",
    "ExpectedSteps",
    "InducedModel",
    "InfeasibleError",
    "JostleError",
    "MissingDependencyError",
    "ModelValidationError",
    "ParameterError",
    "Qualitative",
    "ReachProbability",
    "Sensor",
    "SimulationResult",
    "SparseModel",
    "StateLimitError",
    "StationaryStrategy",
    "Task",
    "TaskFileError",
    "TimeToSuccess",
    "__version__",
    "analyze",
    "errors",
    "expected_steps",
    "from_coo",
    "from_outcomes",
    "induce",
    "load_strategy",
    "load_task",
    "qualitative",
    "reach_probability",
    "save_task",
    "simulate",
    "strategy_from_table",
    "task_from_dict",
    "task_to_dict",
    "tasks",
    "time_to_success",
    "uniform",
    "worst_adversary",
]

_LAZY_SUBMODULES = ("continuous", "planning", "plotting", "report", "mc", "gym", "cli")


def __getattr__(name: str) -> Any:
    """Serve heavier subpackages lazily (``jostle.continuous``, ``jostle.plotting``, ...)."""
    if name in _LAZY_SUBMODULES:
        return importlib.import_module(f"jostle.{name}")
    raise AttributeError(f"module 'jostle' has no attribute {name!r}")
