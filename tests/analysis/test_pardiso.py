"""The optional MKL PARDISO backend gives the same certified answers as SciPy's SuperLU."""

from __future__ import annotations

import numpy as np
import pytest

from jostle.analysis import _pardiso
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.induced import induce
from jostle.strategy import uniform
from jostle.tasks import grid, random_walk

needs_pardiso = pytest.mark.skipif(not _pardiso.available(), reason="pypardiso not installed")


@needs_pardiso
@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_pardiso_equals_superlu_on_a_grid(adversary: str) -> None:
    # G(150): 22 500 states, above the size from which PARDISO is used (20 000 unknowns)
    task = grid(150)
    ind = induce(task, uniform(task))
    fast = expected_steps(ind, adversary=adversary)
    ref = expected_steps(ind, adversary=adversary, linear_solver="superlu")
    np.testing.assert_allclose(fast.values, ref.values, rtol=1e-9)
    # both brackets are certificates of the same value: they must overlap
    assert (fast.lower <= ref.upper + 1e-9).all() and (ref.lower <= fast.upper + 1e-9).all()


@needs_pardiso
def test_pattern_solver_refuses_a_matrix_outside_its_pattern() -> None:
    import scipy.sparse as sp

    solver = _pardiso.PatternSolver(sp.eye_array(3, format="csr"))
    assert solver.embed(sp.csr_array(np.ones((3, 3)))) is None
    x = solver.solve(sp.csr_array(2.0 * np.eye(3)), np.ones(3))
    assert x is not None
    np.testing.assert_allclose(x, 0.5)
    solver.close()


def test_superlu_is_the_fallback_everywhere() -> None:
    # small models never use PARDISO; the keyword forces SuperLU on large ones
    t = random_walk(10, "2/5")
    ind = induce(t, uniform(t))
    assert expected_steps(ind, linear_solver="superlu").start == pytest.approx(819175 / 1024)
    assert reach_probability(ind).start == 1.0


@needs_pardiso
def test_pooled_solvers_keep_working_after_any_release_sequence() -> None:
    # A solver object released without ever running a phase, then reused, and a used one
    # released and reused: every solve must go through PARDISO (not None, i.e. no fallback).
    import scipy.sparse as sp

    rng = np.random.default_rng(3)
    n = 400
    P = sp.random_array((n, n), density=0.01, random_state=rng, format="csr")
    P = sp.csr_array(P.multiply(0.5 / (P.sum(axis=1)[:, None] + 1e-300)))
    A = sp.csr_array(sp.eye_array(n) - P)
    b = rng.random(n)
    _pardiso._release(_pardiso._acquire())
    for _ in range(3):
        solver = _pardiso.PatternSolver(abs(A) + sp.eye_array(n))
        x = solver.solve(A, b)
        solver.close()
        assert x is not None
        np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-12)
