"""Compiled rounds of the Pmax = 1 set (Prob1E) and their witness (numba; extra ``jit``),
issue 11.

Split from :mod:`jostle.analysis._kernels_qual`, whose attractors each round runs:

* :func:`prob1e`: the rounds of :attr:`jostle.analysis.qualitative.Qualitative.almost_sure_some`
  (Prob1E with the cascade) and their witness in one call;
* :func:`_leave`: the safe rows and sensor choices kept current as states leave the set.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.analysis._kernels import _cached_arrays, _njit, _w, ro
from jostle.analysis._kernels_qual import _attractor, _need, _reverse, _simple_attractor

__all__ = ["prob1e", "warm"]


_BIG = np.iinfo(np.int64).max


@_njit(cache=True, nogil=True, error_model="numpy")
def _prob1e(n: int, goal: np.ndarray, u: np.ndarray, max_rounds: int, rt_ptr: np.ndarray,
            rt_idx: np.ndarray, row_pair: np.ndarray, wt_ptr: np.ndarray, wt_idx: np.ndarray,
            sc_state: np.ndarray, pair_st: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
            pair_ptr: np.ndarray,
            w_ptr: np.ndarray, w_idx: np.ndarray, sc_ptr: np.ndarray, pair_state: np.ndarray,
            rank0: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rounds of Prob1E from ``u`` (at most ``max_rounds``; -1: until the set is stable).

    Each round, as :attr:`jostle.analysis.qualitative.Qualitative._prob1e` in NumPy: the states
    that cannot avoid leaving ``u`` with positive probability leave it (an attractor of the
    complement: rows "any", pairs "all", sensor choices "any", states "all", outside the goal);
    then the rows that stay in ``u`` are safe, a pair is safe with a safe row, a sensor choice
    with every pair it executes safe, and ``u`` becomes the attractor of the goal within ``u``
    through safe choices (every level "any").  Returns ``(stable, u, rank, safe rows, safe
    sensor choices)`` with the last attractor's ranks.  ``rank0`` (when not empty) says that
    ``u`` is the Pmax > 0 attractor with these ranks: a set no row leaves is then stable with
    no round (elevators.a-11-9, every state in it: 1.1 ms of two attractors saved).
    """
    n_rows = len(row_ptr) - 1
    n_pairs = len(pair_ptr) - 1
    n_sc = len(w_ptr) - 1
    # the safe choices of ``u``, kept current as states leave it (_leave)
    safe_row = np.zeros(n_rows, dtype=np.bool_)
    sc_safe = np.zeros(n_sc, dtype=np.bool_)
    _safe_choices(u, row_ptr, succ, pair_ptr, w_ptr, w_idx, safe_row, sc_safe)
    if len(rank0) > 0:
        # ``u`` is the Pmax > 0 set and ``rank0`` its attractor's ranks: when no row of its
        # states outside the goal leaves it, the first round removes nothing and its attractor
        # through the (then all safe) choices is that same attractor: stable at once
        closed = True
        for p in range(n_pairs):
            if u[pair_state[p]] and not goal[pair_state[p]]:
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    if not safe_row[r]:
                        closed = False
                        break
            if not closed:
                break
        if closed:
            return True, u, rank0.copy(), safe_row, sc_safe
    simple = len(pair_st) > 0  # both attractors by _simple_attractor: no count arrays
    no_mask = np.zeros(0, dtype=np.bool_)
    not_goal = ~goal
    rank = np.full(n, -1, dtype=np.int64)
    rounds = 0
    while max_rounds < 0 or rounds < max_rounds:
        rounds += 1
        if simple:  # the complement's attractor from the few states it may take
            out, _, _, _ = _simple_attractor(n, ~u, not_goal, rt_ptr, rt_idx, row_pair, pair_st,
                                             row_ptr, pair_ptr, False, True, True, succ, w_idx,
                                             no_mask)
        else:
            out, _, _, _ = _attractor(n, ~u, not_goal, rt_ptr, rt_idx, row_pair, wt_ptr,
                                      wt_idx, sc_state, pair_st, _need(row_ptr, False),
                                      _need(pair_ptr, True), _need(w_ptr, False),
                                      _need(sc_ptr, True))
        # the states leaving ``u`` make unsafe the rows entering them, and through them their
        # pairs and sensor choices: the arrays a new pass over every row gives (58 us of
        # firewire_dl.3-200's Pmax), by the leaving states' reverse edges alone
        _leave(u, out, rt_ptr, rt_idx, row_pair, wt_ptr, wt_idx, pair_st, pair_ptr, safe_row,
               sc_safe)
        if simple:  # the goal's attractor in u through the safe rows (and choices) alone
            inside, rank, _, _ = _simple_attractor(n, goal.copy(), u & sc_safe, rt_ptr, rt_idx,
                                                   row_pair, pair_st, row_ptr, pair_ptr, False,
                                                   False, False, succ, w_idx, safe_row)
        else:
            inside, rank, _, _ = _attractor(n, goal.copy(), u.copy(), rt_ptr, rt_idx, row_pair,
                                            wt_ptr, wt_idx, sc_state, pair_st,
                                            np.where(safe_row, 1, _BIG),
                                            _need(pair_ptr, False), np.where(sc_safe, 1, _BIG),
                                            _need(sc_ptr, False))
        same = True
        grows = False  # a goal state the caller's u left out joins it
        for s in range(n):
            if inside[s] != u[s]:
                same = False
                if inside[s]:
                    grows = True
        if same:
            return True, u, rank, safe_row, sc_safe
        if grows:
            u = inside
            _safe_choices(u, row_ptr, succ, pair_ptr, w_ptr, w_idx, safe_row, sc_safe)
        else:  # u shrinks to the attractor: the safe choices follow the states leaving
            _leave(u, ~inside, rt_ptr, rt_idx, row_pair, wt_ptr, wt_idx, pair_st, pair_ptr,
                   safe_row, sc_safe)
    return False, u, rank, safe_row, sc_safe


@_njit(cache=True, nogil=True, error_model="numpy")
def _leave(u: np.ndarray, out: np.ndarray, rt_ptr: np.ndarray, rt_idx: np.ndarray,
           row_pair: np.ndarray, wt_ptr: np.ndarray, wt_idx: np.ndarray, pair_st: np.ndarray,
           pair_ptr: np.ndarray, safe_row: np.ndarray, sc_safe: np.ndarray) -> None:
    """In place: the states of ``out`` leave ``u``, and the safe rows, pairs and sensor choices
    of :func:`_safe_choices` follow (a row entering a leaving state is no longer safe; its pair
    stays safe while another row of it is; a sensor choice executing a pair that is not
    becomes unsafe): the arrays a new :func:`_safe_choices` of the smaller ``u`` gives, by the
    reverse edges of the leaving states alone."""
    simple = len(pair_st) > 0
    for x in range(len(u)):
        if not (out[x] and u[x]):
            continue
        u[x] = False
        for e in range(rt_ptr[x], rt_ptr[x + 1]):
            r = rt_idx[e]
            if not safe_row[r]:
                continue
            safe_row[r] = False
            p = row_pair[r]
            alive = False
            for r2 in range(pair_ptr[p], pair_ptr[p + 1]):
                if safe_row[r2]:
                    alive = True
                    break
            if alive:
                continue
            if simple:
                c = pair_st[p]
                if c >= 0:
                    sc_safe[c] = False
            else:
                for f in range(wt_ptr[p], wt_ptr[p + 1]):
                    sc_safe[wt_idx[f]] = False


@_njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _safe_choices(u: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, pair_ptr: np.ndarray,
                  w_ptr: np.ndarray, w_idx: np.ndarray, safe_row: np.ndarray,
                  sc_safe: np.ndarray) -> None:
    """In place: the rows whose successors all lie in ``u``, and the sensor choices every
    pair of which has such a row."""
    n_pairs = len(pair_ptr) - 1
    for r in range(len(row_ptr) - 1):
        ok = True
        for k in range(row_ptr[r], row_ptr[r + 1]):
            if not u[succ[k]]:
                ok = False
                break
        safe_row[r] = ok
    pair_safe = np.zeros(n_pairs, dtype=np.bool_)
    for p in range(n_pairs):
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            if safe_row[r]:
                pair_safe[p] = True
                break
    for c in range(len(w_ptr) - 1):
        ok = True
        for e in range(w_ptr[c], w_ptr[c + 1]):
            if not pair_safe[w_idx[e]]:
                ok = False
                break
        sc_safe[c] = ok


@_njit(cache=True, nogil=True, error_model="numpy")
def _witness(n: int, rank: np.ndarray, safe_row: np.ndarray, sc_safe: np.ndarray,
             row_ptr: np.ndarray, succ: np.ndarray, row_pair: np.ndarray,
             pair_state: np.ndarray, pair_ptr: np.ndarray, w_ptr: np.ndarray,
             w_idx: np.ndarray, sc_ptr: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`jostle.analysis.qualitative._witness` compiled: per pair the first safe row with
    a successor of lower rank than its state, per ranked state the first safe sensor choice
    executing such a pair (-1 where none); and per pair that row where there is one, else its
    first safe row, else its first row (the proper adversary's rows: the witness where it is,
    :func:`first_safe_rows` of the set elsewhere, whose pass over the rows this saves)."""
    n_pairs = len(pair_ptr) - 1
    pair_w = np.full(n_pairs, -1, dtype=np.int64)
    rows = np.empty(n_pairs, dtype=np.int64)
    for p in range(n_pairs):
        rows[p] = pair_ptr[p]
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            if safe_row[r]:
                rows[p] = r
                break
        s = pair_state[p]
        if rank[s] <= 0:
            continue
        for r in range(pair_ptr[p], pair_ptr[p + 1]):
            if not safe_row[r]:
                continue
            hit = False
            for k in range(row_ptr[r], row_ptr[r + 1]):
                t = succ[k]
                if rank[t] >= 0 and rank[t] < rank[s]:
                    hit = True
                    break
            if hit:
                pair_w[p] = r
                rows[p] = r
                break
    sc_w = np.full(n, -1, dtype=np.int64)
    for s in range(n):
        if rank[s] <= 0:
            continue
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            if not sc_safe[c]:
                continue
            hit = False
            for e in range(w_ptr[c], w_ptr[c + 1]):
                if pair_w[w_idx[e]] >= 0:
                    hit = True
                    break
            if hit:
                sc_w[s] = c
                break
    return sc_w, pair_w, rows


def prob1e(ind: Any, u: np.ndarray, *, max_rounds: int, rank: np.ndarray | None = None
           ) -> tuple[bool, np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                      tuple[np.ndarray, np.ndarray]]:
    """``(stable, u, witness, (safe rows, safe sensor choices))``: rounds of Prob1E from ``u``
    (the caller's possible set, or the set it narrowed), the witness (sensor choice per state,
    row per pair, and the proper adversary's row per pair of :func:`_witness`) once stable.
    ``rank``: the ranks of ``u`` as the Pmax > 0 attractor (:func:`_prob1e`'s shortcut)."""
    arr = _cached_arrays(ind)
    rev = _reverse(ind)
    ps = _pair_state(ind)
    r0 = np.zeros(0, np.int64) if rank is None else _w(rank, np.int64)
    stable, u2, rank2, safe_row, sc_safe = _prob1e(
        ind.n_states, _w(ind.goal, np.bool_), _w(u, np.bool_), int(max_rounds), *rev,
        arr[5], arr[6], arr[4], arr[1], arr[2], arr[0], ps, r0)
    if not stable:
        return False, u2, None, (safe_row, sc_safe)
    wit = _witness(ind.n_states, rank2, safe_row, sc_safe, arr[5], arr[6], rev[2], ps, arr[4],
                   arr[1], arr[2], arr[0])
    return True, u2, wit, (safe_row, sc_safe)


def _pair_state(ind: Any) -> np.ndarray:
    got = getattr(ind, "_kernel_pair_state", None)
    if got is None:
        got = ro(ind.model.pair_state, np.int64)
        try:
            object.__setattr__(ind, "_kernel_pair_state", got)
        except (AttributeError, TypeError):  # pragma: no cover - slotted models
            pass
    return got


def warm(rev: tuple[np.ndarray, ...], sc_ptr: np.ndarray, w_ptr: np.ndarray,
         w_idx: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray) -> None:
    """Compile (or load) this module's kernels on the two-state model of
    :func:`jostle.analysis._kernels.warm` (its read-only arrays; ``rev`` its reverse arrays)."""
    i64 = np.int64
    goal = np.array([False, True])
    ps = ro([0, 1], i64)
    for r0 in (np.zeros(0, i64), np.array([1, 0], i64)):
        _, _, rank, safe_row, sc_safe = _prob1e(2, goal.copy(), np.ones(2, np.bool_), -1,
                                                *rev, row_ptr, succ, pair_ptr, w_ptr, w_idx,
                                                sc_ptr, ps, r0)
    _witness(2, rank, safe_row, sc_safe, row_ptr, succ, rev[2], ps, pair_ptr, w_ptr, w_idx,
             sc_ptr)
