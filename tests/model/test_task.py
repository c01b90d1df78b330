"""Task and Sensor: validation, labels, goal recognisability, with_goal (thesis §2.2, §3.9.4)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from catalogue import get
from jostle.errors import ModelValidationError, ParameterError
from jostle.model import Sensor, Task


def test_task_validation_messages() -> None:
    t = get("three-state").task()
    with pytest.raises(ModelValidationError, match=re.escape("task 'x': the goal set is empty")):
        Task("x", t.model, np.zeros(3, bool), t.start)
    with pytest.raises(ModelValidationError,
                       match=re.escape("task 'x': the start knowledge state is empty")):
        Task("x", t.model, t.goal, np.zeros(3, bool))
    with pytest.raises(ModelValidationError,
                       match=re.escape("goal/start masks must have shape (3,)")):
        Task("x", t.model, t.goal[:2], t.start)
    with pytest.raises(ModelValidationError,
                       match=re.escape("sensor covers 2 states; the task has 3")):
        Task("x", t.model, t.goal, t.start, Sensor.goal_only(np.array([False, True])))
    with pytest.raises(ModelValidationError,
                       match=re.escape("task 'three-state' has no state 'zz'")):
        t.state_index("zz")


def test_task_labels_and_defaults() -> None:
    t = get("three-state").task()
    assert t.state_names == ("s1", "s2", "G") and t.action_names == ("A1", "A2")
    assert t.state_index("G") == 2 and t.n_states == 3
    assert t.sensor is not None and t.sensor.kind == "goal"
    assert t.sensor.readings == ("not-goal", "goal")
    assert not t.goal.flags.writeable and not t.start.flags.writeable
    assert repr(t) == "Task('three-state', n_states=3, n_actions=2, goal=1, start=2, sensor='goal')"
    # start defaults to every non-goal state
    d = get("random-walk-5-1/2").task()
    assert d.start.tolist() == [False] + [True] * 5


def test_sensor_kinds_and_support() -> None:
    sets = get("sets-sensor").task().sensor
    assert sets is not None and sets.kind == "sets"
    assert sets.readings == ("x", "y", "g")
    assert np.diff(sets.state_ptr).tolist() == [1, 2, 1, 1]  # b: the adversary picks x or y
    assert sets.possible_readings(1).tolist() == [0, 1]
    assert sets.support.toarray().tolist() == [[1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1]]
    prob = get("probabilistic-sensor").task().sensor
    assert prob is not None and prob.n_rows == 3
    np.testing.assert_allclose(prob.matrix.toarray(),
                               np.array([[0.75, 0.25, 0], [0.25, 0.75, 0], [0, 0, 1]]))
    perfect = Sensor.perfect(("a", "b"))
    assert perfect.readings == ("a", "b") and perfect.support.toarray().tolist() == [[1, 0], [0, 1]]
    with pytest.raises(ParameterError, match=re.escape("sensor type='weird': expected one of")):
        Sensor("weird", ("a",), np.arange(2), np.arange(2), np.array([0]), np.ones(1))
    with pytest.raises(ModelValidationError, match="reading index out of range"):
        Sensor("sets", ("a",), np.arange(2), np.arange(2), np.array([3]), np.ones(1))
    with pytest.raises(ModelValidationError, match=re.escape("sensor row 0 sums to")):
        Sensor("probabilistic", ("a",), np.arange(2), np.arange(2), np.array([0]), np.array([0.5]))


def test_goal_recognizable() -> None:
    # thesis §3.9.4: a reading shared by a goal and a non-goal state makes the goal unrecognisable
    assert get("three-state").task().goal_recognizable
    assert get("sets-sensor").task().goal_recognizable
    t = get("three-state").task()
    blurred = Sensor("sets", ("r",), np.arange(4), np.arange(4), np.zeros(3, dtype=np.int64),
                     np.ones(3))
    assert not Task("blurred", t.model, t.goal, t.start, blurred).goal_recognizable


def test_with_goal() -> None:
    t = get("three-state").task()
    t2 = t.with_goal(np.array([True, False, True]))
    assert t2.goal.tolist() == [True, False, True]
    assert t2.start.tolist() == [False, True, False]  # the start loses the new goal state
    assert t2.sensor is not None and t2.sensor.reading.tolist() == [1, 0, 1]  # rebuilt
    assert t2.model is t.model and t2.prob_exact == t.prob_exact
    # when the whole start becomes goal, the start is kept as it was
    t3 = t.with_goal(np.array([True, True, True]))
    assert t3.start.tolist() == t.start.tolist()
