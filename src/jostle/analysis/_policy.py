"""Policy iteration over memoryless adversaries and its Bellman-residual certificates (design §1.6).

Package-internal engine of :mod:`jostle.analysis.expected` (split from it, issue 10), where the
method and the certificate's derivation are stated.  Here:

* :class:`AdversaryPolicy`, the memoryless adversary every solver returns;
* :func:`policy_iteration`: policy evaluation by sparse LU (:class:`Evaluator`; banded,
  triangular or PARDISO solves where they pay) with improvement on Bellman sweeps (:func:`sweep`);
* the certificate: :func:`residual` and :func:`bracket` in double precision,
  :func:`refine_extended`, :func:`residual_extended` and :func:`bracket_extended` in extended
  precision (``np.longdouble``), and :func:`gap_error`, the error naming a tolerance that passes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle.analysis._linalg import (
    StackedRows,
    banded_lu,
    chain_matrix,
    factorize,
    segment_argbest,
    triangular_lu,
)
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel

__all__ = [
    "AdversaryPolicy",
    "Evaluator",
    "bracket",
    "bracket_extended",
    "default_policy",
    "gap_error",
    "policy_iteration",
    "refine_extended",
    "residual",
    "residual_extended",
    "sweep",
]

_EPS = np.finfo(np.float64).eps
#: improvement sweeps when an evaluation is a banded LU (cheap)
_CHEAP_SWEEPS = 8


@dataclass(frozen=True, eq=False)
class AdversaryPolicy:
    """A memoryless adversary: a sensor choice per state and a row per pair (global indices)."""

    sc_choice: np.ndarray
    row_choice: np.ndarray

    def chain(self, ind: InducedModel) -> Any:
        """The Markov chain matrix of ``ind`` under this adversary."""
        return chain_matrix(ind, self.sc_choice, self.row_choice)


class LazyPolicy(AdversaryPolicy):
    """An :class:`AdversaryPolicy` made on first access to ``sc_choice`` or ``row_choice`` by
    ``make() -> (sc_choice, row_choice)``: a part few callers ask for (the worst adversary's
    choices where Pmin = 0: a pass over most of a model, 5-9% of a Pmin query, measured) is
    not paid by the others.  Pickles, copies and compares as the policy it makes."""

    def __init__(self, make: Callable[[], tuple[np.ndarray, np.ndarray]]) -> None:
        object.__setattr__(self, "_make", make)

    def __getattr__(self, name: str) -> Any:  # only for attributes not set yet
        if name in ("sc_choice", "row_choice"):
            make = self.__dict__.pop("_make")
            sc, rows = make()
            object.__setattr__(self, "sc_choice", sc)
            object.__setattr__(self, "row_choice", rows)
            return self.__dict__[name]
        raise AttributeError(name)

    def __reduce__(self) -> tuple[Any, tuple[np.ndarray, np.ndarray]]:
        return AdversaryPolicy, (self.sc_choice, self.row_choice)


def _mixture_chain(ind: InducedModel, allowed_rows: np.ndarray | None,
                   allowed_sc: np.ndarray | None) -> Any:
    """Chain under the adversary that mixes uniformly over its (allowed) choices at each level."""
    import scipy.sparse as sp

    m = ind.model
    ar = np.ones(m.n_rows, dtype=bool) if allowed_rows is None else allowed_rows
    cnt = np.add.reduceat(ar.astype(np.float64), m.pair_ptr[:-1])
    wr = np.where(ar, 1.0 / np.maximum(cnt, 1.0)[m.row_pair], 0.0)
    mix_rows = sp.csr_array((wr, (m.row_pair, np.arange(m.n_rows))), shape=(m.n_pairs, m.n_rows))
    asc = np.ones(len(ind.sc_state), dtype=bool) if allowed_sc is None else allowed_sc
    cs = np.add.reduceat(asc.astype(np.float64), ind.sc_ptr[:-1])
    ws = np.where(asc, 1.0 / np.maximum(cs, 1.0)[ind.sc_state], 0.0)
    mix_sc = sp.csr_array((ws, (ind.sc_state, np.arange(len(ws)))),
                          shape=(ind.n_states, len(ws)))
    return sp.csr_array(mix_sc @ ind.W @ (mix_rows @ m.rows))


class Evaluator:
    """Policy evaluation: solve ``(I - P_pi) v = b`` on F for successive policies.

    Each system is factorised by sparse LU (SuperLU, minimum degree on A+A^T, chosen by
    measurement over COLAMD on the grid family) with one step of iterative refinement.  A policy
    that differs from the last factorised one in at most ``stale_rows`` rows is solved instead by
    GMRES preconditioned with the old factors: the preconditioned operator is the identity plus a
    low-rank term, so GMRES needs about as many iterations as rows changed.  (Measured: an
    incomplete-LU preconditioner reused across policies made evaluations inexact enough to slow
    policy iteration down overall, so it is not used.)  Exactness is never assumed: every answer
    is certified afterwards by its Bellman residual.
    """

    stale_rows = 8

    def __init__(self, F: np.ndarray, b: np.ndarray, outside: np.ndarray, *,
                 linear_solver: str = "auto", pattern: Any = None) -> None:
        self.F, self.b, self.outside = F, b, outside
        self.linear_solver = linear_solver
        self.lu: Any = None
        self.lu_rows: np.ndarray | None = None
        self.lu_sc: np.ndarray | None = None
        self.n_factor = 0
        self.pardiso: Any = None
        self.backend = "superlu"
        self.structured = False
        if pattern is not None and linear_solver == "auto":
            import scipy.sparse as sp
            from scipy.sparse.csgraph import connected_components

            from jostle.analysis._linalg import bandwidth

            idx = np.flatnonzero(F)
            pat = sp.csr_array(pattern)[idx][:, idx]
            kl, ku = bandwidth(pat)
            self.structured = kl + ku <= 8  # a banded LU beats PARDISO's analysis (measured)
            if not self.structured:
                # acyclic under every adversary: triangular solves, never PARDISO (whose
                # fill-reducing ordering fills a random DAG's factors: measured)
                k, _ = connected_components(pat, directed=True, connection="strong")
                self.structured = k == len(idx)
        if pattern is not None and linear_solver in ("auto", "pardiso") and not self.structured:
            from jostle.analysis import _pardiso

            if _pardiso.available():
                import scipy.sparse as sp

                idx = np.flatnonzero(F)
                try:
                    self.pardiso = _pardiso.PatternSolver(
                        sp.eye_array(len(idx), format="csr") + abs(sp.csr_array(pattern)[idx][:, idx]))
                    self.backend = "pardiso"
                except Exception:
                    if linear_solver == "pardiso":
                        raise
                    self.pardiso = None
            elif linear_solver == "pardiso":
                from jostle.errors import MissingDependencyError

                raise MissingDependencyError(
                    "linear_solver='pardiso' needs pypardiso: pip install 'jostle[fast]'")

    def close(self) -> None:
        """Release solver memory."""
        if self.pardiso is not None:
            self.pardiso.close()

    def __call__(self, ind: InducedModel, sc: np.ndarray, rows: np.ndarray,
                 x0: np.ndarray | None) -> np.ndarray:
        changed = None
        if self.lu_rows is not None and self.lu_sc is not None:
            changed = int((self.lu_rows != rows).sum() + (self.lu_sc != sc).sum())
        out = self.solve(chain_matrix(ind, sc, rows), x0, changed=changed)
        if self.lu_rows is None or changed is None or changed > self.stale_rows:
            self.lu_rows, self.lu_sc = rows.copy(), sc.copy()
        return out

    def solve(self, P: Any, x0: np.ndarray | None, *, changed: int | None = None,
              keep: bool = True) -> np.ndarray:
        """Solve for the chain matrix ``P`` (all states; F selects the unknowns)."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        F = self.F
        idx = np.flatnonzero(F)
        x = self.outside.astype(np.float64).copy()
        if len(idx) == 0:
            return x
        rhs = self.b[idx].astype(np.float64)
        rest = ~F
        if rest.any():
            fixed = np.where(rest, np.nan_to_num(self.outside, posinf=0.0), 0.0)
            rhs = rhs + P[idx] @ fixed
        A = sp.csc_array(sp.eye_array(len(idx), format="csc") - sp.csr_array(P[idx][:, idx]))
        if self.pardiso is not None:
            y = self.pardiso.solve(A, rhs)
            if y is not None and float(np.abs(rhs - A @ y).max()) <= 1e-12 * (
                    1.0 + float(np.abs(y).max())):
                x[idx] = y
                return x
        if (keep and self.lu is not None and x0 is not None and changed is not None
                and changed <= self.stale_rows):
            M = spla.LinearOperator(A.shape, matvec=self.lu.solve, dtype=np.float64)
            y, _ = spla.gmres(A, rhs, x0=np.nan_to_num(x0[idx], posinf=0.0), M=M, rtol=1e-15,
                              atol=0.0, restart=changed + 2, maxiter=3)
            if float(np.abs(rhs - A @ y).max()) <= 1e-13 * (1.0 + float(np.abs(y).max())):
                x[idx] = y
                return x
        lu: Any = None
        if self.linear_solver != "superlu":
            lu = banded_lu(A)
            if lu is not None:
                self.backend = "banded"
            else:
                lu = triangular_lu(A)
                if lu is not None:
                    self.backend = "triangular"
        if lu is None:
            lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
        self.n_factor += 1
        if keep:
            self.lu = lu
        y = lu.solve(rhs)
        x[idx] = y + lu.solve(rhs - A @ y)
        return x


def sweep(ind: InducedModel, v: np.ndarray, *, maximize: bool,
           allowed_rows: np.ndarray | None = None, allowed_sc: np.ndarray | None = None
           ) -> np.ndarray:
    """Bellman step without cost and without argmax bookkeeping (for the improvement sweeps)."""
    m = ind.model
    red = np.maximum if maximize else np.minimum
    bad = -np.inf if maximize else np.inf
    q = m.rows @ v
    if allowed_rows is not None:
        q = np.where(allowed_rows, q, bad)
    pad = ind.pair_padding
    if pad is not None:  # few rows per pair: column gathers and elementwise max beat reduceat
        qq = np.append(q, bad)
        pv = qq[pad[0]]
        for col in pad[1:]:
            red(pv, qq[col], out=pv)
    else:
        pv = red.reduceat(q, m.pair_ptr[:-1])
    W = ind.W
    if ind.deterministic_w:  # each sensor choice executes one pair with weight 1: a gather
        z = pv[W.indices]
    else:
        z = W @ pv
    if allowed_sc is not None:
        z = np.where(allowed_sc, z, bad)
    if len(z) == ind.n_states:  # one sensor choice per state: nothing left to choose
        return z
    return red.reduceat(z, ind.sc_ptr[:-1])


def _gains(ind: InducedModel, v: np.ndarray, F: np.ndarray, sc: np.ndarray, rows: np.ndarray, *,
           maximize: bool, allowed_rows: np.ndarray | None, allowed_sc: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Greedy improvement of (sc, rows) w.r.t. ``v``: (switch rows?, best rows, switch sc?, best sc).

    A choice switches only on a strict gain above a rounding threshold, so that ties never cycle.
    """
    m = ind.model
    bad = -np.inf if maximize else np.inf
    sign = 1.0 if maximize else -1.0
    q = m.rows @ v
    if allowed_rows is not None:
        q = np.where(allowed_rows, q, bad)
    best_q, best_row = segment_argbest(q, m.pair_ptr, maximize=maximize)
    cur_q = q[rows]
    fin = np.nan_to_num(cur_q, posinf=0.0, neginf=0.0)
    with np.errstate(invalid="ignore"):
        sw_row = F[m.pair_state] & (sign * (best_q - cur_q) > 1e-13 + 4 * _EPS * np.abs(fin))
    new_rows = np.where(sw_row, best_row, rows)
    z = ind.W @ q[new_rows]
    if allowed_sc is not None:
        z = np.where(allowed_sc, z, bad)
    best_z, best_sc = segment_argbest(z, ind.sc_ptr, maximize=maximize)
    cur_z = z[sc]
    fin = np.nan_to_num(cur_z, posinf=0.0, neginf=0.0)
    with np.errstate(invalid="ignore"):
        sw_sc = F & (sign * (best_z - cur_z) > 1e-13 + 4 * _EPS * np.abs(fin))
    return sw_row, best_row, sw_sc, best_sc


def policy_iteration(
    ind: InducedModel,
    F: np.ndarray,
    cost: float,
    outside: np.ndarray,
    *,
    maximize: bool,
    sc0: np.ndarray,
    row0: np.ndarray,
    max_iter: int,
    allowed_rows: np.ndarray | None = None,
    allowed_sc: np.ndarray | None = None,
    sweeps: int = 60,
    certify: Any = None,
    linear_solver: str = "auto",
    pardiso_min: int = 20_000,
) -> tuple[np.ndarray, AdversaryPolicy, int]:
    """Policy iteration on the transient set F with fixed values ``outside`` elsewhere.

    Warm start (ours, chosen by measurement on the grid family, where it cuts policy-iteration
    steps from O(N) to a handful): evaluate the adversary that mixes uniformly over its allowed
    choices (proper whenever the allowed choices keep the process inside F ∪ targets, as they do
    here).  Each improvement is greedy w.r.t. ``sweeps`` Bellman sweeps from the evaluated value
    (modified policy iteration), which is monotone: with w = T^k v_pi, the greedy policy's value is
    at least w, itself at least v_pi, strictly so while v_pi is not optimal, so nothing cycles.

    Stopping rule: the evaluated value admits no strict gain, or the improvement step (greedy on
    the swept value) leaves the evaluated policy unchanged, or ``certify(v, policy)`` (the
    residual certificate of the caller) returns a relative gap already within the tolerance.
    """
    m = ind.model
    mix = None
    if F.any() and (m.n_rows > m.n_pairs or len(ind.sc_state) > ind.n_states):
        mix = _mixture_chain(ind, allowed_rows, allowed_sc)
    evaluate = Evaluator(F, np.where(F, cost, 0.0), outside, linear_solver=linear_solver,
                          pattern=mix if F.sum() >= pardiso_min else None)
    try:
        return _pi_loop(ind, F, cost, outside, evaluate, mix, maximize=maximize, sc0=sc0,
                        row0=row0, max_iter=max_iter, allowed_rows=allowed_rows,
                        allowed_sc=allowed_sc, sweeps=sweeps, certify=certify)
    finally:
        evaluate.close()


def _sweeps(ind: InducedModel, w: np.ndarray, F: np.ndarray, cost: float, outside: np.ndarray,
            k: int, stacked: list[Any], kw: dict[str, Any]) -> np.ndarray:
    """``k`` Bellman sweeps of the improvement step (``outside`` off F).  With every choice
    allowed and each state executing one pair, on the F states' rows stacked once per policy
    iteration (:class:`jostle.analysis._linalg.StackedRows`: one sparse product and one
    extremum per sweep; G(300) 0.76 against 0.97 ms, bit for bit), else :func:`sweep` on the
    whole model."""
    if k and not stacked:
        rows: StackedRows | None = None
        idx = np.flatnonzero(F)
        if kw["allowed_rows"] is None and kw["allowed_sc"] is None:
            m = ind.model
            rows = StackedRows(ind, m.row_ptr, m.succ, m.prob, idx)
            if rows.S is None or not rows.by_state:
                rows = None
        stacked += [rows, idx]
    for _ in range(k):
        if stacked[0] is None:
            w = np.where(F, cost + sweep(ind, w, **kw), outside)
        else:
            y = stacked[0].extremum(w, maximize=kw["maximize"])
            w = outside.copy()
            w[stacked[1]] = cost + y
    return w


def _pi_loop(ind: InducedModel, F: np.ndarray, cost: float, outside: np.ndarray,
             evaluate: Evaluator, mix: Any, *, maximize: bool, sc0: np.ndarray,
             row0: np.ndarray, max_iter: int, allowed_rows: np.ndarray | None,
             allowed_sc: np.ndarray | None, sweeps: int, certify: Any
             ) -> tuple[np.ndarray, AdversaryPolicy, int]:
    sc, rows = sc0.copy(), row0.copy()
    kw = {"maximize": maximize, "allowed_rows": allowed_rows, "allowed_sc": allowed_sc}
    stacked: list[Any] = []  # the F states' rows stacked on first use (see _sweeps)
    v: np.ndarray | None = None
    if mix is not None:
        v = evaluate.solve(mix, None, keep=False)
    pol: AdversaryPolicy | None = None
    for it in range(1, max_iter + 1):
        if v is not None:
            w = v
            # a banded evaluation costs a few sweeps (measured on corridors): sweep less.  (On
            # small grids fewer sweeps cost more policy iterations than they save: measured.)
            k = min(sweeps, _CHEAP_SWEEPS) if evaluate.backend == "banded" else sweeps
            w = _sweeps(ind, w, F, cost, outside, k, stacked, kw)
            sw_row, best_row, sw_sc, best_sc = _gains(ind, w, F, sc, rows, **kw)  # type: ignore[arg-type]
            if pol is not None and not sw_row.any() and not sw_sc.any():
                # Improvement on the swept value leaves the evaluated policy unchanged: its gains
                # on the solved value were rounding (the LU value and the swept one disagree at
                # ~1e-13), and re-evaluating the same policy would find them again forever
                # (issue 11, zeroconf).  Stop; the caller's certificate judges the value.
                return v, pol, it - 1
            rows = np.where(sw_row, best_row, rows)
            sc = np.where(sw_sc, best_sc, sc)
        v = evaluate(ind, sc, rows, v)
        pol = AdversaryPolicy(sc, rows)
        sw_row, _, sw_sc, _ = _gains(ind, v, F, sc, rows, **kw)  # type: ignore[arg-type]
        if not sw_row.any() and not sw_sc.any():
            return v, pol, it
        if certify is not None and certify(v, pol):
            return v, pol, it
    raise ConvergenceError(
        f"policy iteration did not converge within max_iter={max_iter} iterations",
        n_iter=max_iter, gap=float("inf"), tol=0.0)


def residual(ind: InducedModel, v: np.ndarray, F: np.ndarray, cost: float, *,
              maximize: bool, policy: AdversaryPolicy | None = None
              ) -> tuple[float, float, float, float]:
    """Residual bounds on F, each with a rounding slack added.

    Returns ``(d⁺, d⁻, p⁺, p⁻)``: the largest positive parts of ``T v - v`` and ``v - T v`` for
    the Bellman operator ``T`` (max or min over the adversary's choices), and of ``T_pi v - v`` and
    ``v - T_pi v`` for the fixed ``policy`` (zero when no policy is given).
    """
    if not F.any():
        return 0.0, 0.0, 0.0, 0.0
    scale = float(np.abs(v[F]).max()) + 1.0
    slack = 16.0 * _EPS * scale  # rounding of the sparse products (rows have few entries)
    sv = sweep(ind, v, maximize=maximize)
    d = (cost + sv)[F] - v[F]  # finite on F: every choice there stays among finite values
    dp, dm = float(max(d.max(), 0.0)) + slack, float(max((-d).max(), 0.0)) + slack
    pp = pm = 0.0
    if policy is not None:
        P = policy.chain(ind)
        fixed = np.where(F, v, np.nan_to_num(v, posinf=0.0))
        e = (cost + P @ fixed)[F] - v[F]
        pp, pm = float(max(e.max(), 0.0)) + slack, float(max((-e).max(), 0.0)) + slack
    return dp, dm, pp, pm


def bracket(v: np.ndarray, F: np.ndarray, res: tuple[float, float, float, float], *,
             maximize: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """Certified (lower, upper, relative gap) from the residuals of ``v`` (:mod:`jostle.analysis.expected`).

    Worst case (max): every proper adversary has v_sigma <= v/(1 - d⁺); the evaluated policy has
    v_pi >= v/(1 + p⁻).  Best case (min): every proper adversary has v_sigma >= v/(1 + d⁻); the
    evaluated (proper) policy has v_pi <= v/(1 - p⁺).
    """
    dp, dm, pp, pm = res
    hi_d = dp if maximize else pp
    lo_d = pm if maximize else dm
    lower, upper = v.copy(), v.copy()
    if not F.any():
        return lower, upper, 0.0
    if hi_d >= 1.0:
        return lower, np.where(F, np.inf, upper), float("inf")
    vF = v[F]  # one gather (four before: 3% of a small model's best case, sampled)
    lo, up = vF / (1.0 + lo_d), vF / (1.0 - hi_d)
    lower[F] = lo
    upper[F] = up
    gap = float(((up - lo) / np.maximum(1.0, lo)).max())
    return lower, upper, gap


def refine_extended(ind: InducedModel, v: np.ndarray, F: np.ndarray, pol: AdversaryPolicy,
                     cost: float, outside: np.ndarray, *, rounds: int = 3) -> tuple[Any, Any, Any, Any]:
    """The policy's value refined with residuals in extended precision (``np.longdouble``).

    Iterative refinement: corrections from a double-precision LU of ``I - P_F``, residuals
    ``cost + P x - x`` evaluated in extended precision on the model's own float64 probabilities.
    Returns ``(x, R, W, P)``: the refined value (all states; ``outside`` off F, infinities as 0)
    and the extended-precision row, weight and chain matrices.
    """
    import scipy.sparse as sp

    ld = np.longdouble
    m = ind.model
    R = sp.csr_array((m.prob.astype(ld), m.succ, m.row_ptr), shape=(m.n_rows, m.n_states))
    W = sp.csr_array((ind.W.data.astype(ld), ind.W.indices, ind.W.indptr), shape=ind.W.shape)
    if ind.deterministic_w:  # each state executes one pair with weight 1: a row gather
        P = sp.csr_array(R[pol.row_choice[ind.W.indices[pol.sc_choice]]])
    else:
        P = sp.csr_array(W[pol.sc_choice] @ R[pol.row_choice])
    idx = np.flatnonzero(F)
    A = sp.csc_array(sp.eye_array(len(idx), format="csc")
                     - sp.csr_array(P[idx][:, idx]).astype(np.float64))
    lu = factorize(A)
    x = np.where(F, v, np.nan_to_num(outside, posinf=0.0)).astype(ld)
    for _ in range(rounds):
        r = (cost + P @ x)[idx] - x[idx]
        x[idx] += lu.solve(r.astype(np.float64)).astype(ld)
    return x, R, W, P


def residual_extended(ind: InducedModel, x: Any, R: Any, W: Any, P: Any, F: np.ndarray,
                       cost: float, *, maximize: bool) -> tuple[Any, Any, Any, Any]:
    """Extended-precision ``(d⁺, d⁻, p⁺, p⁻)`` on F, as :func:`residual` (rounding slack added)."""
    ld = np.longdouble
    m = ind.model
    idx = np.flatnonzero(F)
    q = R @ x
    pv = (np.maximum if maximize else np.minimum).reduceat(q, m.pair_ptr[:-1])
    sv = (np.maximum if maximize else np.minimum).reduceat(W @ pv, ind.sc_ptr[:-1])
    scale = ld(np.abs(x[idx]).max()) + 1
    slack = 16 * np.finfo(ld).eps * scale
    d = (cost + sv)[idx] - x[idx]
    e = (cost + P @ x)[idx] - x[idx]
    dp, dm = max(d.max(), ld(0)) + slack, max((-d).max(), ld(0)) + slack
    pp, pm = max(e.max(), ld(0)) + slack, max((-e).max(), ld(0)) + slack
    return dp, dm, pp, pm


def bracket_extended(ind: InducedModel, v: np.ndarray, F: np.ndarray, pol: AdversaryPolicy,
                      cost: float, *, maximize: bool, rounds: int = 3
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The certificate recomputed in extended precision (``np.longdouble``).

    In double precision the residual's rounding alone is about eps * max|v|, and the certificate
    turns it into a relative gap of that size: long-horizon models (expected steps above ~1e5)
    cannot be certified at 1e-9.  Here the policy's value is refined by iterative refinement with
    residuals in extended precision (corrections from a double-precision LU), and the Bellman
    residuals are evaluated in extended precision on the model's own float64 probabilities.
    Returns (value, lower, upper, gap); lower/upper are rounded outward to float64.
    """
    ld = np.longdouble
    x, R, W, P = refine_extended(ind, v, F, pol, cost, np.zeros(ind.n_states), rounds=rounds)
    dp, dm, pp, pm = residual_extended(ind, x, R, W, P, F, cost, maximize=maximize)
    idx = np.flatnonzero(F)
    hi_d = dp if maximize else pp
    lo_d = pm if maximize else dm
    val = x.astype(np.float64)
    lower, upper = val.copy(), val.copy()
    if hi_d >= 1:
        return val, lower, np.where(F, np.inf, upper), float("inf")
    lo = x[idx] / (1 + lo_d)
    hi = x[idx] / (1 - hi_d)
    lower[idx] = np.nextafter(lo.astype(np.float64), -np.inf)
    upper[idx] = np.nextafter(hi.astype(np.float64), np.inf)
    gap = float(((hi - lo) / np.maximum(ld(1), lo)).max())
    return val, lower, upper, gap


def _passing_tol(gap: float) -> float:
    """A round tolerance (two significant digits) at least ``gap``."""
    out = float(f"{gap:.2g}")
    while out < gap:
        out = float(f"{out * 1.05:.2g}")
    return out


def gap_error(what: str, gap: float, tol: float, it: int, note: str) -> ConvergenceError:
    """The one-line ConvergenceError naming the tolerance reached and the one that would pass."""
    if np.isfinite(gap):
        hint = (f"; the tightest certified gap is {gap:.3g}: tol={_passing_tol(gap):.2g} "
                f"(CLI: --tol {_passing_tol(gap):.2g}) would pass")
    else:
        hint = "; no finite certificate"
    return ConvergenceError(f"{what} {gap:.3g} exceeds tol={tol:g} after {it} policy-iteration "
                            f"steps ({note}){hint}", n_iter=it, gap=gap, tol=tol)


def default_policy(ind: InducedModel) -> tuple[np.ndarray, np.ndarray]:
    return ind.sc_ptr[:-1].copy(), ind.model.pair_ptr[:-1].copy()

