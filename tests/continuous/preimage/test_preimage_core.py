"""Core preimage machinery: cones, Minkowski sums, scenes, the damper, strong preimages."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jostle.continuous.preimage import (
    Scene,
    VelocityCone,
    c_obstacles,
    convex_parts,
    minkowski_sum,
    monte_carlo_estimate,
    probability_field,
    scene_window,
    simulate_motion,
    strong_preimage,
    success_probability,
)
from jostle.errors import ModelValidationError, ParameterError
from jostle.mc import Proportion, wilson_interval

DOWN = np.array([0.0, -1.0])


def _box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.asarray([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], dtype=float)


def _floor_scene(friction: float = 0.5) -> Scene:
    """World [0,10]x[0,5]; a floor [0,10]x[0,1] with a slot [4,6] whose bottom is the goal."""
    return Scene(world=(0, 0, 10, 5), obstacles=(_box(0, 0, 4, 1), _box(6, 0, 10, 1)),
                 goal=_box(4, 0, 6, 0.5), friction=friction)


def test_import_does_not_load_optional_dependencies() -> None:
    code = ("import sys, jostle.continuous.preimage, jostle.continuous.preimage.sieve, "
            "jostle.continuous.preimage.gears, jostle.continuous.preimage.backchain, "
            "jostle.commands.preimage, jostle.plotting.preimage, jostle.report.sections.preimage;"
            "bad = [m for m in ('shapely', 'matplotlib', 'dask', 'gymnasium') if m in sys.modules];"
            "print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-Werror", "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_cone_validation_and_edges() -> None:
    cone = VelocityCone.from_degrees(-90, 30)
    e = cone.edges
    # the two edges are 30 degrees either side of straight down
    np.testing.assert_allclose(e @ DOWN, [math.cos(math.radians(30))] * 2)
    with pytest.raises(ParameterError, match=re.escape("cone half-angle 90")):
        VelocityCone.from_degrees(-90, 90)
    with pytest.raises(ParameterError, match=re.escape("half_angle=-0.1")):
        VelocityCone(0.0, -0.1)
    v = cone.sample(1000, rng=1)
    assert np.all(v @ DOWN >= math.cos(math.radians(30)) - 1e-12)
    vn = cone.sample(1000, rng=1, error_law="normal")
    assert np.all(vn @ DOWN >= math.cos(math.radians(30)) - 1e-12)
    with pytest.raises(ParameterError, match="error_law='cauchy'"):
        cone.sample(3, rng=1, error_law="cauchy")


def test_minkowski_square_and_nonconvex_part() -> None:
    # C-obstacle of a unit square (reference at its lower-left corner) and a unit square obstacle
    # at [2,3]x[0,1]: [1,3]x[-1,1], area 4 (Lozano-Perez 1983).
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    co = c_obstacles(sq, [_box(2, 0, 3, 1)])
    assert len(co) == 1
    from shapely import Polygon

    assert Polygon(co[0]).area == pytest.approx(4.0)
    # An L-shaped (non-convex) part: the sum with a point-like tiny square is the L itself.
    L = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    parts = convex_parts(L)
    assert len(parts) >= 2
    assert sum(Polygon(p).area for p in parts) == pytest.approx(3.0)
    s = minkowski_sum(L, [(0, 0), (1e-9, 0), (1e-9, 1e-9), (0, 1e-9)])
    assert s.area == pytest.approx(3.0, rel=1e-6)
    # area of A ⊕ B for the L and a unit square: L grown by one in x and y = 3 + 2*... check by
    # inclusion: it contains the L translated by every corner of the square
    s2 = minkowski_sum(L, sq)
    for dx, dy in sq:
        assert s2.contains(Polygon(np.asarray(L, float) + np.array([dx, dy])).buffer(-1e-9))


def test_scene_validation() -> None:
    with pytest.raises(ModelValidationError, match=r"world=\(0, 0, -1, 1\)"):
        Scene(world=(0, 0, -1, 1), obstacles=(), goal=_box(0, 0, 1, 1))
    with pytest.raises(ModelValidationError, match="friction=-1"):
        Scene(world=(0, 0, 2, 2), obstacles=(), goal=_box(0, 0, 1, 1), friction=-1)
    with pytest.raises(ModelValidationError, match="goal does not meet free space"):
        Scene(world=(0, 0, 2, 2), obstacles=(_box(0, 0, 1, 1),), goal=_box(0.2, 0.2, 0.8, 0.8))
    with pytest.raises(ModelValidationError, match="no free space"):
        Scene(world=(0, 0, 2, 2), obstacles=(_box(-1, -1, 3, 3),), goal=_box(0, 0, 1, 1))
    with pytest.raises(ModelValidationError, match=r"obstacles\[0\]"):
        Scene(world=(0, 0, 2, 2), obstacles=([(0, 0), (1, 1)],), goal=_box(0, 0, 1, 1))


def test_simulation_outcomes() -> None:
    sc = _floor_scene(friction=0.5)
    starts = np.array([[5.0, 3.0], [2.0, 3.0], [2.0, 1.5], [8.0, 3.0], [5.0, 0.2]])
    a20, a40 = math.radians(-20), math.radians(-40)
    vel = np.array([DOWN, DOWN, [math.cos(a20), math.sin(a20)], [math.cos(a40), math.sin(a40)],
                    DOWN])
    res = simulate_motion(sc, starts, vel)
    names = [("running", "goal", "stuck", "jammed", "escaped", "event_limit")[o]
             for o in res.outcome]
    # straight down over the slot: goal; over the floor: sticks (angle 0 <= atan 0.5);
    # 20 degrees below horizontal over the left floor: slides (70 > 26.6 degrees) to the slot
    # edge and falls in; 40 degrees below horizontal from x=8: meets the wall x=10, slides down
    # (40 > 26.6) into the floor corner, where the floor would push it back: jammed; a start
    # inside the goal: goal at once.
    assert names == ["goal", "stuck", "goal", "jammed", "goal"]
    np.testing.assert_allclose(res.final[1], [2.0, 1.0])


def test_wilson_interval_against_scipy() -> None:
    # golden values: scipy.stats.binomtest(k, n).proportion_ci(method="wilson"), another
    # implementation of the same score interval
    from scipy.stats import binomtest

    for k, n in ((25, 100), (0, 10), (10, 10), (3, 7), (4999, 10000)):
        ref = binomtest(k, n).proportion_ci(method="wilson")
        lo, hi = wilson_interval(k, n)
        assert lo == pytest.approx(ref.low, abs=1e-12) and hi == pytest.approx(ref.high, abs=1e-12)
    with pytest.raises(ParameterError, match=re.escape("n=0: expected an integer >= 1")):
        wilson_interval(1, 0)
    with pytest.raises(ParameterError, match=re.escape("successes=11: expected an integer <= 10")):
        wilson_interval(11, 10)
    est = Proportion(successes=3, n=7, entropy=5)
    assert est.p == 3 / 7 and est.ci95 == wilson_interval(3, 7)
    assert est.to_dict() == {"p": 3 / 7, "ci95": list(wilson_interval(3, 7)), "n": 7,
                             "successes": 3, "entropy": 5}


def test_strong_preimage_floor_slot_triangle() -> None:
    # Straight down with a 10 degree cone over a slot of width 2 in a sticky floor: the strong
    # preimage above the floor is the triangle of area a^2/(4 tan θ) = 4/(4 tan 10°).
    sc = _floor_scene(friction=0.5)
    cone = VelocityCone.from_degrees(-90, 10)
    sp = strong_preimage(sc, cone)
    above = sp.region.intersection(scene_window(sc, 0, 10, 1.0, 5.0)).area
    h = 1.0 / math.tan(math.radians(10))  # triangle height 5.67 > 4: clipped by the world top
    y = 4.0
    expected = 2 * y - y * y * math.tan(math.radians(10)) if y < h else 1 / math.tan(
        math.radians(10))
    assert above == pytest.approx(expected, rel=1e-9)
    # without sliding credit the slot walls (vertical, contactable) are bad: smaller region
    sp0 = strong_preimage(sc, cone, sliding=False)
    assert sp0.area < sp.area


def test_zero_cone_preimage_is_vertical_strip() -> None:
    sc = _floor_scene()
    sp = strong_preimage(sc, VelocityCone.from_degrees(-90, 0))
    above = sp.region.intersection(scene_window(sc, 0, 10, 1.0, 5.0)).area
    assert above == pytest.approx(2.0 * 4.0)


@settings(max_examples=25, deadline=None)
@given(st.floats(3.8, 6.2), st.floats(1.05, 4.8), st.floats(0.0, 20.0), st.integers(0, 2**31))
def test_points_in_strong_preimage_always_succeed(x: float, y: float, deg: float,
                                                   seed: int) -> None:
    """Property: from a start in the strong preimage every sampled constant velocity succeeds."""
    sc = _floor_scene(friction=0.3)
    cone = VelocityCone.from_degrees(-90, deg)
    sp = strong_preimage(sc, cone)
    if not sp.contains([[x, y]])[0] or not sp.region.buffer(-1e-6).contains(
            __import__("shapely").Point(x, y)):
        return
    v = np.vstack([cone.edges, cone.sample(64, rng=seed)])
    res = simulate_motion(sc, np.repeat([[x, y]], len(v), axis=0), v)
    assert res.success.all()


def test_monte_carlo_probability_field_and_determinism() -> None:
    sc = _floor_scene()
    cone = VelocityCone.from_degrees(-90, 20)
    f1 = probability_field(sc, cone, bounds=(2, 1, 8, 4), shape=(6, 12), n_samples=16, rng=3)
    f2 = probability_field(sc, cone, bounds=(2, 1, 8, 4), shape=(6, 12), n_samples=16, rng=3)
    np.testing.assert_array_equal(f1.p, f2.p)
    sp = strong_preimage(sc, cone)
    gx, gy = np.meshgrid(f1.xs, f1.ys)
    inside = sp.contains(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(f1.p.shape)
    assert np.all(f1.p[inside] == 1.0)
    p = success_probability(sc, cone, [[5.0, 2.0]], n_samples=200, rng=1)
    assert p[0] == 1.0
    est = monte_carlo_estimate(sc, cone, np.repeat([[1.0, 4.0]], 50, axis=0), rng=2)
    assert est.p == 0.0 and est.n == 50
    with pytest.raises(ParameterError, match="at least one start"):
        monte_carlo_estimate(sc, cone, np.zeros((0, 2)), rng=2)
