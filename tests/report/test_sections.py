"""Every report section provider, run in quick mode: sections build, checks pass and are labelled.

Foundation and preimage build in a few seconds; the planning, plane and peg providers take 20-40 s
each in quick mode and are marked slow (the plane's calibration and thresholds also run fast).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

from jostle.report.framework import ReportContext, Section

Checker = Callable[[Sequence[Section], Path], None]


def test_foundation(quick_ctx: ReportContext, sections_ok: Checker) -> None:
    from jostle.report.sections import foundation

    secs = foundation.build(quick_ctx)
    sections_ok(secs, quick_ctx.out_dir)
    assert [s.id for s in secs] == ["fig1.17", "random-walks", "keys", "grid"]
    assert all(c.kind == "prediction" for s in secs for c in s.checks)  # nothing is fitted
    keys = next(s for s in secs if s.id == "keys")
    roles = {c.name.split(", ")[-1]: c.role for c in keys.checks}
    # per-try probabilities typed into the chains: the figures check the solver
    assert roles["with-replacement"] == roles["without-replacement"] == "solver-check"
    assert roles["fixed-order"] == "solver-check" and roles["arrangements"] == "derivation"


def test_preimage(quick_ctx: ReportContext, sections_ok: Checker) -> None:
    from jostle.report.sections import preimage

    secs = preimage.build(quick_ctx)
    sections_ok(secs, quick_ctx.out_dir)
    assert {"preimage-sieve", "preimage-nonuniform-sieve"} <= {s.id for s in secs}


def test_plane_calibration_and_thresholds(quick_ctx: ReportContext, sections_ok: Checker) -> None:
    from jostle.continuous.plane.model import STEP
    from jostle.report.sections import plane

    cal = plane._calibrate(quick_ctx)
    assert cal.step == STEP.value and cal.record is STEP
    secs = [plane._thresholds(quick_ctx, cal), plane._velocity(quick_ctx, cal)]
    sections_ok(secs, quick_ctx.out_dir)
    th, vel = secs
    assert all(c.kind == "prediction" for c in th.checks) and not th.calibrated
    kinds = {c.name: c.kind for c in vel.checks}
    a0 = next(c for c in vel.checks if c.claim == "fig1.9/a0")
    assert a0.kind == "calibration" and a0.computed == pytest.approx(2.9475, abs=1e-3)
    assert sum(k == "calibration" for k in kinds.values()) == 2  # a0 and the fit's currency
    assert [c.name for c in vel.calibrated] == ["step"]
    assert any("sensitivity" in f for f in vel.figures)
    assert "calibrated" in vel.model


@pytest.mark.slow
def test_plane(quick_ctx: ReportContext, sections_ok: Checker) -> None:
    from jostle.report.sections import plane

    secs = plane.build(quick_ctx)
    sections_ok(secs, quick_ctx.out_dir)
    calib = [c for s in secs for c in s.checks if c.kind == "calibration"]
    # a0 is checked once, as the calibration (no longer counted again as a confirmation)
    assert [c.claim for c in calib if c.claim] == ["fig1.9/a0"]
    assert {s.id for s in secs if s.calibrated} == {"plane/fig1.9", "plane/times",
                                                     "plane/guaranteed-vs-randomized"}


@pytest.mark.slow
def test_peg(quick_ctx: ReportContext, sections_ok: Checker) -> None:
    from jostle.continuous.peg.model import SENSED_GAIN
    from jostle.report.sections import peg

    secs = peg.build(quick_ctx)
    sections_ok(secs, quick_ctx.out_dir)
    by = {s.id: s for s in secs}
    assert list(by) == ["peg-calibration", "peg-experiment", "peg-markov", "peg-baselines"]
    kinds = {c.claim: c.kind for s in secs for c in s.checks if c.claim}
    assert kinds == {"ch1.1/fast-quadrant-motions": "calibration",
                     "ch1.1/other-quadrants-motions": "prediction",
                     "ch1.1/markov-rough-estimate": "prediction"}
    assert all(s.calibrated[0].name == "sensed_gain" for s in secs)
    assert by["peg-experiment"].ours["sensed_gain"] == SENSED_GAIN.value
    assert "sensed gain" in by["peg-experiment"].model and "CALIBRATED" in by["peg-experiment"].model
    assert "no parameter is tuned" not in " ".join(s.notes for s in secs)


@pytest.mark.slow
def test_planning(quick_ctx: ReportContext, sections_ok: Checker) -> None:
    from jostle.report.sections import planning

    secs = planning.build(quick_ctx)
    sections_ok(secs, quick_ctx.out_dir)
    belief = next(s for s in secs if s.id == "planning-belief")
    assert next(c for c in belief.checks if c.claim == "keys/bayes-optimal").role == "derivation"


_COVERED = {"foundation", "preimage", "plane", "peg", "planning"}


def _other_topics() -> list[str]:
    from jostle.report.sections import PROVIDERS

    return [t for t in PROVIDERS if t not in _COVERED]


@pytest.mark.parametrize("topic", _other_topics())
def test_other_providers(topic: str, quick_ctx: ReportContext, sections_ok: Checker) -> None:
    """Every other wing's provider (loops, parts, ...): builds, passes, labels its checks."""
    import importlib

    mod = importlib.import_module(f"jostle.report.sections.{topic}")
    secs = mod.build(quick_ctx)
    sections_ok(secs, quick_ctx.out_dir)
