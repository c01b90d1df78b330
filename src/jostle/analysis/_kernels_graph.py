"""The state graph of a set for the topological pass: adjacency, strongly connected components
in Tarjan's order, each component's states ordered by a key, and the per-model caches of these
and of the renumbered layout (issue 11).

Split from :mod:`jostle.analysis._kernels` (whose flat arrays, ``ro``/``_w`` conventions and
numba stand-in it shares); :func:`jostle.analysis._kernels.topological_solve` is its user.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import BIG_MIN, _njit, _w

__all__: list[str] = []


@_njit(cache=True, nogil=True, error_model="numpy")
def _adjacency(n: int, F: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
               pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State graph restricted to F (CSR; duplicates kept) and a self-loop flag per state:
    one walk over F's entries counts each state's edges, a second places them."""
    deg = np.zeros(n + 1, dtype=np.int64)
    loop = np.zeros(n, dtype=np.bool_)
    adj = np.empty(0, dtype=np.int64)
    fill = np.empty(0, dtype=np.int64)
    for place in (False, True):
        if place:
            for s in range(n):
                deg[s + 1] += deg[s]
            adj = np.empty(deg[n], dtype=np.int64)
            fill = deg[:n].copy()
        for s in range(n):
            if not F[s]:
                continue
            for c in range(sc_ptr[s], sc_ptr[s + 1]):
                for e in range(w_ptr[c], w_ptr[c + 1]):
                    p = w_idx[e]
                    for r in range(pair_ptr[p], pair_ptr[p + 1]):
                        for k in range(row_ptr[r], row_ptr[r + 1]):
                            t = succ[k]
                            if not F[t]:
                                continue
                            if place:
                                adj[fill[s]] = t
                                fill[s] += 1
                            else:
                                deg[s + 1] += 1
                                if t == s:
                                    loop[s] = True
    return deg, adj, loop


@_njit(cache=True, nogil=True, error_model="numpy")
def _tarjan(n: int, F: np.ndarray, ptr: np.ndarray, adj: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Strongly connected components of the graph on F, sinks first (iterative Tarjan).

    Returns ``(order, comp_ptr)``: the states of component ``i`` are
    ``order[comp_ptr[i]:comp_ptr[i+1]]``, components in reverse topological order.
    """
    index = np.full(n, -1, dtype=np.int64)
    low = np.zeros(n, dtype=np.int64)
    on = np.zeros(n, dtype=np.bool_)
    stack = np.empty(n, dtype=np.int64)
    sp = 0
    call = np.empty(n, dtype=np.int64)
    edge = np.empty(n, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    comp_ptr = np.zeros(n + 1, dtype=np.int64)
    n_out = 0
    n_comp = 0
    counter = 0
    for root in range(n):
        if not F[root] or index[root] >= 0:
            continue
        depth = 0
        call[0] = root
        edge[0] = ptr[root]
        index[root] = counter
        low[root] = counter
        counter += 1
        stack[sp] = root
        sp += 1
        on[root] = True
        while depth >= 0:
            u = call[depth]
            if edge[depth] < ptr[u + 1]:
                w = adj[edge[depth]]
                edge[depth] += 1
                if index[w] < 0:
                    depth += 1
                    call[depth] = w
                    edge[depth] = ptr[w]
                    index[w] = counter
                    low[w] = counter
                    counter += 1
                    stack[sp] = w
                    sp += 1
                    on[w] = True
                elif on[w] and index[w] < low[u]:
                    low[u] = index[w]
            else:
                if low[u] == index[u]:
                    while True:
                        sp -= 1
                        w = stack[sp]
                        on[w] = False
                        order[n_out] = w
                        n_out += 1
                        if w == u:
                            break
                    n_comp += 1
                    comp_ptr[n_comp] = n_out
                depth -= 1
                if depth >= 0:
                    parent = call[depth]
                    if low[u] < low[parent]:
                        low[parent] = low[u]
    return order[:n_out], comp_ptr[:n_comp + 1]



def _layout(ind: Any, Fm: np.ndarray, arr: tuple[np.ndarray, ...], order: np.ndarray,
            key: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]] | None:
    """The arrays renumbered in component order (:mod:`._kernels_layout`), or None when F's
    transitions fit the caches (or are too many to copy); kept on the model for the last F, as
    its components.

    Above ``MAX_ENTRIES`` only when ``key`` ordered the components (the order then has no
    locality left in the original numbering: G(1000)'s worst case swept by distance, 137
    against 24 ms per sweep) and the copy takes at most a quarter of the memory the process may
    still allocate.
    """
    from jostle._validate import available_memory
    from jostle.analysis import _kernels_layout

    n = len(arr[0]) - 1
    entries = len(arr[6]) * (len(order) / max(n, 1))
    if entries < _kernels_layout.MIN_ENTRIES:
        return None
    if entries > _kernels_layout.MAX_ENTRIES:
        avail = available_memory()
        copy = sum(a.nbytes for a in arr) * (len(order) / max(n, 1))
        if key is None or avail is None or 4 * copy > avail:
            return None
    return _kept(ind, "_kernel_layout", Fm, arr,
                 lambda: _kernels_layout.renumbered(arr, order, Fm), key)


def _kept(ind: Any, attr: str, Fm: np.ndarray, arr: tuple[np.ndarray, ...], make: Any,
          order_key: np.ndarray | None = None) -> Any:
    """``make()``, kept on the model under ``attr`` for the last (F, arrays, ordering key) it
    was made for."""
    key = Fm.tobytes() + (b"" if order_key is None else b"|" + order_key.tobytes())
    got = getattr(ind, attr, None) if ind is not None else None
    if got is not None and got[0] == key and got[1] is arr:
        return got[2]
    out = make()
    if ind is not None:
        try:
            object.__setattr__(ind, attr, (key, arr, out))
        except (AttributeError, TypeError):  # pragma: no cover - slotted models
            pass
    return out


def _components(ind: Any, Fm: np.ndarray, arr: tuple[np.ndarray, ...],
                key: np.ndarray | None = None,
                unsorted: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(self-loop flags, states in component order, component pointers) of the graph on F,
    each component's states in increasing ``key`` (stably) when given; ``unsorted`` is this
    without a key, when the caller has it already.

    Kept on the model for the last F and key (Pmin solves its time bound and its value on the
    same F: the graph and its components are built once, not twice).
    """
    def make() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(arr[0]) - 1
        if unsorted is not None and key is not None:
            loop, order, comp_ptr = unsorted
            return loop, _sort_within(order, comp_ptr, key), comp_ptr
        ptr, adj, loop = _adjacency(n, Fm, arr[0], arr[1], arr[2], arr[4], arr[5], arr[6])
        order, comp_ptr = _tarjan(n, Fm, ptr, adj)
        if key is not None:
            order = _sort_within(order, comp_ptr, key)
        return loop, order, comp_ptr

    if key is not None:
        key = _w(key, np.int64)
    return _kept(ind, "_kernel_components", Fm, arr, make, key)


@_njit(cache=True, nogil=True, error_model="numpy")
def _sort_within(order: np.ndarray, comp_ptr: np.ndarray, key: np.ndarray) -> np.ndarray:
    """``order`` with each component's states sorted by ``key`` (stable: ties keep Tarjan's
    order).  A component whose keys span at most a few times its size is counting-sorted
    (the ranks of an attractor: G(300)'s 89 999 states 1.0 against 7-10 ms by merge sort),
    any other merge-sorted; both are stable, so the order is the same."""
    out = order.copy()
    for i in range(len(comp_ptr) - 1):
        a, b = comp_ptr[i], comp_ptr[i + 1]
        if b - a <= 1:
            continue
        seg = out[a:b].copy()
        lo = key[seg[0]]
        hi = lo
        for s in seg:
            lo = min(lo, key[s])
            hi = max(hi, key[s])
        if hi - lo <= 4 * (b - a):
            start = np.zeros(hi - lo + 2, dtype=np.int64)
            for s in seg:
                start[key[s] - lo + 1] += 1
            for k in range(1, len(start)):
                start[k] += start[k - 1]
            for s in seg:
                c = key[s] - lo
                out[a + start[c]] = s
                start[c] += 1
        else:
            idx = np.argsort(key[seg], kind="mergesort")
            for j in range(b - a):
                out[a + j] = seg[idx[j]]
    return out


@_njit(cache=True, nogil=True, error_model="numpy")
def _max_gap(ptr: np.ndarray) -> int:
    """The longest segment of a CSR pointer array (0 when there is none)."""
    best = 0
    for i in range(len(ptr) - 1):
        if ptr[i + 1] - ptr[i] > best:
            best = ptr[i + 1] - ptr[i]
    return best


def _big_summary(comp_ptr: np.ndarray, n_order: int, big: str) -> tuple[bool, int, int]:
    """``(has_big, largest, n_big)`` of the components ``comp_ptr``: whether ``big`` hands one
    of them to a whole-set engine, the largest one's size, and how many it hands over (for
    "all", those of more than one state: a single state with a self-loop is one too there,
    and is not counted).  One difference of the sizes per solve, where three reductions were
    6% of csma.2-2's best case (0.36 ms, sampled)."""
    if len(comp_ptr) < 2:
        return False, 0, 0
    size = np.diff(comp_ptr)
    largest = int(size.max())
    if big == "none":
        return False, largest, 0
    if big == "all":
        return True, largest, int((size > 1).sum())
    if largest < BIG_MIN or 2 * largest < n_order:
        return False, largest, 0
    return True, largest, int(((2 * size >= n_order) & (size >= BIG_MIN)).sum())
