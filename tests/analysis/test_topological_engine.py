"""The compiled topological engine against the policy-iteration engine (issue 11).

Both certify their values; on every random task (mixed outcome kinds, sensors and strategies,
so sensor choices, weighted pairs and adversary rows all occur) the two must agree within the
certified tolerance at every state, infinities included, and each must lie in the other's
bracket widened by that tolerance.  The kernels are forced on (``use_kernels``) whatever the
model's size; without numba the module is skipped.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

pytest.importorskip("numba")

from catalogue import task_dicts
from jostle.analysis import _kernels, _topo
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.induced import induce
from jostle.io.convert import task_from_dict
from jostle.planning.optimal import plan_min_expected
from jostle.strategy import uniform

TOL = 1e-9


def _both(monkeypatch: pytest.MonkeyPatch, fn: Any) -> tuple[Any, Any]:
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: True)
        m.setattr(_topo, "use_kernels_for", lambda n: True)
        fast = fn()
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: False)
        m.setattr(_topo, "use_kernels_for", lambda n: False)
        slow = fn()
    return fast, slow


def _agree(a: np.ndarray, b: np.ndarray, *, rel: bool) -> None:
    assert (np.isinf(a) == np.isinf(b)).all()
    f = np.isfinite(a)
    scale = np.maximum(1.0, np.abs(b[f])) if rel else 1.0
    assert (np.abs(a[f] - b[f]) <= 2 * TOL * scale).all(), np.abs(a[f] - b[f]).max()


def task_goal(task: Any) -> np.ndarray:
    return np.asarray(task.goal, dtype=bool)


def _strategies(task: Any) -> list[Any]:
    return [uniform(task), *task.strategies.values()]


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(task_dicts(max_non_goal=5, max_actions=3))
def test_expected_steps_and_pmin_agree_with_policy_iteration(
        monkeypatch: pytest.MonkeyPatch, doc: dict[str, Any]) -> None:
    task = task_from_dict(doc)
    for strat in _strategies(task):
        for adv in ("worst", "best"):
            fast, slow = _both(monkeypatch, lambda s=strat, a=adv: expected_steps(
                induce(task, s), adversary=a, tol=TOL))
            _agree(fast.values, slow.values, rel=True)
            fin = np.isfinite(slow.values)
            if fast.residual is not None:  # the certificate's residuals of the values returned
                F = fin & ~task_goal(task)
                _, _, dp, dm, sc = _kernels.greedy_residual(induce(task, strat), F, fast.values,
                                                            1.0, maximize=adv == "worst")
                if "acyclic" in fast.method:  # bounds from the one pass's bracket
                    slack = 64 * np.finfo(float).eps * (sc + 1.0)  # the measurement's rounding
                    assert dp <= fast.residual[0] + slack and dm <= fast.residual[1] + slack
                else:
                    assert fast.residual == (dp, dm)
            # each inside the other's certified bracket (widened by the tolerance)
            assert (fast.values[fin] <= slow.upper[fin] * (1 + TOL) + TOL).all()
            assert (fast.values[fin] >= slow.lower[fin] * (1 - TOL) - TOL).all()
        fast, slow = _both(monkeypatch, lambda s=strat: reach_probability(induce(task, s),
                                                                          tol=TOL))
        _agree(fast.values, slow.values, rel=False)
        assert ((fast.values >= 0) & (fast.values <= 1)).all()


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(task_dicts(max_non_goal=5, max_actions=3, sensors=("perfect",)))
def test_planner_warm_start_changes_nothing(monkeypatch: pytest.MonkeyPatch,
                                            doc: dict[str, Any]) -> None:
    # the game solved by the kernels is only a warm start: the optimum is the same
    task = task_from_dict(doc)
    fast, slow = _both(monkeypatch, lambda: plan_min_expected(task, tol=TOL))
    _agree(fast.values, slow.values, rel=True)


def _one_action_task(name: str, n: int,
                     rows_at: Callable[[int], list[tuple[list[int], np.ndarray]]]) -> Any:
    """A task of ``n`` states with one action, goal state 0, whose state ``s >= 1`` has the
    adversary rows ``rows_at(s)`` (successors and weights, normalised here)."""
    from jostle.model.builders import from_coo
    from jostle.model.task import Task

    S, A, C, T, P = [], [], [], [], []
    for s in range(1, n):
        for c, (nxt, w) in enumerate(rows_at(s)):
            for t, p in zip(nxt, w / w.sum()):
                S.append(s)
                A.append(0)
                C.append(c)
                T.append(t)
                P.append(p)
    goal = np.zeros(n, dtype=bool)
    goal[0] = True
    model = from_coo(n, 1, np.array(S), np.array(A), np.array(C), np.array(T), np.array(P),
                     state_names=[f"s{i}" for i in range(n)], action_names=["a0"],
                     sum_duplicates=True)
    return Task(name, model, goal, ~goal)


@pytest.mark.parametrize("seed", range(6))
def test_random_chains_with_cycles_agree(monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    # larger random models with long cycles (stiff components reach policy iteration) and
    # several rows per pair
    rng = np.random.default_rng(seed)
    n = 300

    def rows_at(s: int) -> list[tuple[list[int], np.ndarray]]:
        rows = []
        for _ in range(int(rng.integers(1, 3))):
            nxt = sorted({s - 1, int(rng.integers(0, n)), min(s + 1, n - 1)})
            rows.append((nxt, rng.random(len(nxt)) + 0.05))
        return rows

    task = _one_action_task("chain", n, rows_at)
    ind_of = lambda: induce(task, uniform(task))  # noqa: E731
    for adv in ("worst", "best"):
        fast, slow = _both(monkeypatch, lambda a=adv: expected_steps(ind_of(), adversary=a,
                                                                     tol=TOL))
        assert fast.method.startswith("topological") and slow.method.startswith("policy")
        _agree(fast.values, slow.values, rel=True)
    fast, slow = _both(monkeypatch, lambda: reach_probability(ind_of(), tol=TOL))
    _agree(fast.values, slow.values, rel=False)


def _chain_task(seed: int, n: int = 300) -> Any:
    from jostle.model.builders import from_coo
    from jostle.model.task import Task

    rng = np.random.default_rng(seed)
    S, A, C, T, P = [], [], [], [], []
    for s in range(1, n):
        for a in range(1 + int(rng.random() < 0.5)):  # two actions, mixed by uniform, often
            for c in range(int(rng.integers(1, 3))):
                nxt = sorted({s - 1, int(rng.integers(0, n)), min(s + 1, n - 1)})
                w = rng.random(len(nxt)) + 0.05
                for t, p in zip(nxt, w / w.sum()):
                    S.append(s)
                    A.append(a)
                    C.append(c)
                    T.append(t)
                    P.append(p)
    goal = np.zeros(n, dtype=bool)
    goal[0] = True
    model = from_coo(n, 2, np.array(S), np.array(A), np.array(C), np.array(T), np.array(P),
                     state_names=[f"s{i}" for i in range(n)], action_names=["a0", "a1"],
                     sum_duplicates=True)
    return Task("chain", model, goal, ~goal)


@pytest.mark.parametrize("seed", range(4))
def test_renumbered_layout_gives_identical_sweeps(monkeypatch: pytest.MonkeyPatch,
                                                  seed: int) -> None:
    # the cache-friendly copy (_kernels_layout) changes where the arrays live, not the order of
    # any floating-point operation: the topological pass must give the same bits either way,
    # including the hand-off of stiff components to policy iteration
    from jostle.analysis import _kernels, _kernels_layout

    task = _chain_task(seed)
    F = np.ones(task.model.n_states, dtype=bool)
    F[0] = False
    out = np.zeros(task.model.n_states)
    runs = []
    for min_entries in (10**12, 0):
        with monkeypatch.context() as m:
            m.setattr(_kernels_layout, "MIN_ENTRIES", min_entries)
            got = []
            for cost, mx, budget in ((1.0, True, 10**6), (1.0, False, 10**6), (0.0, False, 10**6),
                                     (1.0, True, 1000)):
                ind = induce(task, uniform(task))
                seen: list[np.ndarray] = []

                def stiff(states: np.ndarray, v: np.ndarray, seen: list = seen) -> np.ndarray:
                    seen.append(np.sort(states))
                    v = v.copy()
                    v[states] = 7.0  # any value: the pass must carry it on in either numbering
                    return v

                v, info = _kernels.topological_solve(ind, F, cost, out, maximize=mx, stop=1e-12,
                                                     budget=budget, stiff=stiff)
                got.append((v, info, seen))
                if min_entries == 0:
                    assert getattr(ind, "_kernel_layout", None) is not None
            runs.append(got)
    for (v1, i1, s1), (v2, i2, s2) in zip(*runs):
        np.testing.assert_array_equal(v1, v2)
        assert i1 == i2
        assert len(s1) == len(s2) and all(np.array_equal(a, b) for a, b in zip(s1, s2))
    assert any(i["stiff"] for _, i, _ in runs[0])  # the small budget forces a hand-off


def test_renumbering_is_a_permutation_of_every_level() -> None:
    from jostle.analysis import _kernels, _kernels_layout

    task = _chain_task(7, n=60)
    ind = induce(task, uniform(task))
    arr = _kernels._cached_arrays(ind)
    rng = np.random.default_rng(0)
    Fm = rng.random(ind.n_states) < 0.7
    order = rng.permutation(np.flatnonzero(Fm))
    perm, pos, new = _kernels_layout.renumbered(arr, order, Fm)
    assert sorted(perm) == list(range(ind.n_states)) and (pos[perm] == np.arange(len(perm))).all()
    sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob = arr
    n_sc, w_p, w_i, w_v, p_p, r_p, su, pr = new
    for i, s in enumerate(perm):  # state i of the copy has state s's choices, pairs and rows
        for c, c2 in zip(range(sc_ptr[s], sc_ptr[s + 1]), range(n_sc[i], n_sc[i + 1])):
            for f, f2 in zip(range(w_ptr[c], w_ptr[c + 1]), range(w_p[c2], w_p[c2 + 1])):
                assert w_val[f] == w_v[f2]
                p, p2 = w_idx[f], w_i[f2]
                for r, r2 in zip(range(pair_ptr[p], pair_ptr[p + 1]), range(p_p[p2], p_p[p2 + 1])):
                    a, b = row_ptr[r], row_ptr[r + 1]
                    a2, b2 = r_p[r2], r_p[r2 + 1]
                    assert b - a == b2 - a2
                    np.testing.assert_array_equal(pos[succ[a:b]], su[a2:b2])
                    np.testing.assert_array_equal(prob[a:b], pr[a2:b2])


def test_warm_up_compiles_every_signature_a_solve_uses(monkeypatch: pytest.MonkeyPatch) -> None:
    # numba compiles one specialisation per argument type, read-only arrays included: a solve
    # that calls a kernel with a signature warm() did not compile pays the compilation inside
    # the timed solve (about a second each on a fresh machine; CI's corridor budget failed)
    from jostle.analysis import (
        _kernels,
        _kernels_cert,
        _kernels_graph,
        _kernels_layout,
        _kernels_pi,
        _kernels_qual,
    )

    def signatures() -> set[tuple[str, str]]:
        return {(f"{mod.__name__}.{k}", str(sig))
                for mod in (_kernels, _kernels_pi, _kernels_layout, _kernels_qual, _kernels_cert,
                            _kernels_graph)
                for k, f in vars(mod).items() if hasattr(f, "signatures")
                for sig in f.signatures}

    _kernels.warm()
    before = signatures()
    task = _chain_task(1, n=400)
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: True)
        m.setattr(_topo, "use_kernels_for", lambda n: True)
        m.setattr(_kernels_layout, "MIN_ENTRIES", 0)  # the renumbered copy too
        for adv in ("worst", "best"):
            ind = induce(task, uniform(task))
            expected_steps(ind, adversary=adv, tol=TOL)
            reach_probability(ind, adversary=adv, tol=TOL)
            reach_probability(ind, adversary=adv, tol=1e-6, relative=True)
        plan_min_expected(task, tol=TOL)
    assert signatures() - before == set()


def test_transpose_kernel_matches_scipy_and_level_attractor_matches_counts() -> None:
    # the attractor's reverse arrays by the counting-sort kernel equal SciPy's transposes, and
    # the attractor with its counts made inside the kernel equals the one given NumPy's counts
    pytest.importorskip("numba")
    import itertools

    import scipy.sparse as sp

    from jostle.analysis import _kernels_qual as _kernels
    from jostle.analysis.qualitative import _needs

    rng = np.random.default_rng(1)
    for _ in range(20):  # random patterns, empty rows and columns included
        n_rows, n_cols = (int(x) for x in rng.integers(1, 30, 2))
        A = sp.random_array((n_rows, n_cols), density=0.2, rng=rng, format="csr")
        ptr, idx = _kernels._transpose(n_cols, A.indptr.astype(np.int64),
                                       A.indices.astype(np.int64))
        T = sp.csr_array(A.T)
        np.testing.assert_array_equal(ptr, T.indptr)
        np.testing.assert_array_equal(idx, T.indices)
    for k in range(6):
        task = _chain_task(k, n=30)
        ind = induce(task, uniform(task))
        goal = np.asarray(ind.goal, dtype=bool)
        ok = rng.random(ind.n_states) < 0.9
        for levels in itertools.product(("any", "all"), repeat=4):
            row, pair, sc, state = levels
            needs = _needs(ind, row=row, pair=pair, sc=sc, state=state, allowed_rows=None,
                           allowed_sc=None)
            a = _kernels.attractor(ind, goal, ok, *needs)
            b = _kernels.attractor_levels(ind, goal, ok, row_all=row == "all",
                                          pair_all=pair == "all", sc_all=sc == "all",
                                          st_all=state == "all")
            for x, y in zip(a, b):
                np.testing.assert_array_equal(x, y)



@pytest.mark.parametrize("swept", [-1.0, 0.5])
def test_best_case_component_starts_greedy_only_when_proper(swept: float) -> None:
    # two states that may loop between themselves (row 0) or leave for the goal (row 1); the
    # best case starts policy iteration greedy w.r.t. the swept values only where that policy
    # leaves the component almost surely (_kernels_pi._proper).  Swept values of -1 make the
    # loop look strictly better: that greedy policy is improper (its system singular), so the
    # given proper policy is the start; with 0.5 the greedy one (leaving) is.  Either way the
    # values are the exact 1, 1
    pytest.importorskip("numba")
    from test_maxreach import _ind

    from jostle.analysis import _kernels, _kernels_pi

    ind = _ind(3, [(1, 0, 0, 2, 1.0), (1, 0, 1, 0, 1.0), (2, 0, 0, 1, 1.0), (2, 0, 1, 0, 1.0)],
               [0])
    arr = _kernels._cached_arrays(ind)
    states = np.array([1, 2], dtype=np.int64)
    local = np.array([-1, 0, 1], dtype=np.int64)
    sc = arr[0][:-1].copy()
    loop_rows = arr[4][:-1].copy()  # the first row of each pair (the goal's own: its loop)
    exit_rows = loop_rows.copy()
    exit_rows[1:] += 1  # states 1 and 2: their row 1, to the goal
    assert _kernels_pi._proper(states, local, sc, exit_rows, *arr[1:4], *arr[5:8])
    assert not _kernels_pi._proper(states, local, sc, loop_rows, *arr[1:4], *arr[5:8])
    v = np.array([0.0, swept, swept])
    greedy = exit_rows.copy()
    _kernels_pi._improve(states, v.copy(), False, sc.copy(), greedy, *arr)
    assert (greedy == (loop_rows if swept < 0 else exit_rows)).all()
    out, _ = _kernels_pi.component_policy_iteration(ind, states, v.copy(), 1.0, maximize=False,
                                                    sc_choice=sc.copy(),
                                                    row_choice=exit_rows.copy(),
                                                    greedy_if_proper=True)
    np.testing.assert_allclose(out[1:], [1.0, 1.0], rtol=0, atol=1e-14)


def test_best_case_sweep_skips_choices_whose_rows_are_all_infinite() -> None:
    # Gauss-Seidel's best case over choices whose every row is infinite (they lead off the
    # Pmax = 1 set) must rank them infinite: the row picked by the min over rows was left
    # unassigned, so such a choice took a stale (or 0) value, the sweeps settled low (tireworld.17
    # planned as a best case: T v - v = 2.84) and only the certificate's refusal, and the slow
    # engine's re-solve, kept the answer right.  Here s0's first action leads to a dead end.
    import scipy.sparse as sp

    from jostle.analysis import _kernels
    from jostle.induced import InducedModel

    doc = {"format": "jostle-task/1", "name": "dead-end-first", "states": ["s0", "s1", "d", "G"],
           "goal": ["G"], "start": ["s0"],
           "actions": {"a0": {"s0": "d", "s1": "d"},
                       "a1": {"s0": {"G": "1/2", "s0": "1/2"}, "s1": {"s0": "1/4", "s1": "3/4"}}}}
    task = task_from_dict(doc)
    m = task.model  # each action its own sensor choice (one pair, weight 1)
    game = InducedModel(task, "actions as sensor choices", m,
                        sp.csr_array((np.ones(m.n_pairs), np.arange(m.n_pairs),
                                      np.arange(m.n_pairs + 1)), shape=(m.n_pairs, m.n_pairs)),
                        m.state_ptr, task.goal, task.start)
    F = np.array([True, True, False, False])
    outside = np.array([0.0, 0.0, np.inf, 0.0])
    v, _ = _kernels.topological_solve(game, F, 1.0, outside, maximize=False, stop=1e-13)
    np.testing.assert_allclose(v[:2], [2.0, 6.0], rtol=1e-12)  # s1: 4 steps to s0, then 2
    r = expected_steps(game, adversary="best", tol=1e-9)
    assert r.method.startswith("topological") and r.values[0] == pytest.approx(2.0, rel=1e-12)


def _near_optimal_numpy(ind: Any, F: np.ndarray, v: np.ndarray, *, maximize: bool,
                        delta: float, sl: float) -> tuple[np.ndarray, ...]:
    """The NumPy compaction the compiled pass replaced (masks, then every level filtered),
    keeping only what the states of F execute; on a simple model a state off F keeps its one
    sensor choice (with no row), so that the arrays stay simple."""
    from jostle.analysis import _kernels

    masks = _topo.near_optimal_masks(ind, v, maximize=maximize, delta=delta, sl=sl)
    assert masks is not None
    keep_row, keep_sc = masks
    m = ind.model
    sc_ptr, w_ptr, w_idx, w_val, _, row_ptr, succ, prob = _kernels._cached_arrays(ind)
    on = F[ind.sc_state]
    used = np.zeros(m.n_pairs, dtype=bool)
    used[w_idx[np.repeat(on, np.diff(w_ptr))]] = True
    keep_sc = (keep_sc & on) | (~on & bool(_kernels.is_simple(sc_ptr, w_ptr, w_val)))
    keep_row = keep_row & used[m.row_pair]
    sc_ptr2 = np.concatenate([[0], np.cumsum(np.bincount(ind.sc_state[keep_sc],
                                                         minlength=ind.n_states))])
    wlen = np.diff(w_ptr)
    ent = np.repeat(keep_sc, wlen)
    pair_ptr2 = np.concatenate([[0], np.cumsum(np.bincount(m.row_pair[keep_row],
                                                           minlength=m.n_pairs))])
    rlen = np.diff(row_ptr)
    rent = np.repeat(keep_row, rlen)
    return (sc_ptr2, np.concatenate([[0], np.cumsum(wlen[keep_sc])]), w_idx[ent], w_val[ent],
            pair_ptr2, np.concatenate([[0], np.cumsum(rlen[keep_row])]), succ[rent], prob[rent])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=5, max_actions=3))
def test_compiled_near_optimal_choices_match_numpy_masks(doc: dict[str, Any]) -> None:
    # the certificates' near-optimal arrays (one compiled pass) equal the NumPy masks and
    # compaction they replaced, exactly, on sensor choices, weighted pairs and adversary rows
    from jostle.analysis import _kernels_cert

    task = task_from_dict(doc)
    ind = induce(task, uniform(task))
    rng = np.random.default_rng(len(doc["states"]))
    everywhere = np.ones(ind.n_states, dtype=bool)
    for v in (rng.random(ind.n_states), np.round(rng.random(ind.n_states), 1)):
        for F in (everywhere, rng.random(ind.n_states) < 0.5):
            for maximize in (True, False):
                for delta in (0.0, 0.05, 0.3, 10.0):
                    got = _kernels_cert.near_optimal_arrays(ind, F, v, maximize=maximize,
                                                            delta=delta, sl=1e-12)
                    want = _near_optimal_numpy(ind, F, v, maximize=maximize, delta=delta,
                                               sl=1e-12)
                    for g, w in zip(got, want):
                        np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("seed", range(3))
def test_compiled_near_optimal_choices_match_on_chains(seed: int) -> None:
    from jostle.analysis import _kernels_cert

    task = _chain_task(seed, n=500)
    ind = induce(task, uniform(task))
    v = expected_steps(ind, adversary="worst", tol=1e-9).values
    v = np.where(np.isfinite(v), v, 0.0)
    F = ~ind.goal & (np.arange(ind.n_states) % 3 > 0)
    for maximize in (True, False):
        for delta in (0.0, 1e-9, 0.5, 5.0):
            got = _kernels_cert.near_optimal_arrays(ind, F, v, maximize=maximize, delta=delta,
                                                    sl=1e-12)
            want = _near_optimal_numpy(ind, F, v, maximize=maximize, delta=delta, sl=1e-12)
            assert len(got[6]) < len(task.model.succ)  # something is dropped
            for g, w in zip(got, want):
                np.testing.assert_array_equal(g, w)


def _grid_task(N: int) -> Any:
    """An N x N grid, goal at a corner; at each state the adversary picks one of two
    neighbour-biased moves (so policy iteration evaluates several policies)."""
    from jostle.model.builders import from_coo
    from jostle.model.task import Task

    S, A, C, T, P = [], [], [], [], []
    for i in range(N):
        for j in range(N):
            s = i * N + j
            if s == 0:
                continue
            nb = [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)]
            nb = [a * N + b for a, b in nb if 0 <= a < N and 0 <= b < N]
            for c in range(2):
                w = np.ones(len(nb))
                w[c % len(nb)] += 1.0  # the adversary's two choices lean differently
                for t, p in zip(nb, w / w.sum()):
                    S.append(s)
                    A.append(0)
                    C.append(c)
                    T.append(t)
                    P.append(p)
    goal = np.zeros(N * N, dtype=bool)
    goal[0] = True
    model = from_coo(N * N, 1, np.array(S), np.array(A), np.array(C), np.array(T), np.array(P),
                     state_names=[f"s{i}" for i in range(N * N)], action_names=["a"],
                     sum_duplicates=True)
    return Task("grid", model, goal, ~goal)


def test_component_lu_orders_after_heavy_fill(monkeypatch: pytest.MonkeyPatch) -> None:
    # a component's first LU takes Tarjan's order as it is (FIRST_ORDERING); a 2-D grid fills
    # in heavily in that order, so its later factorisations are ordered by MMD; the values are
    # those of MMD throughout
    from jostle.analysis import _kernels_pi, _linalg

    task = _grid_task(30)
    specs: list[str] = []
    real = _linalg.superlu_csc

    def spy(n: int, data: Any, indices: Any, indptr: Any, spec: str) -> Any:
        specs.append(spec)
        return real(n, data, indices, indptr, spec)

    def solve() -> np.ndarray:
        ind = induce(task, uniform(task))
        return expected_steps(ind, adversary="best", tol=1e-9).values

    from jostle.analysis.qualitative import Qualitative

    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: True)
        m.setattr(_linalg, "superlu_csc", spy)
        # Tarjan's order as it is: the best case's sweeps otherwise go by the distance to the
        # goal (_topo.steps), a level order that fills in far less on the grid
        m.setattr(Qualitative, "possible_distance", property(lambda self: None))
        v = solve()
        got = list(specs)
        m.setattr(_kernels_pi, "FIRST_ORDERING", "MMD_AT_PLUS_A")
        want = solve()
    assert got[0] == "NATURAL" and len(got) >= 2 and set(got[1:]) == {"MMD_AT_PLUS_A"}
    np.testing.assert_allclose(v, want, rtol=1e-9)


@pytest.mark.parametrize("seed", range(8))
def test_simple_attractor_matches_the_generic_levels(seed: int) -> None:
    # on a model with one sensor choice per state executing one pair (an MDP under one action,
    # or its actions pooled as one pair's rows, as DRN files read), the attractor's two-level
    # path, its reachability path (every need 1) and the identity path (each state's pair the
    # state itself) give what the four generic levels give: set, ranks and sensor-choice
    # witnesses everywhere, pair witnesses at the states that join (the identity path keeps no
    # other; nothing reads them)
    import scipy.sparse as sp

    from jostle.analysis import _kernels_qual
    from jostle.induced import InducedModel
    from jostle.strategy.tabular import StationaryStrategy

    task = _chain_task(seed, n=300)
    m = task.model
    n = task.n_states
    strat_rows = np.flatnonzero(~task.goal)  # the first action only: one pair per state
    table = sp.csr_array((np.ones(len(strat_rows)), (strat_rows, np.zeros(len(strat_rows)))),
                         shape=(n, m.n_actions))
    first = induce(task, StationaryStrategy("first", "state", table))
    pooled = InducedModel(task, "pooled", m.rows_pooled(),
                          sp.csr_array((np.ones(n), np.arange(n), np.arange(n + 1)),
                                       shape=(n, n)),
                          np.arange(n + 1, dtype=np.int64), task.goal, task.start)
    rng = np.random.default_rng(seed)
    big = np.iinfo(np.int64).max
    for ind in (first, pooled):
        mm = ind.model
        rev = _kernels_qual._reverse(ind)
        assert len(rev[6]) > 0  # detected as simple
        assert len(rev[4]) == 0 and len(rev[5]) == 0  # ... so no sensor-choice transpose
        # the generic levels read the sensor-choice transpose and states: made here
        wt_ptr, wt_idx = _kernels_qual._transpose(mm.n_pairs, ind.W.indptr.astype(np.int64),
                                                  ind.W.indices.astype(np.int64))
        generic = (*rev[:3], wt_ptr, wt_idx, np.asarray(ind.sc_state, dtype=np.int64),
                   np.zeros(0, dtype=np.int64))
        nr, npairs, nsc = mm.n_rows, mm.n_pairs, ind.W.shape[0]
        for trial in range(6):
            if trial == 0:  # reachability: every need 1
                needs = [np.ones(k, dtype=np.int64) for k in (nr, npairs, nsc, n)]
            else:
                needs = [np.where(rng.random(nr) < 0.1, big, 1),
                         np.where(rng.random(npairs) < 0.5, np.diff(mm.pair_ptr), 1),
                         np.where(rng.random(nsc) < 0.05, big, 1),
                         np.where(rng.random(n) < 0.05, big, 1)]
            target = rng.random(n) < 0.05
            target[0] = True
            ok = rng.random(n) < 0.9
            a = _kernels_qual._attractor(n, target.copy(), ok, *rev, *needs)
            b = _kernels_qual._attractor(n, target.copy(), ok, *generic, *needs)
            for x, y in zip(a[:3], b[:3]):
                np.testing.assert_array_equal(x, y)
            joined = a[0] & ~target
            assert joined.any()
            jp = ind.W.indices[ind.sc_ptr[:-1][joined]]  # the pair each joined state executes
            np.testing.assert_array_equal(a[3][jp], b[3][jp])
        # the levels given as flags (_attractor_levels -> _simple_attractor on these models):
        # every combination against the generic levels with the counts made from the flags
        arr = _kernels_qual._cached_arrays(ind)
        for flags in np.ndindex(2, 2, 2, 2):
            fl = tuple(bool(f) for f in flags)
            target = rng.random(n) < 0.05
            target[0] = True
            ok = rng.random(n) < 0.9
            needs = [_kernels_qual._need(x, f) for x, f in zip((arr[5], arr[4], arr[1], arr[0]),
                                                               fl)]
            a = _kernels_qual._attractor_levels(n, target.copy(), ok, *rev, arr[5], arr[4],
                                                arr[1], arr[0], *fl, False, arr[6], arr[2])
            b = _kernels_qual._attractor(n, target.copy(), ok, *generic, *needs)
            for x, y in zip(a[:3], b[:3]):
                np.testing.assert_array_equal(x, y, err_msg=str(fl))
            # seeded from the states that may join (the complement of a small set as target):
            # the same set; ranks 0 exactly on the target, positive on the rest of the set
            for tgt in (target, ~target):
                c = _kernels_qual._attractor_levels(n, tgt.copy(), ok, *rev, arr[5], arr[4],
                                                    arr[1], arr[0], *fl, True, arr[6], arr[2])
                d = _kernels_qual._attractor(n, tgt.copy(), ok, *generic, *needs)
                np.testing.assert_array_equal(c[0], d[0], err_msg=str(fl))
                assert ((c[1] == 0) == tgt).all() and (c[1][c[0] & ~tgt] > 0).all()
            joined = b[1] > 0
            jp = ind.W.indices[ind.sc_ptr[:-1][joined]]
            np.testing.assert_array_equal(a[3][jp], b[3][jp], err_msg=str(fl))


@pytest.mark.parametrize("seed", range(4))
def test_simple_sweeps_give_the_generic_sweeps_bits(monkeypatch: pytest.MonkeyPatch,
                                                    seed: int) -> None:
    # on a model with one sensor choice per state executing one pair with weight 1 (a DRN
    # file's adversary, the planner's pooled actions) the sweeps skip the two outer levels
    # (_kernels_bellman._value_local_simple): the same operations in the same order, so the same
    # values bit for bit, stiff hand-offs included; both numberings (the layout copy too)
    import scipy.sparse as sp

    from jostle.analysis import _kernels, _kernels_layout
    from jostle.induced import InducedModel

    pytest.importorskip("numba")
    task = _chain_task(seed, n=300)
    m = task.model
    n = task.n_states
    F = ~task.goal
    out = np.zeros(n)

    def pooled() -> InducedModel:
        return InducedModel(task, "pooled", m.rows_pooled(),
                            sp.csr_array((np.ones(n), np.arange(n), np.arange(n + 1)),
                                         shape=(n, n)),
                            np.arange(n + 1, dtype=np.int64), task.goal, task.start)

    assert _kernels.is_simple(*(_kernels._cached_arrays(pooled())[i] for i in (0, 1, 3)))
    assert not _kernels.is_simple(*(_kernels._cached_arrays(induce(task, uniform(task)))[i]
                                    for i in (0, 1, 3)))
    runs = []
    for simple in (True, False):
        got = []
        with monkeypatch.context() as mp:
            if not simple:
                mp.setattr(_kernels, "is_simple", lambda *a: False)
            for min_entries in (10**12, 0):
                mp.setattr(_kernels_layout, "MIN_ENTRIES", min_entries)
                for cost, mx, budget in ((1.0, True, 10**6), (1.0, False, 10**6),
                                         (0.0, False, 10**6), (1.0, False, 500)):
                    seen: list[np.ndarray] = []

                    def stiff(states: np.ndarray, v: np.ndarray, seen: list = seen
                              ) -> np.ndarray:
                        seen.append(np.sort(states))
                        v = v.copy()
                        v[states] = 7.0
                        return v

                    v, info = _kernels.topological_solve(pooled(), F, cost, out, maximize=mx,
                                                         stop=1e-12, budget=budget,
                                                         stiff=stiff)
                    got.append((v, info, seen))
        runs.append(got)
    for (v1, i1, s1), (v2, i2, s2) in zip(*runs):
        np.testing.assert_array_equal(v1, v2)
        assert i1 == i2
        assert len(s1) == len(s2) and all(np.array_equal(a, b) for a, b in zip(s1, s2))
    assert any(i["stiff"] for _, i, _ in runs[0])
    assert all(i["sweeps"] > 0 for _, i, _ in runs[0])


@pytest.mark.parametrize("maximize", [True, False])
def test_component_improvement_switches_sensor_choices(maximize: bool) -> None:
    # _kernels_pi._improve skips states with one sensor choice (nothing to switch to); a state
    # with two must still switch to the better one: state 0 chooses between a move to state 1
    # (value 1) and one to state 2 (value 5), starting from the worse for the direction
    from jostle.analysis._kernels_pi import _improve

    i64 = np.int64
    ro = lambda a, t=i64: np.array(a, dtype=t)  # noqa: E731
    v = np.array([0.0, 1.0, 5.0])
    sc_choice = ro([0 if maximize else 1, 2, 3])
    row_choice = ro([0, 1, 2, 3])
    n = _improve(ro([0]), v, maximize, sc_choice, row_choice, ro([0, 2, 3, 4]),
                 ro([0, 1, 2, 3, 4]), ro([0, 1, 2, 3]), ro([1.0] * 4, np.float64),
                 ro([0, 1, 2, 3, 4]), ro([0, 1, 2, 3, 4]), ro([1, 2, 1, 2]),
                 ro([1.0] * 4, np.float64))
    assert n == 1
    assert sc_choice[0] == (1 if maximize else 0)
    # and from the better one nothing switches
    assert _improve(ro([0]), v, maximize, sc_choice, row_choice, ro([0, 2, 3, 4]),
                    ro([0, 1, 2, 3, 4]), ro([0, 1, 2, 3]), ro([1.0] * 4, np.float64),
                    ro([0, 1, 2, 3, 4]), ro([0, 1, 2, 3, 4]), ro([1, 2, 1, 2]),
                    ro([1.0] * 4, np.float64)) == 0


def test_reverse_arrays_detect_simple_models_and_their_pairs() -> None:
    # _kernels_qual._reverse_arrays: the two transposes (SciPy's), and pair_st (per pair the
    # state whose one sensor choice executes it with weight 1) exactly on simple models
    import scipy.sparse as sp

    from jostle.analysis import _kernels_qual
    from jostle.induced import InducedModel
    from jostle.strategy.tabular import StationaryStrategy

    pytest.importorskip("numba")
    for seed in range(4):
        task = _chain_task(seed, n=120)
        m = task.model
        n = task.n_states
        rows = np.flatnonzero(~task.goal)
        first = induce(task, StationaryStrategy("first", "state", sp.csr_array(
            (np.ones(len(rows)), (rows, np.zeros(len(rows)))), shape=(n, m.n_actions))))
        pooled = InducedModel(task, "pooled", m.rows_pooled(),
                              sp.csr_array((np.ones(n), np.arange(n), np.arange(n + 1)),
                                           shape=(n, n)),
                              np.arange(n + 1, dtype=np.int64), task.goal, task.start)
        mixed = induce(task, uniform(task))  # two actions at some states: weights 1/2
        for ind, simple in ((first, True), (pooled, True), (mixed, False)):
            rev = _kernels_qual._reverse(ind)
            mm = ind.model
            R = sp.csr_array((np.ones(len(mm.succ)), mm.succ, mm.row_ptr),
                             shape=(mm.n_rows, n)).T.tocsr()
            np.testing.assert_array_equal(rev[0], R.indptr)
            np.testing.assert_array_equal(rev[1], R.indices)
            if simple:  # pair_st alone: no kernel reads the sensor-choice transpose there
                want = np.full(mm.n_pairs, -1)
                want[ind.W.indices] = np.arange(n)
                np.testing.assert_array_equal(rev[6], want)
                assert len(rev[4]) == 0 and len(rev[5]) == 0
            else:
                WT = sp.csr_array(ind.W).T.tocsr()
                np.testing.assert_array_equal(rev[3], WT.indptr)
                np.testing.assert_array_equal(rev[4], WT.indices)
                np.testing.assert_array_equal(rev[5], ind.sc_state)  # made by the kernel
                assert len(rev[6]) == 0


@pytest.mark.parametrize("seed", range(6))
def test_distance_start_and_order_change_no_value(seed: int) -> None:
    # the best case's sweeps start from the support-graph distance to the goal and go through
    # each component by increasing distance (_topo.steps, topological_solve(initial, key)):
    # the distance is breadth-first (exact on every edge), a sub-solution, and the certified
    # values are those of the zero start in Tarjan's order
    from jostle.analysis import _kernels
    from jostle.analysis.qualitative import qualitative

    pytest.importorskip("numba")
    task = _chain_task(seed, n=300)
    ind = induce(task, uniform(task))
    q = qualitative(ind)
    d = q.possible_distance
    m = ind.model
    src = np.repeat(m.pair_state[m.row_pair], np.diff(m.row_ptr))  # each entry's state
    inside = d >= 0
    assert ((d == 0) == (inside & ind.goal)).all()
    ok = inside[src] & inside[m.succ]
    assert (d[src][ok] <= 1 + d[m.succ][ok]).all()  # no edge shortens the distance by > 1
    nearest = np.full(ind.n_states, np.iinfo(np.int64).max)
    np.minimum.at(nearest, src[ok], d[m.succ][ok])
    inner = inside & ~ind.goal
    np.testing.assert_array_equal(d[inner], 1 + nearest[inner])  # and some edge attains it
    F = q.almost_sure_some & ~ind.goal
    if True:  # the best case (the worst case's sweeps give up on these chains: stiff)
        FF, mx = F, False
        out = np.where(ind.goal, 0.0, np.inf)
        out[FF] = 0.0
        base, i0 = _kernels.topological_solve(induce(task, uniform(task)), FF, 1.0, out,
                                              maximize=mx, stop=1e-10, budget=10**7,
                                              max_sweeps=10**6)
        got, i1 = _kernels.topological_solve(induce(task, uniform(task)), FF, 1.0, out,
                                             maximize=mx, stop=1e-10, budget=10**7,
                                             max_sweeps=10**6,
                                             initial=np.maximum(d, 0).astype(float), key=d)
        assert i0["stiff"] == i1["stiff"] == 0  # (fewer sweeps on these chains or not)
        np.testing.assert_allclose(got[FF], base[FF], rtol=1e-9)
    from jostle.analysis._kernels_graph import _components

    _, order, cp = _components(ind, F.copy(), _kernels._cached_arrays(ind), d)
    _, plain, cp2 = _components(induce(task, uniform(task)), F.copy(),
                                         _kernels._cached_arrays(ind))
    np.testing.assert_array_equal(cp, cp2)
    for a, b in itertools.pairwise(cp):
        seg, ref = order[a:b], plain[a:b]
        assert sorted(seg) == sorted(ref)
        np.testing.assert_array_equal(seg, ref[np.argsort(d[ref], kind="stable")])


def test_sweeps_judge_their_budget_only_after_24_sweeps() -> None:
    # the fair gambler's ruin (400 inner states) contracts by about 1 - 1/n^2 per sweep: far
    # beyond the sweep budget, so the component goes to the stiff solver, but only once 24
    # sweeps have shown their rate (a steady rate may first be extrapolated: cdrive.10's Pmax
    # component of 944 states, judged at sweep 17, predicted 108-126 sweeps and converged in
    # 31; policy iteration had cost twice those sweeps)
    from _shapes import gamblers_ruin

    from jostle.analysis import _kernels

    task = gamblers_ruin(400)
    ind = induce(task, uniform(task))
    F = np.zeros(402, dtype=bool)
    F[1:401] = True
    outside = np.zeros(402)
    outside[0] = 1.0
    handed: list[int] = []

    def stiff(states: np.ndarray, v: np.ndarray) -> np.ndarray:
        handed.append(len(states))
        x = np.asarray(v, dtype=np.float64).copy()
        x[1:401] = (401 - np.arange(1, 401)) / 401  # the closed form P_i = (n + 1 - i)/(n + 1)
        return x

    v, info = _kernels.topological_solve(ind, F, 0.0, outside, maximize=False, big="none",
                                         stop=1e-12, stiff=stiff)
    assert handed == [400]
    assert info["sweeps"] == 25 and info["stiff"] == 1
    np.testing.assert_allclose(v[1:401], (401 - np.arange(1, 401)) / 401, rtol=0, atol=1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_self_loop_states_alone_are_solved_exactly(seed: int) -> None:
    # a state alone in its component with a self-loop (simple model: one action, the rows the
    # adversary's) is solved in one step, best_r (1 + R_r) / (1 - S_r)
    # (_kernels_bellman._loop_state), with rows that stay put skipped by the best case
    # and left to the sweeps by the worst; the values are the exact engine's (rational policy
    # iteration), within the certified gap, and the sweeps count none for those states
    pytest.importorskip("numba")
    rng = np.random.default_rng(seed)
    n = 40

    def rows_at(s: int) -> list[tuple[list[int], np.ndarray]]:
        rows = []
        for c in range(int(rng.integers(1, 4))):
            if c == 2 and seed % 2 == 0:  # a row that stays put
                rows.append(([s], np.ones(1)))
            else:
                nxt = sorted({s, int(rng.integers(0, s)), s - 1})
                rows.append((nxt, rng.random(len(nxt)) + 0.05))
        return rows

    task = _one_action_task("loops", n, rows_at)
    ind = induce(task, uniform(task))
    assert _kernels._simple(ind)
    _kernels.warm()
    for adversary in ("best", "worst"):
        got = expected_steps(ind, adversary=adversary, tol=1e-9)
        exact = expected_steps(ind, adversary=adversary, exact=True)
        want = np.array([float(x) if x is not None else np.inf for x in exact.exact])
        fin = np.isfinite(want)
        # (the worst case with rows that stay put is infinite everywhere: qualitative)
        assert ("topological" in got.method) == bool(fin[1:].any())
        np.testing.assert_array_equal(np.isfinite(got.values), fin)
        np.testing.assert_allclose(got.values[fin], want[fin], rtol=1e-9, atol=0)
        assert bool((got.lower[fin] <= want[fin] * (1 + 1e-15)).all())
        assert bool((got.upper[fin] >= want[fin] * (1 - 1e-15)).all())
    # the best case's components are the states with their loops alone: no sweep at all
    v, info = _kernels.topological_solve(ind, ~task.goal, 1.0, np.zeros(n), maximize=False,
                                         stop=1e-12)
    assert info["sweeps"] == 0 and info["components"] == n - 1
    np.testing.assert_allclose(v[1:], expected_steps(ind, adversary="best",
                                                     exact=True).values[1:], rtol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_self_loop_states_alone_min_over_actions_max_over_rows(seed: int) -> None:
    # the planner's arrays (a robot minimising over actions, each one pair, against an
    # adversary maximising over its rows; _kernels_bellman._loop_state): an action with a row
    # that stays put is infinite and never chosen, the others' best is min_a max_r
    # (1 + R_r) / (1 - S_r); against plain value iteration from 0 (5 000 Jacobi steps, the
    # least fixed point), with no sweep taken
    pytest.importorskip("numba")
    rng = np.random.default_rng(seed)
    n = 30
    sc_ptr, w_idx, pair_ptr, row_ptr, succ, prob = [0], [], [0], [0], [], []
    for s in range(n):
        if s == 0:  # the goal: one action, one row staying (outside F)
            acts = [[[(0, 1.0)]]]
        else:
            acts = []
            for a in range(int(rng.integers(1, 3))):
                rows = []
                for r in range(int(rng.integers(1, 4))):
                    if a == 1 and r == 0 and seed % 2 == 0:
                        rows.append([(s, 1.0)])  # stays put: this action is infinite
                        continue
                    nxt = sorted({s, int(rng.integers(0, s)), s - 1})
                    w = rng.random(len(nxt)) + 0.05
                    rows.append(list(zip(nxt, w / w.sum())))
                acts.append(rows)
        for rows in acts:
            w_idx.append(len(pair_ptr) - 1)
            for row in rows:
                for t, p in row:
                    succ.append(t)
                    prob.append(p)
                row_ptr.append(len(succ))
            pair_ptr.append(len(row_ptr) - 1)
        sc_ptr.append(len(w_idx))
    ro = _kernels.ro
    arrays = (ro(sc_ptr, np.int64), ro(np.arange(len(w_idx) + 1), np.int64),
              ro(w_idx, np.int64), ro(np.ones(len(w_idx)), np.float64),
              ro(pair_ptr, np.int64), ro(row_ptr, np.int64), ro(succ, np.int64),
              ro(prob, np.float64))
    F = np.arange(n) > 0
    v, info = _kernels.topological_solve(None, F, 1.0, np.zeros(n), maximize=False,
                                         row_max=True, stop=1e-12, arrays=arrays)
    assert info["sweeps"] == 0 and info["components"] == n - 1
    ref = np.zeros(n)
    for _ in range(5000):
        new = np.zeros(n)
        for s in range(1, n):
            best = np.inf
            for c in range(sc_ptr[s], sc_ptr[s + 1]):
                p = w_idx[c]
                worst = max(sum(prob[k] * ref[succ[k]] for k in range(row_ptr[r], row_ptr[r + 1]))
                            for r in range(pair_ptr[p], pair_ptr[p + 1]))
                best = min(best, 1.0 + worst)
            new[s] = best
        ref = new
    np.testing.assert_allclose(v[1:], ref[1:], rtol=1e-9)
