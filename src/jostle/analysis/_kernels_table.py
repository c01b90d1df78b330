"""A deterministic strategy's table in one compiled pass (issue 11).

Split from :mod:`jostle.analysis._kernels` (whose numba stand-in it shares).  The optimal
planner (:func:`jostle.planning.optimal._plan_one_level`) turns the best case's policy into a
strategy table: one action at each state it solves, uniform over the real actions where the
value is infinite, nothing at the goal.  In NumPy that was a dozen passes over the pairs (masks,
gathers, a count, a cumulative sum, a scatter): 0.37 ms of firewire_dl.3-200's 1.95 ms plan and
1.3 of resource-gathering.200-15-15's 14.8 ms, more than a third of the plan's time beyond its
best case.  Here the same table is one pass over the states, in the same order, with the same
weights (``1 / count``), so the same CSR arrays.
"""

from __future__ import annotations

import numpy as np

from jostle.analysis._jit import _njit

__all__ = ["strategy_table", "warm"]


@_njit(cache=True, nogil=True, error_model="numpy")
def strategy_table(solved: np.ndarray, infinite: np.ndarray, real: np.ndarray,
                   state_ptr: np.ndarray, action: np.ndarray, chosen: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(indptr, indices, data)`` of the table: at a ``solved`` state the action of pair
    ``chosen[s]`` with weight 1, at an ``infinite`` one each real pair's action (pairs lie
    state by state, ``state_ptr``) with weight ``1 / count``, elsewhere no entry."""
    n = len(solved)
    ptr = np.zeros(n + 1, dtype=np.int64)
    for s in range(n):
        c = 0
        if solved[s]:
            c = 1
        elif infinite[s]:
            for p in range(state_ptr[s], state_ptr[s + 1]):
                if real[p]:
                    c += 1
        ptr[s + 1] = ptr[s] + c
    idx = np.empty(ptr[n], dtype=np.int64)
    val = np.empty(ptr[n], dtype=np.float64)
    for s in range(n):
        k = ptr[s]
        if solved[s]:
            idx[k] = action[chosen[s]]
            val[k] = 1.0
        elif infinite[s]:
            w = 1.0 / (ptr[s + 1] - ptr[s])
            for p in range(state_ptr[s], state_ptr[s + 1]):
                if real[p]:
                    idx[k] = action[p]
                    val[k] = w
                    k += 1
    return ptr, idx, val


def warm() -> None:
    """Compile (or load) the kernel with the signature the planner uses (every argument
    read-only, :func:`jostle.analysis._kernels.ro`)."""
    from jostle.analysis._kernels import ro

    b = ro([True, False], np.bool_)
    nb = ro([False, True], np.bool_)
    i64 = ro([0, 1, 2], np.int64)
    strategy_table(b, nb, b, i64, ro([0, 1], np.int64), ro([0, 1], np.int64))
