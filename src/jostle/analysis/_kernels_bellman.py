"""The Bellman values of one state and the Gauss-Seidel sweeps over a component (numba;
extra ``jit``), inlined into the kernels of :mod:`jostle.analysis._kernels` (split from it).

Over an induced model's flat arrays (sensor choices ``sc_ptr`` -> weighted pairs ``W`` -> rows
``pair_ptr`` -> entries ``row_ptr``/``succ``/``prob``).
"""

from __future__ import annotations

import numpy as np

from jostle.analysis._jit import _njit

__all__ = ["is_simple"]


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _rows_value(p: int, v: np.ndarray, row_max: bool, pair_ptr: np.ndarray, row_ptr: np.ndarray,
                succ: np.ndarray, prob: np.ndarray) -> float:
    """The best row's expectation of pair ``p``: :func:`_value`'s inner levels."""
    bq = -np.inf if row_max else np.inf
    for r in range(pair_ptr[p], pair_ptr[p + 1]):
        q = 0.0
        for k in range(row_ptr[r], row_ptr[r + 1]):
            q += prob[k] * v[succ[k]]
        if row_max:
            if q > bq:
                bq = q
        elif q < bq:
            bq = q
    return bq


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _value(s: int, v: np.ndarray, maximize: bool, row_max: bool, sc_ptr: np.ndarray, w_ptr: np.ndarray,
           w_idx: np.ndarray, w_val: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray,
           succ: np.ndarray, prob: np.ndarray) -> float:
    """Bellman value (without cost) of state ``s``: best sensor choice of weighted best rows."""
    inf = np.inf
    best = -inf if maximize else inf
    for c in range(sc_ptr[s], sc_ptr[s + 1]):
        z = 0.0
        for e in range(w_ptr[c], w_ptr[c + 1]):
            z += w_val[e] * _rows_value(w_idx[e], v, row_max, pair_ptr, row_ptr, succ, prob)
        if maximize:
            if z > best:
                best = z
        elif z < best:
            best = z
    return best


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _value_local(s: int, v: np.ndarray, cost: np.ndarray, maximize: bool, row_max: bool, sc_ptr: np.ndarray,
                 w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray, pair_ptr: np.ndarray,
                 row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray) -> float:
    """Gauss-Seidel update with the self-loop solved: ``best_c (cost + R_c) / (1 - S_c)``.

    Rows are picked greedily with the current ``v``; ``S_c`` is the chosen rows' weighted
    self-loop mass and ``R_c`` the rest of their expectation.  Its fixed points are those of the
    Bellman operator (for the greedy choice ``v = cost + S v + R``, i.e. ``v = (cost+R)/(1-S)``;
    every other choice satisfies the inequality the same way), so only the speed changes: a state
    that waits in place with probability ``S`` needs one update instead of ``~1/(1-S)``.  A
    choice whose chosen rows all stay put (``S = 1``) takes a plain Bellman step, ``cost + v``:
    skipping it instead left a state whose stale value picked the staying row stuck there
    (philosophers-mdp.3, best case: values 0 where 2-4 was right; the certificate refused them).
    """
    inf = np.inf
    best = -inf if maximize else inf
    found = False
    for c in range(sc_ptr[s], sc_ptr[s + 1]):
        z = 0.0
        S = 0.0
        for e in range(w_ptr[c], w_ptr[c + 1]):
            brest, bs = _pair_local(s, w_idx[e], v, row_max, pair_ptr, row_ptr, succ, prob)
            z += w_val[e] * brest
            S += w_val[e] * bs
        val = _self_loop_solved(cost[s], z, S, v[s])
        found = True
        if (maximize and val > best) or (not maximize and val < best):
            best = val
    if not found:
        return v[s]
    return best


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _value_local_simple(s: int, p: int, v: np.ndarray, cost: np.ndarray, row_max: bool,
                        pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
                        prob: np.ndarray) -> float:
    """:func:`_value_local` on a *simple* model (:func:`is_simple`: state ``s`` has one sensor
    choice executing one pair ``p`` with weight 1), the two outer levels skipped: the same
    operations in the same order, so the same bits (a DRN file's adversary; sweeps 1.45-1.7x
    faster on the QVBS models of 1.5-3·10^4 states, measured)."""
    brest, bs = _pair_local(s, p, v, row_max, pair_ptr, row_ptr, succ, prob)
    return _self_loop_solved(cost[s], 1.0 * brest, 1.0 * bs, v[s])


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _row_split(s: int, r: int, v: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
               prob: np.ndarray) -> tuple[float, float]:
    """Row ``r`` at state ``s``: ``(R, S)``, its expectation off ``s`` and its self-loop mass."""
    q = 0.0
    selfp = 0.0
    for k in range(row_ptr[r], row_ptr[r + 1]):
        t = succ[k]
        if t == s:
            selfp += prob[k]
        else:
            q += prob[k] * v[t]
    return q, selfp


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _pair_local(s: int, p: int, v: np.ndarray, row_max: bool, pair_ptr: np.ndarray,
                row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray) -> tuple[float, float]:
    """Pair ``p``'s greedy row at state ``s``: ``(R, S)``, its expectation off ``s`` and its
    self-loop mass (``R`` infinite when every row is: the best case's min over them)."""
    bq = -np.inf if row_max else np.inf
    bs = 0.0
    brest = bq
    for r in range(pair_ptr[p], pair_ptr[p + 1]):
        q, selfp = _row_split(s, r, v, row_ptr, succ, prob)
        full = q + selfp * v[s]
        if (row_max and full > bq) or (not row_max and full < bq):
            bq = full
            bs = selfp
            brest = q
    return brest, bs


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _loop_state(s: int, v: np.ndarray, cost: float, maximize: bool, row_max: bool,
                sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
                pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
                prob: np.ndarray) -> tuple[float, bool]:
    """The exact value of a state ``s`` alone in its component with a self-loop, its other
    successors solved, when each of its sensor choices executes one pair with weight 1 (a
    simple model's state; a state of the planner's action arrays): the best over its choices
    ``c`` of ``v_c = best_r (cost + R_r) / (1 - S_r)`` over the rows of the choice's pair
    (``R_r`` the row's expectation off ``s``, ``S_r`` its self-loop mass), and True.

    Each choice's ``h_c(v) = cost + best_r (R_r + S_r v)`` is increasing with slopes below 1,
    so it has the one fixed point ``v_c`` and lies above the diagonal below it and under it
    above.  The best of the ``h_c`` then crosses the diagonal exactly at the best ``v_c``:
    that is the fixed point of the local Bellman equation ``v = best_c h_c(v)``.  The rows'
    best is the same argument one level down (``v_c (1 - S_r*) = cost + R_r*`` for its best
    row, the others' inequalities the other way).  Sweeps reach it only as
    the greedy choices settle, two to four sweeps and their stop test (pnueli-zuck.3's best
    case: 491 such states of 907 components).

    A row that stays put (``S_r = 1``) with a positive cost costs ``cost`` per step forever: a
    minimum over rows skips it, a maximum makes its choice's value infinite (a minimum over
    choices then skips that choice).  Where that leaves no finite value, where the cost is 0,
    or where a choice mixes pairs, the sweeps decide: ``(v[s], False)``.
    """
    best = -np.inf if maximize else np.inf
    for c in range(sc_ptr[s], sc_ptr[s + 1]):
        if w_ptr[c + 1] - w_ptr[c] != 1 or w_val[w_ptr[c]] != 1.0:
            return v[s], False
        p = w_idx[w_ptr[c]]
        vc = -np.inf if row_max else np.inf
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            q, selfp = _row_split(s, r, v, row_ptr, succ, prob)
            if selfp >= 1.0 - 1e-15:
                if not cost > 0.0:
                    return v[s], False
                if row_max:
                    vc = np.inf
                    break
                continue  # staying costs ``cost`` more than the fixed point: never the minimum
            val = _self_loop_solved(cost, q, selfp, v[s])
            if (row_max and val > vc) or (not row_max and val < vc):
                vc = val
        if (maximize and vc > best) or (not maximize and vc < best):
            best = vc
    return best, bool(np.isfinite(best))


@_njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _self_loop_solved(cost: float, z: float, S: float, vs: float) -> float:
    """``(cost + z) / (1 - S)``; where the chosen rows stay put (``S = 1``) one plain Bellman
    step, ``cost + z + S v`` (a stale low value must still rise, or a cheaper row elsewhere is
    never found)."""
    if S == 0.0:  # no self-loop: the same bits as the division by 1, without its latency
        return cost + z
    if S >= 1.0 - 1e-15:
        return cost + z + S * vs
    return (cost + z) / (1.0 - S)


@_njit(cache=True, nogil=True, error_model="numpy")
def is_simple(sc_ptr: np.ndarray, w_ptr: np.ndarray, w_val: np.ndarray) -> bool:
    """True when every state has exactly one sensor choice, executing one pair with weight 1
    (a model read from a DRN file with the choices as the adversary's, under any strategy)."""
    if len(w_ptr) != len(sc_ptr):
        return False
    for i in range(len(sc_ptr)):
        if sc_ptr[i] != i or w_ptr[i] != i:
            return False
    for e in range(len(w_val)):
        if w_val[e] != 1.0:
            return False
    return True


@_njit(cache=True, nogil=True, error_model="numpy")
def _sweep(states: np.ndarray, v: np.ndarray, cost: np.ndarray, maximize: bool, row_max: bool,
           simple: bool, rtol: float, om: np.ndarray, relaxed: bool, last: np.ndarray,
           sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
           pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray
           ) -> tuple[float, float]:
    """One Gauss-Seidel sweep over ``states`` in place (the self-loops solved,
    :func:`_value_local`; over-relaxed by ``om`` when ``relaxed``), each state's change in
    ``last``: returns the largest change less ``rtol`` times the new value, and the largest
    ``|v|``.  A function of its own, called per sweep: on models whose pairs have several rows
    (blocksworld.5, ij.10, pnueli-zuck.3, elevators.a-11-9) the same loop ran 1.2-1.45x slower
    inside the driver, measured per sweep."""
    delta = 0.0
    vmax = 0.0
    for j in range(len(states)):
        s = states[j]
        if simple:
            nv = _value_local_simple(s, w_idx[s], v, cost, row_max, pair_ptr, row_ptr, succ,
                                     prob)
        else:
            nv = _value_local(s, v, cost, maximize, row_max, sc_ptr, w_ptr, w_idx, w_val,
                              pair_ptr, row_ptr, succ, prob)
        if relaxed:
            nv = v[s] + om[j] * (nv - v[s])
        last[j] = nv - v[s]
        d = abs(nv - v[s]) - rtol * abs(nv)
        if d > delta:
            delta = d
        if abs(nv) > vmax:
            vmax = abs(nv)
        v[s] = nv
    return delta, vmax


@_njit(cache=True, nogil=True, error_model="numpy")
def _sweep_one_row(states: np.ndarray, v: np.ndarray, cost: np.ndarray, row_max: bool,
                   rtol: float, last: np.ndarray, w_idx: np.ndarray, pair_ptr: np.ndarray,
                   row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray
                   ) -> tuple[float, float]:
    """:func:`_sweep` on a simple model (:func:`is_simple`), not over-relaxed, whose states'
    pairs mostly have one row: such a pair's value is its row's, with no comparison (the
    first row is always taken, so the same operations as :func:`_value_local_simple`: the
    same bits).  Per sweep 1.1-1.35x faster than :func:`_sweep` (1.05-1.2x than the loop
    inside the driver) on the QVBS models where most pairs have one row (csma, wlan,
    firewire, consensus, zeroconf), and slower where few do: :func:`_solve_component` picks
    by the majority."""
    delta = 0.0
    vmax = 0.0
    for j in range(len(states)):
        s = states[j]
        p = w_idx[s]
        r = pair_ptr[p]
        if pair_ptr[p + 1] - r == 1:
            q, selfp = _row_split(s, r, v, row_ptr, succ, prob)
            nv = _self_loop_solved(cost[s], 1.0 * q, 1.0 * selfp, v[s])
        else:
            nv = _value_local_simple(s, p, v, cost, row_max, pair_ptr, row_ptr, succ, prob)
        last[j] = nv - v[s]
        d = abs(nv - v[s]) - rtol * abs(nv)
        if d > delta:
            delta = d
        if abs(nv) > vmax:
            vmax = abs(nv)
        v[s] = nv
    return delta, vmax
