"""``jostle learn``: JSON shape, figures against the library, the written task file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.learn import _logs

from jostle.cli import main
from jostle.io import load_task
from jostle.learn import count_transitions, learn_task


@pytest.fixture
def log(tmp_path: Path) -> Path:
    cols = _logs.simulate(400, rng=np.random.default_rng(3))
    return _logs.write_csv(tmp_path / "runs.csv", cols)


def test_json_output(log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["learn", str(log), "--goal", "G", "--json", "--bound", "clopper-pearson",
                 "--confidence", "0.9"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"states", "pairs", "unvisited", "confidence", "bound", "expected_steps"} <= set(out)
    assert out["states"] == 3 and out["pairs"] == 2 and out["unvisited"] == []
    assert out["confidence"] == 0.9 and out["bound"] == "clopper-pearson"
    band = learn_task(count_transitions(log), ["G"], confidence=0.9,
                      bound="clopper-pearson").expected_steps()
    e = out["expected_steps"]
    assert e["point"] == pytest.approx(band.point, rel=1e-12)
    assert e["lower"] == pytest.approx(band.lower, rel=1e-12)
    assert e["upper"] == pytest.approx(band.upper, rel=1e-12)
    assert e["lower"] < e["point"] < e["upper"]


def test_writes_task_and_sets(log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "learned.json"
    assert main(["learn", str(log), "--goal", "G", "-o", str(target)]) == 0
    text = capsys.readouterr().out
    assert "with probability >= 95% over the data" in text
    task = load_task(target)
    assert task.state_names == ("a", "b", "G")
    sets = json.loads((tmp_path / "learned.json.sets.json").read_text())
    assert sets["bound"] == "weissman" and len(sets["rows"]) == 2
    # analyse the written file: the point estimate again
    assert main(["analyze", str(target), "--json"]) == 0


def test_inf_and_unvisited(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "l.csv"
    p.write_text("episode,step,state,action,next_state\n0,0,a,push,b\n0,1,b,pull,G\n")
    assert main(["learn", str(p), "--goal", "G", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["expected_steps"]["upper"] == "inf"
    assert sorted(out["unvisited"]) == ["a/pull", "b/push"]


def test_bad_goal_is_one_line_error(log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["learn", str(log), "--goal", "nowhere"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'nowhere' not in the log" in err[0]
