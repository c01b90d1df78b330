"""Policy iteration on one strongly connected component, compiled (issue 11).

Split from :mod:`jostle.analysis._kernels` (whose conventions, flat arrays and numba stand-in it
shares): the component's policy matrix and the strict-gain improvement as kernels, and
:func:`component_policy_iteration`, which :mod:`jostle.analysis._topo` calls for a stiff
component the Gauss-Seidel sweeps give up on.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import _cached_arrays, _cost, _greedy, _njit
from jostle.analysis._kernels_qual import _transpose

__all__ = ["component_policy_iteration"]

#: SuperLU's column ordering for a component's first factorisation.  Its states come in
#: Tarjan's depth-first order, in which the stiff components of the QVBS models fill in little
#: (at most 6.8x the matrix's entries, 46 components measured) while the fill-reducing ordering
#: itself cost more than the factorisation: MMD on A^T + A took 32.6 ms over those components,
#: COLAMD 28.0 ms, none 17.7 ms (every one faster without, e.g. wlan.0-0's 795 states 0.45
#: against 0.17 ms).  On a 2-D grid in depth-first order it fills in 16-40x and is 2-5x slower
#: (63^2 states: 25 against 7.8 ms), so a factorisation filling in more than ``NATURAL_FILL``
#: times the entries sends the component's later ones to MMD.
FIRST_ORDERING = "NATURAL"
NATURAL_FILL = 10


@_njit(cache=True, nogil=True, error_model="numpy")
def _policy_matrix(states: np.ndarray, local: np.ndarray, v: np.ndarray, cost: np.ndarray,
                   sc_choice: np.ndarray, row_choice: np.ndarray, w_ptr: np.ndarray,
                   w_idx: np.ndarray, w_val: np.ndarray, row_ptr: np.ndarray,
                   succ: np.ndarray, prob: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``I - P`` of a component under a policy in canonical CSR (duplicates summed, columns
    increasing in each row), and the right-hand side.

    ``local[t]`` is the position of state ``t`` in ``states`` (-1 outside the component); mass
    to outside states goes into ``rhs = cost + P_out v``.  Built here rather than by SciPy
    (identity minus a COO matrix, then CSC): that took 0.19 ms of a 0.33 ms evaluation on a
    118-state component, the factorisation 0.07 ms.
    """
    m = len(states)
    nnz = m
    for j in range(m):
        c = sc_choice[states[j]]
        for e in range(w_ptr[c], w_ptr[c + 1]):
            r = row_choice[w_idx[e]]
            nnz += row_ptr[r + 1] - row_ptr[r]
    indptr = np.zeros(m + 1, dtype=np.int64)
    indices = np.empty(nnz, dtype=np.int64)
    data = np.empty(nnz, dtype=np.float64)
    rhs = np.empty(m)
    slot = np.full(m, -1, dtype=np.int64)  # position of a column in the current row
    z = 0
    for j in range(m):
        rhs[j] = cost[states[j]]
        row_start = z
        indices[z] = j
        data[z] = 1.0
        slot[j] = z
        z += 1
        c = sc_choice[states[j]]
        for e in range(w_ptr[c], w_ptr[c + 1]):
            r = row_choice[w_idx[e]]
            w = w_val[e]
            for k in range(row_ptr[r], row_ptr[r + 1]):
                t = succ[k]
                lt = local[t]
                if lt >= 0:
                    if slot[lt] >= row_start:
                        data[slot[lt]] -= w * prob[k]
                    else:
                        indices[z] = lt
                        data[z] = -w * prob[k]
                        slot[lt] = z
                        z += 1
                else:
                    rhs[j] += w * prob[k] * v[t]
        # the row's entries in increasing column order (insertion sort: rows are short), the
        # canonical form SuperLU is handed without SciPy's checks (_linalg.superlu_csc), as
        # SciPy's own splu sorted them (in place, in these arrays) before
        for a in range(row_start + 1, z):
            ci = indices[a]
            cd = data[a]
            b = a - 1
            while b >= row_start and indices[b] > ci:
                indices[b + 1] = indices[b]
                data[b + 1] = data[b]
                b -= 1
            indices[b + 1] = ci
            data[b + 1] = cd
        indptr[j + 1] = z
    return indptr, indices[:z].copy(), data[:z].copy(), rhs


@_njit(cache=True, nogil=True, error_model="numpy")
def _residual(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, y: np.ndarray,
              rhs: np.ndarray) -> np.ndarray:
    """``rhs - A y`` for ``A`` in CSR (the refinement step's residual; SciPy's transpose view
    and product cost two constructions, about 50 us, per evaluation)."""
    out = np.empty(len(rhs))
    for j in range(len(rhs)):
        x = 0.0
        for z in range(indptr[j], indptr[j + 1]):
            x += data[z] * y[indices[z]]
        out[j] = rhs[j] - x
    return out


@_njit(cache=True, nogil=True, error_model="numpy")
def _improve(states: np.ndarray, v: np.ndarray, maximize: bool, sc_choice: np.ndarray,
             row_choice: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
             w_val: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
             prob: np.ndarray) -> int:
    """Greedy improvement on strict gains only (rows first, then sensor choices); switches made.

    A choice switches only when it gains more than ``1e-13 + 4 eps |current|`` (ties never
    cycle), as in :func:`jostle.analysis._policy._gains`.
    """
    eps = 2.220446049250313e-16
    sign = 1.0 if maximize else -1.0
    switched = 0
    for j in range(len(states)):
        s = states[j]
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[e]
                cur_r = row_choice[p]
                cur = 0.0
                for k in range(row_ptr[cur_r], row_ptr[cur_r + 1]):
                    cur += prob[k] * v[succ[k]]
                best = cur
                br = cur_r
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    q = 0.0
                    for k in range(row_ptr[r], row_ptr[r + 1]):
                        q += prob[k] * v[succ[k]]
                    if sign * (q - best) > 0.0:
                        best = q
                        br = r
                if br != cur_r and np.isfinite(best):
                    fin = abs(cur) if np.isfinite(cur) else 0.0
                    if not np.isfinite(cur) or sign * (best - cur) > 1e-13 + 4 * eps * fin:
                        row_choice[p] = br
                        switched += 1
        if sc_ptr[s + 1] - sc_ptr[s] <= 1:
            continue  # one sensor choice (every DRN model): nothing to switch to
        cur_c = sc_choice[s]
        zc = 0.0
        bz = 0.0
        bc = cur_c
        first = True
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            z = 0.0
            for e in range(w_ptr[c], w_ptr[c + 1]):
                r = row_choice[w_idx[e]]
                q = 0.0
                for k in range(row_ptr[r], row_ptr[r + 1]):
                    q += prob[k] * v[succ[k]]
                z += w_val[e] * q
            if c == cur_c:
                zc = z
            if first or sign * (z - bz) > 0.0:
                bz = z
                bc = c
                first = False
        if bc != cur_c and np.isfinite(bz):
            fin = abs(zc) if np.isfinite(zc) else 0.0
            if not np.isfinite(zc) or sign * (bz - zc) > 1e-13 + 4 * eps * fin:
                sc_choice[s] = bc
                switched += 1
    return switched


@_njit(cache=True, nogil=True, error_model="numpy")
def _proper(states: np.ndarray, local: np.ndarray, sc_choice: np.ndarray,
            row_choice: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
            row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray) -> bool:
    """Whether the policy leaves the component almost surely: every state reaches, through
    positive-probability moves of the chosen choices, one that leaves it (a backward search
    from those exits over the policy's graph, its reverse by the counting-sort transpose;
    linear in its edges)."""
    m = len(states)
    n_edges = 0
    for j in range(m):
        c = sc_choice[states[j]]
        for e in range(w_ptr[c], w_ptr[c + 1]):
            r = row_choice[w_idx[e]]
            n_edges += row_ptr[r + 1] - row_ptr[r]
    ptr = np.zeros(m + 1, dtype=np.int64)  # the policy's moves inside the component, as CSR
    dst = np.empty(n_edges, dtype=np.int64)
    leaves = np.zeros(m, dtype=np.bool_)
    z = 0
    for j in range(m):
        c = sc_choice[states[j]]
        for e in range(w_ptr[c], w_ptr[c + 1]):
            if w_val[e] <= 0.0:
                continue
            r = row_choice[w_idx[e]]
            for k in range(row_ptr[r], row_ptr[r + 1]):
                if prob[k] <= 0.0:
                    continue
                lt = local[succ[k]]
                if lt < 0:
                    leaves[j] = True
                else:
                    dst[z] = lt
                    z += 1
        ptr[j + 1] = z
    cnt, back = _transpose(m, ptr, dst[:z])
    seen = leaves.copy()
    queue = np.empty(m, dtype=np.int64)
    tail = 0
    for j in range(m):
        if leaves[j]:
            queue[tail] = j
            tail += 1
    head = 0
    while head < tail:
        x = queue[head]
        head += 1
        for f in range(cnt[x], cnt[x + 1]):
            y = back[f]
            if not seen[y]:
                seen[y] = True
                queue[tail] = y
                tail += 1
    return tail == m


@_njit(cache=True, nogil=True, error_model="numpy")
def _greedy_if_proper(states: np.ndarray, local: np.ndarray, v: np.ndarray, maximize: bool,
                      sc_choice: np.ndarray, row_choice: np.ndarray, sc_ptr: np.ndarray,
                      w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
                      pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
                      prob: np.ndarray) -> bool:
    """The greedy policy w.r.t. ``v`` on the component, kept where it leaves the component
    almost surely (:func:`_proper`), else the given one restored; True when kept.

    In place on the component's entries only (its states' sensor choices, the pairs they
    execute), so no copy of the model-sized choice arrays is made: two copies and two writes
    back cost 40 us per component on consensus.4-2 (22 656 states, 65 components).
    """
    m = len(states)
    n_p = 0
    for j in range(m):
        s = states[j]
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            n_p += w_ptr[c + 1] - w_ptr[c]
    sc_old = np.empty(m, dtype=np.int64)
    p_at = np.empty(n_p, dtype=np.int64)
    p_old = np.empty(n_p, dtype=np.int64)
    z = 0
    for j in range(m):
        s = states[j]
        sc_old[j] = sc_choice[s]
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p_at[z] = w_idx[e]
                p_old[z] = row_choice[w_idx[e]]
                z += 1
    _improve(states, v, maximize, sc_choice, row_choice, sc_ptr, w_ptr, w_idx, w_val, pair_ptr,
             row_ptr, succ, prob)
    if _proper(states, local, sc_choice, row_choice, w_ptr, w_idx, w_val, row_ptr, succ, prob):
        return True
    for j in range(m):
        sc_choice[states[j]] = sc_old[j]
    for q in range(n_p - 1, -1, -1):
        row_choice[p_at[q]] = p_old[q]
    return False


def _scratch_local(ind: Any) -> np.ndarray:
    """A model-sized position array, all -1, kept on the model: a component sets its states'
    positions and clears them when done (its allocation cost 16 us per component)."""
    got = getattr(ind, "_kernel_local", None)
    if got is None or len(got) != ind.n_states:
        got = np.full(ind.n_states, -1, dtype=np.int64)
        try:
            object.__setattr__(ind, "_kernel_local", got)
        except (AttributeError, TypeError):  # pragma: no cover - slotted models
            pass
    return got


def _cost_vector(ind: Any, cost: float | np.ndarray) -> np.ndarray:
    """:func:`jostle.analysis._kernels._cost`, a scalar's vector kept on the model (the kernels
    never write it)."""
    if np.ndim(cost) != 0:
        return _cost(cost, ind.n_states)
    key = float(cost)
    got = getattr(ind, "_kernel_costs", None)
    if got is None:
        got = {}
        try:
            object.__setattr__(ind, "_kernel_costs", got)
        except (AttributeError, TypeError):  # pragma: no cover - slotted models
            return _cost(cost, ind.n_states)
    vec = got.get(key)
    if vec is None:
        vec = got[key] = _cost(key, ind.n_states)
    return vec


def component_policy_iteration(ind: Any, states: np.ndarray, v: np.ndarray,
                               cost: float | np.ndarray, *,
                               maximize: bool, sc_choice: np.ndarray, row_choice: np.ndarray,
                               max_iter: int = 1000, greedy_start: bool = False,
                               residual_below: float | None = None,
                               greedy_if_proper: bool = False) -> tuple[np.ndarray, int]:
    """Policy iteration on one component (values elsewhere fixed in ``v``), in place.

    Each evaluation is a sparse LU solve of the component's own system (SciPy's SuperLU, one
    step of iterative refinement); each improvement switches on strict gains only.  The policy
    (``sc_choice``, ``row_choice``, global indices) must start proper on the component; with
    ``greedy_start`` (only where every policy is proper) it starts greedy w.r.t. ``v``.  Stops
    when an improvement switches nothing, or (``residual_below``) as soon as the evaluated
    value's largest Bellman residual ``cost + T v - v`` on the component (the maximising
    operator) is below that bound, for a caller that needs only a checked super-solution (a
    time bound); returns ``(v, iterations)``.  With ``greedy_if_proper`` (where improper
    policies exist: the best case) it starts greedy w.r.t. ``v`` when that policy leaves the
    component almost surely (:func:`_proper`), else from the given proper policy: from the
    witness, elevators.a-11-9's best case took 2-7 evaluations on each of ten 234-state
    components.
    """
    arr = _cached_arrays(ind)
    states = np.asarray(states, dtype=np.int64)
    local = _scratch_local(ind)
    local[states] = np.arange(len(states))
    try:
        return _component_pi(ind, arr, states, local, v, _cost_vector(ind, cost),
                             maximize=maximize, sc_choice=sc_choice, row_choice=row_choice,
                             max_iter=max_iter, greedy_start=greedy_start,
                             residual_below=residual_below, greedy_if_proper=greedy_if_proper)
    finally:
        local[states] = -1


def _component_pi(ind: Any, arr: tuple[np.ndarray, ...], states: np.ndarray,
                  local: np.ndarray, v: np.ndarray, cv: np.ndarray, *, maximize: bool,
                  sc_choice: np.ndarray, row_choice: np.ndarray, max_iter: int,
                  greedy_start: bool, residual_below: float | None, greedy_if_proper: bool
                  ) -> tuple[np.ndarray, int]:
    """:func:`component_policy_iteration` with the component's positions set in ``local``."""
    from jostle.analysis._linalg import superlu_csc

    k = len(states)
    if greedy_start:  # greedy w.r.t. the values the sweeps reached (every policy proper here)
        _improve(states, v, bool(maximize), sc_choice, row_choice, *arr)
    elif greedy_if_proper:
        _greedy_if_proper(states, local, v, bool(maximize), sc_choice, row_choice, *arr)
    spec = FIRST_ORDERING
    for it in range(1, max_iter + 1):
        indptr, indices, data, rhs = _policy_matrix(states, local, v, cv, sc_choice, row_choice,
                                                    arr[1], arr[2], arr[3], arr[5], arr[6],
                                                    arr[7])
        # the CSR arrays of I - P read as CSC are its transpose: factor that, solve with trans
        lu = superlu_csc(k, data, indices, indptr, spec)
        if lu.nnz > NATURAL_FILL * len(data):  # much fill: order the next ones
            spec = "MMD_AT_PLUS_A"
        y = lu.solve(rhs, trans="T")
        y = y + lu.solve(_residual(indptr, indices, data, y, rhs), trans="T")
        v[states] = y
        if residual_below is not None:
            mask = np.zeros(ind.n_states, dtype=np.bool_)
            mask[states] = True
            dp, _, _ = _greedy(ind.n_states, mask, v, cv, True, True, *arr,
                               sc_choice.copy(), row_choice.copy(), np.zeros(ind.n_states),
                               np.zeros(ind.n_states))
            if dp < residual_below:
                return v, it
        if _improve(states, v, bool(maximize), sc_choice, row_choice, *arr) == 0:
            return v, it
    return v, max_iter
