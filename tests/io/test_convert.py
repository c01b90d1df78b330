"""task_from_dict / task_to_dict: the task-file shape, exact probabilities, round trips."""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

import jostle.tasks
from catalogue import ENTRIES, get
from jostle.errors import TaskFileError
from jostle.io.convert import FORMAT, parse_probability, task_from_dict, task_to_dict


def test_three_state_dict_is_the_issue_shape() -> None:
    # the TOML of issue 2 / design §1.9, as a dictionary
    d = task_to_dict(jostle.tasks.three_state())
    assert d["format"] == FORMAT == "jostle-task/1"
    assert d["name"] == "three-state"
    assert d["states"] == ["s1", "s2", "G"] and d["goal"] == ["G"] and d["start"] == ["s1", "s2"]
    assert d["actions"] == {"A1": {"s1": "G", "s2": ["s1", "s2"]},
                            "A2": {"s1": ["s1", "s2"], "s2": "G"}}
    assert d["sensor"] == {"type": "goal"}
    assert d["strategies"] == {"always-A1": {"information": "state", "s1": {"A1": 1.0},
                                             "s2": {"A1": 1.0}}}


def test_outcome_kinds_and_exact_probabilities() -> None:
    t = get("partial-adversary").task()
    assert t.prob_exact is not None
    m = t.model
    # s1: A has two candidate distributions (the adversary picks one)
    p = m.pair_index(0, 0)
    assert int(m.pair_ptr[p + 1] - m.pair_ptr[p]) == 2
    exact = dict(zip(range(m.nnz), t.prob_exact))
    assert [exact[k] for k in range(int(m.row_ptr[m.pair_ptr[p]]),
                                    int(m.row_ptr[m.pair_ptr[p + 1]]))] == [
        Fraction(1, 2), Fraction(1, 2), Fraction(3, 4), Fraction(1, 4)]  # (s1, G), (s2, G)
    d = task_to_dict(t)
    assert d["actions"]["A"]["s1"] == [{"s1": "1/2", "G": "1/2"}, {"s2": "3/4", "G": "1/4"}]
    # numbers exact in binary come back as fraction strings
    assert d["actions"]["A"]["s2"][1] == {"s2": "1/2", "G": "1/2"}


@pytest.mark.parametrize(("value", "expected"), [
    (1, Fraction(1)), (0, Fraction(0)), (0.1, Fraction(1, 10)), ("1/3", Fraction(1, 3)),
    (" 2/4 ", Fraction(1, 2)), ("0.25", Fraction(1, 4)), ("1e-3", Fraction(1, 1000)),
])
def test_parse_probability(value: object, expected: Fraction) -> None:
    # floats are read through their shortest decimal representation: 0.1 is exactly 1/10
    assert parse_probability(value, "here") == expected


@pytest.mark.parametrize(("value", "message"), [
    (True, "here: probability True is a boolean"),
    (-0.5, "here: probability -0.5 is negative"),
    ("-1/2", "here: probability '-1/2' is negative"),
    (1.5, "here: probability 1.5 exceeds 1"),
    (float("nan"), "here: probability nan is not finite"),
    (float("inf"), "here: probability inf is not finite"),
    ("1/x", "here: malformed fraction '1/x'"),
    ("", "here: malformed fraction ''"),
    (None, "here: probability None is not a number or fraction string"),
    ([0.5], "here: probability [0.5] is not a number or fraction string"),
])
def test_parse_probability_errors(value: object, message: str) -> None:
    with pytest.raises(TaskFileError, match=re.escape(message)):
        parse_probability(value, "here")


@pytest.mark.parametrize(("doc", "message"), [
    ([1, 2], "src: a task must be a table/object, got list"),
    ({"format": FORMAT}, "src: missing required key 'name'"),
    ({"format": FORMAT, "name": "", "states": ["a"], "goal": ["a"], "actions": {}},
     "src: 'name' must be a non-empty string, got ''"),
    ({"format": FORMAT, "name": "x", "states": ["a", " "], "goal": ["a"], "actions": {}},
     "src: 'states' contains an empty name"),
    ({"format": FORMAT, "name": "x", "states": ["a"], "goal": ["a"], "actions": {"go": {}}},
     "src: every state is a goal state; give 'start' explicitly"),
    ({"format": FORMAT, "name": "x", "states": ["a", "G"], "goal": ["G"], "actions": {}},
     "src: 'actions' must be a non-empty table of actions"),
    ({"format": FORMAT, "name": "x", "states": ["a", "G"], "goal": ["G"],
      "actions": {"go": {}}}, "src: no action applies in any state"),
    ({"format": FORMAT, "name": "x", "states": ["a", "G"], "goal": ["G"],
      "actions": {"go": "G"}}, "src: action 'go' must be a table STATE = outcome, got 'G'"),
    ({"format": FORMAT, "name": "x", "states": ["a", "G"], "goal": ["G"],
      "actions": {"go": {"a": "G"}}, "strategies": {"s": "G"}},
     "src: strategy 's' must be a table"),
    ({"format": FORMAT, "name": "x", "states": ["a", "G"], "goal": ["G"],
      "actions": {"go": {"a": "G"}}, "sensor": {"type": "sets"}},
     "src: sensor type 'sets' needs a table 'readings' (readings.STATE)"),
    ({"format": FORMAT, "name": "x", "states": ["a", "G"], "goal": ["G"],
      "actions": {"go": {"a": "G"}}, "sensor": {"type": "goal", "noise": 1}},
     "src: sensor has unknown key(s) ['noise']"),
])
def test_structural_errors(doc: Any, message: str) -> None:
    with pytest.raises(TaskFileError, match=re.escape(message)):
        task_from_dict(doc, source="src")


def test_zero_probabilities_are_dropped() -> None:
    t = task_from_dict({"format": FORMAT, "name": "z", "states": ["a", "G"], "goal": ["G"],
                        "actions": {"go": {"a": {"G": 0, "a": 1}}}})
    assert t.model.row_entries(0)[0].tolist() == [0]


@pytest.mark.parametrize("name", [e.name for e in ENTRIES])
def test_round_trip_is_identity_on_the_dictionary(name: str) -> None:
    t = get(name).task()
    d = task_to_dict(t)
    t2 = task_from_dict(d)
    assert t2.model.equals(t.model) and t2.prob_exact == t.prob_exact
    assert task_to_dict(t2) == d
    for k, s in t.strategies.items():
        s2 = t2.strategies[k]
        assert (s.table != s2.table).nnz == 0  # type: ignore[attr-defined]
        assert s.table_exact == s2.table_exact  # type: ignore[attr-defined]


def test_sensor_round_trip_keeps_readings() -> None:
    for name in ("sets-sensor", "probabilistic-sensor", "perfect-sensor"):
        t = get(name).task()
        t2 = task_from_dict(task_to_dict(t))
        assert t.sensor is not None and t2.sensor is not None
        assert t2.sensor.readings == t.sensor.readings
        assert np.array_equal(t2.sensor.prob, t.sensor.prob)
        assert t2.sensor.prob_exact == t.sensor.prob_exact


def test_unused_action_round_trip() -> None:
    t = task_from_dict({"format": FORMAT, "name": "u", "states": ["a", "G"], "goal": ["G"],
                        "actions": {"idle": {}, "go": {"a": "G"}}})
    assert task_from_dict(task_to_dict(t)).model.equals(t.model)


def test_duplicate_partial_adversary_round_trip() -> None:
    t = task_from_dict({"format": FORMAT, "name": "d", "states": ["s0", "G"], "goal": ["G"],
                        "actions": {"A": {"s0": [{"G": 1}, {"G": 1}]}}})
    assert task_from_dict(task_to_dict(t)).model.equals(t.model)
