"""``jostle learn``: JSON shape, figures against the library, the written task file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tests.learn import _logs

from jostle.cli import main
from jostle.errors import TaskFileError
from jostle.io import load_task, load_task_with_sets
from jostle.io.files import sidecar_path
from jostle.learn import count_transitions, learn_task
from jostle.model.ambiguity import IntervalSet, L1BallSet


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


@pytest.mark.parametrize(("bound", "suffix"), [("weissman", ".json"), ("clopper-pearson", ".toml"),
                                             ("clopper-pearson", ".json")])
def test_writes_sets_inline_and_round_trips(log: Path, tmp_path: Path, bound: str, suffix: str,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """learn -> file -> load gives the learned task and the same sets (no sidecar)."""
    target = tmp_path / f"learned{suffix}"
    assert main(["learn", str(log), "--goal", "G", "--bound", bound, "-o", str(target)]) == 0
    assert "with probability >= 95% over the data" in capsys.readouterr().out
    assert not sidecar_path(target).exists()
    lt = learn_task(count_transitions(log), ["G"], bound=bound, name=log.stem)
    task, sets = load_task_with_sets(target)
    assert task.state_names == ("a", "b", "G")
    assert task.model.equals(lt.task.model)
    assert task.prob_exact == lt.task.prob_exact  # the empirical fractions n(s,a,t)/n(s,a)
    _assert_same_sets(sets, lt.ambiguity)
    assert load_task(target).model.equals(lt.task.model)  # the point loader: the nominal task


def _assert_same_sets(got: object, want: object) -> None:
    assert type(got) is type(want)
    assert isinstance(got, IntervalSet | L1BallSet) and isinstance(want, IntervalSet | L1BallSet)
    np.testing.assert_array_equal(got.row_ptr, want.row_ptr)
    np.testing.assert_array_equal(got.succ, want.succ)
    if isinstance(want, IntervalSet):
        assert isinstance(got, IntervalSet)
        np.testing.assert_array_equal(got.lower, want.lower)
        np.testing.assert_array_equal(got.upper, want.upper)
    else:
        assert isinstance(got, L1BallSet)
        np.testing.assert_array_equal(got.center_prob, want.center_prob)
        # a radius >= 2 is written as 2: the same set (the whole simplex)
        np.testing.assert_array_equal(got.radius, np.minimum(want.radius, 2.0))


@pytest.mark.parametrize("bound", ["weissman", "clopper-pearson"])
def test_analyze_learned_file_gives_the_band(log: Path, tmp_path: Path, bound: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """``jostle analyze`` on the written file: the nominal figures and the learned band per state."""
    target = tmp_path / "learned.toml"
    assert main(["learn", str(log), "--goal", "G", "--bound", bound, "-o", str(target)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(target), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    band = learn_task(count_transitions(log), ["G"], bound=bound).expected_steps()
    iv = out["intervals"]
    assert iv["kind"] == ("l1-ball" if bound == "weissman" else "intervals")
    for s in ("a", "b"):
        point, lower, upper = band.by_state[s]
        assert out["states"][s]["expected_steps_worst"] == pytest.approx(point, rel=1e-9)
        # the band is certified at tol 1e-6 (LearnedTask.expected_steps), analyze at 1e-9
        assert iv["states"][s]["expected_steps_worst"] == pytest.approx(upper, rel=2e-6)
        assert iv["states"][s]["expected_steps_best"] == pytest.approx(lower, rel=2e-6)
        assert lower < point < upper
    assert iv["start"]["p_reach_worst"] == pytest.approx(1.0, abs=1e-9)
    assert main(["analyze", str(target)]) == 0
    text = capsys.readouterr().out
    assert "ambiguity sets (" in text and "E[steps] worst = " in text


LEGACY = Path(__file__).resolve().parents[1] / "data" / "legacy"


@pytest.mark.parametrize(("name", "bound"), [("learned-weissman.json", "weissman"),
                                             ("learned-cp.toml", "clopper-pearson")])
def test_legacy_sidecar_is_still_read(name: str, bound: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """Files written by the sidecar-era ``jostle learn -o`` load with their sets and analyse."""
    path = LEGACY / name
    lt = learn_task(count_transitions(LEGACY / "learn-runs.csv"), ["G"], bound=bound)
    task, sets = load_task_with_sets(path)
    assert task.model.equals(lt.task.model)
    assert sets is not None
    np.testing.assert_array_equal(sets.succ, lt.ambiguity.succ)
    if isinstance(lt.ambiguity, IntervalSet):
        assert isinstance(sets, IntervalSet)
        np.testing.assert_array_equal(sets.lower, lt.ambiguity.lower)
        np.testing.assert_array_equal(sets.upper, lt.ambiguity.upper)
    else:
        assert isinstance(sets, L1BallSet)
        np.testing.assert_array_equal(sets.radius, lt.ambiguity.radius)  # not clipped there
        np.testing.assert_array_equal(sets.center_prob, lt.ambiguity.center_prob)
    assert main(["analyze", str(path), "--json"]) == 0
    iv = json.loads(capsys.readouterr().out)["intervals"]
    band = lt.expected_steps()
    assert iv["states"]["a"]["expected_steps_worst"] == pytest.approx(band.by_state["a"][2],
                                                                     rel=2e-6)
    # learning again to the same path writes the sets inline and removes the stale sidecar
    copy = tmp_path / name
    copy.write_bytes(path.read_bytes())
    sidecar_path(copy).write_bytes(sidecar_path(path).read_bytes())
    assert main(["learn", str(LEGACY / "learn-runs.csv"), "--goal", "G", "--bound", bound,
                 "-o", str(copy)]) == 0
    assert not sidecar_path(copy).exists()
    _assert_same_sets(load_task_with_sets(copy)[1], lt.ambiguity)


def test_bad_legacy_sidecar_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "learned.toml"
    path.write_bytes((LEGACY / "learned-cp.toml").read_bytes())
    side = json.loads(sidecar_path(LEGACY / "learned-cp.toml").read_text())
    side["rows"][0]["intervals"]["a"] = [0.5, 0.2]
    sidecar_path(path).write_text(json.dumps(side))
    assert main(["analyze", str(path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "learned.toml.sets.json" in err[0]
    assert "lower exceeds upper" in err[0]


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


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.update(format="other/1"), "format 'other/1'; expected 'jostle-confidence-sets/1'"),
    (lambda d: d.update(rows={}), "'rows' must be a list of sets"),
    (lambda d: d["rows"][0].update(state="zz"), "row 0: unknown state or action 'zz'/'move'"),
    (lambda d: d["rows"][0]["intervals"].update(zz=[0, 1]), "row 0, next state 'zz': unknown state"),
    (lambda d: d["rows"][0]["intervals"].update(a=[0, "x"]), "malformed fraction 'x'"),
    (lambda d: d["rows"][0]["intervals"].update(a=[0]), "row 0, next state 'a': [0]; expected "
     "[lower, upper]"),
    (lambda d: d["rows"].pop(), "state 'b', action 'move' has no set"),
    (lambda d: d["rows"][1].update(center=d["rows"][1].pop("intervals")),
     "row 1: expected a non-empty table 'intervals' "
     "(one kind per file)"),
])
def test_malformed_legacy_sidecars_are_one_line(tmp_path: Path, edit: Any, message: str) -> None:
    path = tmp_path / "learned.toml"
    path.write_bytes((LEGACY / "learned-cp.toml").read_bytes())
    side = json.loads(sidecar_path(LEGACY / "learned-cp.toml").read_text())
    edit(side)
    sidecar_path(path).write_text(json.dumps(side))
    with pytest.raises(TaskFileError) as info:
        load_task_with_sets(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{sidecar_path(path)}: "), text
    assert message in text, text
    assert load_task(path).n_states == 3  # the point loader ignores the sidecar
