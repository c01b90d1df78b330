"""Guaranteed planning over knowledge states (thesis §3.2.4, §3.8, §3.13.1), re-checked by analysis."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings

import jostle.tasks
from catalogue import ENTRIES, task_dicts
from jostle.analysis import expected_steps, reach_probability
from jostle.analysis.distribution import time_to_success
from jostle.errors import InfeasibleError, StateLimitError
from jostle.induced import induce
from jostle.induced_product import induce_product
from jostle.io.convert import task_from_dict
from jostle.model.task import Task
from jostle.planning import attractor_plan, plan_guaranteed, worst_case_steps
from jostle.planning.families import combination_lock, near_sensorless
from knowledge_reference import brute_labels


def _reference_label(task: Task) -> float:
    """ℓ(K0) by value iteration over *all* subsets with Python sets (exhaustive, n <= 6)."""
    prior, _ = brute_labels(task)
    return prior[frozenset(np.flatnonzero(task.start).tolist())]


def _check_on_induced(task: Task, plan) -> None:  # type: ignore[no-untyped-def]
    """The planner's bound must hold on the induced model for every adversary (and be tight)."""
    ind = induce_product(task, plan.strategy)
    assert reach_probability(ind).start == 1.0
    wc = worst_case_steps(ind)
    assert float(wc[ind.start].max()) == plan.bound  # the worst case over adversaries and coins
    worst = expected_steps(ind, adversary="worst")
    best = expected_steps(ind, adversary="best")
    assert worst.start <= plan.bound + 1e-9
    assert float(best.values[ind.start].max()) <= worst.start + 1e-9
    k = int(plan.bound)
    names = ind.state_names
    env_at_k = []
    for s in np.flatnonzero(ind.start):
        env = time_to_success(ind, adversary="envelope", start=names[s], horizon=k)
        assert env.cdf[k] == pytest.approx(1.0, abs=1e-12)  # within k steps against every adversary
        env_at_k.append(env.cdf[k - 1] if k > 0 else 1.0)
    if k > 0:
        assert min(env_at_k) < 1.0 - 1e-12  # and not within k - 1: the bound is tight


def test_figure_1_17_has_no_guaranteed_strategy() -> None:
    # thesis-ch1.txt L1302-1304: no guaranteed strategy from {s1, s2}
    task = jostle.tasks.three_state()
    p = plan_guaranteed(task)
    assert not p.exists and p.bound == math.inf and p.strategy is None
    assert p.blocking == (("s1", "s2"),)
    assert p.verify_certificate()
    assert p.table() == ()
    with pytest.raises(InfeasibleError, match=re.escape("blocking knowledge states {s1,s2}")):
        plan_guaranteed(task, require=True)
    # from a known state there is one (thesis-notes.md §3.2.4 table): label 1
    for s, a in (("s1", "A1"), ("s2", "A2")):
        t1 = Task(task.name, task.model, task.goal, np.array([x == s for x in task.state_names]),
                  task.sensor)
        q = plan_guaranteed(t1)
        assert q.exists and q.bound == 1.0 and q.table()[0].action == a
        _check_on_induced(t1, q)


@pytest.mark.parametrize("entry", [e.name for e in ENTRIES])
def test_catalogue_against_exhaustive_search(entry: str) -> None:
    task = next(e for e in ENTRIES if e.name == entry).task()
    p = plan_guaranteed(task)
    assert p.bound == _reference_label(task)
    if p.exists:
        _check_on_induced(task, p)
    else:
        assert p.verify_certificate()


@settings(max_examples=80, deadline=None)
@given(task_dicts(max_non_goal=3, max_actions=2))
def test_random_tasks_against_exhaustive_search(doc: dict) -> None:
    task = task_from_dict(doc)
    p = plan_guaranteed(task)
    assert p.bound == _reference_label(task)
    if p.exists:
        _check_on_induced(task, p)
    else:
        assert p.verify_certificate()


@settings(max_examples=60, deadline=None)
@given(task_dicts(max_non_goal=4, max_actions=3, sensors=("perfect",)))
def test_attractor_equals_knowledge_planner_under_perfect_sensing(doc: dict) -> None:
    task = task_from_dict(doc)
    a = attractor_plan(task)
    p = plan_guaranteed(task)
    assert a.bound == p.bound
    if a.exists:
        ind = induce(task, a.strategy)
        wc = worst_case_steps(ind)
        fin = np.isfinite(a.labels)
        # on every state with a label, the attractor strategy attains it exactly
        reach = np.zeros(task.n_states, bool)
        reach[np.flatnonzero(task.start)] = True
        assert float(wc[task.start].max()) == a.bound
        assert (wc[fin & reach] == a.labels[fin & reach]).all()


def test_attractor_corridor() -> None:
    # a deterministic corridor (labels i) with an adversarial fork at every state; the layered
    # attractor does one vectorised pass per label value, so deep graphs cost per layer (the
    # 10^6-state figure is in benchmarks/bench_planning.py, on a shallow grid)
    n = 5_000
    from jostle.model.builders import from_coo

    i = np.arange(1, n, dtype=np.int64)
    s = np.concatenate([i, i, i])
    a = np.concatenate([np.zeros_like(i), np.ones_like(i), np.ones_like(i)])
    c = np.concatenate([np.zeros_like(i), np.zeros_like(i), np.ones_like(i)])
    t = np.concatenate([i - 1, np.minimum(i + 1, n - 1), i - 1])
    model = from_coo(n, 2, s, a, c, t, np.ones(len(s)), state_names=[str(k) for k in range(n)],
                     action_names=["back", "fork"])
    goal = np.zeros(n, bool)
    goal[0] = True
    task = Task("corridor", model, goal, ~goal)
    p = attractor_plan(task)
    assert p.bound == n - 1
    np.testing.assert_array_equal(p.labels, np.arange(n, dtype=np.float64))
    assert (p.action[1:] == 0).all()


@pytest.mark.parametrize("n", [1, 2, 5, 9])
def test_combination_lock(n: int) -> None:
    task = combination_lock(n)
    p = plan_guaranteed(task)
    assert p.bound == n  # the known plan
    _check_on_induced(task, p)
    # random play: E_0 = 2^(n+1) - 2 (derivation in jostle.planning.families.combination_lock)
    e = expected_steps(induce(task, jostle.strategy.uniform(task)))
    assert e.start == pytest.approx(2 ** (n + 1) - 2, rel=1e-9)


@pytest.mark.parametrize("n", [2, 3, 6, 10])
def test_near_sensorless_explores_every_subset(n: int) -> None:
    task = near_sensorless(n)
    p = plan_guaranteed(task)
    non_goal_posts = int((~p.graph.post_goal).sum())
    assert non_goal_posts == 2 ** n - 1
    assert p.exists
    _check_on_induced(task, p)


def test_state_limit() -> None:
    with pytest.raises(StateLimitError, match="max_states=100"):
        plan_guaranteed(near_sensorless(10), max_states=100)
