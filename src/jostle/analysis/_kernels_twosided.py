"""Interval iteration: Pmin and Pmax swept from both sides to a certified gap (issue 11).

Split from :mod:`jostle.analysis._kernels` (whose flat-array conventions and numba stand-in it
shares).  Where every adversary leaves ``F`` almost surely (Pmin's uncertain set; Pmax's maybe
set without end components), the Bellman operator ``T`` has one fixed point on ``F``, the
value, and ``T^k x`` tends to it from any start.  So a sub-solution (``x <= T x``) lies below
the value and a super-solution (``x >= T x``) above it: ``x <= T x <= T^2 x <= ...``.  The
lower bound starts at 0 and the upper at 1 (both so, values being probabilities), and
Gauss-Seidel sweeps each, component by component in topological order (Haddad and Monmege,
Interval iteration algorithm for MDPs and IMDPs, TCS 2018; Baier et al., CAV 2017), until
``upper - lower`` meets the gap asked for at every state of the component.

Each update keeps its side's property exactly, rounding included:

* a state's new value is the operator on the current bounds, widened by its rounding error
  as in :func:`jostle.analysis._kernels_cert.acyclic_bracket` (``K eps`` of itself, ``K`` its
  longest row plus its largest sensor choice plus four; an underflowing product by the
  smallest normal number; then one ulp outwards), and at a state with one choice of one pair
  the self-loops are solved in place: the best over the rows of ``q_r / (1 - S_r)`` is the
  fixed point of ``x -> max_r (q_r + S_r x)`` (of the min likewise), and ``1 - S`` errs by
  ``K eps S / (1 - S)`` of itself;
* it replaces the old value only when it is tighter (the lower bound only rises, the upper only
  falls).  The operator is monotone, so a value set from earlier bounds is still below (above)
  the operator on the later ones: ``lower <= T lower`` and ``upper >= T upper`` hold at every
  moment, with no check afterwards.  The same holds for the self-loop solve (``f(x) - x``
  decreases when every slope is below 1, so a point below the fixed point has ``f(x) >= x``).

The adversary recorded is the one that set each state's last lower bound (Pmax) or upper bound
(Pmin): by the same monotonicity ``lower <= T_sigma lower`` (``upper >= T_sigma upper``), so its
value is within the bracket too.  No extrapolation: a jump would not keep either property.

A component stops when every state's gap is at most half the tolerance, or at most the
tolerance once the gap shrinks by less than 1% a sweep (its limit is the gap the component
inherits from its successors, which may be near the tolerance already).  It gives up when the
gap's rate predicts more sweeps than the budget; the caller then certifies otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import (
    SWEEP_BUDGET,
    SWEEP_PER_STATE,
    _cached_arrays,
    _njit,
    _simple,
)
from jostle.analysis._kernels_cert import state_gamma

__all__ = ["interval_reach", "warm"]

_E = 2.220446049250313e-16
#: 2^-1020: from here up, ``(K / 2 + 4) eps`` of a value exceeds the underflow of ``K``
#: products (each at most 2^-1075)
_LOW = 8.900295434028806e-308


@_njit(cache=True, nogil=True, error_model="numpy")
def _prepare(F: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
             w_val: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
             prob: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per state of F, ``gam = (K + 4) eps`` (its own ``K``) and whether its self-loops are
    solved in place: it has one, and one sensor choice executing one pair of weight 1, and
    every row's ``1 - S > 8 gam``."""
    n = len(F)
    gam = np.zeros(n)
    solve = np.zeros(n, dtype=np.bool_)
    for s in range(n):
        if not F[s]:
            continue
        g = state_gamma(s, sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr)
        gam[s] = g
        c0 = sc_ptr[s]
        if sc_ptr[s + 1] - c0 != 1 or w_ptr[c0 + 1] - w_ptr[c0] != 1 or w_val[w_ptr[c0]] != 1.0:
            continue
        ok = True
        some = False
        p = w_idx[w_ptr[c0]]
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            S = 0.0
            for k in range(row_ptr[r], row_ptr[r + 1]):
                if succ[k] == s:
                    S += prob[k]
                    some = True
            if not 1.0 - S > 8.0 * g:
                ok = False
        solve[s] = ok and some
    return gam, solve


@_njit(cache=True, nogil=True, error_model="numpy")
def _sweep(states: np.ndarray, lo: np.ndarray, hi: np.ndarray, maximize: bool,
           gam: np.ndarray, solve: np.ndarray, atol: float, rtol: float,
           sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
           pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray,
           sc_choice: np.ndarray, row_choice: np.ndarray, row_tmp: np.ndarray) -> float:
    """One Gauss-Seidel sweep of both bounds over ``states`` (module docstring); returns the
    largest ``(upper - lower) / (atol + rtol lower)`` after it (inf where that is 0 and the
    gap is not)."""
    inf = np.inf
    worst = 0.0
    for j in range(len(states)):
        s = states[j]
        g = gam[s]
        own = solve[s]
        b_lo = -inf if maximize else inf
        b_hi = b_lo
        c_rec = sc_ptr[s]
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            z_lo = 0.0
            z_hi = 0.0
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[e]
                q_lo = -inf if maximize else inf
                q_hi = q_lo
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    x_lo = 0.0
                    x_hi = 0.0
                    S = 0.0
                    for k in range(row_ptr[r], row_ptr[r + 1]):
                        t = succ[k]
                        if own and t == s:
                            S += prob[k]
                        else:
                            x_lo += prob[k] * lo[t]
                            x_hi += prob[k] * hi[t]
                    if S > 0.0:
                        inv = 1.0 / (1.0 - S)
                        er = g * inv + 4.0 * _E
                        x_lo = x_lo * inv * (1.0 - er)
                        x_hi = x_hi * inv * (1.0 + er)
                    if maximize:
                        if x_lo > q_lo:
                            q_lo = x_lo
                            row_tmp[p] = r
                        if x_hi > q_hi:
                            q_hi = x_hi
                    else:
                        if x_lo < q_lo:
                            q_lo = x_lo
                        if x_hi < q_hi:
                            q_hi = x_hi
                            row_tmp[p] = r
                z_lo += w_val[e] * q_lo
                z_hi += w_val[e] * q_hi
            if maximize:
                if z_lo > b_lo:
                    b_lo = z_lo
                    c_rec = c
                if z_hi > b_hi:
                    b_hi = z_hi
            else:
                if z_lo < b_lo:
                    b_lo = z_lo
                if z_hi < b_hi:
                    b_hi = z_hi
                    c_rec = c
        # the rounding of the product itself is in the fifth eps; below _LOW the underflow
        # of a product (half the smallest subnormal) may exceed the relative widening
        n_lo = b_lo * (1.0 - g - 5.0 * _E) if b_lo >= _LOW else 0.0
        n_hi = min(1.0, b_hi * (1.0 + g + 5.0 * _E)) if b_hi >= _LOW else 4.0 * _LOW
        rec = False
        if n_lo > lo[s]:
            lo[s] = n_lo
            rec = maximize
        if n_hi < hi[s]:
            hi[s] = n_hi
            rec = rec or not maximize
        if rec:
            sc_choice[s] = c_rec
            for e in range(w_ptr[c_rec], w_ptr[c_rec + 1]):
                row_choice[w_idx[e]] = row_tmp[w_idx[e]]
        gap = hi[s] - lo[s]
        den = atol + rtol * lo[s]
        if gap > worst * den:  # a division only where the largest ratio grows
            worst = gap / den if den > 0.0 else inf
    return worst


@_njit(cache=True, nogil=True, error_model="numpy")
def _sweep_simple(states: np.ndarray, lo: np.ndarray, hi: np.ndarray, maximize: bool,
                  gam: np.ndarray, solve: np.ndarray, atol: float, rtol: float,
                  w_idx: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray,
                  succ: np.ndarray, prob: np.ndarray, row_choice: np.ndarray) -> float:
    """:func:`_sweep` on a simple model (one sensor choice executing one pair of weight 1 at
    every state, :func:`jostle.analysis._kernels.is_simple`): the two outer levels skipped,
    the same operations otherwise.  The row, the widening and the gap are written out in both
    sweeps: as inlined helpers returning pairs (``inline="always"``) they made interval
    iteration 5x slower (zeroconf.1000-8-true's Pmin, 18 sweeps: 1.5 against 0.28 ms)."""
    inf = np.inf
    worst = 0.0
    for j in range(len(states)):
        s = states[j]
        g = gam[s]
        own = solve[s]
        p = w_idx[s]
        q_lo = -inf if maximize else inf
        q_hi = q_lo
        r_rec = pair_ptr[p]
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            x_lo = 0.0
            x_hi = 0.0
            S = 0.0
            if own:
                for k in range(row_ptr[r], row_ptr[r + 1]):
                    t = succ[k]
                    if t == s:
                        S += prob[k]
                    else:
                        x_lo += prob[k] * lo[t]
                        x_hi += prob[k] * hi[t]
            else:
                for k in range(row_ptr[r], row_ptr[r + 1]):
                    t = succ[k]
                    x_lo += prob[k] * lo[t]
                    x_hi += prob[k] * hi[t]
            if S > 0.0:
                inv = 1.0 / (1.0 - S)
                er = g * inv + 4.0 * _E
                x_lo = x_lo * inv * (1.0 - er)
                x_hi = x_hi * inv * (1.0 + er)
            if maximize:
                if x_lo > q_lo:
                    q_lo = x_lo
                    r_rec = r
                if x_hi > q_hi:
                    q_hi = x_hi
            else:
                if x_lo < q_lo:
                    q_lo = x_lo
                if x_hi < q_hi:
                    q_hi = x_hi
                    r_rec = r
        b_lo = 1.0 * q_lo
        b_hi = 1.0 * q_hi
        n_lo = b_lo * (1.0 - g - 5.0 * _E) if b_lo >= _LOW else 0.0
        n_hi = min(1.0, b_hi * (1.0 + g + 5.0 * _E)) if b_hi >= _LOW else 4.0 * _LOW
        if n_lo > lo[s]:
            lo[s] = n_lo
            if maximize:
                row_choice[p] = r_rec
        if n_hi < hi[s]:
            hi[s] = n_hi
            if not maximize:
                row_choice[p] = r_rec
        gap = hi[s] - lo[s]
        den = atol + rtol * lo[s]
        if gap > worst * den:  # a division only where the largest ratio grows
            worst = gap / den if den > 0.0 else inf
    return worst


@_njit(cache=True, nogil=True, error_model="numpy")
def _solve(lo: np.ndarray, hi: np.ndarray, maximize: bool, simple: bool, order: np.ndarray,
           comp_ptr: np.ndarray, loop: np.ndarray, gam: np.ndarray, solve: np.ndarray,
           atol: float, rtol: float, budget: int, per_state: int,
           sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
           pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray,
           sc_choice: np.ndarray, row_choice: np.ndarray, row_tmp: np.ndarray
           ) -> tuple[bool, int, int]:
    """Every component, sinks first, to its stopping rule (module docstring); returns
    ``(done, components reached, total sweeps)``, done only when every state of F meets
    ``upper - lower <= atol + rtol lower``."""
    sweeps = 0
    n_comp = len(comp_ptr) - 1
    for i in range(n_comp):
        a, b = comp_ptr[i], comp_ptr[i + 1]
        states = order[a:b]
        m = b - a
        trivial = m == 1 and not loop[states[0]]  # one Bellman step on final successors
        max_sweeps = 1 if trivial else max(16, (budget + per_state * m) // m)
        hist = np.empty(max_sweeps)
        done = False
        for k in range(max_sweeps):
            if simple:
                G = _sweep_simple(states, lo, hi, maximize, gam, solve, atol, rtol, w_idx,
                                  pair_ptr, row_ptr, succ, prob, row_choice)
            else:
                G = _sweep(states, lo, hi, maximize, gam, solve, atol, rtol, sc_ptr, w_ptr,
                           w_idx, w_val, pair_ptr, row_ptr, succ, prob, sc_choice, row_choice,
                           row_tmp)
            sweeps += 1
            if trivial:
                done = True
                break
            hist[k] = G
            if G <= 0.5 or (G <= 1.0 and k > 0 and hist[k - 1] - G <= 0.01 * G):
                done = True
                break
            if k >= 16 and np.isfinite(G):
                rho = (G / hist[k - 8]) ** 0.125
                if not rho < 1.0 or k + np.log(0.5 / G) / np.log(rho) > max_sweeps:
                    return False, i, sweeps
        if not done:
            return False, i, sweeps
    # every state of F to the gap (a one-state component took one step on the gaps it
    # inherits, unchecked above)
    for j in range(len(order)):
        s = order[j]
        if hi[s] - lo[s] > atol + rtol * lo[s]:
            return False, n_comp, sweeps
    return True, n_comp, sweeps


def interval_reach(ind: Any, F: np.ndarray, outside: np.ndarray, *, tol: float,
                   maximize: bool, relative: bool
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, int]
                              ] | None:
    """``(lower, upper, sensor choices, rows, info)`` of Pmin (Pmax with ``maximize``) on F by
    interval iteration (module docstring), or None when a component's sweeps give up or a
    state misses the gap.

    Every adversary must leave F almost surely.  ``outside`` holds the exact values off F;
    the gap asked for is ``upper - lower <= tol`` (with ``relative``: ``<= tol * lower``) at
    every state of F.  ``info`` counts the components, the largest and the sweeps.
    """
    from jostle.analysis._kernels_graph import _components

    arr = _cached_arrays(ind)
    Fm = np.ascontiguousarray(F, dtype=np.bool_)
    loop, order, comp_ptr = _components(ind, Fm, arr)
    key = Fm.tobytes()
    prep = ind.__dict__.get("_twosided_prep")
    if prep is None or prep[0] is not arr or prep[1] != key:
        gam, solve = _prepare(Fm, *arr)
        prep = (arr, key, gam, solve)
        object.__setattr__(ind, "_twosided_prep", prep)
    gam, solve = prep[2], prep[3]
    out = np.asarray(outside, dtype=np.float64)
    lo = np.where(Fm, 0.0, out)
    hi = np.where(Fm, 1.0, out)
    sc = arr[0][:-1].copy()
    rows = arr[4][:-1].copy()
    tmp = rows.copy()
    atol, rtol = (0.0, float(tol)) if relative else (float(tol), 0.0)
    # twice the value sweeps' budget: giving up costs the other certificate's two solves
    ok, _, sweeps = _solve(lo, hi, bool(maximize), _simple(ind), order, comp_ptr, loop, gam,
                           solve, atol, rtol, 2 * SWEEP_BUDGET, 2 * SWEEP_PER_STATE, *arr, sc,
                           rows, tmp)
    if not ok:
        return None
    size = np.diff(comp_ptr)
    info = {"components": len(size), "largest": int(size.max(initial=0)), "sweeps": sweeps}
    return lo, hi, sc, rows, info


def warm(sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
         pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray) -> None:
    """Compile (or load) the kernels on the two-state model of :func:`._kernels.warm`."""
    n = len(sc_ptr) - 1
    F = np.array([True] + [False] * (n - 1))
    gam, solve = _prepare(F, sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob)
    order = np.zeros(1, dtype=np.int64)
    comp_ptr = np.array([0, 1], dtype=np.int64)
    loop = np.ones(n, dtype=np.bool_)
    rows = pair_ptr[:-1].copy()
    for simple in (True, False):
        _solve(np.zeros(n), np.ones(n), True, simple, order, comp_ptr, loop, gam, solve, 0.0,
               1e-6, 100, 1, sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob,
               sc_ptr[:-1].copy(), rows, rows.copy())
