"""``jostle plane``: machine-readable shapes, errors, figures, resumable sweeps."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from jostle.cli import main


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> object:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_thresholds_json_shape(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, ["plane", "thresholds", "--json"])
    assert isinstance(out, dict) and set(out) == {"sensed", "true"}
    assert out["sensed"] == pytest.approx(14 / math.sqrt(3), abs=1e-12)  # thesis 8.1
    assert out["true"] == pytest.approx(7 + 14 / math.sqrt(3), abs=1e-12)  # thesis 15.1
    out = _json(capsys, ["plane", "thresholds", "--sigma-sense", "1", "--sigma-vel", "0.1",
                         "--json"])
    assert out["sensed"] == pytest.approx(3 / math.sqrt(1 - 0.09), abs=1e-12)


def test_thresholds_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plane", "thresholds"]) == 0
    text = capsys.readouterr().out
    assert "closed form" in text and "worst-case search" in text and "8.0829" in text


def test_velocity_json_shape(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "v.png"
    out = _json(capsys, ["plane", "velocity", "--points", "11", "--json", "--plot", str(png)])
    assert isinstance(out, dict) and set(out) == {"a0", "curve"}
    assert 2.8 < out["a0"] < 3.1
    assert len(out["curve"]) == 11 and all(len(p) == 2 for p in out["curve"])
    assert out["curve"][0][1] > 0 > out["curve"][-1][1]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    disk = _json(capsys, ["plane", "velocity", "--points", "3", "--motion", "disk", "--step",
                          "0.5", "--json"])
    assert 2.8 < disk["a0"] < 3.1  # the disk law needs about twice the step for a0 ≈ 3


def test_times_json_shape(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["plane", "times", "--goal-radius", "3", "--start", "10", "--step", "1",
            "--trials", "400", "--seed", "7", "--json"]
    out = _json(capsys, argv)
    assert isinstance(out, dict) and set(out) == {"diffusion", "simulated"}
    sim = out["simulated"]
    assert set(sim) == {"mean", "ci95", "trials"} and sim["trials"] == 400
    assert sim["ci95"][0] < sim["mean"] < sim["ci95"][1]
    assert 0 < out["diffusion"] < sim["mean"] * 1.5
    assert _json(capsys, argv) == out  # same seed, same numbers


def test_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plane", "times", "--goal-radius", "0", "--start", "10", "--json"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "goal_radius=0.0: expected a positive number" in err
    assert main(["plane", "thresholds", "--sigma-sense", "-1"]) == 1
    assert "sigma=-1.0" in capsys.readouterr().err
    assert main(["plane", "thresholds", "--sigma-vel", "1.5"]) == 1
    assert "rel_sigma=1.5" in capsys.readouterr().err
    assert main(["plane", "velocity", "--motion", "hop"]) == 2


def test_sweep_store_resume(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    store = tmp_path / "chunks"
    argv = ["plane", "sweep", "--goal-radii", "2,4", "--starts", "8", "--biases", "0,2",
            "--step", "1", "--trials", "150", "--seed", "3", "--store", str(store), "--json"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    first = json.loads(cap.out)
    assert "0 chunks loaded, 4 computed" in cap.err
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert "4 chunks loaded, 0 computed" in cap.err
    second = json.loads(cap.out)
    assert [r["simulated"] for r in first["rows"]] == [r["simulated"] for r in second["rows"]]
    assert [(r["goal_radius"], r["bias"]) for r in first["rows"]] == [
        (2.0, 0.0), (4.0, 0.0), (2.0, 2.0), (4.0, 2.0)]
    assert first["seed"] == 3


def test_sweep_text_and_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "t.png"
    assert main(["plane", "sweep", "--goal-radii", "3", "--starts", "8,12", "--step", "1",
                 "--trials", "100", "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "diffusion" in text and "sim mean" in text
    assert png.stat().st_size > 1000


def test_simulate(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "traj.png"
    out = _json(capsys, ["plane", "simulate", "--goal-radius", "2", "--start", "9", "--step",
                         "1", "--trials", "200", "--plot", str(png), "--trajectories", "3",
                         "--json"])
    assert out["n_episodes"] == 200 and out["seed"] == 0 and "0.5" in out["quantiles"]
    assert png.exists()


def test_times_on_dask(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("distributed")
    base = ["plane", "times", "--goal-radius", "3", "--start", "8", "--step", "1", "--trials",
            "300", "--seed", "1", "--json"]
    serial = _json(capsys, base)
    dask = _json(capsys, [*base, "--backend", "dask", "--workers", "1"])
    assert dask == serial


def test_import_pulls_no_optional_dependency() -> None:
    code = ("import sys, jostle, jostle.continuous, jostle.mc, jostle.commands.plane, "
            "jostle.plotting.plane; bad = [m for m in ('matplotlib', 'dask', 'distributed', "
            "'shapely', 'gymnasium') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-Werror", "-c", code], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "[]"
