"""The loops report sections run in quick mode, every check passes, and kinds are labelled."""

from __future__ import annotations

from pathlib import Path

from jostle.report.framework import ReportContext
from jostle.report.sections import loops


def test_loops_sections_quick(tmp_path: Path) -> None:
    secs = loops.build(ReportContext(out_dir=tmp_path, quick=True))
    assert [s.id for s in secs] == ["loops-jamming", "loops-needle-key"]
    for s in secs:
        assert s.passed, [(c.name, c.computed, c.expected) for c in s.checks if not c.passed]
        assert s.checks and all(c.kind == "prediction" for c in s.checks)  # nothing is fitted
        assert s.calibrated == []
        for f in s.figures:
            assert (tmp_path / f).stat().st_size > 1000
    roles = {c.role for c in secs[0].checks}
    assert "solver-check" in roles  # the certified 1/p of a geometric loop is labelled as such
