"""Knowledge states as bitsets and beliefs (thesis §3.2.5, §3.2.6)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jostle.tasks
from catalogue import ENTRIES, task_dicts
from jostle.errors import ParameterError
from jostle.io.convert import task_from_dict
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning.families import near_sensorless
from jostle.strategy.knowledge import KeyInterner, KnowledgeSpace, keys_of


def _succ_sets(task: Task) -> dict[tuple[int, int], set[int]]:
    """F(x, a) by a plain loop over rows (the reference for the bitset tables)."""
    m = task.model
    out: dict[tuple[int, int], set[int]] = {}
    for p in range(m.n_pairs):
        a = int(m.pair_action[p])
        s = int(m.pair_state[p])
        if a == STAY_ACTION or task.goal[s]:
            continue
        for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
            out.setdefault((s, a), set()).update(int(x) for x in m.row_entries(r)[0])
    return out


def test_three_state_projection_and_sensing() -> None:
    ks = KnowledgeSpace(jostle.tasks.three_state())
    K = ks.from_names(["s1", "s2"])
    # thesis-ch1.txt L1311-1320: A1 takes s1 to G and s2 to {s1, s2}
    assert ks.names(ks.forward(K, 0)) == [("s1", "s2", "G")]
    assert ks.names(ks.forward(ks.from_names(["s1"]), 0)) == [("G",)]
    not_goal = ks.task.sensor.readings.index("not-goal")  # type: ignore[union-attr]
    goal = 1 - not_goal
    assert ks.names(ks.sense(ks.forward(K, 0), not_goal)) == [("s1", "s2")]
    assert ks.in_goal(ks.sense(ks.forward(ks.from_names(["s1"]), 0), goal)).tolist() == [True]
    # a wrong guess: {s1} under A1 with the reading "not-goal" is inconsistent
    assert ks.is_empty(ks.sense(ks.forward(ks.from_names(["s1"]), 0), not_goal)).tolist() == [True]
    assert ks.possible_readings(K)[0, not_goal] and not ks.possible_readings(K)[0, goal]
    assert ks.count(K).tolist() == [2]


@settings(max_examples=60, deadline=None)
@given(task_dicts(max_non_goal=4, max_actions=2), st.data())
def test_forward_matches_set_union(doc: dict, data: st.DataObject) -> None:
    task = task_from_dict(doc)
    ks = KnowledgeSpace(task)
    n = task.n_states
    masks = np.array(data.draw(st.lists(st.lists(st.booleans(), min_size=n, max_size=n),
                                        min_size=1, max_size=5)), dtype=bool)
    K = ks.pack(masks)
    assert np.array_equal(ks.unpack(K), masks)
    F = _succ_sets(task)
    for a in range(task.model.n_actions):
        got = ks.unpack(ks.forward(K, a))
        app = ks.applicable(K, a)
        for b, row in enumerate(masks):
            want: set[int] = set()
            ok = True
            for x in np.flatnonzero(row):
                if task.goal[x]:
                    want.add(int(x))
                elif (int(x), a) in F:
                    want |= F[(int(x), a)]
                else:
                    ok = False
            assert app[b] == ok
            if ok:
                assert set(np.flatnonzero(got[b]).tolist()) == want


def test_multiword_bitsets() -> None:
    # 130 + 1 states: three 64-bit words
    task = near_sensorless(30)
    ks = KnowledgeSpace(task)
    assert ks.n_words == 1
    big = jostle.tasks.random_walk(130)
    kb = KnowledgeSpace(big)
    assert kb.n_words == 3
    K = kb.from_names(["0", "64", "129", "130"])
    f = kb.names(kb.forward(K, 0))[0]
    # the walk steps i -> i-1, i+1; 0 is the goal (absorbing); 130 reflects
    assert f == ("0", "63", "65", "128", "129", "130")
    keys = keys_of(np.concatenate([K, K, kb.forward(K, 0)]))
    assert len(np.unique(keys)) == 2


def test_beliefs_probabilistic_three_state() -> None:
    ks = KnowledgeSpace(jostle.tasks.three_state(probabilistic=True))
    b = np.array([[0.5, 0.5, 0.0]])
    b1 = ks.belief_forward(b, 0)  # A1: s1 -> G; s2 -> s1, s2 with 1/2 each
    np.testing.assert_allclose(b1, [[0.25, 0.25, 0.5]], rtol=0, atol=1e-15)
    readings = ks.task.sensor.readings  # type: ignore[union-attr]
    post, p = ks.belief_update(b1, readings.index("not-goal"))
    # thesis-notes.md §3.2.4: after a failed A1 the posterior is b' = 1/2
    np.testing.assert_allclose(post, [[0.5, 0.5, 0.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(p, [0.5], rtol=0, atol=1e-15)
    post, p = ks.belief_update(np.array([[0.0, 0.0, 1.0]]), readings.index("not-goal"))
    assert np.isnan(post).all() and p[0] == 0.0


def test_belief_needs_one_distribution() -> None:
    ks = KnowledgeSpace(jostle.tasks.three_state())
    with pytest.raises(ParameterError, match=re.escape("has adversary choices at state 's2'")):
        ks.belief_forward(np.array([[0.5, 0.5, 0.0]]), 0)


def test_bad_shapes_raise() -> None:
    ks = KnowledgeSpace(jostle.tasks.three_state())
    with pytest.raises(ParameterError, match=re.escape("expected (batch, 3)")):
        ks.pack(np.zeros((2, 4), dtype=bool))
    with pytest.raises(ParameterError, match=re.escape("expected an id in 0..1")):
        ks.forward(ks.from_names(["s1"]), 5)
    with pytest.raises(ParameterError, match=re.escape("expected (batch, 1)")):
        ks.forward(np.zeros((1, 2), dtype=np.uint64), 0)


def test_reading_bits_are_sensor_support() -> None:
    # Ξ⁻¹(σ) is the union over the sensor rows (adversary choices) of every catalogue task
    for e in ENTRIES:
        t = e.task()
        ks = KnowledgeSpace(t)
        sup = t.sensor.support.toarray() > 0  # type: ignore[union-attr]
        assert np.array_equal(ks.unpack(ks.reading_bits), sup.T)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.integers(0, 40), max_size=30), min_size=1, max_size=6))
def test_interner_matches_dict(batches: list[list[int]]) -> None:
    it = KeyInterner()
    ref: dict[int, int] = {}
    for b in batches:
        ids = it.intern(np.array(b, dtype=np.uint64))
        for k, i in zip(b, ids.tolist()):
            ref.setdefault(k, len(ref))
            assert ref[k] == i
    assert len(it) == len(ref)
    q = np.arange(45, dtype=np.uint64)
    assert it.lookup(q).tolist() == [ref.get(k, -1) for k in range(45)]
