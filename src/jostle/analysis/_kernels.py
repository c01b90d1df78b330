"""Compiled kernels of the analysis engine (numba; extra ``jit``), issue 11.

Kernels over an induced model's flat arrays (sensor choices ``sc_ptr`` -> weighted pairs
``W`` -> rows ``pair_ptr`` -> entries ``row_ptr``/``succ``/``prob``); the attractors and the
Pmax = 1 set are in :mod:`jostle.analysis._kernels_qual`, the state graph's components and
their caches in :mod:`jostle.analysis._kernels_graph`, one state's Bellman values and the
Gauss-Seidel sweeps in :mod:`jostle.analysis._kernels_bellman`, the numba switch in
:mod:`jostle.analysis._jit`, the warm-up in :mod:`jostle.analysis._kernels_warm`:

* :func:`topological_solve`: values of a stochastic shortest path / reachability problem on a
  state set ``F``, strongly connected component by component in topological order (Tarjan's
  algorithm emits the components sinks first, so each is solved once, after everything it can
  reach): a component of one state without a self-loop is one Bellman step (exact given its
  successors), a larger one Gauss-Seidel value iteration that solves each state's self-loop,
  with Aitken jumps on steady geometric tails, and a component predicted to need more sweeps
  than the budget is handed back to the caller (policy iteration with a sparse LU:
  :mod:`jostle.analysis._kernels_pi` on the component's own system, or
  :mod:`jostle.analysis._policy`) and the pass resumes after it;
* :func:`greedy_residual`: one Bellman pass giving the greedy adversary and the largest
  positive and negative residuals, which the caller turns into the certificate of
  :mod:`jostle.analysis.expected` (no value is trusted without it).

Nothing here is trusted for correctness on its own: the topological pass only *proposes* values,
and the certificate judges them (stopping rule and bounds in :mod:`jostle.analysis.expected`).
Without numba the engine runs its NumPy/SciPy paths; :func:`available` says which.  Kernels are
compiled on first use and cached on disk (numba's ``cache=True``), with ``error_model="numpy"``:
a float division by zero gives IEEE inf/nan (no division here can be by zero: the self-loop
solve is guarded) instead of a Python exception, whose check on every division cost a fifth of
the sweeps' time (session 7, same process: resource-gathering.200-15-15's best case 69 -> 41 ms;
geometric mean over 15 queries 8.1 -> 6.3 ms).  The Bellman-value helpers are inlined into the
sweeps (``inline="always"``: a sweep of 1 319 states 185 -> 95 us).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from jostle.analysis._jit import _njit, available
from jostle.analysis._kernels_bellman import (
    _loop_state,
    _rows_value,
    _sweep,
    _sweep_one_row,
    _value,
    is_simple,
)

__all__ = ["available", "greedy_residual", "greedy_residuals", "is_simple", "topological_solve",
           "warm"]

_EPS = float(np.finfo(np.float64).eps)

#: status codes of :func:`topological_solve`
DONE = 0
STIFF = 1
#: Gauss-Seidel budget of a component in state updates, ``SWEEP_BUDGET + SWEEP_PER_STATE *
#: size`` (``max(8, budget // size)`` sweeps): past it the component goes to policy iteration on
#: its own system (compiled, SuperLU), which measured cheaper than longer sweeping.  A policy
#: evaluation costs a fixed part (SciPy's and SuperLU's setup, about 0.2 ms) and a part growing
#: with the size, and policy iteration takes a few: about ``3 (3000 + 15 size)`` updates' worth
#: at 60 ns per update.  Measured (session 7, same process, interleaved) against the flat
#: 5·10^4 used before: consensus.2-2's worst case 3.3 -> 1.1 ms, ij.10's best case 8.4 ->
#: 5.4 ms, consensus.4-2's best case 152 -> 135 ms; blocksworld.5's best case 4.5 -> 8.8 ms
#: (its 1 124-state component needs 33 sweeps with the extrapolation, predicted as more);
#: geometric mean over 60 queries 0.957 of before.  (Session 6: consensus.4-2, worst case,
#: 0.95 s with 10^6 updates, 0.13-0.17 s with 5·10^4.)
SWEEP_BUDGET = 9_000
SWEEP_PER_STATE = 45
#: the budget of a component handed to the whole-set policy-iteration engine (``big`` in
#: :func:`topological_solve`), whose mixing warm start and sweeps cost far more
BIG_SWEEP_BUDGET = 1_000_000
_BIG_MODES = {"none": 0, "half": 1, "all": 2}
#: Over-relaxed sweeps (successive over-relaxation, ``v <- v + om (T v - v)`` per state, issue
#: 11) on the components a whole-set engine would take, when the caller asks (``relax``): in
#: the flat part of a value (a biased walk far from its goal), each Gauss-Seidel sweep adds only
#: about ``1 / (1 - l)`` per state, ``l`` the mass on the states swept before it, and the sweeps
#: need as many sweeps as the value has such steps (G(300)'s worst case, swept from the goal
#: outwards: 379 sweeps; 1 076 expected steps).  Over-relaxing by ``om`` adds
#: ``om / (1 - om l)``; a mode alternating along the order is damped while ``om u < 1`` and
#: ``om l < 1`` (``u`` the mass swept after), and the flat mode fastest at ``om = 1 / (1 - u)``.
#: Each state takes ``min((1 - RELAX_MARGIN) / max(l, u), 1 / (1 - u))`` over its rows (at least
#: 1; :func:`_relaxation`).  G(300): 83 sweeps to the same values (margin 0.05: 119, 0.1: 196);
#: the certificate, not the sweeps, decides what is returned.
RELAX_MARGIN = 0.02
#: the budget of over-relaxed sweeps (per state of the component), against policy iteration's
#: LU factorisations: the whole-set policy iteration costs about 300 sweeps on G(300) and
#: 500-700 on G(1000), whose over-relaxed sweeps converge in 262 (their rate improves late:
#: at sweep 122 it predicts 562 in all)
RELAX_SWEEPS = 600
#: over-relaxed sweeps first carry the value out to the far end of the component (a front that
#: moves by about ``om / (1 - om l)`` per sweep), with changes that hardly shrink: the give-up
#: tests start after this many sweeps
RELAX_PATIENCE = 96
#: the smallest component ``big="half"`` hands to the whole-set engine: below it the component's
#: own LU wins (firewire.false-3-200's worst case, 2 299 of 4 091 states: 7 ms against 32 ms of
#: sweeps on the big budget and 52 ms in the whole-set engine), above it the whole-set engine's
#: solvers do (the grid G(100), 9 999 states: 0.09 s against 0.53 s on its own SuperLU)
BIG_MIN = 5_000


@_njit(cache=True, nogil=True, error_model="numpy")
def _relaxation(states: np.ndarray, n: int, sc_ptr: np.ndarray, w_ptr: np.ndarray,
                w_idx: np.ndarray, pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
                prob: np.ndarray) -> np.ndarray:
    """Per state of a component swept in the order ``states``, the over-relaxation factor
    ``min((1 - RELAX_MARGIN) / max(l, u), 1 / (1 - u))`` (at least 1) over its rows, ``l`` and
    ``u`` a row's masses on the states swept before and after it, as fractions of its mass
    off the state itself (:data:`RELAX_MARGIN`)."""
    m = len(states)
    pos = np.full(n, -1, dtype=np.int64)
    for j in range(m):
        pos[states[j]] = j
    om = np.ones(m)
    for j in range(m):
        s = states[j]
        best = np.inf
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[e]
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    lo = 0.0
                    up = 0.0
                    off = 0.0
                    for k in range(row_ptr[r], row_ptr[r + 1]):
                        t = succ[k]
                        if t != s:
                            off += prob[k]
                            if pos[t] >= 0:
                                if pos[t] < j:
                                    lo += prob[k]
                                else:
                                    up += prob[k]
                    if off > 0.0 and lo + up > 0.0:
                        x = min((1.0 - RELAX_MARGIN) * off / max(lo, up), off / (off - up))
                        if x < best:
                            best = x
        if np.isfinite(best):
            om[j] = max(1.0, best)
    return om


@_njit(cache=True, nogil=True, error_model="numpy")
def _solve_component(states: np.ndarray, v: np.ndarray, cost: np.ndarray, maximize: bool, row_max: bool,
                     simple: bool, stop: float, rtol: float, max_sweeps: int, budget: int,
                     om: np.ndarray, patience: int, sc_ptr: np.ndarray,
                     w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
                     pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray,
                     prob: np.ndarray) -> tuple[bool, int]:
    """Gauss-Seidel sweeps on one component until every change is below ``stop + rtol*|v|``.

    Gives up (returns False) when the observed contraction predicts more than ``max_sweeps``
    sweeps in all, or when the changes stop shrinking.  ``om`` (empty: none) over-relaxes state
    ``states[j]`` by ``om[j]``: ``v <- v + om (T v - v)`` (successive over-relaxation,
    :data:`RELAX_MARGIN`); those sweeps are judged only from sweep ``patience`` on, by a rate
    steady over two windows of 16 sweeps.
    """
    m = len(states)
    last = np.zeros(m)
    relaxed = len(om) == m and m > 0
    # a sweep budget in state updates (SWEEP_BUDGET): past it a sparse LU wins
    max_sweeps = min(max_sweeps, max(8, budget // max(m, 1)))
    hist = np.empty(max_sweeps + 1)
    k0 = 0  # first sweep of the current geometric run (reset after each extrapolation)
    jumps = 0
    # one row per pair at most states of a simple model: the sweep without the rows' choice
    one = 0
    if simple and not relaxed:
        for j in range(m):
            p = w_idx[states[j]]
            if pair_ptr[p + 1] - pair_ptr[p] == 1:
                one += 1
    one_row = simple and not relaxed and 2 * one >= m
    for sweep in range(max_sweeps):
        if one_row:
            delta, vmax = _sweep_one_row(states, v, cost, row_max, rtol, last, w_idx, pair_ptr,
                                         row_ptr, succ, prob)
        else:
            delta, vmax = _sweep(states, v, cost, maximize, row_max, simple, rtol, om, relaxed,
                                 last, sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ,
                                 prob)
        if not np.isfinite(delta):
            return False, sweep + 1
        if delta <= stop:
            return True, sweep + 1
        hist[sweep] = max(delta, 1e-300)
        # the excess the stop test allows: ``stop``, or with a relative stop (stop = 0, where
        # log(stop / delta) predicted infinitely many sweeps) ``rtol`` at the largest value (an
        # estimate for the prediction only; the test itself is per state)
        target = max(stop, rtol * vmax, 1e-300)
        if sweep - k0 >= 16:
            # contraction per sweep over the last 8 sweeps (one noisy ratio decides nothing)
            rho = (hist[sweep] / hist[sweep - 8]) ** 0.125
            rho_old = (hist[sweep - 8] / hist[sweep - 16]) ** 0.125
            if 0.0 < rho < 1.0 and abs(rho - rho_old) <= 1e-3 * rho and jumps < 4 and not relaxed:
                # a steady geometric tail: jump to its limit (Aitken; at most 4 times, so that a
                # tail the jumps do not shorten still meets the budget test below); the
                # certificate, not this guess, decides what is returned
                f = rho / (1.0 - rho)
                for j in range(m):
                    v[states[j]] += f * last[j]
                k0 = sweep + 1
                jumps += 1
                continue
            if relaxed:
                # over-relaxed sweeps: their changes first hold steady while the value travels
                # out (the front) and may rise and fall after it, so the budget test waits
                # ``patience`` sweeps and then judges only a rate steady over two windows of 16
                # (no progress, or more than twice the budget predicted);
                # no jumps (on the front's steady changes, a jump to a geometric limit
                # overshot G(1000)'s value by 7% and cost the whole budget)
                if sweep < patience or sweep - k0 < 32:
                    continue
                ra = (hist[sweep] / hist[sweep - 16]) ** 0.0625
                rb = (hist[sweep - 16] / hist[sweep - 32]) ** 0.0625
                if abs(ra - rb) <= 0.01:
                    # a rate past the front still improves late (G(1000): 0.95 at sweep 132,
                    # 649 sweeps predicted, 262 taken), so only one predicting more than twice
                    # the budget ends them early; the budget itself ends them anyway
                    if ra >= 1.0 or (sweep + np.log(target / hist[sweep]) / np.log(ra)
                                     > 2 * max_sweeps):
                        return False, sweep + 1
                continue
            if rho >= 1.0:
                if sweep - k0 >= 64:
                    return False, sweep + 1
            else:
                # judged from sweep 24 of a run, not 16: a rate that steadies late is
                # extrapolated first (cdrive.10's Pmax, 944 states: at sweep 17 it predicted
                # 108-126 sweeps, then converged in 31, against 0.69 ms of policy iteration)
                need = np.log(target / hist[sweep]) / np.log(rho)
                if sweep + need > max_sweeps and sweep - k0 >= 24:
                    return False, sweep + 1
    return False, max_sweeps


@_njit(cache=True, nogil=True, error_model="numpy")
def _topological(n: int, F: np.ndarray, v: np.ndarray, cost: np.ndarray, maximize: bool, row_max: bool,
                 simple: bool, stop: float, rtol: float, max_sweeps: int, budget: int, per_state: int,
                 big_budget: int, big_mode: int, big_min: int, relax: bool,
                 relax_stop: float, start: int,
                 order: np.ndarray,
                 comp_ptr: np.ndarray,
                 loop: np.ndarray, sc_ptr: np.ndarray, w_ptr: np.ndarray,
                 w_idx: np.ndarray, w_val: np.ndarray, pair_ptr: np.ndarray,
                 row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray
                 ) -> tuple[int, int, int]:
    """Solve components ``start..``; returns (status, component reached, total sweeps)."""
    n_comp = len(comp_ptr) - 1
    sweeps = 0
    for i in range(start, n_comp):
        a, b = comp_ptr[i], comp_ptr[i + 1]
        if b - a == 1 and loop[order[a]]:
            s = order[a]
            # a state alone with its self-loop: solved exactly, no sweeps (_loop_state)
            val, ok = _loop_state(s, v, cost[s], maximize, row_max, sc_ptr, w_ptr, w_idx, w_val,
                                  pair_ptr, row_ptr, succ, prob)
            if ok:
                v[s] = val
                continue
        if b - a == 1 and not loop[order[a]]:
            s = order[a]
            if simple:
                v[s] = cost[s] + 1.0 * _rows_value(w_idx[s], v, row_max, pair_ptr, row_ptr, succ,
                                                   prob)
            else:
                v[s] = cost[s] + _value(s, v, maximize, row_max, sc_ptr, w_ptr, w_idx, w_val,
                                        pair_ptr, row_ptr, succ, prob)
            continue
        # a component the caller hands to its whole-set policy iteration (``big``: 2 every
        # one, 1 those of at least half the set and ``big_min`` states) costs far more there
        # than on its own LU
        big = big_mode == 2 or (big_mode == 1 and 2 * (b - a) >= len(order)
                                and b - a >= big_min)
        bud = max(big_budget, 16 * (b - a)) if big else budget + per_state * (b - a)
        om = np.empty(0)
        patience = 0
        cstop = stop
        if big and relax:
            cstop = relax_stop
            # over-relaxed sweeps (RELAX_MARGIN) get the budget and patience of RELAX_SWEEPS
            om = _relaxation(order[a:b], n, sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr, succ, prob)
            bud = max(bud, RELAX_SWEEPS * (b - a))
            patience = RELAX_PATIENCE
        ok, k = _solve_component(order[a:b], v, cost, maximize, row_max, simple, cstop, rtol,
                                 max_sweeps, bud, om, patience,
                                 sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob)
        sweeps += k
        if not ok:
            return STIFF, i, sweeps
    return DONE, n_comp, sweeps


@_njit(cache=True, nogil=True, error_model="numpy")
def _greedy(n: int, F: np.ndarray, v: np.ndarray, cost: np.ndarray, maximize: bool, row_max: bool,
            sc_ptr: np.ndarray, w_ptr: np.ndarray, w_idx: np.ndarray, w_val: np.ndarray,
            pair_ptr: np.ndarray, row_ptr: np.ndarray, succ: np.ndarray, prob: np.ndarray,
            sc_choice: np.ndarray, row_choice: np.ndarray, res: np.ndarray, loc: np.ndarray
            ) -> tuple[float, float, float]:
    """Greedy adversary w.r.t. ``v`` on F (first best wins) and residuals of ``T v - v``.

    Returns ``(d+, d-, max |v| on F)``; ``sc_choice`` and ``row_choice`` are written in place,
    and so are, per state of F, the residual ``res[s] = cost[s] + (T v)(s) - v[s]`` and
    ``loc[s]``, the scale of its rounding error: ``max(|(T v)(s)|, |v[s]|)`` when no successor
    value is negative (each product then errs relative to itself, so the best of them does
    too), else the largest ``|v|`` at ``s`` and its successors.
    """
    inf = np.inf
    dp = 0.0
    dm = 0.0
    scale = 0.0
    for s in range(n):
        if not F[s]:
            continue
        best = -inf if maximize else inf
        bc = sc_ptr[s]
        big = abs(v[s])
        neg = False
        for c in range(sc_ptr[s], sc_ptr[s + 1]):
            z = 0.0
            for e in range(w_ptr[c], w_ptr[c + 1]):
                p = w_idx[e]
                bq = -inf if row_max else inf
                br = pair_ptr[p]
                for r in range(pair_ptr[p], pair_ptr[p + 1]):
                    q = 0.0
                    for k in range(row_ptr[r], row_ptr[r + 1]):
                        x = v[succ[k]]
                        q += prob[k] * x
                        if abs(x) > big:
                            big = abs(x)
                        if x < 0.0:
                            neg = True
                    if (row_max and q > bq) or (not row_max and q < bq):
                        bq = q
                        br = r
                row_choice[p] = br
                z += w_val[e] * bq
            if (maximize and z > best) or (not maximize and z < best):
                best = z
                bc = c
        sc_choice[s] = bc
        d = cost[s] + best - v[s]
        res[s] = d
        loc[s] = big if neg else max(abs(best), abs(v[s]))
        if d > dp:
            dp = d
        if -d > dm:
            dm = -d
        a = abs(v[s])
        if a > scale:
            scale = a
    return dp, dm, scale


# ---------------------------------------------------------------------------------------------
def ro(a: Any, dtype: Any = None) -> np.ndarray:
    """A read-only C-contiguous view of ``a`` (copied only to change the dtype or layout).

    Every model array a kernel reads goes through here, so each kernel sees one signature: numba
    compiles a separate specialisation for read-only and for writable arrays, and the model's
    own arrays are read-only while warm-up's and computed ones are not.  Mixed, the first real
    call compiled new specialisations inside the timed solve (about a second each on a fresh
    machine: the 10^5-state corridor's 1 s CPU budget failed in CI).  An array already so is
    returned itself (0.23 against 0.58 us; some 15 calls a query).
    """
    if type(a) is np.ndarray and (dtype is None or a.dtype == dtype):
        f = a.flags
        if not f.writeable and f.c_contiguous:
            return a
    v = np.ascontiguousarray(a, dtype=dtype).view()
    v.flags.writeable = False
    return v


def _w(a: Any, dtype: Any) -> np.ndarray:
    """A writable C-contiguous copy of a small per-call input (a state mask, a value vector)."""
    return np.array(a, dtype=dtype, order="C")


def _cost(cost: float | np.ndarray, n: int) -> np.ndarray:
    """The cost per state as the kernels take it: a writable float64 vector of length ``n``
    (a scalar is the same cost at every state)."""
    if isinstance(cost, float | int) or np.ndim(cost) == 0:
        return np.full(n, float(cost))
    c = _w(cost, np.float64)
    if c.shape != (n,):
        raise ValueError(f"cost vector of shape {c.shape}, expected ({n},)")
    return c


def _arrays(ind: Any) -> tuple[np.ndarray, ...]:
    m = ind.model
    W = ind.W
    return (ro(ind.sc_ptr, np.int64), ro(W.indptr, np.int64), ro(W.indices, np.int64),
            ro(W.data, np.float64), ro(m.pair_ptr, np.int64), ro(m.row_ptr, np.int64),
            ro(m.succ, np.int64), ro(m.prob, np.float64))


def _simple(ind: Any) -> bool:
    """:func:`is_simple`, kept on the model (asked per solve: 15 us on 1.5·10^4 states)."""
    if "_kernel_simple" not in ind.__dict__:
        arr = _cached_arrays(ind)
        object.__setattr__(ind, "_kernel_simple", bool(is_simple(arr[0], arr[1], arr[3])))
    return bool(ind.__dict__["_kernel_simple"])


def _cached_arrays(ind: Any) -> tuple[np.ndarray, ...]:
    got = getattr(ind, "_kernel_arrays", None)
    if got is None:
        got = _arrays(ind)
        try:
            object.__setattr__(ind, "_kernel_arrays", got)
        except (AttributeError, TypeError):  # pragma: no cover - slotted models
            pass
    return got


def topological_solve(ind: Any, F: np.ndarray, cost: float | np.ndarray, outside: np.ndarray, *,
                      maximize: bool, stop: float, rtol: float = 4 * _EPS,
                      max_sweeps: int = 20_000, budget: int | None = None,
                      big_budget: int = BIG_SWEEP_BUDGET, big: str = "half", stiff: Any = None,
                      row_max: bool | None = None,
                      arrays: tuple[np.ndarray, ...] | None = None,
                      initial: np.ndarray | None = None,
                      key: np.ndarray | Callable[[], np.ndarray] | None = None,
                      relax: bool = False, relax_stop: float | None = None
                      ) -> tuple[np.ndarray, dict[str, int]]:
    """Values on F, component by component in topological order (module docstring).

    ``initial`` (values on F, default 0) is where the sweeps start; it must be a sub-solution
    (``cost + T v >= v``, as 0 is for costs >= 0) so that they rise monotonically to the
    value.  It is not used when a component goes to a whole-set engine (``big``), which tells
    the states not reached yet by their value 0.  ``key`` (an integer per state) orders each
    component's sweeps, increasing and stably: the distance to the goal sweeps the states
    near it first, so that a value travels down a chain of near-certain moves in one sweep
    instead of one state per sweep (the best cases of the QVBS models: 893 sweeps against
    1 482 on elevators.a-11-9, 4 094 against 8 679 on resource-gathering.200-15-15,
    measured with ``initial`` the same distance).

    ``relax``: a component ``big`` hands to a whole-set engine is first swept over-relaxed
    (:data:`RELAX_MARGIN`, with the budget :data:`RELAX_SWEEPS`), and handed over only if
    those sweeps give up; they stop on changes below ``relax_stop`` (default ``stop``).
    ``key`` may then be a function returning the key, called only when
    such a component exists (the distance to the goal costs an attractor, which the other
    components' sweeps do not repay: session 10).

    ``maximize`` is the direction of the sensor-choice level and ``row_max`` (default: the
    same) that of the row level: a robot minimising over actions against an adversary
    maximising over rows is ``maximize=False, row_max=True`` over ``arrays`` whose sensor
    choices are the actions (:func:`jostle.planning.optimal.plan_min_expected`).  ``outside``
    gives the fixed values off F (``inf`` allowed); ``cost`` is one cost per step or a vector
    of one per state.  ``stiff(states, v)`` solves a component the
    sweeps give up on (``v`` holds every value the component depends on) and returns the new
    ``v``; without it a stiff component ends the pass and ``info["stiff"]`` is 1.  Returns
    ``(v, info)`` with counts of components, sweeps and stiff components.  ``budget`` is the
    sweep budget of a component in state updates; ``big`` says which components ``stiff`` hands
    to a whole-set engine ("all", "half": those of at least half of F, "none"), which get
    ``big_budget`` instead.  Sets with many transitions are swept in a copy renumbered in
    component order (:mod:`jostle.analysis._kernels_layout`; same values, cache-friendly).
    """
    from jostle.analysis._kernels_graph import _big_summary, _components, _layout

    arr = arrays if arrays is not None else _cached_arrays(ind)
    rmax = maximize if row_max is None else row_max
    n = len(arr[0]) - 1
    Fm = _w(F, np.bool_)
    unsorted = None
    if callable(key):  # wanted only for an over-relaxed component (``relax``)
        unsorted = _components(ind, Fm, arr, None)
        big_any = _big_summary(unsorted[2], len(unsorted[1]), big)[0]
        key = key() if relax and big_any else None
    elif key is not None:  # the components without the key, kept if a one-pass bound asked
        unsorted = _components(ind, Fm, arr, None)
    loop, order, comp_ptr = _components(ind, Fm, arr, key, unsorted)
    has_big, largest, n_big = _big_summary(comp_ptr, len(order), big)
    if initial is not None and has_big:
        initial = None  # a whole-set engine may take a component: it needs the zeros
    v = np.where(Fm, 0.0 if initial is None else initial, outside).astype(np.float64)
    cv = _cost(cost, n)
    info = {"components": len(comp_ptr) - 1, "sweeps": 0, "stiff": 0, "largest": largest,
            "relaxed": n_big if relax else 0}
    # large sets: sweep a copy renumbered in component order (cache-friendly; same values)
    lay = _layout(ind, Fm, arr, order, key)
    if lay is None:
        karr, korder, kloop, kF, kv, kc = arr, order, loop, Fm, v, cv
    else:
        perm, pos, karr = lay
        korder, kloop, kF, kv = np.arange(len(order), dtype=np.int64), loop[perm], Fm[perm], v[perm]
        kc = cv[perm]
    simple = _simple(ind) if lay is None and arrays is None else bool(is_simple(*karr[:2], karr[3]))
    start = 0
    synced = 0  # with the layout: the renumbered states below this are current in v
    while True:
        status, i, k = _topological(n, kF, kv, kc, bool(maximize), bool(rmax), simple,
                                    float(stop), float(rtol), int(max_sweeps),
                                    SWEEP_BUDGET if budget is None else int(budget),
                                    SWEEP_PER_STATE if budget is None else 0,
                                    int(big_budget), _BIG_MODES[big], BIG_MIN, bool(relax),
                                    float(stop if relax_stop is None else relax_stop),
                                    start, korder,
                                    comp_ptr, kloop, *karr)
        info["sweeps"] += k
        if status == DONE or stiff is None:
            if status != DONE:
                info["stiff"] += 1
            return (kv if lay is None else kv[pos]), info
        info["stiff"] += 1
        a, b = comp_ptr[i], comp_ptr[i + 1]
        if relax and _big_summary(comp_ptr[i:i + 2] - a, len(order), big)[2]:
            info["relaxed"] -= 1  # its over-relaxed sweeps gave up
        if lay is None:
            kv = v = np.asarray(stiff(order[a:b], kv), dtype=np.float64)
        else:
            # only what changed crosses between the numberings (two full gathers per stiff
            # component cost consensus.4-2's best case, 65 of them, several ms): the states
            # solved since the last hand-off, then the component's new values; a component a
            # whole-set engine may take (it may solve beyond the component) crosses in full
            v[perm[synced:b]] = kv[synced:b]
            v = np.asarray(stiff(order[a:b], v), dtype=np.float64)
            if b - a >= BIG_MIN:
                kv = v[perm]
            else:
                kv[a:b] = v[perm[a:b]]
            synced = b
        start = i + 1


def greedy_residual(ind: Any, F: np.ndarray, v: np.ndarray, cost: float | np.ndarray, *,
                    maximize: bool, row_max: bool | None = None,
                    arrays: tuple[np.ndarray, ...] | None = None
                    ) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """(sensor choice per state, row per pair, d+, d-, max |v| on F) of the greedy choices."""
    sc, rows, dp, dm, scale, _, _ = greedy_residuals(ind, F, v, cost, maximize=maximize,
                                                     row_max=row_max, arrays=arrays)
    return sc, rows, dp, dm, scale


def greedy_residuals(ind: Any, F: np.ndarray, v: np.ndarray, cost: float | np.ndarray, *,
                     maximize: bool, row_max: bool | None = None,
                     arrays: tuple[np.ndarray, ...] | None = None
                     ) -> tuple[np.ndarray, np.ndarray, float, float, float, np.ndarray,
                                np.ndarray]:
    """:func:`greedy_residual` and, per state of F, the residual ``cost + T v - v`` and the
    largest ``|v|`` at the state and its successors (0 off F)."""
    arr = arrays if arrays is not None else _cached_arrays(ind)
    rmax = maximize if row_max is None else row_max
    n = len(arr[0]) - 1
    sc = arr[0][:-1].copy()
    rows = arr[4][:-1].copy()
    res = np.zeros(n)
    loc = np.zeros(n)
    dp, dm, scale = _greedy(n, _w(F, np.bool_), _w(v, np.float64), _cost(cost, n),
                            bool(maximize), bool(rmax), *arr, sc, rows, res, loc)
    return sc, rows, float(dp), float(dm), float(scale), res, loc


def warm() -> None:
    """Compile (or load from numba's cache) every kernel on a two-state model
    (:func:`jostle.analysis._kernels_warm.warm_all`)."""
    if not available():
        return
    from jostle.analysis._kernels_warm import warm_all

    warm_all()
