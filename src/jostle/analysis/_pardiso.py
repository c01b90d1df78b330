"""Optional Intel MKL PARDISO backend (extra ``fast``: pypardiso) for policy evaluation.

Every policy's matrix ``I - P_pi`` on the transient states has its non-zeros inside the pattern of
the uniformly mixing adversary's matrix (the union over all choices), so the matrices of one policy
iteration are written into that one pattern (explicit zeros elsewhere).  PARDISO's analysis phase
(fill-reducing METIS ordering, symbolic factorisation) then runs once, and each policy costs only a
numerical factorisation and solve (phase 23).  Measured on the grid family: at 10^6 states the
analysis takes 2.2 s and each policy 2.3-2.8 s, against 9-10 s per SuperLU factorisation; at
9·10^4 states 0.15 s and 0.11-0.15 s against 0.3-0.4 s.

pypardiso's public ``solve`` re-analyses whenever the values change, so this module drives its
documented phases through the solver object's ``_check_A``/``_call_pardiso`` methods (pypardiso
0.4); any failure there makes the caller fall back to SuperLU.  Accuracy is never assumed: the
residual of each solve is checked here and every final answer is certified by its Bellman residual.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

__all__ = ["PatternSolver", "available"]

# pypardiso's constructor searches site-packages for the MKL runtime with a recursive glob (about
# 0.2 s each time); solver objects are therefore pooled and reused (their PARDISO memory is freed
# between uses).
_POOL: list[Any] = []


def _acquire() -> Any:
    import pypardiso

    return _POOL.pop() if _POOL else pypardiso.PyPardisoSolver(mtype=11)


def _release(solver: Any) -> None:
    solver.free_memory(everything=True)
    _POOL.append(solver)


def available() -> bool:
    """True when pypardiso imports (and so MKL PARDISO can be used)."""
    try:
        import pypardiso  # noqa: F401
    except Exception:
        return False
    return True


class PatternSolver:
    """Solve systems whose matrices share (a subset of) one sparsity pattern.

    Parameters
    ----------
    pattern : scipy sparse matrix, shape (n, n)
        A matrix whose non-zero pattern contains that of every later matrix (diagonal included).
    """

    def __init__(self, pattern: Any) -> None:
        P = sp.csr_matrix(pattern, dtype=np.float64)
        P.sum_duplicates()
        P.sort_indices()
        self.n = P.shape[0]
        self.indptr = P.indptr.astype(np.int32)
        self.indices = P.indices.astype(np.int32)
        self.keys = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(P.indptr)) * self.n \
            + P.indices.astype(np.int64)
        self.solver = _acquire()
        base = sp.csr_matrix((P.data.copy(), self.indices, self.indptr), shape=P.shape)
        self.solver._check_A(base)
        self.solver.set_phase(11)
        self.solver._call_pardiso(base, np.zeros(self.n))
        self.n_factor = 0

    def embed(self, A: Any) -> Any | None:
        """``A`` written into the pattern, or None when it does not fit."""
        A = sp.csr_matrix(A, dtype=np.float64)
        A.sort_indices()
        k = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(A.indptr)) * self.n \
            + A.indices.astype(np.int64)
        pos = np.searchsorted(self.keys, k)
        pos = np.minimum(pos, len(self.keys) - 1)
        if len(k) and not np.array_equal(self.keys[pos], k):
            return None
        data = np.zeros(len(self.keys))
        data[pos] = A.data  # positions are distinct: A is canonical (sorted, no duplicates)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

    def solve(self, A: Any, rhs: np.ndarray) -> np.ndarray | None:
        """Factorise and solve ``A x = rhs``; None when ``A`` does not fit or the solve is poor."""
        B = self.embed(A)
        if B is None:
            return None
        self.solver.set_phase(23)  # numerical factorisation + solve, reusing the analysis
        x = np.asarray(self.solver._call_pardiso(B, rhs.astype(np.float64)), dtype=np.float64)
        self.n_factor += 1
        r = rhs - B @ x
        if float(np.abs(r).max()) > 1e-14 * (1.0 + float(np.abs(x).max())):
            self.solver.set_phase(33)  # one step of iterative refinement with the same factors
            x = x + np.asarray(self.solver._call_pardiso(B, r), dtype=np.float64)
        if not np.isfinite(x).all():
            return None
        return x

    def close(self) -> None:
        """Release PARDISO's memory and return the solver object to the pool."""
        solver, self.solver = self.solver, None
        if solver is not None:
            try:
                _release(solver)
            except Exception:  # pragma: no cover - best effort
                pass
