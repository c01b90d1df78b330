"""Optimal perfect-information strategies (thesis §3.2.3), re-checked by analysis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import jostle.tasks
from catalogue import task_dicts
from jostle.analysis import expected_steps
from jostle.analysis._reference import reference
from jostle.analysis.distribution import time_to_success
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.induced_product import induce_product
from jostle.io.convert import task_from_dict
from jostle.planning import DistributionRow, make_plan
from jostle.planning.optimal import almost_sure_region, plan_max_within, plan_min_expected
from jostle.strategy import uniform
from jostle.strategy.tabular import StationaryStrategy


def test_probabilistic_three_state() -> None:
    # thesis-notes.md §3.2.3: with the probabilities known a deterministic policy is optimal;
    # under perfect information A1 at s1 and A2 at s2 take one step
    t = jostle.tasks.three_state(probabilistic=True)
    r = plan_min_expected(t)
    assert r.values.tolist() == [1.0, 1.0, 0.0]
    assert r.perfect_information_relaxation and r.residual <= 1e-9


def test_biased_walk_single_action() -> None:
    # one action: the optimum is the walk itself, E_i = closed form of thesis-notes.md §3.4.2
    t = jostle.tasks.random_walk(10, "0.6")
    r = plan_min_expected(t)
    assert r.values[10] == pytest.approx(40.1734153, rel=1e-7)


@settings(max_examples=50, deadline=None)
@given(task_dicts(max_non_goal=3, max_actions=2, sensors=("perfect",)))
def test_optimal_is_no_worse_than_any_deterministic_policy(doc: dict) -> None:
    task = task_from_dict(doc)
    r = plan_min_expected(task)
    v = expected_steps(induce(task, r.strategy)).values
    np.testing.assert_allclose(v, r.values, rtol=1e-9, atol=1e-9)
    u = expected_steps(induce(task, uniform(task))).values
    assert (r.values <= u + 1e-7).all()  # never worse than uniform choice
    W, _ = almost_sure_region(task)
    assert (np.isfinite(r.values) == W).all()
    # exhaustive: the reference enumerates the robot's deterministic choices via its strategy-free
    # dense solver on each deterministic policy
    m = task.model
    import itertools

    import scipy.sparse as sp

    from jostle.strategy.tabular import StationaryStrategy
    choices = []
    for s in range(task.n_states):
        acts = [a for a in m.applicable(s).tolist()] if not task.goal[s] else []
        choices.append(acts or [None])
    best = np.full(task.n_states, np.inf)
    for combo in itertools.product(*choices):
        rows = [s for s, a in enumerate(combo) if a is not None]
        cols = [a for a in combo if a is not None]
        st = StationaryStrategy("d", "state", sp.csr_array(
            (np.ones(len(rows)), (rows, cols)), shape=(task.n_states, m.n_actions)))
        best = np.minimum(best, reference(induce(task, st)).worst_values)
    np.testing.assert_allclose(r.values, best, rtol=1e-9, atol=1e-9)


def test_max_within_matches_envelope() -> None:
    t = jostle.tasks.random_walk(6, "0.4")
    k = 7
    mw = plan_max_within(t, k)
    ind = induce_product(t, mw.strategy)
    for s in np.flatnonzero(ind.start):
        env = time_to_success(ind, adversary="envelope", start=ind.state_names[s], horizon=k)
        assert env.cdf[k] == pytest.approx(mw.values[k, ind.product_state[s]], abs=1e-12)
    assert (np.diff(mw.values, axis=0) >= -1e-15).all()  # monotone in the horizon
    with pytest.raises(ParameterError, match="horizon=0"):
        plan_max_within(t, 0)


def test_make_plan_optimal_and_feedback() -> None:
    t = jostle.tasks.three_state()
    o = make_plan(t, "optimal")
    assert o.figures is not None and o.figures.expected_steps_worst == 1.0
    f = make_plan(t, "feedback")
    assert f.figures is not None and f.planner_bound == 2.0
    assert f.figures.expected_steps_worst == pytest.approx(2.0, abs=1e-9)
    assert f.table == (DistributionRow("reading", "not-goal", {"A1": 0.5, "A2": 0.5}),)
    assert f.to_dict()["table"] == [{"reading": "not-goal", "actions": {"A1": 0.5, "A2": 0.5}}]


def test_switched_rows_rebuild_the_table_exactly() -> None:
    # the vectorised rewrite of switched states equals the row-by-row rewrite it replaced
    import scipy.sparse as sp

    from jostle.planning.optimal import _switch_rows

    rng = np.random.default_rng(3)
    for _ in range(20):
        n, k = int(rng.integers(1, 30)), int(rng.integers(1, 5))
        dense = (rng.random((n, k)) < 0.5) * rng.random((n, k))
        dense[np.arange(n), rng.integers(0, k, n)] += 0.1  # every state has an action
        table = sp.csr_array(dense)
        states = rng.choice(n, size=int(rng.integers(0, n + 1)), replace=False)
        actions = rng.integers(0, k, len(states))
        want = dense.copy()
        want[states] = 0.0
        want[states, actions] = 1.0
        got = _switch_rows(table, states, actions)
        np.testing.assert_array_equal(got.toarray(), want)
        assert got.has_canonical_format


def _random_mdp(rng: np.random.Generator, n: int, k: int) -> dict:
    """A task with one row per action (a Markov decision process): n states (the last the
    goal), each non-goal state with 1..k actions of 1..3 successors."""
    from catalogue import _doc

    names = [f"s{i}" for i in range(n)]
    actions: dict = {f"a{a}": {} for a in range(k)}
    for i in range(n - 1):
        for a in rng.choice(k, size=int(rng.integers(1, k + 1)), replace=False):
            succ = rng.choice(n, size=int(rng.integers(1, 4)), replace=False)
            w = rng.integers(1, 5, len(succ))
            actions[f"a{a}"][names[i]] = {names[j]: f"{x}/{w.sum()}" for j, x in zip(succ, w)}
    actions = {a: t for a, t in actions.items() if t}
    return _doc("mdp", names, [names[-1]], actions, start=[names[0]])


@pytest.mark.parametrize("kernels", [False, True])
def test_one_row_per_action_is_solved_as_a_best_case(kernels: bool,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    # one row per action: the planner's value is the certified best case of the model whose
    # choices are the actions; it must equal strategy improvement's (the path every other task
    # takes) and the returned strategy, evaluated on its own, must attain it.  Run with the
    # compiled engine forced on (its certificate's residual is the plan's) and with NumPy's
    from jostle.analysis import _topo
    from jostle.planning import optimal

    if kernels:
        pytest.importorskip("numba")
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: kernels)
    measured = 0

    rng = np.random.default_rng(11)
    checked = 0
    for trial in range(40):
        n = int(rng.integers(3, 60)) if trial % 4 else int(rng.integers(200, 400))
        task = task_from_dict(_random_mdp(rng, n, 3))
        m = task.model
        assert m.n_rows == m.n_pairs
        r = plan_min_expected(task, tol=1e-9)
        assert r.n_iter == 0
        W, safe = almost_sure_region(task)
        assert (np.isfinite(r.values) == W).all()
        ps = m.pair_state
        use = np.where(W[ps], safe, _pair_real(task))
        v_imp, _, _ = optimal._improve(task, W, safe, use,
                                       optimal._uniform_weights(ps, use, task.n_states),
                                       tol=1e-9, max_iter=200)
        fin = np.isfinite(v_imp)
        assert (fin == np.isfinite(r.values)).all()
        np.testing.assert_allclose(r.values[fin], v_imp[fin], rtol=1e-8, atol=1e-8)
        own = expected_steps(induce(task, r.strategy)).values
        np.testing.assert_allclose(own[fin], r.values[fin], rtol=1e-8, atol=1e-8)
        assert r.residual <= 1e-8 * max(1.0, float(np.max(r.values[fin], initial=0.0)))
        # the table is built canonical and not validated (StationaryStrategy._canonical): the
        # constructor's checks must pass and change nothing
        T = r.strategy.table
        checked_table = StationaryStrategy("again", "state", T.copy()).table
        for a, b in ((T.data, checked_table.data), (T.indices, checked_table.indices),
                     (T.indptr, checked_table.indptr)):
            np.testing.assert_array_equal(a, b)
        # the residual, compiled, from the certificate or NumPy, is the same NumPy formula's
        # (at least 0)
        safe = _pair_real(task) & W[ps] & ~((m.rows @ (~W).astype(np.float64)) > 0)
        numpy_res = max(0.0, optimal._residual(m, r.values, fin & ~task.goal, safe))
        best = expected_steps(optimal._pooled(task), adversary="best", tol=1e-9)
        if best.residual is not None and "acyclic" in best.method:
            # the one pass's bound on the residual (T v lies in its bracket)
            scale = max(1.0, float(np.max(r.values[fin], initial=0.0)))
            assert numpy_res <= r.residual + 64 * np.finfo(float).eps * scale
        else:
            assert r.residual == numpy_res
        if best.residual is not None:  # the certificate's measure, reused by the plan
            assert r.residual == best.residual[1]
            measured += 1
        if kernels:  # the compiled table is NumPy's, array for array, on the same policy
            goal = np.asarray(task.goal, bool)
            args = (m, fin & ~goal, fin, _pair_real(task), best.policy.row_choice)
            T_c = optimal._table(*args, compiled=True)
            T_np = optimal._table(*args, compiled=False)
            for a, b in ((T_c.data, T_np.data), (T_c.indices, T_np.indices),
                         (T_c.indptr, T_np.indptr)):
                np.testing.assert_array_equal(a, b)
        checked += 1
    assert checked == 40
    assert (measured > 30) == kernels, measured


def _pair_real(task) -> np.ndarray:  # type: ignore[no-untyped-def]
    from jostle.planning.optimal import _pair_tables

    return _pair_tables(task)[0]
