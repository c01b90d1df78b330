"""Gears from geometry (thesis §1.2.3, figure 1.11): the collision test, p, stripes, the loop.

Golden values come from outside the computation: involute geometry (conjugate action gives a
free band of exactly ``b / (π m)``, see the module notes of ``jostle.continuous.preimage.gears``),
number theory of a band on the torus (gcd and n1 + n2), an independent step-by-step shapely sweep,
and the geometric law of the loop.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from jostle.continuous.preimage.gear_geometry import GearModel, clearance
from jostle.continuous.preimage.gears import (
    GearResult,
    analyse_gears,
    conjugate_p,
    idealised_p,
    simulate_twirl_loop,
)
from jostle.errors import ParameterError, StateLimitError

shapely = pytest.importorskip("shapely")


def _p_tolerance(res: GearResult) -> float:
    # 5 standard errors of the stratified estimate, plus the one-sided bias of the line
    # spacing (an overlap thinner than dy can be missed: at most dy of arc per band edge) and of
    # the chord approximation of the involute (<1e-4 m per flank; 2 flanks per edge).
    m = res.model
    return 5 * res.p_se + (2 * res.dy + 4e-4) / m.circular_pitch


def test_involute_geometry_is_valid_and_tip_on_tip_jams() -> None:
    g = GearModel((20, 30), backlash=0.5)
    assert g.centre_distance == 25.0
    tooth = g.tooth(0)
    # thickness at the pitch circle: chord of the tooth polygon there is 2 r sin(s / 2r)
    poly = shapely.Polygon(np.concatenate([tooth, [[0.0, 0.0]]]))
    chord = poly.intersection(shapely.Point(0, 0).buffer(10.0, quad_segs=2048).exterior)
    want = 2 * 10.0 * math.sin(g.thickness / 20.0)
    assert chord.bounds[3] - chord.bounds[1] == pytest.approx(want, abs=2e-4)
    gap = clearance(g, [0.0, math.pi / 20], [0.0])
    assert gap[0, 0] == pytest.approx(-2.0, abs=1e-3)  # tips overlap by two addenda
    assert gap[1, 0] >= 0


@pytest.mark.parametrize(("profile", "backlash"), [("involute", 0.4), ("trapezoid", 1.0)])
def test_sweep_agrees_with_a_step_by_step_shapely_sweep(profile: str, backlash: float) -> None:
    # Independent oracle: shapely polygons of both gears, gear 2 moved in steps of 0.02 m from
    # the tip-circle contact distance to a; overlapping interiors are a collision.  The
    # orientations are drawn around the mesh phase n1 α + n2 β = π so both outcomes occur.
    g = GearModel((12, 20), backlash=backlash, profile=profile)
    gen = np.random.default_rng(5)
    a = g.centre_distance
    steps = np.arange(a, g.tip_radius(0) + g.tip_radius(1) + 0.02, 0.02)
    outcomes = []
    for _ in range(40):
        x = gen.uniform(0, 2 * math.pi / 12)
        y = (math.pi + gen.uniform(-0.5, 0.5) - 12 * x) / 20
        gap = clearance(g, [x], [y])[0, 0]
        if abs(gap) < 0.02:  # within the oracle's step: either answer is right
            continue
        g1, g2 = g.outline(0, x), g.outline(1, y)
        shapely.prepare(g1)

        def overlaps(d: float, g1: object = g1, g2: object = g2) -> bool:
            # interiors intersect (DE-9IM), so mere touching is no collision
            return bool(shapely.relate_pattern(g1, shapely.affinity.translate(g2, d, 0.0),
                                               "T********"))

        final = overlaps(float(steps[0]))
        hit = final or any(overlaps(float(d)) for d in steps[1:])
        outcomes.append((hit, gap < 0, final))
    assert len(outcomes) >= 30
    assert all(h == c for h, c, _ in outcomes)
    # observed, not assumed: here every orientation free at the working distance is also free
    # along the approach (tapered teeth entering tapered spaces), so p is the final-pose area
    assert all(h == f for h, _, f in outcomes)
    assert 5 <= sum(h for h, _, _ in outcomes) <= len(outcomes) - 5


@pytest.mark.parametrize("teeth", [(12, 20), (40, 40)])
def test_meshing_zone_restriction_changes_nothing(teeth: tuple[int, int],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    # Only teeth reaching the tip circles' lens are tested; with every tooth the clearance is
    # the same to the last bit.
    g = GearModel(teeth, backlash=0.3, profile="trapezoid")
    gen = np.random.default_rng(11)
    al, be = gen.uniform(0, 2 * math.pi, 16), gen.uniform(0, 2 * math.pi, 16)
    zone = clearance(g, al, be)
    assert 0 < len(g.zone_teeth(0)) < teeth[0]
    monkeypatch.setattr(GearModel, "zone_teeth",
                        lambda self, gear: np.arange(self.teeth[gear], dtype=np.int64))
    assert np.array_equal(clearance(g, al, be), zone)


def test_involute_p_is_backlash_over_circular_pitch() -> None:
    # Conjugate action (no interference, contact ratio >= 1): every α admits one β interval of
    # b / r2 per pitch 2π/n2, so p = b / (π m) for any tooth counts in that class.
    for teeth, b in (((20, 30), 0.5), ((40, 40), 0.3), ((20, 30), 1.0)):
        g = GearModel(teeth, backlash=b)
        assert g.interference_free() and g.contact_ratio() > 1
        res = analyse_gears(g, grid=96, rng=1)
        want = b / math.pi
        assert conjugate_p(g) == pytest.approx(want)
        assert idealised_p(g) == pytest.approx(want)  # the old 1 - 2 tip, tip = s / (pi m)
        assert abs(res.p - want) <= _p_tolerance(res), (teeth, b, res.p, want)


def test_p_is_monotone_in_backlash_and_vanishes_without_it() -> None:
    # Thinner teeth are subsets of thicker ones, so at the same sample orientations the success
    # sets are nested: p is monotone for every profile.
    for profile in ("involute", "trapezoid"):
        prev = None
        ps = []
        for b in (0.0, 0.1, 0.3, 0.6, 1.0):
            res = analyse_gears(GearModel((20, 30), backlash=b, profile=profile), grid=64, rng=2)
            if prev is not None:
                assert not (prev & ~res.mask).any()
            prev = res.mask
            ps.append(res.p)
        assert ps == sorted(ps) and ps[-1] > ps[0]
    # involute, zero backlash, zero clearance at the flanks: the region has measure zero; the
    # computed p is bounded by the line-spacing bias 2 dy / (pi m) (measured: 1 cell in 4096)
    res0 = analyse_gears(GearModel((20, 30), backlash=0.0), grid=64, rng=2)
    assert res0.p <= 2 * res0.dy / math.pi + 1 / 64**2


def test_tapered_non_involute_teeth_mesh_less_and_depend_on_tooth_count() -> None:
    # Trapezoidal teeth are not conjugate: p falls below b/(pi m) and moves with the tooth count,
    # approaching it as the gears grow toward racks (rack limit).
    ps = [analyse_gears(GearModel((n, n), backlash=0.5, profile="trapezoid"), grid=64,
                        rng=3).p for n in (20, 40, 80)]
    assert ps == sorted(ps)
    assert ps[-1] < 0.5 / math.pi
    assert ps[0] < 0.5 * ps[-1]


@pytest.mark.parametrize("teeth", [(20, 30), (12, 20), (7, 11), (40, 40), (13, 17)])
def test_stripes_count_and_slope_follow_the_meshing_geometry(teeth: tuple[int, int]) -> None:
    # A band {n1 α + n2 β ∈ I mod 2π}: gcd(n1, n2) closed components on the torus, n1 + n2
    # stripes in the square (I sits mid-pitch, away from the corners), slope -n1/n2.
    n1, n2 = teeth
    res = analyse_gears(GearModel(teeth, backlash=0.5), grid=64, rng=4)
    assert res.torus_components == math.gcd(n1, n2)
    assert res.stripes == n1 + n2
    assert res.mode == (1, 1)
    assert res.slope == pytest.approx(-n1 / n2)


def test_component_labelling_on_a_synthetic_band() -> None:
    # The torus/square labelling itself, on a band drawn by formula rather than by gears.
    from jostle.continuous.preimage.gears import _components

    g = 40
    u = (np.arange(g) + 0.5) / g
    band = np.mod(u[None, :] + u[:, None], 1.0)
    mask = np.abs(band - 0.5) < 0.2
    for n1, n2 in ((4, 6), (3, 5), (2, 2)):
        assert _components(mask, (n1, n2), torus=True) == math.gcd(n1, n2)
        assert _components(mask, (n1, n2), torus=False) == n1 + n2
    assert _components(np.zeros((8, 8), dtype=bool), (3, 3), torus=True) == 0


def test_twirl_loop_mean_is_within_its_interval_of_one_over_p() -> None:
    # Geometric attempts with the region's p: sd sqrt(1-p)/p; the 4.5-standard-error band fails
    # falsely about 7e-6 of the time.
    res = analyse_gears(GearModel((20, 30), backlash=0.8), grid=64, rng=5)
    n = 20000
    loop = simulate_twirl_loop(res, n_episodes=n, rng=6)
    se = math.sqrt(1 - res.p) / res.p / math.sqrt(n)
    assert abs(loop.mean_attempts - 1 / res.p) <= 4.5 * se
    assert loop.censored == 0
    assert loop.ci95[0] < loop.mean_attempts < loop.ci95[1]
    again = simulate_twirl_loop(res, n_episodes=n, rng=6)
    assert again.mean_attempts == loop.mean_attempts


def test_twirl_loop_identical_on_dask() -> None:
    pytest.importorskip("distributed")
    from jostle.mc.backends import DaskBackend

    res = analyse_gears(GearModel((12, 20), backlash=0.6), grid=32, rng=8)
    ser = simulate_twirl_loop(res, n_episodes=900, rng=9, chunk_size=256)
    for workers in (1, 2):
        got = simulate_twirl_loop(res, n_episodes=900, rng=9, chunk_size=256,
                                  backend=DaskBackend(n_workers=workers, processes=False))
        assert got == ser
    assert simulate_twirl_loop(res, n_episodes=900, rng=10, chunk_size=256) != ser


def test_result_shape_and_determinism() -> None:
    g = GearModel((12, 20), backlash=0.5)
    a, b = analyse_gears(g, grid=32, rng=7), analyse_gears(g, grid=32, rng=7)
    assert np.array_equal(a.mask, b.mask) and a.p == b.p
    d = a.to_dict()
    assert list(d)[:5] == ["p", "p_se", "expected_attempts", "stripes", "torus_components"]
    assert d["conjugate_p"] is None  # 12 x 20 has (slight) tip interference: no closed form
    assert not g.interference_free()
    assert a.expected_attempts == pytest.approx(1 / a.p)
    assert "interference_free" in a.details()


def test_validation() -> None:
    with pytest.raises(ParameterError, match=re.escape("teeth=(2, 30)")):
        GearModel((2, 30))
    with pytest.raises(ParameterError, match=re.escape("backlash=-0.1")):
        GearModel((20, 30), backlash=-0.1)
    with pytest.raises(ParameterError, match=re.escape("backlash=inf")):
        GearModel((20, 30), backlash=math.inf)
    with pytest.raises(ParameterError, match="pointed below the tip circle"):
        GearModel((5, 30), backlash=1.0)
    with pytest.raises(ParameterError, match=re.escape("profile='cycloid'")):
        GearModel((20, 30), profile="cycloid")
    with pytest.raises(ParameterError, match=re.escape("pressure_angle_deg=0.0")):
        GearModel((20, 30), pressure_angle_deg=0.0)
    GearModel((20, 30), pressure_angle_deg=0.0, profile="trapezoid")  # straight-sided is fine
    with pytest.raises(ParameterError, match=re.escape("dedendum=1.0")):
        GearModel((20, 30), dedendum=1.0)
    with pytest.raises(ParameterError, match="grid=4"):
        analyse_gears(GearModel((20, 30)), grid=4)
    with pytest.raises(ParameterError, match="dy="):
        analyse_gears(GearModel((20, 30)), dy=1e-9)
    with pytest.raises(StateLimitError, match="expected at most"):
        analyse_gears(GearModel((20, 30)), grid=4096, dy=1e-3, max_bytes=2**26)
