"""The bulk point-row reader (jostle.io._bulk) against the general entry-by-entry path.

Derivation of the golden values: the general path of ``task_and_sets_from_dict`` is the
reference (it is what every task file went through before the bulk path existed); the bulk path
must build the same model and the same exact probabilities on every table it accepts, and
decline (so that the general path reports the error) on every table it does not.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jostle.io.convert as convert
from jostle.errors import TaskFileError
from jostle.io._bulk import point_rows
from jostle.io.convert import task_and_sets_from_dict


def _general(d: dict, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    with monkeypatch.context() as m:
        m.setattr(convert, "point_rows", lambda actions, sidx: None)
        m.setattr(convert, "interval_rows", lambda actions, sidx: None)
        return task_and_sets_from_dict(d)


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    ma, mb = a.model, b.model
    for f in ("state_ptr", "pair_action", "pair_ptr", "row_ptr", "succ", "prob"):
        np.testing.assert_array_equal(getattr(ma, f), getattr(mb, f), err_msg=f)
    assert a.prob_exact == b.prob_exact
    np.testing.assert_array_equal(a.goal, b.goal)
    np.testing.assert_array_equal(a.start, b.start)


_PROBS = st.sampled_from([("1/2", "1/2"), ("1/3", "2/3"), ("0.25", "0.75"), ("0", "1"),
                          (0.5, 0.5), ("0.3", "0.7000000001"), ("1",)])


@st.composite
def _tasks(draw: st.DrawFn) -> dict:
    n = draw(st.integers(3, 12))
    states = [f"s{i}" for i in range(n)]
    actions: dict[str, dict[str, dict[str, object]]] = {}
    for an in draw(st.lists(st.sampled_from(["a", "b", "c"]), min_size=1, max_size=3, unique=True)):
        table: dict[str, dict[str, object]] = {}
        for s in draw(st.lists(st.sampled_from(states[1:]), min_size=1, unique=True)):
            ps = draw(_PROBS)
            nxt = draw(st.lists(st.sampled_from(states), min_size=len(ps), max_size=len(ps),
                                unique=True))
            table[s] = dict(zip(nxt, ps, strict=True))
        actions[an] = table
    return {"format": "jostle-task/1", "name": "t", "states": states, "goal": ["s0"],
            "actions": actions}


@settings(max_examples=150, deadline=None)
@given(_tasks())
def test_bulk_equals_general_path(d: dict) -> None:
    with pytest.MonkeyPatch.context() as mp:
        ref, _ = _general(d, mp)
    assert point_rows(d["actions"], {s: i for i, s in enumerate(d["states"])}) is not None
    got, aset = task_and_sets_from_dict(d)
    assert aset is None
    _same(got, ref)


def _doc(actions: dict) -> dict:
    return {"format": "jostle-task/1", "name": "t", "states": ["g", "x", "y"], "goal": ["g"],
            "actions": actions}


@pytest.mark.parametrize("actions", [
    {"a": {"x": {"g": ["1/4", "3/4"], "y": ["1/4", "3/4"]}}},   # an interval
    {"a": {"x": ["g", "y"]}},                                    # an outcome set
    {"a": {"x": {"g": "1/2", "q": "1/2"}}},                      # unknown successor
    {"a": {"q": {"g": "1"}}},                                    # unknown state
    {"a": {"x": {"g": "1/2", "y": "1/3"}}},                      # sums to 5/6
    {"a": {"x": {"g": "nan"}}},                                  # not a number
    {"a": {"x": {}}},                                            # empty distribution
    {"a": {"x": "g"}},                                           # a state name
    {"a": {"x": {"g": 1}}},                                      # an integer
])
def test_bulk_declines_what_it_does_not_read(actions: dict) -> None:
    assert point_rows(actions, {"g": 0, "x": 1, "y": 2}) is None


def test_errors_are_the_general_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    d = _doc({"a": {"x": {"g": "1/2", "y": "1/3"}}})
    with pytest.raises(TaskFileError) as bulk_err:
        task_and_sets_from_dict(d)
    with pytest.raises(TaskFileError) as ref_err:
        _general(d, monkeypatch)
    assert str(bulk_err.value) == str(ref_err.value)
    assert "action 'a', state 'x'" in str(bulk_err.value) and "5/6" in str(bulk_err.value)


def test_decimal_rows_are_normalised_as_the_general_path_does(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # 0.3 + 0.7000000001 is 1 + 1e-10: accepted (decimals within 1e-9) and divided by the sum
    d = _doc({"a": {"x": {"g": "0.3", "y": "0.7000000001"}}})
    got, _ = task_and_sets_from_dict(d)
    ref, _ = _general(d, monkeypatch)
    _same(got, ref)
    tot = Fraction("0.3") + Fraction("0.7000000001")
    assert Fraction("0.3") / tot in got.prob_exact


def test_zero_entries_are_dropped() -> None:
    got, _ = task_and_sets_from_dict(_doc({"a": {"x": {"g": "0", "y": "1"}}}))
    m = got.model
    x = got.model.state_names.index("x")
    lo, hi = m.row_ptr[m.pair_ptr[m.state_ptr[x]]], m.row_ptr[m.pair_ptr[m.state_ptr[x + 1]]]
    assert [m.state_names[t] for t in m.succ[lo:hi]] == ["y"]


# -- interval rows ------------------------------------------------------------------------------
_IV = st.sampled_from([
    (["1/4", "3/4"], ["1/4", "3/4"]),
    (["0.2", "0.5"], ["0.5", "0.8"]),
    (["0.1", "0.3", "0.5"], ["0.5", "0.7", "0.9"]),     # with nominals
    (["0.1", "0.3"], "0.7"),                             # an interval beside a point entry
    ("1/2", "1/2"),                                      # a point row in an interval task
    (["0", "1"], ["0", "1"], ["0", "1"]),
    (["1/3", "1/3"], ["1/3", "1/3"], ["1/3", "1/3"]),    # degenerate intervals
])


@st.composite
def _interval_tasks(draw: st.DrawFn) -> dict:
    n = draw(st.integers(4, 12))
    states = [f"s{i}" for i in range(n)]
    actions: dict[str, dict[str, dict[str, object]]] = {}
    for an in draw(st.lists(st.sampled_from(["a", "b"]), min_size=1, max_size=2, unique=True)):
        table: dict[str, dict[str, object]] = {}
        for s in draw(st.lists(st.sampled_from(states[1:]), min_size=1, unique=True)):
            vals = draw(_IV)
            nxt = draw(st.lists(st.sampled_from(states), min_size=len(vals), max_size=len(vals),
                                unique=True))
            table[s] = dict(zip(nxt, vals, strict=True))
        actions[an] = table
    actions.setdefault("a", {})[states[1]] = {"s0": ["1/4", "3/4"], states[2]: ["1/4", "3/4"]}
    return {"format": "jostle-task/1", "name": "t", "states": states, "goal": ["s0"],
            "actions": actions}


@settings(max_examples=150, deadline=None)
@given(_interval_tasks())
def test_bulk_interval_rows_equal_general_path(d: dict) -> None:
    from jostle.io._bulk import interval_rows

    with pytest.MonkeyPatch.context() as mp:
        ref, ref_set = _general(d, mp)
    assert interval_rows(d["actions"], {s: i for i, s in enumerate(d["states"])}) is not None
    got, got_set = task_and_sets_from_dict(d)
    _same(got, ref)
    assert got_set is not None and ref_set is not None
    for f in ("row_ptr", "succ", "lower", "upper"):
        np.testing.assert_array_equal(getattr(got_set, f), getattr(ref_set, f), err_msg=f)


@pytest.mark.parametrize("actions", [
    {"a": {"x": {"g": ["1/2", "1/4"], "y": ["1/4", "3/4"]}}},   # lower > upper
    {"a": {"x": {"g": ["0.1", "0.2"], "y": ["0.1", "0.2"]}}},   # upper bounds sum below 1
    {"a": {"x": {"g": ["1/4"], "y": ["1/4", "3/4"]}}},          # one entry
    {"a": {"x": {"g": [["1/4"], "1"], "y": ["1/4", "3/4"]}}},   # nested
])
def test_bulk_intervals_decline_bad_rows_and_the_error_is_the_general_one(
        actions: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    from jostle.io._bulk import interval_rows

    assert interval_rows(actions, {"g": 0, "x": 1, "y": 2}) is None
    with pytest.raises(TaskFileError) as bulk_err:
        task_and_sets_from_dict(_doc(actions))
    with pytest.raises(TaskFileError) as ref_err:
        _general(_doc(actions), monkeypatch)
    assert str(bulk_err.value) == str(ref_err.value)


@pytest.mark.parametrize(("good", "other"), [
    ({"g": 1.0}, {"g": 1}),                                              # 1 == 1.0, same hash
    ({"g": 1.0}, {"g": True}),
    ({"g": ["0.5", 1.0], "y": ["0", "0.5"]}, {"g": ["0.5", 1], "y": ["0", "0.5"]}),
    ({"g": ["0.5", 1.0], "y": ["0", "0.5"]}, {"g": ["0.5", True], "y": ["0", "0.5"]}),
])
def test_caches_do_not_take_an_integer_or_bool_for_the_float_they_saw(
        good: dict, other: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    # 1, 1.0 and True hash alike: a cache keyed on raw values would answer for the float row
    task_and_sets_from_dict(_doc({"a": {"x": good}}))  # fills the caches with the float row
    d = _doc({"a": {"x": other}})
    try:
        ref = _general(d, monkeypatch)
    except TaskFileError as exc:
        with pytest.raises(TaskFileError) as bulk_err:
            task_and_sets_from_dict(d)
        assert str(bulk_err.value) == str(exc)
        return
    got = task_and_sets_from_dict(d)
    _same(got[0], ref[0])


def test_a_table_among_the_values_is_declined() -> None:
    from jostle.io._bulk import interval_rows

    sidx = {"g": 0, "x": 1, "y": 2}
    assert interval_rows({"a": {"x": {"g": {"p": "1"}}}}, sidx) is None
    assert point_rows({"a": {"x": {"g": {"p": "1"}}}}, sidx) is None
