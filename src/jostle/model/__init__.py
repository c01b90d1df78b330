"""The canonical sparse model, tasks and sensors, and their builders."""

from jostle.model.ambiguity import AmbiguitySet, IntervalSet, L1BallSet
from jostle.model.builders import from_coo, from_outcomes
from jostle.model.sparse import SparseModel
from jostle.model.task import Sensor, Task

__all__ = ["AmbiguitySet", "IntervalSet", "L1BallSet", "Sensor", "SparseModel", "Task", "from_coo",
           "from_outcomes"]
