"""Randomized plans and connectivity (thesis §1.3, §3.2.7, §3.9, §3.10), checked by analysis."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings

import jostle.tasks
from catalogue import task_dicts
from jostle.analysis import expected_steps
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.io.convert import task_from_dict
from jostle.planning import make_plan, plan_guessing, plan_uniform
from jostle.planning.connectivity import connectivity
from jostle.planning.families import combination_lock, near_sensorless
from jostle.strategy import uniform


def test_figure_1_17_uniform_and_guess() -> None:
    task = jostle.tasks.three_state()
    u = plan_uniform(task)
    assert u.figures is not None
    # thesis-ch1.txt L1355-1362: uniform random choice takes 2 expected steps, every adversary
    assert u.figures.expected_steps_worst == pytest.approx(2.0, abs=1e-9)
    assert u.figures.p_reach_worst == 1.0
    assert u.figures.worst_case_steps == math.inf  # no guarantee, only an expectation
    g = plan_guessing(task)
    assert g.guessing is not None and g.figures is not None
    # thesis-notes.md §3.9: the cover {s1}, {s2}, k = 1, M = 2, so E[T] <= 2; exact value 2
    assert (g.guessing.M, g.guessing.k, g.planner_bound) == (2, 1, 2.0)
    assert g.figures.expected_steps_worst == pytest.approx(2.0, abs=1e-9)


@pytest.mark.parametrize("task", [jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements"),
                                  near_sensorless(4), near_sensorless(6), combination_lock(4),
                                  jostle.tasks.three_state(probabilistic=True)],
                         ids=lambda t: t.name)
@pytest.mark.parametrize("multi", [False, True], ids=["guess", "multiguess"])
def test_guessing_bound_holds_on_induced_model(task, multi: bool) -> None:  # type: ignore[no-untyped-def]
    g = plan_guessing(task, multi=multi)
    assert g.figures is not None and g.guessing is not None
    assert g.figures.p_reach_worst == 1.0
    # E[T] <= M k (thesis-notes.md §3.9), for every adversary: the analysis's worst case
    assert g.figures.expected_steps_worst <= g.guessing.bound + 1e-9
    assert g.figures.expected_steps_best <= g.figures.expected_steps_worst + 1e-9
    if multi and plan_guessing(task).guessing is not None:
        gp = make_plan(task, "guaranteed")
        if gp.exists:  # a guaranteed K0 needs no guess: the multi-guess table is the plan
            assert g.guessing.M == 0
            assert g.figures.worst_case_steps == gp.planner_bound


def test_guessing_needs_connectivity() -> None:
    task = task_from_dict({
        "format": "jostle-task/1", "name": "trap", "states": ["a", "b", "G"], "goal": ["G"],
        "start": ["a", "b"], "actions": {"go": {"a": "G", "b": "b"}}})
    with pytest.raises(ParameterError, match=re.escape("no state of the knowledge state {b}")):
        plan_guessing(task)


def test_combination_lock_randomization_cannot_help() -> None:
    n = 6
    t = combination_lock(n)
    u = make_plan(t, "uniform")
    g = make_plan(t, "guaranteed")
    assert u.figures is not None and g.figures is not None
    assert u.figures.expected_steps_worst == pytest.approx(2 ** (n + 1) - 2, rel=1e-9)
    assert g.figures.worst_case_steps == n and g.planner_bound == n


def test_plan_to_dict_shape() -> None:
    d = make_plan(jostle.tasks.three_state(), "guaranteed").to_dict()
    assert d["exists"] is False and d["worst_case_bound"] == math.inf
    assert d["start"]["expected_steps_worst"] == math.inf
    assert d["blocking"] == [["s1", "s2"]]
    d = make_plan(near_sensorless(3), "guaranteed").to_dict()
    assert d["exists"] is True and d["worst_case_bound"] == d["planner_bound"] == 4.0
    assert set(d["start"]) == {"p_reach_worst", "expected_steps_worst", "expected_steps_best"}
    assert d["table"][0]["knowledge"] == ["0", "1", "2"]
    with pytest.raises(ParameterError, match="strategy"):
        make_plan(near_sensorless(3), "nonsense")


@settings(max_examples=80, deadline=None)
@given(task_dicts(max_non_goal=4, max_actions=2, sensors=("goal",)))
def test_uniform_converges_exactly_where_connected(doc: dict) -> None:
    # purely non-deterministic tasks: every row a point mass (distributions replaced by sets)
    for table in doc["actions"].values():
        for s, out in list(table.items()):
            if isinstance(out, dict):
                table[s] = sorted(out)
            elif isinstance(out, list) and out and isinstance(out[0], dict):
                table[s] = sorted({k for d in out for k in d})
    task = task_from_dict(doc)
    c = connectivity(task)
    e = expected_steps(induce(task, uniform(task)))
    assert np.isfinite(e.start) == c.nondeterministic
    if not c.nondeterministic:
        assert c.blocking  # and the test names why


@settings(max_examples=60, deadline=None)
@given(task_dicts(max_non_goal=3, max_actions=2))
def test_guaranteed_bound_at_least_expected_times(doc: dict) -> None:
    task = task_from_dict(doc)
    p = make_plan(task, "guaranteed")
    if p.exists:
        assert p.figures is not None
        assert p.figures.worst_case_steps == p.planner_bound
        assert p.planner_bound >= p.figures.expected_steps_worst - 1e-9
        assert p.figures.expected_steps_worst >= p.figures.expected_steps_best - 1e-9


def test_connectivity_reports() -> None:
    c = connectivity(jostle.tasks.three_state())
    assert c.probabilistic and c.nondeterministic and c.to_dict()["blocking"] == []
    t = task_from_dict({
        "format": "jostle-task/1", "name": "trap", "states": ["a", "b", "G"], "goal": ["G"],
        "start": ["a"], "actions": {"go": {"a": ["G", "b"], "b": "b"}}})
    c = connectivity(t)
    assert not c.probabilistic and not c.nondeterministic
    assert c.blocking == ("a", "b") and c.trapped == ("b",)


def test_guessing_product_monte_carlo() -> None:
    # simulate the guessing strategy's product model under the worst adversary and compare with
    # the exact mean of that chain; 4.5 standard errors from the exact variance: false-failure
    # rate ~7e-6 (normal approximation, 40k episodes)
    from jostle.analysis.distribution import time_to_success
    from jostle.sim import simulate

    g = plan_guessing(near_sensorless(4))
    ind = g.induced
    assert ind is not None
    start = ind.state_names[int(np.flatnonzero(ind.start)[-1])]
    exact = time_to_success(ind, start=start)
    n = 40_000
    sim = simulate(ind, n_episodes=n, horizon=10_000, start=start, rng=20261213)
    tol = 4.5 * math.sqrt(exact.variance / n)
    assert abs(sim.mean - exact.mean) <= tol


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_prime_clocks_exponential_guaranteed_polynomial_guess(m: int) -> None:
    from jostle.planning.families import PRIMES, prime_clocks

    t = prime_clocks(m)
    primes = PRIMES[:m]
    g = make_plan(t, "guaranteed")
    assert g.figures is not None
    # ℓ(K0) = lcm of the periods = their product (derivation in families.prime_clocks)
    assert g.planner_bound == g.figures.worst_case_steps == math.prod(primes)
    q = make_plan(t, "guess")
    assert q.figures is not None and q.guessing is not None
    assert q.figures.p_reach_worst == 1.0
    assert q.figures.expected_steps_worst <= q.guessing.bound + 1e-9
    assert q.guessing.bound <= sum(primes) * primes[-1]  # M k <= (Σ p_i) p_m
    if m == 4:
        assert g.figures.worst_case_steps > 4 * q.figures.expected_steps_worst
