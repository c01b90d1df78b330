"""SparseModel and from_coo / from_outcomes: layout, invariants, error messages (design §1.2)."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jostle.errors import ModelValidationError
from jostle.model import SparseModel, from_coo, from_outcomes
from jostle.model.sparse import STAY_ACTION

NAMES: dict[str, Any] = {"state_names": ["a", "b", "G"], "action_names": ["go", "alt"]}


def small() -> SparseModel:
    # a: go -> {G: 1/2, b: 1/2} (one row); alt -> b or G (two rows, the adversary picks)
    # b: go -> G; G: no action (implicit stay)
    return from_coo(3, 2,
                    state=[0, 0, 0, 0, 1], action=[0, 0, 1, 1, 0], choice=[0, 0, 0, 1, 0],
                    next_state=[2, 1, 1, 2, 2], prob=[0.5, 0.5, 1.0, 1.0, 1.0], **NAMES)


def test_layout_of_a_small_model() -> None:
    m = small()
    assert (m.n_states, m.n_pairs, m.n_rows, m.nnz) == (3, 4, 5, 6)
    assert m.state_ptr.tolist() == [0, 2, 3, 4]
    assert m.pair_action.tolist() == [0, 1, 0, STAY_ACTION]
    assert m.pair_ptr.tolist() == [0, 1, 3, 4, 5]
    assert m.row_ptr.tolist() == [0, 2, 3, 4, 5, 6]
    assert m.succ.tolist() == [1, 2, 1, 2, 2, 2]  # increasing within a row; G's stay row last
    assert m.implicit_stay.tolist() == [False, False, True]
    assert m.pair_state.tolist() == [0, 0, 1, 2]
    assert m.row_pair.tolist() == [0, 1, 1, 2, 3]
    assert m.applicable(0).tolist() == [0, 1] and m.applicable(2).tolist() == []
    assert m.pair_index(0, 1) == 1
    with pytest.raises(KeyError):
        m.pair_index(1, 1)
    succ, prob = m.row_entries(0)
    assert succ.tolist() == [1, 2] and prob.tolist() == [0.5, 0.5]
    assert m.rows.shape == (5, 3)
    np.testing.assert_allclose(m.rows @ np.array([1.0, 2.0, 0.0]), [1.0, 2.0, 0.0, 0.0, 0.0])
    assert m.state_label(2) == "G" and m.action_label(STAY_ACTION) == "(stay)"
    assert repr(m) == "SparseModel(n_states=3, n_actions=2, n_pairs=4, n_rows=5, nnz=6)"


def test_arrays_are_read_only_and_models_compare() -> None:
    m = small()
    for k in ("state_ptr", "pair_action", "pair_ptr", "row_ptr", "succ", "prob"):
        arr = getattr(m, k)
        assert not arr.flags.writeable and arr.flags.c_contiguous, k
    with pytest.raises(ValueError):
        m.prob[0] = 0.3
    assert m.equals(small()) and not m.equals("model")
    other = from_coo(3, 2, [0], [0], [0], [2], [1.0], **NAMES)
    assert not m.equals(other)


def test_rows_are_renormalised_within_atol() -> None:
    m = from_coo(2, 1, [0, 0], [0, 0], [0, 0], [0, 1], [0.5, 0.5 + 5e-13])
    np.testing.assert_allclose(np.add.reduceat(m.prob, m.row_ptr[:-1]), 1.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("kw", "message"), [
    ({"prob": [0.5]}, "row (state='a', action='go', choice=0) sums to"),
    ({"prob": [-1.0]}, "row (state='a', action='go', choice=0) gives next state 'G' probability"),
    ({"prob": [float("nan")]}, "row (state='a', action='go', choice=0) gives next state 'G'"),
    ({"next_state": [5]}, "next state index 5 out of range 0..1"),
    ({"state": [-1]}, "state index -1 out of range 0..1"),
    ({"action": [3]}, "action index 3 out of range 0..0"),
])
def test_invalid_entries_name_the_row(kw: dict[str, list[float]], message: str) -> None:
    args: dict[str, Any] = {"state": [0], "action": [0], "choice": [0], "next_state": [1],
                            "prob": [1.0]}
    args.update(kw)
    with pytest.raises(ModelValidationError, match=re.escape(message)):
        from_coo(2, 1, args["state"], args["action"], args["choice"], args["next_state"],
                 args["prob"], state_names=["a", "G"], action_names=["go"])


def test_row_sum_message_shows_a_plain_number() -> None:
    with pytest.raises(ModelValidationError, match=re.escape(
            "row (state='a', action='go', choice=0) sums to 0.5; expected 1 within atol=1e-12")):
        from_coo(2, 1, [0], [0], [0], [1], [0.5], state_names=["a", "G"], action_names=["go"])


def test_duplicates_rejected_or_summed() -> None:
    with pytest.raises(ModelValidationError, match=re.escape(
            "duplicate entry: state 'a', action 'go', choice 0, next state 'G'")):
        from_coo(2, 1, [0, 0], [0, 0], [0, 0], [1, 1], [0.5, 0.5], state_names=["a", "G"],
                 action_names=["go"])
    m = from_coo(2, 1, [0, 0], [0, 0], [0, 0], [1, 1], [0.5, 0.5], sum_duplicates=True)
    assert m.succ.tolist() == [1, 1] and m.prob.tolist() == [1.0, 1.0]


def test_coo_length_mismatch() -> None:
    with pytest.raises(ModelValidationError, match=re.escape(
            "COO arrays differ in length: state 2, action 1")):
        from_coo(2, 1, [0, 0], [0], [0], [1], [1.0])


def test_direct_construction_validates_structure() -> None:
    m = small()
    fields = {k: getattr(m, k) for k in ("state_ptr", "pair_action", "pair_ptr", "row_ptr",
                                         "succ", "prob")}
    bad = dict(fields, succ=np.array([1, 2, 1, 2, 2, 2])[::-1].copy())
    with pytest.raises(ModelValidationError, match="repeated or out of order"):
        SparseModel(3, 2, **bad)
    bad = dict(fields, pair_action=np.array([1, 0, 0, -1]))
    with pytest.raises(ModelValidationError, match="repeated or out of order"):
        SparseModel(3, 2, **bad)
    bad = dict(fields, state_ptr=np.array([0, 2, 2, 4]))
    with pytest.raises(ModelValidationError, match=re.escape("state '1' has no pair")):
        SparseModel(3, 2, **bad)
    with pytest.raises(ModelValidationError, match=re.escape("n_states=0")):
        SparseModel(0, 0, np.zeros(1), np.zeros(0), np.zeros(1), np.zeros(1), np.zeros(0),
                    np.zeros(0))


def test_from_outcomes_kinds() -> None:
    m = from_outcomes(["a", "b", "G"], ["go"], {"go": {
        "a": [{"G": 1.0}, {"b": 1.0}],                   # outcome set: two point-mass rows
        "b": [{"G": 0.25, "b": 0.75}, {"a": 0.5, "G": 0.5}],  # partial adversary
    }})
    assert m.n_rows == 5 and np.diff(m.pair_ptr).tolist() == [2, 2, 1]
    cases: list[tuple[Any, str]] = [
        ({"stop": {"a": [{"G": 1.0}]}}, "unknown action 'stop'"),
        ({"go": {"z": [{"G": 1.0}]}}, "action 'go': unknown state 'z'"),
        ({"go": {"a": []}}, "action 'go', state 'a': empty outcome set"),
        ({"go": {"a": [{}]}}, "action 'go', state 'a', choice 0: empty distribution"),
        ({"go": {"a": [{"Z": 1.0}]}}, "action 'go', state 'a': unknown next state 'Z'")]
    for outcomes, message in cases:
        with pytest.raises(ModelValidationError, match=re.escape(message)):
            from_outcomes(["a", "b", "G"], ["go"], outcomes)


@st.composite
def coo(draw: st.DrawFn) -> tuple[Any, ...]:
    n = draw(st.integers(1, 6))
    n_act = draw(st.integers(1, 3))
    keys = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n_act - 1),
                                   st.integers(0, 2)), unique=True, max_size=12))
    cols: tuple[list[Any], ...] = ([], [], [], [], [])
    for s, a, c in keys:
        nxt = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True))
        w = np.array(draw(st.lists(st.floats(0.01, 1.0), min_size=len(nxt), max_size=len(nxt))))
        for t, p in zip(nxt, w / w.sum()):
            for col, v in zip(cols, (s, a, c, t, float(p))):
                col.append(v)
    return (n, n_act, *cols)


@settings(max_examples=80, deadline=None)
@given(coo())
def test_random_models_keep_the_invariants(args: tuple[Any, ...]) -> None:
    n, n_act, s, a, c, t, p = args
    m = from_coo(n, n_act, s, a, c, t, p)
    # rows stay stochastic, every group is non-empty, successors increase within a row
    np.testing.assert_allclose(np.add.reduceat(m.prob, m.row_ptr[:-1]), 1.0, rtol=0, atol=1e-12)
    assert ((m.prob > 0) & (m.prob <= 1 + 1e-12)).all()
    for ptr in (m.state_ptr, m.pair_ptr, m.row_ptr):
        assert (np.diff(ptr) >= 1).all()
    for r in range(m.n_rows):
        succ, _ = m.row_entries(r)
        assert (np.diff(succ) > 0).all()
    # exactly the states that received no entry get the implicit stay
    has = np.zeros(n, dtype=bool)
    has[list(s)] = True
    assert np.array_equal(m.implicit_stay, ~has)
    # every input entry is found where it was put (choices renumbered in order within a pair)
    assert m.nnz == len(s) + int((~has).sum())
    assert m.equals(from_coo(n, n_act, s[::-1], a[::-1], c[::-1], t[::-1], p[::-1]))


def test_rows_pooled_keeps_every_row_and_passes_validation() -> None:
    # pooling a state's pairs into one keeps every row (index, entries, bits) and satisfies
    # every invariant the constructor checks (it is built without re-validation)
    import jostle.tasks

    for task in (jostle.tasks.three_state(), jostle.tasks.random_walk(5, "0.4")):
        m = task.model
        p = m.rows_pooled()
        assert p.n_pairs == m.n_states and p.n_rows == m.n_rows
        assert p.row_ptr is m.row_ptr and p.succ is m.succ and p.prob is m.prob
        np.testing.assert_array_equal(p.pair_ptr, m.pair_ptr[m.state_ptr])
        np.testing.assert_array_equal(p.implicit_stay, m.implicit_stay)
        again = SparseModel(n_states=p.n_states, n_actions=p.n_actions, state_ptr=p.state_ptr,
                            pair_action=p.pair_action, pair_ptr=p.pair_ptr, row_ptr=p.row_ptr,
                            succ=p.succ, prob=p.prob)
        assert again.equals(p)
        np.testing.assert_array_equal(p.rows.toarray(), m.rows.toarray())
