"""Pmin and Pmax bounds in one pass where the uncertain set has no cycle (issue 11).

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
from jostle.analysis import _kernels_cert, _topo
from jostle.analysis.expected import reach_probability
from jostle.analysis.qualitative import qualitative
from jostle.induced import induce
from jostle.io.convert import task_from_dict
from jostle.strategy import uniform


def _lazy_dag(n: int, seed: int) -> tuple[Any, list[list[list[tuple[int, float]]]]]:
    """States 0 (goal) and 1 (a trap); each state i >= 2 has two adversary rows to 1-2 states
    below it and, on some rows, a self-loop; returns the task and its rows (dyadic
    probabilities)."""
    rng = np.random.default_rng(seed)
    rows: list[list[list[tuple[int, float]]]] = [[[(0, 1.0)]], [[(1, 1.0)]]]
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
    task = task_of(f"lazy-dag-{n}", n, (np.array(S), z, np.array(C), np.array(T),
                                          np.array(P)), goal, start)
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
            got = _kernels_cert.acyclic_bracket(ind, F, one.astype(float),
                                                maximize=adversary == "best")
            if got is None:
                continue
            lower, upper, _, _ = got
            x = reach_probability(ind, adversary=adversary, exact=True).exact
            assert x is not None
            for i in np.flatnonzero(F):
                assert Fraction(float(lower[i])) <= x[i] <= Fraction(float(upper[i]))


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
