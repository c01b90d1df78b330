"""The approximating diffusion and passage times (thesis §5.1, §5.4.2-5.4.3)."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jostle.continuous.plane import FeedbackLoop
from jostle.continuous.plane.diffusion import (
    RadialDiffusion,
    bessel_time,
    brownian_interval_time,
    drift_bound,
    loop_diffusion,
    passage_time,
    time_grid,
)
from jostle.errors import ParameterError


def _const(mu: float, s2: float, lo: float, hi: float) -> RadialDiffusion:
    return RadialDiffusion.from_functions(lambda r: np.full_like(r, mu),
                                          lambda r: np.full_like(r, s2), r_min=lo, r_max=hi)


@settings(max_examples=15, deadline=None)
@given(mu=st.floats(-2.0, 1.0), s2=st.floats(0.2, 3.0), b=st.floats(1.0, 15.0))
def test_brownian_reflecting_closed_form(mu: float, s2: float, b: float) -> None:
    # thesis-notes §5.1.3: goal at 0, reflecting at b.  The grid solver works on [r_g, r_g + b].
    rg = 0.5
    x = np.array([0.1, 0.5, 0.9]) * b
    num = passage_time(_const(mu, s2, rg, rg + b), rg, rg + x)
    exact = brownian_interval_time(x, mu=mu, sigma2=s2, b=b)
    np.testing.assert_allclose(num, exact, rtol=1e-7)


def test_brownian_closed_form_limits() -> None:
    # μ → 0 limits: x(2b - x)/σ² (reflecting, the continuum of E_i = i(2n - i + 1)) and x(b-x)/σ²
    x, b, s2 = 3.0, 10.0, 2.0
    assert brownian_interval_time(x, mu=0.0, sigma2=s2, b=b) == x * (2 * b - x) / s2
    assert brownian_interval_time(x, mu=1e-7, sigma2=s2, b=b) == pytest.approx(
        x * (2 * b - x) / s2, rel=1e-5)
    assert brownian_interval_time(x, mu=1e-7, sigma2=s2, b=b, boundary="absorbing") == \
        pytest.approx(x * (b - x) / s2, rel=1e-5)
    # strong inward drift: T ≈ x / v (the label/velocity bound)
    assert brownian_interval_time(x, mu=-2.0, sigma2=0.1, b=b) == pytest.approx(1.5, rel=1e-12)
    with pytest.raises(ParameterError, match="boundary='open'"):
        brownian_interval_time(1.0, mu=0.0, sigma2=1.0, b=2.0, boundary="open")


@pytest.mark.parametrize("dim", [2, 3, 4])
def test_bessel_closed_form(dim: int) -> None:
    # thesis-notes §5.1.4: radial drift (d-1)σ²/(2r), variance σ²
    s2, rg, R = 1.3, 0.05, 12.0
    diff = RadialDiffusion.from_functions(lambda r: (dim - 1) * s2 / (2 * r),
                                          lambda r: np.full_like(r, s2), r_min=rg, r_max=R)
    starts = np.array([0.5, 3.0, 11.0])
    num = passage_time(diff, rg, starts)
    exact = bessel_time(starts, goal_radius=rg, outer=R, dim=dim, sigma2=s2)
    np.testing.assert_allclose(num, exact, rtol=1e-7)


def test_bessel_2d_grows_like_log_of_goal() -> None:
    # ln(1/r_g) growth: halving r_g adds R² ln 2 / σ² - (0.2² - 0.1²)/2 for the 2-D Bessel process
    t1 = bessel_time(5.0, goal_radius=0.2, outer=20.0)
    t2 = bessel_time(5.0, goal_radius=0.1, outer=20.0)
    assert t2 - t1 == pytest.approx(400 * math.log(2) - 0.015, rel=1e-12)


def test_drift_bound() -> None:
    bm = _const(-0.5, 1.0, 1.0, 30.0)
    t = passage_time(bm, 1.0, 11.0)
    assert drift_bound(bm, 1.0, 11.0) == pytest.approx(20.0, rel=1e-12)
    assert t <= 20.0
    assert drift_bound(_const(0.1, 1.0, 1.0, 30.0), 1.0, 11.0) == math.inf


def test_loop_diffusion_bound_and_monotonicity() -> None:
    loop = FeedbackLoop(step=0.5)
    diff = loop_diffusion(loop, r_min=0.25)
    starts = [10.0, 20.0]
    times = [passage_time(diff, g, starts) for g in (0.25, 1.0, 3.0, 8.0)]
    # larger goals are reached sooner, farther starts later
    for a, b in itertools.pairwise(times):
        assert np.all(a > b)
    for t in times:
        assert t[0] < t[1]
    # the expected-progress bound holds where it applies (goal beyond a0) and not below a0
    a0_region = drift_bound(diff, 1.0, 10.0)
    assert a0_region == math.inf
    assert passage_time(diff, 8.0, 20.0) <= drift_bound(diff, 8.0, 20.0)


def test_diffusion_vs_simulation() -> None:
    # Model comparison, not an identity: the diffusion under-estimates the chain's times, the more
    # so for big steps (thesis-notes §5.4.3; §5.1.1: the approximation improves as steps shrink).
    # 2000 episodes per cell; the CI half-widths are 1-4% of the means.
    rows = {L: time_grid(FeedbackLoop(step=L), [0.5, 8.0], [10.0], n_episodes=2000, rng=7).rows
            for L in (0.25, 1.0)}
    ratio = {L: [r.simulated.mean / r.diffusion for r in rs] for L, rs in rows.items()}
    for L in (0.25, 1.0):
        for r in rows[L]:
            assert r.simulated.n_censored == 0
    assert all(0.97 < x < 1.2 for x in ratio[0.25])
    assert ratio[1.0][0] > ratio[0.25][0]  # goal 0.5: bigger gap for L = 1


def test_time_grid_with_bias_rows() -> None:
    tg = time_grid(FeedbackLoop(step=1.0), [3.0], [10.0], biases=[0.0, 2.0], n_episodes=200,
                   rng=3)
    assert [(r.goal_radius, r.start, r.bias) for r in tg.rows] == [
        (3.0, 10.0, 0.0), (3.0, 10.0, 2.0)]
    assert math.isfinite(tg.rows[0].diffusion) and math.isnan(tg.rows[1].diffusion)
    # the random motions keep the goal reachable under a bias: every run finished
    assert tg.rows[1].simulated.n_censored == 0
    assert all(r.simulated is res for r, res in zip(tg.rows, tg.results))
    d = tg.to_dict()
    assert d["rows"][0]["simulated"] == tg.results[0].summary()
    assert d["rows"][0]["simulated"]["n_episodes"] == 200
    assert set(d["rows"][1]) == {"goal_radius", "start", "bias", "diffusion", "drift_bound",
                                 "simulated"}


def test_bad_inputs() -> None:
    bm = _const(-0.5, 1.0, 1.0, 30.0)
    with pytest.raises(ParameterError, match=re.escape("goal_radius=0: expected a positive")):
        passage_time(bm, 0, 5.0)
    with pytest.raises(ParameterError, match="expected radii between"):
        passage_time(bm, 2.0, 1.5)
    with pytest.raises(ParameterError, match="positive variance"):
        RadialDiffusion(r=np.arange(1.0, 6.0), drift=np.zeros(5), variance=np.zeros(5))
    with pytest.raises(ParameterError, match="strictly increasing"):
        RadialDiffusion(r=np.array([1.0, 1.0, 2, 3]), drift=np.zeros(4), variance=np.ones(4))
    with pytest.raises(ParameterError, match="nothing to simulate"):
        time_grid(FeedbackLoop(), [5.0], [4.0], n_episodes=10)
    with pytest.raises(ParameterError, match="non-negative magnitude"):
        time_grid(FeedbackLoop(), [1.0], [4.0], biases=[-1.0], n_episodes=10)
