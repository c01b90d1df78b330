"""The thesis's discrete examples and the grid family (jostle.tasks)."""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

import jostle.tasks
from catalogue import get
from jostle.analysis._reference import count_policies, reference
from jostle.analysis.expected import expected_steps
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.strategy import uniform


def test_three_state_matches_the_catalogue_dictionary() -> None:
    # the generator and the literal fig. 1.17 dictionary of tests/catalogue.py build one model
    for probabilistic, name in ((False, "three-state"), (True, "three-state-probabilistic")):
        t = jostle.tasks.three_state(probabilistic=probabilistic)
        c = get(name).task()
        assert t.name == name
        assert t.model.equals(c.model) and t.prob_exact == c.prob_exact
        assert np.array_equal(t.goal, c.goal) and np.array_equal(t.start, c.start)
        assert "always-A1" in t.strategies


def test_random_walk_shape() -> None:
    t = jostle.tasks.random_walk(4, 0.6)  # a float is read through its decimal: p = 3/5 exactly
    assert t.state_names == ("0", "1", "2", "3", "4") and t.start.tolist() == [False] + [True] * 4
    assert t.name == "random-walk-n4-p3/5"
    m = t.model
    # reflecting end: 4 -> 3 w.p. 3/5, stays w.p. 2/5
    row = int(m.pair_ptr[m.state_ptr[4]])
    succ, prob = m.row_entries(row)
    assert succ.tolist() == [3, 4] and prob.tolist() == pytest.approx([0.6, 0.4], rel=1e-15)
    # p = 1: straight to the goal, E_i = i
    det = jostle.tasks.random_walk(3, 1)
    assert expected_steps(induce(det, uniform(det)), exact=True).exact == (0, 1, 2, 3)


@pytest.mark.parametrize(("kw", "message"), [
    ({"n": 0}, "n=0: expected an integer >= 1"),
    ({"n": 2.5}, "n=2.5: expected an integer >= 1"),
    ({"n": 3, "p": 0}, "p=0: expected a probability in (0, 1]"),
    ({"n": 3, "p": "3/2"}, "p='3/2': expected a probability in (0, 1]"),
])
def test_random_walk_parameter_errors(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(ParameterError, match=re.escape(message)):
        jostle.tasks.random_walk(**kw)


def test_keys_variants_shape() -> None:
    assert jostle.tasks.keys_in_the_dark(5, 2, variant="fixed-order").n_states == 5
    assert jostle.tasks.keys_in_the_dark(5, 2, variant="without-replacement").n_states == 5
    assert jostle.tasks.keys_in_the_dark(5, 2).state_names == ("locked", "open")
    arr = jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements")
    assert arr.n_states == 7 and arr.model.n_actions == 4  # C(4, 2) placements + open
    assert arr.start.sum() == 6
    with pytest.raises(ParameterError, match=re.escape("variant='random': expected one of")):
        jostle.tasks.keys_in_the_dark(5, 2, variant="random")
    with pytest.raises(ParameterError, match=re.escape(
            "(n, k)=(2, 3): expected integers with 1 <= k <= n")):
        jostle.tasks.keys_in_the_dark(2, 3)
    with pytest.raises(ParameterError, match=re.escape(
            "n=13: the arrangements variant is limited to n <= 12")):
        jostle.tasks.keys_in_the_dark(13, 2, variant="arrangements")


def test_keys_without_replacement_probabilities_are_exact() -> None:
    # after i failures, k/(n - i) of the untried keys open (thesis-notes §2.4)
    t = jostle.tasks.keys_in_the_dark(5, 2, variant="without-replacement")
    assert t.prob_exact is not None
    m = t.model
    for i in range(3):
        lo = int(m.row_ptr[m.pair_ptr[m.state_ptr[i]]])
        succ = m.succ[lo:lo + 2].tolist()
        p_open = t.prob_exact[lo + succ.index(t.state_index("open"))]
        assert p_open == Fraction(2, 5 - i)


def test_grid_structure() -> None:
    # issue 2's grid family G(N): goal (0, 0), start (N-1, N-1); 0.6 toward the goal along a
    # positive axis (the adversary picks the axis where both are), 0.1 in each direction
    t = jostle.tasks.grid(3)
    m = t.model
    assert t.n_states == 9 and t.goal.tolist() == [True] + [False] * 8
    assert t.start.tolist() == [False] * 8 + [True]
    n_rows = np.diff(m.pair_ptr)
    assert n_rows.tolist() == [1, 1, 1, 1, 2, 2, 1, 2, 2]  # (0,y) and (x,0) have one axis
    np.testing.assert_allclose(np.add.reduceat(m.prob, m.row_ptr[:-1]), 1.0, rtol=0, atol=1e-12)
    # cell (0, 1) = index 1: toward (0,0) 0.6 + down 0.1 = 0.7, wall (x-1) stays 0.1, (1,1) 0.1,
    # (0,2) 0.1
    succ, prob = m.row_entries(int(m.pair_ptr[m.state_ptr[1]]))
    assert dict(zip(succ.tolist(), prob.round(12).tolist())) == {0: 0.7, 1: 0.1, 4: 0.1, 2: 0.1}
    assert t.state_names[4] == "1,1"


def test_grid_small_against_reference() -> None:
    # G(3) has 4 cells with both coordinates positive: 2^4 = 16 adversaries
    t = jostle.tasks.grid(3)
    ind = induce(t, uniform(t))
    assert count_policies(ind) == 16
    ref = reference(ind)
    es = expected_steps(ind)
    np.testing.assert_allclose(es.values, ref.worst_values, rtol=1e-9)
    best = expected_steps(ind, adversary="best")
    np.testing.assert_allclose(best.values, ref.best_values, rtol=1e-9)
    assert es.start >= best.start


@pytest.mark.parametrize(("kw", "message"), [
    ({"N": 1}, "N=1: expected an integer >= 2"),
    ({"N": 3, "p_toward": 0.5}, "p_toward=0.5, p_each=0.1: expected p_toward + 4*p_each = 1"),
])
def test_grid_parameter_errors(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(ParameterError, match=re.escape(message)):
        jostle.tasks.grid(**kw)


def test_noisy_three_state_matches_its_example_file() -> None:
    from pathlib import Path

    from jostle.io.files import load_task

    t = jostle.tasks.noisy_three_state()
    f = load_task(Path(__file__).resolve().parents[1] / "examples/tasks/three-state-noisy-sensor.toml")
    assert t.name == f.name == "three-state-noisy-sensor"
    assert t.model.equals(f.model) and t.prob_exact == f.prob_exact
    assert np.array_equal(t.goal, f.goal) and np.array_equal(t.start, f.start)
    # goal recognition alone (uniform random action) takes 2 expected steps from either state:
    # the sensor is what the Bayes-optimal plan of tests/planning/test_belief.py exploits
    w = expected_steps(induce(t, uniform(t))).values
    np.testing.assert_allclose(w[:2], 2.0, rtol=1e-12)
