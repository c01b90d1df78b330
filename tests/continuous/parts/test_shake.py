"""Shaking and tapping: the tap model, the bridged task, the certified loop, the simulated loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _parts_brute import random_star

from jostle.analysis import expected_steps
from jostle.analysis.distribution import time_to_success
from jostle.continuous.parts import (
    Part,
    ShakeLoopParams,
    ShakeModel,
    builtin_part,
    resting_distribution,
    shake_init,
    shake_step,
    shake_task,
)
from jostle.errors import ModelValidationError
from jostle.induced import induce
from jostle.mc import simulate
from jostle.planning.optimal import plan_min_expected
from jostle.strategy.tabular import strategy_from_table


def _model(name: str = "L-shape", **kw: float) -> ShakeModel:
    return ShakeModel.from_distribution(resting_distribution(builtin_part(name)), **kw)


def test_tap_probabilities_closed_form_rectangle() -> None:
    a, b, e = 2.0, 1.0, 0.3
    m = _model(f"rectangle-{a}x{b}", tap_energy=e)
    half_diag = math.hypot(a / 2, b / 2)
    long_down = [i for i, h in enumerate(m.heights) if abs(h - b / 2) < 1e-12]
    for i in long_down:
        np.testing.assert_allclose(m.barriers[i], half_diag - b / 2, atol=1e-12)
        Q = m.tap_matrix()
        np.testing.assert_allclose(Q[i, m.neighbours[i]], 0.5 * math.exp(-(half_diag - b / 2) / e),
                                   atol=1e-14)
    np.testing.assert_allclose(m.tap_matrix().sum(axis=1), 1.0, atol=1e-14)


def test_default_tap_energy_is_the_median_barrier() -> None:
    m = _model()
    assert m.tap_energy_default and m.tap_energy == pytest.approx(float(np.median(m.barriers)))
    with pytest.raises(ModelValidationError, match="tap_energy=-1"):
        _model(tap_energy=-1)


@pytest.mark.parametrize("sensor", ["none", "camera", "sets"])
def test_hard_shake_loop_takes_one_over_p(sensor: str) -> None:
    m = _model()
    for target in range(m.n_poses):
        task = shake_task(m, target, sensor=sensor)
        others = {f"pose{i}": "shake" for i in range(m.n_poses) if i != target}
        ind = induce(task, strategy_from_table(task, "shake", "state", others))
        es = expected_steps(ind, tol=1e-12)
        assert es.start == pytest.approx(1 / m.probabilities[target], rel=1e-10)
        tts = time_to_success(ind, horizon=40)
        p = m.probabilities[target]
        np.testing.assert_allclose(tts.cdf, 1 - (1 - p) ** np.arange(41), atol=1e-12)


def test_simulated_loop_is_calibrated() -> None:
    # geometric(p): mean 1/p, sd sqrt(1-p)/p; 4.5 standard errors fail falsely ~7e-6
    m = _model()
    target = int(np.argmin(m.probabilities))
    p = m.probabilities[target]
    n = 40_000
    res = simulate(shake_step, shake_init, ShakeLoopParams(m, target), n_episodes=n,
                   horizon=100_000, rng=123)
    assert res.n_censored == 0
    se = math.sqrt(1 - p) / p / math.sqrt(n)
    assert abs(res.mean - 1 / p) < 4.5 * se


def test_best_mix_beats_pure_shaking_and_its_simulation_agrees() -> None:
    m = _model()
    target = 0
    task = shake_task(m, target, sensor="camera")
    best = plan_min_expected(task)
    vals = best.values[1:]
    assert (vals <= 1 / m.probabilities[target] + 1e-9).all()
    table = best.strategy.table.toarray()
    acts = tuple(int(np.argmax(table[i])) if i != target else 0 for i in range(m.n_poses))
    worst = int(np.argmax(best.values))
    n = 40_000
    res = simulate(shake_step, shake_init, ShakeLoopParams(m, target, acts, start=worst),
                   n_episodes=n, horizon=100_000, rng=7)
    # tolerance from the simulated spread (the exact variance needs the chain; 4.5 sigma)
    assert abs(res.mean - best.values[worst]) < 4.5 * res.std / math.sqrt(n)


def test_set_valued_sensor_groups_equal_heights() -> None:
    m = _model("rectangle-2x1")
    task = shake_task(m, 1, sensor="sets")
    assert task.sensor is not None and task.sensor.kind == "sets"
    assert len(task.sensor.readings) == 2  # long-edge-down poses and short-edge-down poses


def test_bad_targets() -> None:
    m = _model()
    with pytest.raises(ModelValidationError, match=r"target pose 9; expected an integer in 0\.\.3"):
        shake_task(m, 9)
    with pytest.raises(ModelValidationError, match="target pose 5"):
        ShakeLoopParams(m, 5)


def test_random_part_shake_matrix_rows() -> None:
    m = ShakeModel.from_distribution(resting_distribution(Part("s", random_star(30, 2))))
    np.testing.assert_allclose(m.shake_matrix().sum(axis=1), 1.0, atol=1e-12)
    assert (m.tip_probabilities() <= 0.5).all()


def test_vibration_closed_form_rectangle() -> None:
    # 2 x 1 rectangle: margins atan(2) (long edge down) and atan(1/2) (short edge down)
    m = _model("rectangle-2x1", vibration_deg=40.0)
    a = math.radians(40.0)
    V = m.vibrate_matrix()
    np.testing.assert_allclose(V.sum(axis=1), 1.0, atol=1e-14)
    for i, h in enumerate(m.heights):
        margin = math.atan(2.0) if abs(h - 0.5) < 1e-12 else math.atan(0.5)
        tip = max(0.0, a - margin) / (2 * a)
        np.testing.assert_allclose(V[i, m.neighbours[i]], tip, atol=1e-12)
    with pytest.raises(ModelValidationError, match="vibration_deg=0"):
        _model(vibration_deg=0)


def test_simulated_vibration_matches_its_matrix() -> None:
    # one step from each pose: frequencies of the next pose against the vibration matrix rows
    m = _model("trapezoid", vibration_deg=35.0)
    V = m.vibrate_matrix()
    n = 40_000
    for s in range(m.n_poses):
        target = (s + 1) % m.n_poses
        res = simulate(shake_step, shake_init,
                       ShakeLoopParams(m, target, (2,) * m.n_poses, start=s),
                       n_episodes=n, horizon=1, rng=11 + s)
        p = V[s, target]
        se = math.sqrt(p * (1 - p) / n) + 1e-12
        assert abs(res.success_rate - p) <= 4.5 * se + 1e-9


def test_memoryless_mix_never_worse_than_pure_shaking() -> None:
    from jostle.report.sections.parts import _memoryless_mix

    m = _model("trapezoid")
    target = 0
    task = shake_task(m, target, sensor="none")
    p = m.probabilities
    prior = {f"pose{i}": float(p[i] / (1 - p[target])) for i in range(m.n_poses) if i != target}
    best = _memoryless_mix(task, prior, tol=1e-10)
    # pure shaking is on the grid: 1/p from every start
    assert best["expected_from_drop"] <= 1 / p[target] + 1e-9
    w = best["weights"]
    assert sum(w.values()) == pytest.approx(1.0)


def test_seeded_loop_is_identical_in_another_process() -> None:
    from _procs import python_stdout

    code = ("from jostle.continuous.parts import *\n"
            "from jostle.mc import simulate\n"
            "m = ShakeModel.from_distribution(resting_distribution(builtin_part('L-shape')))\n"
            "r = simulate(shake_step, shake_init, ShakeLoopParams(m, 0, (0, 1, 2, 1)),"
            " n_episodes=3000, horizon=500, rng=42)\n"
            "print(repr(r.mean), int(r.steps.sum()))\n")
    outs = [python_stdout(code, hash_seed=seed) for seed in ("0", "12345")]
    assert outs[0] == outs[1] and outs[0].strip()
