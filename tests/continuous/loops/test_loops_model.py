"""Per-attempt probabilities by quadrature against Monte Carlo of the mechanics; the loops' tasks.

Monte-Carlo tolerances: 4.5 binomial (or sample) standard errors, false alarms ~7e-6 per check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from jostle.analysis import expected_steps
from jostle.continuous.loops import (
    Drawer,
    Key,
    Needle,
    Slot,
    Tap,
    drawer_curve,
    drawer_step,
    key_step,
    loop_init,
    loop_task,
    needle_init,
    needle_step,
    needle_task,
    tap_curve,
    tap_step,
)
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.mc import simulate
from jostle.strategy import uniform

N = 200_000


def _mean_ok(sim: object, target: float, slack: float = 0.0) -> None:
    """The simulated mean within 4.5 standard errors (from its 95% CI) of ``target``."""
    lo, hi = sim.ci95  # type: ignore[attr-defined]
    se = (hi - lo) / (2 * 1.959963984540054)
    assert abs(sim.mean - target) <= 4.5 * se + slack, (sim.mean, target, se)  # type: ignore[attr-defined]


def _binom_ok(p: float, hits: np.ndarray) -> None:
    se = math.sqrt(max(p * (1 - p), 1e-12) / hits.size)
    assert abs(hits.mean() - p) <= 4.5 * se + 1e-12, (hits.mean(), p)


@pytest.mark.parametrize("kw", [{}, {"push_angle": -5.0, "push_moment": -3.0},
                                {"angle_amp": 0.0}, {"moment_amp": 0.0}])
def test_drawer_quadrature_matches_sampling(kw: dict[str, float]) -> None:
    d = Drawer(**kw)
    rng = np.random.default_rng(11)
    xi = rng.uniform(-1, 1, (2, N))
    hits = d.slides_at(d.push_angle + d.angle_amp * xi[0], d.push_moment + d.moment_amp * xi[1])
    _binom_ok(d.p_attempt(), hits)


def test_drawer_jiggle_range() -> None:
    d = Drawer()
    assert not bool(d.slides_at(d.push_angle, d.push_moment))  # the nominal push jams
    c = drawer_curve(d, n=61)
    assert c.p_deterministic == 0.0 and c.p[0] == 0.0           # too small never unjams
    assert 0 < c.best_amplitude < c.amplitude[-1]               # an interior optimum...
    assert c.p[-1] < 0.75 * c.best_p                            # ...too large jams again
    assert c.helps is not None and c.helps[0] > 0
    dense = np.array([d.scaled(s).p_attempt() for s in np.linspace(0, c.amplitude[-1], 601)])
    assert c.best_p >= dense.max() - 1e-9


def test_wedged_drawer_never_slides() -> None:
    d = Drawer(slot=Slot(depth=0.2))
    assert d.slot.wedged and d.p_attempt() == 0.0


def test_tap_quadrature_matches_sampling() -> None:
    for t in (Tap(), Tap(j_max=5.0), Tap(hold=0.5, gain=0.3)):
        rng = np.random.default_rng(5)
        hits = t.released(rng.uniform(-np.pi, np.pi, N), rng.uniform(0, t.j_max, N))
        _binom_ok(t.p_attempt(), hits)


def test_tap_limits_and_curve() -> None:
    assert Tap(j_max=0.0).p_attempt() == 0.0  # pushing alone never frees a wedged part
    assert Tap(slot=Slot(depth=0.5)).p_attempt() == 1.0  # not wedged: nothing to free
    c = tap_curve(Tap(), n=41)
    assert np.all(np.diff(c.p) >= -1e-12) and c.p_deterministic == 0.0


def test_needle_probability_and_chain() -> None:
    n = Needle()
    rng = np.random.default_rng(3)
    for x in (0.0, 0.7, 2.0):
        e = n.sigma_sense * rng.standard_normal(N)
        z = rng.standard_normal(N)
        xs = x + e
        _binom_ok(float(n.p_attempt(x)), np.abs(x - xs + np.abs(xs) * n.sigma_vel * z) <= n.half)
    assert not n.guaranteed()  # 3-sigma errors exceed the clearance: no guaranteed strategy
    task = needle_task(n, n_cells=101)
    exact = expected_steps(induce(task, uniform(task)), adversary="worst").start
    sim = simulate(needle_step, needle_init, n, n_episodes=100_000, horizon=10_000, rng=9)
    # discretisation error of 101 cells is < 1e-3 here (201 and 801 cells agree to 2e-6)
    _mean_ok(sim, exact, slack=1e-3)


def test_needle_without_control_error_is_geometric() -> None:
    n = Needle(sigma_vel=0.0)
    p = math.erf(n.half / (n.sigma_sense * math.sqrt(2)))
    assert float(n.p_attempt(1.3)) == pytest.approx(p, rel=1e-9)
    task = needle_task(n, n_cells=41)
    e = expected_steps(induce(task, uniform(task)), adversary="worst").start
    assert e == pytest.approx(1 / p, rel=1e-6)


def test_needle_guaranteed_when_errors_are_small() -> None:
    assert Needle(sigma_sense=0.01, sigma_vel=0.01, start=1.0).guaranteed()


def test_key_closed_form_and_best_amplitude() -> None:
    k = Key()
    assert k.p_attempt(0.0) == pytest.approx(math.erf(0.25 / math.sqrt(2)))
    a, t = k.best_amplitude()
    grid = np.linspace(0, 6, 60001)
    tg = np.asarray(k.attempt_time(grid)) / np.asarray(k.p_attempt(grid))
    assert t <= tg.min() + 1e-9 and abs(a - grid[np.argmin(tg)]) < 1e-3
    assert t < float(k.attempt_time(0.0)) / k.p_attempt(0.0)  # oscillating beats straight
    sim = simulate(key_step, loop_init, (k, a), n_episodes=100_000, horizon=10_000, rng=2)
    _mean_ok(sim, 1 / k.p_attempt(a))


def test_key_oscillation_stops_helping() -> None:
    k = Key()
    lo, hi = k.helps_range()  # type: ignore[misc]
    straight = float(k.attempt_time(0.0)) / k.p_attempt(0.0)
    assert lo == 0.0 and float(k.attempt_time(hi)) / k.p_attempt(hi) == pytest.approx(straight, rel=1e-9)
    assert float(k.attempt_time(hi * 1.1)) / k.p_attempt(hi * 1.1) > straight
    assert Key(t_per_amp=100.0).helps_range() is None  # oscillating too costly never helps


@pytest.mark.parametrize("p", [0.0, 0.3, 1.0])
def test_loop_task_gives_one_over_p(p: float) -> None:
    """A check of the engine: a geometric loop takes 1/p attempts by construction."""
    t = loop_task("x", p)
    e = expected_steps(induce(t, uniform(t)), adversary="worst").start
    assert e == (math.inf if p == 0 else pytest.approx(1 / p, rel=1e-12))


def test_simulated_loops_match_probabilities() -> None:
    for step, params, p in [(drawer_step, Drawer(), Drawer().p_attempt()),
                            (tap_step, Tap(), Tap().p_attempt())]:
        sim = simulate(step, loop_init, params, n_episodes=50_000, horizon=100_000, rng=1)
        _mean_ok(sim, 1 / p)


def test_bad_parameters_raise() -> None:
    with pytest.raises(ParameterError, match="89 degrees"):
        Drawer(push_angle=80.0, angle_amp=10.0)
    with pytest.raises(ParameterError, match="thread="):
        Needle(thread=1.0, eye=0.5)
    with pytest.raises(ParameterError, match="amplitude="):
        Key().p_attempt(-1.0)
