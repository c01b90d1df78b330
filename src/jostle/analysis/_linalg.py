"""Policy evaluation kernels: fixed-adversary matrices, sparse solves, exact rational solves."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from jostle._segments import ranges
from jostle.induced import InducedModel

__all__ = ["BandedLU", "StackedRows", "banded_lu", "chain_matrix", "csr_rows", "factorize",
           "segment_argbest", "solve_exact", "solve_exact_sparse", "solve_transient",
           "superlu_csc", "triangular_lu"]


try:  # SciPy's SuperLU entry point, under its public splu (checks and conversions around it)
    from scipy.sparse.linalg._dsolve._superlu import gstrf as _gstrf
except ImportError:  # pragma: no cover - another SciPy layout: the public function
    _gstrf = None


def superlu_csc(n: int, data: np.ndarray, indices: np.ndarray, indptr: np.ndarray,
                permc_spec: str) -> Any:
    """SuperLU of the ``n x n`` CSC matrix ``(data, indices, indptr)``, already canonical
    (float64, sorted indices, no duplicates), as ``scipy.sparse.linalg.splu`` gives it.

    The factorisation itself is SciPy's (its private ``gstrf``, with the options ``splu``
    passes); skipped are the checks and conversions ``splu`` makes around it (a sparse
    array's construction and format check, the duplicate sum, the index casts' checks):
    about 0.13 ms per call, measured against a 0.06 ms factorisation of a 58-state
    component, and consensus.4-2's best case factors 65 such components.  Falls back to
    ``splu`` where that entry point is missing or refuses the call.
    """
    if _gstrf is not None:
        opts: dict[str, Any] = {"DiagPivotThresh": None, "ColPerm": permc_spec,
                                "PanelSize": None, "Relax": None}
        if permc_spec == "NATURAL":
            opts["SymmetricMode"] = True  # as splu: no column permutation
        try:
            return _gstrf(n, len(data), np.ascontiguousarray(data, dtype=np.float64),
                          indices.astype(np.intc), indptr.astype(np.intc),
                          csc_construct_func=sp.csc_array, ilu=False, options=opts)
        except TypeError:  # pragma: no cover - a changed private signature
            pass
    return spla.splu(sp.csc_array((data, indices, indptr), shape=(n, n)),
                     permc_spec=permc_spec)


def csr_rows(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, sel: np.ndarray,
             n_cols: int) -> sp.csr_array:
    """Rows ``sel`` of a CSR matrix given by its arrays (a gather, no SciPy fancy indexing)."""
    lo, hi = indptr[sel], indptr[sel + 1]
    _, pos = ranges(lo, hi)
    ptr = np.concatenate([[0], np.cumsum(hi - lo)])
    return sp.csr_array((data[pos], indices[pos], ptr), shape=(len(sel), n_cols))


class StackedRows:
    """The rows of a model's pairs stacked once into one matrix for repeated Bellman sweeps.

    Block ``j`` of the matrix holds the ``j``-th row of every pair (a pair's first row repeated
    where it has fewer; given when each pair has at most four rows, ``pair_padding``, or one),
    so the rows' extremum per pair is one sparse product and one extremum over the blocks: no
    padded gathers and no sentinel copy per sweep.  When every state has one sensor choice
    executing one pair (``by_state``), only the pairs of the states ``idx`` are stacked, in that
    order, and :meth:`extremum` gives those states' values directly; otherwise every pair's, for
    the caller to mix by sensor choice.  ``data`` are the rows' probabilities (the model's, or
    an interval model's fixed members); entries of probability zero are dropped, so an
    unreachable infinite successor costs nothing.  ``S`` is None when the pairs have more rows.
    """

    def __init__(self, ind: InducedModel, row_ptr: np.ndarray, succ: np.ndarray,
                 data: np.ndarray, idx: np.ndarray) -> None:
        m = ind.model
        self.S: sp.csr_array | None = None
        self.by_state = bool(ind.deterministic_w and len(ind.sc_state) == ind.n_states)
        if m.n_rows == m.n_pairs:
            pad = np.arange(m.n_pairs)[None, :]
        elif ind.pair_padding is not None:
            pad = ind.pair_padding
            pad = np.where(pad == m.n_rows, pad[0][None, :], pad)
        else:
            return
        if self.by_state:
            pad = pad[:, ind.W.indices[idx]]
        self.k = pad.shape[0]
        S = csr_rows(row_ptr, succ, data, pad.ravel(), m.n_states)
        if (S.data == 0).any():
            S.eliminate_zeros()
        self.S = S

    def extremum(self, v: np.ndarray, *, maximize: bool) -> np.ndarray:
        """Per stacked pair (or state, ``by_state``): the largest or smallest row value."""
        assert self.S is not None
        q = (self.S @ v).reshape(self.k, -1)
        return np.asarray(q.max(axis=0) if maximize else q.min(axis=0))


def chain_matrix(ind: InducedModel, sc_choice: np.ndarray, row_choice: np.ndarray) -> sp.csr_array:
    """The Markov chain (n x n) of ``ind`` under a memoryless adversary.

    ``sc_choice[s]`` is the sensor choice at state ``s``; ``row_choice[p]`` the row at pair ``p``.
    """
    m = ind.model
    if ind.deterministic_w:  # each sensor choice executes one pair with weight 1: a row gather
        return sp.csr_array(m.rows[row_choice[ind.W.indices[sc_choice]]])
    Ws = ind.W[sc_choice]  # (n, n_pairs)
    R = m.rows[row_choice]  # (n_pairs, n)
    return sp.csr_array(Ws @ R)


def solve_transient(P: sp.csr_array, F: np.ndarray, b: np.ndarray, x_out: np.ndarray,
                    *, cache: dict[str, Any] | None = None) -> np.ndarray:
    """Solve ``x = b + P x`` on the states ``F`` (values of other states taken from ``x_out``).

    Returns the full vector.  A direct sparse LU (SuperLU) solve, iteratively refined once.
    Pass the same ``cache`` dictionary for several right-hand sides with the same ``P`` and
    ``F`` to factorise once.
    """
    idx = np.flatnonzero(F)
    x = x_out.astype(np.float64).copy()
    if len(idx) == 0:
        return x
    if cache is not None and "lu" in cache:
        A, lu = cache["A"], cache["lu"]
    else:
        PF = sp.csr_array(P[idx][:, idx])
        A = sp.csc_array(sp.eye_array(len(idx), format="csc") - PF)
        lu = factorize(A)
        if cache is not None:
            cache.update(A=A, lu=lu)
    rest = ~F
    rhs = b[idx].astype(np.float64)
    if rest.any():
        fixed = np.where(rest, np.nan_to_num(x_out, posinf=0.0), 0.0)
        rhs = rhs + P[idx] @ fixed
    y = lu.solve(rhs)
    r = rhs - A @ y
    y = y + lu.solve(r)
    x[idx] = y
    return x


class BandedLU:
    """LU with partial pivoting of a banded matrix (LAPACK ``dgbtrf``/``dgbtrs``).

    Models explored along a line (corridors, chains, birth-death walks) give systems whose
    bandwidth in state order is a few entries: a banded factorisation is linear in their size
    and, measured on a 10^5-state tridiagonal system, about 3x faster than SuperLU and 10x
    faster than PARDISO's analysis.  ``solve`` mirrors SuperLU's.
    """

    def __init__(self, A: sp.csc_array, kl: int, ku: int) -> None:
        from scipy.linalg import lapack

        n = A.shape[0]
        C = A.tocoo()
        ab = np.zeros((2 * kl + ku + 1, n), order="F")
        ab[kl + ku + C.row - C.col, C.col] = C.data
        lu, piv, info = lapack.dgbtrf(ab, kl, ku, overwrite_ab=1)
        if info != 0:
            raise ZeroDivisionError(f"banded LU: singular pivot {info}")
        self._lu, self._piv, self._kl, self._ku = lu, piv, kl, ku
        self.shape = A.shape

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``A x = b``."""
        from scipy.linalg import lapack

        x, info = lapack.dgbtrs(self._lu, self._kl, self._ku, np.asarray(b, np.float64),
                                self._piv)
        if info != 0:
            raise ValueError(f"banded solve: argument {-info} invalid")
        return np.asarray(x)


def bandwidth(A: Any) -> tuple[int, int]:
    """(lower, upper) bandwidth of a sparse matrix."""
    C = sp.coo_array(A)
    if C.nnz == 0:
        return 0, 0
    d = C.row.astype(np.int64) - C.col.astype(np.int64)
    return int(max(d.max(), 0)), int(max((-d).max(), 0))


def banded_lu(A: Any, *, max_band: int = 8, min_size: int = 256) -> BandedLU | None:
    """A :class:`BandedLU` of ``A`` when its bandwidth is at most ``max_band`` (else None)."""
    if A.shape[0] < min_size:
        return None
    kl, ku = bandwidth(A)
    if kl + ku > max_band:
        return None
    try:
        return BandedLU(sp.csc_array(A), kl, ku)
    except ZeroDivisionError:
        return None


class _PermutedLU:
    """``solve`` of ``A`` from an LU of ``A[perm][:, perm]``."""

    def __init__(self, lu: Any, perm: np.ndarray, shape: tuple[int, int]) -> None:
        self._lu, self._perm, self.shape = lu, perm, shape

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``A x = b``."""
        y = self._lu.solve(np.asarray(b, np.float64)[self._perm])
        x = np.empty_like(y)
        x[self._perm] = y
        return x


def triangular_lu(A: Any, *, min_size: int = 1000) -> _PermutedLU | None:
    """An LU without fill when ``A`` is acyclic (every strongly connected component one state).

    ``I - P`` of an acyclic chain is triangular in a topological order.  A fill-reducing ordering
    knows nothing of that: measured on a random 10^4-state DAG, SuperLU with minimum degree on
    A+A^T took 7.6 s per factorisation.  Here the states are ordered by their strong-component
    labels (``scipy.sparse.csgraph.connected_components``), the order is *checked* to make the
    matrix lower triangular, and SuperLU factorises it in that order without pivoting
    (back-substitution, O(nnz)).  Returns None when ``A`` has a cycle or is small.
    """
    from scipy.sparse.csgraph import connected_components

    n = A.shape[0]
    if n < min_size:
        return None
    A = sp.csr_array(A)
    k, lab = connected_components(A, directed=True, connection="strong")
    if k < n:
        return None
    perm = np.argsort(lab, kind="stable")
    Ap = sp.csc_array(A[perm][:, perm])
    C = Ap.tocoo()
    if not (C.col <= C.row).all():
        return None  # the labels were not a topological order: factorise otherwise
    diag = Ap.diagonal()
    if not (diag != 0).all():
        return None
    lu = spla.splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    return _PermutedLU(lu, perm, A.shape)


def factorize(A: Any) -> Any:
    """A factorisation of the sparse ``A`` with a ``solve`` method, chosen by structure.

    Banded (bandwidth <= 8): LAPACK's banded LU; acyclic: a triangular factorisation in
    topological order; otherwise SuperLU with minimum degree on A+A^T (chosen by measurement on
    the grid family).
    """
    lu: Any = banded_lu(A)
    if lu is None:
        lu = triangular_lu(A)
    if lu is None:
        lu = spla.splu(sp.csc_array(A), permc_spec="MMD_AT_PLUS_A")
    return lu


def segment_argbest(values: np.ndarray, ptr: np.ndarray, *, maximize: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per segment ``ptr[k]:ptr[k+1]`` of ``values``: (best value, index of the first best)."""
    starts = ptr[:-1]
    red = np.maximum if maximize else np.minimum
    best = red.reduceat(values, starts)
    seg = np.repeat(np.arange(len(starts)), np.diff(ptr))
    hit = values == best[seg]
    idx = np.flatnonzero(hit)
    first = np.full(len(starts), -1, dtype=np.int64)
    seg_hit = seg[idx]
    first[seg_hit[::-1]] = idx[::-1]
    return best, first


def solve_exact(A: list[list[Fraction]], b: list[Fraction]) -> list[Fraction]:
    """Solve the dense rational system ``A x = b`` by Gauss-Jordan elimination (exact)."""
    n = len(b)
    M = [[*row[:], b[i]] for i, row in enumerate(A)]
    for col in range(n):
        piv = next((r for r in range(col, n) if M[r][col] != 0), None)
        if piv is None:
            raise ZeroDivisionError("singular system")
        M[col], M[piv] = M[piv], M[col]
        inv = 1 / M[col][col]
        pr = [v * inv for v in M[col]]
        M[col] = pr
        for r in range(n):
            if r != col and M[r][col] != 0:
                f = M[r][col]
                Mr = M[r]
                M[r] = [a - f * c for a, c in zip(Mr, pr)]
    return [M[i][n] for i in range(n)]


def solve_exact_sparse(rows: list[dict[int, Fraction]], b: list[Fraction]) -> list[Fraction]:
    """Solve the sparse rational system ``A x = b`` (row ``i`` of A is ``rows[i]``), exactly.

    First a rational search (after Storm's): solve in floating point, round each component to
    the nearest fraction with a bounded denominator (``limit_denominator``, bounds 10^3 .. 10^9),
    and verify the guess exactly, row by row, in O(nnz) rational operations; a verified guess is
    the solution, A being nonsingular.  Otherwise sparse Gaussian elimination in rationals,
    columns in the fill-reducing order of a floating-point LU (COLAMD), each pivot the shortest
    remaining row: O(nnz of the factors) operations instead of the dense method's n^3.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n = len(b)
    if n == 0:
        return []
    r_i = [i for i, row in enumerate(rows) for _ in row]
    c_i = [j for row in rows for j in row]
    vals = [float(v) for row in rows for v in row.values()]
    A = sp.csc_array((vals, (r_i, c_i)), shape=(n, n))
    order: list[int] = list(range(n))
    try:
        lu = spla.splu(A, permc_spec="COLAMD")
        bf = np.array([float(x) for x in b])
        xf = lu.solve(bf)
        xf = xf + lu.solve(bf - A @ xf)
        order = [int(j) for j in lu.perm_c]
        if np.isfinite(xf).all():
            for den in (10**3, 10**5, 10**7, 10**9):
                guess = [Fraction(float(x)).limit_denominator(den) for x in xf]
                if all(sum((c * guess[j] for j, c in row.items()), Fraction(0)) == b[i]
                       for i, row in enumerate(rows)):
                    return guess
    except RuntimeError:  # singular in floating point: eliminate exactly below
        pass
    return _eliminate_exact([dict(r) for r in rows], list(b), order)


def _eliminate_exact(rows: list[dict[int, Fraction]], b: list[Fraction],
                     order: list[int]) -> list[Fraction]:
    """Sparse Gaussian elimination in rationals (pivot columns in ``order``)."""
    n = len(b)
    col_rows: dict[int, set[int]] = {}
    for i, row in enumerate(rows):
        for j in row:
            col_rows.setdefault(j, set()).add(i)
    done: set[int] = set()
    pivots: list[tuple[int, int]] = []
    for j in order:
        cands = [i for i in col_rows.get(j, ()) if i not in done]
        if not cands:
            raise ZeroDivisionError("singular system")
        i = min(cands, key=lambda k: (len(rows[k]), k))
        done.add(i)
        pivots.append((j, i))
        ri = rows[i]
        piv = ri[j]
        for k in cands:
            if k == i:
                continue
            rk = rows[k]
            f = rk[j] / piv
            for c, val in ri.items():
                nv = rk.get(c, Fraction(0)) - f * val
                if nv == 0:
                    if c in rk:
                        del rk[c]
                        col_rows[c].discard(k)
                else:
                    if c not in rk:
                        col_rows.setdefault(c, set()).add(k)
                    rk[c] = nv
            b[k] -= f * b[i]
    x: list[Fraction] = [Fraction(0)] * n
    for j, i in reversed(pivots):
        ri = rows[i]
        acc = b[i]
        for c, val in ri.items():
            if c != j:
                acc -= val * x[c]
        x[j] = acc / ri[j]
    return x
