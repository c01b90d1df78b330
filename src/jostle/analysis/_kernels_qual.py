"""Compiled attractors and the Pmax = 1 set (numba; extra ``jit``), issue 11.

Split from :mod:`jostle.analysis._kernels` (whose flat arrays, ``ro``/``_w`` conventions and
numba stand-in they share):

* :func:`attractor` / :func:`attractor_levels`: the least fixpoint of
  :func:`jostle.analysis.qualitative.attractor` by one work-list pass with counters per level
  (each edge touched once: linear time), the counts given or made from "any"/"all" flags;
* :func:`stay_in` and :func:`first_safe_rows`: the choices and rows that keep a run in a set.

The rounds of the Pmax = 1 set (Prob1E) that use these attractors are in
:mod:`jostle.analysis._kernels_prob1e`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import _cached_arrays, _njit, _w, is_simple, ro

__all__ = ["attractor", "attractor_levels", "first_safe_rows", "stay_in", "warm"]


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _join(s: int, c: int, x: int, inside: np.ndarray, rank: np.ndarray, sc_w: np.ndarray,
          queue: np.ndarray, tail: int) -> int:
    """State ``s`` joins the attractor through sensor choice ``c``, one layer after ``x``;
    returns the queue's new tail."""
    inside[s] = True
    rank[s] = rank[x] + 1
    sc_w[s] = c
    queue[tail] = s
    return tail + 1


@_njit(cache=True, nogil=True, error_model="numpy")
def _attractor(n: int, inside: np.ndarray, ok: np.ndarray, rt_ptr: np.ndarray,
               rt_idx: np.ndarray, row_pair: np.ndarray, wt_ptr: np.ndarray, wt_idx: np.ndarray,
               sc_state: np.ndarray, pair_st: np.ndarray, row_need: np.ndarray,
               pair_need: np.ndarray, sc_need: np.ndarray, st_need: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Work-list attractor (FIFO, so ranks are breadth-first layers) with witnesses.

    ``pair_st`` (when not empty) says the model is *simple*: one sensor choice per state (its
    index the state's), executing one pair with weight 1; ``pair_st[p]`` is the state whose
    choice executes pair ``p`` (-1: none).  A completed pair then completes its state directly
    when that state's choice and the state need one (the counts of the generic levels would
    reach exactly 1), skipping two levels of counters; with every row and pair needing one
    (reachability) the first row reaching the set completes its pair, whose witness marks it
    done, with no counters at all.  csma.3-2's Pmax > 0 set (55 862 reverse edges): 1.7-2.7 ->
    0.9-1.0 ms; Pmax on the five QVBS models of 2-4·10^4 states 0.50-0.67 of the time before
    (interleaved).
    """
    n_rows = len(row_need)
    n_pairs = len(pair_need)
    simple = len(pair_st) > 0
    # every row and pair needs one (reachability, "any"): no counters (see above)
    reach = simple and (row_need == 1).all() and (pair_need == 1).all()
    # ... and each state's pair is the state itself (a DRN file's adversary): one lookup per
    # edge (the pair witness is then kept only for the states that join)
    ident = reach and n_pairs == n
    if ident:
        for p in range(n_pairs):
            if pair_st[p] != p:
                ident = False
                break
    row_cnt = np.zeros(0 if reach else n_rows, dtype=np.int64)
    pair_cnt = np.zeros(0 if reach else n_pairs, dtype=np.int64)
    sc_cnt = np.zeros(0 if simple else len(sc_need), dtype=np.int64)
    st_cnt = np.zeros(0 if simple else n, dtype=np.int64)
    rank = np.full(n, -1, dtype=np.int64)
    pair_w = np.full(n_pairs, -1, dtype=np.int64)
    sc_w = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    head = 0
    tail = 0
    for s in range(n):
        if inside[s]:
            rank[s] = 0
            queue[tail] = s
            tail += 1
    while head < tail:
        x = queue[head]
        head += 1
        if ident:
            for e in range(rt_ptr[x], rt_ptr[x + 1]):
                r = rt_idx[e]
                s = row_pair[r]
                if inside[s] or not ok[s] or sc_need[s] != 1 or st_need[s] != 1:
                    continue
                pair_w[s] = r
                tail = _join(s, s, x, inside, rank, sc_w, queue, tail)
            continue
        for e in range(rt_ptr[x], rt_ptr[x + 1]):
            r = rt_idx[e]
            if reach:
                p = row_pair[r]
                if pair_w[p] >= 0:
                    continue
                pair_w[p] = r
            else:
                row_cnt[r] += 1
                if row_cnt[r] != row_need[r]:
                    continue
                p = row_pair[r]
                if pair_w[p] < 0:
                    pair_w[p] = r
                pair_cnt[p] += 1
                if pair_cnt[p] != pair_need[p]:
                    continue
            if simple:
                s = pair_st[p]
                if (s >= 0 and sc_need[s] == 1 and st_need[s] == 1 and ok[s]
                        and not inside[s]):
                    tail = _join(s, s, x, inside, rank, sc_w, queue, tail)
                continue
            for f in range(wt_ptr[p], wt_ptr[p + 1]):
                c = wt_idx[f]
                sc_cnt[c] += 1
                if sc_cnt[c] != sc_need[c]:
                    continue
                s = sc_state[c]
                st_cnt[s] += 1
                if st_cnt[s] == st_need[s] and ok[s] and not inside[s]:
                    tail = _join(s, c, x, inside, rank, sc_w, queue, tail)
    return inside, rank, sc_w, pair_w


@_njit(cache=True, nogil=True, error_model="numpy")
def _transpose(n_out: int, ptr: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The CSR pattern of a CSR pattern's transpose (counting sort: columns become rows, each
    new row's entries in increasing old-row order), as SciPy's ``.T`` gives it."""
    cnt = np.zeros(n_out + 1, dtype=np.int64)
    for e in range(len(idx)):
        cnt[idx[e] + 1] += 1
    for i in range(n_out):
        cnt[i + 1] += cnt[i]
    out = np.empty(len(idx), dtype=np.int64)
    fill = cnt[:-1].copy()
    for r in range(len(ptr) - 1):
        for e in range(ptr[r], ptr[r + 1]):
            c = idx[e]
            out[fill[c]] = r
            fill[c] += 1
    return cnt, out


@_njit(cache=True, nogil=True, error_model="numpy")
def _attractor_levels(n: int, inside: np.ndarray, ok: np.ndarray, rt_ptr: np.ndarray,
                      rt_idx: np.ndarray, row_pair: np.ndarray, wt_ptr: np.ndarray,
                      wt_idx: np.ndarray, sc_state: np.ndarray, pair_st: np.ndarray,
                      row_ptr: np.ndarray,
                      pair_ptr: np.ndarray, w_ptr: np.ndarray, sc_ptr: np.ndarray,
                      row_all: bool, pair_all: bool, sc_all: bool, st_all: bool,
                      may_seed: bool, succ: np.ndarray, w_idx: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_attractor` with each level's count ("all": its size, "any": 1) made here from the
    structure (no allowed-choice masks): one call instead of NumPy's four count arrays.
    ``may_seed``: see :func:`_simple_attractor` (simple models only)."""
    if len(pair_st) > 0:
        return _simple_attractor(n, inside, ok, rt_ptr, rt_idx, row_pair, pair_st, row_ptr,
                                 pair_ptr, row_all, pair_all, may_seed, succ, w_idx,
                                 np.zeros(0, dtype=np.bool_))
    return _attractor(n, inside, ok, rt_ptr, rt_idx, row_pair, wt_ptr, wt_idx, sc_state,
                      pair_st, _need(row_ptr, row_all), _need(pair_ptr, pair_all),
                      _need(w_ptr, sc_all), _need(sc_ptr, st_all))


@_njit(cache=True, nogil=True, error_model="numpy")
def _simple_attractor(n: int, inside: np.ndarray, ok: np.ndarray, rt_ptr: np.ndarray,
                      rt_idx: np.ndarray, row_pair: np.ndarray, pair_st: np.ndarray,
                      row_ptr: np.ndarray, pair_ptr: np.ndarray, row_all: bool, pair_all: bool,
                      may_seed: bool, succ: np.ndarray, w_idx: np.ndarray,
                      row_ok: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_attractor` on a simple model (``pair_st``: one sensor choice per state executing
    one pair), the levels' counts given as flags: a sensor choice and a state then hold with
    their one pair whatever their flags, so only rows and pairs count, each by a flag ("any")
    or a countdown ("all"), and a state may join while ``avail`` (one array: in ``ok``, not
    in yet).  The same events in the same order as :func:`_attractor`, so the same set, ranks
    and witnesses (tests), with fewer arrays to allocate and miss in: the Pmin > 0 set of
    wlan.2-0 (57 164 reverse edges) 1.26 -> 0.65 ms, measured.

    With ``may_seed`` (the caller reads the set only, not the ranks; ``succ`` and ``w_idx``
    given) and fewer states that may join than targets, the targets are not expanded one by
    one: each state that may join counts its rows' successors in the target (a forward pass
    over its own rows), which gives every counter the value the targets' reverse edges would,
    and the work list starts from the states that join there.  The set is the same least
    fixpoint; the ranks are then layers from those states, not from the target.  On
    complements of small sets (the states leaving Prob1E's candidate set, an end-component
    test of the maybe states) this scans the few states' rows instead of the whole model's.
    ``row_ok`` (when not empty) holds the rows that may count at all (the safe rows of
    Prob1E's rounds; the generic levels' need "never"); a state's own sensor choice that may
    not count is the caller's ``ok``.
    """
    masked = len(row_ok) > 0
    n_rows = len(row_ptr) - 1
    n_pairs = len(pair_ptr) - 1
    row_left = np.empty(n_rows if row_all else 0, dtype=np.int64)
    for r in range(len(row_left)):
        row_left[r] = row_ptr[r + 1] - row_ptr[r]
    row_hit = np.zeros(0 if row_all else n_rows, dtype=np.bool_)
    pair_left = np.empty(n_pairs if pair_all else 0, dtype=np.int64)
    for p in range(len(pair_left)):
        pair_left[p] = pair_ptr[p + 1] - pair_ptr[p]
    rank = np.full(n, -1, dtype=np.int64)
    pair_w = np.full(n_pairs, -1, dtype=np.int64)
    sc_w = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    avail = np.empty(n, dtype=np.bool_)
    n_avail = 0
    for s in range(n):
        avail[s] = ok[s] and not inside[s]
        if avail[s]:
            n_avail += 1
        if inside[s]:
            rank[s] = 0
    tail = 0
    if may_seed and n_avail < n - n_avail and len(w_idx) == n:
        target = inside.copy()
        for s in range(n):
            if not avail[s]:
                continue
            p = w_idx[s]
            for r in range(pair_ptr[p], pair_ptr[p + 1]):
                if masked and not row_ok[r]:
                    continue
                hits = 0
                for k in range(row_ptr[r], row_ptr[r + 1]):
                    if target[succ[k]]:
                        hits += 1
                if hits > 0 and _row_event(r, p, hits, row_all, pair_all, row_left, row_hit,
                                           pair_left, pair_w) and avail[s]:
                    avail[s] = False
                    inside[s] = True
                    rank[s] = 1
                    sc_w[s] = s
                    queue[tail] = s
                    tail += 1
    else:
        for s in range(n):
            if inside[s]:
                queue[tail] = s
                tail += 1
    head = 0
    while head < tail:
        x = queue[head]
        head += 1
        for e in range(rt_ptr[x], rt_ptr[x + 1]):
            r = rt_idx[e]
            if masked and not row_ok[r]:
                continue
            p = row_pair[r]
            # _row_event with one hit, written out: once per reverse edge, the inlined call's
            # reference counting of its four arrays cost 2-3x the loop (G(300)'s Pmin > 0
            # set through attractor_levels: 20 -> 10 ms, measured)
            if row_all:
                row_left[r] -= 1
                if row_left[r] != 0:
                    continue
            elif row_hit[r]:
                continue
            else:
                row_hit[r] = True
            if pair_all:
                if pair_w[p] < 0:
                    pair_w[p] = r
                pair_left[p] -= 1
                if pair_left[p] != 0:
                    continue
            elif pair_w[p] >= 0:
                continue
            else:
                pair_w[p] = r
            s = pair_st[p]
            if s >= 0 and avail[s]:
                avail[s] = False
                tail = _join(s, s, x, inside, rank, sc_w, queue, tail)
    return inside, rank, sc_w, pair_w


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _row_event(r: int, p: int, hits: int, row_all: bool, pair_all: bool,
               row_left: np.ndarray, row_hit: np.ndarray, pair_left: np.ndarray,
               pair_w: np.ndarray) -> bool:
    """``hits`` successors of row ``r`` (of pair ``p``) joined the set: whether the pair holds
    now, for the first time (:func:`_simple_attractor`'s counters)."""
    if row_all:
        row_left[r] -= hits
        if row_left[r] != 0:
            return False
    else:
        if row_hit[r]:
            return False
        row_hit[r] = True
    if pair_all:
        if pair_w[p] < 0:
            pair_w[p] = r
        pair_left[p] -= 1
        return pair_left[p] == 0
    if pair_w[p] >= 0:
        return False
    pair_w[p] = r
    return True


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _need(ptr: np.ndarray, every: bool) -> np.ndarray:
    """A level's counts: each segment's size of ``ptr`` ("all"), else 1 ("any")."""
    if every:
        return ptr[1:] - ptr[:-1]
    return np.ones(len(ptr) - 1, dtype=np.int64)



@_njit(cache=True, nogil=True, error_model="numpy")
def _reverse_arrays(n: int, n_pairs: int, row_ptr: np.ndarray, succ: np.ndarray,
                    sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
                    w_val: np.ndarray) -> tuple[np.ndarray, ...]:
    """(rows by successor, sensor choices by pair, ``pair_st``, state of each sensor choice) in
    one call: the two transposes of :func:`_transpose`, and ``pair_st`` when the model is
    simple (one sensor choice per state, its index the state's, executing one pair with weight
    1; else empty), which took three NumPy comparisons and a scatter.  On a simple model the
    second transpose and the states are empty (no kernel reads them there)."""
    rt_ptr, rt_idx = _transpose(n, row_ptr, succ)
    simple = is_simple(sc_ptr, w_ptr, w_val)
    pair_st = np.full(n_pairs if simple else 0, -1, dtype=np.int64)
    if simple:
        # the attractors' simple paths read ``pair_st`` alone: the sensor-choice transpose
        # and states stay empty (37 + 15 us of firewire_dl.3-200's 131, measured)
        for s in range(n):
            pair_st[w_idx[s]] = s
        empty = np.zeros(0, dtype=np.int64)
        return rt_ptr, rt_idx, np.zeros(1, dtype=np.int64), empty, pair_st, empty
    wt_ptr, wt_idx = _transpose(n_pairs, w_ptr, w_idx)
    sc_state = np.empty(sc_ptr[n], dtype=np.int64)
    for s in range(n):
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            sc_state[c] = s
    return rt_ptr, rt_idx, wt_ptr, wt_idx, pair_st, sc_state


def _reverse(ind: Any) -> tuple[np.ndarray, ...]:
    """The attractor's reverse arrays (states -> rows having them as successor, row -> pair,
    pairs -> sensor choices executing them, sensor choice -> state, and ``pair_st`` of
    :func:`_attractor`), kept on the model: :func:`_reverse_arrays` (transposes by counting
    sort, about 10 us against SciPy's 100 us each on 10^3 states)."""
    got = getattr(ind, "_kernel_reverse", None)
    if got is None:
        m = ind.model
        arr = _cached_arrays(ind)
        rt_ptr, rt_idx, wt_ptr, wt_idx, pair_st, sc_state = _reverse_arrays(
            ind.n_states, m.n_pairs, arr[5], arr[6], arr[0], arr[1], arr[2], arr[3])
        # the state of each sensor choice made here (ind.sc_state's np.repeat took 60 us of
        # firewire_dl.3-200's Pmax, 1.5·10^4 states)
        got = (ro(rt_ptr), ro(rt_idx), ro(m.row_pair, np.int64), ro(wt_ptr), ro(wt_idx),
               ro(sc_state), ro(pair_st))
        try:
            object.__setattr__(ind, "_kernel_reverse", got)
        except (AttributeError, TypeError):  # pragma: no cover - slotted models
            pass
    return got


def attractor(ind: Any, target: np.ndarray, ok: np.ndarray, row_need: np.ndarray,
              pair_need: np.ndarray, sc_need: np.ndarray, st_need: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(inside, rank, sensor-choice witness per state, row witness per pair) of the attractor."""
    return _attractor(ind.n_states, _w(target, np.bool_), _w(ok, np.bool_), *_reverse(ind),
                      _w(row_need, np.int64), _w(pair_need, np.int64), _w(sc_need, np.int64),
                      _w(st_need, np.int64))


def attractor_levels(ind: Any, target: np.ndarray, ok: np.ndarray, *, row_all: bool,
                     pair_all: bool, sc_all: bool, st_all: bool, ranks: bool = True
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`attractor` with the levels' counts given as "all" (True) or "any" (False);
    ``ranks`` False when the caller reads only the set (the ranks may then not be
    breadth-first from the target: :func:`_simple_attractor`)."""
    arr = _cached_arrays(ind)
    return _attractor_levels(ind.n_states, _w(target, np.bool_), _w(ok, np.bool_),
                             *_reverse(ind), arr[5], arr[4], arr[1], arr[0], bool(row_all),
                             bool(pair_all), bool(sc_all), bool(st_all), not ranks, arr[6],
                             arr[2])




@_njit(cache=True, nogil=True, error_model="numpy")
def _first_safe(one: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray
                ) -> np.ndarray:
    """Per pair its first row whose successors all lie in ``one`` (the pair's first row when
    none does), as ``segment_argbest`` of the safe rows in NumPy (1.3 ms of elevators.a-11-9's
    qualitative Pmax; this pass about 0.1 ms)."""
    n_pairs = len(pair_ptr) - 1
    out = np.empty(n_pairs, dtype=np.int64)
    for p in range(n_pairs):
        out[p] = pair_ptr[p]
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            ok = True
            for k in range(row_ptr[r], row_ptr[r + 1]):
                if not one[succ[k]]:
                    ok = False
                    break
            if ok:
                out[p] = r
                break
    return out


@_njit(cache=True, nogil=True, error_model="numpy")
def _stay_in(Z: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray,
             pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
             sc_out: np.ndarray, row_out: np.ndarray) -> None:
    """At each state of ``Z``, its first sensor choice each of whose pairs has a row with every
    successor in ``Z``, and per such pair its first such row, written in place (states without
    one, and pairs not so chosen, keep theirs).  Each row is read up to its first successor
    outside ``Z``: where the first choice stays, a few entries per state."""
    for s in range(len(Z)):
        if not Z[s]:
            continue
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            ok = True
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[e]
                found = -1
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    good = True
                    for k in range(row_ptr[r], row_ptr[r + 1]):
                        if not Z[succ[k]]:
                            good = False
                            break
                    if good:
                        found = r
                        break
                if found < 0:
                    ok = False
                    break
                row_out[p] = found
            if ok:
                sc_out[s] = c
                break


def stay_in(ind: Any, Z: np.ndarray, sc: np.ndarray, rows: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Copies of ``(sc, rows)`` with, at the states of ``Z``, choices that keep the run in
    ``Z`` where there are any (:func:`_stay_in`)."""
    arr = _cached_arrays(ind)
    sc2 = np.array(sc, dtype=np.int64)
    rows2 = np.array(rows, dtype=np.int64)
    _stay_in(_w(Z, np.bool_), arr[0], arr[1], arr[2], arr[4], arr[5], arr[6], sc2, rows2)
    return sc2, rows2


def first_safe_rows(ind: Any, one: np.ndarray) -> np.ndarray:
    """Per pair the first row staying in ``one`` (else its first row): :func:`_first_safe`."""
    arr = _cached_arrays(ind)
    return _first_safe(_w(one, np.bool_), arr[4], arr[5], arr[6])


def warm(sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, pair_ptr: np.ndarray,
         row_ptr: np.ndarray, succ: np.ndarray) -> tuple[np.ndarray, ...]:
    """Compile (or load) this module's kernels on the two-state model of
    :func:`jostle.analysis._kernels.warm` (its read-only arrays); returns the reverse arrays
    made for it (:func:`jostle.analysis._kernels_prob1e.warm` warms on them)."""
    i64 = np.int64
    one = np.ones(2, i64)
    rt_ptr, rt_idx = _transpose(2, row_ptr, succ)
    wt_ptr, wt_idx = _transpose(2, w_ptr, w_idx)
    _reverse_arrays(2, 2, row_ptr, succ, sc_ptr, w_ptr, w_idx, ro([1.0, 1.0], np.float64))
    rev = (ro(rt_ptr), ro(rt_idx), ro([0, 1], i64), ro(wt_ptr), ro(wt_idx), ro([0, 1], i64),
           ro(np.zeros(0, i64)))
    goal = np.array([False, True])
    _attractor(2, goal.copy(), np.ones(2, np.bool_), *rev, one, one, one, one)
    for seed in (False, True):
        _attractor_levels(2, goal.copy(), np.ones(2, np.bool_), *rev, row_ptr, pair_ptr, w_ptr,
                          sc_ptr, True, False, True, False, seed, succ, w_idx)
    _first_safe(goal.copy(), pair_ptr, row_ptr, succ)
    _stay_in(goal.copy(), sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr, succ, sc_ptr[:-1].copy(),
             pair_ptr[:-1].copy())
    return rev
