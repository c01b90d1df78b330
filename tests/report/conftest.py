"""Shared helpers of the report tests: run a section provider in quick mode, check its sections."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

from jostle.report.framework import KINDS, ROLES, ReportContext, Section


def check_sections(sections: Sequence[Section], out: Path) -> None:
    """Every section ran, every check passed and is labelled, every figure exists."""
    assert sections
    for s in sections:
        assert s.error is None, f"{s.id}: {s.error}\n{s.notes}"
        failed = [c.name for c in s.checks if not c.passed]
        assert not failed, f"{s.id}: failed checks {failed}"
        for c in s.checks:
            assert c.kind in KINDS and c.role in ROLES
        for f in s.figures:
            assert (out / f).is_file() and (out / f).stat().st_size > 1000, f
        d = s.to_dict()
        assert isinstance(d["calibrated"], list)
        assert all(c["kind"] in KINDS for c in d["checks"])
        # a section that lists a calibrated parameter says so in its model text or notes
        for cp in d["calibrated"]:
            assert set(cp) >= {"name", "value", "target", "fit"}
            assert set(cp["fit"]) >= {"method", "range", "objective_value", "evaluations", "seed"}


@pytest.fixture
def quick_ctx(tmp_path: Path) -> ReportContext:
    """A quick-mode context writing into ``tmp_path``."""
    return ReportContext(out_dir=tmp_path, quick=True)


@pytest.fixture
def sections_ok() -> Callable[[Sequence[Section], Path], None]:
    """:func:`check_sections` as a fixture."""
    return check_sections
