"""CLI tests of ``jostle loops``: every subcommand's JSON, figures and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from jostle.cli import main


@pytest.mark.parametrize("cmd", ["drawer", "tap", "needle", "key"])
def test_loops_json(cmd: str, capsys: pytest.CaptureFixture[str]) -> None:
    extra = ["--cells", "41"] if cmd == "needle" else []
    assert main(["loops", cmd, "--trials", "4000", "--seed", "1", "--json", *extra]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("task", "p_attempt", "p_attempt_ci95", "expected_attempts", "simulated_mean",
                "simulated_ci95", "params"):
        assert key in out
    assert out["task"] == cmd
    lo, hi = out["simulated_ci95"]
    assert lo <= out["simulated_mean"] <= hi
    assert 0.0 < out["p_attempt"] <= 1.0


def test_loops_text_and_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fig = tmp_path / "drawer.png"
    assert main(["loops", "drawer", "--trials", "1000", "--figure", str(fig)]) == 0
    assert fig.stat().st_size > 1000
    assert "expected attempts" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["loops", "drawer", "--mu", "nan"],
                                  ["loops", "tap", "--trials", "0"],
                                  ["loops", "needle", "--thread", "2"],
                                  ["loops", "key", "--amplitude", "-1"]])
def test_loops_errors_are_one_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) in (1, 2)  # a bad value (1) or a usage error from the strict parser (2)
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err
