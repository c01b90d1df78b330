"""Geometry and camera of the peg-in-hole (thesis ch. 1.1): hand-computed cases, Shapely."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jostle.continuous.peg.geometry import (
    Rectangles,
    extract_edges,
    fits,
    peg_corners,
    quadrant_of,
    rotation_tolerance,
    shadow_halfplanes,
    visible_region_shapely,
)
from jostle.continuous.peg.model import PegParams, camera_reading
from jostle.errors import ParameterError

shapely = pytest.importorskip("shapely")
from shapely.geometry import Polygon, box  # noqa: E402

RECT = Rectangles()  # thesis: hole 31.75 x 19 mm, peg 31 x 18 mm (thesis-ch1.txt L732-733)
CAM = np.array([60.0, 40.0, 500.0])
HOLE = box(-RECT.hole_w / 2, -RECT.hole_h / 2, RECT.hole_w / 2, RECT.hole_h / 2)


def test_clearance_and_translation_tolerance() -> None:
    # clearances 0.75 and 1.0 mm: the centred, unrotated peg may move 0.375 mm along x
    assert RECT.clearance == pytest.approx((0.75, 1.0))
    pose = np.array([[0.375, 0.0, 0.0], [0.376, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.501, 0.0],
                     [0.0, 0.0, 0.0]])
    assert fits(RECT, pose).tolist() == [True, False, True, False, True]


def test_rotation_tolerance_from_the_clearance() -> None:
    # derivation: with r = hypot(31, 18)/2 and a = atan2(18, 31), the (+x,+y) corner reaches
    # y = 9.5 at t = asin(9.5/r) - a, the (+x,-y) corner x = 15.875 at t = a - acos(15.875/r)
    r = math.hypot(31.0, 18.0) / 2.0
    a = math.atan2(18.0, 31.0)
    expected = min(math.asin(9.5 / r) - a, a - math.acos(15.875 / r))
    tol = rotation_tolerance(RECT)
    assert tol == pytest.approx(expected, rel=1e-12)
    assert math.degrees(tol) == pytest.approx(1.866, abs=1e-3)  # the y clearance binds
    assert fits(RECT, np.array([[0, 0, tol * (1 - 1e-9)], [0, 0, -tol * (1 - 1e-9)]])).all()
    assert not fits(RECT, np.array([[0, 0, tol * (1 + 1e-6)], [0, 0, -tol * (1 + 1e-6)]])).any()


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-1.0, 1.0), y=st.floats(-1.0, 1.0), th=st.floats(-0.06, 0.06))
def test_fits_matches_shapely_containment(x: float, y: float, th: float) -> None:
    # the peg drops in exactly when its footprint is inside the hole (never when it does not fit)
    c = peg_corners(RECT, np.array([[x, y, th]]))[0]
    inside = HOLE.buffer(1e-9).contains(Polygon(c))
    strictly_out = not HOLE.buffer(-1e-9).contains(Polygon(c)) and not inside
    got = bool(fits(RECT, np.array([[x, y, th]]))[0])
    if inside and HOLE.buffer(-1e-7).contains(Polygon(c)):
        assert got
    if strictly_out:
        assert not got


def test_visible_region_hand_computed_camera_overhead() -> None:
    # camera straight above the centred peg: the image of the 10 mm prism is the footprint
    # scaled by 500/490 about the centre, so the lit area is 31.75*19 - 31*18*(500/490)^2
    cam = np.array([0.0, 0.0, 500.0])
    lam = 500.0 / 490.0
    pose = np.array([[0.0, 0.0, 0.0]])
    g = visible_region_shapely(RECT, pose[0], cam, 10.0)
    assert g.area == pytest.approx(31.75 * 19 - 31 * 18 * lam**2, rel=1e-12)
    e = extract_edges(RECT, pose, cam, 10.0)
    np.testing.assert_allclose(e.length[0, :4], [19.0, 31.75, 19.0, 31.75], rtol=1e-12)
    np.testing.assert_allclose(e.length[0, 4:8], [18 * lam, 31 * lam, 18 * lam, 31 * lam],
                               rtol=1e-12)
    np.testing.assert_allclose(e.length[0, 8:], 0.0, atol=1e-12)  # no silhouette rays
    assert e.far.all()  # every side seen by its top edge


def test_visible_region_peg_far_away_and_peg_hiding_the_hole() -> None:
    e = extract_edges(RECT, np.array([[200.0, 0.0, 0.0]]), CAM, 10.0)
    np.testing.assert_allclose(e.length[0, :4], [19.0, 31.75, 19.0, 31.75])  # whole hole lit
    np.testing.assert_allclose(e.length[0, 4:], 0.0, atol=1e-12)  # no peg edge in the hole
    # a tall peg between a low camera and the hole leaves little or nothing of it lit (a sliver
    # at the (+x,-y) corner, beside the silhouette ray, under 0.1% of the hole)
    g = visible_region_shapely(RECT, np.array([2.0, 2.0, 0.0]), np.array([60, 40, 100.0]),
                               60.0)
    assert 0.0 < g.area < 1e-3 * HOLE.area


def test_edges_match_shapely_perimeter_on_random_poses() -> None:
    rng = np.random.default_rng(7)
    n = 400
    poses = np.column_stack([rng.uniform(-14, 14, n), rng.uniform(-14, 14, n),
                             rng.uniform(-0.2, 0.2, n)])
    e = extract_edges(RECT, poses, CAM, 10.0)
    normals, _, _ = shadow_halfplanes(RECT, poses, CAM, 10.0)
    assert normals.shape == (n, 6, 2)
    for i in range(n):
        g = visible_region_shapely(RECT, poses[i], CAM, 10.0)
        # perimeter = visible hole boundary + peg (shadow) boundary inside the hole; a hole
        # side may be split in two pieces, of which EdgeSet keeps the longer: compare the
        # shadow edges exactly and bound the hole sides
        inside = np.zeros(4)
        for s in range(4):
            seg = shapely.geometry.LineString(
                [tuple(x) for x in [[[15.875, -9.5], [15.875, 9.5]], [[15.875, 9.5],
                                    [-15.875, 9.5]], [[-15.875, 9.5], [-15.875, -9.5]],
                                   [[-15.875, -9.5], [15.875, -9.5]]][s]])
            inside[s] = seg.intersection(g.boundary).length if not g.is_empty else 0.0
        assert np.all(e.length[i, :4] <= inside + 1e-7)
        assert g.length == pytest.approx(inside.sum() + e.length[i, 4:].sum(), abs=1e-6)


def test_rectangles_validation() -> None:
    with pytest.raises(ParameterError, match=re.escape("expected a peg strictly smaller")):
        Rectangles(peg_w=32.0)
    with pytest.raises(ParameterError, match=re.escape("hole_w=-1.0")):
        Rectangles(hole_w=-1.0)


def test_quadrants_counter_clockwise() -> None:
    q = quadrant_of(np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]))
    assert q.tolist() == [1, 2, 3, 4]


def _noise_free(**kw: float) -> PegParams:
    return PegParams(edge_noise=0.0, blooming=0.0, **kw)


def test_camera_sees_nothing_useful_when_the_peg_is_between_camera_and_hole() -> None:
    p = _noise_free()
    rng = np.random.default_rng(0)
    # peg displaced towards the camera (Q1) by less than the parallax shift: the far gaps are
    # hidden behind the peg's top edge, the near gaps are closed by the overhang
    blind = np.array([[1.0, 0.8, 0.0], [0.8, 0.7, 0.01], [1.0, 0.3, -0.01]])
    r = camera_reading(p, blind, rng=rng)
    assert not r.valid.any()


def test_camera_sees_enough_in_the_clear_quadrant_and_suggests_the_exact_motion() -> None:
    p = _noise_free()
    rng = np.random.default_rng(0)
    # starts diagonally opposite the camera: the near gaps and the peg's bottom edges are seen,
    # so with no noise and no blooming the suggested motion is exactly the offset to the centre
    poses = np.array([[-5.0, -5.0, 0.02], [-3.0, -6.0, -0.03], [-0.2, -0.3, 0.01]])
    r = camera_reading(p, poses, rng=rng)
    assert r.valid.all()
    np.testing.assert_allclose(r.motion / p.sensed_gain, -poses, atol=1e-9)


def test_parallax_misleads_the_camera_in_the_near_quadrant() -> None:
    # from (5, 5) the far edges seen are the projected top edges: the camera believes the peg
    # is closer to the hole than it is and under-corrects by the parallax shift
    p = _noise_free()
    r = camera_reading(p, np.array([[5.0, 5.0, 0.0]]), rng=np.random.default_rng(0))
    assert r.valid[0]
    m = r.motion[0] / p.sensed_gain
    assert -5.0 < m[0] < -3.0 and -5.0 < m[1] < -3.0
