"""Discrete chains of induced models simulated on the Monte-Carlo engine (design §1.8)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import jostle.mc
from jostle.analysis import expected_steps
from jostle.analysis.distribution import time_to_success
from jostle.errors import ParameterError
from jostle.induced import InducedModel, induce
from jostle.mc.engine import simulate as engine_simulate
from jostle.sim import SimulationResult, chain_init, chain_params, chain_step, simulate
from jostle.strategy import uniform
from jostle.tasks import grid, three_state


def _three_state() -> InducedModel:
    t = three_state()
    return induce(t, uniform(t))


def test_one_result_type() -> None:
    assert SimulationResult is jostle.mc.SimulationResult
    res = simulate(_three_state(), n_episodes=50, horizon=100, rng=1)
    lo, hi = res.ci95  # a property, as everywhere
    assert lo < res.mean < hi and res.sem == pytest.approx(res.std / math.sqrt(50))
    assert res.params.start_state == "s1" and res.to_dict()["params"]["task"] == "three-state"


def test_mean_against_the_exact_geometric_time() -> None:
    # uniform random actions on figure 1.17: T ~ geometric(1/2) against every adversary, E[T] = 2
    # and Var[T] = 2 (exact, time_to_success); 4.5 standard errors: false failure ~7e-6
    ind = _three_state()
    exact = time_to_success(ind, start="s1")
    assert (exact.mean, exact.variance) == (2.0, 2.0)
    n = 40_000
    res = simulate(ind, n_episodes=n, horizon=10_000, start="s1", rng=20261217, chunk_size=8192)
    assert res.n_chunks == 5 and res.n_censored == 0
    assert abs(res.mean - 2.0) <= 4.5 * math.sqrt(2.0 / n)


def test_distribution_against_the_exact_cdf_on_a_grid() -> None:
    # grid(4) from the far corner under the uniform strategy and its worst adversary: the
    # empirical P[T <= k] lies within 4.5 binomial standard errors of the exact backward-sweep
    # CDF at every k <= 14
    g = grid(4)
    ind = induce(g, uniform(g))
    pol = expected_steps(ind).policy
    start = "3,3"
    exact = time_to_success(ind, horizon=14, adversary=pol, start=start)
    n = 20_000
    res = simulate(ind, pol, n_episodes=n, horizon=14, start=start, rng=5)
    emp = np.array([np.mean(res.success & (res.steps <= k)) for k in range(15)])
    se = np.sqrt(exact.cdf * (1 - exact.cdf) / n)
    assert np.all(np.abs(emp - exact.cdf) <= 4.5 * se + 1e-12)
    assert exact.cdf[8] > 0.05 and exact.cdf[14] < 0.99  # not a degenerate comparison
    # runs out at the horizon are censored, recorded apart from success
    assert res.n_censored > 0 and np.all(res.steps[~res.success] == 14)
    assert res.mean_is_lower_bound


def test_simulate_is_the_engine_running_chain_step() -> None:
    g = grid(4)
    ind = induce(g, uniform(g))
    a = simulate(ind, n_episodes=1000, horizon=500, rng=3, chunk_size=300)
    b = engine_simulate(chain_step, chain_init, chain_params(ind), n_episodes=1000, horizon=500,
                        rng=3, chunk_size=300)
    assert np.array_equal(a.steps, b.steps) and np.array_equal(a.success, b.success)
    c = simulate(ind, n_episodes=1000, horizon=500, rng=4, chunk_size=300)
    assert not np.array_equal(a.steps, c.steps)


def test_one_step_frequencies_match_the_chain_rows() -> None:
    # the searchsorted sampler against the chain's own row: every successor's frequency within
    # 4.5 binomial standard errors of its probability
    g = grid(3)
    ind = induce(g, uniform(g))
    params = chain_params(ind)
    P = expected_steps(ind).policy.chain(ind)
    P = P.tocsr() if hasattr(P, "tocsr") else P
    s = 4  # the centre of the 3x3 grid: several successors
    row = P[[s], :].toarray().ravel()
    assert np.count_nonzero(row) >= 3
    n = 100_000
    (nxt,), _ = chain_step(params, (np.full(n, s, dtype=np.int64),), np.random.default_rng(8))
    freq = np.bincount(nxt, minlength=row.size) / n
    assert np.all(np.abs(freq - row) <= 4.5 * np.sqrt(row * (1 - row) / n) + 1e-12)


def test_trivial_starts_and_validation() -> None:
    ind = _three_state()
    res = simulate(ind, n_episodes=10, horizon=5, start="G", rng=0)
    assert res.steps.tolist() == [0] * 10 and res.success.all() and res.episode_steps == 0
    res0 = simulate(ind, n_episodes=3, horizon=0, rng=0)
    assert res0.n_censored == 3 and res0.steps.tolist() == [0, 0, 0]
    with pytest.raises(ParameterError, match=re.escape("start='nowhere': not a state of task")):
        simulate(ind, n_episodes=10, horizon=5, start="nowhere")
    with pytest.raises(ParameterError, match=re.escape("n_episodes=0: expected an integer >= 1")):
        simulate(ind, n_episodes=0, horizon=5)
    with pytest.raises(ParameterError, match=re.escape("horizon=-1: expected an integer >= 0")):
        simulate(ind, n_episodes=1, horizon=-1)
