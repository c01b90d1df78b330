"""Ambiguity sets: the sorting solution of the inner problem against brute-force vertex enumeration."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from jostle.errors import ModelValidationError
from jostle.model.ambiguity import IntervalSet, L1BallSet, row_expectation


def _interval_vertices(lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """Every vertex of {l <= p <= u, sum p = 1}: all but one coordinate at a bound (brute force)."""
    k = len(lo)
    out = []
    for free in range(k):
        others = [i for i in range(k) if i != free]
        for bits in itertools.product((0, 1), repeat=k - 1):
            p = np.empty(k)
            for i, b in zip(others, bits, strict=True):
                p[i] = hi[i] if b else lo[i]
            p[free] = 1.0 - p[others].sum()
            if lo[free] - 1e-12 <= p[free] <= hi[free] + 1e-12:
                out.append(p)
    return out


def _l1_vertices(c: np.ndarray, r: float) -> list[np.ndarray]:
    """Vertices of {p >= 0, sum p = 1, sum s_i (p_i - c_i) <= r for all signs s}: k-1 active
    inequalities plus the equality, solved and kept when feasible (brute force)."""
    k = len(c)
    rows, rhs = [], []
    for i in range(k):
        e = np.zeros(k)
        e[i] = -1.0
        rows.append(e)
        rhs.append(0.0)
    for s in itertools.product((-1.0, 1.0), repeat=k):
        sv = np.array(s)
        rows.append(sv)
        rhs.append(r + sv @ c)
    A, b = np.array(rows), np.array(rhs)
    out = []
    for act in itertools.combinations(range(len(A)), k - 1):
        M = np.vstack([A[list(act)], np.ones(k)])
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        p = np.linalg.solve(M, np.append(b[list(act)], 1.0))
        if (A @ p <= b + 1e-9).all():
            out.append(p)
    return out


def _random_intervals(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray]:
    while True:
        a = rng.uniform(0, 1, k) * rng.integers(0, 2, k)
        w = rng.uniform(0, 0.6, k) * rng.integers(0, 2, k)
        lo, hi = np.minimum(a, 1) * 0.5, np.minimum(a * 0.5 + w, 1)
        if lo.sum() <= 1 <= hi.sum():
            return lo, hi


@pytest.mark.parametrize("maximize", [True, False])
def test_interval_extreme_matches_vertex_enumeration(maximize: bool) -> None:
    rng = np.random.default_rng(17)
    sizes = rng.integers(1, 6, 60)
    los, his, vals = [], [], []
    for k in sizes:
        lo, hi = _random_intervals(rng, int(k))
        los.append(lo)
        his.append(hi)
        vals.append(rng.choice([0.0, 1.0, 2.5, 7.0], int(k)))  # ties included
    n = int(sizes.max())
    row_ptr = np.concatenate([[0], np.cumsum(sizes)])
    succ = np.concatenate([np.arange(k) for k in sizes])
    # one value vector per row would need distinct states: use a state per (row, entry)
    succ_flat = np.arange(row_ptr[-1])
    v = np.concatenate(vals)
    s = IntervalSet(int(row_ptr[-1]), row_ptr, succ_flat, np.concatenate(los), np.concatenate(his))
    p = s.extreme(v, maximize=maximize)
    got = row_expectation(s, p, v)
    assert n >= 1 and len(succ) == len(succ_flat)
    for r, (lo, hi, vv) in enumerate(zip(los, his, vals, strict=True)):
        verts = _interval_vertices(lo, hi)
        best = max(q @ vv for q in verts) if maximize else min(q @ vv for q in verts)
        assert got[r] == pytest.approx(best, abs=1e-12)
        pr = p[row_ptr[r]:row_ptr[r + 1]]
        assert pr.sum() == pytest.approx(1.0, abs=1e-12)
        assert (pr >= lo - 1e-15).all() and (pr <= hi + 1e-15).all()


@pytest.mark.parametrize("maximize", [True, False])
def test_l1_extreme_matches_vertex_enumeration(maximize: bool) -> None:
    rng = np.random.default_rng(5)
    sizes = rng.integers(1, 5, 40)
    cs, vals = [], []
    for k in sizes:
        c = rng.dirichlet(np.ones(int(k))) * rng.integers(0, 2, int(k))
        if c.sum() == 0:
            c[0] = 1.0
        cs.append(c / c.sum())
        vals.append(rng.choice([0.0, 1.0, 3.0, 4.5], int(k)))
    radius = rng.choice([0.0, 0.1, 0.5, 1.3, 2.5], len(sizes))
    row_ptr = np.concatenate([[0], np.cumsum(sizes)])
    succ = np.arange(row_ptr[-1])
    v = np.concatenate(vals)
    b = L1BallSet(int(row_ptr[-1]), row_ptr, succ, np.concatenate(cs), radius)
    p = b.extreme(v, maximize=maximize)
    got = row_expectation(b, p, v)
    for r, (c, vv) in enumerate(zip(cs, vals, strict=True)):
        verts = _l1_vertices(c, float(radius[r]))
        best = max(q @ vv for q in verts) if maximize else min(q @ vv for q in verts)
        assert got[r] == pytest.approx(best, abs=1e-9)
        pr = p[row_ptr[r]:row_ptr[r + 1]]
        assert np.abs(pr - c).sum() <= radius[r] + 1e-12
        assert (pr >= 0).all() and pr.sum() == pytest.approx(1.0, abs=1e-12)


def test_inf_values_get_no_mass_when_avoidable() -> None:
    s = IntervalSet(3, [0, 3], [0, 1, 2], [0.0, 0.2, 0.0], [0.5, 1.0, 0.7])
    v = np.array([np.inf, 1.0, 2.0])
    p = s.extreme(v, maximize=False)
    assert p.tolist() == pytest.approx([0.0, 1.0, 0.0])
    assert row_expectation(s, p, v)[0] == pytest.approx(1.0)
    assert row_expectation(s, s.extreme(v, maximize=True), v)[0] == np.inf


def test_tightened_bounds_and_feasibility() -> None:
    s = IntervalSet(3, [0, 3], [0, 1, 2], [0.5, 0.0, 0.1], [0.9, 0.2, 0.4])
    lo, hi = s.tight
    assert lo.tolist() == pytest.approx([0.5, 0.0, 0.1])
    assert hi.tolist() == pytest.approx([0.9, 0.2, 0.4])
    s2 = IntervalSet(2, [0, 2], [0, 1], [0.0, 0.3], [1.0, 1.0])
    assert s2.tight[1].tolist() == pytest.approx([0.7, 1.0])
    assert s.feasible_within(np.array([True, False, True])).tolist() == [True]
    assert s.feasible_within(np.array([False, True, True])).tolist() == [False]
    assert s.possible_within(np.array([True, False, True])).tolist() == [True, False, True]


@pytest.mark.parametrize(("lo", "hi", "msg"), [
    ([0.6, 0.6], [0.7, 0.7], "row 0: lower bounds sum to 1.2; expected at most 1 (empty set)"),
    ([0.1, 0.1], [0.3, 0.4], "row 0: upper bounds sum to 0.7; expected at least 1 (empty set)"),
    ([0.5, 0.0], [0.4, 1.0], "interval [0.5, 0.4] of row 0, successor 0: lower exceeds upper"),
    ([-0.1, 0.0], [0.4, 1.0], "lower bound -0.1 of row 0, successor 0; expected a number in [0, 1]"),
])
def test_infeasible_sets_raise_one_line(lo: list[float], hi: list[float], msg: str) -> None:
    with pytest.raises(ModelValidationError, match=re.escape(msg)):
        IntervalSet(2, [0, 2], [0, 1], lo, hi)


def test_l1_validation() -> None:
    with pytest.raises(ModelValidationError, match=re.escape("row 0: center sums to 0.9; expected 1")):
        L1BallSet(2, [0, 2], [0, 1], [0.5, 0.4], [0.1])
    with pytest.raises(ModelValidationError, match="radius"):
        L1BallSet(2, [0, 2], [0, 1], [0.5, 0.5], [-0.1])
