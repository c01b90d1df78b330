"""Exact quasi-static resting distributions against closed forms and brute-force descent."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _parts_brute import grid_descent, random_star

from jostle.continuous.parts import Part, builtin_part, resting_distribution
from jostle.continuous.parts.analysis import rectangle_long_edge_probability
from jostle.continuous.parts.support import radius_function


@pytest.mark.parametrize(("a", "b"), [(2, 1), (1, 3), (5, 4.9), (10, 1), (1, 1)])
def test_rectangle_long_edge_closed_form(a: float, b: float) -> None:
    d = resting_distribution(builtin_part(f"rectangle-{a}x{b}"))
    assert d.n_poses == 4
    # the long edges are the ones of length max(a, b): normals along y when a is the longer side
    long_ = [p for p in d.poses if (p.down_angle_deg in (90.0, 270.0)) == (a >= b)]
    golden = 2 / math.pi * math.atan(max(a, b) / min(a, b))
    assert sum(p.probability for p in long_) == pytest.approx(golden, abs=1e-14)
    assert golden == pytest.approx(rectangle_long_edge_probability(a, b), abs=1e-15)
    # resting on a long edge the centre of mass is at half the short side
    assert all(p.height == pytest.approx(min(a, b) / 2, abs=1e-12) for p in long_)


def test_long_edge_basin_is_the_larger() -> None:
    d = resting_distribution(builtin_part("rectangle-3x1"))
    by_angle = {round(p.down_angle_deg): p.probability for p in d.poses}
    assert by_angle[90] > by_angle[0] and by_angle[270] > by_angle[180]


@pytest.mark.parametrize("n", [3, 5, 8, 31])
def test_regular_polygon_is_uniform(n: int) -> None:
    d = resting_distribution(builtin_part(f"ngon-{n}"))
    assert d.n_poses == n
    np.testing.assert_allclose(d.probabilities, 1 / n, atol=1e-12)
    np.testing.assert_allclose([p.height for p in d.poses], math.cos(math.pi / n), atol=1e-12)


def test_right_triangle_by_hand() -> None:
    # 3-4-5 triangle, legs along the axes after rotation; its basins end at the vertex directions
    p = Part("t", [[0, 0], [4, 0], [0, 3]])
    c = np.array([4 / 3, 1.0])
    d = resting_distribution(p)
    ang = np.sort(np.mod(np.arctan2(*(np.array([[0, 0], [4, 0], [0, 3]]) - c).T[::-1]), 2 * np.pi))
    widths = np.diff(np.append(ang, ang[0] + 2 * np.pi)) / (2 * np.pi)
    np.testing.assert_allclose(np.sort(d.probabilities), np.sort(widths), atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_against_brute_force_descent(seed: int) -> None:
    verts = random_star(9 + 3 * seed, seed)
    part = Part("star", verts)
    d = resting_distribution(part)
    n = 1 << 16
    th = (np.arange(n) + 0.5) * 2 * np.pi / n
    r = radius_function(part.hull_vertices, part.com, th)
    end = th[grid_descent(r)]
    downs = np.radians([p.down_angle_deg for p in d.poses])
    gap = np.abs(np.mod(end[:, None] - downs[None, :] + np.pi, 2 * np.pi) - np.pi)
    assert gap.min(axis=1).max() < 4 * 2 * np.pi / n  # every grid minimum is a stable edge
    freq = np.bincount(gap.argmin(axis=1), minlength=d.n_poses) / n
    # each basin has two ends, each misplaced by at most one grid cell
    np.testing.assert_allclose(freq, d.probabilities, atol=2.5 / n)
    assert d.pose_of(th).tolist() == gap.argmin(axis=1).tolist() or \
        np.mean(d.pose_of(th) != gap.argmin(axis=1)) < 4 * d.n_poses / n


def test_heights_and_barriers_match_the_radius_function() -> None:
    part = builtin_part("trapezoid")
    d = resting_distribution(part)
    for p in d.poses:
        r = radius_function(part.hull_vertices, part.com, np.radians([p.down_angle_deg,
                                                                      *p.basin_deg]))
        assert r[0] == pytest.approx(p.height, abs=1e-12)
        assert r[1] - r[0] == pytest.approx(p.barrier_heights[0], abs=1e-12)
        assert r[2] - r[0] == pytest.approx(p.barrier_heights[1], abs=1e-12)
    assert sum(d.probabilities) == pytest.approx(1.0, abs=1e-14)


def test_off_centre_com_changes_the_distribution() -> None:
    # centre of mass near the bottom edge: that edge's basin grows
    sym = resting_distribution(Part("r", [[0, 0], [2, 0], [2, 2], [0, 2]]))
    low = resting_distribution(Part("r", [[0, 0], [2, 0], [2, 2], [0, 2]], com=[1.0, 0.3]))
    bottom = next(p.probability for p in low.poses if p.down_angle_deg == 270.0)
    assert bottom > 0.25 == pytest.approx(sym.probabilities[0])
    # exact: the basin runs between the directions to (0,0) and (2,0) from (1, 0.3)
    golden = (math.pi - 2 * math.atan(0.3)) / (2 * math.pi)
    assert bottom == pytest.approx(golden, abs=1e-14)


def test_json_shape() -> None:
    d = resting_distribution(builtin_part("rectangle-2x1")).to_dict()
    assert set(d) == {"part", "model", "stable"}
    assert d["model"] == "quasi-static"
    assert set(d["stable"][0]) == {"pose", "down_angle_deg", "height", "probability"}
    assert all(0 <= s["down_angle_deg"] < 360 for s in d["stable"])
