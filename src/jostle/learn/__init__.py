"""Tasks learned from logged runs, with confidence sets (issue 17)."""

from jostle.learn.confidence import (
    BOUNDS,
    LearnedTask,
    StepsBand,
    clopper_pearson,
    learn_task,
    weissman_radius,
)
from jostle.learn.logs import REQUIRED_COLUMNS, Discretiser, TransitionCounts, count_transitions

__all__ = [
    "BOUNDS",
    "REQUIRED_COLUMNS",
    "Discretiser",
    "LearnedTask",
    "StepsBand",
    "TransitionCounts",
    "clopper_pearson",
    "count_transitions",
    "learn_task",
    "weissman_radius",
]
