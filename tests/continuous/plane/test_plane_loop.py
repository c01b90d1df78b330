"""The planar feedback loop: strategy, expected radial velocity, a0 (thesis §5.3-5.4)."""

from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import ive

from jostle.continuous.plane import (
    FeedbackLoop,
    PlaneEpisodes,
    convergence_times,
    estimate_radial_moments,
    feedback_init,
    feedback_step,
    radial_moments,
    sample_trajectories,
    step_for_zero,
    zero_velocity_radius,
)
from jostle.continuous.plane.sim import _hit
from jostle.errors import ParameterError

THESIS = FeedbackLoop(goal_radius=1.0, step=1.0)
SIGMA = 7 / 3


def _j_quad(nu: int, a: float, tau: float) -> float:
    # thesis-notes §5.4.1: J_ν(a) = ∫_τ^∞ (ρ/σ²) exp(-(ρ²+a²)/(2σ²)) I_ν(aρ/σ²) dρ, by adaptive quad
    def f(r: float) -> float:
        return float((r / SIGMA**2) * math.exp(-((r - a) ** 2) / (2 * SIGMA**2))
                     * ive(nu, a * r / SIGMA**2))

    return quad(f, tau, np.inf, limit=200, epsabs=1e-14, epsrel=1e-12)[0]


def test_loop_validation() -> None:
    assert THESIS.threshold == pytest.approx(14 / math.sqrt(3), abs=1e-12)
    for bad in (0.0, -1.0):
        with pytest.raises(ParameterError, match=re.escape(f"goal_radius={bad}: expected a "
                                                           "positive number")):
            FeedbackLoop(goal_radius=bad)
    with pytest.raises(ParameterError, match=re.escape("motion='walk': expected one of "
                                                       "'direction', 'disk'")):
        FeedbackLoop(motion="walk")
    with pytest.raises(ParameterError, match=re.escape("sigma_sense=-0.5")):
        FeedbackLoop(sigma_sense=-0.5)
    with pytest.raises(ParameterError, match=re.escape("rel_sigma=1.0")):
        FeedbackLoop(sigma_vel=1.0)
    with pytest.raises(ParameterError, match="step=0"):
        FeedbackLoop(step=0)
    with pytest.raises(ParameterError, match="start outside the goal"):
        PlaneEpisodes(FeedbackLoop(goal_radius=2.0), 1.0)
    assert FeedbackLoop().replace(step=2.0).step == 2.0


def test_p_directed_at_origin_is_e_minus_6() -> None:
    # thesis-notes §5.4.1: J0(0) = exp(-τ²/(2σ²)) = e^{-6}, since τ/σ = 2√3
    m = radial_moments(THESIS, [0.0])
    assert m.p_directed[0] == pytest.approx(math.exp(-6), rel=1e-12)


@pytest.mark.parametrize("a", [0.2, 1.0, 3.0, 8.08, 12.0, 15.08, 30.0])
def test_integrals_against_quad(a: float) -> None:
    m = radial_moments(THESIS, [a])
    tau = THESIS.threshold
    j0, j1, j2 = (_j_quad(k, a, tau) for k in (0, 1, 2))
    assert m.p_directed[0] == pytest.approx(j0, abs=1e-10)
    assert m.j1[0] == pytest.approx(j1, abs=1e-10)
    assert m.cos2[0] == pytest.approx((j0 + j2) / 2, abs=1e-10)
    # the notes' closed form of the drift for dim 2, direction law, s_v = 1/6
    L = THESIS.step
    mu = -L * j1 + L**2 * ((1 - j2) / 2 + 1 / 36) / (2 * a)
    var = L**2 * ((1 + j2) / 2 + 1 / 36)
    assert m.drift[0] == pytest.approx(mu, abs=1e-10)
    assert m.variance[0] == pytest.approx(var, abs=1e-10)


def test_drift_limits() -> None:
    L = 0.5
    loop = FeedbackLoop(step=L)
    # a → 0: μ ≈ (19/72) L²/a (thesis-notes §5.4.1); J terms are O(e^-6) there
    a = 1e-3
    assert radial_moments(loop, [a]).drift[0] == pytest.approx(19 / 72 * L**2 / a, rel=1e-2)
    # a → ∞: μ → -L + L²/(72a), σ² → (37/36) L² (thesis-notes §5.4.1), with the next term of
    # E[cos φ] = 1 - σ²/(2a²) and (1 - E[cos 2φ])/2 = σ²/a² (+ O(σ⁴/a⁴)) kept for a tight check
    a = 200.0
    m = radial_moments(loop, [a])
    expected = -L * (1 - SIGMA**2 / (2 * a * a)) + L**2 / (72 * a) + L**2 * SIGMA**2 / (2 * a**3)
    assert m.drift[0] == pytest.approx(expected, rel=1e-8)
    assert m.variance[0] == pytest.approx(37 / 36 * L**2, rel=1e-3)
    cov = radial_moments(loop, [a], variance="covariance")
    assert cov.variance[0] == pytest.approx(m.variance[0] - m.mean_radial[0] ** 2, rel=1e-12)


def test_biased_semi_analytic_rejected() -> None:
    with pytest.raises(ParameterError, match="unbiased sensor"):
        radial_moments(FeedbackLoop(bias=(1.0, 0.0)), [1.0])


@pytest.mark.parametrize(
    "loop",
    [FeedbackLoop(step=1.0), FeedbackLoop(step=0.25, motion="disk"),
     FeedbackLoop(step=0.5, dim=3), FeedbackLoop(step=1.0, motion="disk", dim=3)],
    ids=["2d-direction", "2d-disk", "3d-direction", "3d-disk"],
)
def test_semi_analytic_vs_monte_carlo(loop: FeedbackLoop) -> None:
    # Both estimate the same expectations (the simulator's own displacement sampler is used).
    # 6 distances × 3 quantities per case, each within 4.5 standard errors: under the null each
    # fails with probability 6.8e-6, about 1.2e-4 per case (fixed seed, so in practice never).
    a = np.array([0.5, 2.0, 3.0, 6.0, 9.0, 16.0])
    est = estimate_radial_moments(loop, a, n_samples=100_000, rng=20261213)
    m = radial_moments(loop, a)
    assert np.all(np.abs(est.drift - m.drift) <= 4.5 * est.drift_se)
    assert np.all(np.abs(est.second_radial - m.second_radial) <= 4.5 * est.second_radial_se)
    se_p = np.sqrt(m.p_directed * (1 - m.p_directed) / est.n_samples) + 1e-12
    assert np.all(np.abs(est.p_directed - m.p_directed) <= 4.5 * se_p)
    lo, hi = est.ci95("drift")
    assert np.all(lo < hi)


def test_zero_velocity_radius() -> None:
    # thesis figure 1.9: a0 ≈ 3 (thesis-ch1.txt L886-899); our default (L = 0.25, direction law)
    a0 = zero_velocity_radius(FeedbackLoop())
    assert 2.8 < a0 < 3.1
    m = radial_moments(FeedbackLoop(), [a0 - 0.05, a0 + 0.05])
    assert m.drift[0] > 0 > m.drift[1]
    # a0 grows with the step length (bigger random steps push outward harder)
    a0s = [zero_velocity_radius(FeedbackLoop(step=L)) for L in (0.1, 0.5, 2.0)]
    assert a0s == sorted(a0s)


def test_step_for_zero_reproduces_target() -> None:
    L = step_for_zero(3.0)
    assert zero_velocity_radius(FeedbackLoop(step=L)) == pytest.approx(3.0, abs=1e-6)
    with pytest.raises(ParameterError, match="expected a target inside it"):
        step_for_zero(100.0)


def test_segment_hit_rule() -> None:
    # From (2, 0) stepping by (0, 3)... misses; from (2, -1.5) by (0, 3) the segment passes (2, 0):
    # distance 2, inside a goal of radius 2.5 although both end points are at 2.5 (outside 2.4).
    pos = (np.array([2.0, 2.0, 5.0]), np.array([-1.5, -1.5, 0.0]))
    disp = (np.array([0.0, 0.0, -2.0]), np.array([3.0, 3.0, 0.0]))
    seg = _hit(pos, disp, 2.4**2, True)
    end = _hit(pos, disp, 2.4**2, False)
    assert seg.tolist() == [True, True, False]
    assert end.tolist() == [False, False, False]
    # moving away from the goal never counts as a hit on the segment interior
    pos2 = (np.array([3.0]), np.array([0.0]))
    assert not _hit(pos2, (np.array([1.0]), np.array([0.0])), 4.0, True)[0]


def test_deterministic_loop_golden() -> None:
    # No sensing or velocity error: threshold 0, every step is 1 toward the origin, so from 10
    # the goal of radius 1 is reached on step 9 exactly (end point at distance 1).
    loop = FeedbackLoop(goal_radius=1.0, step=1.0, sigma_sense=0.0, sigma_vel=0.0)
    res = convergence_times(loop, 10.0, n_episodes=50, horizon=100, rng=1)
    assert np.all(res.steps == 9) and res.n_censored == 0
    assert res.mean == 9.0 and res.ci95 == (9.0, 9.0)


def test_step_function_contract() -> None:
    params = PlaneEpisodes(FeedbackLoop(goal_radius=0.5), 10.0, "sphere")
    rng = np.random.default_rng(0)
    state = feedback_init(params, 1000, rng)
    assert len(state) == 2 and all(s.shape == (1000,) and s.dtype == np.float64 for s in state)
    r = np.hypot(*state)
    assert np.allclose(r, 10.0)
    new, done = feedback_step(params, state, rng)
    assert done.dtype == bool and done.shape == (1000,)
    step_len = np.hypot(new[0] - state[0], new[1] - state[1])
    # commanded 0.25 plus error of sd 0.25/6 per axis: far from the goal lengths stay near 0.25
    assert 0.1 < step_len.mean() < 0.4


def test_seeded_reproducible_and_no_global_rng() -> None:
    np_state = np.random.get_state()[1].copy()  # noqa: NPY002 (checking the legacy global)
    py_state = random.getstate()
    loop = FeedbackLoop(goal_radius=2.0, bias=(1.0, 0.0))
    a = convergence_times(loop, 8.0, n_episodes=300, rng=11, start_law="sphere")
    b = convergence_times(loop, 8.0, n_episodes=300, rng=11, start_law="sphere")
    assert np.array_equal(a.steps, b.steps)
    est = estimate_radial_moments(loop, [3.0], n_samples=1000, rng=2)
    assert est.drift.shape == (1,)
    assert np.array_equal(np.random.get_state()[1], np_state)  # noqa: NPY002
    assert random.getstate() == py_state


def test_trajectories() -> None:
    loop = FeedbackLoop(goal_radius=2.0, step=1.0)
    tr = sample_trajectories(loop, 10.0, n=4, horizon=300, rng=3)
    assert tr.paths.shape == (4, 301, 2)
    assert np.allclose(tr.paths[:, 0, 0], 10.0)
    for i in range(4):
        if tr.success[i]:
            k = tr.steps[i]
            assert np.all(np.isfinite(tr.paths[i, : k + 1]))
            assert np.all(np.isnan(tr.paths[i, k + 1:]))
    with pytest.raises(ParameterError, match="n=0"):
        sample_trajectories(loop, 10.0, n=0)


def test_to_dict_roundtrip_fields() -> None:
    d = FeedbackLoop(goal_radius=3.0).to_dict()
    assert d["goal_radius"] == 3.0 and d["threshold_true"] == pytest.approx(15.0829, abs=1e-4)
    assert radial_moments(THESIS, [1.0, 2.0]).to_dict()["a"] == [1.0, 2.0]
