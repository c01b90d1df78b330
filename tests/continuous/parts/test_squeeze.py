"""Squeeze function and Goldberg's plan against brute force and closed forms."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from _parts_brute import grid_descent, random_star

from jostle.continuous.parts import Part, apply_plan, builtin_part, squeeze_function, squeeze_plan
from jostle.continuous.parts.support import width_function


def _collapse_error(part: Part) -> tuple[int, float]:
    plan = squeeze_plan(part)
    s = plan.squeeze
    psi = np.linspace(0, 2 * np.pi, 20_001)
    fin = apply_plan(s, plan.angles, psi)
    d = np.abs(fin - plan.final_orientation)
    return plan.length, float(np.minimum(d, s.period - d).max())


def test_rectangle_needs_two_squeezes_square_one() -> None:
    assert _collapse_error(builtin_part("rectangle-2x1")) == (2, 0.0)
    n, err = _collapse_error(builtin_part("rectangle-1x1"))
    assert n == 1 and err < 1e-12
    assert squeeze_function(builtin_part("rectangle-1x1")).period == pytest.approx(math.pi / 2)


def test_rectangle_squeeze_function_closed_form() -> None:
    # d(θ) = a|cos θ| + b|sin θ|; maxima at atan(b/a) and π - atan(b/a); minima at 0 and π/2
    a, b = 3.0, 1.0
    s = squeeze_function(builtin_part(f"rectangle-{a}x{b}"))
    assert s.period == pytest.approx(math.pi)
    ends = np.sort(np.mod(s.steps_lo, math.pi))
    np.testing.assert_allclose(ends, [math.atan(b / a), math.pi - math.atan(b / a)], atol=1e-12)
    np.testing.assert_allclose(np.sort(np.mod(s.values, math.pi)), [0, math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(np.sort(s.widths), [b, a], atol=1e-12)


@pytest.mark.parametrize(("name", "order"), [("ngon-5", 5), ("ngon-6", 3), ("triangle-1-1-1", 3),
                                             ("rectangle-2x2", 2)])
def test_symmetric_parts_have_shorter_periods(name: str, order: int) -> None:
    s = squeeze_function(builtin_part(name))
    # a regular n-gon's width function repeats every π/n (odd n) or 2π/n (even n)
    assert s.period == pytest.approx(math.pi / order, abs=1e-12)
    assert squeeze_plan(s).length == 1


@pytest.mark.parametrize("seed", range(5))
def test_squeeze_function_against_brute_descent(seed: int) -> None:
    part = Part("star", random_star(8 + 2 * seed, seed + 10))
    s = squeeze_function(part)
    n = 1 << 16
    th = (np.arange(n) + 0.5) * 2 * np.pi / n
    d = width_function(part.hull_vertices, th)
    end = th[grid_descent(d)]
    got = np.mod(s(th), 2 * np.pi)
    err = np.abs(np.mod(end - got + np.pi, 2 * np.pi) - np.pi)
    # away from the step ends (within a few grid cells of a maximum) the two agree to a cell
    near_end = np.min(np.abs(np.mod(th[:, None] - s.steps_lo[None, :] + s.period / 2, s.period)
                             - s.period / 2), axis=1) < 4 * 2 * np.pi / n
    assert err[~near_end].max() < 2 * 2 * np.pi / n
    assert near_end.mean() < 0.01


@pytest.mark.parametrize("seed", range(8))
def test_plans_collapse_every_orientation(seed: int) -> None:
    part = Part("star", random_star(12 + 5 * seed, seed, jitter=0.6))
    n, err = _collapse_error(part)
    assert n >= 1 and err < 1e-9


def test_plan_json_shape() -> None:
    d = squeeze_plan(builtin_part("trapezoid")).to_dict()
    assert set(d) == {"part", "plan_deg", "length", "final_orientation_deg", "period_deg"}
    assert d["length"] == len(d["plan_deg"]) == 2
    assert 0 <= d["final_orientation_deg"] < d["period_deg"] == pytest.approx(180.0)


def test_interval_lengths_grow() -> None:
    plan = squeeze_plan(Part("star", random_star(40, 3, jitter=0.6)))
    ls = plan.interval_lengths
    assert all(b > a for a, b in itertools.pairwise(ls)) and ls[-1] >= plan.squeeze.period - 1e-9
