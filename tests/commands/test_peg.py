"""The ``jostle peg`` CLI, in process (thesis ch. 1.1)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from jostle.cli import main


def test_experiment_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["peg", "experiment", "--trials", "300", "--seed", "1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["trials"] == 300 and d["seed"] == 1
    assert d["fast_quadrant"] in {"Q1", "Q2", "Q3", "Q4"}
    assert set(d["quadrants"]) == {"Q1", "Q2", "Q3", "Q4"}
    for v in d["quadrants"].values():
        assert len(v["ci95"]) == 2 and v["trials"] > 0
    assert isinstance(d["markov_estimate"], float)
    assert isinstance(d["never_inserted"], int)
    assert d["camera"]["offset_quadrant"] == "Q1"


def test_experiment_text_parameters_and_figures(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    rc = main(["peg", "experiment", "--trials", "200", "--seed", "2", "--camera-x", "-60",
               "--camera-y", "-40", "--random-step", "2.0", "--figures", str(tmp_path)])
    assert rc == 0
    out, err = capsys.readouterr()
    assert "camera offset towards Q3" in out
    assert "seed 2" in out
    for name in ("peg-scene-blind", "peg-scene-clear", "peg-trajectories", "peg-start-plane",
                 "peg-histograms"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    assert "wrote" in err


def test_run_and_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["peg", "run", "--seed", "3", "--start", "-5", "-4", "0.5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["outcome"] in {"inserted", "censored", "false recognition"}
    assert d["start_quadrant"] == "Q3"
    assert main(["peg", "run", "--seed", "3"]) == 0
    assert "motions" in capsys.readouterr().out
    rc = main(["peg", "compare", "--trials", "40", "--seed", "4", "--horizon", "60",
               "--fallback-angles", "0", "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d["strategies"]) == {"randomized", "deterministic@0", "spiral"}


def test_bad_parameter_is_one_error_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["peg", "experiment", "--trials", "10", "--peg-w", "40"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("jostle: error: peg 40.0 x 18.0 mm")
    assert main(["peg", "experiment", "--trials", "0"]) == 1
    assert "n_episodes=0" in capsys.readouterr().err
    assert main(["peg", "experiment", "--strategy", "zigzag"]) == 2


def test_foundation_solver_matches_a_linear_solve_and_hand_values() -> None:
    pytest.importorskip("jostle.analysis.expected")
    import math

    import numpy as np

    from jostle.commands.peg import foundation_solver
    from jostle.continuous.peg.analysis import (
        PegParams,
        _chain_task,
        _solve_chain_linear,
        markov_estimate,
        run_trials,
    )

    tr = run_trials(PegParams(), n_episodes=1500, rng=4)
    mk = markov_estimate(tr, foundation_solver)
    assert mk.solver == "jostle.analysis.expected_steps"
    np.testing.assert_allclose(mk.expected, _solve_chain_linear(mk.probabilities) + 1.0,
                               rtol=1e-8)
    # a hand-made chain: from Q1 half the motions insert, half go to Q3; Q3 always inserts:
    # E[Q3] = 1, E[Q1] = 1 + E[Q3]/2 = 1.5; Q2 and Q4 only loop: inf
    counts = np.array([[0, 0, 5, 0, 5], [0, 1, 0, 0, 0], [0, 0, 0, 0, 7], [0, 0, 0, 1, 0]])
    task, _ = _chain_task(counts, np.ones(4))
    vals = foundation_solver(task)
    np.testing.assert_allclose(vals[[0, 2]], [1.5, 1.0], rtol=1e-9)
    assert math.isinf(vals[1]) and math.isinf(vals[3])
