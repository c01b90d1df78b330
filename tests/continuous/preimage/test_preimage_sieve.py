"""The sieve (thesis §1.2.3, figures 1.12-1.16): closed forms, Monte Carlo, degenerate cases."""

from __future__ import annotations

import math
import re

import pytest

from jostle.continuous.preimage import VelocityCone, scene_window, strong_preimage
from jostle.continuous.preimage.sieve import (
    analyse_nonuniform_sieve,
    analyse_sieve,
    flat_sieve_scene,
    strip_bound_closed_form,
    trapezoid_sieve_scene,
    triangle_area_closed_form,
)
from jostle.errors import ParameterError


def _run(a: float, b: float, deg: float, h: float, trials: int, seed: int = 11, mu: float = 1.0):
    cone = VelocityCone.from_degrees(-90, deg)
    sc = flat_sieve_scene(hole=a, period=b, height=h, friction=mu, half_angle=cone.half_angle)
    return sc, analyse_sieve(sc, cone, window=(0.0, b), height=h, trials=trials, rng=seed)


@pytest.mark.parametrize(("a", "deg"), [(1.0, 30.0), (1.0, 10.0), (0.5, 45.0), (2.0, 20.0)])
def test_triangle_area_matches_closed_form(a: float, deg: float) -> None:
    # Strong preimage over one hole: the triangle erected by the cone, area a^2 / (4 tan θ)
    # (thesis fig. 1.16; thesis-notes §6).  The strip is tall enough to hold the whole triangle.
    # Friction 0.5: the hole walls never stick for these cones (90 > θ + atan 0.5), flat tops
    # always can (the commanded velocity itself is normal to them).
    h = a / (2 * math.tan(math.radians(deg))) + 1.0
    sc = flat_sieve_scene(hole=a, period=4.0, height=h, friction=0.5,
                          half_angle=math.radians(deg))
    sp = strong_preimage(sc, VelocityCone.from_degrees(-90, deg))
    area = sp.region.intersection(scene_window(sc, 0.0, 4.0, 0.0, h + 1)).area
    assert area == pytest.approx(triangle_area_closed_form(a, math.radians(deg)), rel=1e-9)


@pytest.mark.parametrize(("deg", "h"), [(30.0, 2.0), (30.0, 0.5), (10.0, 2.0), (0.0, 1.0)])
def test_strip_bound_both_regimes(deg: float, h: float) -> None:
    # H >= a/(2 tan θ): a^2/(4 b H tan θ); else (a - H tan θ)/b; θ = 0: a/b.
    _, res = _run(1.0, 4.0, deg, h, trials=0)
    assert res.strong_preimage_bound == pytest.approx(
        strip_bound_closed_form(1.0, 4.0, math.radians(deg), h), rel=1e-9, abs=1e-12)
    assert res.perfect == pytest.approx(0.25, rel=1e-12)
    assert res.monte_carlo is None
    assert res.to_dict()["monte_carlo"] is None


def test_monte_carlo_at_zero_error_is_a_over_b() -> None:
    # 20000 Bernoulli(1/4) motions; |p - 1/4| <= 4.5 standard errors (sd = sqrt(3/16/20000) =
    # 0.00306) fails falsely about 7e-6 of the time.
    _, res = _run(1.0, 4.0, 0.0, 2.0, trials=20000)
    mc = res.monte_carlo
    assert mc is not None
    assert abs(mc.p - 0.25) <= 4.5 * math.sqrt(0.25 * 0.75 / 20000)


@pytest.mark.parametrize("deg", [10.0, 30.0])
def test_monte_carlo_lies_above_the_strong_preimage_bound(deg: float) -> None:
    _, res = _run(1.0, 4.0, deg, 2.0, trials=10000)
    mc = res.monte_carlo
    assert mc is not None
    assert mc.ci95[0] > res.strong_preimage_bound
    # Each start of the strong preimage succeeds with every velocity: the frequency is at least
    # the bound (here far above: with sticky tops the uniform start averages to about a/b).
    assert abs(mc.p - 0.25) <= 4.5 * math.sqrt(0.25 * 0.75 / 10000) + 0.01


def test_sieve_json_shape() -> None:
    _, res = _run(1.0, 4.0, 10.0, 2.0, trials=200)
    d = res.to_dict()
    assert list(d) == ["perfect", "strong_preimage_bound", "monte_carlo"]
    assert list(d["monte_carlo"]) == ["p", "ci95"]
    assert len(d["monte_carlo"]["ci95"]) == 2


def test_seeded_runs_are_reproducible() -> None:
    _, r1 = _run(1.0, 4.0, 20.0, 2.0, trials=2000, seed=5)
    _, r2 = _run(1.0, 4.0, 20.0, 2.0, trials=2000, seed=5)
    assert r1.to_dict() == r2.to_dict()


def test_solid_slab_when_there_is_no_hole() -> None:
    # a part larger than the hole: the C-space sieve is a solid slab; nothing passes
    _, res = _run(0.0, 4.0, 10.0, 2.0, trials=500)
    assert res.perfect == 0.0 and res.strong_preimage_bound == 0.0
    assert res.monte_carlo is not None and res.monte_carlo.p == 0.0
    sc, hole = trapezoid_sieve_scene(period=4.0, bottom=2.4, side=2.0)
    assert hole <= 0
    r = analyse_sieve(sc, VelocityCone.from_degrees(-90, 0), window=(0, 4), height=2.0,
                      trials=200, rng=1)
    assert r.perfect == 0.0 and r.monte_carlo is not None and r.monte_carlo.p == 0.0


def test_trapezoid_sieve_perfect_is_a_over_b_with_sticky_flanks() -> None:
    # C-space hole = period - bottom - side = 4 - 2.4 - 0.6 = 1 (Minkowski sum of the trapezoid
    # and the square); with mu = 1 the flanks (36.9 degrees from horizontal, so a normal 36.9
    # degrees from vertical, inside the 45-degree friction cone) stick: P = a/b exactly.
    sc, hole = trapezoid_sieve_scene(friction=1.0)
    assert hole == pytest.approx(1.0)
    r = analyse_sieve(sc, VelocityCone.from_degrees(-90, 0), window=(0, 4), height=3.0, trials=0)
    assert r.perfect == pytest.approx(0.25)
    # with mu = 0.2 the flanks funnel: the top gap 4 - 0.8 - 0.6 = 2.6 counts, P = 0.65
    sc2, _ = trapezoid_sieve_scene(friction=0.2)
    r2 = analyse_sieve(sc2, VelocityCone.from_degrees(-90, 0), window=(0, 4), height=3.0,
                       trials=0)
    assert r2.perfect == pytest.approx(0.65)


def test_degenerate_inputs_raise() -> None:
    with pytest.raises(ParameterError, match=re.escape("hole=5.0")):
        flat_sieve_scene(hole=5.0, period=4.0, height=1.0)
    with pytest.raises(ParameterError, match="height=0"):
        flat_sieve_scene(hole=1.0, period=4.0, height=0)
    sc = flat_sieve_scene(hole=1.0, period=4.0, height=1.0)
    with pytest.raises(ParameterError, match=re.escape("height=0.0")):
        analyse_sieve(sc, VelocityCone.from_degrees(-90, 5), window=(0, 4), height=0.0)
    with pytest.raises(ParameterError, match=re.escape("window=(1.0, 1.0)")):
        analyse_sieve(sc, VelocityCone.from_degrees(-90, 5), window=(1.0, 1.0), height=1.0)
    with pytest.raises(ParameterError, match=re.escape("eps=1.5")):
        analyse_nonuniform_sieve(hole=1.0, period=4.0, eps=1.5)


def test_nonuniform_sieve_local_and_randomized() -> None:
    # thesis-ch1.txt L1169-1188: (a+e)/b, (a-e)/b locally; a/b with a randomized start.
    r = analyse_nonuniform_sieve(hole=1.0, period=4.0, eps=0.6, trials=10000, rng=2)
    assert r.local_type_one == pytest.approx(0.4)
    assert r.local_type_two == pytest.approx(0.1)
    assert r.randomized == pytest.approx(0.25)
    for key, p in (("type_one", 0.4), ("type_two", 0.1), ("randomized", 0.25)):
        mc = r.monte_carlo[key]
        assert abs(mc.p - p) <= 4.5 * math.sqrt(p * (1 - p) / mc.n)  # false failure ~7e-6 each
