"""``jostle analyze`` / ``jostle plan`` on model files (DRN, PRISM explicit), issue 11."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from jostle.errors import ModelValidationError, ParameterError

DATA = Path(__file__).resolve().parents[1] / "data" / "models"


def _run(argv: list[str]) -> int:
    from jostle.cli import main

    return main(argv)


@pytest.mark.parametrize("name", ["small.drn", "small.tra"])
def test_analyze_json(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["analyze", str(DATA / name), "--goal", "goal", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"task", "strategy", "states", "start", "seconds"}
    assert d["task"] == "small" and d["strategy"] == "uniform"
    assert set(d["seconds"]) == {"load", "solve"}
    assert all(v >= 0 for v in d["seconds"].values())
    first = next(iter(d["states"].values()))
    assert set(first) == {"p_reach_worst", "expected_steps_worst", "expected_steps_best"}
    # Pmin = 1/5 and Rmin = 10/7 at the initial state (hand-derived, tests/io/test_explicit.py)
    assert d["start"]["p_reach_worst"] == pytest.approx(0.2, abs=1e-10)
    assert d["start"]["expected_steps_best"] == pytest.approx(10 / 7, rel=1e-10)
    assert d["start"]["expected_steps_worst"] == "inf"


def test_analyze_relative_gap(capsys: pytest.CaptureFixture[str]) -> None:
    # --relative: P(reach) certified to upper - lower <= tol * lower, said in the JSON and text
    assert _run(["analyze", str(DATA / "small.drn"), "--goal", "goal", "--relative",
                 "--tol", "1e-8", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"task", "strategy", "states", "start", "seconds", "certified"}
    assert d["certified"]["p_reach_gap"] == "relative" and d["certified"]["tol"] == 1e-8
    assert 0 <= d["certified"]["p_reach_worst_max_gap"] <= 1e-8
    assert d["start"]["p_reach_worst"] == pytest.approx(0.2, rel=1e-8)
    assert _run(["analyze", str(DATA / "small.drn"), "--goal", "goal", "--relative"]) == 0
    assert "P(reach) relative gap <= " in capsys.readouterr().out
    assert _run(["analyze", str(DATA / "small.drn"), "--goal", "goal"]) == 0
    assert "P(reach) absolute gap <= " in capsys.readouterr().out


def test_analyze_text_and_actions(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["analyze", str(DATA / "chain.drn"), "--goal", "goal"]) == 0
    out = capsys.readouterr().out
    assert "E[steps] worst = 4.5" in out and "best = 2" in out
    # the choices as robot actions, uniformly at random: 0 -> {a, b} each 1/2, 1 -> {a, b}
    assert _run(["analyze", str(DATA / "chain.drn"), "--goal", "goal", "--choices", "actions",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # P(0->0) = 1/4, P(0->1) = 3/4, P(1->0) = 1/6, P(1->2) = 5/6:
    # y0 = 1 + y0/4 + 3 y1/4, y1 = 1 + y0/6  ->  y0 (1 - 1/4 - 1/8) = 7/4  ->  y0 = 14/5
    assert d["start"]["expected_steps_worst"] == pytest.approx(14 / 5, rel=1e-10)


def test_plan_optimal_is_rmin(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", str(DATA / "chain.drn"), "--goal", "goal", "--choices", "actions",
                 "--strategy", "optimal", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["start"]["expected_steps_worst"] == pytest.approx(2.0, rel=1e-10)


def test_goal_required_and_unknown(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["analyze", str(DATA / "small.drn")]) == 1
    err = capsys.readouterr().err
    assert "--goal LABEL is required for a model file" in err
    assert "labels in the file: ['a trap?', 'deadlock', 'goal', 'init']" in err
    assert _run(["plan", str(DATA / "small.drn"), "--goal", "x"]) == 1
    assert "goal label 'x' not in the file" in capsys.readouterr().err


def test_helpers_raise_typed_errors() -> None:
    import argparse

    from jostle.commands._model_files import load_model_task
    from jostle.commands.plan import resolve_task

    with pytest.raises(ParameterError, match="--goal LABEL is required"):
        load_model_task(str(DATA / "small.drn"), argparse.Namespace())
    with pytest.raises(ModelValidationError, match="goal label 'x' not in the file"):
        load_model_task(str(DATA / "small.drn"), argparse.Namespace(goal=["x"]))
    with pytest.raises(ParameterError, match="no goal label given"):
        resolve_task(str(DATA / "small.tra"), argparse.Namespace(goal=[], choices="adversary"))
    t = resolve_task(str(DATA / "small.tra"), argparse.Namespace(goal=["goal"],
                                                                  choices="actions"))
    assert t.action_names == ("a", "b", "c")
