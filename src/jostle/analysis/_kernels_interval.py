"""The interval Bellman operator in one compiled pass (issue 17).

Split from :mod:`jostle.analysis._kernels` (whose flat-array conventions and numba stand-in it
shares).  :func:`jostle.analysis._interval_bellman._sweep` and ``_bellman`` in NumPy solve the
adversary's inner problem for all rows at once (padded sorts, gathers, cumulative sums) and then
reduce over rows, pairs and sensor choices: about a dozen array passes per sweep, 1.2 ms on the
grid G(150) with ``± 0.05`` intervals against 0.25 ms for the point model's sweep.  Here every
state is one loop over its sensor choices, pairs, rows and entries:

* a row without freedom (point intervals, radius 0) is its fixed member's expectation;
* a free row keeps its entries in the adversary's order of preference (``order``, one slice per
  row, kept between calls) and restores it by insertion sort, linear when the values changed the
  order little (policy and value iteration change few orders per step); then the member is the
  greedy fill of :meth:`~jostle.model.ambiguity.IntervalSet.extreme` (lower bounds plus the free
  budget poured into the most preferred successors' slack) or of
  :meth:`~jostle.model.ambiguity.L1BallSet.extreme` (mass ``min(r/2, 1 - c_t)`` moved to the
  most preferred successor ``t`` from the least preferred ones);
* ties are broken by entry index (the NumPy path's stable sort), so both paths pick the same
  vertex; ``0 * inf`` counts as 0 (an unreachable infinite successor costs nothing).

Nothing here is trusted on its own: the callers' certificates (Bellman residuals) judge every
value, and the tests hold both paths to the same values and choices.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import _njit, _w, available, ro
from jostle.analysis._kernels_qual import _transpose

__all__ = ["IntervalArrays", "available", "bellman", "reverse_bfs", "sweep", "system", "warm"]


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _before(a: int, b: int, v: np.ndarray, succ: np.ndarray, maximize: bool,
            interval: bool) -> bool:
    """Entry ``a`` strictly precedes entry ``b`` in the adversary's preference (ties: the lower
    index first for intervals, the higher for L1 balls: the NumPy path's stable sorts)."""
    va = v[succ[a]]
    vb = v[succ[b]]
    if va == vb:
        return (a < b) if interval else (a > b)
    return (va > vb) if maximize else (va < vb)


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _fill(lo: int, hi: int, bud: float, v: np.ndarray, maximize: bool, interval: bool,
          succ: np.ndarray, base: np.ndarray, slack: np.ndarray, order: np.ndarray,
          probs: np.ndarray) -> None:
    """The adversary's member of the free row of entries ``lo:hi`` written to ``probs`` (the
    fill as the NumPy path's: ``cumsum(x) - x`` before each entry).  Called from a loop of
    its own over the free rows: inlined into the loop over states, it made the whole pass 4x
    slower even on rows that never enter it (G(150): 2.2 against 0.5 ms per sweep)."""
    # insertion sort of the row's slice of ``order`` (nearly sorted from the last call)
    for j in range(lo + 1, hi):
        e = order[j]
        i = j - 1
        while i >= lo and _before(e, order[i], v, succ, maximize, interval):
            order[i + 1] = order[i]
            i -= 1
        order[i + 1] = e
    acc = 0.0
    if interval:
        for j in range(lo, hi):
            k = order[j]
            s = slack[k]
            acc += s
            add = bud - (acc - s)
            add = 0.0 if add < 0.0 else add
            probs[k] = base[k] + (s if add > s else add)
        return
    t = order[lo]
    eps = 1.0 - base[t]
    eps = bud if bud < eps else eps
    eps = 0.0 if eps < 0.0 else eps
    for j in range(hi - 1, lo, -1):
        k = order[j]
        c = base[k]
        acc += c
        take = eps - (acc - c)
        take = 0.0 if take < 0.0 else take
        probs[k] = c - (c if take > c else take)
    probs[t] = base[t] + eps


@_njit(cache=True, nogil=True, error_model="numpy")
def _pass(v: np.ndarray, out: np.ndarray, active: np.ndarray, cost: float, maximize: bool,
          interval: bool, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
          w_val: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
          base: np.ndarray, slack: np.ndarray, budget: np.ndarray, free_rows: np.ndarray,
          order: np.ndarray, probs: np.ndarray, write: bool, sc_out: np.ndarray,
          row_out: np.ndarray) -> None:
    """``out[s] = cost + ext_c sum_w w ext_r E_member(r)[v]`` at the ``active`` states (the
    others untouched), the members of their rows written to ``probs``; with ``write``, the
    first extremal row of each of their pairs and their first extremal sensor choice too."""
    inf = np.inf
    for i in range(len(free_rows)):  # the members first: a loop of its own (see _fill)
        r = free_rows[i]
        _fill(row_ptr[r], row_ptr[r + 1], budget[r], v, maximize, interval, succ, base, slack,
              order, probs)
    for s in range(len(active)):
        if not active[s]:
            continue
        best = -inf if maximize else inf
        bc = sc_ptr[s]
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            z = 0.0
            for e in range(w_ptr[c], w_ptr[c + 1]):
                pr = w_idx[e]
                bq = -inf if maximize else inf
                br = pair_ptr[pr]
                for r in range(pair_ptr[pr], pair_ptr[pr + 1]):
                    lo, hi = row_ptr[r], row_ptr[r + 1]
                    q = 0.0  # the expectation in entry order, as SciPy's product
                    for k in range(lo, hi):
                        p = probs[k]
                        if p > 0.0:
                            q += p * v[succ[k]]
                    if (maximize and q > bq) or (not maximize and q < bq):
                        bq = q
                        br = r
                if write:
                    row_out[pr] = br
                z += w_val[e] * bq
            if (maximize and z > best) or (not maximize and z < best):
                best = z
                bc = c
        out[s] = cost + best
        if write:
            sc_out[s] = bc


@_njit(cache=True, nogil=True, error_model="numpy")
def _reverse_bfs(n: int, src: np.ndarray, dst: np.ndarray, keep: np.ndarray,
                 target: np.ndarray) -> np.ndarray:
    """Breadth-first distance to ``target`` along the ``keep`` edges ``src -> dst`` (``inf``
    where no path): the kept edges grouped by head with the counting-sort transpose (each edge
    a row of its own), then one queue."""
    heads = np.empty(len(src), dtype=np.int64)
    tails = np.empty(len(src), dtype=np.int64)
    z = 0
    for e in range(len(src)):
        if keep[e]:
            heads[z] = dst[e]
            tails[z] = src[e]
            z += 1
    cnt, edge = _transpose(n, np.arange(z + 1), heads[:z])
    dist = np.full(n, np.inf)
    queue = np.empty(n, dtype=np.int64)
    tail = 0
    for s in range(n):
        if target[s]:
            dist[s] = 0.0
            queue[tail] = s
            tail += 1
    head = 0
    while head < tail:
        t = queue[head]
        head += 1
        d = dist[t] + 1.0
        for j in range(cnt[t], cnt[t + 1]):
            s = tails[edge[j]]
            if dist[s] == np.inf:
                dist[s] = d
                queue[tail] = s
                tail += 1
    return dist


def reverse_bfs(n: int, src: np.ndarray, dst: np.ndarray, keep: np.ndarray,
                target: np.ndarray) -> np.ndarray:
    """:func:`_reverse_bfs` on the kernels' array types (numba required)."""
    return _reverse_bfs(int(n), ro(src, np.int64), ro(dst, np.int64), _w(keep, np.bool_),
                        _w(target, np.bool_))


def system(arr: IntervalArrays, F: np.ndarray, goal: np.ndarray, sc: np.ndarray,
           rows: np.ndarray, probs: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """``I - P_FF`` of the chain of a fixed choice (``probs`` the members) for the states of the
    mask ``F`` (in index order), as CSR with the diagonal first in each row and duplicates
    summed: ``(indptr, indices, data, to_goal, leaves)``, ``to_goal`` each F state's mass into
    the goal, ``leaves`` whether any mass leaves F and the goal.

    The point engine's component matrix (:func:`jostle.analysis._kernels_pi._policy_matrix`),
    whose right-hand side ``cost + P_out v`` gives both masses at once with ``cost = 0``,
    ``v = 1`` on the goal and ``2^100`` off F and the goal: ``rhs <= 1`` (up to rounding) unless
    some mass leaves, and then ``rhs >= 2^100`` times that mass, far above 2 for any mass above
    ``2^-99``; a zero-probability entry adds nothing."""
    from jostle.analysis._kernels_pi import _policy_matrix

    n = len(F)
    idx, pos = _positions(F)
    v = np.where(goal, 1.0, np.where(F, 0.0, _LEAVE))
    M = arr.model
    indptr, indices, data, rhs = _policy_matrix(idx, pos, v, np.zeros(n), _w(sc, np.int64),
                                                _w(rows, np.int64), M[1], M[2], M[3], M[5],
                                                M[6], ro(probs, np.float64))
    return indptr, indices, data, rhs, bool((rhs > 2.0).any())


def _positions(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The states of the mask ``F`` in index order, and each state's position among them (-1
    off F)."""
    idx = np.flatnonzero(F)
    pos = np.full(len(F), -1, dtype=np.int64)
    pos[idx] = np.arange(len(idx))
    return idx, pos


#: the value off F and the goal in :func:`system` (a power of two: exact products)
_LEAVE = 2.0 ** 100


class IntervalArrays:
    """The flat arrays of an interval model as the kernels take them, built once per model,
    with each quantifier's kept row orders (``order``; identity at first).

    ``base``/``slack``/``budget``/``free`` as :class:`jostle.analysis._interval_bellman._Inner`:
    for intervals the lower bounds, ``u - l`` and ``1 - sum l`` (free when both the budget and
    the slack are positive); for L1 balls the centre and ``r / 2`` (free when ``r > 0`` and the
    row has two entries or more).
    """

    def __init__(self, im: Any, base: np.ndarray, slack: np.ndarray, budget: np.ndarray,
                 free: np.ndarray, interval: bool) -> None:
        ind, m, a = im.induced, im.induced.model, im.ambiguity
        W = ind.W
        self.model = (ro(ind.sc_ptr, np.int64), ro(W.indptr, np.int64), ro(W.indices, np.int64),
                      ro(W.data, np.float64), ro(m.pair_ptr, np.int64), ro(a.row_ptr, np.int64),
                      ro(a.succ, np.int64), ro(base, np.float64), ro(slack, np.float64),
                      ro(budget, np.float64), ro(np.flatnonzero(free), np.int64))
        self.interval = bool(interval)
        self.nnz = int(a.nnz)
        self.n_pairs = int(m.n_pairs)
        self.order: dict[bool, np.ndarray] = {}
        self.probs: dict[bool, np.ndarray] = {}

    def sweep(self, v: np.ndarray, goal: np.ndarray, **kw: Any) -> np.ndarray:
        """:func:`sweep` on these arrays."""
        return sweep(self, v, goal, **kw)

    def bellman(self, v: np.ndarray, goal: np.ndarray, **kw: Any
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:func:`bellman` on these arrays."""
        return bellman(self, v, goal, **kw)

    def system(self, F: np.ndarray, goal: np.ndarray, sc: np.ndarray, rows: np.ndarray,
               probs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """:func:`system` on these arrays."""
        return system(self, F, goal, sc, rows, probs)

    def proper(self, F: np.ndarray, sc: np.ndarray, rows: np.ndarray, probs: np.ndarray
               ) -> bool:
        """Whether every state of ``F`` reaches a state off F through positive-probability
        moves of the choice: the point engine's test
        (:func:`jostle.analysis._kernels_pi._proper`) with the members as the rows."""
        from jostle.analysis._kernels_pi import _proper

        idx, pos = _positions(F)
        M = self.model
        return bool(_proper(idx, pos, _w(sc, np.int64), _w(rows, np.int64), M[1], M[2], M[3],
                            M[5], M[6], ro(probs, np.float64)))

    def _state(self, maximize: bool) -> tuple[np.ndarray, np.ndarray]:
        if maximize not in self.order:
            self.order[maximize] = np.arange(self.nnz, dtype=np.int64)
            self.probs[maximize] = np.array(self.model[7], dtype=np.float64)
        return self.order[maximize], self.probs[maximize]


def _start(v: np.ndarray, goal: np.ndarray, fixed: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray]:
    """The output before the pass (0 on the goal, ``v`` on ``fixed`` and there only: as the
    NumPy path's ``out[goal] = 0; out[fixed] = v[fixed]``) and the states the pass computes."""
    act = ~np.asarray(goal, dtype=bool)
    out = v.copy()
    if fixed is None:
        out[~act] = 0.0
        return out, act
    fx = np.asarray(fixed, dtype=bool)
    out[~act & ~fx] = 0.0
    return out, np.ascontiguousarray(act & ~fx)


_NO_INT = np.zeros(0, dtype=np.int64)


def sweep(arr: IntervalArrays, v: np.ndarray, goal: np.ndarray, *, maximize: bool,
          cost: float = 1.0, fixed: np.ndarray | None = None, probs: np.ndarray | None = None
          ) -> np.ndarray:
    """The Bellman step of :func:`jostle.analysis._interval_bellman._sweep`: ``cost`` plus the
    adversary's extremum at every state, 0 on the goal, ``v`` on ``fixed``; with ``probs``, every
    row's member fixed to them (no row is sorted)."""
    v = np.array(v, dtype=np.float64)  # writable: one signature (see _kernels.ro)
    out, act = _start(v, goal, fixed)
    order, mine = arr._state(maximize)
    model = arr.model
    if probs is not None:
        mine = _w(probs, np.float64)
        model = (*model[:10], _NO_INT)
    _pass(v, out, act, float(cost), maximize, arr.interval,
          *model, order, mine, False, _NO_INT, _NO_INT)
    return out


def bellman(arr: IntervalArrays, v: np.ndarray, goal: np.ndarray, *, maximize: bool,
            cost: float = 1.0, fixed: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sweep` with the choices: ``(values, sensor choice per state, row per pair, member
    probabilities per entry)``.  The member is written for the rows of the active states' pairs;
    other entries keep the last member written (the fixed states' choices are never used).  The
    probabilities are a fresh copy; sensor choices and rows of inactive states are their
    first."""
    v = np.array(v, dtype=np.float64)
    out, act = _start(v, goal, fixed)
    order, probs = arr._state(maximize)
    sc_ptr, pair_ptr = arr.model[0], arr.model[4]
    sc = np.array(sc_ptr[:-1], dtype=np.int64)
    rows = np.array(pair_ptr[:-1], dtype=np.int64)
    _pass(v, out, act, float(cost), maximize, arr.interval,
          *arr.model, order, probs, True, sc, rows)
    return out, sc, rows, probs.copy()


def warm() -> None:
    """Compile (or load from numba's cache) every kernel through the wrappers the analyses call
    (so with the same argument types), on a two-state model: both set kinds, both quantifiers,
    the fixed-member step."""
    if not available():
        return
    f64, i64 = np.float64, np.int64
    ptr = ro(np.array([0, 1, 1]), i64)
    one = ro(np.array([0, 1]), i64)
    goal = np.array([False, True])
    v = np.array([1.0, 0.0])
    for interval in (True, False):
        arr = IntervalArrays.__new__(IntervalArrays)
        arr.model = (ptr, ro(np.array([0, 1]), i64), ro(np.array([0]), i64),
                     ro(np.array([1.0]), f64), one, ro(np.array([0, 2]), i64),
                     ro(np.array([0, 1]), i64), ro(np.array([0.2, 0.3]), f64),
                     ro(np.array([0.3, 0.4]), f64), ro(np.array([0.5]), f64),
                     ro(np.array([0]), i64))
        arr.interval, arr.nnz, arr.n_pairs, arr.order, arr.probs = interval, 2, 1, {}, {}
        for maximize in (True, False):
            _, sc, rows, probs = bellman(arr, v, goal, maximize=maximize, fixed=goal)
            sweep(arr, v, goal, maximize=maximize)
            sweep(arr, v, goal, maximize=maximize, cost=0.0, fixed=goal, probs=probs)
        system(arr, ~goal, goal, sc, rows, probs)
        arr.proper(~goal, sc, rows, probs)
    reverse_bfs(2, np.array([0]), np.array([1]), np.array([True]), goal)
