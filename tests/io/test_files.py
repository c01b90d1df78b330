"""Task files on disk: load/save (TOML, JSON), one-line errors for bad files, strategies.

Issue 2: "A bad file (unknown state or action, probabilities negative or not summing to 1, empty
outcome set, goal or start naming no state, duplicates, wrong types, a malformed fraction) is
rejected with one error line that names the file, the action, the state and the offending value.
Never a traceback, never a partial load."
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jostle.tasks
from catalogue import get
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io.files import load_strategy, load_task, read_document, save_task

BASE = '''format = "jostle-task/1"
name = "three-state"
states = ["s1", "s2", "G"]
goal = ["G"]
start = ["s1", "s2"]
[actions.A1]
s1 = "G"
s2 = ["s1", "s2"]
[actions.A2]
s1 = ["s1", "s2"]
s2 = "G"
'''
A1_S1 = 's1 = "G"'

# (case, replacement of A1's s1 entry or a (old, new) edit of BASE, expected message after
# "<file>: ").  Every message names the action, the state and the offending value where the
# case has them.
BAD: list[tuple[str, tuple[str, str], str]] = [
    ("unknown-state", ('s2 = "G"', 's3 = "G"'), "action 'A2', state 's3': unknown state 's3'"),
    ("unknown-next-state", (A1_S1, 's1 = "H"'),
     "action 'A1', state 's1': unknown next state 'H'"),
    ("negative", (A1_S1, "s1 = { G = -0.5, s1 = 1.5 }"),
     "action 'A1', state 's1', next state 'G': probability -0.5 is negative"),
    ("exceeds-one", (A1_S1, "s1 = { G = 2, s1 = -1 }"),
     "action 'A1', state 's1', next state 'G': probability 2 exceeds 1"),
    ("not-summing", (A1_S1, 's1 = { G = "1/2", s1 = "1/3" }'),
     "action 'A1', state 's1': probabilities sum to 0.8333333333333334 (5/6); expected 1"),
    ("not-summing-partial", (A1_S1, 's1 = [{ G = "1/2", s1 = "1/2" }, { G = 0.3, s2 = 0.6 }]'),
     "action 'A1', state 's1', distribution 1: probabilities sum to 0.9 (9/10); expected 1"),
    ("empty-outcome-set", (A1_S1, "s1 = []"), "action 'A1', state 's1': empty outcome set"),
    ("empty-distribution", (A1_S1, "s1 = {}"), "action 'A1', state 's1': empty distribution"),
    ("goal-names-no-state", ('goal = ["G"]', 'goal = ["H"]'), "'goal' names unknown state 'H'"),
    ("start-names-no-state", ('start = ["s1", "s2"]', 'start = ["s1", "s9"]'),
     "'start' names unknown state 's9'"),
    ("duplicate-state", ('states = ["s1", "s2", "G"]', 'states = ["s1", "s2", "G", "s1"]'),
     "'states' lists state 's1' twice"),
    ("duplicate-goal", ('goal = ["G"]', 'goal = ["G", "G"]'), "'goal' lists state 'G' twice"),
    ("duplicate-outcome", ('s2 = ["s1", "s2"]', 's2 = ["s1", "s1"]'),
     "action 'A1', state 's2': outcome set lists 's1' twice"),
    ("wrong-type-probability", (A1_S1, "s1 = { G = true }"),
     "action 'A1', state 's1', next state 'G': probability True is a boolean"),
    ("wrong-type-outcome", (A1_S1, "s1 = 3"),
     "action 'A1', state 's1': outcome 3 is not a state name, a list of states, a distribution"),
    ("wrong-type-states", ('states = ["s1", "s2", "G"]', 'states = "s1"'),
     "'states' must be a list of state names, got 's1'"),
    ("wrong-type-mixed-list", (A1_S1, 's1 = ["G", { s1 = 1 }]'),
     "action 'A1', state 's1': ['G', {'s1': 1}] mixes state names and distributions"),
    ("malformed-fraction", (A1_S1, 's1 = { G = "1/x", s1 = "1/2" }'),
     "action 'A1', state 's1', next state 'G': malformed fraction '1/x'"),
    ("zero-denominator", (A1_S1, 's1 = { G = "1/0", s1 = "1/2" }'),
     "action 'A1', state 's1', next state 'G': malformed fraction '1/0'"),
    ("wrong-format", ('"jostle-task/1"', '"jostle-task/9"'),
     "format 'jostle-task/9'; expected 'jostle-task/1'"),
    ("unknown-key", ('name = "three-state"', 'name = "three-state"\ncolour = "red"'),
     "unknown key(s) ['colour']"),
    ("missing-key", ('goal = ["G"]\n', ""), "missing required key 'goal'"),
    ("bad-sensor-type", ("[actions.A1]", '[sensor]\ntype = "fuzzy"\n[actions.A1]'),
     "sensor type 'fuzzy'; expected one of ['goal', 'perfect', 'sets', 'probabilistic']"),
    ("sensor-readings-missing", ("[actions.A1]",
                                 '[sensor]\ntype = "sets"\nreadings = { s1 = ["x"] }\n'
                                 '[actions.A1]'),
     "sensor readings.s2 missing; every state needs its readings"),
]


def _toml_text(edit: tuple[str, str]) -> str:
    old, new = edit
    assert old in BASE
    return BASE.replace(old, new, 1)


@pytest.mark.parametrize(("case", "edit", "message"), BAD, ids=[c for c, _, _ in BAD])
def test_bad_toml_file_gives_one_line(case: str, edit: tuple[str, str], message: str,
                                      tmp_path: Path) -> None:
    path = tmp_path / f"{case}.toml"
    path.write_text(_toml_text(edit))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: {message}")) as info:
        load_task(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(("case", "edit", "message"), BAD, ids=[c for c, _, _ in BAD])
def test_bad_json_file_gives_one_line(case: str, edit: tuple[str, str], message: str,
                                      tmp_path: Path) -> None:
    import tomllib

    doc = tomllib.loads(_toml_text(edit))
    path = tmp_path / f"{case}.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: {message}")) as info:
        load_task(path)
    assert "\n" not in str(info.value)


def test_unknown_action_in_a_strategy(tmp_path: Path) -> None:
    path = tmp_path / "strategy.toml"
    path.write_text(BASE.replace("[actions.A1]", '[strategies.x]\ns1 = "A3"\n[actions.A1]'))
    with pytest.raises(ModelValidationError, match=re.escape(
            f"{path}: strategy 'x', state 's1': unknown action 'A3'")):
        load_task(path)


def test_duplicate_json_key_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "dup.json"
    path.write_text('{"format": "jostle-task/1", "name": "d", "states": ["a", "G"], '
                    '"goal": ["G"], "actions": {"go": {"a": "G", "a": "a"}}}')
    with pytest.raises(TaskFileError, match="'a'"):
        load_task(path)


def test_duplicate_toml_key_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "dup.toml"
    path.write_text(_toml_text((A1_S1, 's1 = "G"\ns1 = "s2"')))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: invalid TOML: Cannot overwrite")):
        load_task(path)


def test_underflowing_probability_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "tiny.toml"
    path.write_text(_toml_text((A1_S1, 's1 = { G = "1e-400", s1 = 1 }')))
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: action 'A1', state 's1'")):
        load_task(path)


def test_huge_exponent_does_not_hang(tmp_path: Path) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(_toml_text((A1_S1, 's1 = { G = "1e-100000000", s1 = "1" }')))
    code = (f"from jostle.io.files import load_task\ntry:\n    load_task({str(path)!r})\n"
            "except Exception as e:\n    print(type(e).__name__)\n")
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=3, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail("loading a file with probability '1e-100000000' took more than 3 s")
    assert out.stdout.strip() in ("TaskFileError", "ModelValidationError")


@pytest.mark.parametrize(("content", "suffix", "message"), [
    (b"format = ", ".toml", "invalid TOML"),
    (b'{"format": ', ".json", "invalid JSON at line 1"),
    (b"\xff\xfe", ".toml", "not UTF-8 text"),
    (b"[1, 2]", ".json", "the document must be a table/object"),
    (b"format = 1", ".yaml", "unknown file type '.yaml'; expected .toml or .json"),
    (b"[" * 100_000, ".json", "JSON nested too deeply"),
])
def test_unreadable_documents(content: bytes, suffix: str, message: str, tmp_path: Path) -> None:
    path = tmp_path / f"doc{suffix}"
    path.write_bytes(content)
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: {message}")):
        read_document(path)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.toml"
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: no such file")):
        load_task(path)


def test_the_issue_example_loads(tmp_path: Path) -> None:
    # the TOML of the issue (three-state, figure 1.17) is exactly jostle.tasks.three_state()
    path = tmp_path / "three-state.toml"
    path.write_text(BASE + '[sensor]\ntype = "goal"\n')
    task = load_task(path)
    ref = jostle.tasks.three_state()
    assert task.model.equals(ref.model) and task.state_names == ref.state_names
    assert np.array_equal(task.goal, ref.goal) and np.array_equal(task.start, ref.start)


def test_save_writes_atomically_and_json_is_plain(tmp_path: Path) -> None:
    task = get("partial-adversary").task()
    path = tmp_path / "t.json"
    save_task(task, path)
    doc = json.loads(path.read_text())
    assert doc["format"] == "jostle-task/1" and doc["actions"]["A"]["s2"][1] == {
        "G": "1/2", "s2": "1/2"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.json"]  # no temporary left over
    save_task(task, tmp_path / "t.toml")
    assert load_task(tmp_path / "t.toml").model.equals(task.model)


def test_load_strategy(tmp_path: Path) -> None:
    task = get("three-state").task()
    assert load_strategy(task, "uniform").name == "uniform"
    assert load_strategy(task, "always-A1").name == "always-A1"
    f = tmp_path / "mine.toml"
    f.write_text('information = "state"\ns1 = "A1"\ns2 = { A1 = "1/4", A2 = "3/4" }\n')
    s = load_strategy(task, str(f))
    assert s.name == "mine" and s.table_exact is not None
    assert s.table_exact[(1, 1)] == pytest.approx(0.75)
    bad = tmp_path / "bad.toml"
    bad.write_text('information = "knowledge"\n')
    with pytest.raises(TaskFileError, match=re.escape(
            f"{bad}: information 'knowledge'; expected 'state' or 'reading'")):
        load_strategy(task, str(bad))
    with pytest.raises(TaskFileError, match=re.escape(
            "unknown strategy 'nope'; expected one of ['uniform', 'always-A1', 'biased', "
            "'blind-uniform'] or a strategy file (.toml/.json)")):
        load_strategy(task, "nope")


@pytest.mark.parametrize("path", sorted(Path(__file__).resolve().parents[2].glob(
    "examples/tasks/*.toml")), ids=lambda p: p.name)
def test_shipped_example_files_load_and_round_trip(path: Path, tmp_path: Path) -> None:
    task = load_task(path)
    save_task(task, tmp_path / "again.json")
    assert load_task(tmp_path / "again.json").model.equals(task.model)


# -- large TOML documents: rtoml first, tomllib on any refusal ----------------------------------
def _padded(body: str) -> str:
    """``body`` after a comment that takes it past the rtoml threshold."""
    from jostle.io._toml import _RTOML_MIN_CHARS

    return "# " + "x" * _RTOML_MIN_CHARS + "\n" + body


def test_large_toml_reads_the_same_through_rtoml(tmp_path: Path) -> None:
    pytest.importorskip("rtoml")
    import tomllib

    from jostle.io._toml import loads_toml

    text = _padded('a = "1/3"\nb = [1, 2.5, "x"]\n[t]\nu = { v = 0.25 }\n')
    assert loads_toml(text) == tomllib.loads(text)


@pytest.mark.parametrize(("body", "want"), [
    ("x = 99999999999999999999999\n", {"x": 99999999999999999999999}),  # beyond rtoml's i64
    ("x = 1e999\n", {"x": float("inf")}),  # rtoml refuses the overflow, tomllib reads inf
])
def test_large_toml_that_rtoml_refuses_goes_to_tomllib(body: str, want: dict) -> None:
    from jostle.io._toml import loads_toml

    assert loads_toml(_padded(body)) == want


def test_large_bad_toml_keeps_tomllibs_message(tmp_path: Path) -> None:
    p = tmp_path / "big.toml"
    p.write_text(_padded("a = 1\na = 2\n"), encoding="utf-8")
    with pytest.raises(TaskFileError, match=r"invalid TOML: Cannot overwrite a value"):
        read_document(p)


@pytest.mark.parametrize("text", [
    ".".join(["a"] * 50_000) + " = 1\n",                  # a dotted key (tomllib: ~45 s)
    "x = 1\n[" + ".".join(["a"] * 50_000) + "]\ny = 2\n",  # a table header
])
def test_long_dotted_keys_are_refused_at_once(text: str, tmp_path: Path) -> None:
    import time

    p = tmp_path / "keys.toml"
    p.write_text(text, encoding="utf-8")
    t0 = time.perf_counter()
    with pytest.raises(TaskFileError, match=r"keys.toml: line \d: a key of more than 1000 dotted"):
        read_document(p)
    assert time.perf_counter() - t0 < 2.0


def test_many_dots_elsewhere_are_fine(tmp_path: Path) -> None:
    from jostle.io._toml import loads_toml

    text = "a.b.c = 1\nx = [" + ", ".join(["0.5"] * 5000) + "]\ns = \"" + "." * 5000 + "\"\n"
    assert loads_toml(text)["x"][0] == 0.5
