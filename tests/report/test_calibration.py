"""Calibration fits: the searches, the cached declarations, and the fits that produced them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jostle.calibration import grid_search, round_to
from jostle.errors import ParameterError


def test_round_to() -> None:
    assert round_to(0.2679, 0.05) == 0.25
    assert round_to(0.8082, 0.05) == 0.8
    assert round_to(0.825, 0.05) in (0.8, 0.85)
    assert round_to(1.234, 0.0) == 1.234


def test_grid_search_parabola_is_exact_on_a_quadratic() -> None:
    # the vertex of a parabola through three points of a parabola is its minimum, exactly
    r = grid_search(lambda x: 2.0 * (x - 0.4137) ** 2 + 1.0, np.linspace(0.0, 1.0, 11))
    assert r.optimum == pytest.approx(0.4137, abs=1e-12)
    assert r.best_index == 4 and r.evaluations == 11
    assert r.objective_value == pytest.approx(2.0 * 0.0137**2 + 1.0)


def test_grid_search_edges_and_errors() -> None:
    # minimum on the boundary: no refinement beyond the grid
    r = grid_search(None, [0.0, 0.5, 1.0], values=[3.0, 2.0, 1.0])
    assert r.optimum == 1.0
    # a concave triple is not refined
    r = grid_search(None, [0.0, 0.5, 1.0, 1.5], values=[3.0, 1.0, 1.0 + 1e-9, 0.5])
    assert r.optimum == 1.5
    with pytest.raises(ParameterError, match="increasing"):
        grid_search(None, [0.0, 0.0], values=[1.0, 1.0])
    with pytest.raises(ParameterError, match="one per grid point"):
        grid_search(None, [0.0, 1.0], values=[1.0])


def test_plane_step_fit_reproduces_the_declared_step() -> None:
    from jostle.continuous.plane import FeedbackLoop, step_for_zero, zero_velocity_radius
    from jostle.continuous.plane.model import DEFAULT_STEP, STEP
    from jostle.report.calibration import fit_plane_step

    fresh = fit_plane_step()
    assert fresh.value == STEP.value == DEFAULT_STEP == 0.25
    assert fresh.fit.optimum == pytest.approx(STEP.fit.optimum, abs=1e-5)
    assert fresh.fit.evaluations == STEP.fit.evaluations
    # an independent search (the model's own step_for_zero) finds the same root
    assert fresh.fit.optimum == pytest.approx(step_for_zero(3.0, tol=1e-8), abs=1e-5)
    # and at the root a0 is the target: the calibration did what it says
    a0 = zero_velocity_radius(FeedbackLoop(step=fresh.fit.optimum))
    assert a0 == pytest.approx(3.0, abs=1e-4)
    assert fresh.target == "fig1.9/a0"


def test_peg_declaration_is_consistent() -> None:
    from jostle.continuous.peg import PegParams
    from jostle.continuous.peg.model import CALIBRATED, SENSED_GAIN

    assert CALIBRATED == (SENSED_GAIN,)
    assert PegParams().sensed_gain == SENSED_GAIN.value == 0.8
    assert SENSED_GAIN.fit.range == (0.6, 1.0) and SENSED_GAIN.fit.evaluations == 9
    assert SENSED_GAIN.target == "ch1.1/fast-quadrant-motions"


def test_peg_sweep_common_random_numbers_and_fit() -> None:
    from jostle.report.calibration import peg_gain_sweep

    sw = peg_gain_sweep(gains=(0.7, 0.8, 0.9), n_episodes=1500, seed=3, markov=False)
    e = [sw.experiments[g] for g in (0.7, 0.8, 0.9)]
    # common random numbers: the same starts and calibration biases at every gain
    for x in e[1:]:
        np.testing.assert_array_equal(x.trials.start, e[0].trials.start)
        np.testing.assert_array_equal(x.trials.calibration, e[0].trials.calibration)
    # objective: (fast-quadrant mean - 3)^2 as documented
    np.testing.assert_allclose(sw.fit.values, (sw.fast - 3.0) ** 2)
    assert sw.fast[1] == pytest.approx(e[1].quadrants["Q3"].mean_motions)
    # the fast quadrant's mean has its minimum near 0.8 (measured at 20000 runs: 3.60, 3.26,
    # 3.61 at 0.7, 0.8, 0.9; at 1500 runs with CRN the minimum stays inside)
    assert sw.fit.best_index == 1 and 0.75 <= sw.fit.optimum <= 0.85
    rec = sw.calibrated()
    assert rec.value == 0.8 and rec.fit.seed == 3 and rec.fit.evaluations == 3
    assert math.isclose(rec.fit.objective_value, float(sw.fit.values[1]))


@pytest.mark.slow
def test_peg_cached_fit_is_reproduced_exactly() -> None:
    """The cached SENSED_GAIN is the output of fit_sensed_gain at its budget and seed (~1 min)."""
    from jostle.continuous.peg.model import SENSED_GAIN
    from jostle.report.calibration import fit_sensed_gain

    fresh = fit_sensed_gain(n_episodes=20_000, seed=20261213)
    assert fresh.value == SENSED_GAIN.value
    assert fresh.fit.optimum == pytest.approx(SENSED_GAIN.fit.optimum, abs=1e-5)
    assert fresh.fit.objective_value == pytest.approx(SENSED_GAIN.fit.objective_value,
                                                      rel=1e-9)
