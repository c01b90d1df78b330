"""Pmin, Pmax and expected-steps bounds in one pass where the set solved has no cycle (issue 11).

:func:`jostle.analysis._kernels_cert.acyclic_bracket` takes the Bellman operator once, in
topological order, on the successors' lower and upper bounds, widened by the rounding error
of each value.  Golden values: exact rational back-substitution written out here (a self-loop
with mass ``S`` solved as ``q / (1 - S)``, the adversary's best row), and the exact engine
(``exact=True``) on random tasks from the catalogue; every bound must hold exactly.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

pytest.importorskip("numba")

from _shapes import task_of

from catalogue import task_dicts
from jostle.analysis import _kernels, _kernels_cert, _topo
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.analysis.qualitative import qualitative
from jostle.induced import induce
from jostle.io.convert import task_from_dict
from jostle.planning.optimal import plan_min_expected
from jostle.strategy import uniform


def _lazy_dag(n: int, seed: int, actions: bool = False, trap: bool = True
              ) -> tuple[Any, list[list[list[tuple[int, float]]]]]:
    """States 0 (goal) and 1 (a trap; without ``trap`` a step to the goal); each state
    i >= 2 has two adversary rows to 1-2 states below it and, on some rows, a self-loop;
    returns the task and its rows (dyadic probabilities).  With ``actions`` the two rows are
    the robot's two actions instead."""
    rng = np.random.default_rng(seed)
    rows: list[list[list[tuple[int, float]]]] = [[[(0, 1.0)]], [[(1 if trap else 0, 1.0)]]]
    for i in range(2, n):
        mine = []
        for _ in range(2):
            a, b = rng.integers(0, i, 2)
            # dyadic probabilities: every row sums to 1 exactly in binary, so the exact values
            # of the float model are the qualitative sets' too
            stay = float(rng.choice([0.0, 0.25, 0.875]))
            pa = int(rng.integers(13, 52)) / 64 * (1 - stay)
            row = [(int(a), pa), (int(b), 1 - stay - pa)] if a != b else [(int(a), 1 - stay)]
            if stay:
                row.append((i, stay))
            mine.append(row)
        rows.append(mine)
    S, C, T, P = [], [], [], []
    for i, mine in enumerate(rows):
        for c, row in enumerate(mine):
            for t, p in row:
                S.append(i)
                C.append(c)
                T.append(t)
                P.append(p)
    goal = np.zeros(n, dtype=bool)
    goal[0] = True
    start = np.zeros(n, dtype=bool)
    start[n - 1] = True
    z = np.zeros(len(S), dtype=np.int64)
    a, c = (np.array(C), z) if actions else (z, np.array(C))
    task = task_of(f"lazy-dag-{n}", n, (np.array(S), a, c, np.array(T), np.array(P)), goal,
                   start, n_actions=2 if actions else 1)
    return task, rows


def _exact(rows: list[list[list[tuple[int, float]]]], best: bool) -> list[Fraction]:
    """Exact Pmin (Pmax with ``best``) by back-substitution in index order."""
    x = [Fraction(1), Fraction(0)]
    for i in range(2, len(rows)):
        vals = []
        for row in rows[i]:
            q = sum((Fraction(p) * x[t] for t, p in row if t != i), Fraction(0))
            s = sum((Fraction(p) for t, p in row if t == i), Fraction(0))
            vals.append(q / (1 - s))
        x.append(max(vals) if best else min(vals))
    return x


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_lazy_dag_bounds_hold_exactly(seed: int, adversary: str) -> None:
    task, rows = _lazy_dag(400, seed)
    gold = _exact(rows, adversary == "best")
    r = reach_probability(induce(task, uniform(task)), adversary=adversary, tol=1e-9,
                          relative=True)
    assert "interval bounds (acyclic, one pass)" in r.method
    for i, g in enumerate(gold):
        assert Fraction(float(r.lower[i])) <= g <= Fraction(float(r.upper[i])), i
    pos = np.array([float(g) for g in gold]) > 0
    assert (r.upper[pos] - r.lower[pos] <= 1e-9 * r.lower[pos]).all()
    # the bounds are rounding-tight: 400 levels of a few ulps each
    assert float(np.max((r.upper - r.lower)[pos] / r.lower[pos])) < 1e-11
    assert np.abs(r.values - np.array([float(g) for g in gold])).max() < 1e-13
    # the adversary the pass records (best rows on the lower bound) attains the value on the
    # states it solves (0 < value < 1; the qualitative sets decide the others)
    m = task.model
    for i in range(2, len(rows)):
        if not 0 < gold[i] < 1:
            continue
        r_loc = int(r.policy.row_choice[i] - m.pair_ptr[i])
        row = rows[i][r_loc]
        q = sum((Fraction(p) * gold[t] for t, p in row if t != i), Fraction(0))
        stay = sum((Fraction(p) for t, p in row if t == i), Fraction(0))
        assert abs(float(q / (1 - stay) - gold[i])) <= 1e-12, i


def _exact_steps(rows: list[list[list[tuple[int, float]]]], best: bool) -> list[Fraction | None]:
    """Exact expected steps (None: infinite) against the best (worst) adversary by
    back-substitution in index order: a row's own fixed point ``(1 + q) / (1 - S)``."""
    x: list[Fraction | None] = [Fraction(0), None if rows[1][0][0][0] == 1 else Fraction(1)]
    for i in range(2, len(rows)):
        vals: list[Fraction | None] = []
        for row in rows[i]:
            if any(x[t] is None for t, _ in row if t != i):
                vals.append(None)
                continue
            q = sum((Fraction(p) * x[t] for t, p in row if t != i), Fraction(0))  # type: ignore[misc]
            stay = sum((Fraction(p) for t, p in row if t == i), Fraction(0))
            vals.append((1 + q) / (1 - stay))
        fin = [v for v in vals if v is not None]
        if best:
            x.append(min(fin) if fin else None)
        else:
            x.append(None if len(fin) < len(vals) else max(fin))
    return x


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_lazy_dag_expected_steps_bounds_hold_exactly(seed: int, adversary: str) -> None:
    # expected steps on the same DAGs: the one pass with a cost of 1 per step (no sweep, no
    # greedy pass), every bound exact against rational back-substitution, the recorded
    # adversary attaining the value, the reported residual bounding the returned values' own
    # (without the trap: with it almost every state's value is infinite; infinite successors
    # are the random tasks' below)
    task, rows = _lazy_dag(400, seed, trap=False)
    gold = _exact_steps(rows, adversary == "best")
    ind = induce(task, uniform(task))
    r = expected_steps(ind, adversary=adversary, tol=1e-9)
    assert "interval bounds (acyclic, one pass)" in r.method, r.method
    fin = np.array([g is not None for g in gold])
    assert fin.all()
    assert np.isinf(r.values[~fin]).all() and np.isfinite(r.values[fin]).all()
    for i in np.flatnonzero(fin):
        assert Fraction(float(r.lower[i])) <= gold[i] <= Fraction(float(r.upper[i])), i
    g = np.array([float(x) if x is not None else np.inf for x in gold])
    assert float(np.max((r.upper[fin] - r.lower[fin]) / np.maximum(1.0, r.lower[fin]))) < 1e-11
    assert float(np.max(np.abs(r.values[fin] - g[fin]) / g[fin].clip(1.0))) < 1e-12
    m = task.model
    for i in range(2, len(rows)):
        if gold[i] is None:
            continue
        row = rows[i][int(r.policy.row_choice[i] - m.pair_ptr[i])]
        assert all(gold[t] is not None for t, _ in row if t != i), i
        q = sum((Fraction(p) * gold[t] for t, p in row if t != i), Fraction(0))  # type: ignore[misc]
        stay = sum((Fraction(p) for t, p in row if t == i), Fraction(0))
        assert abs(float((1 + q) / (1 - stay) / gold[i]) - 1.0) <= 1e-12, i  # type: ignore[operator]
    assert r.residual is not None
    dp, dm = r.residual
    F = fin & ~task.goal
    scale = float(r.values[F].max())
    assert 0.0 <= dp <= 1e-11 * scale and 0.0 <= dm <= 1e-11 * scale
    _, _, gp, gm, _ = _kernels.greedy_residual(ind, F, r.values, 1.0,
                                               maximize=adversary == "worst")
    assert gp <= dp + 1e-12 * scale and gm <= dm + 1e-12 * scale


def test_lazy_dag_plan_takes_the_one_pass() -> None:
    # the rows as the robot's actions: the optimal planner's expected steps (its best case on
    # the pooled rows) are the best case's back-substitution, and its residual is bounded
    task, rows = _lazy_dag(300, 5, actions=True)
    gold = _exact_steps(rows, True)
    plan = plan_min_expected(task, tol=1e-9)
    g = np.array([float(x) if x is not None else np.inf for x in gold])
    fin = np.isfinite(g)
    assert np.isinf(plan.values[~fin]).all()
    np.testing.assert_allclose(plan.values[fin], g[fin], rtol=1e-12)
    assert 0.0 <= plan.residual <= 1e-11 * float(g[fin].max())


def test_a_cycle_or_a_mixed_self_loop_is_refused() -> None:
    # 2 <-> 3 is a cycle: no bounds by one pass
    s = np.array([0, 1, 2, 2, 3, 3])
    t = np.array([0, 1, 3, 0, 2, 1])
    p = np.array([1.0, 1.0, 0.5, 0.5, 0.5, 0.5])
    z = np.zeros(6, dtype=np.int64)
    goal = np.array([True, False, False, False])
    task = task_of("cycle", 4, (s, z, z, t, p), goal, ~goal)
    ind = induce(task, uniform(task))
    F = np.array([False, False, True, True])
    assert _kernels_cert.acyclic_bracket(ind, F, goal.astype(float), maximize=False) is None
    r = reach_probability(ind, tol=1e-9)
    assert "acyclic" not in r.method
    assert r.values[2] == pytest.approx(2 / 3, abs=1e-9)
    assert r.values[3] == pytest.approx(1 / 3, abs=1e-9)


def _bounds_hold(ind: Any, F: np.ndarray, outside: np.ndarray, adversary: str, cost: float,
                 engine: Any) -> None:
    """Where the one pass bounds F (cost 0: Pmin or Pmax; 1: expected steps), each bound holds
    against the exact engine's rational value (``engine(..., exact=True)``)."""
    maximize = (adversary == "best") if cost == 0.0 else (adversary == "worst")
    got = _kernels_cert.acyclic_bracket(ind, F, outside, maximize=maximize, cost=cost)
    if got is None:
        return
    lower, upper, _, _, _ = got
    x = engine(ind, adversary=adversary, exact=True).exact
    assert x is not None
    for i in np.flatnonzero(F):
        assert x[i] is not None
        assert Fraction(float(lower[i])) <= x[i] <= Fraction(float(upper[i]))


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(task_dicts(max_non_goal=5, max_actions=3))
def test_bounds_contain_the_exact_values_on_random_tasks(doc: dict[str, Any]) -> None:
    # sensor choices, weighted pairs and adversary rows all occur: where the pass bounds F,
    # every bound holds against the exact engine's rational value
    task = task_from_dict(doc)
    for strat in [uniform(task), *task.strategies.values()]:
        ind = induce(task, strat)
        q = qualitative(ind)
        for adversary in ("worst", "best"):
            if adversary == "worst":
                one, F = q.almost_sure, q.positive & ~q.almost_sure
            else:
                one = q.almost_sure_some
                F = q.possible & ~one
            if not F.any():
                continue
            _bounds_hold(ind, F, one.astype(float), adversary, 0.0, reach_probability)
        # expected steps (a cost of 1 per step): the worst case on Pmin = 1, the best on
        # Pmax = 1, where a choice may lead to an infinite value off F
        for adversary in ("worst", "best"):
            fin = q.almost_sure if adversary == "worst" else q.almost_sure_some
            F = fin & ~ind.goal
            if not F.any():
                continue
            outside = np.where(ind.goal, 0.0, np.inf)
            outside[F] = 0.0
            _bounds_hold(ind, F, outside, adversary, 1.0, expected_steps)


def test_an_end_component_without_a_cycle_goes_to_the_general_pmax() -> None:
    # state 2: row 0 to the goal or the trap (1/2 each), row 1 stays put for sure: {2} is an
    # end component of the maybe set, which has no cycle; the one-pass bounds refuse it (the
    # state's own fixed point is not unique) and Pmax = 1/2 comes from the end-component engine
    s = np.array([0, 1, 2, 2, 2])
    c = np.array([0, 0, 0, 0, 1])
    t = np.array([0, 1, 0, 1, 2])
    p = np.array([1.0, 1.0, 0.5, 0.5, 1.0])
    z = np.zeros(5, dtype=np.int64)
    goal = np.array([True, False, False])
    task = task_of("stay", 3, (s, z, c, t, p), goal, ~goal)
    ind = induce(task, uniform(task))
    assert _topo.acyclic_reach(ind, np.array([False, False, True]), goal.astype(float),
                               tol=1e-9, maximize=True, relative=False) is None
    r = reach_probability(ind, adversary="best", tol=1e-9)
    assert "acyclic" not in r.method
    assert r.values[2] == pytest.approx(0.5, abs=1e-12)
    assert r.lower[2] <= 0.5 <= r.upper[2]
