"""The report framework: check kinds and roles, calibrated parameters, headline counts, HTML."""

from __future__ import annotations

import json
import re

import pytest

from jostle.calibration import Calibrated, Fit
from jostle.errors import ParameterError
from jostle.report.framework import Check, Claim, Section
from jostle.report.reproduce import headline, render_html, summary


def _fit(value: float = 0.25) -> Fit:
    return Fit(method="grid", range=(0.0, 1.0), objective="x^2", objective_value=0.0,
               evaluations=5, optimum=value, resolution=0.05, seed=7, budget="100 runs")


def test_check_kind_default_and_validation() -> None:
    c = Check("x", 1.0, 1.0, 0.0, True)
    assert c.kind == "prediction" and c.role == "" and c.deviation == 0.0
    with pytest.raises(ParameterError, match=re.escape("kind='fit'")):
        Check("x", 1.0, 1.0, 0.0, True, kind="fit")
    with pytest.raises(ParameterError, match=re.escape("role='oracle'")):
        Check("x", 1.0, 1.0, 0.0, True, role="oracle")


def test_claim_check_carries_kind_role_and_key() -> None:
    claim = Claim("fig/x", "L1", "about 3", 3.0, abs_tol=0.5)
    c = claim.check(3.4, kind="calibration")
    assert c.passed and c.kind == "calibration" and c.claim == "fig/x"
    assert c.deviation == pytest.approx(0.4)
    d = claim.check(2.0, role="solver-check").to_dict()
    assert d["kind"] == "prediction" and d["role"] == "solver-check" and not d["passed"]
    assert d["deviation"] == pytest.approx(-1.0)


def test_calibrated_must_be_its_fits_output() -> None:
    ok = Calibrated(name="L", value=0.25, target="fig/x", fit=_fit(0.2679))
    assert ok.value == 0.25 and ok.to_dict()["fit"]["optimum"] == 0.2679
    with pytest.raises(ParameterError, match="is not its fit's value"):
        Calibrated(name="L", value=0.3, target="fig/x", fit=_fit(0.2679))


def _sections() -> list[Section]:
    cal = Calibrated(name="L", value=0.25, target="fig/x", fit=_fit())
    a = Section(id="a", title="A", claim="", thesis="", ours={}, model="", command="",
                checks=[Check("p1", 1.0, 1.0, 0.0, True), Check("p2", 2.0, 2.0, 0.0, True,
                                                                 role="solver-check"),
                        Check("c1", 3.0, 3.0, 0.1, True, kind="calibration")],
                calibrated=[cal])
    b = Section(id="b", title="B", claim="", thesis="", ours={}, model="", command="",
                checks=[Check("p3", 1.0, 2.0, 0.0, False)])
    return [a, b]


def test_summary_and_headline_count_kinds() -> None:
    secs = _sections()
    s = summary(secs)
    assert (s["checks"], s["predictions"], s["calibrations"]) == (4, 3, 1)
    assert s["roles"] == {"solver-check": 1} and s["calibrated_parameters"] == 1
    assert s["failed_checks"] == 1 and s["failed_sections"] == ["b"]
    assert headline(s) == "4 checks: 3 predictions, 1 calibrations, 1 failed, 1 section(s) failing"
    s_ok = summary(secs[:1])
    assert headline(s_ok) == "3 checks: 2 predictions, 1 calibrations, all passed"


def test_json_and_html_carry_labels() -> None:
    secs = _sections()
    doc = {"meta": {"jostle": "x", "quick": True, "seed": 1, "seconds": 0.0, "created": "now"},
           "sections": [s.to_dict() for s in secs], "summary": summary(secs)}
    doc = json.loads(json.dumps(doc))
    a = doc["sections"][0]
    assert [c["kind"] for c in a["checks"]] == ["prediction", "prediction", "calibration"]
    assert a["calibrated"][0]["name"] == "L" and a["calibrated"][0]["fit"]["evaluations"] == 5
    assert doc["sections"][1]["calibrated"] == []
    page = render_html(doc)
    assert "4 checks: 3 predictions, 1 calibrations, 1 failed" in page
    assert "Calibrated parameters" in page and "solver-check" in page
    assert "<tr class='calibration'>" in page
