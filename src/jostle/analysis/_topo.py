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
    import sys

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
    """:func:`use_kernels` for a model with ``n_entries`` transitions."""
    import importlib.util
    import os
    import sys

    if os.environ.get("JOSTLE_NO_JIT"):
        return False
    if "jostle.analysis._kernels" in sys.modules:
        return bool(sys.modules["jostle.analysis._kernels"].available())
    if n_entries < _MIN_ENTRIES:
        return False
    return importlib.util.find_spec("numba") is not None


def _slack(ind: InducedModel, scale: float) -> float:
    m = ind.model
    k = int(np.diff(m.row_ptr).max(initial=1)) + int(np.diff(ind.W.indptr).max(initial=1))
    return (k + 4) * _EPS * (scale + 1.0)


def _stiff_solver(ind: InducedModel, F: np.ndarray, cost: float, *, maximize: bool,
                  sc0: np.ndarray, row0: np.ndarray, all_proper: bool,
                  allowed_rows: np.ndarray | None = None, allowed_sc: np.ndarray | None = None,
                  linear_solver: str = "auto", tol: float | None = None) -> Any:
    """Policy iteration on a component the sweeps gave up on, from the proper policy (sc0, row0).

    A component holding at least half of F, or any component when not every adversary is proper
    on F (``all_proper`` False: the best case, where a looping adversary has infinite cost), goes
    to the policy-iteration engine of :mod:`jostle.analysis._policy` (allowed choices, warm start
    by the mixing adversary, banded/triangular/PARDISO solves: the shapes it was tuned on, e.g. a
    10^5-state corridor); otherwise to
    :func:`jostle.analysis._kernels_pi.component_policy_iteration` on the component's own system,
    starting greedy w.r.t. the swept values.
    """
    from jostle.analysis import _kernels_pi
    from jostle.analysis._policy import policy_iteration

    sc = np.asarray(sc0, dtype=np.int64).copy()
    rows = np.asarray(row0, dtype=np.int64).copy()
    n_f = int(F.sum())

    def solve(states: np.ndarray, v: np.ndarray) -> np.ndarray:
        # where some adversary is improper (the best case: it may loop forever) the engine's own
        # policy iteration, with its allowed choices and proper warm start, handles the component
        if not all_proper or 2 * len(states) >= n_f:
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
            out, _, _ = policy_iteration(ind, mask, cost, v, maximize=maximize, sc0=sc0,
                                         row0=row0, max_iter=1000, allowed_rows=allowed_rows,
                                         allowed_sc=allowed_sc, linear_solver=linear_solver,
                                         certify=certify)
            return np.asarray(out, dtype=np.float64).copy()
        out, _ = _kernels_pi.component_policy_iteration(ind, states, v, cost, maximize=maximize,
                                                     sc_choice=sc, row_choice=rows,
                                                     greedy_start=True, max_iter=100)
        return out
    return solve


def steps(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, maximize: bool, tol: float,
          sc0: np.ndarray, row0: np.ndarray, allowed_rows: np.ndarray | None,
          allowed_sc: np.ndarray | None, linear_solver: str
          ) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str] | None:
    """Certified expected steps on F, or None when the certificate misses ``tol``."""
    from jostle.analysis import _kernels

    stiff = _stiff_solver(ind, F, 1.0, maximize=maximize, sc0=sc0, row0=row0,
                          all_proper=maximize, allowed_rows=allowed_rows, allowed_sc=allowed_sc,
                          linear_solver=linear_solver, tol=tol)
    v, info = _kernels.topological_solve(ind, F, 1.0, outside, maximize=maximize,
                                         stop=1e-3 * tol, stiff=stiff)
    sc, rows, dp, dm, scale = _kernels.greedy_residual(ind, F, v, 1.0, maximize=maximize)
    sl = _slack(ind, scale)
    res = (dp + sl, dm + sl, dp + sl, dm + sl)  # the greedy adversary attains T v
    lower, upper, gap = bracket(v, F, res, maximize=maximize)
    pol = AdversaryPolicy(sc, rows)
    method = _method(info) + "+residual-certificate"
    if not gap <= tol and gap < 1.0:  # long horizons: the certificate in extended precision
        v2, lo2, up2, gap2 = bracket_extended(ind, v, F, pol, 1.0, maximize=maximize)
        if gap2 < gap:
            v, lower, upper, gap = v2, lo2, up2, gap2
            method += " (extended precision)"
    if not gap <= tol:
        return None
    return np.clip(v, lower, upper), pol, lower, upper, method


def reach(ind: InducedModel, F: np.ndarray, outside: np.ndarray, *, tol: float,
          sc0: np.ndarray, row0: np.ndarray
          ) -> tuple[np.ndarray, AdversaryPolicy, np.ndarray, np.ndarray, str] | None:
    """Certified Pmin on F (every adversary leaves F almost surely), or None."""
    from jostle.analysis import _kernels

    zero = np.zeros(ind.n_states)
    h, _ = _kernels.topological_solve(
        ind, F, 1.0, zero, maximize=True, stop=1e-3,
        stiff=_stiff_solver(ind, F, 1.0, maximize=True, sc0=sc0, row0=row0, all_proper=True))
    _, _, hp, _, hs = _kernels.greedy_residual(ind, F, h, 1.0, maximize=True)
    hp += _slack(ind, hs)
    if not hp < 0.5:
        return None
    h_up = h / (1.0 - hp)
    hmax = float(h_up[F].max())
    v, info = _kernels.topological_solve(
        ind, F, 0.0, outside, maximize=False, stop=1e-3 * tol / max(hmax, 1.0),
        stiff=_stiff_solver(ind, F, 0.0, maximize=False, sc0=sc0, row0=row0, all_proper=True))
    sc, rows, dp, dm, scale = _kernels.greedy_residual(ind, F, v, 0.0, maximize=False)
    sl = _slack(ind, scale)
    lower, upper = v.copy(), v.copy()
    lower[F] = np.maximum(0.0, v[F] - (dm + sl) * h_up[F])
    upper[F] = np.minimum(1.0, v[F] + (dp + sl) * h_up[F])
    gap = float((upper[F] - lower[F]).max())
    if not gap <= tol:
        return None
    return (np.clip(v, lower, upper), AdversaryPolicy(sc, rows), lower, upper,
            _method(info) + "+residual-certificate")


def _method(info: dict[str, int]) -> str:
    txt = f"topological ({info['components']} components, largest {info['largest']}"
    if info["stiff"]:
        txt += f", {info['stiff']} by policy iteration"
    return txt + ")"
