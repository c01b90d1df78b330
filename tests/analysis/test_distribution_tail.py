"""Time to success on long horizons (issue 12 item 7): the work budget and the geometric tail.

Golden values: the first-passage distribution of a lazy birth-death walk absorbed at both ends
(gambler's ruin with a hold), whose transient matrix is similar to a symmetric tridiagonal one
with known eigenpairs (Feller, vol. I, §XIV.5): with ``rho = sqrt(p/q)``,
``S_k(t) = rho^-k sum_nu phi_nu(k) lambda_nu^t sum_j phi_nu(j) rho^j``, ``lambda_nu = r +
2 sqrt(pq) cos(pi nu / M)``, ``phi_nu(j) = sqrt(2/M) sin(pi nu j / M)``; and the plain recursion
(a budget large enough to reach the tail tolerance) on smaller corridors.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.sparse as sp
from _shapes import task_of

from jostle.analysis import analyze
from jostle.analysis.distribution import TAIL_MEAN_RTOL, attractor_chain, time_to_success
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.strategy import uniform


def lazy_ruin(M: int, p: float, q: float, start: int):
    """States 0..M, goal {0, M}; inner j moves up w.p. p, down w.p. q, holds w.p. 1 - p - q."""
    r = 1.0 - p - q
    j = np.arange(1, M)
    s = np.repeat(j, 3)
    t = np.stack([j + 1, j - 1, j], axis=1).ravel()
    pr = np.tile([p, q, r], M - 1)
    z = np.zeros(len(s), dtype=np.int64)
    goal = np.zeros(M + 1, dtype=bool)
    goal[[0, M]] = True
    st = np.zeros(M + 1, dtype=bool)
    st[start] = True
    return task_of(f"lazy-ruin-{M}", M + 1, (s, z, z, t, pr), goal, st)


def ruin_survival(M: int, p: float, q: float, k: int, t: np.ndarray) -> np.ndarray:
    """Closed-form S_k(t) = P_k[T > t] of :func:`lazy_ruin` (module docstring)."""
    r = 1.0 - p - q
    rho = math.sqrt(p / q)
    nu = np.arange(1, M)
    j = np.arange(1, M)
    lam = r + 2 * math.sqrt(p * q) * np.cos(np.pi * nu / M)
    phi = np.sqrt(2.0 / M) * np.sin(np.pi * np.outer(nu, j) / M)  # phi[nu, j]
    coef = rho ** -k * phi[:, k - 1] * (phi @ rho ** j.astype(float))
    t = np.asarray(t, dtype=np.float64)
    return (coef[None, :] * lam[None, :] ** t[:, None]).sum(axis=1)


def first_at_most(surv, level: float, hi: int) -> int:
    """Smallest integer t in [0, hi] with surv(t) <= level (surv decreasing), by bisection."""
    lo = 0
    while lo < hi:
        mid = (lo + hi) // 2
        if surv(mid) <= level:
            hi = mid
        else:
            lo = mid + 1
    return lo


M, P, Q, K0 = 80, 0.36, 0.34, 40  # E = 1631 steps, a mild drift up; tail time 1/(1 - lambda_1) ~ 1.3e3


@pytest.fixture(scope="module")
def ruin():
    ind = induce(t := lazy_ruin(M, P, Q, K0), uniform(t))
    return ind, analyze(ind)


def test_exact_curve_matches_closed_form(ruin) -> None:
    _, a = ruin
    d = a.time_to_success(horizon=3000)
    want = 1.0 - ruin_survival(M, P, Q, K0, np.arange(3001))
    np.testing.assert_allclose(d.cdf, want, atol=1e-12)
    assert d.tail_model is None


def test_tail_model_against_closed_form(ruin) -> None:
    ind, a = ruin
    # a budget of about 460 steps: the exact curve stops before the bulk (median 1278)
    d = time_to_success(ind, adversary=a.adversary, max_work=400 * 5_000)
    tm = d.tail_model
    assert tm is not None and d.horizon < 500 and d.tail > 0.9
    lam1 = 1 - P - Q + 2 * math.sqrt(P * Q) * math.cos(math.pi / M)
    lo, hi = tm.decay_bounds
    assert lo <= 1 - lam1 <= hi and hi - lo <= 1e-6 * lo
    assert tm.consistent and tm.mean_gap < TAIL_MEAN_RTOL
    # the certified bounds hold at every t, the estimate is accurate where the Perron mode rules
    t = np.arange(0, 60_000, 7)
    exact = ruin_survival(M, P, Q, K0, d.horizon + t)
    low, up = tm.survival_bounds(t)
    assert np.all(low <= exact * (1 + 1e-9)) and np.all(exact <= up * (1 + 1e-9))
    est = tm.survival_estimate(t)
    far = (exact > 1e-250) & (t >= 3000)
    np.testing.assert_allclose(est[far], exact[far], rtol=1e-6)
    # quantiles: the estimate equals the closed form's but near the median (where the second
    # mode still counts), and the closed form's lies in the certified interval
    for qq in (0.5, 0.9, 0.95, 0.99, 0.999999):
        want = first_at_most(lambda s: ruin_survival(M, P, Q, K0, [s])[0], 1 - qq, 10**6)
        lo_q, hi_q = d.quantile_bounds(qq)
        assert lo_q <= want <= hi_q, qq
        assert abs(d.quantile(qq) - want) <= (0 if qq >= 0.9 else 3), (qq, d.quantile(qq), want)
    dd = d.to_dict()
    assert dd["tail_model"]["consistent"] is True and len(dd["cdf"]) == d.horizon + 1
    assert dd["median_bounds"] == list(d.quantile_bounds(0.5))


def test_inconsistent_tail_is_flagged_and_bounds_hold() -> None:
    # a start near the upper end: at the budget's horizon the second mode still matters, the
    # one-mode estimate misses the exact moments, says so, and the certified intervals hold
    m, p, q, k = 120, 0.36, 0.34, 100
    ind = induce(t := lazy_ruin(m, p, q, k), uniform(t))
    d = time_to_success(ind, max_work=200 * 5_000)
    tm = d.tail_model
    assert tm is not None and not tm.consistent and tm.mean_gap > 0.1
    for qq in (0.5, 0.95, 0.99):
        want = first_at_most(lambda s: ruin_survival(m, p, q, k, [s])[0], 1 - qq, 10**6)
        assert d.quantile(qq) == math.inf  # not determined beyond the horizon
        lo_q, hi_q = d.quantile_bounds(qq)
        assert d.horizon < lo_q <= want <= hi_q < math.inf
    t = np.arange(0, 30_000, 11)
    exact = ruin_survival(m, p, q, k, d.horizon + t)
    low, up = tm.survival_bounds(t)
    assert np.all(low <= exact * (1 + 1e-9)) and np.all(exact <= up * (1 + 1e-9))


def corridor_task(n: int, p: float):
    """States 0..n-1, goal 0, start n-1: i -> i-1 w.p. p, i+1 w.p. 1-p (hold at n-1)."""
    i = np.arange(1, n)
    up = np.minimum(i + 1, n - 1)
    s = np.repeat(i, 2)
    t = np.stack([i - 1, up], axis=1).ravel()
    pr = np.tile([p, 1 - p], n - 1)
    z = np.zeros(len(s), dtype=np.int64)
    goal = np.zeros(n, dtype=bool)
    goal[0] = True
    st = np.zeros(n, dtype=bool)
    st[n - 1] = True
    from jostle.model import Task, from_coo

    model = from_coo(n, 1, s, z, z, t, pr, state_names=[f"s{k}" for k in range(n)],
                     action_names=["a0"], sum_duplicates=True)
    return Task(f"corridor-{n}", model, goal, st)


@pytest.mark.parametrize("n", [40, 61])
def test_drift_free_tail_against_plain_recursion(n: int) -> None:
    ind = induce(t := corridor_task(n, 0.5), uniform(t))
    a = analyze(ind)
    # the plain recursion: a budget that reaches the tail tolerance
    full = time_to_success(ind, adversary=a.adversary, max_work=10**12, max_horizon=10**6)
    assert full.tail <= 1e-9 and full.tail_model is None
    assert a.worst.start == pytest.approx((n - 1) * n, rel=1e-12)  # E = m (m + 1), m = n - 1
    short = time_to_success(ind, adversary=a.adversary, max_work=150 * 4_200)
    tm = short.tail_model
    assert tm is not None and short.horizon < 200 and tm.consistent
    np.testing.assert_array_equal(short.cdf, full.cdf[:short.horizon + 1])
    t = np.arange(0, full.horizon - short.horizon + 1)
    exact = 1.0 - full.cdf[short.horizon:]
    low, up = tm.survival_bounds(t)
    assert np.all(low <= exact + 1e-12) and np.all(exact <= up + 1e-12)
    for qq in (0.5, 0.75, 0.95, 0.99):
        want = full.quantile(qq)
        lo_q, hi_q = short.quantile_bounds(qq)
        assert lo_q <= want <= hi_q
        assert abs(short.quantile(qq) - want) <= max(2.0, 1e-3 * want), (qq, short.quantile(qq), want)


def test_drift_tail_is_flagged_and_bounds_hold() -> None:
    # drifting to the goal, the Perron mode shows only far in the tail: the geometric model
    # cannot describe the bulk, says so, and the certified intervals still hold
    n = 1500
    ind = induce(t := corridor_task(n, 0.6), uniform(t))
    a = analyze(ind)
    full = time_to_success(ind, adversary=a.adversary, max_work=10**12, max_horizon=10**6)
    assert full.tail <= 1e-9
    short = time_to_success(ind, adversary=a.adversary, max_work=300 * 10_000)
    tm = short.tail_model
    assert tm is not None and not tm.consistent and tm.mean_gap > 0.1
    for qq in (0.05, 0.5, 0.95):
        want = full.quantile(qq)
        assert short.quantile(qq) == math.inf  # not determined beyond the horizon
        lo_q, hi_q = short.quantile_bounds(qq)
        assert lo_q <= want <= hi_q and hi_q - lo_q < 0.3 * want  # Cantelli, from exact moments
    lam1 = 2 * math.sqrt(0.6 * 0.4) * math.cos(math.pi / (2 * n))  # about the Perron root
    lo, hi = tm.decay_bounds
    assert lo <= 1 - lam1 + 1e-3 and hi >= 1 - lam1 - 1e-3


def _attractor_reference(P: sp.csr_array, goal: np.ndarray) -> np.ndarray:
    n = len(goal)
    succ = [set(P.indices[P.indptr[i]:P.indptr[i + 1]]) for i in range(n)]
    pos = goal.copy()
    changed = True
    while changed:
        changed = False
        for i in range(n):
            if not pos[i] and any(pos[j] for j in succ[i]):
                pos[i] = changed = True
    bad = ~pos
    changed = True
    while changed:
        changed = False
        for i in range(n):
            if not bad[i] and not goal[i] and any(bad[j] for j in succ[i]):
                bad[i] = changed = True
    return ~bad


def test_attractor_chain_against_reference() -> None:
    rng = np.random.default_rng(20261217)
    for _ in range(60):
        n = int(rng.integers(1, 30))
        dens = float(rng.uniform(0.02, 0.3))
        A = sp.random_array((n, n), density=dens, rng=rng, format="csr")
        A = sp.csr_array(A + sp.eye_array(n) * 0.01)
        A = sp.csr_array(A.multiply(1.0 / A.sum(axis=1)[:, None]))
        goal = rng.random(n) < 0.2
        np.testing.assert_array_equal(attractor_chain(A, goal), _attractor_reference(A, goal))


def test_budget_options_are_validated(ruin) -> None:
    ind, a = ruin
    with pytest.raises(ParameterError, match=re.escape("tail_tol=nan: expected a finite number")):
        time_to_success(ind, tail_tol=float("nan"))
    with pytest.raises(ParameterError, match=re.escape("max_work=0: expected an integer >= 1")):
        time_to_success(ind, max_work=0)
    with pytest.raises(ParameterError, match=re.escape("horizon=10000000000000: would process")):
        a.time_to_success(horizon=10**13)


def test_reach_probability_and_infinite_quantiles() -> None:
    # the fair gambler's ruin with an absorbing ruin: from i the goal 0 is reached with
    # probability (n + 1 - i)/(n + 1); quantiles above it are infinite, below it determined
    from _shapes import gamblers_ruin

    n = 9
    ind = induce(t := gamblers_ruin(n), uniform(t))
    for i in (1, 5, 9):
        d = time_to_success(ind, start=f"s{i}", horizon=2000)
        assert d.mean == math.inf and d.tail_model is None
        p = (n + 1 - i) / (n + 1)
        assert d.reach == pytest.approx(p, abs=1e-12)
        assert d.cdf[-1] == pytest.approx(p, abs=1e-9)  # the curve tends to it
        assert d.quantile(p + 0.01) == math.inf and d.quantile_bounds(p + 0.01) == (math.inf,) * 2
        assert math.isfinite(d.quantile(p - 0.01))
    short = time_to_success(ind, start="s9", horizon=3)  # s9 needs 9 steps: nothing yet
    assert short.quantile(0.05) == math.inf and short.quantile_bounds(0.05) == (4.0, math.inf)
