"""Stationary strategies: uniform, tables from dictionaries, validation (thesis §1.3, §2.5)."""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp

from catalogue import get
from jostle.errors import JostleError, ModelValidationError, ParameterError
from jostle.strategy import StationaryStrategy, strategy_from_table, uniform


def test_uniform_over_applicable_actions() -> None:
    t = get("partial-adversary").task()  # s1: A only; s2: A and B; G: nothing
    u = uniform(t)
    assert u.name == "uniform" and u.information == "state"
    assert u.table.toarray().tolist() == [[1.0, 0.0], [0.5, 0.5], [0.0, 0.0]]
    assert u.table_exact == {(0, 0): Fraction(1), (1, 0): Fraction(1, 2), (1, 1): Fraction(1, 2)}
    assert u.n_info == 3 and repr(u) == "StationaryStrategy('uniform', information='state')"


def test_table_forms() -> None:
    t = get("three-state").task()
    s = strategy_from_table(t, "mix", "state", {
        "s1": "A1",                                   # always one action
        "s2": {"A1": "1/3", "A2": "2/3"},              # weights as fraction strings
    })
    assert s.table_exact is not None
    assert s.table_exact[(0, 0)] == 1 and s.table_exact[(1, 0)] == Fraction(1, 3)
    # numbers are read through their shortest decimal, and a sum within 1e-9 of 1 is rescaled
    f = strategy_from_table(t, "f", "state", {"s2": {"A1": 0.25, "A2": 0.7500000001}})
    assert f.table_exact is not None
    assert f.table_exact[(1, 0)] == Fraction("0.25") / Fraction("1.0000000001")
    np.testing.assert_allclose(s.table.toarray(), np.array([[1, 0], [1 / 3, 2 / 3], [0, 0]]),
                               rtol=1e-15)
    r = strategy_from_table(t, "blind", "reading", {"not-goal": ["A1", "A2"]})
    assert r.information == "reading" and r.table.shape == (2, 2)
    assert r.table_exact == {(0, 0): Fraction(1, 2), (0, 1): Fraction(1, 2)}


@pytest.mark.parametrize(("table", "message"), [
    ({"zz": "A1"}, "<strategy>: strategy 's', state 'zz': unknown state; expected one of"),
    ({"s1": "A9"}, "<strategy>: strategy 's', state 's1': unknown action 'A9'"),
    ({"s1": {"A1": "-1/2", "A2": "3/2"}},
     "<strategy>: strategy 's', state 's1', action 'A1': negative weight -1/2"),
    ({"s1": {"A1": "1/3", "A2": "1/3"}},
     "<strategy>: strategy 's', state 's1': weights sum to 0.6666666666666666; expected 1"),
    ({"s1": {"A1": "1/x"}},
     "<strategy>: strategy 's', state 's1', action 'A1': malformed fraction '1/x'"),
    ({"s1": {"A1": "1/0"}},
     "<strategy>: strategy 's', state 's1', action 'A1': malformed fraction '1/0'"),
    ({"s1": []}, "<strategy>: strategy 's', state 's1': empty action list"),
    ({"s1": ["A1", "A1"]}, "<strategy>: strategy 's', state 's1': action 'A1' listed twice"),
    ({"s1": [3]}, "<strategy>: strategy 's', state 's1': action 3 is not a name"),
    ({"s1": 5}, "<strategy>: strategy 's', state 's1': 5 is not an action, a list of actions"),
    ({"s1": {"A1": True}}, "<strategy>: strategy 's', state 's1', action 'A1': weight True is not"),
    ({"s1": {"A1": float("nan")}}, "action 'A1': weight nan is not finite"),
    ({"s1": {"A1": None}}, "action 'A1': weight None is not a number or fraction string"),
])
def test_table_errors_name_source_entry_and_value(table: dict[str, Any], message: str) -> None:
    t = get("three-state").task()
    with pytest.raises(ModelValidationError, match=re.escape(message)):
        strategy_from_table(t, "s", "state", table)


def test_huge_weight_is_a_validation_error() -> None:
    t = get("three-state").task()
    with pytest.raises(ModelValidationError, match="weights sum to"):
        strategy_from_table(t, "s", "state", {"s1": {"A1": "1e400"}})


def test_information_kind_is_checked() -> None:
    t = get("three-state").task()
    with pytest.raises(ParameterError, match=re.escape(
            "information='knowledge': expected one of 'state', 'reading'")):
        strategy_from_table(t, "s", "knowledge", {})


def test_stationary_strategy_validates_its_table() -> None:
    with pytest.raises(ModelValidationError, match=re.escape(
            "strategy 's': the distribution for state 0 sums to")):
        StationaryStrategy("s", "state", sp.csr_array(np.array([[0.5, 0.6]])))
    with pytest.raises(ModelValidationError, match="negative or non-finite weight"):
        StationaryStrategy("s", "state", sp.csr_array(np.array([[-0.5, 1.5]])))
    with pytest.raises(JostleError):
        StationaryStrategy("s", "mode", sp.csr_array(np.array([[1.0]])))
    ok = StationaryStrategy("s", "state", sp.csr_array(np.array([[0.25, 0.75], [0.0, 0.0]])))
    assert ok.n_info == 2  # an empty row (no action) is allowed where nothing is needed


def test_weighted_random_action_on_figure_1_17() -> None:
    # A1 with probability 3/4, A2 with 1/4 at both states.  Worst adversary: from s2 only A2
    # succeeds and a failed A1 can leave the robot at s2, so E(s2) = 1/(1/4) = 4; from s1,
    # E(s1) = 1 + (1/4) E(s2) = 2.  Best adversary: failures go to s1, E(s1) = 1/(3/4) = 4/3 and
    # E(s2) = 1 + (3/4)(4/3) = 2 (derivations ours).
    from fractions import Fraction

    import jostle.tasks
    from jostle.analysis import expected_steps
    from jostle.induced import induce
    from jostle.strategy import uniform, weighted

    t = jostle.tasks.three_state()
    s = weighted(t, {"A1": 3, "A2": "1"})
    assert s.table_exact is not None and s.table_exact[(0, 0)] == Fraction(3, 4)
    w = expected_steps(induce(t, s), exact=True)
    b = expected_steps(induce(t, s), adversary="best", exact=True)
    assert w.exact is not None and b.exact is not None
    assert list(w.exact[:2]) == [Fraction(2), Fraction(4)]
    assert list(b.exact[:2]) == [Fraction(4, 3), Fraction(2)]
    # equal weights are uniform
    assert (weighted(t, {"A1": "1/3", "A2": "1/3"}).table != uniform(t).table).nnz == 0


@pytest.mark.parametrize(("weights", "message"), [
    ({"A9": 1}, "unknown action 'A9'"), ({"A1": -1}, "non-negative"),
    ({"A1": 0, "A2": 0}, "positive weight"), ({"A1": "x"}, "A1"),
])
def test_weighted_rejects_bad_weights(weights: dict[str, object], message: str) -> None:
    import jostle.tasks
    from jostle.errors import ParameterError
    from jostle.strategy import weighted

    with pytest.raises(ParameterError, match=message):
        weighted(jostle.tasks.three_state(), weights)
