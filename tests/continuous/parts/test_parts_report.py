"""The parts report sections run and pass their checks (quick mode)."""

from __future__ import annotations

from pathlib import Path

import pytest

from jostle.report.framework import ReportContext
from jostle.report.sections import PROVIDERS


@pytest.mark.slow
def test_parts_sections_quick(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from jostle.report.sections.parts import build

    assert "parts" in PROVIDERS
    sections = build(ReportContext(out_dir=tmp_path, quick=True))
    assert [s.id for s in sections] == ["parts-resting", "parts-squeeze", "parts-shake",
                                        "parts-tilt"]
    for s in sections:
        assert s.error is None and s.passed, [c.name for c in s.checks if not c.passed]
        assert all(c.kind == "prediction" for c in s.checks)
        for f in s.figures:
            assert (tmp_path / f).stat().st_size > 1000
