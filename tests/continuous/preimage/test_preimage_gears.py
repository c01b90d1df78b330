"""Gears (thesis §1.2.3, figure 1.11): stripe counts and slopes, p, the twirl-and-try loop."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from jostle.continuous.preimage.gears import GearModel, analyse_gears, simulate_twirl_loop
from jostle.errors import ParameterError


@pytest.mark.parametrize("teeth", [(4, 4), (3, 5), (7, 11), (12, 20), (1, 2)])
def test_stripe_count_and_slope_follow_the_teeth(teeth: tuple[int, int]) -> None:
    # The meshing set is {n α + m β ≡ π (mod 2π)} thickened: n + m stripes cross [0, 2π]^2
    # (one per integer k with π(2k+1) in (0, 2π(n+m))), with slope dβ/dα = -n/m (derived).
    n, m = teeth
    res = analyse_gears(GearModel(teeth), rng=0)
    assert res.stripes == n + m
    assert res.slope == pytest.approx(-n / m)


def test_probability_is_the_capture_fraction() -> None:
    # C-obstacle of two trapezoidal teeth: tip land 2 * tip = 0.6 pitch wide; the flanks (steep,
    # mu = 0.3) funnel every other phase into mesh, so p = 1 - 0.6 = 0.4 (derived).  The
    # stratified grid estimate (256^2 cells, one uniform sample each) has sd < 0.002.
    res = analyse_gears(GearModel((4, 4)), rng=1)
    assert abs(res.p - 0.4) < 0.01
    assert res.expected_attempts == pytest.approx(1 / res.p)
    d = res.to_dict()
    assert list(d) == ["p", "expected_attempts", "stripes"]
    # a wider tip lowers p
    assert analyse_gears(GearModel((4, 4), tip=0.4), rng=1).p < res.p


def test_twirl_loop_mean_is_one_over_p() -> None:
    # Geometric attempts with p = 0.4: mean 2.5, sd sqrt(1-p)/p = 1.94; 3000 loops give a standard
    # error 0.035; |mean - 2.5| <= 4.5 se fails falsely about 7e-6 of the time.
    loop = simulate_twirl_loop(GearModel((3, 5)), n_episodes=3000, rng=4)
    se = math.sqrt(0.6) / 0.4 / math.sqrt(3000)
    assert abs(loop.mean_attempts - 2.5) <= 4.5 * se
    assert loop.censored == 0


def test_jamming_tips_and_cone() -> None:
    model = GearModel((4, 4), cone_deg=5.0)
    a = np.array([0.0, math.pi / 4])  # relative phase 0 (tip on tip) and 1/2 (gap) with β = 0
    ok = model.mesh(a, np.zeros(2), rng=0)
    assert ok.tolist() == [False, True]


def test_validation() -> None:
    with pytest.raises(ParameterError, match=re.escape("teeth=(0, 3)")):
        GearModel((0, 3))
    with pytest.raises(ParameterError, match=re.escape("tip=0.6")):
        GearModel((3, 3), tip=0.6)
    with pytest.raises(ParameterError, match="grid=4"):
        analyse_gears(GearModel((3, 3)), grid=4)
