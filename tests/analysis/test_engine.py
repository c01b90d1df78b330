"""Regression tests of the engine on shapes it was not tuned on (issue 11 items 3-5).

Each test holds a value against an independent golden one (closed form or exact fraction) and a
wall-clock budget that the old engine missed by a wide margin, so a slow engine fails them.
"""

from __future__ import annotations

import re
import time
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from _shapes import corridor, corridor_closed_form, gamblers_ruin, random_dag, task_of

import jostle.analysis.expected as ex
from jostle.analysis._policy import Evaluator, policy_iteration
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel, induce
from jostle.strategy import uniform


def _uniform(task: Any) -> InducedModel:
    return induce(task, uniform(task))


def _cpu() -> float:
    # budgets in process CPU time: other processes on a shared machine do not count, a slow
    # engine does (every solver here is single-threaded at these sizes)
    return time.process_time()


def _tie_task() -> Any:
    """s0 -(adversary: row A or B)-> s1 or s2; s1, s2 -> goal s3 or trap s4 w.p. 1/2 each.

    The two rows of s0 tie exactly: Pmin(s0) = 1/2, and the largest expected time in the
    uncertain set {s0, s1, s2} is 2 from s0.
    """
    S = np.array([0, 0, 1, 1, 2, 2])
    C = np.array([0, 1, 0, 0, 0, 0])
    T = np.array([1, 2, 3, 4, 3, 4])
    P = np.array([1.0, 1.0, 0.5, 0.5, 0.5, 0.5])
    goal = np.array([False, False, False, True, False])
    start = np.array([True, False, False, False, False])
    return task_of("tie", 5, (S, np.zeros(6, dtype=np.int64), C, T, P), goal, start)


# -- never stuck -----------------------------------------------------------------------------------
def test_policy_iteration_stops_when_improvement_leaves_the_policy_unchanged(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The zeroconf loop (issue 11), reproduced on 5 states: the linear solve returns values that
    # disagree with the swept ones at rounding level (here 1e-12 on the state the adversary does
    # not use, so the other row always looks better on the solved value) while the sweeps agree
    # that the rows tie.  The old driver re-evaluated the same policy until max_iter (1000
    # evaluations, then ConvergenceError); the driver now stops once improvement changes nothing.
    real = Evaluator.__call__

    def noisy(self: Any, ind: InducedModel, sc: np.ndarray, rows: np.ndarray,
              x0: np.ndarray | None) -> np.ndarray:
        v = real(self, ind, sc, rows, x0)
        unused = 2 if rows[0] == 0 else 1
        v = v.copy()
        v[unused] += 1e-12 * max(1.0, abs(v[unused]))
        return v

    monkeypatch.setattr(Evaluator, "__call__", noisy)
    ind = _uniform(_tie_task())
    t0 = _cpu()
    rp = reach_probability(ind, max_iter=50)
    assert _cpu() - t0 < 1.0
    assert rp.values[0] == pytest.approx(0.5, abs=1e-9)
    assert rp.lower[0] <= 0.5 <= rp.upper[0]
    h, _, it = policy_iteration(ind, np.array([True, True, True, False, False]), 1.0,
                                np.zeros(5), maximize=True, sc0=ind.sc_ptr[:-1].copy(),
                                row0=ind.model.pair_ptr[:-1].copy(), max_iter=50)
    assert it <= 3
    assert h[0] == pytest.approx(2.0, abs=1e-9)


# -- never refusing a right answer -----------------------------------------------------------------
@pytest.mark.parametrize("kernels", [False, True])
@pytest.mark.parametrize("n", [700, 1400])
def test_gamblers_ruin_reach_probability_is_certified(
        monkeypatch: pytest.MonkeyPatch, n: int, kernels: bool) -> None:
    # fair gambler's ruin: P_i = (n + 1 - i)/(n + 1); the expected time in the inner states is
    # i (n + 1 - i) (up to ~n^2/4), so the double-precision certificate (residual x time) cannot
    # reach 1e-9: the old engine raised "certified gap 7.1e-09 exceeds tol=1e-09".  On both
    # engines: the compiled one (interval iteration gives up on this horizon, then the residual
    # certificates) warmed first, as its budget is the solve's, not numba's compilation or
    # cache load (which fell inside it where this was the first test to reach a new kernel)
    from jostle.analysis import _topo

    if kernels:
        pytest.importorskip("numba")
        _warm_kernels()
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: kernels)
    ind = _uniform(gamblers_ruin(n))
    t0 = _cpu()
    rp = reach_probability(ind)
    assert _cpu() - t0 < 1.0
    i = np.arange(n + 2)
    want = np.where(i == 0, 1.0, np.where(i == n + 1, 0.0, (n + 1 - i) / (n + 1)))
    np.testing.assert_allclose(rp.values, want, rtol=0, atol=1e-12)
    assert (rp.lower <= want + 1e-15).all() and (want - 1e-15 <= rp.upper).all()
    assert float((rp.upper - rp.lower).max()) <= 1e-9
    assert ((0 <= rp.lower) & (rp.lower <= rp.values) & (rp.values <= rp.upper)
            & (rp.upper <= 1)).all()


def test_reach_probability_exact_needs_no_float_certificate() -> None:
    # exact=True answers in rationals even where the float certificate is asked the impossible
    n = 60
    ind = _uniform(gamblers_ruin(n))
    rp = reach_probability(ind, exact=True, tol=1e-30)
    assert rp.exact == tuple([Fraction(1)] + [Fraction(n + 1 - k, n + 1) for k in range(1, n + 1)]
                             + [Fraction(0)])


def test_convergence_error_names_the_tolerance_that_would_pass() -> None:
    ind = _uniform(gamblers_ruin(60))
    with pytest.raises(ConvergenceError, match=r"certified gap .* exceeds tol=1e-30") as info:
        reach_probability(ind, tol=1e-30)
    msg = str(info.value)
    m = re.search(r"--tol ([0-9.e+-]+)", msg)
    assert m is not None, msg
    passing = float(m.group(1))
    assert passing >= info.value.gap
    rp = reach_probability(ind, tol=passing)  # the advertised tolerance does pass
    assert float((rp.upper - rp.lower).max()) <= passing


def test_probabilities_clipped_to_their_bracket() -> None:
    ind = _uniform(gamblers_ruin(300))
    rp = reach_probability(ind)
    assert ((rp.lower <= rp.values) & (rp.values <= rp.upper)).all()
    assert (rp.values <= 1.0).all() and (rp.values >= 0.0).all()


# -- analyze: one typed result, each figure solved once --------------------------------------------
@pytest.mark.parametrize(("name", "strategy"), [("three-state", "uniform"),
                                                ("three-state", "always-A1"),
                                                ("deterministic", "uniform")])
def test_analyze_matches_the_separate_analyses(name: str, strategy: str) -> None:
    from catalogue import induced
    from jostle.analysis import analyze, worst_adversary
    from jostle.analysis.distribution import time_to_success

    ind = induced(name, strategy)
    a = analyze(ind)
    w, b = expected_steps(ind), expected_steps(ind, adversary="best")
    rp = reach_probability(ind)
    np.testing.assert_array_equal(a.worst.values, w.values)
    np.testing.assert_array_equal(a.best.values, b.values)
    np.testing.assert_array_equal(a.reach.values, rp.values)
    adv = worst_adversary(ind)
    np.testing.assert_array_equal(a.adversary.sc_choice, adv.sc_choice)
    np.testing.assert_array_equal(a.adversary.row_choice, adv.row_choice)
    if np.isfinite(w.start):
        d1, d2 = a.time_to_success(), time_to_success(ind)
        np.testing.assert_array_equal(d1.cdf, d2.cdf)
        assert (d1.mean, d1.variance, d1.start_state, d1.adversary) == (
            d2.mean, d2.variance, d2.start_state, d2.adversary)
    assert a.best_start == float(b.values[ind.start].max())
    assert a.to_dict()["start"]["expected_steps_worst"] == w.start
    assert a.seconds > 0


def test_analyze_solves_each_figure_once(monkeypatch: pytest.MonkeyPatch) -> None:
    # the policy-iteration engine: Pmin and its certificate's time bound, 2 policy iterations
    # (the separate calls plus worst_adversary for the distribution took 7); worst and best
    # steps are infinite off the goal by the qualitative sets alone (no state reaches it with
    # probability 1), so they take none (they took one each, on an empty set, before)
    from jostle.analysis import _topo, analyze

    calls: list[bool] = []
    real = ex.policy_iteration  # the name expected_steps and reach_probability call

    def counting(*args: Any, **kw: Any) -> Any:
        calls.append(kw["maximize"])
        return real(*args, **kw)

    monkeypatch.setattr(ex, "policy_iteration", counting)
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: False)
    ind = _uniform(_tie_task())
    a = analyze(ind)
    a.time_to_success(horizon=5)
    assert len(calls) == 2
    assert np.isinf(a.worst.values[~ind.goal]).all() and np.isinf(a.best.values[~ind.goal]).all()
    assert a.reach.start == pytest.approx(0.5, abs=1e-12)


def test_analyze_solves_each_figure_once_topologically(monkeypatch: pytest.MonkeyPatch) -> None:
    # the compiled engine: one solve per figure that needs one (here only Pmin, its time bound
    # inside: no state reaches the goal with probability 1, so both expected-steps figures are
    # infinite by the qualitative sets alone), no policy-iteration engine call at all
    pytest.importorskip("numba")
    from jostle.analysis import _topo, analyze

    solves: list[str] = []
    pi_calls: list[bool] = []
    real_steps, real_reach, real_pi = _topo.steps, _topo.reach, ex.policy_iteration

    def steps(*args: Any, **kw: Any) -> Any:
        solves.append("steps")
        return real_steps(*args, **kw)

    def reach(*args: Any, **kw: Any) -> Any:
        solves.append("reach")
        return real_reach(*args, **kw)

    def pi(*args: Any, **kw: Any) -> Any:
        if np.asarray(args[1]).any():  # a solve on a non-empty set (empty ones are no work)
            pi_calls.append(True)
        return real_pi(*args, **kw)

    monkeypatch.setattr(_topo, "steps", steps)
    monkeypatch.setattr(_topo, "reach", reach)
    monkeypatch.setattr(ex, "policy_iteration", pi)
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: True)
    ind = _uniform(_tie_task())
    a = analyze(ind)
    a.time_to_success(horizon=5)
    assert solves == ["reach"] and not pi_calls
    assert np.isinf(a.worst.values[:3]).all() and np.isinf(a.best.values[:3]).all()
    assert a.reach.start == pytest.approx(0.5, abs=1e-12)


# -- best case linear; every shape fast -----------------------------------------------------------
@pytest.mark.parametrize("n", [175, 1400])
def test_best_case_on_a_chain_with_a_trap_is_linear(n: int) -> None:
    # the fair gambler's ruin: Pmax = 1 only at the goal, so the best case is infinite on every
    # inner state; the old Prob1E peeled one state per round (80 s at 1400 states)
    ind = _uniform(gamblers_ruin(n))
    t0 = _cpu()
    es = expected_steps(ind, adversary="best")
    assert _cpu() - t0 < 1.0
    assert np.isinf(es.values[1:]).all() and es.values[0] == 0.0


def _warm_kernels() -> None:
    from jostle.analysis import _kernels

    _kernels.warm()


def test_corridor_of_100k_states_worst_and_best() -> None:
    # thesis-notes §3.4.2 closed form (best case; the worst case is exactly twice it)
    n = 100_000
    ind = _uniform(corridor(n))
    cf = corridor_closed_form(n)
    _warm_kernels()  # a one-off per process (numba's import and cache load), not the solve
    t0 = _cpu()
    b = expected_steps(ind, adversary="best")
    t1 = _cpu()
    w = expected_steps(ind, adversary="worst")
    t2 = _cpu()
    assert t1 - t0 < 1.0 and t2 - t1 < 1.0, (t1 - t0, t2 - t1)
    np.testing.assert_allclose(b.values[1:], cf[1:], rtol=1e-9)
    np.testing.assert_allclose(w.values[1:], 2 * cf[1:], rtol=1e-9)
    assert ((b.lower <= b.values) & (b.values <= b.upper)).all()
    assert float(((w.upper - w.lower)[1:] / w.lower[1:]).max()) <= 1e-9


def test_small_corridor_exact() -> None:
    # exact rationals: the best case solves the biased walk, the worst case doubles it
    n = 12
    ind = _uniform(corridor(n))
    p, q = Fraction(3, 5), Fraction(2, 5)
    r = q / p
    want = [(i - (r ** (n - i + 1) - r ** (n + 1)) / (1 - r)) / (p - q) for i in range(n + 1)]
    b = expected_steps(ind, adversary="best", exact=True)
    w = expected_steps(ind, adversary="worst", exact=True)
    # the task's float probabilities (0.6, 0.3, 0.2, 0.5) are read back exactly as decimals
    assert b.exact == tuple(want)
    assert w.exact == tuple(2 * x for x in want)


# -- exact mode that scales ----------------------------------------------------------------------
def test_exact_on_611_states_under_a_second() -> None:
    # the old exact engine (dense Gauss-Jordan over fractions, n^3) needed minutes here
    n = 610
    ind = _uniform(corridor(n))
    t0 = _cpu()
    w = expected_steps(ind, adversary="worst", exact=True)
    assert _cpu() - t0 < 1.0
    p, q = Fraction(3, 5), Fraction(2, 5)
    r = q / p
    assert w.exact is not None
    assert w.exact[n] == 2 * (n - (r - r ** (n + 1)) / (1 - r)) / (p - q)


@pytest.mark.parametrize("seed", range(6))
def test_sparse_exact_elimination_matches_dense(seed: int) -> None:
    from jostle.analysis._linalg import _eliminate_exact, solve_exact, solve_exact_sparse

    rng = np.random.default_rng(seed)
    n = 12
    rows: list[dict[int, Fraction]] = []
    for i in range(n):
        cols = rng.choice(n, size=3, replace=False)
        row = {int(j): -Fraction(int(rng.integers(1, 7)), int(rng.integers(7, 50))) for j in cols
               if j != i}
        row[i] = Fraction(1) + Fraction(int(rng.integers(0, 3)), 7)  # diagonally dominant
        rows.append(row)
    b = [Fraction(int(rng.integers(-9, 10)), int(rng.integers(1, 9))) for _ in range(n)]
    dense = [[r.get(j, Fraction(0)) for j in range(n)] for r in rows]
    want = solve_exact(dense, b)
    assert _eliminate_exact([dict(r) for r in rows], list(b), list(rng.permutation(n))) == want
    assert solve_exact_sparse(rows, b) == want


def test_random_dag_solved_without_fill() -> None:
    # acyclic: triangular solves in topological order (the minimum-degree LU took 7.6 s per
    # factorisation at 10^4 states, and PARDISO did not finish at 3 x 10^4 in 250 s)
    task, worst, best = random_dag(20_000)
    ind = _uniform(task)
    t0 = _cpu()
    w = expected_steps(ind, adversary="worst")
    b = expected_steps(ind, adversary="best")
    assert _cpu() - t0 < 1.0
    np.testing.assert_allclose(w.values, worst, rtol=1e-12)
    np.testing.assert_allclose(b.values, best, rtol=1e-12)
