"""The u-trap acceptance of issue 15, the discretised task against simulation, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jostle.analysis import expected_steps, qualitative
from jostle.continuous.navigation import (
    GridWorld,
    builtin_world,
    nav_init,
    nav_step,
    navigation_params,
    navigation_task,
    projected_normal_density,
)
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.mc import simulate
from jostle.strategy import uniform


def _analyse(p: object, sub: int = 1) -> tuple[float, bool]:
    nt = navigation_task(p, sub=sub)  # type: ignore[arg-type]
    ind = induce(nt.task, uniform(nt.task))
    trapped = bool(~qualitative(ind).possible[nt.start_state])
    return float(expected_steps(ind, adversary="worst").start), trapped


def test_gradient_is_trapped_in_the_u() -> None:
    p = navigation_params(builtin_world("u-trap"), strategy="gradient")
    sim = simulate(nav_step, nav_init, p, n_episodes=50, horizon=2000, rng=1)
    assert 1 - sim.n_censored / 50 <= 0.05
    e, trapped = _analyse(p)
    assert trapped and math.isinf(e)


def test_navfn_always_succeeds_in_the_certified_number_of_steps() -> None:
    p = navigation_params(builtin_world("u-trap"), strategy="navfn")
    sim = simulate(nav_step, nav_init, p, n_episodes=20, horizon=2000, rng=1)
    assert sim.n_censored == 0
    e, trapped = _analyse(p)
    assert not trapped and sim.mean == e


@pytest.mark.parametrize("strategy,kw", [("noise", {"eta": 8.0}), ("rpp", {"walk": 30}), ("feedback", {})])
def test_randomized_strategies_escape(strategy: str, kw: dict[str, float]) -> None:
    p = navigation_params(builtin_world("u-trap"), strategy=strategy, **kw)  # type: ignore[arg-type]
    sim = simulate(nav_step, nav_init, p, n_episodes=200, horizon=20_000, rng=3)
    assert 1 - sim.n_censored / 200 >= 0.99


def test_projected_normal_density_matches_sampling() -> None:
    s = 1.3
    rng = np.random.default_rng(0)
    z = rng.standard_normal((2, 400_000)) / s
    ang = np.arctan2(z[1], 1 + z[0])
    hist, edges = np.histogram(ang, bins=36, range=(-np.pi, np.pi))
    mid = 0.5 * (edges[1:] + edges[:-1])
    expect = projected_normal_density(mid, np.array(s)) * (edges[1] - edges[0]) * ang.size
    assert np.max(np.abs(hist - expect) / np.sqrt(expect)) < 4.5


def test_discretisation_gap_shrinks_in_an_open_world() -> None:
    n = 14
    goal = np.zeros((n, n), bool)
    goal[1:3, 1:3] = True
    w = GridWorld("open", np.ones((n, n), bool), goal, (11.5, 10.5))
    p = navigation_params(w, strategy="noise", eta=1.5)
    sim = simulate(nav_step, nav_init, p, n_episodes=40_000, horizon=100_000, rng=7)
    lo, hi = sim.ci95
    se = (hi - lo) / 3.92
    gaps = [abs(_analyse(p, sub)[0] - sim.mean) for sub in (1, 2, 4)]
    assert gaps[2] < gaps[0]
    assert gaps[2] <= 0.05 * sim.mean + 4.5 * se  # within 5% at 4 sub-cells per side


def test_rejects_bad_parameters() -> None:
    w = builtin_world("u-trap")
    with pytest.raises(ParameterError, match="strategy="):
        navigation_params(w, strategy="teleport")
    with pytest.raises(ParameterError, match="step="):
        navigation_params(w, strategy="noise", step=3.0)
    with pytest.raises(ParameterError, match="eta="):
        navigation_params(w, strategy="noise", eta=float("nan"))


def test_serial_and_dask_agree() -> None:
    pytest.importorskip("distributed")
    p = navigation_params(builtin_world("u-trap"), strategy="feedback")
    a = simulate(nav_step, nav_init, p, n_episodes=300, horizon=500, rng=11, chunk_size=100)
    b = simulate(nav_step, nav_init, p, n_episodes=300, horizon=500, rng=11, chunk_size=100,
                 backend="dask", n_workers=2)
    assert a.mean == b.mean and a.n_censored == b.n_censored
