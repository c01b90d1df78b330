"""``jostle reproduce`` in-process: exit status, the files, and the results.json contract."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from jostle.cli import main
from jostle.report.framework import KINDS


def _schema(doc: dict[str, Any]) -> None:
    """The JSON contract: a kind per check, a calibrated list per section, headline counts."""
    checks = [c for s in doc["sections"] for c in s["checks"]]
    summ = doc["summary"]
    assert summ["checks"] == len(checks)
    assert summ["predictions"] == sum(c["kind"] == "prediction" for c in checks)
    assert summ["calibrations"] == sum(c["kind"] == "calibration" for c in checks)
    assert summ["predictions"] + summ["calibrations"] == summ["checks"]
    assert summ["headline"].startswith(
        f"{summ['checks']} checks: {summ['predictions']} predictions, "
        f"{summ['calibrations']} calibrations, ")
    for s in doc["sections"]:
        assert isinstance(s["calibrated"], list)
        for cp in s["calibrated"]:
            assert {"name", "value", "target", "fit"} <= set(cp)
            assert {"method", "range", "objective_value", "evaluations", "seed"} <= set(cp["fit"])
        for c in s["checks"]:
            assert c["kind"] in KINDS
            assert {"name", "computed", "expected", "passed", "role"} <= set(c)


def test_reproduce_quick_foundation(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--only", "foundation", "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    _schema(doc)
    assert doc["meta"]["quick"] is True and doc["meta"]["refit"] is False
    assert [s["id"] for s in doc["sections"]] == ["fig1.17", "random-walks", "keys", "grid"]
    assert doc["summary"]["calibrations"] == 0
    assert doc["summary"]["headline"].endswith("0 calibrations, all passed")
    assert doc["summary"]["roles"]["solver-check"] >= 1
    page = (out / "index.html").read_text(encoding="utf-8")
    assert doc["summary"]["headline"] in page
    assert all((out / f).is_file() for s in doc["sections"] for f in s["figures"])


def test_reproduce_rejects_unknown_topic(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--quick", "--only", "nope", "--out", str(tmp_path)]) != 0
    assert "nope" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_quick_refit_plane_and_peg(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--refit", "--only", "plane,peg",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    _schema(doc)
    assert doc["meta"]["refit"] is True
    cal = {cp["name"]: cp for s in doc["sections"] for cp in s["calibrated"]}
    assert set(cal) == {"step", "sensed_gain"}
    assert cal["step"]["value"] == 0.25 and cal["step"]["target"] == "fig1.9/a0"
    # --refit: the peg's record is this run's fit (quick budget), not the cached one
    assert cal["sensed_gain"]["fit"]["budget"] == "3000 runs per gain"
    assert cal["sensed_gain"]["value"] == 0.8
    assert doc["summary"]["calibrations"] == 4  # a0, fast quadrant, and each fit's currency
    assert any("sensitivity" in f for s in doc["sections"] for f in s["figures"])
