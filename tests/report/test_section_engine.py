"""The engine report section (issue 11) runs in quick mode, passes, and fails a wrong engine."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from jostle.report.framework import ReportContext
from jostle.report.sections import engine


def test_engine_section_quick(tmp_path: Path) -> None:
    (sec,) = engine.build(ReportContext(out_dir=tmp_path, quick=True))
    assert sec.id == "engine-shapes"
    assert sec.passed, [(c.name, c.computed, c.expected) for c in sec.checks if not c.passed]
    assert all(c.kind == "prediction" for c in sec.checks) and sec.calibrated == []
    # the closed forms follow from the models: checks of the engine, so labelled
    values = [c for c in sec.checks if c.expected is not None]
    assert values and all(c.role == "solver-check" for c in values)
    budgets = [c for c in sec.checks if c.expected is None]
    assert len(budgets) == 4 and all(c.tolerance == engine.BUDGET for c in budgets)
    assert sec.ours["ruin"]["n"] == 700 and sec.ours["corridor"]["n"] == 10_000


def test_engine_section_fails_a_wrong_value(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    # a check that cannot fail is a defect: Pmin off by 1e-6 at one state fails the section
    real = engine.reach_probability

    def off(ind: Any, **kw: Any) -> Any:
        r = real(ind, **kw)
        v = r.values.copy()
        v[1] += 1e-6
        return type(r)(v, *[getattr(r, f) for f in list(r.__dataclass_fields__)[1:]])

    monkeypatch.setattr(engine, "reach_probability", off)
    (sec,) = engine.build(ReportContext(out_dir=tmp_path, quick=True))
    assert not sec.passed
    failed = [c.name for c in sec.checks if not c.passed]
    assert failed == ["ruin n=700: Pmin at every state against (n + 1 - i)/(n + 1)"]
    assert np.isfinite(sec.ours["ruin"]["max_abs_err"])
