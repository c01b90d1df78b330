"""Tray tilting: the transition model's rules, symmetry, plans, and the pymunk check."""

from __future__ import annotations

import pytest

from jostle.continuous.parts import builtin_part, resting_distribution
from jostle.continuous.parts.tilt import TiltModel, tilt_task
from jostle.planning import plan_guaranteed


def _model(name: str, **kw: float) -> TiltModel:
    return TiltModel.of(resting_distribution(builtin_part(name)), **kw)


def test_symmetry_orders() -> None:
    assert builtin_part("rectangle-2x1").symmetry == 2
    assert builtin_part("rectangle-1x1").symmetry == 4
    assert builtin_part("ngon-6").symmetry == 6
    assert builtin_part("triangle-1-1-1").symmetry == 3
    assert builtin_part("L-shape").symmetry == 1
    # a rectangle with an off-centre centre of mass has no symmetry about it
    from jostle.continuous.parts import Part

    assert Part("r", [[0, 0], [2, 0], [2, 1], [0, 1]], com=[0.7, 0.5]).symmetry == 1


def test_rectangle_orientations_and_axis_tilts() -> None:
    m = _model("rectangle-2x1")
    assert m.period == 180.0 and m.orientations.tolist() == [0.0, 90.0]
    # a flush rectangle stays flush whatever the wall
    for psi in (0.0, 90.0):
        for w in "ENWS":
            assert m.outcomes("E", psi, w) == [(w, psi)]
    # from the free start an axis tilt can leave either orientation
    assert m.outcomes(None, None, "N") == [("N", 0.0), ("N", 90.0)]


def test_corner_from_a_touching_wall_slides_without_ambiguity_for_a_rectangle() -> None:
    m = _model("rectangle-2x1")
    assert m.outcomes("N", 0.0, "NE") == [("NE", 0.0)]
    assert m.outcomes("NE", 90.0, "NE") == [("NE", 90.0)]


def test_settling_against_a_wall_is_the_resting_model() -> None:
    m = _model("trapezoid", slop_deg=0.0)
    d = m.dist
    for p in d.poses:
        # the part whose pose-p edge faces the wall stays flush
        psi = (0.0 - p.down_angle_deg) % 360.0
        assert m.rot("E", psi) == pytest.approx(psi)


def test_plans_exist_for_asymmetric_parts_and_not_for_the_rectangle() -> None:
    for name, ok in (("trapezoid", True), ("triangle-3-4-5", True), ("rectangle-2x1", False),
                     ("rectangle-1x1", True)):
        g = plan_guaranteed(tilt_task(_model(name)))
        assert g.exists is ok, name
    assert plan_guaranteed(tilt_task(_model("rectangle-1x1"))).bound == 2.0  # one tilt + stop


def test_slop_only_adds_outcomes() -> None:
    exact = _model("L-shape", slop_deg=0.0)
    loose = _model("L-shape", slop_deg=3.0)
    for c in ("E", "NE", "S"):
        for psi in exact.orientations:
            for t in ("N", "SW", "E"):
                a = set(exact.outcomes(c, float(psi), t))
                b = set(loose.outcomes(c, float(psi), t))
                assert a <= b


def test_pymunk_check_overdamped_agrees() -> None:
    pytest.importorskip("pymunk")
    from jostle.continuous.parts.tilt import tilt_check_pymunk

    r = tilt_check_pymunk(_model("triangle-3-4-5"), (10.0, 8.0), n_trials=40, rng=5)
    assert r["n_checked"] + r["unsettled"] == 40
    assert r["agree"] >= 0.9 * r["n_checked"] and r["n_checked"] >= 30
