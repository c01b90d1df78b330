"""The planning sections of ``jostle reproduce`` (quick mode) pass their checks and write figures."""

from __future__ import annotations

from pathlib import Path

import pytest

from jostle.report.framework import ReportContext


def test_sections_quick(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from jostle.report.sections.planning import build

    secs = build(ReportContext(tmp_path, quick=True, seed=1))
    assert [s.id for s in secs] == ["planning-fig1.17", "planning-progress", "planning-families",
                                    "planning-select", "planning-belief"]
    for s in secs:
        assert s.passed, [c.name for c in s.checks if not c.passed]
        assert s.checks and s.command
        s.to_dict()
    fam = secs[2]
    assert (tmp_path / fam.figures[0]).stat().st_size > 5000
    fig = secs[0]
    assert fig.ours["guaranteed"]["exists"] is False
    assert fig.ours["uniform"]["expected_steps_worst"] == pytest.approx(2.0, abs=1e-9)
    fam_names = [r[0] for r in fam.table]
    assert any(n.startswith("subset elimination") for n in fam_names)
    assert any(n.startswith("odometer") for n in fam_names)
    assert fam.ours["prime_clocks"]["multiguess"][-1] < fam.ours["prime_clocks"]["guaranteed"][-1]
    sel = secs[3]
    assert sel.ours["three-state"]["maximal_lp"]["bound"] == 2.0
    bel = secs[4]
    assert bel.ours["keys"]["value"] == pytest.approx(11 / 4, abs=1e-9)  # (n+1)/(k+1), n=10, k=3
    assert bel.ours["noisy_uniform_worst"] == pytest.approx(2.0, abs=1e-9)
    # the budgeted SELECT cover run as a strategy: exact E = 57/4 on prime clocks m = 3 (derived by
    # the analysis engine; tests/planning/test_cover_guessing.py holds the bound), below M k = 15
    ex = sel.ours["prime-clocks-m3"]["executed"]["lp-budget"]
    assert ex["expected_steps_worst"] <= ex["bound"] and ex["expected_steps_worst"] < 15
