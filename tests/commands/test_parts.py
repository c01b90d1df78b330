"""The ``jostle parts`` CLI in process, and Goldberg's plan against jostle's guaranteed planner."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from jostle.cli import main
from jostle.commands.parts import orient_crosscheck
from jostle.continuous.parts import Part, builtin_part, squeeze_function, squeeze_plan

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "continuous" / "parts"))
from _parts_brute import random_star


def test_rest_json_fixed_shape(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "rest", "rectangle-3x1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["part"] == "rectangle-3x1" and d["model"] == "quasi-static"
    assert [s["pose"] for s in d["stable"]] == [0, 1, 2, 3]
    long_ = sum(s["probability"] for s in d["stable"] if s["down_angle_deg"] in (90.0, 270.0))
    assert long_ == pytest.approx(2 / math.pi * math.atan(3), abs=1e-12)
    assert {round(s["height"], 12) for s in d["stable"]} == {0.5, 1.5}


def test_rest_part_file_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "tri.toml"
    f.write_text('format = "jostle-part/1"\nname = "tri"\nvertices = [[0,0],[4,0],[0,3]]\n')
    assert main(["parts", "rest", str(f)]) == 0
    assert "part 'tri'" in capsys.readouterr().out
    f.write_text('format = "jostle-part/1"\nname = "bad"\nvertices = [[0,0],[1,1],[1,0],[0,1]]\n')
    assert main(["parts", "rest", str(f)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "edges 0 and 2 intersect" in err


def test_orient_json_fixed_shape(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "orient", "rectangle-2x1", "--json", "--crosscheck"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["length"] == 2 and len(d["plan_deg"]) == 2
    assert d["period_deg"] == pytest.approx(180.0)
    assert d["crosscheck"]["length"] == 2 and d["crosscheck"]["exists"]


@pytest.mark.parametrize("seed", range(10))
def test_goldberg_matches_the_guaranteed_planner(seed: int) -> None:
    part = Part("star", random_star(6 + seed, 100 + seed, jitter=0.7))
    s = squeeze_function(part)
    c = orient_crosscheck(s)
    assert c["exists"] and c["length"] == squeeze_plan(s).length


@pytest.mark.parametrize("name", ["rectangle-2x1", "triangle-3-4-5", "L-shape", "trapezoid",
                                  "thesis-peg", "rectangle-1x1"])
def test_builtins_match_the_guaranteed_planner(name: str) -> None:
    s = squeeze_function(builtin_part(name))
    assert orient_crosscheck(s)["length"] == squeeze_plan(s).length


def test_shake_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "shake", "L-shape", "--target", "0", "--sensor", "camera",
                 "--episodes", "4000", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    h = d["hard_shake"]
    assert h["certified"]["value"] == pytest.approx(h["closed_form"], rel=1e-9)
    assert h["time_to_success"]["cdf"][1] == pytest.approx(h["probability"], abs=1e-12)
    se = math.sqrt(1 - h["probability"]) / h["probability"] / math.sqrt(4000)
    assert abs(h["simulated"]["mean"] - h["closed_form"]) < 4.5 * se
    mix = d["best_mix"]
    assert mix["expected_from_drop"] < h["closed_form"]
    assert set(mix["strategy"].values()) <= {"shake", "tap", "vibrate"}


def test_shake_text_and_bad_target(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "shake", "rectangle-2x1", "--target", "1", "--episodes", "2000"]) == 0
    out = capsys.readouterr().out
    assert "closed form 1/p" in out and "tap model (ours)" in out
    assert main(["parts", "shake", "rectangle-2x1", "--target", "7"]) == 1
    assert "target pose 7" in capsys.readouterr().err


def test_figures(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    for cmd in (["rest", "L-shape"], ["orient", "trapezoid"],
                ["shake", "L-shape", "--target", "0", "--episodes", "1000"],
                ["tilt", "triangle-3-4-5", "--tray", "10", "8"],
                ["rest", "trapezoid", "--model", "physics", "--drops", "100"]):
        path = tmp_path / f"{cmd[0]}-{len(cmd)}.png"
        assert main(["parts", *cmd, "--figure", str(path)]) == 0
        assert path.stat().st_size > 1000
    _ = np


@pytest.mark.parametrize(("a", "b"), [(2.0, 1.0), (3.0, 1.0), (5.0, 4.0)])
def test_jaw_error_tolerance_of_a_rectangle_closed_form(a: float, b: float) -> None:
    from jostle.continuous.parts.analysis import rectangle_jaw_tolerance
    from jostle.report.sections.parts import jaw_error_analysis

    s = squeeze_function(builtin_part(f"rectangle-{a:g}x{b:g}"))
    r = jaw_error_analysis(s, tol_deg=0.005)
    gold = math.degrees(rectangle_jaw_tolerance(a, b))
    assert gold - 0.005 <= r["eps_star_deg"] <= gold + 1e-9


def test_jaw_error_rows_and_randomized_recovery(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "orient", "rectangle-2x1", "--json", "--jaw-error", "5", "25"]) == 0
    d = json.loads(capsys.readouterr().out)["jaw_error"]
    small, large = d["rows"]
    assert small["guaranteed_exists"] and small["guaranteed_squeezes"] == 2
    assert not large["guaranteed_exists"] and large["guaranteed_squeezes"] == "inf"
    assert 2 < small["randomized_expected_squeezes"] < large["randomized_expected_squeezes"] < 10


def test_jaw_error_task_outcome_sets_grow() -> None:
    from jostle.continuous.parts import squeeze_task

    s = squeeze_function(builtin_part("trapezoid"))
    t0 = squeeze_task(s)
    t1 = squeeze_task(s, eps=math.radians(20))
    # deterministic without error; some (state, action) with several adversary rows with it
    assert t0.model.n_rows == t0.model.n_pairs
    assert t1.model.n_rows > t1.model.n_pairs


def test_tilt_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "tilt", "triangle-3-4-5", "--tray", "10", "8", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["guaranteed_exists"] and d["tilts"] == len(d["plan"]) >= 1
    assert d["storyboard"][-1]["knowledge"] == [d["final_state"]]
    assert main(["parts", "tilt", "rectangle-2x1", "--tray", "6", "4"]) == 0
    assert "no guaranteed tilting plan" in capsys.readouterr().out


def test_rest_3d_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parts", "rest", "box-3x2x1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["model"] == "quasi-static" and len(d["stable"]) == 6
    assert all(len(s["down"]) == 3 and "down_angle_deg" not in s for s in d["stable"])
    assert sum(s["probability"] for s in d["stable"]) == pytest.approx(1.0, abs=1e-12)
