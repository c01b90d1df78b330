"""The expected-progress theorem and the feedback loop (thesis §3.5-§3.7, §3.12.3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import jostle.tasks
from catalogue import task_dicts
from jostle.errors import ParameterError
from jostle.io.convert import task_from_dict
from jostle.planning.progress import nominal_labels, plan_feedback, progress_check
from jostle.strategy import uniform


def test_three_state_delta_half_bound_two() -> None:
    # thesis-notes.md §3.6: λ(G)=0, λ(s1)=λ(s2)=1, uniform: δ = 1/2, E[T] <= 2 (= the exact value)
    t = jostle.tasks.three_state()
    c = progress_check(t, uniform(t))
    assert c.min_velocity == 0.5 and c.bound == 2.0
    assert c.expected_worst == pytest.approx(2.0, abs=1e-9)


def test_biased_walk_bound_and_exact() -> None:
    # thesis-notes.md §3.4.2: n = 10, p = 0.6: δ = p - q = 0.2, bound 50, E_10 = 40.17
    t = jostle.tasks.random_walk(10, "0.6")
    c = progress_check(t, uniform(t))
    assert c.min_velocity == pytest.approx(0.2, abs=1e-12)
    assert c.bound == pytest.approx(50.0, rel=1e-12)
    assert c.expected_worst == pytest.approx(40.1734, abs=1e-4)
    np.testing.assert_array_equal(c.labels, np.arange(11, dtype=np.float64))


def test_unbiased_walk_no_progress() -> None:
    t = jostle.tasks.random_walk(5)
    c = progress_check(t, uniform(t))
    assert c.min_velocity == pytest.approx(0.0, abs=1e-12) and c.bound == np.inf
    assert c.no_progress  # the theorem says nothing; convergence still happens (E = 30)
    assert c.expected_worst == pytest.approx(30.0, rel=1e-9)


def test_bad_labels() -> None:
    t = jostle.tasks.three_state()
    with pytest.raises(ParameterError, match="expected 3 finite values >= 0"):
        progress_check(t, uniform(t), labels=np.array([1.0, -1.0, 0.0]))


@settings(max_examples=60, deadline=None)
@given(task_dicts(max_non_goal=3, max_actions=2))
def test_theorem_holds_whenever_it_applies(doc: dict) -> None:
    task = task_from_dict(doc)
    try:
        strat = plan_feedback(task)
    except ParameterError:
        return
    try:
        c = progress_check(task, strat)
    except Exception as e:  # a reading with no action at a reachable state
        assert "no action" in str(e) or "gives" in str(e)
        return
    if c.min_velocity > 0:
        assert c.expected_worst <= c.bound + 1e-7
    lab = nominal_labels(task)
    assert (lab[task.goal] == 0).all()
