"""Hypothesis fuzzing of task files, strategy files and every CLI option (issue 12, item 7).

Properties: whatever the input, the loaders raise only their typed one-line errors (or return a
valid object) and do so quickly; every CLI option's value is either accepted with a finite,
bounded result or refused by the parser or by :func:`validate_args` with a one-line error.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jostle.tasks
from jostle.cli import _Parser, _UsageError, build_parser
from jostle.commands._common import (
    INT64_MAX,
    MAX_FLOAT_MAGNITUDE,
    harden_parser,
    strict_float,
    strict_int,
    validate_args,
)
from jostle.errors import JostleError, ModelValidationError, TaskFileError
from jostle.io.convert import task_from_dict
from jostle.io.files import load_task
from jostle.strategy.tabular import strategy_from_table

FAST = settings(max_examples=150, deadline=1000,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

_NUMBER_TEXT = st.text(alphabet=st.sampled_from("0123456789eE+-./_ \u0663\uff13naifx"),
                       max_size=30)
_NAMES = st.sampled_from(["s1", "s2", "G", "A1", "A2", "", "\x1b[2J", "s1 ", "x" * 300])
_SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-10**30, max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True), _NUMBER_TEXT, _NAMES,
    st.just("1e0000000000009999999999"), st.just("7/10"), st.just("2999999999/10000000000"))
_VALUES = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(_NAMES, inner, max_size=4)), max_leaves=12)


def _skeleton() -> dict[str, Any]:
    return {"format": "jostle-task/1", "name": "t", "states": ["s1", "s2", "G"], "goal": ["G"],
            "start": ["s1", "s2"],
            "actions": {"A1": {"s1": "G", "s2": ["s1", "s2"]},
                        "A2": {"s1": {"s1": "1/2", "G": "1/2"}, "s2": "G"}}}


@FAST
@given(st.sampled_from(["name", "states", "goal", "start", "actions", "sensor", "strategies",
                        "A1", "A2", "s1"]), _VALUES)
def test_task_dict_mutations(key: str, value: object) -> None:
    d = _skeleton()
    if key in ("A1", "A2"):
        d["actions"][key] = value
    elif key == "s1":
        d["actions"]["A2"]["s1"] = value
    else:
        d[key] = value
    try:
        task = task_from_dict(d)
    except ModelValidationError as exc:
        assert "\n" not in str(exc) and len(str(exc)) < 3000
    else:
        assert task.n_states == 3


@FAST
@given(st.binary(max_size=400), st.sampled_from([".toml", ".json"]))
def test_task_file_bytes(tmp_path: Path, data: bytes, suffix: str) -> None:
    f = tmp_path / f"t{suffix}"
    f.write_bytes(data)
    try:
        load_task(f)
    except TaskFileError as exc:
        assert "\n" not in str(exc)


@FAST
@given(st.text(max_size=300))
def test_task_file_json_text(tmp_path: Path, text: str) -> None:
    f = tmp_path / "t.json"
    f.write_text(json.dumps(_skeleton())[:-1] + text, encoding="utf-8")
    try:
        load_task(f)
    except TaskFileError as exc:
        assert "\n" not in str(exc)


@FAST
@given(st.dictionaries(_NAMES, _VALUES, max_size=4), st.sampled_from(["state", "reading"]))
def test_strategy_tables(table: dict[str, object], information: str) -> None:
    task = jostle.tasks.three_state()
    try:
        s = strategy_from_table(task, "fuzz", information, table)
    except ModelValidationError as exc:
        assert "\n" not in str(exc)
    else:
        assert s.table.shape[1] == len(task.action_names)


@FAST
@given(_NUMBER_TEXT)
def test_strict_types(text: str) -> None:
    try:
        x = strict_float(text)
    except argparse.ArgumentTypeError:
        pass
    else:
        assert math.isfinite(x)
    try:
        n = strict_int(text)
    except argparse.ArgumentTypeError:
        pass
    else:
        assert abs(n) <= INT64_MAX


def _leaf_options() -> list[tuple[list[str], argparse.Action]]:
    out = []

    def walk(p: argparse.ArgumentParser, path: list[str]) -> None:
        subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            for a in p._actions:
                if a.option_strings and a.nargs != 0 and not a.required and not isinstance(
                        a, argparse._HelpAction):
                    out.append((path, a))
        for s in subs:
            for name, sp in s.choices.items():
                walk(sp, [*path, name])

    walk(harden_parser(build_parser()), [])
    return out


_OPTIONS = _leaf_options()
_PARSER = harden_parser(build_parser())


def _required(path: list[str]) -> list[str]:
    """The required options of the subcommand, with ordinary values."""
    return {"plane times": ["--goal-radius", "1", "--start", "5"],
            "plane simulate": ["--goal-radius", "1", "--start", "5"],
            "preimage sieve": ["--hole", "1", "--period", "4"],
            "preimage gears": ["--teeth", "20", "30"],
            "analyze": ["t.json"], "export": ["t.json", "--to", "dot", "-o", "x.dot"],
            "plan": ["three-state"], "compare": ["three-state"]}.get(" ".join(path), [])


@settings(max_examples=400, deadline=1000)
@given(st.sampled_from(_OPTIONS), st.one_of(_NUMBER_TEXT, st.sampled_from(
    ["nan", "-1", "0", "1e308", "99999999999999999999", "", "1e0000000000009999999999"])))
def test_every_cli_option_parses_to_a_bounded_value_or_one_line(option: Any, text: str) -> None:
    # parse and validate only (no computation): every option of every subcommand
    path, action = option
    n = action.nargs if isinstance(action.nargs, int) else 1
    argv = [*path, *_required(path), action.option_strings[-1], *([text] * n)]
    assert isinstance(_PARSER, _Parser)
    try:
        args = _PARSER.parse_args(argv)
    except (_UsageError, SystemExit) as exc:
        assert "\n" not in str(exc)
        return
    try:
        validate_args(_PARSER, args)
    except JostleError as exc:
        assert "\n" not in str(exc)
        return
    for v in vars(args).values():
        for x in (v if isinstance(v, list | tuple) else [v]):
            if isinstance(x, float):
                assert math.isfinite(x) and abs(x) <= MAX_FLOAT_MAGNITUDE
            elif isinstance(x, int) and not isinstance(x, bool):
                assert abs(x) <= INT64_MAX


def test_options_found() -> None:
    assert len(_OPTIONS) > 100
    assert pytest is not None
