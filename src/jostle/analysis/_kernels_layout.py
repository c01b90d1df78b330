"""The model's flat arrays renumbered in component order, for cache-friendly sweeps (issue 11).

Split from :mod:`jostle.analysis._kernels` (whose flat-array conventions and numba stand-in it
shares).  Tarjan's algorithm emits a component's states in depth-first order, which is a good
Gauss-Seidel order (a state tends to follow the states it depends on) but a random walk through
memory: on a component larger than the cache every state update misses it at each of the five
array levels.  Measured on zeroconf.20-2-false (a 59 672-state component, 203 550 transitions,
this machine's 1 MB L2 cache), ten sweeps took 2 450 ms in the original numbering and 84 ms
with the arrays renumbered so that the component's states, and their sensor choices, pairs,
rows and entries, lie contiguously in the order the sweeps visit them.

:func:`renumbered` builds that copy in one compiled pass (linear time); the values it produces
are the same up to the order of floating-point sums within a state (none: each state's own
rows keep their order), so the topological pass gives identical results on either numbering.
"""

from __future__ import annotations

import numpy as np

from jostle.analysis._kernels import _njit, ro

__all__ = ["MAX_ENTRIES", "MIN_ENTRIES", "embed", "renumbered"]

#: renumber only when the set's transitions exceed what the caches hold (the copy costs about
#: one sweep; below this the original numbering is as fast)
MIN_ENTRIES = 50_000
#: and not above this many: the copy doubles the arrays' memory, which a model of millions of
#: transitions may not have to spare (the 10^6-state grid under a 1.5 GB address-space limit
#: then failed in its solver's allocations, measured); such models are mostly generated in an
#: order with locality already (the grid: neighbours at +-1 and +-N)
MAX_ENTRIES = 2_000_000


@_njit(cache=True, nogil=True, error_model="numpy")
def _renumber(perm: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
              w_val: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
              prob: np.ndarray) -> tuple[np.ndarray, ...]:
    """The flat arrays with state ``perm[i]`` renumbered ``i``, every level in that order.

    Pairs are numbered at their first use (a pair no sensor choice executes is dropped: the
    sweeps reach pairs only through the weights).
    """
    n = len(perm)
    n_pairs = len(pair_ptr) - 1
    pos = np.empty(n, dtype=np.int64)
    for i in range(n):
        pos[perm[i]] = i
    ppos = np.full(n_pairs, -1, dtype=np.int64)
    sc_ptr2 = np.empty(n + 1, dtype=np.int64)
    w_ptr2 = np.empty(len(w_ptr), dtype=np.int64)
    w_idx2 = np.empty(len(w_idx), dtype=np.int64)
    w_val2 = np.empty(len(w_val), dtype=np.float64)
    pair_ptr2 = np.empty(n_pairs + 1, dtype=np.int64)
    row_ptr2 = np.empty(len(row_ptr), dtype=np.int64)
    succ2 = np.empty(len(succ), dtype=np.int64)
    prob2 = np.empty(len(prob), dtype=np.float64)
    c2 = 0
    f2 = 0
    q = 0
    r2 = 0
    e2 = 0
    sc_ptr2[0] = 0
    w_ptr2[0] = 0
    pair_ptr2[0] = 0
    row_ptr2[0] = 0
    for i in range(n):
        s = perm[i]
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            for f in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[f]
                if ppos[p] < 0:
                    ppos[p] = q
                    for r in range(pair_ptr[p], pair_ptr[p + 1]):
                        for e in range(row_ptr[r], row_ptr[r + 1]):
                            succ2[e2] = pos[succ[e]]
                            prob2[e2] = prob[e]
                            e2 += 1
                        r2 += 1
                        row_ptr2[r2] = e2
                    q += 1
                    pair_ptr2[q] = r2
                w_idx2[f2] = ppos[p]
                w_val2[f2] = w_val[f]
                f2 += 1
            c2 += 1
            w_ptr2[c2] = f2
        sc_ptr2[i + 1] = c2
    return (pos, sc_ptr2, w_ptr2, w_idx2, w_val2, pair_ptr2[:q + 1], row_ptr2[:r2 + 1],
            succ2[:e2], prob2[:e2])


def renumbered(arr: tuple[np.ndarray, ...], order: np.ndarray, Fm: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
    """``(perm, pos, arrays)``: F's states first in component ``order``, then the rest.

    ``perm[i]`` is the original index of new state ``i`` and ``pos`` its inverse; ``arrays`` are
    the flat arrays of :func:`jostle.analysis._kernels._arrays` in the new numbering.
    """
    rest = np.flatnonzero(~Fm).astype(np.int64)
    perm = np.concatenate([np.asarray(order, dtype=np.int64), rest])
    out = _renumber(perm, *arr)
    return perm, out[0], tuple(ro(a) for a in out[1:])


def warm() -> None:
    """Compile (or load from numba's cache) the renumbering kernel on a two-state model."""
    i64 = np.int64
    two = ro([0, 1, 2], i64)
    _renumber(np.array([1, 0], i64), two, two, ro([0, 1], i64), ro([1.0, 1.0], np.float64),
              two, ro([0, 2, 3], i64), ro([0, 1, 1], i64), ro([0.5, 0.5, 1.0], np.float64))
    embed(np.array([0, 1, 2]), np.array([0, 1]), np.array([0, 1, 1]), np.array([0]),
          np.array([1.0]))


@_njit(cache=True, nogil=True, error_model="numpy")
def _embed(p_ptr: np.ndarray, p_idx: np.ndarray, a_ptr: np.ndarray, a_idx: np.ndarray,
           a_val: np.ndarray, slot: np.ndarray) -> tuple[np.ndarray, bool]:
    """The values of the CSR matrix ``a`` at the positions of the CSR pattern ``p`` (rows of ``a``
    in any column order, duplicates summed); False when an entry of ``a`` lies outside ``p``.
    ``slot`` (one int per column, any contents) is scratch: a column's last slot is trusted
    only when it lies in the current row and names the column."""
    data = np.zeros(len(p_idx))
    for i in range(len(p_ptr) - 1):
        lo, hi = p_ptr[i], p_ptr[i + 1]
        for j in range(lo, hi):
            slot[p_idx[j]] = j
        for j in range(a_ptr[i], a_ptr[i + 1]):
            c = a_idx[j]
            q = slot[c]
            if q < lo or q >= hi or p_idx[q] != c:
                return data, False
            data[q] += a_val[j]
    return data, True


def embed(p_ptr: np.ndarray, p_idx: np.ndarray, a_ptr: np.ndarray, a_idx: np.ndarray,
          a_val: np.ndarray) -> np.ndarray | None:
    """:func:`_embed` on the kernels' array types: the values in the pattern, or None."""
    data, ok = _embed(ro(p_ptr, np.int64), ro(p_idx, np.int64), ro(a_ptr, np.int64),
                      ro(a_idx, np.int64), ro(a_val, np.float64),
                      np.zeros(len(p_ptr) - 1, dtype=np.int64))
    return data if ok else None
