"""Guessing covers run as strategies (thesis §3.9, §4.2.1; the construction is ours).

Every figure is the analysis engine's on the induced product; the checks are closed forms derived
below, the singleton guessing planner (which must be the special case), and an exhaustive
frozenset backchainer for the subset claim the construction relies on.
"""

from __future__ import annotations

import itertools
import math
import re
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

import jostle.tasks
from catalogue import task_dicts
from jostle.analysis import expected_steps
from jostle.errors import ParameterError
from jostle.io.convert import task_from_dict
from jostle.model.task import Task
from jostle.planning import CoverGuessRow, GuessCover, make_plan, plan_guessing
from jostle.planning.families import near_sensorless, prime_clocks
from jostle.planning.guaranteed import explore_knowledge
from jostle.planning.select import (
    COVER_KINDS,
    _plan_subsets,
    _universe,
    plan_cover_guessing,
    select_cover,
)
from jostle.strategy.knowledge import KnowledgeSpace
from knowledge_reference import brute_labels

KEYS4 = jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements")
KEYS5 = jostle.tasks.keys_in_the_dark(5, 2, variant="arrangements")
FAMILIES = [jostle.tasks.three_state(), prime_clocks(2), prime_clocks(3), prime_clocks(4), KEYS4,
            KEYS5, near_sensorless(3), near_sensorless(5)]
#: which cover of select_cover(K) each executed kind is (the same rule, applied to U)
AT_K = {"singletons": "uniform_singletons", "uniform-maximal": "maximal_uniform",
        "lp-maximal": "maximal_lp", "lp-budget": "best_budget"}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=4, max_actions=3))
def test_subsets_of_guaranteed_sets_have_no_longer_plans(doc: dict) -> None:
    """The claim the cover strategy relies on: K ⊆ K' ⇒ ℓ(K) <= ℓ(K') and ℓ⁺(K) <= ℓ⁺(K')."""
    task = task_from_dict(doc)
    prior, post = brute_labels(task)
    for P, Q in itertools.combinations(prior, 2):
        for a, b in ((P, Q), (Q, P)):
            if a < b:
                assert prior[a] <= prior[b] and post[a] <= post[b], (a, b)
    # the planner's labels of every subset of the non-goal states agree with the brute force
    elems = np.flatnonzero(~np.asarray(task.goal, bool))
    ks = KnowledgeSpace(task)
    try:
        sb = _plan_subsets(task, ks, elems)
    except ParameterError:  # some state in no guaranteed set; the labels are still checked
        return
    for mask in range(1, 1 << len(elems)):
        S = frozenset(int(elems[j]) for j in range(len(elems)) if mask >> j & 1)
        lab = float(sb.lab_all[mask]) if sb.fin[mask] else math.inf
        assert lab == prior[S]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=3, max_actions=3))
def test_random_tasks_singleton_cover_is_plain_guessing(doc: dict) -> None:
    task = task_from_dict(doc)
    try:
        q = plan_guessing(task)
    except ParameterError:
        with pytest.raises(ParameterError):
            plan_cover_guessing(task, "singletons")
        return
    p = plan_cover_guessing(task, "singletons")
    assert p.strategy is not None and q.strategy is not None
    assert p.strategy.table.shape == q.strategy.table.shape
    assert abs(p.strategy.table - q.strategy.table).sum() == 0
    assert p.figures == q.figures


# random tasks without a cover are filtered (assume): by design, and occasionally most of a
# run's draws (the health check then failed a run with 7 kept of 57)
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(task_dicts(max_non_goal=4, max_actions=3))
def test_random_tasks_cover_bounds_hold(doc: dict) -> None:
    task = task_from_dict(doc)
    for kind in COVER_KINDS[1:]:
        try:
            p = plan_cover_guessing(task, kind)
        except ParameterError:
            assume(False)
        assert p.figures is not None and p.guessing is not None
        assert p.guessing.n_fallback == 0  # the subset claim held
        if np.isfinite(p.planner_bound):
            # E <= k tau (derivation: plan_cover_guessing / the module docstring of select)
            assert p.figures.expected_steps_worst <= p.planner_bound * (1 + 1e-9) + 1e-9


@pytest.mark.parametrize("task", [jostle.tasks.three_state(), prime_clocks(2), prime_clocks(3),
                                  prime_clocks(4), KEYS4, near_sensorless(4),
                                  near_sensorless(6)], ids=lambda t: t.name)
def test_singleton_cover_is_plain_guessing(task: Task) -> None:
    p = plan_cover_guessing(task, "singletons")
    q = plan_guessing(task)
    assert p.strategy is not None and q.strategy is not None and p.guessing is not None
    assert abs(p.strategy.table - q.strategy.table).sum() == 0
    assert p.strategy.mode_names == q.strategy.mode_names
    assert p.figures == q.figures  # identical floats: the same strategy, the same analysis
    assert p.planner_bound == q.planner_bound == q.guessing.M * q.guessing.k  # type: ignore[union-attr]
    assert p.guessing.tau == p.guessing.M


@pytest.mark.parametrize("task", FAMILIES, ids=lambda t: t.name)
def test_executed_covers_bounds_hold(task: Task) -> None:
    s = select_cover(task)
    assert set(s.executed) == set(COVER_KINDS), s.executed_note
    for kind, e in s.executed.items():
        assert e.p_reach_worst == 1.0
        assert e.n_fallback == 0
        # the executed bound k tau holds, and is at most the cover's own k τ*(U)
        assert e.expected_steps_worst <= e.bound * (1 + 1e-9)
        assert e.bound <= e.cover_lp.bound * (1 + 1e-9)
        at_k = getattr(s, AT_K[kind])
        assert e.same_cover == (set(e.universe) == set(s.knowledge))
        if e.same_cover:
            # U = K: every re-guess state lies in K, so K's one-round bound k τ*(K) holds too
            assert e.cover_lp.sets == at_k.sets
            assert e.expected_steps_worst <= at_k.bound * (1 + 1e-9)


def test_one_round_bound_fails_without_repeated_reachability() -> None:
    # prime clocks m = 3: a failed finish leaves the whole clock set (10 states), so K0's uniform
    # singleton bound M k = 3 * 5 = 15 does not hold for the strategy (exact 58/3); the executed
    # bound k tau = 5 * 10 = 50 does
    s = select_cover(prime_clocks(3))
    e = s.executed["singletons"]
    assert not e.same_cover and len(e.universe) == 10
    assert s.uniform_singletons.bound == 15.0 < e.expected_steps_worst
    assert e.expected_steps_worst == pytest.approx(58 / 3, rel=1e-9) and e.bound == 50.0
    # the budgeted LP cover of U beats singleton guessing and the guaranteed plan (30) here
    b = s.executed["lp-budget"]
    assert b.expected_steps_worst < e.expected_steps_worst < 30.0


def test_keys_without_replacement_closed_form() -> None:
    # keys n, k good, arrangements: the budget-1 cover is S_j = {placements with key j good},
    # uniform LP weights (each placement lies in k of the n sets; the LP optimum q_j = 1/n is
    # unique).  After failed keys the true knowledge state is the placements avoiding them, S_j
    # meets it iff key j is untried, so the renormalised draw is a uniformly random untried key
    # and its plan is one try: sampling without replacement, E = (n + 1) / (k + 1)
    # (thesis-notes.md §2.4); the bound is k_plan τ* = 1 * n / k.
    for task, n, k in ((KEYS4, 4, 2), (KEYS5, 5, 2)):
        p = plan_cover_guessing(task, "lp-budget")
        assert p.figures is not None and p.guessing is not None
        assert all(isinstance(r, CoverGuessRow) for r in p.table)
        assert len(p.table) == n and all(r.plan_steps == 1.0 for r in p.table)  # type: ignore[union-attr]
        assert all(r.weight == pytest.approx(1 / n) for r in p.table)  # type: ignore[union-attr]
        assert p.figures.expected_steps_worst == pytest.approx((n + 1) / (k + 1), rel=1e-9)
        assert p.planner_bound == pytest.approx(n / k, rel=1e-9)


def test_prime_clocks_2_budget_cover_closed_form() -> None:
    # U = {c0.0, c0.1, c1.0, c1.1, c1.2}; the budget-3 cover is S1 = {c0.0, c1.0} (finish, 1
    # step), S2 = {c0.0, c1.1} (tick, tick, finish: 3), S3 = {c0.1, c1.2} (tick, finish: 2), 1/3
    # each.  From U (after a failed finish) a trial lasts 1, 3 or 2 steps whichever state the
    # robot is in, and is right w.p. 1/3 (2/3 at c0.0): W = 2 + (2/3) W, W = 6.  From K0 =
    # {c0.1, c1.1} the sets meeting K0 are S2 (guess {c1.1}) and S3 (guess {c0.1}), 1/2 each: at
    # c0.1, 1/2 * 2 + 1/2 * (3 + 6) = 11/2; at c1.1, 1/2 * 3 + 1/2 * (2 + 6) = 11/2.
    # The bound: k tau = 3 * 3 = 9.
    p = plan_cover_guessing(prime_clocks(2), "lp-budget")
    assert p.figures is not None and p.guessing is not None and p.induced is not None
    assert [r.guess for r in p.table] == [("c0.0", "c1.0"), ("c0.0", "c1.1"),  # type: ignore[union-attr]
                                         ("c0.1", "c1.2")]
    ex = expected_steps(p.induced, exact=True)
    assert ex.start_exact == Fraction(11, 2)
    assert (p.guessing.k, p.guessing.tau, p.planner_bound) == (3, 3.0, 9.0)
    assert p.figures.expected_steps_worst < make_plan(prime_clocks(2), "guess").figures.expected_steps_worst  # type: ignore[union-attr]


@pytest.mark.parametrize("n", [3, 5])
def test_near_sensorless_maximal_cover_is_the_guaranteed_plan(n: int) -> None:
    # K0 has a plan, so it is the only maximal set: guessing it is certain, the strategy is the
    # guaranteed plan (worst case 2n - 2, same expected steps)
    g = make_plan(near_sensorless(n), "guaranteed")
    assert g.figures is not None
    for kind in ("uniform-maximal", "lp-maximal"):
        p = plan_cover_guessing(near_sensorless(n), kind)
        assert p.figures is not None
        assert p.figures.worst_case_steps == 2 * n - 2 == g.figures.worst_case_steps
        assert p.figures.expected_steps_worst == pytest.approx(g.figures.expected_steps_worst,
                                                               rel=1e-12)


def test_fallback_when_a_subset_is_not_planned() -> None:
    # a cover whose graph holds the sets S but not their subsets: S ∩ T is not labelled, so the
    # strategy guesses S's own posterior (⊇ S ∩ T) instead; on prime clocks m = 2 the plans of
    # {c1.1} and of S2 = {c0.0, c1.1} (and of {c0.1} and S3) are the same actions, so the
    # figure is unchanged (11/2, derivation above) and the bound still holds
    task = prime_clocks(2)
    ref = plan_cover_guessing(task, "lp-budget")
    ks = KnowledgeSpace(task)
    names = [r.guess for r in ref.table]  # type: ignore[union-attr]
    bits = np.concatenate([ks.from_names(nm) for nm in names])
    g = explore_knowledge(task, space=ks, starts=bits)
    cov = GuessCover("custom", bits, np.ones(3), np.array([1, 3, 2]), g)
    p = plan_cover_guessing(task, cov)
    assert p.figures is not None and p.guessing is not None and ref.figures is not None
    assert p.guessing.n_fallback > 0 and p.guessing.cover == "custom"
    assert p.figures.expected_steps_worst == pytest.approx(5.5, rel=1e-9)
    assert p.figures.expected_steps_worst <= p.planner_bound


def test_universe_and_errors() -> None:
    # prime clocks: K0 holds one state per clock, but a failed finish can lead anywhere
    t = prime_clocks(3)
    assert len(_universe(t)) == 10 and int(np.asarray(t.start).sum()) == 3
    with pytest.raises(ParameterError, match="cover='bogus': expected one of"):
        plan_cover_guessing(t, "bogus")
    with pytest.raises(ParameterError, match="28 non-goal states are reachable"):
        plan_cover_guessing(prime_clocks(5), "lp-budget")
    # m = 5: the non-singleton covers are explained, the singletons still run
    s = select_cover(prime_clocks(5))
    assert set(s.executed) == {"singletons"} and "28 non-goal states" in s.executed_note
    trap = task_from_dict({
        "format": "jostle-task/1", "name": "trap", "states": ["a", "b", "G"], "goal": ["G"],
        "start": ["a"], "actions": {"go": {"a": "G", "b": "b"}, "slip": {"a": "b"}}})
    with pytest.raises(ParameterError, match=re.escape("state 'b' of the knowledge state")):
        plan_cover_guessing(trap, "lp-maximal")
    with pytest.raises(ParameterError, match="weights must be positive"):
        GuessCover("x", np.zeros((1, 1), np.uint64), np.zeros(1), np.zeros(1, np.int64),
                   explore_knowledge(t))


def test_select_cover_execute_flag_and_json() -> None:
    s = select_cover(KEYS4, execute=False)
    assert s.executed == {} and s.to_dict()["executed"] == {}
    d = select_cover(KEYS4).to_dict()["executed"]["lp-budget"]
    assert d["same_cover"] and d["expected_steps_worst"] == pytest.approx(5 / 3)
    p = plan_cover_guessing(KEYS4, "lp-budget").to_dict()
    assert p["guessing"]["cover"] == "lp-budget" and p["guessing"]["tau"] == pytest.approx(2.0)
