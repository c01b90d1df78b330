"""Property tests of the task-file parser: no input may crash it, round trips are the identity.

Fed random text (as .toml and .json), random JSON/TOML documents and valid task dictionaries with
one part garbled, the loader either returns a valid task or raises TaskFileError /
ModelValidationError: never another exception type (KeyError, TypeError, AttributeError, ...).

Integers are bounded to |n| <= 10**6 and no probability string has a huge exponent here: those
inputs are known bugs held by strict xfail tests (tests/strategy/test_tabular.py::
test_huge_weight_is_a_validation_error and tests/io/test_files.py::
test_huge_exponent_does_not_hang).
"""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from catalogue import task_dicts
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io.convert import task_from_dict, task_to_dict
from jostle.io.files import load_task, save_task
from jostle.model.task import Task

ALLOWED = (TaskFileError, ModelValidationError)
SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])

_WORDS = st.sampled_from(["s0", "s1", "G0", "G1", "A0", "A1", "goal", "sets", "probabilistic",
                          "perfect", "state", "reading", "1/2", "1/0", "-1/3", "3/2", "0.5",
                          "1e-3", "nan", "", " ", "format", "jostle-task/1", "r0"])
_SCALARS = (st.none() | st.booleans() | st.integers(-10**6, 10**6)
            | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=6) | _WORDS)
JUNK = st.recursive(_SCALARS, lambda c: st.lists(c, max_size=3)
                    | st.dictionaries(_WORDS | st.text(max_size=3), c, max_size=3),
                    max_leaves=10)


def _check_loaded(task: Task) -> None:
    """A task that loads satisfies the invariants (stochastic rows, probabilities in [0,1])."""
    m = task.model
    assert ((m.prob > 0) & (m.prob <= 1)).all()
    np.testing.assert_allclose(np.add.reduceat(m.prob, m.row_ptr[:-1]), 1.0, rtol=0, atol=1e-12)
    assert task.prob_exact is not None
    assert all(0 < p <= 1 for p in task.prob_exact)


def _load_dict(doc: Any) -> None:
    try:
        task = task_from_dict(doc, source="fuzz")
    except ALLOWED as exc:
        assert "\n" not in str(exc)
        return
    _check_loaded(task)


def _load_file(path: Path) -> None:
    try:
        task = load_task(path)
    except ALLOWED as exc:
        assert "\n" not in str(exc)
        if isinstance(exc, TaskFileError):
            assert str(exc).startswith(f"{path}: "), str(exc)  # the line names the file
        return
    _check_loaded(task)


@SETTINGS
@given(st.text(max_size=200), st.sampled_from([".toml", ".json"]))
def test_random_text_never_crashes(tmp_path: Path, text: str, suffix: str) -> None:
    path = tmp_path / f"random{suffix}"
    path.write_text(text, encoding="utf-8")
    _load_file(path)


@SETTINGS
@given(st.binary(max_size=100))
def test_random_bytes_never_crash(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "random.toml"
    path.write_bytes(data)
    _load_file(path)


@SETTINGS
@given(st.dictionaries(_WORDS | st.text(max_size=5), JUNK, max_size=6))
def test_random_documents_never_crash(doc: dict[str, Any]) -> None:
    _load_dict(doc)
    _load_dict({"format": "jostle-task/1", "name": "x", **doc})


def _paths(obj: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, (*prefix, i))
    return out


def _garble(doc: dict[str, Any], path: tuple[Any, ...], how: str, junk: Any) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    if not path:
        return doc
    parent: Any = doc
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    if how == "replace":
        parent[key] = junk
    elif how == "delete":
        del parent[key]
    elif how == "add" and isinstance(parent, dict):
        parent[f"{key}x"] = junk
    elif how == "add":
        parent.append(junk)
    return doc


@SETTINGS
@given(task_dicts(), st.data(), st.sampled_from(["replace", "delete", "add"]), JUNK)
def test_garbled_task_dicts_never_crash(doc: dict[str, Any], data: st.DataObject, how: str,
                                        junk: Any) -> None:
    path = data.draw(st.sampled_from(_paths(doc)))
    _load_dict(_garble(doc, path, how, junk))


@SETTINGS
@given(task_dicts(), st.data(), JUNK, st.sampled_from([".toml", ".json"]))
def test_garbled_task_files_never_crash(tmp_path: Path, doc: dict[str, Any],
                                        data: st.DataObject, junk: Any, suffix: str) -> None:
    path = data.draw(st.sampled_from(_paths(doc)))
    bad = _garble(doc, path, "replace", junk)
    if suffix == ".json":
        text = json.dumps(bad)
    else:
        try:
            text = tomli_w.dumps(bad)
        except (TypeError, ValueError):  # None and friends have no TOML form
            assume(False)
            return
    file = tmp_path / f"garbled{suffix}"
    file.write_text(text, encoding="utf-8")
    _load_file(file)


@SETTINGS
@given(task_dicts(), st.sampled_from([".toml", ".json"]),
       st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(["del", "ins", "dup"]),
                          st.sampled_from(list('"[]{}=,.:/-01 \nxGs'))), min_size=1, max_size=4))
def test_garbled_task_text_never_crashes(tmp_path: Path, doc: dict[str, Any], suffix: str,
                                         edits: list[tuple[int, str, str]]) -> None:
    # a valid file with a few characters deleted, inserted or doubled: almost valid text
    text = json.dumps(doc, indent=1) if suffix == ".json" else tomli_w.dumps(doc)
    for pos, how, ch in edits:
        i = pos % (len(text) + 1)
        if how == "del":
            text = text[:i] + text[i + 1:]
        elif how == "ins":
            text = text[:i] + ch + text[i:]
        else:
            text = text[:i] + text[i:i + 3] + text[i:]
    file = tmp_path / f"edited{suffix}"
    file.write_text(text, encoding="utf-8")
    _load_file(file)


# -- round trips -----------------------------------------------------------------------------------
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=4, max_actions=3))
def test_dict_round_trip_is_identity(doc: dict[str, Any]) -> None:
    task = task_from_dict(doc)
    d = task_to_dict(task)
    back = task_from_dict(d)
    assert back.model.equals(task.model) and back.prob_exact == task.prob_exact
    assert np.array_equal(back.goal, task.goal) and np.array_equal(back.start, task.start)
    assert task_to_dict(back) == d
    _check_loaded(back)


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(task_dicts(), st.sampled_from([".toml", ".json"]))
def test_file_round_trip_is_identity(tmp_path: Path, doc: dict[str, Any], suffix: str) -> None:
    task = task_from_dict(doc)
    path = tmp_path / f"t{suffix}"
    save_task(task, path)
    back = load_task(path)
    assert back.model.equals(task.model) and back.prob_exact == task.prob_exact
    assert task_to_dict(back) == task_to_dict(task)


@pytest.mark.parametrize("text", ["1/3", "0.1", "2/6", "1", "0"])
def test_fraction_strings_are_exact(text: str) -> None:
    doc = {"format": "jostle-task/1", "name": "f", "states": ["a", "G"], "goal": ["G"],
           "actions": {"go": {"a": {"G": text, "a": str(1 - Fraction(text))}}}}
    task = task_from_dict(doc)
    assert task.prob_exact is not None
    want = sorted(p for p in (Fraction(text), 1 - Fraction(text)) if p > 0)
    assert sorted(task.prob_exact[:len(want)]) == want
