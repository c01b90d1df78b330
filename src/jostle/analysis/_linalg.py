"""Policy evaluation kernels: fixed-adversary matrices, sparse solves, exact rational solves."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from jostle.induced import InducedModel

__all__ = ["chain_matrix", "segment_argbest", "solve_exact", "solve_transient"]


def chain_matrix(ind: InducedModel, sc_choice: np.ndarray, row_choice: np.ndarray) -> sp.csr_array:
    """The Markov chain (n x n) of ``ind`` under a memoryless adversary.

    ``sc_choice[s]`` is the sensor choice at state ``s``; ``row_choice[p]`` the row at pair ``p``.
    """
    m = ind.model
    Ws = ind.W[sc_choice]  # (n, n_pairs)
    R = m.rows[row_choice]  # (n_pairs, n)
    return sp.csr_array(Ws @ R)


def solve_transient(P: sp.csr_array, F: np.ndarray, b: np.ndarray, x_out: np.ndarray) -> np.ndarray:
    """Solve ``x = b + P x`` on the states ``F`` (values of other states taken from ``x_out``).

    Returns the full vector.  A direct sparse LU (SuperLU) solve, iteratively refined once.
    """
    idx = np.flatnonzero(F)
    x = x_out.astype(np.float64).copy()
    if len(idx) == 0:
        return x
    PF = sp.csr_array(P[idx][:, idx])
    rest = ~F
    rhs = b[idx].astype(np.float64)
    if rest.any():
        fixed = np.where(rest, np.nan_to_num(x_out, posinf=0.0), 0.0)
        rhs = rhs + P[idx] @ fixed
    A = sp.csc_array(sp.eye_array(len(idx), format="csc") - PF)
    lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
    y = lu.solve(rhs)
    r = rhs - A @ y
    y = y + lu.solve(r)
    x[idx] = y
    return x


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
