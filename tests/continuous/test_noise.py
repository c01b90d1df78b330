"""Error models and guaranteed-progress thresholds (thesis §5.2-5.3)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from jostle.continuous.noise import (
    THESIS_SIGMA_SENSE,
    THESIS_SIGMA_VEL,
    BoundedSensing,
    BoundedVelocityError,
    GaussianSensing,
    ProportionalVelocityError,
    guaranteed_approach_length,
    guaranteed_thresholds,
    worst_case_thresholds,
)
from jostle.errors import ParameterError


def test_thesis_bounds_are_three_sigma() -> None:
    # thesis-notes §5.2: 3 * 7/3 = 7 and 3 * 1/6 = 1/2 (a 30° cone)
    assert GaussianSensing().bounded().radius == pytest.approx(7.0, abs=1e-15)
    v = ProportionalVelocityError().bounded()
    assert v.rel_bound == pytest.approx(0.5, abs=1e-15)
    assert math.degrees(v.half_angle) == pytest.approx(30.0, abs=1e-12)
    assert THESIS_SIGMA_SENSE == 7 / 3 and THESIS_SIGMA_VEL == 1 / 6


def test_thresholds_closed_form_golden() -> None:
    # thesis-ch1.txt L926-934 states 8.1 and 15.1; exactly 7/cos 30° = 14/√3 and 7 + 14/√3
    # (thesis-notes §5.3, item 3-4).
    t = guaranteed_thresholds()
    assert t.sensed == pytest.approx(14 / math.sqrt(3), abs=1e-12)
    assert t.true == pytest.approx(7 + 14 / math.sqrt(3), abs=1e-12)
    assert round(t.sensed, 1) == 8.1 and round(t.true, 1) == 15.1


@pytest.mark.parametrize(
    ("sigma", "rel", "k"), [(7 / 3, 1 / 6, 3.0), (1.0, 0.1, 3.0), (2.0, 0.25, 2.0), (0.5, 0.3, 3.0)]
)
def test_worst_case_search_matches_closed_form(sigma: float, rel: float, k: float) -> None:
    # The search maximises the radial rate over (offset radius, offset angle, error angle) with no
    # geometric reduction; it must agree with eps_s / sqrt(1 - eps_v²) to 1e-9.
    s, v = GaussianSensing(sigma=sigma), ProportionalVelocityError(rel_sigma=rel)
    closed = guaranteed_thresholds(s, v, k_sigma=k)
    num = worst_case_thresholds(s, v, k_sigma=k)
    eps_s, eps_v = k * sigma, k * rel
    assert closed.sensed == pytest.approx(eps_s / math.sqrt(1 - eps_v**2), abs=1e-12)
    assert abs(num.sensed - closed.sensed) < 1e-9
    assert abs(num.true - closed.true) < 1e-9
    assert num.method == "worst-case-search"


def test_bounded_models_directly() -> None:
    t = guaranteed_thresholds(BoundedSensing(7.0), BoundedVelocityError(0.5))
    assert t.sensed == pytest.approx(guaranteed_thresholds().sensed, abs=1e-15)
    # tan-reading of the cone (26.57°) would give 7.83: the convention check of thesis-notes §5.3
    alt = 7.0 / math.cos(math.atan(0.5))
    assert abs(alt - t.sensed) > 0.2


def test_bad_parameters_rejected() -> None:
    with pytest.raises(ParameterError, match=re.escape("sigma=-1.0: expected a non-negative")):
        GaussianSensing(sigma=-1.0)
    with pytest.raises(ParameterError, match=re.escape("rel_sigma=1.0: a relative velocity error")):
        ProportionalVelocityError(rel_sigma=1.0)
    with pytest.raises(ParameterError, match=re.escape("rel_bound=1.5: a relative velocity")):
        BoundedVelocityError(1.5)
    with pytest.raises(ParameterError, match=re.escape("expected below 1 for guaranteed")):
        guaranteed_thresholds(velocity=ProportionalVelocityError(rel_sigma=0.4))
    with pytest.raises(ParameterError, match=re.escape("dim=1")):
        GaussianSensing(dim=1)
    with pytest.raises(ParameterError, match="expected 2 components"):
        GaussianSensing(bias=(1.0, 2.0, 3.0))
    with pytest.raises(ParameterError, match="expected a finite number"):
        BoundedSensing(float("nan"))


def test_sampling_moments() -> None:
    # 10^5 readings: per-axis sd 7/3; sd of the sample sd ≈ σ/sqrt(2n) = 0.0052, so 0.03 is
    # ~5.7 standard errors (false failure < 1e-7).
    rng = np.random.default_rng(5)
    s = GaussianSensing(bias=(1.0, 0.0))
    r = s.sample(np.zeros((100_000, 2)), rng=rng)
    assert np.std(r, axis=0) == pytest.approx([7 / 3, 7 / 3], abs=0.03)
    assert np.mean(r[:, 0]) == pytest.approx(1.0, abs=0.04)  # SE 0.0074, 5.4 SE
    v = ProportionalVelocityError().sample(np.tile([2.0, 0.0], (100_000, 1)), rng=rng)
    assert np.std(v, axis=0) == pytest.approx([1 / 3, 1 / 3], abs=0.005)  # SE 0.00075
    with pytest.raises(ParameterError, match=re.escape("expected (n, 2)")):
        s.sample(np.zeros(3), rng=rng)


def test_guaranteed_approach_length() -> None:
    # thesis-notes §5.3: l(d) = (√3/2) d - 7; l(8.083) = 0, l(10) = 1.66, l(20) = 10.32
    th = guaranteed_thresholds()
    assert guaranteed_approach_length(th.sensed) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(guaranteed_approach_length([10.0, 20.0]),
                               [math.sqrt(3) / 2 * 10 - 7, math.sqrt(3) / 2 * 20 - 7], rtol=1e-15)
    assert round(guaranteed_approach_length(12.0), 2) == 3.39
    # brute force: every admissible (x, w) keeps -x·w >= l(d)
    rng = np.random.default_rng(3)
    d = 12.0
    ang = rng.uniform(0, 2 * np.pi, 20000)
    rad = 7.0 * np.sqrt(rng.uniform(0, 1, 20000))
    x = np.stack([d + rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    dev = rng.uniform(-np.pi / 6, np.pi / 6, 20000)
    w = np.stack([-np.cos(dev), np.sin(dev)], axis=1)
    assert np.min(-np.sum(x * w, axis=1)) >= guaranteed_approach_length(d) - 1e-12
