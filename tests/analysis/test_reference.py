"""The catalogue contract: every catalogue task through validation, round trips, induced-model
invariants, and the fast engine against the brute-force reference (design §2.11).

Plus self-tests of :mod:`jostle.analysis._reference` on hand-derived values.
"""

from __future__ import annotations

import json
import re
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from catalogue import ENTRIES, cases, get, induced, task_dicts
from jostle.analysis._reference import (
    MAX_POLICIES,
    ReferenceResult,
    _dense,
    count_policies,
    evaluate_adversary,
    reference,
)
from jostle.analysis.expected import expected_steps, reach_probability, worst_adversary
from jostle.analysis.qualitative import qualitative
from jostle.errors import ParameterError
from jostle.induced import InducedModel, induce
from jostle.io.convert import task_from_dict, task_to_dict
from jostle.io.files import load_strategy, load_task, save_task
from jostle.model.task import Task

QUAL = ("sure", "almost_sure", "positive", "possible", "almost_sure_some")
CASES = cases()
IDS = [f"{e}:{s}" for e, s in CASES]


def assert_values(fast: np.ndarray, ref: np.ndarray, what: str, *, rtol: float = 1e-9) -> None:
    """Equal to ``rtol`` relative (absolute near 0), and ``inf`` exactly where ``inf``."""
    fast = np.asarray(fast, dtype=np.float64)
    assert fast.shape == ref.shape, what
    assert np.array_equal(np.isinf(fast), np.isinf(ref)), f"{what}: inf at {fast} vs {ref}"
    fin = np.isfinite(ref)
    np.testing.assert_allclose(fast[fin], ref[fin], rtol=rtol, atol=rtol, err_msg=what)


# -- validation and round trips ------------------------------------------------------------------
def assert_same_task(a: Task, b: Task) -> None:
    """Models equal (SparseModel.equals), same labels, goal, start, sensor and exact data."""
    assert a.model.equals(b.model)
    assert a.state_names == b.state_names and a.action_names == b.action_names
    assert np.array_equal(a.goal, b.goal) and np.array_equal(a.start, b.start)
    assert a.prob_exact == b.prob_exact
    sa, sb = a.sensor, b.sensor
    assert sa is not None and sb is not None
    assert sa.kind == sb.kind and sa.readings == sb.readings
    for k in ("state_ptr", "row_ptr", "reading", "prob"):
        assert np.array_equal(getattr(sa, k), getattr(sb, k)), k
    assert sorted(a.strategies) == sorted(b.strategies)


@pytest.mark.parametrize("name", [e.name for e in ENTRIES])
def test_catalogue_validates(name: str) -> None:
    task = get(name).task()
    m = task.model
    assert isinstance(task, Task) and task.name == get(name).doc["name"]
    sums = np.add.reduceat(m.prob, m.row_ptr[:-1])
    np.testing.assert_allclose(sums, 1.0, rtol=0, atol=1e-12)
    assert ((m.prob > 0) & (m.prob <= 1)).all()
    assert task.prob_exact is not None
    # exact rows sum to exactly 1
    for r in range(m.n_rows):
        lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
        assert sum(task.prob_exact[lo:hi], Fraction(0)) == 1
        np.testing.assert_allclose([float(x) for x in task.prob_exact[lo:hi]], m.prob[lo:hi],
                                   rtol=1e-15)


@pytest.mark.parametrize("name", [e.name for e in ENTRIES])
def test_catalogue_dict_round_trip(name: str) -> None:
    task = get(name).task()
    d = task_to_dict(task)
    back = task_from_dict(d, source="round-trip")
    assert_same_task(task, back)
    assert task_to_dict(back) == d  # the dictionary is a fixed point after one trip


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("name", [e.name for e in ENTRIES])
def test_catalogue_file_round_trip(name: str, suffix: str, tmp_path: Any) -> None:
    task = get(name).task()
    path = tmp_path / f"{name.replace('/', '_')}{suffix}"
    save_task(task, path)
    back = load_task(path)
    assert_same_task(task, back)
    if suffix == ".json":
        json.loads(path.read_text())  # plain JSON, no NaN/Infinity extensions


# -- induced-model invariants ----------------------------------------------------------------------
@pytest.mark.parametrize(("entry", "strategy"), CASES, ids=IDS)
def test_catalogue_induced_invariants(entry: str, strategy: str) -> None:
    ind = induced(entry, strategy)
    m = ind.model
    n = ind.n_states
    assert ind.sc_ptr.shape == (n + 1,) and ind.sc_ptr[0] == 0
    assert (np.diff(ind.sc_ptr) >= 1).all(), "every state has a sensor choice"
    W = ind.W
    assert W.shape == (int(ind.sc_ptr[-1]), m.n_pairs)
    assert (W.data > 0).all() and (W.data <= 1 + 1e-15).all()
    np.testing.assert_allclose(np.asarray(W.sum(axis=1)).ravel(), 1.0, rtol=0, atol=1e-12)
    # a sensor choice only executes pairs of its own state
    for j in range(W.shape[0]):
        pairs = W.indices[W.indptr[j]:W.indptr[j + 1]]
        assert (m.pair_state[pairs] == ind.sc_state[j]).all()
    # W agrees with the weights rebuilt independently, in exact arithmetic, from the task, its
    # sensor and the strategy
    dense = _dense(ind, exact=True)
    for s in range(n):
        if ind.goal[s]:
            continue
        got = [dict(zip(W.indices[W.indptr[j]:W.indptr[j + 1]].tolist(),
                        W.data[W.indptr[j]:W.indptr[j + 1]].tolist()))
               for j in range(int(ind.sc_ptr[s]), int(ind.sc_ptr[s + 1]))]
        want = [{p: float(w) for p, w in c} for c in dense.choices[s]]
        assert len(got) == len(want), f"state {s}: sensor choices"
        for g, w_ in zip(got, want):
            assert g.keys() == w_.keys()
            np.testing.assert_allclose([g[k] for k in w_], list(w_.values()), rtol=1e-14)
    # exact weights of the induced model agree with the independent reconstruction
    ew = ind.exact_weights()
    for s in range(n):
        if ind.goal[s]:
            continue
        for c, choice in enumerate(dense.choices[s]):
            j = int(ind.sc_ptr[s]) + c
            assert {p: w for (jj, p), w in ew.items() if jj == j} == dict(choice)


# -- fast engine == reference ----------------------------------------------------------------------
@pytest.mark.parametrize(("entry", "strategy"), CASES, ids=IDS)
def test_catalogue_fast_equals_reference(entry: str, strategy: str) -> None:
    ind = induced(entry, strategy)
    ref_x = reference(ind, exact=True)
    ref_f = reference(ind, exact=False)
    q = qualitative(ind)
    for k in QUAL:
        assert np.array_equal(getattr(q, k), getattr(ref_x, k)), k
        assert np.array_equal(getattr(ref_f, k), getattr(ref_x, k)), k
    for adv, ref_vals, ref_exact in (("worst", ref_f.worst_values, ref_x.worst),
                                     ("best", ref_f.best_values, ref_x.best)):
        es = expected_steps(ind, adversary=adv, qual=q)
        assert_values(es.values, ref_vals, f"{adv} expected steps")
        assert_values(es.values, np.array([np.inf if v is None else float(v) for v in ref_exact]),
                      f"{adv} expected steps vs exact reference")
        fin = np.isfinite(es.values)
        assert (es.lower[fin] <= es.values[fin]).all() and (es.values[fin] <= es.upper[fin]).all()
        assert np.array_equal(np.isinf(es.lower), np.isinf(es.values))
        assert np.array_equal(np.isinf(es.upper), np.isinf(es.values))
        ex = expected_steps(ind, adversary=adv, exact=True, qual=q)
        assert ex.exact == ref_exact, f"{adv}: exact {ex.exact} != reference {ref_exact}"
        # the start knowledge state: the adversary picks the worst start
        start_vals = [ref_exact[i] for i in np.flatnonzero(ind.start)]
        want = None if None in start_vals else max(v for v in start_vals if v is not None)
        assert ex.start_exact == want
        assert es.start == (np.inf if want is None else pytest.approx(float(want), rel=1e-9))
    assert ref_x.start_worst == expected_steps(ind, exact=True, qual=q).start_exact
    rp = reach_probability(ind, qual=q)
    assert_values(rp.values, ref_f.p_min_values, "Pmin")
    assert ((rp.lower <= rp.values) & (rp.values <= rp.upper)).all()
    assert ((rp.values >= 0) & (rp.values <= 1)).all()
    rpx = reach_probability(ind, exact=True, qual=q)
    assert rpx.exact == ref_x.p_min


# hypothesis: random small tasks with mixed outcome kinds; the reference enumerates at most 600
# adversaries so each example stays well under a second.
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts())
def test_random_tasks_fast_equals_reference(doc: dict[str, Any]) -> None:
    task = task_from_dict(doc, source="hypothesis")
    for name in ["uniform", *sorted(task.strategies)]:
        ind = induce(task, load_strategy(task, name))
        assume(count_policies(ind) <= 600)
        ref = reference(ind, exact=True)
        q = qualitative(ind)
        for k in QUAL:
            assert np.array_equal(getattr(q, k), getattr(ref, k)), (name, k)
        w = expected_steps(ind, adversary="worst", exact=True, qual=q)
        b = expected_steps(ind, adversary="best", exact=True, qual=q)
        p = reach_probability(ind, exact=True, qual=q)
        assert w.exact == ref.worst, name
        assert b.exact == ref.best, name
        assert p.exact == ref.p_min, name
        wf = expected_steps(ind, adversary="worst", qual=q)
        assert_values(wf.values, ref.worst_values, f"{name}: worst")
        adv = worst_adversary(ind, qual=q)
        va = evaluate_adversary(ind, adv.sc_choice, adv.row_choice, exact=True)
        assert va.reach == ref.p_min, name
        fin = np.flatnonzero(q.almost_sure)
        assert [va.steps[s] for s in fin] == [ref.worst[s] for s in fin], name
        vb = evaluate_adversary(ind, b.policy.sc_choice, b.policy.row_choice, exact=True)
        some = np.flatnonzero(q.almost_sure_some)
        assert [vb.steps[s] for s in some] == [ref.best[s] for s in some], name


# -- the reference on its own ----------------------------------------------------------------------
def test_reference_three_state_by_hand() -> None:
    # Thesis fig. 1.17 (thesis-ch1.txt L1355-1362): uniform takes exactly 2 steps whatever the
    # adversary does, so worst = best = 2; each state's pair with a set outcome gives 2 rows, so
    # the adversary has 2 * 2 = 4 memoryless deterministic choices.
    ind = induced("three-state", "uniform")
    r = reference(ind, exact=True)
    assert r.n_policies == count_policies(ind) == 4
    assert r.worst == (Fraction(2), Fraction(2), Fraction(0))
    assert r.best == r.worst
    assert r.p_min == (Fraction(1),) * 3
    assert list(r.sure) == [False, False, True] and r.almost_sure.all()
    assert r.start_worst == 2


def test_reference_trap_cycle_by_hand() -> None:
    # a -go-> {b, G} (adversary), b -go-> a, c -go-> c.  The adversary can always pick b: Pmin = 0
    # at a and b; picking G gives 1 step from a, 2 from b (Pmax = 1); c never reaches G.
    r = reference(induced("trap-cycle", "uniform"), exact=True)
    assert r.p_min == (0, 0, 0, 1)
    assert r.p_max == (1, 1, 0, 1)
    assert r.worst == (None, None, None, 0)
    assert r.best == (1, 2, None, 0)
    assert list(r.possible) == [True, True, False, True]
    assert list(r.positive) == [False, False, False, True]
    assert list(r.almost_sure_some) == [True, True, False, True]
    assert np.isinf(r.worst_values[:3]).all() and r.best_values[1] == 2.0


def test_reference_dead_end_by_hand() -> None:
    # a -go-> {G: 1/2, d: 1/2}; d has no action: Pmin(a) = Pmax(a) = 1/2, steps infinite.
    r = reference(induced("dead-end", "uniform"), exact=True)
    names = r.state_names
    a, d, b = names.index("a"), names.index("d"), names.index("b")
    assert r.p_min[a] == r.p_max[a] == Fraction(1, 2)
    assert r.p_max[d] == 0 and r.worst[d] is None and r.best[d] is None
    assert r.worst[b] == r.best[b] == 1 and r.sure[b]


def test_reference_policy_limit() -> None:
    ind = induced("adversarial", "uniform")
    n = count_policies(ind)
    assert n == 64  # 6 executed pairs, each with a 2-element outcome set
    with pytest.raises(ParameterError, match=re.escape(
            f"model has {n} memoryless deterministic adversaries; the reference enumerates at "
            "most max_policies=10")):
        reference(ind, max_policies=10)
    with pytest.raises(ParameterError, match=re.escape("max_policies=0: expected a positive")):
        reference(ind, max_policies=0)
    assert MAX_POLICIES == 20_000


def test_reference_leaves_unexecuted_pairs_out() -> None:
    # always-A1 never executes A2, whose set outcome at s1 would otherwise double the count
    assert count_policies(induced("three-state", "always-A1")) == 2


def test_reference_to_dict_is_json() -> None:
    r = reference(induced("trap-cycle", "uniform"), exact=True)
    d = r.to_dict()
    text = json.dumps(d)
    assert json.loads(text)["states"]["a"] == {
        "p_min": "0", "p_max": "1", "worst": "inf", "best": "1", "sure": False,
        "almost_sure": False, "positive": False, "possible": True, "almost_sure_some": True}
    assert isinstance(r, ReferenceResult) and d["n_policies"] == 2


def test_reference_float_mode_close_to_exact_mode() -> None:
    for entry, strategy in CASES:
        ind = induced(entry, strategy)
        assert_values(reference(ind).worst_values, reference(ind, exact=True).worst_values,
                      f"{entry}:{strategy}", rtol=1e-12)


def test_reference_result_validates_lengths() -> None:
    r = reference(induced("one-state", "uniform"), exact=True)
    with pytest.raises(ValueError, match=re.escape("ReferenceResult.worst has 1 entries")):
        ReferenceResult(r.state_names, r.start, True, 1, r.p_min, r.p_max, r.worst[:1], r.best,
                        r.sure, r.almost_sure, r.positive, r.possible, r.almost_sure_some)


def test_reference_exact_needs_the_strategy() -> None:
    ind = induced("one-state", "uniform")
    bare = InducedModel(ind.task, ind.strategy_name, ind.model, ind.W, ind.sc_ptr, ind.goal,
                        ind.start, None)
    assert reference(bare).worst_values[0] == pytest.approx(3.0, rel=1e-15)  # float mode reads W
    with pytest.raises(ParameterError, match="needs the induced model's strategy"):
        reference(bare, exact=True)


# -- the engine's adversaries, evaluated by the reference ------------------------------------
@pytest.mark.parametrize(("entry", "strategy"), CASES, ids=IDS)
def test_engine_adversaries_attain_their_values(entry: str, strategy: str) -> None:
    # the extremal adversaries the engine returns, evaluated exactly on their own Markov chains,
    # give the values the engine reports (worst: on the Pmin = 1 states; best: on the Pmax = 1
    # states), and worst_adversary is worst in every sense (Pmin everywhere, max steps on Pmin = 1)
    ind = induced(entry, strategy)
    ref = reference(ind, exact=True)
    q = qualitative(ind)
    w = expected_steps(ind, adversary="worst", exact=True, qual=q)
    vw = evaluate_adversary(ind, w.policy.sc_choice, w.policy.row_choice, exact=True)
    assert [vw.steps[s] for s in np.flatnonzero(q.almost_sure)] == [
        ref.worst[s] for s in np.flatnonzero(q.almost_sure)]
    b = expected_steps(ind, adversary="best", exact=True, qual=q)
    vb = evaluate_adversary(ind, b.policy.sc_choice, b.policy.row_choice, exact=True)
    some = np.flatnonzero(q.almost_sure_some)
    assert [vb.steps[s] for s in some] == [ref.best[s] for s in some]
    adv = worst_adversary(ind, qual=q)
    va = evaluate_adversary(ind, adv.sc_choice, adv.row_choice, exact=True)
    assert va.reach == ref.p_min
    assert [va.steps[s] for s in np.flatnonzero(q.almost_sure)] == [
        ref.worst[s] for s in np.flatnonzero(q.almost_sure)]


def test_evaluate_adversary_by_hand_and_errors() -> None:
    # trap-cycle: at a the adversary picks row 0 (-> b) or row 1 (-> G)
    ind = induced("trap-cycle", "uniform")
    m = ind.model
    sc = ind.sc_ptr[:-1]
    stay_out = m.pair_ptr[:-1].copy()
    v = evaluate_adversary(ind, sc, stay_out, exact=True)
    assert v.reach == (0, 0, 0, 1) and v.steps == (None, None, None, 0)
    let_in = stay_out.copy()
    let_in[0] += 1
    v = evaluate_adversary(ind, sc, let_in, exact=True)
    assert v.reach == (1, 1, 0, 1) and v.steps == (1, 2, None, 0) and v.sure[:2] == (True, True)
    assert v.to_dict()["steps"] == ["1", "2", "inf", "0"]
    with pytest.raises(ParameterError, match=re.escape("row_choice[0]=5: expected 0..1")):
        bad = stay_out.copy()
        bad[0] = 5
        evaluate_adversary(ind, sc, bad)
    with pytest.raises(ParameterError, match=re.escape("sc_choice has 2 entries")):
        evaluate_adversary(ind, sc[:2], stay_out)
