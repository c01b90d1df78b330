"""Guessing covers by maximal guaranteed sets and the SELECT LP (thesis §4.2.1; details ours)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jostle.tasks
from jostle.errors import ParameterError
from jostle.io.convert import task_from_dict
from jostle.planning import plan_guessing
from jostle.planning.families import PRIMES, near_sensorless, prime_clocks
from jostle.planning.guaranteed import plan_guaranteed
from jostle.planning.select import select_cover, select_lp


def test_lp_closed_forms() -> None:
    # disjoint singletons: τ* = m, value 1/m (thesis-notes.md §4.2.1)
    q, v = select_lp(np.eye(4, dtype=bool))
    assert v == pytest.approx(0.25) and q == pytest.approx(np.full(4, 0.25))
    # the triangle {01, 12, 02}: fractional cover number 3/2 (uniform weights, value 2/3)
    q, v = select_lp(np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1]], bool))
    assert v == pytest.approx(2 / 3) and q == pytest.approx(np.full(3, 1 / 3))
    with pytest.raises(ParameterError, match="element 1 lies in no set"):
        select_lp(np.array([[1, 0]], bool))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.booleans(), min_size=4, max_size=4), min_size=1, max_size=6))
def test_lp_beats_uniform_and_is_a_distribution(rows: list[list[bool]]) -> None:
    A = np.array(rows, bool)
    A[:, ~A.any(axis=0)] = True  # make it a cover
    q, v = select_lp(A)
    assert q.sum() == pytest.approx(1.0) and (q >= 0).all()
    uni = float((A.T @ np.full(len(A), 1 / len(A))).min())
    assert v >= uni - 1e-9 and v <= 1 + 1e-9
    assert v == pytest.approx(float((A.T @ q).min()))


def test_figure_1_17_cover() -> None:
    s = select_cover(jostle.tasks.three_state())
    # thesis-notes.md §3.9: cover {s1}, {s2}, k = 1, value 1/2, bound 2
    assert s.maximal_lp.sets == (("s1",), ("s2",))
    assert (s.maximal_lp.coverage, s.maximal_lp.k, s.maximal_lp.bound) == (0.5, 1.0, 2.0)
    assert s.uniform_singletons.bound == plan_guessing(jostle.tasks.three_state()).planner_bound


@pytest.mark.parametrize("m", [2, 3, 4])
def test_prime_clocks_covers(m: int) -> None:
    s = select_cover(prime_clocks(m))
    ps = PRIMES[:m]
    # every subset of clocks has a plan (tick to alignment, lcm steps): 2^m - 1 sets, and the
    # only maximal one is K0 itself, with the exponential plan p_1...p_m
    assert s.n_guaranteed_sets == 2 ** m - 1
    assert s.maximal_lp.sets == (s.knowledge,) and s.maximal_lp.bound == np.prod(ps)
    # uniform singletons: M k = m p_m (the §3.9 figure of the guessing planner at K0)
    assert s.uniform_singletons.bound == m * ps[-1]
    assert s.best_budget.bound <= s.uniform_singletons.bound
    if m == 3:  # budget 6: {c0,c1} (lcm 6) and {c2} (5): τ* = 2, bound 12 < 15
        assert (s.budget, s.best_budget.bound) == (6.0, 12.0)
    if m == 4:  # budget 7: {c0,c1}, {c2}, {c3}: τ* = 3, bound 21 < 28
        assert (s.budget, s.best_budget.bound) == (7.0, 21.0)


def test_near_sensorless_whole_state_is_maximal() -> None:
    s = select_cover(near_sensorless(5))
    assert s.n_guaranteed_sets == 2 ** 5 - 1
    # K0 itself has a plan, so it is the only maximal set: bound = ℓ(K0) of the planner (8)
    assert s.maximal_lp.coverage == 1.0
    assert s.maximal_lp.bound == plan_guaranteed(near_sensorless(5)).bound == 8.0


def test_uncoverable_state_named() -> None:
    task = task_from_dict({
        "format": "jostle-task/1", "name": "trap", "states": ["a", "b", "G"], "goal": ["G"],
        "start": ["a", "b"], "actions": {"go": {"a": "G", "b": "b"}}})
    with pytest.raises(ParameterError, match=re.escape("state 'b' of the knowledge state")):
        select_cover(task)
    with pytest.raises(ParameterError, match="at most 16"):
        select_cover(near_sensorless(17))
