"""induce(task, strategy): the levels of the induced model and its error messages (design §1.5)."""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

import jostle.tasks
from catalogue import get, induced
from jostle.errors import ModelValidationError
from jostle.induced import induce
from jostle.strategy import StationaryStrategy, strategy_from_table, uniform


def test_three_state_uniform_levels() -> None:
    task = jostle.tasks.three_state()
    ind = induce(task, uniform(task))
    # one sensor choice per state (state-indexed strategy);
    # pairs: s1:A1, s1:A2, s2:A1, s2:A2, G:stay
    assert ind.sc_ptr.tolist() == [0, 1, 2, 3]
    assert ind.W.shape == (3, 5)
    assert ind.W.toarray().tolist() == [[0.5, 0.5, 0, 0, 0], [0, 0, 0.5, 0.5, 0], [0, 0, 0, 0, 1]]
    assert ind.model is task.model and ind.strategy_name == "uniform"
    assert ind.state_names == ("s1", "s2", "G") and ind.n_states == 3
    assert ind.sc_state.tolist() == [0, 1, 2]
    assert ind.WT.shape == (5, 3) and ind.rowsT.shape == (3, ind.model.n_rows)
    assert ind.exact_weights() == {(0, 0): Fraction(1, 2), (0, 1): Fraction(1, 2),
                                   (1, 2): Fraction(1, 2), (1, 3): Fraction(1, 2),
                                   (2, 4): Fraction(1)}
    assert repr(ind) == ("InducedModel(task='three-state', strategy='uniform', n_states=3, "
                         "n_rows=7)")


def test_reading_strategy_on_a_sets_sensor_gives_the_adversary_the_reading() -> None:
    # b can read x or y (the adversary picks): two sensor choices, executing P or Q
    ind = induced("sets-sensor", "by-reading")
    assert np.diff(ind.sc_ptr).tolist() == [1, 2, 1, 1]
    m = ind.model
    b = 1
    rows = [ind.W[[j]].toarray().ravel() for j in range(int(ind.sc_ptr[b]), int(ind.sc_ptr[b + 1]))]
    acts = [[int(m.pair_action[p]) for p in np.flatnonzero(r)] for r in rows]
    assert acts == [[0], [1]]  # reading x -> P, reading y -> Q


def test_probabilistic_sensor_mixes_the_strategy() -> None:
    # state a reads ra w.p. 3/4 (-> R) and rb w.p. 1/4 (-> L): W executes R w.p. 3/4
    ind = induced("probabilistic-sensor", "trust")
    a = 0
    w = ind.W[[int(ind.sc_ptr[a])]].toarray().ravel()
    m = ind.model
    by_action = {ind.task.action_names[int(m.pair_action[p])]: w[p] for p in np.flatnonzero(w)}
    assert by_action == pytest.approx({"L": 0.25, "R": 0.75}, rel=1e-15)
    ex = ind.exact_weights()
    assert sorted(v for (j, _), v in ex.items() if j == int(ind.sc_ptr[a])) == [
        Fraction(1, 4), Fraction(3, 4)]


def test_free_states_execute_their_stay_pair() -> None:
    # goal states and dead ends get one sensor choice with weight 1 on their first pair, whatever
    # the strategy says there (a goal is absorbing)
    ind = induced("goal-with-actions", "uniform")
    g = ind.task.state_index("G")
    w = ind.W[[int(ind.sc_ptr[g])]].toarray().ravel()
    assert w.tolist() == [0.0, 1.0]  # pairs: (a, go), (G, go)
    dead = induced("dead-end", "uniform")
    d = dead.task.state_index("d")
    assert dead.model.implicit_stay[d]
    assert dead.W[[int(dead.sc_ptr[d])]].toarray().ravel()[int(dead.model.state_ptr[d])] == 1.0


@pytest.mark.parametrize(("info", "table", "message"), [
    ("state", {"s1": "B", "s2": "A"},
     "strategy 'bad' puts mass 1 on action 'B', which does not apply in state 's1'"),
    ("reading", {"not-goal": "B"},
     "strategy 'bad' puts mass on action 'B' for reading 'not-goal', but that action does not "
     "apply in state 's1', which can give that reading"),
    ("state", {"s1": "A"},
     "strategy 'bad' gives no action in state 's2'; expected a distribution over the actions "
     "that apply there"),
])
def test_induce_errors_name_strategy_action_and_state(info: str, table: dict[str, Any],
                                                      message: str) -> None:
    t = get("partial-adversary").task()  # B applies only in s2
    with pytest.raises(ModelValidationError, match=re.escape(message)):
        induce(t, strategy_from_table(t, "bad", info, table))


def test_induce_missing_reading() -> None:
    t = get("probabilistic-sensor").task()
    with pytest.raises(ModelValidationError, match=re.escape(
            "strategy 'bad' gives total weight 0.75 in state 'a' for a reading this state can "
            "give")):
        induce(t, strategy_from_table(t, "bad", "reading", {"ra": "R"}))


def test_induce_size_mismatch() -> None:
    t = get("three-state").task()
    s = StationaryStrategy("short", "state", uniform(t).table[[0, 1]])
    with pytest.raises(ModelValidationError, match=re.escape(
            "strategy 'short' has 2 state rows; task has 3 states")):
        induce(t, s)
    r = StationaryStrategy("short", "reading", uniform(t).table)
    with pytest.raises(ModelValidationError, match=re.escape(
            "strategy 'short' has 3 reading rows; the sensor has 2 readings")):
        induce(t, r)
