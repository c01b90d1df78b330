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


# PARDISO controls (iparm, 1-based as in MKL's manual), set instead of MKL's defaults (which turn on
# weighted matching and scaling for unsymmetric matrices).  Our matrices I - P_pi are weakly
# diagonally dominant M-matrices, which need no matching or scaling; measured on G(300) (9·10^4
# unknowns), analysis + 3 factorisations take 0.26-0.27 s with these against 0.36-0.38 s.
_IPARM = {
    1: 1,    # use the values below, not the defaults
    2: 3,    # fill-reducing ordering: parallel (OpenMP) nested dissection
    8: 0,    # iterative refinement only when pivots were perturbed (we refine ourselves)
    10: 13,  # pivot perturbation 1e-13
    11: 0,   # no scaling
    13: 0,   # no weighted matching
    24: 1,   # two-level parallel factorisation
}


def _with_mkl_path(make: Any) -> Any:
    """Call ``make()`` with PYPARDISO_MKL_RT pointing at pip's MKL runtime when it is in lib/.

    pypardiso otherwise finds the runtime by a recursive search of the environment (0.15-0.2 s per
    solver object, and once more when pypardiso is first imported: it builds a default solver).
    """
    import os

    path = None if "PYPARDISO_MKL_RT" in os.environ else _mkl_rt()
    if path is None:
        return make()
    os.environ["PYPARDISO_MKL_RT"] = path
    try:
        return make()
    finally:
        del os.environ["PYPARDISO_MKL_RT"]


def _import() -> Any:
    import importlib

    return _with_mkl_path(lambda: importlib.import_module("pypardiso"))


def _acquire() -> Any:
    if _POOL:
        return _POOL.pop()
    pypardiso = _import()
    solver = _with_mkl_path(lambda: pypardiso.PyPardisoSolver(mtype=11))
    for i, v in _IPARM.items():
        solver.iparm[i - 1] = v
    return solver


def _mkl_rt() -> str | None:
    """The MKL runtime that pip's ``mkl`` wheel installs directly in ``<prefix>/lib``, if any."""
    import glob
    import sys

    found = sorted(glob.glob(f"{sys.prefix}/lib/libmkl_rt.so*")
                   + glob.glob(f"{sys.prefix}/lib/libmkl_rt*.dylib"), key=len)
    return found[0] if found else None


def _release(solver: Any) -> None:
    # Only a solver that ran a phase frees its memory: phase -1 on a fresh handle makes later
    # two-level factorisations (iparm 24) fail with error -2 (measured, MKL 2025).
    if getattr(solver, "_jostle_used", False):
        solver.free_memory(everything=True)
        solver._jostle_used = False
    _POOL.append(solver)


def available() -> bool:
    """True when pypardiso imports (and so MKL PARDISO can be used)."""
    try:
        _import()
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
        self._ptr64: np.ndarray | None = None  # int64 copies for the compiled embed
        self._idx64: np.ndarray | None = None
        self.keys = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(P.indptr)) * self.n \
            + P.indices.astype(np.int64)
        from jostle.analysis._memory import check_factor_memory

        check_factor_memory(self.n, len(self.indices))  # MKL segfaults when memory runs out
        self.solver = _acquire()
        base = sp.csr_matrix((P.data.copy(), self.indices, self.indptr), shape=P.shape)
        self.solver._check_A(base)
        self.solver._jostle_used = True
        self.solver.set_phase(11)
        self.solver._call_pardiso(base, np.zeros(self.n))
        self.n_factor = 0

    def embed(self, A: Any) -> Any | None:
        """``A`` written into the pattern, or None when it does not fit (a compiled pass over
        the rows when the engine uses its compiled kernels, :func:`jostle.analysis._topo.
        use_kernels_for`: 0.3 against 4 ms for 2.2·10^5 entries, G(150))."""
        from jostle.analysis._topo import use_kernels_for

        A = sp.csr_matrix(A, dtype=np.float64)
        if use_kernels_for(A.nnz):
            from jostle.analysis import _kernels_layout

            if self._ptr64 is None or self._idx64 is None:
                self._ptr64 = self.indptr.astype(np.int64)
                self._idx64 = self.indices.astype(np.int64)
            data = _kernels_layout.embed(self._ptr64, self._idx64, A.indptr, A.indices, A.data)
            if data is None:
                return None
            return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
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
        try:
            self.solver.set_phase(23)  # numerical factorisation + solve, reusing the analysis
            x = np.asarray(self.solver._call_pardiso(B, rhs.astype(np.float64)), dtype=np.float64)
            self.n_factor += 1
            r = rhs - B @ x
            if float(np.abs(r).max()) > 1e-14 * (1.0 + float(np.abs(x).max())):
                self.solver.set_phase(33)  # one step of iterative refinement with the same factors
                x = x + np.asarray(self.solver._call_pardiso(B, r), dtype=np.float64)
        except Exception:  # a PARDISO error: the caller falls back to SuperLU
            return None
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
