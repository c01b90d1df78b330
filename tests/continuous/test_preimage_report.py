"""The preimage sections of ``jostle reproduce`` (quick mode): every check passes."""

from __future__ import annotations

import json
from pathlib import Path

from jostle.report.framework import ReportContext
from jostle.report.sections.preimage import build


def test_quick_sections_pass(tmp_path: Path) -> None:
    ctx = ReportContext(out_dir=tmp_path, quick=True, seed=20261213)
    sections = build(ctx)
    assert [s.id for s in sections] == ["preimage-sieve", "preimage-nonuniform-sieve",
                                        "preimage-gears", "preimage-backchain"]
    for s in sections:
        assert s.passed, [c for c in s.checks if not c.passed]
        assert s.checks
        json.dumps(s.to_dict())  # JSON-ready
        for f in s.figures:
            assert (tmp_path / f).stat().st_size > 1000
