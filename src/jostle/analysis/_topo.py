"""The topological engine: compiled component-by-component solves, certified (issue 11).

Package-internal.  :func:`steps` and :func:`reach` propose values with
:func:`jostle.analysis._kernels.topological_solve` (strongly connected components in topological
order; Gauss-Seidel per component; a component the sweeps give up on goes to policy iteration
with a sparse LU, :func:`jostle.analysis._policy.policy_iteration`), then certify them with the
same Bellman-residual bounds as the policy-iteration engine (:mod:`jostle.analysis.expected`):

* expected steps: with ``d±`` the residuals of ``T v - v`` (greedy adversary; rounding slack
  added), the bracket of :func:`jostle.analysis._policy.bracket`;
* Pmin: ``|v_sigma - v| <= d * h`` with ``h`` a certified upper bound on the expected time spent
  in the uncertain set under any adversary (itself solved here, to a loose tolerance, because
  only an upper bound is needed).

Either returns None when the certificate misses ``tol``; the caller then runs the
policy-iteration engine, so the answer never depends on this path being right.

Rounding slack: a value is a sum of at most ``K`` non-negative products (``K`` the longest row
plus the most pairs a sensor choice executes); its relative rounding error is at most
``K * eps`` (Higham, Accuracy and Stability of Numerical Algorithms, §4.2), so each residual is
widened by ``(K + 4) * eps * (max|v| + 1)``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from jostle.analysis._policy import AdversaryPolicy, bracket, bracket_extended, residual
from jostle.induced import InducedModel

__all__ = ["reach", "steps", "use_kernels", "use_kernels_for"]

_EPS = float(np.finfo(np.float64).eps)
#: below this many transitions the NumPy engine answers within a few milliseconds and loading
#: the compiled kernels (importing numba) would cost more than it saves in one process
_MIN_ENTRIES = 4_000


#: a model whose transitions all stay within this many states of their source is banded: the
#: NumPy engine's banded LU solves it in linear time (bandwidth <= 8, as in
#: :func:`jostle.analysis._linalg.banded_lu`)
_BANDED = 8


def use_kernels(ind: InducedModel) -> bool:
    """Whether the compiled topological engine should run on ``ind``.

    Yes when numba is installed (and ``JOSTLE_NO_JIT`` is unset) and either the kernels are
    loaded already or the model has at least ``_MIN_ENTRIES`` transitions and is not banded.
    A banded model (every transition within ``_BANDED`` states of its source: corridors,
    chains) is served in linear time by the NumPy engine, and loading the kernels in a fresh
    process (importing numba, loading each kernel from its cache: 1.5-2 s) would cost more than
    they save: measured on the 10^5-state corridor, ``jostle analyze --json`` takes 4.6-4.9 s
    without them against 6.7 s with them.
    """
    if "jostle.analysis._kernels" not in sys.modules and _banded(ind):
        return False
    return use_kernels_for(len(ind.model.succ))


def _banded(ind: InducedModel) -> bool:
    m = ind.model
    b = ind.__dict__.get("_banded_cache")
    if b is None:
        src = np.repeat(np.arange(m.n_states), np.diff(m.row_ptr[m.pair_ptr[m.state_ptr]]))
        b = bool(len(m.succ) == 0 or np.abs(m.succ - src).max() <= _BANDED)
        object.__setattr__(ind, "_banded_cache", b)
    return b


def use_kernels_for(n_entries: int) -> bool:
    """:func:`use_kernels` for a model with ``n_entries`` transitions.

    Once the kernels are loaded, their own ``available()`` answers (it read ``JOSTLE_NO_JIT``
    at import): a dictionary lookup, where the environment lookup and three imports first
    made :func:`use_kernels` 2.3 us a call (now 1.1 us; two to four calls a query, whose
    smallest take 0.1 ms: csma.2-2's Pmin)."""
    k = sys.modules.get("jostle.analysis._kernels")
    if k is not None:
        return bool(k.available())
    import importlib.util
    import os

    if os.environ.get("JOSTLE_NO_JIT"):
        return False
    if n_entries < _MIN_ENTRIES:
        return False
    return importlib.util.find_spec("numba") is not None


def _slack(ind: InducedModel, scale: float) -> float:
    return _row_terms(ind) * _EPS * (scale + 1.0)


def _stiff_solver(ind: InducedModel, F: np.ndarray, cost: float, *, maximize: bool,
                  sc0: np.ndarray | Callable[[], tuple[np.ndarray, np.ndarray]],
                  row0: np.ndarray | None, all_proper: bool,
                  allowed_rows: np.ndarray | None = None, allowed_sc: np.ndarray | None = None,
                  linear_solver: str = "auto", tol: float | None = None) -> Any:
    """Policy iteration on a component the sweeps gave up on, from the proper policy (sc0, row0).

    An expected-steps component holding at least half of F and ``_kernels.BIG_MIN`` states
    goes to the policy-iteration engine
    of :mod:`jostle.analysis._policy` (allowed choices, warm start by the mixing adversary,
    banded/triangular/PARDISO solves: the shapes it was tuned on, e.g. a 10^5-state corridor or
    the grid family); any other to
    :func:`jostle.analysis._kernels_pi.component_policy_iteration` on the component's own system
    (SuperLU of that policy's matrix), starting greedy w.r.t. the swept values where every
    adversary is proper, else (``all_proper`` False: the best case, where looping costs
    infinitely much) from the proper policy (sc0, row0).  Probability solves (cost 0) always take
    the component's own system: the mixing adversary's union pattern fills in far more than one
    policy's matrix (zeroconf.20-2-false, 59 672 unknowns: 3.0·10^6 against 2.1·10^5 factor
    entries, 2.3 s against 0.09 s per SuperLU factorisation).

    ``sc0`` may be a function returning ``(sc0, row0)`` (``row0`` None): called when a component
    first needs them, so that a solve no component of which is stiff does not make them (the
    best case's start from the Pmax = 1 witness and the first safe rows: a pass over every
    pair, 0.14 ms of tireworld.17's best case).
    """
    from jostle.analysis import _kernels, _kernels_pi
    from jostle.analysis._policy import policy_iteration

    made: list[np.ndarray] = []
    n_f = int(F.sum())

    def start() -> list[np.ndarray]:
        """``[sc0, row0, sc, rows]``: the start, and the working copies component policy
        iteration improves in place from component to component."""
        if not made:
            if callable(sc0):
                a, b = sc0()
            else:
                assert row0 is not None
                a, b = sc0, row0
            made.extend([a, b, np.asarray(a, dtype=np.int64).copy(),
                         np.asarray(b, dtype=np.int64).copy()])
        return made

    def solve(states: np.ndarray, v: np.ndarray) -> np.ndarray:
        s0, r0, sc, rows = start()
        # a large expected-steps component: the whole-set engine, with its allowed choices,
        # proper warm start and the solvers tuned on such shapes
        if 2 * len(states) >= n_f and len(states) >= _kernels.BIG_MIN and cost > 0:
            mask = np.zeros(ind.n_states, dtype=bool)
            mask[states] = True
            if not all_proper and cost > 0:
                # and every component not reached yet (value still 0: a solved one has >= cost),
                # so that the engine solves the rest of F once, not once per stiff component
                # (5 whole-model solves made consensus.2-16's best case slower than the engine
                # alone); the pass then finds those components converged at the first sweep
                mask |= F & (v == 0.0)
            certify = None
            if cost == 1.0 and tol is not None:  # stop as soon as the component is certified
                def certify(vv: np.ndarray, pp: AdversaryPolicy) -> bool:
                    res = residual(ind, vv, mask, 1.0, maximize=maximize, policy=pp)
                    return bracket(vv, mask, res, maximize=maximize)[2] <= 0.5 * tol
            out, _, _ = policy_iteration(ind, mask, cost, v, maximize=maximize, sc0=s0,
                                         row0=r0, max_iter=1000, allowed_rows=allowed_rows,
                                         allowed_sc=allowed_sc, linear_solver=linear_solver,
                                         certify=certify)
            return np.asarray(out, dtype=np.float64).copy()
        # (where some adversary is improper, from the proper policy (sc0, row0): improvement on
        # strict gains keeps a policy proper when looping costs infinitely much)
        out, _ = _kernels_pi.component_policy_iteration(ind, states, v, cost, maximize=maximize,
                                                     sc_choice=sc, row_choice=rows,
                                                     greedy_start=all_proper, max_iter=100,
                                                     greedy_if_proper=not all_proper)
        return out
    return solve


def steps(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, maximize: bool, tol: float,
          sc0: np.ndarray | Callable[[], tuple[np.ndarray, np.ndarray]],
          row0: np.ndarray | None, allowed_rows: np.ndarray | None,
          allowed_sc: np.ndarray | None, linear_solver: str,
          distance: np.ndarray | Callable[[], np.ndarray] | None = None
          ) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str,
                     tuple[float, float] | None] | None:
    """Certified expected steps on F, or None when the certificate misses ``tol``.

    Returns ``(values, policy, lower, upper, method, residual)``: ``residual`` is ``(d+, d-)``,
    the largest ``1 + T v - v`` and ``v - 1 - T v`` on F (each at least 0, no rounding slack)
    of the returned values, as the certificate's greedy pass measured them; None where the
    returned values are not the ones it measured (the extended-precision refinement).

    ``distance`` (every state of F at a finite distance >= 1 from the goal in the support
    graph: breadth-first ranks; or a function returning them) starts the sweeps and orders
    them; in the worst case (``maximize``; there the Pmin > 0 attractor's ranks) it only
    orders the over-relaxed sweeps of a component the whole-set engine would take, and is
    called only then.  It is a sub-solution,
    ``1 + T d >= d``, since every successor of a state lies at most one step closer to the
    goal (or outside F, where the value is infinite), so the sweeps still rise monotonically
    to the value; a chain of near-certain moves is then close to its value from the start
    and is swept from the goal outwards (:func:`jostle.analysis._kernels.topological_solve`).
    """
    from jostle.analysis import _kernels

    done = acyclic_steps(ind, F, outside, maximize=maximize, tol=tol)
    if done is not None:
        return done
    stiff = _stiff_solver(ind, F, 1.0, maximize=maximize, sc0=sc0, row0=row0,
                          all_proper=maximize, allowed_rows=allowed_rows, allowed_sc=allowed_sc,
                          linear_solver=linear_solver, tol=tol)
    d = distance() if callable(distance) and not maximize else distance
    initial = None if d is None or callable(d) else np.maximum(d, 0).astype(np.float64)
    # over-relaxed sweeps stop on changes below tol / 10: their residuals then measured a
    # fifth of that (G(300), margin 30 on the gap), and Gauss-Seidel's 1e-3 cost them 9 of
    # 83 sweeps; a miss still falls back to policy iteration (the caller)
    v, info = _kernels.topological_solve(ind, F, 1.0, outside, maximize=maximize,
                                         stop=1e-3 * tol, stiff=stiff,
                                         big="half", initial=initial, key=d, relax=True,
                                         relax_stop=0.1 * tol)
    sc, rows, dp, dm, scale = _kernels.greedy_residual(ind, F, v, 1.0, maximize=maximize)
    sl = _slack(ind, scale)
    res = (dp + sl, dm + sl, dp + sl, dm + sl)  # the greedy adversary attains T v
    lower, upper, gap = bracket(v, F, res, maximize=maximize)
    pol = AdversaryPolicy(sc, rows)
    method = _method(info) + "+residual-certificate"
    measured: tuple[float, float] | None = (dp, dm)
    if not gap <= tol and gap < 1.0:  # long horizons: the certificate in extended precision
        v2, lo2, up2, gap2 = bracket_extended(ind, v, F, pol, 1.0, maximize=maximize)
        if gap2 < gap:
            v, lower, upper, gap = v2, lo2, up2, gap2
            method += " (extended precision)"
            measured = None
    if not gap <= tol:
        return None
    # v >= 0 lies in its bracket [v / (1 + d-), v / (1 - d+)] (a division by a number >= 1,
    # resp. <= 1, rounds towards v at worst), so the clip changes nothing there
    if not float(v.min(initial=0.0)) >= 0.0:
        v = np.clip(v, lower, upper)
    return v, pol, lower, upper, method, measured


def reach(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, tol: float,
          sc0: np.ndarray, row0: np.ndarray, maximize: bool = False, relative: bool = False,
          acyclic: bool = True
          ) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str] | None:
    """Certified Pmin (``maximize`` False) or Pmax on F, or None.

    Where F has no cycle, first the one-pass bounds of :func:`acyclic_reach` (``acyclic``
    False: the caller tried them already); then interval iteration (:func:`interval_reach`:
    both bounds swept, no certificate afterwards), which on the four QVBS queries that reach
    it took 0.55-0.82 of the time of the residual certificate below (same process,
    interleaved: tireworld.17's Pmax 3.3 against 5.8 ms, zeroconf.1000-8-true's Pmin 0.61
    against 1.10 ms).  Where its sweeps give up, the value is solved and certified as follows.

    Every adversary must leave F almost surely (Pmin's uncertain set; for Pmax a maybe set
    without end components).  With ``d+`` and ``d-`` the residuals of ``T v - v`` and ``g`` a
    checked super-solution of the largest expected time in F, ``1 + P_a g <= g``, the vectors
    ``v + d+ g`` and ``v - d- g`` are a super- and a sub-fixed point of the Bellman operator,
    whose fixed point on F is unique; they bracket the value.

    The time bound ``g`` is first taken over the near-optimal choices only
    (:func:`_near_optimal`): a choice whose one-step value is worse than the best by more than
    ``delta >= d (1 + max g)`` cannot break the hard side's inequality, so it need not be
    bounded.  Where an adversary can stall for exponentially long by playing badly (a biased
    walk held in the middle by two coins), the near-optimal choices still leave quickly.
    Failing that, the time over every choice (the earlier method); failing both, None.

    With ``relative`` the gap asked for is ``upper - lower <= tol * lower`` at every state
    (the sweeps then stop on relative changes).
    """
    from jostle.analysis import _kernels

    def solve(scale: float) -> tuple[np.ndarray, dict[str, int]]:
        # absolute changes below scale * tol, or (relative) changes below scale * tol * |v|
        kw = {"stop": 0.0, "rtol": scale * tol} if relative else {"stop": scale * tol}
        return _kernels.topological_solve(
            ind, F, 0.0, outside, maximize=maximize, big="none", **kw,  # type: ignore[arg-type]
            stiff=_stiff_solver(ind, F, 0.0, maximize=maximize, sc0=sc0, row0=row0,
                                all_proper=True))

    done = (acyclic_reach(ind, F, outside, tol=tol, maximize=maximize, relative=relative)
            if acyclic else None)
    if done is not None:
        return done
    done = interval_reach(ind, F, outside, tol=tol, maximize=maximize, relative=relative)
    if done is not None:
        return done
    v, info = solve(1e-6)
    if relative:  # per-state residuals: the relative gap at tiny values (below)
        for attempt in range(2):
            got = _per_state_bracket(ind, F, v, maximize=maximize, tol=tol)
            if got is not None:
                lower, upper, sc, rows = got
                if bool((upper[F] - lower[F] <= tol * lower[F]).all()):
                    return (np.clip(v, lower, upper), AdversaryPolicy(sc, rows), lower, upper,
                            _method(info) + "+per-state residual certificate")
            if attempt == 0:
                v, info = solve(1e-4)
    for attempt in range(2):
        sc, rows, dp, dm, scale = _kernels.greedy_residual(ind, F, v, 0.0, maximize=maximize)
        sl = _slack(ind, scale)
        dp, dm = dp + sl, dm + sl
        # the absolute gap the near-optimal bound may spend (relative: at the smallest value)
        tol_abs = tol * float(v[F].min()) if relative else tol
        g = _near_optimal_time(ind, F, v, maximize=maximize, d_hard=dp if maximize else dm,
                               sl=sl, tol=tol_abs)
        how = "near-optimal"
        if g is None:
            g = _full_time(ind, F, sc0, row0)
            how = "every choice"
        if g is None:
            return None
        lower, upper = v.copy(), v.copy()
        lower[F] = np.maximum(0.0, v[F] - dm * g[F])
        upper[F] = np.minimum(1.0, v[F] + dp * g[F])
        width = upper[F] - lower[F]
        ok = bool((width <= tol * lower[F]).all()) if relative else float(width.max()) <= tol
        if ok:
            return (np.clip(v, lower, upper), AdversaryPolicy(sc, rows), lower, upper,
                    _method(info) + f"+residual-certificate (time bound: {how} choices)")
        gmax = float(g[F].max())
        if attempt or not np.isfinite(gmax):
            return None
        floor = 2.0 * sl * g[F]  # the rounding slack alone: no tighter sweep gets below it
        if (floor > tol * lower[F]).any() if relative else float(floor.max()) > tol:
            return None
        # the values were not converged enough for this horizon: sweep on, more tightly
        v, info = solve(1e-3 / max(gmax, 1.0))
    return None  # pragma: no cover - the loop returns


def acyclic_reach(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, tol: float,
                  maximize: bool, relative: bool
                  ) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str] | None:
    """Certified Pmin (Pmax with ``maximize``) on an F without cycles, in one pass, or None.

    Where every strongly connected component of F's graph is one state, the bounds of
    :func:`jostle.analysis._kernels_cert.acyclic_bracket` (the Bellman operator once, in
    topological order, on the successors' bounds, widened by each value's rounding) are the
    answer: no sweep and no residual certificate (whose second solve, over the near-optimal
    choices, and two residual passes cost 5x as much: beb.3-4-3's Pmin).  The value is the
    plain floating-point one the same pass computes (within the bounds), and the adversary the
    greedy one on the bound that bounds its value (the pass records it).  Their
    success also rules out end components (a state of F staying put for sure fails the pass),
    so Pmax needs no test for them first.
    None where F has a cycle, a self-loop at a state whose choices mix, or a gap above ``tol``
    (absolute, or with ``relative`` relative to the lower bound).
    """
    from jostle.analysis import _kernels_cert

    got = _kernels_cert.acyclic_bracket(ind, F, outside, maximize=maximize)
    if got is None:
        return None
    lower, upper, v, sc, rows = got
    width = upper[F] - lower[F]
    if not (bool((width <= tol * lower[F]).all()) if relative else float(width.max()) <= tol):
        return None
    return (v, AdversaryPolicy(sc, rows), lower, upper, f"topological ({int(F.sum())} "
            "components, largest 1)+interval bounds (acyclic, one pass)")


def acyclic_steps(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, maximize: bool,
                  tol: float) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str,
                                       tuple[float, float]] | None:
    """Certified expected steps on an F without cycles in one pass, as :func:`steps` returns
    them, or None.

    The bounds of :func:`jostle.analysis._kernels_cert.acyclic_bracket` with a cost of 1 per
    step (each state's Bellman value on its successors' bounds, widened by its rounding), when
    their relative gap ``(upper - lower) / max(1, lower)`` is at most ``tol``: no sweep and no
    greedy pass for the certificate.  The value is the pass's plain floating-point one (within
    the bounds: a chain of certain steps keeps its integers); the residual reported is the
    bound ``(max (upper - v), max (v - lower))`` on F (``lower <= T lower`` and
    ``T upper <= upper`` with ``T`` monotone put ``T v`` in the bracket).  None where F has a
    cycle, or a self-loop at a state whose choices mix, or a wider gap.
    """
    from jostle.analysis import _kernels_cert

    got = _kernels_cert.acyclic_bracket(ind, F, outside, maximize=maximize, cost=1.0)
    if got is None:
        return None
    lower, upper, v, sc, rows = got
    lo, up = lower[F], upper[F]
    if not float(((up - lo) / np.maximum(1.0, lo)).max(initial=0.0)) <= tol:
        return None
    vF = v[F]
    measured = (float((up - vF).max(initial=0.0)), float((vF - lo).max(initial=0.0)))
    return (v, AdversaryPolicy(sc, rows), lower, upper, f"topological ({int(F.sum())} "
            "components, largest 1)+interval bounds (acyclic, one pass)", measured)


def interval_reach(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, tol: float,
                   maximize: bool, relative: bool
                   ) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str] | None:
    """Certified Pmin (Pmax with ``maximize``) on F by interval iteration, or None.

    The bounds of :func:`jostle.analysis._kernels_twosided.interval_reach` (both sides swept
    from 0 and 1, each update keeping its side a sub- or super-solution, rounding included),
    when every component's sweeps meet the gap: ``tol`` absolute, or with ``relative``
    relative to the lower bound.  The value is their midpoint, and the adversary the one that
    set the last tighter bound on the side that bounds its value (the lower for Pmax, the
    upper for Pmin).  None where a component's sweeps give up (the caller then solves the
    value and certifies it by residuals).
    """
    from jostle.analysis import _kernels_twosided

    got = _kernels_twosided.interval_reach(ind, F, outside, tol=tol, maximize=maximize,
                                           relative=relative)
    if got is None:
        return None
    lower, upper, sc, rows, info = got  # every state of F within the gap (the kernel checks)
    v = 0.5 * (lower + upper)  # rounded, still within [lower, upper] (fl is monotone)
    return (v, AdversaryPolicy(sc, rows), lower, upper,
            f"topological ({info['components']} components, largest {info['largest']})"
            f"+interval iteration ({info['sweeps']} sweeps)")


def _row_terms(ind: InducedModel) -> int:
    """``K + 4`` of the module docstring: the most products in one Bellman value, plus four.

    Kept on the model, from one compiled pass over each pointer array: a query asks it up to
    five times (:func:`_slack`), and its two NumPy differences each time were 6% of csma.2-2's
    best case (0.36 ms, sampled)."""
    k = ind.__dict__.get("_row_terms")
    if k is None:
        from jostle.analysis._kernels import _cached_arrays
        from jostle.analysis._kernels_graph import _max_gap

        arr = _cached_arrays(ind)
        k = max(int(_max_gap(arr[5])), 1) + max(int(_max_gap(arr[1])), 1) + 4
        object.__setattr__(ind, "_row_terms", k)
    return int(k)


def _per_state_bracket(ind: InducedModel, F: np.ndarray, v: np.ndarray, *, maximize: bool,
                       tol: float
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """``(lower, upper, sensor choices, rows)`` of Pmin/Pmax on F from per-state residuals.

    The scalar bracket ``v ± d g`` spends the largest residual ``d`` at every state, so it can
    never certify a relative gap at a state whose value is far below ``d`` (zeroconf: values of
    5e-9 next to values near 1).  Here ``c(s) = |T v - v|(s) + rounding(s)`` per state, the
    rounding taken at the scale of the state and its successors (module docstring), and ``g``
    is a checked super-solution of the largest expected *accumulated* ``c`` in F over the
    near-optimal choices: ``c + P_a g <= g``.  Then ``v - g`` and ``v + g`` are a sub- and a
    super-fixed point of the Bellman operator, by the argument of :func:`_near_optimal_time`
    with the cost ``c``: a near-optimal choice gives ``T_a (v + g) <= v + c + P_a g <= v + g``,
    and a choice worse than the best by more than ``delta`` gives
    ``T_a (v + g) <= v + c - delta + max g <= v + g`` once ``max g <= delta`` (as ``g >= c``);
    the lower side is symmetric.  So ``v* - v`` is bounded by ``g`` state by state: at a state
    that reaches the large values only with a tiny probability, ``g`` is tiny too.  None when
    no ``delta`` passes or a value is not finite.
    """
    from jostle.analysis import _kernels

    if not np.isfinite(v).all():
        return None
    K = _row_terms(ind)
    tiny = K * float(np.finfo(np.float64).tiny)  # underflow (gradual: well below this)
    sc, rows, _, _, _, res, loc = _kernels.greedy_residuals(ind, F, v, 0.0, maximize=maximize)
    c = np.where(F, np.abs(res) + K * _EPS * loc + tiny, 0.0)
    sl = float(c[F].max())
    tried: set[float] = set()
    for delta in (1e3 * sl, 0.25 * tol * float(np.abs(v[F]).max())):
        if delta in tried or not delta >= sl:
            continue
        tried.add(delta)
        got = _near_optimal_solve(ind, F, v, c, maximize=maximize, delta=delta, sl=sl,
                                  solve_kw={"stop": 0.0, "rtol": 1e-6}, residual_below=None)
        if got is None:
            return None
        g, shim = got
        if not (np.isfinite(g[F]).all() and (g[F] >= 0).all()):
            continue
        _, _, _, _, _, rg, lg = _kernels.greedy_residuals(shim, F, g, c, maximize=True)
        # c + P_a g - g <= hp c per state (rounding of the check included): g / (1 - hp) passes
        hp = float(((rg[F] + K * _EPS * (lg[F] + c[F]) + tiny) / c[F]).max())
        if not hp < 0.5:
            continue
        g_up = g * ((1.0 + 4 * _EPS) / (1.0 - hp))
        if float(g_up[F].max()) > delta:
            continue
        lower, upper = v.copy(), v.copy()
        lower[F] = np.maximum(0.0, np.nextafter(v[F] - g_up[F], -np.inf))
        upper[F] = np.minimum(1.0, np.nextafter(v[F] + g_up[F], np.inf))
        return lower, upper, sc, rows
    return None


def _full_time(ind: InducedModel, F: np.ndarray, sc0: np.ndarray, row0: np.ndarray
               ) -> np.ndarray | None:
    """A checked super-solution of the largest expected time in F over every choice, or None."""
    from jostle.analysis import _kernels

    zero = np.zeros(ind.n_states)
    h, _ = _kernels.topological_solve(
        ind, F, 1.0, zero, maximize=True, stop=1e-3,
        stiff=_stiff_solver(ind, F, 1.0, maximize=True, sc0=sc0, row0=row0, all_proper=True))
    _, _, hp, _, hs = _kernels.greedy_residual(ind, F, h, 1.0, maximize=True)
    hp += _slack(ind, hs)
    if not hp < 0.5:
        return None
    return np.asarray(h / (1.0 - hp))


def _near_optimal_time(ind: InducedModel, F: np.ndarray, v: np.ndarray, *, maximize: bool,
                       d_hard: float, sl: float, tol: float) -> np.ndarray | None:
    """A checked time bound over the near-optimal choices that certifies the hard side, or None.

    For ``delta`` (first ``1000 d``, then ``tol / 4``) the choices within ``delta`` of the best
    one-step value (:func:`_near_optimal`) give ``g``, the largest expected time in F using only
    them, checked as ``1 + P_a g <= g``; it is accepted when ``d (1 + max g) <= delta``.  Why
    that suffices, for the max operator and ``u = v + d g`` (the min case is symmetric): a
    near-optimal choice gives ``T_a u <= v + d + d (g - 1) = u``; any other is worse than the
    best by more than ``delta``, so ``T_a u <= v + d - delta + d max g <= v <= u``.
    """
    from jostle.analysis import _kernels

    tried: set[float] = set()
    for delta in (1e3 * d_hard, 0.25 * tol):
        if delta in tried or delta < d_hard:
            continue
        tried.add(delta)
        got = _near_optimal_solve(ind, F, v, 1.0, maximize=maximize, delta=delta, sl=sl,
                                  solve_kw={"stop": 1e-3}, residual_below=0.25)
        if got is None:
            return None
        g, shim = got
        if not np.isfinite(g[F]).all():
            continue
        _, _, gp, _, gs = _kernels.greedy_residual(shim, F, g, 1.0, maximize=True)
        g_up = accept_time_bound(g, gp + _slack(ind, gs), F, d_hard=d_hard, delta=delta)
        if g_up is not None:
            return g_up
    return None


def _near_optimal_solve(ind: InducedModel, F: np.ndarray, v: np.ndarray, cost: float | np.ndarray,
                        *, maximize: bool, delta: float, sl: float, solve_kw: dict[str, float],
                        residual_below: float | None
                        ) -> tuple[np.ndarray, Any] | None:
    """``(g, shim)``: the largest expected accumulated ``cost`` in F over the choices within
    ``delta`` of the best w.r.t. ``v`` (:func:`_near_optimal`), by the topological pass with
    policy iteration on stiff components; ``shim`` carries those choices' kernel arrays for the
    caller's check.  None when ``v`` is not finite; ``g`` may be infinite (the check refuses).
    """
    from types import SimpleNamespace

    from jostle.analysis import _kernels, _kernels_pi

    arr = _near_optimal(ind, F, v, maximize=maximize, delta=delta, sl=sl)
    if arr is None:
        return None
    shim = SimpleNamespace(_kernel_arrays=arr, n_states=ind.n_states)

    def stiff(states: np.ndarray, g: np.ndarray) -> np.ndarray:
        try:
            out, _ = _kernels_pi.component_policy_iteration(
                shim, states, g, cost, maximize=True, sc_choice=arr[0][:-1].copy(),
                row_choice=arr[4][:-1].copy(), greedy_start=True, max_iter=100,
                residual_below=residual_below)
        except Exception:  # singular: a near-optimal end component (the check refuses)
            return g
        return np.asarray(out)

    g, _ = _kernels.topological_solve(shim, F, cost, np.zeros(ind.n_states), maximize=True,
                                      big="none", stiff=stiff, **solve_kw)  # type: ignore[arg-type]
    return g, shim


def accept_time_bound(g: np.ndarray, gp: float, F: np.ndarray, *, d_hard: float, delta: float
                      ) -> np.ndarray | None:
    """``g / (1 - gp)`` when it certifies the hard side (``d (1 + max) <= delta``), else None.

    ``gp`` is the largest residual ``1 + P_a g - g`` over the near-optimal choices (slack
    included); below 1/2, ``g / (1 - gp)`` is a super-solution of their largest expected time.
    """
    if not gp < 0.5:
        return None
    g_up = g / (1.0 - gp)
    if d_hard * (1.0 + float(g_up[F].max())) <= delta:
        return np.asarray(g_up)
    return None


def near_optimal_masks(ind: InducedModel, v: np.ndarray, *, maximize: bool, delta: float,
                       sl: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(rows kept, sensor choices kept): the choices within ``delta`` of the best w.r.t. ``v``.

    A row is dropped when its pair's best row beats it by more than ``delta`` even at the
    smallest weight any sensor choice gives that pair; a sensor choice when the state's best
    choice beats it by more than ``delta``.  Each pair keeps its best row and each state its
    best choice (float rounding of the comparison is covered by ``sl``).  None when ``v`` is
    not finite.
    """
    m = ind.model
    if not np.isfinite(v).all() or not ind.W.nnz:
        return None
    red = np.maximum if maximize else np.minimum
    q = m.rows @ v
    best = red.reduceat(q, m.pair_ptr[:-1])
    sigma = np.abs(q - best[m.row_pair])
    WT = ind.WT
    wmin = np.ones(m.n_pairs)
    has = np.flatnonzero(np.diff(WT.indptr))
    if len(has):
        wmin[has] = np.minimum.reduceat(WT.data, WT.indptr[has])
    keep_row = sigma * wmin[m.row_pair] <= delta + sl
    z = ind.W @ best
    zbest = red.reduceat(z, ind.sc_ptr[:-1])
    keep_sc = np.abs(z - zbest[ind.sc_state]) <= delta + sl
    return keep_row, keep_sc


def _near_optimal(ind: InducedModel, F: np.ndarray, v: np.ndarray, *, maximize: bool,
                  delta: float, sl: float) -> tuple[np.ndarray, ...] | None:
    """The kernel arrays keeping, at the states of F, only the choices of
    :func:`near_optimal_masks` (the same masks bit for bit there) and none elsewhere (the
    solves on F only read those values), made in one compiled pass
    (:func:`jostle.analysis._kernels_cert.near_optimal_arrays`); None when ``v`` is not finite.
    """
    from jostle.analysis import _kernels_cert

    if not np.isfinite(v).all() or not ind.W.nnz:
        return None
    return _kernels_cert.near_optimal_arrays(ind, F, v, maximize=maximize, delta=delta, sl=sl)


def _method(info: dict[str, int]) -> str:
    txt = f"topological ({info['components']} components, largest {info['largest']}"
    if info.get("relaxed"):
        txt += f", {info['relaxed']} by over-relaxed sweeps"
    if info["stiff"]:
        txt += f", {info['stiff']} by policy iteration"
    return txt + ")"
