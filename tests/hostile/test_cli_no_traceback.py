"""Every subcommand with hostile values: exit != 0, one line on stderr, no traceback, quickly.

The subcommands are found by walking the parser (``jostle --help`` lists them), so a command added
by another wing is covered without a line here.  CI runs a deterministic sample of options x
values; ``-m slow`` runs the whole product.  The cases named in issue 12 are listed apart, each
with the message it must give.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import random
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import jostle.tasks
from jostle.cli import build_parser, main
from jostle.commands._common import INT_RULES, OUTPUT_OPTIONS, harden_parser
from jostle.io.files import save_task

LONG = "x" * 5000
FLOAT_VALUES = ["nan", "inf", "-inf", "1e308", "-1e308", "", LONG, "1_0", "\u0663", "0x1p3",
                "1e0000000000009999999999"]
INT_VALUES = ["nan", "1.5", "99999999999999999999", "-99999999999999999999", "", LONG, "1_0",
              "\u0663", "1e3"]
SECONDS = 5.0  # per call


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    d = tmp_path_factory.mktemp("hostile")
    task = d / "t.json"
    save_task(jostle.tasks.three_state(), task)
    (d / "afile").write_text("")
    (d / "adir").mkdir()
    fifo = d / "fifo.toml"
    os.mkfifo(fifo)
    bad = d / "bad.json"
    bad.write_text('{"format": "jostle-task/1", "name": "b", "states": ["a", "G"], "goal": ["G"],'
                   ' "actions": {"x": {"a": {"G": "1e0000000000009999999999", "a": "0"}}}}')
    return {"dir": str(d), "task": str(task), "afile": str(d / "afile"), "adir": str(d / "adir"),
            "fifo": str(fifo), "bad": str(bad)}


def _leaves(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
            ) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(path), parser
    for s in subs:
        for name, sp in s.choices.items():
            yield from _leaves(sp, (*path, name))


def _filler(action: argparse.Action, files: dict[str, str]) -> list[str]:
    """A plausible value for a required option or positional."""
    n = action.nargs if isinstance(action.nargs, int) else 1
    if action.choices:
        return [str(next(iter(action.choices)))] * n
    if action.type in (int,) or getattr(action.type, "__name__", "") == "int":
        return ["3"] * n
    if action.type in (float,) or getattr(action.type, "__name__", "") == "float":
        return ["1"] * n
    if action.dest in OUTPUT_OPTIONS:
        return [str(Path(files["dir"]) / "out.png")] * n
    return [files["task"]] * n


def _base(parser: argparse.ArgumentParser, skip: argparse.Action,
          files: dict[str, str]) -> list[str]:
    argv: list[str] = []
    for a in parser._actions:
        if a is skip or isinstance(a, argparse._HelpAction):
            continue
        if not a.option_strings:
            argv += _filler(a, files)
        elif a.required:
            argv += [a.option_strings[-1], *_filler(a, files)]
    return argv


def _hostile(cmd: str, a: argparse.Action, files: dict[str, str]) -> list[str]:
    tname = getattr(a.type, "__name__", "")
    if tname == "float":
        return FLOAT_VALUES
    if tname == "int":
        return INT_VALUES + (["-1"] if a.dest in INT_RULES else [])
    if a.dest in OUTPUT_OPTIONS:
        kind = OUTPUT_OPTIONS[a.dest]
        return [files["adir"] if kind == "file" else files["afile"],
                str(Path(files["afile"]) / "below"), ""]
    if not a.option_strings and a.dest == "task":
        return [files["fifo"], "/dev/zero", files["adir"], files["bad"], LONG,
                str(Path(files["dir"]) / "missing.toml")]
    if a.choices:
        return [LONG, "\x1b[2J"]
    return []


def _cases(files: dict[str, str]) -> list[tuple[str, str, bool, list[str]]]:
    """(command, option, numeric, argv) for every option of every subcommand x hostile value."""
    parser = harden_parser(build_parser())
    out = []
    for cmd, leaf in _leaves(parser):
        for a in leaf._actions:
            if isinstance(a, argparse._HelpAction) or a.nargs == 0:
                continue
            n = a.nargs if isinstance(a.nargs, int) else 1
            numeric = getattr(a.type, "__name__", "") in ("int", "float")
            for v in _hostile(cmd, a, files):
                opt = [a.option_strings[-1]] if a.option_strings else []
                rest = _base(leaf, a, files)
                if a.option_strings:
                    argv = cmd.split() + rest + opt + [v] * n
                else:  # the positional replaced
                    argv = cmd.split() + [v] * n + rest
                out.append((cmd, a.dest, numeric, argv))
    return out


def _run(argv: list[str]) -> tuple[int, str, float]:
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, err.getvalue(), time.perf_counter() - t0


def _check(argv: list[str]) -> None:
    rc, err, dt = _run(argv)
    shown = " ".join(a if len(a) < 40 else a[:20] + "..." for a in argv)
    assert rc != 0, f"exit 0 for {shown}"
    assert err.count("\n") == 1 and err.endswith("\n"), f"{shown}: stderr {err[:600]!r}"
    assert "Traceback" not in err and "internal error" not in err, f"{shown}: {err[:600]}"
    assert len(err) < 2100, f"{shown}: a {len(err)}-character error line"
    assert dt < SECONDS, f"{shown}: {dt:.1f} s"


def test_every_subcommand_is_covered(files: dict[str, str]) -> None:
    cases = _cases(files)
    cmds = {c[0] for c in cases}
    for expected in ("analyze", "export", "plan", "compare", "reproduce", "plane times",
                     "peg run", "preimage gears", "preimage backchain"):
        assert expected in cmds
    assert len(cases) > 300


#: Numeric options sampled per subcommand in CI (all share one boundary; -m slow runs them all).
NUMERIC_PER_COMMAND = 6


def test_sampled_options_and_values(files: dict[str, str]) -> None:
    # one hostile value per option, every path/choice/positional option and a seeded sample of
    # the numeric ones per subcommand; the full product of options x values runs under -m slow
    rng = random.Random(12)
    groups: dict[tuple[str, str], list[list[str]]] = {}
    numeric: dict[str, list[tuple[str, str]]] = {}
    for cmd, dest, is_num, argv in _cases(files):
        if (cmd, dest) not in groups and is_num:
            numeric.setdefault(cmd, []).append((cmd, dest))
        groups.setdefault((cmd, dest), []).append(argv)
    chosen = [k for k in groups if not any(k in v for v in numeric.values())]
    for keys in numeric.values():
        chosen += rng.sample(keys, min(NUMERIC_PER_COMMAND, len(keys)))
    t0 = time.perf_counter()
    for key in chosen:
        _check(rng.choice(groups[key]))
    assert time.perf_counter() - t0 < 40


@pytest.mark.slow
def test_full_product(files: dict[str, str]) -> None:
    for *_, argv in _cases(files):
        _check(argv)


# --- the cases issue 12 names, each with its message -----------------------------------------

def _issue_cases(f: dict[str, str]) -> list[tuple[list[str], str]]:
    t = f["task"]
    return [
        (["analyze", t, "--tol", "nan"], "argument --tol: 'nan': expected a finite decimal"),
        (["analyze", t, "--tol", "2"], "--tol=2.0: expected a number > 0 and < 1"),
        (["analyze", t, "--tol", "inf"], "argument --tol: 'inf'"),
        (["compare", "three-state", "--max-states", "-1"], "--max-states=-1: expected an integer"),
        (["plan", "three-state", "--limit", "-1"], "--limit=-1: expected an integer >= 0"),
        (["plan", "three-state", "--strategy", "uniform", "--weights",
          "A1=1e0000000000009999999999"], "out of range"),
        (["plane", "times", "--goal-radius", "1", "--start", "5", "--outer", "-1"],
         "--outer=-1.0: expected a number > 0"),
        (["plane", "times", "--goal-radius", "1", "--start", "5", "--outer", "0"],
         "--outer=0.0: expected a number > 0"),
        (["plane", "times", "--goal-radius", "1", "--start", "5", "--outer", "nan"],
         "argument --outer: 'nan'"),
        (["plane", "times", "--goal-radius", "1", "--start", "90"], "expected a start inside"),
        (["peg", "run", "--start", "nan", "0", "0"], "argument --start: 'nan'"),
        (["preimage", "backchain", "--start", "inf", "0", "1", "1"], "argument --start: 'inf'"),
        (["preimage", "backchain", "--start", "nan", "0", "1", "1"], "argument --start: 'nan'"),
        (["preimage", "backchain", "--start", "1", "1", "1", "2"], "positive area"),
        (["preimage", "backchain", "--directions", "360", "--depth", "3"],
         "chains to explore; at most 100000"),
        (["plan", "three-state", "--max-states", "1", "--limit", "1_0"], "'1_0'"),
        (["reproduce", "--seed", "-1"], "--seed=-1: expected an integer in [0, "),
        (["reproduce", "--only", ","], "--only=',': expected comma-separated topics"),
        (["preimage", "gears", "--teeth", "100000", "100001"], "(100000, 100001)"),
        (["preimage", "gears", "--teeth", "20", "30", "--grid", "99999999"], "99999999"),
        (["export", t, "--to", "prism", "-o", str(Path(f["dir"]) / "x.prism"), "--steps",
          "99999999999999999999"], "out of range"),
        (["export", t, "--to", "prism", "-o", str(Path(f["dir"]) / "x.prism"), "--steps",
          "1073741824"], "exceeds PRISM's integer range (2^31-1)"),
        (["plane", "velocity", "--points", "99999999999"], "--points=99999999999: would need"),
        (["plane", "times", "--goal-radius", "1", "--start", "5", "--trials", "2147483648"],
         "--trials=2147483648: would need about"),
        (["plane", "velocity", "--step", "1e308"], "--step=1e+308: out of range"),
        (["preimage", "sieve", "--hole", "1", "--period", "4", "--height", "1e20"],
         "periods; at most 10000 are modelled"),
        (["analyze", f["fifo"]], "is a FIFO; expected a regular input file"),
        (["analyze", f["bad"]], "out of range (exponent beyond ±400)"),
        (["export", t, "--to", "prism", "-o", f["adir"]], "is a directory; expected a file path"),
        (["reproduce", "--out", f["afile"]], "is a file; expected a directory"),
        (["plane", "sweep", "--store", f["afile"]], "is a file; expected a directory"),
        (["peg", "experiment", "--figures", f["afile"]], "is a file; expected a directory"),
        (["plane", "velocity", "--plot", str(Path(f["afile"]) / "x.png")], "is not a directory"),
    ]


def test_issue_cases(files: dict[str, str]) -> None:
    for argv, message in _issue_cases(files):
        rc, err, dt = _run(argv)
        assert rc != 0 and err.count("\n") == 1, (argv, err)
        assert message in err, (argv, err)
        assert dt < SECONDS, (argv, dt)


def test_internal_errors_are_one_line(monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    from jostle.commands import plan

    def boom(*args: object, **kwargs: object) -> None:
        raise KeyError("a bug")

    monkeypatch.setattr(plan, "resolve_task", boom)
    assert main(["plan", "three-state"]) == 1
    err = capsys.readouterr().err
    assert err == ("jostle: internal error: KeyError: 'a bug' (set JOSTLE_DEBUG=1 for the "
                   "traceback)\n")
    monkeypatch.setenv("JOSTLE_DEBUG", "1")
    with pytest.raises(KeyError):
        main(["plan", "three-state"])

    def oom(*args: object, **kwargs: object) -> None:
        raise MemoryError

    monkeypatch.delenv("JOSTLE_DEBUG")
    monkeypatch.setattr(plan, "resolve_task", oom)
    assert main(["plan", "three-state"]) == 1
    assert capsys.readouterr().err.startswith("jostle: error: out of memory")


def test_unreachable_scheduler_fails_quickly() -> None:
    pytest.importorskip("distributed")
    rc, err, dt = _run(["plane", "times", "--goal-radius", "1", "--start", "5", "--trials", "10",
                        "--backend", "dask", "--scheduler", "tcp://127.0.0.1:1"])
    assert rc == 1 and err.count("\n") == 1 and "Timed out trying to connect" in err, err
    assert dt < 15
