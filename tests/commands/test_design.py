"""``jostle design``: JSON shape, options, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from jostle.cli import main

TASK = str(Path(__file__).resolve().parents[2] / "examples" / "tasks" / "three-state.toml")


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_json_shape_exact(capsys, tmp_path):
    out = _json(capsys, ["design", "sensor-partition", "--task", TASK, "--readings", "2", "--json",
                         "--plot", str(tmp_path / "l.png")])
    assert {"problem", "objective", "sense", "best", "evaluations", "landscape"} <= set(out)
    assert out["problem"] == "sensor-partition" and out["sense"] == "min"
    assert out["best"] == {"params": {"partition": "s1 | s2"}, "value": 1.0, "ci95": None}
    assert all({"params", "value"} <= set(p) for p in out["landscape"])
    assert (tmp_path / "l.png").stat().st_size > 0


def test_json_monte_carlo_has_paired_ci(capsys):
    out = _json(capsys, ["design", "sieve-hole", "--objective", "pass-probability", "--budget",
                         "16", "--episodes", "200", "--param", "hole=1:3", "--json"])
    assert out["best"]["ci95"][0] < out["best"]["value"] < out["best"]["ci95"][1]
    assert len(out["runner_up"]["difference_ci95"]) == 2


def test_resume_and_text_output(capsys, tmp_path):
    argv = ["design", "part-shape", "--budget", "9", "--method", "grid", "--resume",
            str(tmp_path / "store")]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert "best value" in first and "seed 0" in first
    assert len(list((tmp_path / "store").glob("*.json"))) == 9
    assert main(argv) == 0
    assert capsys.readouterr().out == first


@pytest.mark.parametrize("argv, msg", [
    (["design", "nope"], "problem='nope'"),
    (["design", "part-shape", "--param", "aspect=3:1"], "expected LO <= HI"),
    (["design", "part-shape", "--param", "nose=1"], "unknown parameter"),
    (["design", "part-shape", "--objective", "speed"], "--objective='speed'"),
    (["design", "part-shape", "--budget", "0"], "--budget=0"),
    (["design", "part-shape", "--backend", "ray"], "--backend='ray'"),
    (["design", "part-shape", "--scheduler", "tcp://x:1"], "use --backend dask"),
    (["design", "part-shape", "--method", "halving"], "expected a Monte-Carlo objective"),
    (["design", "sensor-partition", "--task", TASK], "--readings K"),
    (["design", "sensor-partition", "--task", TASK, "--readings", "0"], "--readings=0"),
    (["design", "peg-camera", "--episodes", "0"], "--episodes=0"),
    (["design", "part-shape", "--episodes", "10"], "--episodes applies to Monte-Carlo"),
    (["design", "part-shape", "--resume", __file__], "is a file; expected a directory"),
])
def test_errors_are_one_line(capsys, argv, msg):
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_scheduler_address_matches_serial(capsys):
    distributed = pytest.importorskip("distributed")
    argv = ["design", "sieve-hole", "--objective", "pass-probability", "--budget", "12",
            "--episodes", "100", "--seed", "3", "--json"]
    serial = _json(capsys, argv)
    with distributed.LocalCluster(n_workers=2, processes=False, dashboard_address=":0") as cluster:
        dask = _json(capsys, [*argv, "--backend", "dask", "--scheduler", cluster.scheduler_address])
    assert dask == serial
