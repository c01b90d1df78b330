"""CLI tests of ``jostle navigate``: JSON schema, text, figure, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from jostle.cli import main


def test_navigate_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["navigate", "u-trap", "--strategy", "gradient", "--trials", "20", "--horizon", "500",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("world", "strategy", "trials", "success_rate", "mean_steps", "ci95", "censored", "analysis"):
        assert key in out
    assert out["success_rate"] == 0.0 and out["censored"] == 20
    an = out["analysis"]
    assert an["p_reach_worst"] == 0.0 and an["expected_steps_worst"] == "inf" and an["trap_cells"] > 0


def test_navigate_text_and_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fig = tmp_path / "n.png"
    assert main(["navigate", "u-trap", "--strategy", "navfn", "--trials", "5", "--figure", str(fig)]) == 0
    assert fig.stat().st_size > 1000
    assert "start in the trap set" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["navigate", "nowhere"], ["navigate", "u-trap", "--eta", "nan"],
                                  ["navigate", "u-trap", "--trials", "0"],
                                  ["navigate", "u-trap", "--step", "9"],
                                  ["navigate", "u-trap", "--sub", "99"]])
def test_navigate_errors_are_one_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) in (1, 2)
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err
