"""The stacked rows of repeated Bellman sweeps (:class:`jostle.analysis._linalg.StackedRows`)
against the engine's sweep (:func:`jostle.analysis._policy.sweep`), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import jostle.tasks
from jostle.analysis._linalg import StackedRows
from jostle.analysis._policy import sweep
from jostle.induced import induce
from jostle.strategy import uniform


@pytest.mark.parametrize("shape", ["grid", "walk"])
@pytest.mark.parametrize("maximize", [True, False])
def test_stacked_rows_equal_the_sweep(shape: str, maximize: bool) -> None:
    # the grid: two rows per pair (padded blocks); the walk: one row per pair
    task = jostle.tasks.grid(15) if shape == "grid" else jostle.tasks.random_walk(200, "3/5")
    ind = induce(task, uniform(task))
    m = ind.model
    rng = np.random.default_rng(0)
    F = ~ind.goal & (rng.random(m.n_states) < 0.8)
    idx = np.flatnonzero(F)
    st = StackedRows(ind, m.row_ptr, m.succ, m.prob, idx)
    assert st.S is not None and st.by_state
    for _ in range(3):
        v = rng.random(m.n_states) * 100
        np.testing.assert_array_equal(st.extremum(v, maximize=maximize),
                                      sweep(ind, v, maximize=maximize)[idx])


def test_stacked_rows_decline_pairs_of_many_rows() -> None:
    # a pair of five adversary rows has no padding: the caller keeps the plain sweep
    from jostle.model import Task, from_coo

    S = [0] * 5 + [1]
    A, C = [0] * 6, [0, 1, 2, 3, 4, 0]
    T = [1, 0, 1, 0, 1, 1]
    task = Task("five", from_coo(2, 1, S, A, C, T, [1.0] * 6, state_names=["a", "g"],
                                 action_names=["x"]), np.array([False, True]),
                np.array([True, False]))
    ind = induce(task, uniform(task))
    assert StackedRows(ind, ind.model.row_ptr, ind.model.succ, ind.model.prob,
                       np.array([0])).S is None


@pytest.mark.parametrize("spec", ["NATURAL", "MMD_AT_PLUS_A", "COLAMD"])
def test_superlu_without_scipys_checks_is_splu(spec: str) -> None:
    # _linalg.superlu_csc hands canonical CSC arrays to SciPy's SuperLU entry point directly:
    # the factors and solves must be splu's bit for bit, and a singular matrix must raise as
    # splu does
    import scipy.sparse.linalg as spla

    from jostle.analysis._linalg import superlu_csc

    rng = np.random.default_rng(3)
    for n in (1, 5, 40, 200):
        P = sp.random_array((n, n), density=min(1.0, 4 / n), rng=rng, format="csr")
        P = P.multiply(1.0 / np.maximum(P.sum(axis=1), 1e-300)[:, None] * 0.9)
        A = sp.csc_array(sp.eye_array(n) - P)
        A.sum_duplicates()
        A.sort_indices()
        b = rng.random(n)
        got = superlu_csc(n, A.data, A.indices.astype(np.int64), A.indptr.astype(np.int64),
                          spec)
        want = spla.splu(A, permc_spec=spec)
        assert got.nnz == want.nnz
        for trans in ("N", "T"):
            np.testing.assert_array_equal(got.solve(b, trans=trans), want.solve(b, trans=trans))
    Z = sp.csc_array(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(RuntimeError):
        spla.splu(Z, permc_spec=spec)
    with pytest.raises(RuntimeError):
        superlu_csc(2, Z.data, Z.indices.astype(np.int64), Z.indptr.astype(np.int64), spec)
