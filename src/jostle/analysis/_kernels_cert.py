"""The certificates' near-optimal choices in one compiled pass (issue 11).

Split from :mod:`jostle.analysis._kernels` (whose flat-array conventions and numba stand-in it
shares).  The time bounds of :mod:`jostle.analysis._topo` (:func:`~jostle.analysis._topo.
_near_optimal_time`, :func:`~jostle.analysis._topo._per_state_bracket`) solve over the choices
within ``delta`` of the best w.r.t. ``v``; in NumPy the masks and the compacted arrays took a
dozen array passes and SciPy products (3.3 ms of tireworld.17's 16 ms Pmax, 8 670 states).
:func:`near_optimal_arrays` makes the same arrays in two passes over the model: the same
products in the same order (CSR order, as SciPy's), so the same masks bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import _cached_arrays, _njit, is_simple, ro

__all__ = ["acyclic_bracket", "near_optimal_arrays", "state_gamma", "warm"]


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _segment_best(lo: int, hi: int, ent_ptr: np.ndarray, idx: np.ndarray, val: np.ndarray,
                  x: np.ndarray, out: np.ndarray, maximize: bool) -> float:
    """``out[r] = sum_k val[k] x[idx[k]]`` over ``ent_ptr[r]:ent_ptr[r+1]`` for ``r`` in
    ``lo:hi`` (in CSR order, as SciPy's product), and the best of them (the first on ties)."""
    b = 0.0
    for r in range(lo, hi):
        y = 0.0
        for k in range(ent_ptr[r], ent_ptr[r + 1]):
            y += val[k] * x[idx[k]]
        out[r] = y
        if r == lo or (maximize and y > b) or (not maximize and y < b):
            b = y
    return b


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _copy(lo: int, hi: int, idx: np.ndarray, val: np.ndarray, idx2: np.ndarray,
          val2: np.ndarray, z: int) -> int:
    """Entries ``lo:hi`` of (idx, val) appended to (idx2, val2) at ``z``; the new end."""
    for k in range(lo, hi):
        idx2[z] = idx[k]
        val2[z] = val[k]
        z += 1
    return z


@_njit(cache=True, nogil=True, error_model="numpy")
def _near_optimal(F: np.ndarray, v: np.ndarray, maximize: bool, bound: float,
                  sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
                  pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray
                  ) -> tuple[np.ndarray, ...]:
    """The arrays keeping, at the states of ``F``, the rows and sensor choices within
    ``bound`` (``delta + sl``); states off F keep no choice (the solves read only their values),
    except on a simple model, where they keep their one choice and no row.

    A row is kept when ``|q_r - best_p| * wmin_p <= bound`` (``best_p`` the pair's best row,
    ``wmin_p`` the smallest weight a sensor choice gives the pair, 1 when none does); a sensor
    choice when ``|z_c - best_s| <= bound`` (``z_c`` its weighted pair values, ``best_s`` the
    state's best).  Pairs keep their global numbering (those no state of F executes get no
    row); rows and entries are compacted.
    """
    n = len(sc_ptr) - 1
    n_pairs = len(pair_ptr) - 1
    used = np.zeros(n_pairs, dtype=np.bool_)
    for s in range(n):
        if F[s]:
            for e in range(w_ptr[sc_ptr[s]], w_ptr[sc_ptr[s + 1]]):
                used[w_idx[e]] = True
    q = np.empty(len(row_ptr) - 1)
    best = np.zeros(n_pairs)
    for p in range(n_pairs):
        if not used[p]:
            continue
        best[p] = _segment_best(pair_ptr[p], pair_ptr[p + 1], row_ptr, succ, prob, v, q,
                                maximize)
    wmin = np.ones(n_pairs)
    for e in range(len(w_idx)):
        if w_val[e] < wmin[w_idx[e]]:
            wmin[w_idx[e]] = w_val[e]
    pair_ptr2 = np.empty(n_pairs + 1, dtype=np.int64)
    pair_ptr2[0] = 0
    kr = 0
    ke = 0
    for p in range(n_pairs):
        if used[p]:
            for r in range(pair_ptr[p], pair_ptr[p + 1]):
                if abs(q[r] - best[p]) * wmin[p] <= bound:
                    kr += 1
                    ke += row_ptr[r + 1] - row_ptr[r]
        pair_ptr2[p + 1] = kr
    row_ptr2 = np.empty(kr + 1, dtype=np.int64)
    succ2 = np.empty(ke, dtype=np.int64)
    prob2 = np.empty(ke, dtype=np.float64)
    row_ptr2[0] = 0
    j = 0
    z_ = 0
    for p in range(n_pairs):
        if not used[p]:
            continue
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            if abs(q[r] - best[p]) * wmin[p] <= bound:
                z_ = _copy(row_ptr[r], row_ptr[r + 1], succ, prob, succ2, prob2, z_)
                j += 1
                row_ptr2[j] = z_
    n_sc = len(w_ptr) - 1
    z = np.empty(n_sc)
    sc_ptr2 = np.empty(n + 1, dtype=np.int64)
    sc_ptr2[0] = 0
    w_ptr2 = np.empty(n_sc + 1, dtype=np.int64)
    w_ptr2[0] = 0
    w_idx2 = np.empty(len(w_idx), dtype=np.int64)
    w_val2 = np.empty(len(w_val), dtype=np.float64)
    kc = 0
    kw = 0
    # on a simple model (:func:`~jostle.analysis._kernels.is_simple`) a state off F keeps its one
    # sensor choice (its pair has no row): the arrays stay simple, whose sweeps skip two levels
    # (zeroconf.1000-8-true's time bound: 27 against 12 us per sweep of 1 300 states)
    simple = is_simple(sc_ptr, w_ptr, w_val)
    for s in range(n):
        if simple and not F[s]:
            kw = _copy(w_ptr[s], w_ptr[s + 1], w_idx, w_val, w_idx2, w_val2, kw)
            kc += 1
            w_ptr2[kc] = kw
        elif F[s]:
            b = _segment_best(sc_ptr[s], sc_ptr[s + 1], w_ptr, w_idx, w_val, best, z, maximize)
            for c in range(sc_ptr[s], sc_ptr[s + 1]):
                if abs(z[c] - b) <= bound:
                    kw = _copy(w_ptr[c], w_ptr[c + 1], w_idx, w_val, w_idx2, w_val2, kw)
                    kc += 1
                    w_ptr2[kc] = kw
        sc_ptr2[s + 1] = kc
    return (sc_ptr2, w_ptr2[:kc + 1].copy(), w_idx2[:kw].copy(), w_val2[:kw].copy(), pair_ptr2,
            row_ptr2, succ2, prob2)


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def state_gamma(s: int, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
                pair_ptr: np.ndarray, row_ptr: np.ndarray) -> float:
    """``(K + 4) eps`` of state ``s``, its own ``K``: its longest row plus its largest sensor
    choice (the relative rounding of a Bellman value there, :func:`acyclic_bracket`)."""
    k_row = 1
    k_w = 1
    for c in range(sc_ptr[s], sc_ptr[s + 1]):
        k_w = max(k_w, w_ptr[c + 1] - w_ptr[c])
        for e in range(w_ptr[c], w_ptr[c + 1]):
            p = w_idx[e]
            for r in range(pair_ptr[p], pair_ptr[p + 1]):
                k_row = max(k_row, row_ptr[r + 1] - row_ptr[r])
    return (k_row + k_w + 4) * 2.220446049250313e-16


@_njit(cache=True, nogil=True, error_model="numpy")
def _acyclic_bracket(F: np.ndarray, lo: np.ndarray, hi: np.ndarray, mid: np.ndarray,
                     maximize: bool, row_max: bool, cost: float, cap: float, order: np.ndarray,
                     comp_ptr: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray,
                     w_idx: np.ndarray, w_val: np.ndarray, pair_ptr: np.ndarray,
                     row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray,
                     sc_choice: np.ndarray, row_choice: np.ndarray) -> bool:
    """``lo`` and ``hi`` on F, successors first, each state's Bellman value (``cost`` per step
    plus the best choice) on the bounds widened by its rounding error and kept within
    ``[0, cap]``, and in ``mid`` the plain floating-point value (the same operations on the
    successors' values, unwidened: within the bounds, as rounding is monotone; a chain of
    certain steps keeps its integers); False where a state cannot be bounded so (a component
    of more than one state, or a self-loop where a choice mixes pairs: :func:`acyclic_bracket`).
    ``sc_choice`` and ``row_choice`` get the best choices (first best wins), in place, on the
    bound that bounds their own value: the lower with ``maximize`` (``lower <= T_sigma
    lower``), else the upper.  One walk over the transitions serves the three (a helper called
    per bound cost 3x in numba's reference counting of its array arguments)."""
    inf = np.inf
    eps = 2.220446049250313e-16
    tiny1 = 2.2250738585072014e-308
    done = np.zeros(len(F), dtype=np.bool_)
    for i in range(len(comp_ptr) - 1):
        if comp_ptr[i + 1] - comp_ptr[i] != 1:
            return False
        s = order[comp_ptr[i]]
        gam = state_gamma(s, sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr)  # the state's own K
        tiny = (gam / eps) * tiny1
        b_lo = -inf if maximize else inf
        b_hi = b_lo
        b_mid = b_lo
        c0 = sc_ptr[s]
        # one choice executing one pair of weight 1: its rows' self-loops may be solved, each
        # row then carrying the cost (the rows' best of (cost + q_r) / (1 - S_r) is the fixed
        # point of max_r (cost + q_r + S_r x), and of the min likewise)
        own = (sc_ptr[s + 1] - c0 == 1 and w_ptr[c0 + 1] - w_ptr[c0] == 1
               and w_val[w_ptr[c0]] == 1.0)
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            z_lo = 0.0
            z_hi = 0.0
            z_mid = 0.0
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[e]
                q_lo = -inf if row_max else inf
                q_hi = q_lo
                q_mid = q_lo
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    x_lo = 0.0
                    x_hi = 0.0
                    x_mid = 0.0
                    S = 0.0
                    for k in range(row_ptr[r], row_ptr[r + 1]):
                        t = succ[k]
                        if t == s:
                            S += prob[k]
                        elif F[t] and not done[t]:
                            return False
                        else:
                            x_lo += prob[k] * lo[t]
                            x_hi += prob[k] * hi[t]
                            x_mid += prob[k] * mid[t]
                    if own:
                        x_lo = cost + x_lo
                        x_hi = cost + x_hi
                        x_mid = cost + x_mid
                    if S > 0.0:
                        if not (own and 1.0 - S > 8.0 * gam):
                            return False
                        er = gam / (1.0 - S) + 4.0 * eps  # S errs by gam S: 1 - S by gam S/(1-S)
                        x_lo = x_lo / (1.0 - S) * (1.0 - er)
                        x_hi = x_hi / (1.0 - S) * (1.0 + er)
                        x_mid = x_mid / (1.0 - S)
                    if (row_max and x_mid > q_mid) or (not row_max and x_mid < q_mid):
                        q_mid = x_mid
                    if (row_max and x_lo > q_lo) or (not row_max and x_lo < q_lo):
                        q_lo = x_lo
                        if maximize:
                            row_choice[p] = r
                    if (row_max and x_hi > q_hi) or (not row_max and x_hi < q_hi):
                        q_hi = x_hi
                        if not maximize:
                            row_choice[p] = r
                z_lo += w_val[e] * q_lo
                z_hi += w_val[e] * q_hi
                z_mid += w_val[e] * q_mid
            if (maximize and z_lo > b_lo) or (not maximize and z_lo < b_lo):
                b_lo = z_lo
                if maximize:
                    sc_choice[s] = c
            if (maximize and z_hi > b_hi) or (not maximize and z_hi < b_hi):
                b_hi = z_hi
                if not maximize:
                    sc_choice[s] = c
            if (maximize and z_mid > b_mid) or (not maximize and z_mid < b_mid):
                b_mid = z_mid
        if not own:
            b_lo = cost + b_lo
            b_hi = cost + b_hi
            b_mid = cost + b_mid
        if not (np.isfinite(b_lo) and np.isfinite(b_hi)):
            return False
        lo[s] = max(0.0, np.nextafter(b_lo * (1.0 - gam - 4.0 * eps) - tiny, -inf))
        hi[s] = min(cap, np.nextafter(b_hi * (1.0 + gam + 4.0 * eps) + tiny, inf))
        mid[s] = min(max(b_mid, lo[s]), hi[s])
        done[s] = True
    return True


def acyclic_bracket(ind: Any, F: np.ndarray, outside: np.ndarray, *, maximize: bool,
                    cost: float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Certified ``(lower, upper, value, sensor choices, rows)`` of Pmin (Pmax with
    ``maximize``), or with ``cost > 0`` of the expected accumulated cost (``outside`` its
    values off F, ``inf`` allowed), on an F whose every strongly connected component is one
    state, in one pass, successors first (the value the plain floating-point one), with the
    best choices (sensor choice per state, row per pair; the first choices where F executes
    nothing) on the bound that bounds their value (the lower with ``maximize``, else the
    upper); None otherwise.

    Where F has no cycle but self-loops, the value is the Bellman operator applied once, in
    topological order, to exact values: the lower bound takes it on the successors' lower
    bounds and the upper on their upper bounds (the operator is monotone), each widened by its
    rounding error.  Every term is a product of non-negative numbers, so a sum of ``K`` of them
    errs by at most ``K eps`` of itself (``K``: the state's longest row plus its largest
    sensor choice, plus four, as :func:`jostle.analysis._topo._row_terms` takes over the whole
    model), and an underflowing product by at most the smallest normal number.  A self-loop
    with mass ``S`` at a state with one choice and one pair is solved in place, ``q / (1 - S)``,
    where ``1 - S`` errs by ``K eps S / (1 - S)`` of itself.  The per-state residual certificate
    needs a second solve over the near-optimal choices and two residual passes for the same
    figures (beb.3-4-3's Pmin: 0.52 against 0.1 ms, measured).  The components are the ones the
    value's solve uses (kept on the model).
    """
    from jostle.analysis._kernels_graph import _components

    arr = _cached_arrays(ind)
    Fm = np.ascontiguousarray(F, dtype=np.bool_)
    _, order, comp_ptr = _components(ind, Fm, arr)
    if len(comp_ptr) - 1 != len(order):  # a cycle somewhere
        return None
    lo = np.array(outside, dtype=np.float64)
    hi = lo.copy()
    mid = lo.copy()
    sc = arr[0][:-1].copy()
    rows = arr[4][:-1].copy()
    ok = _acyclic_bracket(Fm, lo, hi, mid, bool(maximize), bool(maximize), float(cost),
                          1.0 if cost == 0.0 else np.inf, order, comp_ptr, *arr[:8], sc, rows)
    return (lo, hi, mid, sc, rows) if ok else None


def near_optimal_arrays(ind: Any, F: np.ndarray, v: np.ndarray, *, maximize: bool,
                        delta: float, sl: float) -> tuple[np.ndarray, ...]:
    """The kernel arrays of ``ind`` keeping, at the states of ``F``, only the choices within
    ``delta`` of the best w.r.t. ``v`` (:func:`jostle.analysis._topo.near_optimal_masks`;
    ``v`` finite), and no choice off F."""
    out = _near_optimal(np.ascontiguousarray(F, dtype=np.bool_),
                        np.ascontiguousarray(v, dtype=np.float64), bool(maximize),
                        float(delta + sl), *_cached_arrays(ind))
    return tuple(ro(a) for a in out)


def warm(sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
         pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray) -> None:
    """Compile (or load) the kernel on the two-state model of :func:`._kernels.warm`."""
    n = len(sc_ptr) - 1
    _near_optimal(np.ones(n, dtype=np.bool_), np.zeros(n), True, 1.0, sc_ptr, w_ptr, w_idx,
                  w_val, pair_ptr, row_ptr, succ, prob)
    one = np.ones(1, dtype=np.int64)
    _acyclic_bracket(np.zeros(n, dtype=np.bool_), np.zeros(n), np.zeros(n), np.zeros(n), True,
                     True, 0.0,
                     1.0, one[:0], one, sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob,
                     sc_ptr[:-1].copy(), pair_ptr[:-1].copy())
