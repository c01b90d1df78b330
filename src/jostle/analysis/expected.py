"""Worst- and best-case expected steps and reach probabilities, certified (design §1.6, §2.5).

The adversary of an induced model picks a sensor choice per state and a row per executed pair.
Expected robot steps to the goal, with the adversary maximising (``"worst"``) or minimising
(``"best"``), are a stochastic shortest path problem, finite exactly on the states reaching the goal
with probability 1 under the same quantifier (found by :func:`jostle.analysis.qualitative`) and
``inf`` elsewhere: an answer, not an error.

Method: policy iteration over memoryless adversaries, each evaluation a sparse LU solve of
``(I - P) v = 1`` on the finite states, improving only on strict gains.  The answer is then
*certified* by a Bellman-residual bound (our derivation, valid because each robot step costs 1 and
the expected number of visits under a proper policy equals its expected steps):

* if ``T v <= v + d⁺`` on the finite states, every proper policy has ``v_pi <= v / (1 - d⁺)``;
* if ``T v >= v - d⁻``, every proper policy has ``v_pi >= v / (1 + d⁻)``;

where ``T`` is the Bellman operator with the adversary's max (worst) or min (best), ``d±`` the
largest positive parts of the residual plus a floating-point slack.  With ``max`` this brackets the
worst-case value; with ``min`` the lower bound covers every proper adversary and the upper bound is
the final (checked proper) policy's value.  Stopping rule: ``upper - lower <= tol * max(1, lower)``
on every finite state, else :class:`~jostle.errors.ConvergenceError`.

Reach probabilities against the worst adversary (Pmin) are 1 and 0 on the qualitative sets and
solved by policy iteration on the rest, where every adversary is absorbing; the certificate uses the
largest expected time spent there (itself an SSP value): ``|v_sigma - v| <= d * h_max``.

``exact=True`` re-evaluates the optimal policy in exact rational arithmetic from the task's exact
probabilities and verifies exactly that no adversary switch improves (switching and re-solving
until none does): exact policy iteration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from jostle._validate import check_choice
from jostle.analysis._linalg import (
    banded_lu,
    chain_matrix,
    factorize,
    segment_argbest,
    solve_exact_sparse,
    triangular_lu,
)
from jostle.analysis.qualitative import Qualitative, attractor, qualitative
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel

__all__ = ["AdversaryPolicy", "ExpectedSteps", "ReachProbability", "expected_steps",
           "reach_probability"]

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


@dataclass(frozen=True, eq=False)
class _PerState:
    """A certified per-state value with the worst case over the start knowledge state.

    Attributes
    ----------
    values, lower, upper : ndarray, shape (n_states,)
        The value and its certified bracket per state.
    adversary : str
    policy : AdversaryPolicy
        An extremal adversary (on the states where the value is finite).
    method : str
        How the value was computed and certified.
    exact : tuple of Fraction or None
        Exact values (None where infinite) when computed with ``exact=True``.
    """

    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    adversary: str
    policy: AdversaryPolicy
    method: str
    n_iter: int
    converged: bool
    tol: float
    start_mask: np.ndarray
    state_names: tuple[str, ...]
    exact: tuple[Fraction | None, ...] | None = field(default=None, repr=False)

    #: True when the adversary picking the start maximises this quantity (steps), False when it
    #: minimises it (probabilities).
    _start_max = True

    @property
    def start(self) -> float:
        """Worst value over the start knowledge state (the adversary picks the start)."""
        vals = self.values[self.start_mask]
        return float(vals.max() if self._start_max else vals.min())

    @property
    def start_state(self) -> str:
        """The start state attaining :attr:`start`."""
        idx = np.flatnonzero(self.start_mask)
        pick = np.argmax if self._start_max else np.argmin
        return self.state_names[int(idx[pick(self.values[idx])])]

    @property
    def start_exact(self) -> Fraction | None:
        """Exact :attr:`start` when available (None if infinite or not exact)."""
        if self.exact is None:
            return None
        vals = [self.exact[i] for i in np.flatnonzero(self.start_mask)]
        if any(v is None for v in vals):
            return None
        finite = [v for v in vals if v is not None]
        return max(finite) if self._start_max else min(finite)

    def value_of(self, state: str) -> float:
        """Value at the state named ``state``."""
        return float(self.values[self.state_names.index(state)])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "adversary": self.adversary, "method": self.method, "n_iter": self.n_iter,
            "converged": self.converged, "tol": self.tol, "start": self.start,
            "values": dict(zip(self.state_names, self.values.tolist())),
            "lower": dict(zip(self.state_names, self.lower.tolist())),
            "upper": dict(zip(self.state_names, self.upper.tolist())),
        }


@dataclass(frozen=True, eq=False)
class ExpectedSteps(_PerState):
    """Expected robot steps to the goal against the worst or best adversary.

    ``inf`` where the goal is not reached with probability 1 under this quantifier.
    """


@dataclass(frozen=True, eq=False)
class ReachProbability(_PerState):
    """Probability of ever reaching the goal against the worst adversary (Pmin)."""

    _start_max = False


# ------------------------------------------------------------------------------------------------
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


class _Evaluator:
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


def _sweep(ind: InducedModel, v: np.ndarray, *, maximize: bool,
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


def _policy_iteration(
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
    evaluate = _Evaluator(F, np.where(F, cost, 0.0), outside, linear_solver=linear_solver,
                          pattern=mix if F.sum() >= pardiso_min else None)
    try:
        return _pi_loop(ind, F, cost, outside, evaluate, mix, maximize=maximize, sc0=sc0,
                        row0=row0, max_iter=max_iter, allowed_rows=allowed_rows,
                        allowed_sc=allowed_sc, sweeps=sweeps, certify=certify)
    finally:
        evaluate.close()


def _pi_loop(ind: InducedModel, F: np.ndarray, cost: float, outside: np.ndarray,
             evaluate: _Evaluator, mix: Any, *, maximize: bool, sc0: np.ndarray,
             row0: np.ndarray, max_iter: int, allowed_rows: np.ndarray | None,
             allowed_sc: np.ndarray | None, sweeps: int, certify: Any
             ) -> tuple[np.ndarray, AdversaryPolicy, int]:
    sc, rows = sc0.copy(), row0.copy()
    kw = {"maximize": maximize, "allowed_rows": allowed_rows, "allowed_sc": allowed_sc}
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
            for _ in range(k):
                w = np.where(F, cost + _sweep(ind, w, **kw), outside)  # type: ignore[arg-type]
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


def _residual(ind: InducedModel, v: np.ndarray, F: np.ndarray, cost: float, *,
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
    sv = _sweep(ind, v, maximize=maximize)
    d = (cost + sv)[F] - v[F]  # finite on F: every choice there stays among finite values
    dp, dm = float(max(d.max(), 0.0)) + slack, float(max((-d).max(), 0.0)) + slack
    pp = pm = 0.0
    if policy is not None:
        P = policy.chain(ind)
        fixed = np.where(F, v, np.nan_to_num(v, posinf=0.0))
        e = (cost + P @ fixed)[F] - v[F]
        pp, pm = float(max(e.max(), 0.0)) + slack, float(max((-e).max(), 0.0)) + slack
    return dp, dm, pp, pm


def _bracket(v: np.ndarray, F: np.ndarray, res: tuple[float, float, float, float], *,
             maximize: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """Certified (lower, upper, relative gap) from the residuals of ``v`` (module docstring).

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
    lower[F] = v[F] / (1.0 + lo_d)
    upper[F] = v[F] / (1.0 - hi_d)
    gap = float(((upper[F] - lower[F]) / np.maximum(1.0, lower[F])).max())
    return lower, upper, gap


def _refine_extended(ind: InducedModel, v: np.ndarray, F: np.ndarray, pol: AdversaryPolicy,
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


def _residual_extended(ind: InducedModel, x: Any, R: Any, W: Any, P: Any, F: np.ndarray,
                       cost: float, *, maximize: bool) -> tuple[Any, Any, Any, Any]:
    """Extended-precision ``(d⁺, d⁻, p⁺, p⁻)`` on F, as :func:`_residual` (rounding slack added)."""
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


def _bracket_extended(ind: InducedModel, v: np.ndarray, F: np.ndarray, pol: AdversaryPolicy,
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
    x, R, W, P = _refine_extended(ind, v, F, pol, cost, np.zeros(ind.n_states), rounds=rounds)
    dp, dm, pp, pm = _residual_extended(ind, x, R, W, P, F, cost, maximize=maximize)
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


def _gap_error(what: str, gap: float, tol: float, it: int, note: str) -> ConvergenceError:
    """The one-line ConvergenceError naming the tolerance reached and the one that would pass."""
    if np.isfinite(gap):
        hint = (f"; the tightest certified gap is {gap:.3g}: tol={_passing_tol(gap):.2g} "
                f"(CLI: --tol {_passing_tol(gap):.2g}) would pass")
    else:
        hint = "; no finite certificate"
    return ConvergenceError(f"{what} {gap:.3g} exceeds tol={tol:g} after {it} policy-iteration "
                            f"steps ({note}){hint}", n_iter=it, gap=gap, tol=tol)


def _default_policy(ind: InducedModel) -> tuple[np.ndarray, np.ndarray]:
    return ind.sc_ptr[:-1].copy(), ind.model.pair_ptr[:-1].copy()


def _exact_rows(ind: InducedModel) -> list[Fraction]:
    m = ind.model
    px = ind.task.prob_exact if ind.model is ind.task.model else None
    if px is not None:
        # rows were renormalised in floating point; renormalise the exact ones the same way
        out = list(px)
        for r in range(m.n_rows):
            lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
            tot = sum(out[lo:hi], Fraction(0))
            if tot != 1:
                for k in range(lo, hi):
                    out[k] = out[k] / tot
        return out
    return [Fraction(float(x)).limit_denominator(10**12) for x in m.prob]


def _exact_pi(
    ind: InducedModel,
    F: np.ndarray,
    cost: Fraction,
    outside: list[Fraction | None],
    policy: AdversaryPolicy,
    *,
    maximize: bool,
    max_iter: int = 1000,
) -> tuple[list[Fraction | None], AdversaryPolicy]:
    """Exact policy iteration in rationals, started from ``policy``.

    ``outside[s]`` is the fixed exact value of a state not in F (None means +infinity: rows
    reaching it are unusable for a minimiser and never optimal for anyone).
    """
    m = ind.model
    prob = _exact_rows(ind)
    W = ind.exact_weights()
    idx = [int(i) for i in np.flatnonzero(F)]
    pos = {s: k for k, s in enumerate(idx)}
    sc = policy.sc_choice.copy()
    rows = policy.row_choice.copy()
    n_sc_rows: dict[int, list[tuple[int, Fraction]]] = {}
    for (j, p), w in W.items():
        n_sc_rows.setdefault(j, []).append((p, w))

    def row_terms(r: int) -> list[tuple[int, Fraction]]:
        lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
        return [(int(m.succ[k]), prob[k]) for k in range(lo, hi)]

    def value_of_row(r: int, v: dict[int, Fraction]) -> Fraction | None:
        acc = Fraction(0)
        for t, pt in row_terms(r):
            vt = v[t] if t in pos else outside[t]
            if vt is None:
                return None
            acc += pt * vt
        return acc

    for _ in range(max_iter):
        # evaluate: x_s = cost + sum_p W[sc_s, p] sum_t P(t | rows[p]) x_t
        A: list[dict[int, Fraction]] = []
        bvec = [cost] * len(idx)
        for k, s in enumerate(idx):
            Ak: dict[int, Fraction] = {k: Fraction(1)}
            for p, w in n_sc_rows[int(sc[s])]:
                for t, pt in row_terms(int(rows[p])):
                    if t in pos:
                        c = pos[t]
                        Ak[c] = Ak.get(c, Fraction(0)) - w * pt
                    else:
                        vt = outside[t]
                        if vt is None:
                            raise ConvergenceError("exact evaluation met an infinite successor")
                        bvec[k] += w * pt * vt
            A.append({c: a for c, a in Ak.items() if a != 0})
        x = solve_exact_sparse(A, bvec)  # sparse: rational search, else sparse elimination
        v = {s: x[k] for k, s in enumerate(idx)}
        changed = False
        better = (lambda a, b: a > b) if maximize else (lambda a, b: a < b)
        pair_val: dict[int, Fraction | None] = {}
        for s in idx:
            for p in range(int(m.state_ptr[s]), int(m.state_ptr[s + 1])):
                cur = value_of_row(int(rows[p]), v)
                best_r, best_v = int(rows[p]), cur
                for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
                    val = value_of_row(r, v)
                    if val is None:
                        continue
                    if best_v is None or better(val, best_v):
                        best_r, best_v = r, val
                if best_r != int(rows[p]):
                    rows[p] = best_r
                    changed = True
                pair_val[p] = best_v
        for s in idx:
            def sc_val(j: int, pair_val: dict[int, Fraction | None] = pair_val) -> Fraction | None:
                acc = Fraction(0)
                for p, w in n_sc_rows[j]:
                    pv = pair_val.get(p)
                    if pv is None:
                        return None
                    acc += w * pv
                return acc
            cur = sc_val(int(sc[s]))
            for j in range(int(ind.sc_ptr[s]), int(ind.sc_ptr[s + 1])):
                val = sc_val(j)
                if val is not None and (cur is None or better(val, cur)):
                    sc[s], cur, changed = j, val, True
        if not changed:
            out: list[Fraction | None] = [outside[s] if s not in pos else v[s]
                                          for s in range(m.n_states)]
            return out, AdversaryPolicy(sc, rows)
    raise ConvergenceError(f"exact policy iteration did not converge in {max_iter} iterations",
                           n_iter=max_iter)


# ------------------------------------------------------------------------------------------------
def expected_steps(
    ind: InducedModel,
    *,
    adversary: str = "worst",
    tol: float = 1e-9,
    max_iter: int = 1000,
    exact: bool = False,
    qual: Qualitative | None = None,
    linear_solver: str = "auto",
) -> ExpectedSteps:
    """Expected number of robot steps to the goal against an adversary.

    Parameters
    ----------
    ind : InducedModel
    adversary : {"worst", "best"}
        The adversary maximises ("worst") or minimises ("best") the expected steps.
    tol : float
        Relative certified gap required: ``upper - lower <= tol * max(1, lower)`` per state.
    max_iter : int
        Policy-iteration limit.
    exact : bool
        Also compute exact rational values (small models).
    qual : Qualitative, optional
        Precomputed qualitative sets.
    linear_solver : {"auto", "superlu", "pardiso"}
        Policy evaluations by SciPy's SuperLU, or by MKL PARDISO (extra ``fast``) with one
        symbolic analysis shared by all policies; ``"auto"`` uses PARDISO from 20 000 unknowns
        when it is installed.

    Returns
    -------
    ExpectedSteps
        Values with their certified bracket; ``inf`` where the goal is not reached with
        probability 1 under this quantifier.

    Raises
    ------
    ConvergenceError
        When policy iteration does not stop within ``max_iter`` or the certificate misses ``tol``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.3, §3.2.3, §3.6.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> task = jostle.tasks.three_state()
    >>> round(expected_steps(induce(task, uniform(task))).start, 9)
    2.0
    """
    check_choice("adversary", adversary, ("worst", "best"))
    check_choice("linear_solver", linear_solver, ("auto", "superlu", "pardiso"))
    q = qual if qual is not None else qualitative(ind)
    maximize = adversary == "worst"
    finite = q.almost_sure if maximize else q.almost_sure_some
    F = finite & ~ind.goal
    outside = np.where(ind.goal, 0.0, np.inf)
    outside[F] = 0.0
    sc0, row0 = _default_policy(ind)
    allowed_rows = allowed_sc = None
    if not maximize and F.any():
        scw, pw = q.prob1e_witness
        allowed_rows = ~((ind.model.rows @ (~finite).astype(np.float64)) > 0)
        _, first_safe = segment_argbest(allowed_rows.astype(np.float64), ind.model.pair_ptr,
                                        maximize=True)
        pair_safe = np.maximum.reduceat(allowed_rows.astype(np.float64), ind.model.pair_ptr[:-1])
        wpos = ind.W.copy()
        wpos.data[:] = 1.0
        allowed_sc = (wpos @ (pair_safe < 0.5).astype(np.float64)) == 0
        sc0 = np.where(F & (scw >= 0), scw, sc0)
        row0 = np.where(pw >= 0, pw, first_safe)
    last: dict[str, Any] = {}

    def certify(vv: np.ndarray, pp: AdversaryPolicy) -> bool:
        res = _residual(ind, vv, F, 1.0, maximize=maximize, policy=pp)
        last.update(v=vv, res=res)
        return _bracket(vv, F, res, maximize=maximize)[2] <= tol

    v, pol, it = _policy_iteration(ind, F, 1.0, outside, maximize=maximize, sc0=sc0, row0=row0,
                                   max_iter=max_iter, allowed_rows=allowed_rows,
                                   allowed_sc=allowed_sc, certify=certify,
                                   linear_solver=linear_solver)
    exact_vals: tuple[Fraction | None, ...] | None = None
    if exact:  # exact policy iteration from the float policy: no floating-point certificate
        outside_x: list[Fraction | None] = [Fraction(0) if g else None for g in ind.goal]
        xs, pol = _exact_pi(ind, F, Fraction(1), outside_x, pol, maximize=maximize)
        exact_vals = tuple(xs)
        v = np.array([float(x) if x is not None else np.inf for x in xs])
        return ExpectedSteps(v, v, v, adversary, pol, "exact policy iteration", it, True, tol,
                             ind.start, ind.state_names, exact_vals)
    res = last["res"] if last.get("v") is v else _residual(ind, v, F, 1.0, maximize=maximize,
                                                          policy=pol)
    lower, upper, gap = _bracket(v, F, res, maximize=maximize)
    method = "policy-iteration+residual-certificate"
    if gap > tol and F.any():
        v2, lo2, up2, gap2 = _bracket_extended(ind, v, F, pol, 1.0, maximize=maximize)
        if gap2 < gap:
            v, lower, upper, gap = v2, lo2, up2, gap2
            method += " (extended precision)"
    if gap > tol:
        raise _gap_error("certified relative gap", gap, tol, it,
                         "extended precision tried; exact=True (CLI: --exact) computes exactly")
    v = np.clip(v, lower, upper)
    return ExpectedSteps(v, lower, upper, adversary, pol, method, it, True, tol, ind.start,
                         ind.state_names, None)


def reach_probability(
    ind: InducedModel,
    *,
    tol: float = 1e-9,
    max_iter: int = 1000,
    exact: bool = False,
    qual: Qualitative | None = None,
) -> ReachProbability:
    """Probability of eventually reaching the goal against the worst adversary (Pmin).

    Parameters
    ----------
    ind : InducedModel
    tol : float
        Absolute certified gap required on every state.
    max_iter : int
        Policy-iteration limit.
    exact : bool
        Also compute exact rational values.
    qual : Qualitative, optional

    Raises
    ------
    ConvergenceError
        When the certificate misses ``tol``.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> t = jostle.tasks.three_state()
    >>> reach_probability(induce(t, uniform(t))).start
    1.0
    """
    q = qual if qual is not None else qualitative(ind)
    one = q.almost_sure
    F = q.positive & ~one
    outside = np.where(one, 1.0, 0.0)
    sc0, row0 = _default_policy(ind)
    it = 0
    v = outside.copy()
    pol = AdversaryPolicy(sc0, row0)
    lower = v.copy()
    upper = v.copy()
    method = "qualitative"
    if F.any():
        v, pol, it = _policy_iteration(ind, F, 0.0, outside, maximize=False, sc0=sc0, row0=row0,
                                       max_iter=max_iter)
        method = "policy-iteration+residual-certificate"
    if exact:  # exact policy iteration from the float policy: no floating-point certificate
        outside_x: list[Fraction | None] = [Fraction(1) if o else Fraction(0) for o in one]
        xs, pol = _exact_pi(ind, F, Fraction(0), outside_x, pol, maximize=False)
        exact_vals = tuple(xs)
        v = np.array([float(x) if x is not None else np.inf for x in xs])
        return ReachProbability(v, v, v, "worst", pol, "exact policy iteration", it, True, tol,
                                ind.start, ind.state_names, exact_vals)
    if F.any():
        v, lower, upper, gap, ext = _certify_reach(ind, v, F, pol, outside, tol=tol,
                                                   max_iter=max_iter)
        if ext:
            method += " (extended precision)"
        if gap > tol:
            raise _gap_error("certified gap", gap, tol, it, "extended precision tried; "
                             "exact=True (CLI: --exact) computes exactly")
    return ReachProbability(v, lower, upper, "worst", pol, method, it, True, tol, ind.start,
                            ind.state_names, None)


def _certify_reach(ind: InducedModel, v: np.ndarray, F: np.ndarray, pol: AdversaryPolicy,
                   outside: np.ndarray, *, tol: float, max_iter: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
    """Certified bracket of a Pmin value on F: ``|v_sigma - v| <= d * h`` (module docstring).

    ``h`` bounds the expected time spent in F under any adversary (every adversary absorbs
    there): the worst-case SSP value, itself certified by its residual.  When the double-precision
    residual times ``h`` misses ``tol`` (long horizons: the fair gambler's ruin has h ~ n^2/4),
    the value is refined and its residual recomputed in extended precision.  The value is clipped
    to its bracket.  Returns ``(value, lower, upper, gap, extended)``.
    """
    sc0, row0 = _default_policy(ind)
    h, _, _ = _policy_iteration(ind, F, 1.0, np.zeros(ind.n_states), maximize=True, sc0=sc0,
                                row0=row0, max_iter=max_iter)
    hp = _residual(ind, h, F, 1.0, maximize=True)[0]
    h_up = h / (1.0 - hp) if hp < 1 else np.full_like(h, np.inf)

    def bracket(val: np.ndarray, dplus: float, dminus: float
                ) -> tuple[np.ndarray, np.ndarray, float]:
        lo, up = val.copy(), val.copy()
        lo[F] = np.maximum(0.0, val[F] - dminus * h_up[F])
        up[F] = np.minimum(1.0, val[F] + dplus * h_up[F])
        return lo, up, float((up[F] - lo[F]).max())

    dplus, dminus, _, _ = _residual(ind, v, F, 0.0, maximize=False)
    lower, upper, gap = bracket(v, dplus, dminus)
    extended = False
    if gap > tol and np.isfinite(gap):
        x, R, W, P = _refine_extended(ind, v, F, pol, 0.0, outside)
        dp, dm, _, _ = _residual_extended(ind, x, R, W, P, F, 0.0, maximize=False)
        xv = x.astype(np.float64)
        # the bracket of the extended value, widened by its rounding to float64
        rnd = np.abs(x - xv.astype(np.longdouble)).astype(np.float64)
        lo2, up2, _ = bracket(xv, float(dp), float(dm))
        lo2[F] = np.maximum(0.0, np.nextafter(lo2[F] - rnd[F], -np.inf))
        up2[F] = np.minimum(1.0, np.nextafter(up2[F] + rnd[F], np.inf))
        gap2 = float((up2[F] - lo2[F]).max())
        if gap2 < gap:
            v, lower, upper, gap, extended = xv, lo2, up2, gap2, True
    return np.clip(v, lower, upper), lower, upper, gap, extended


def worst_adversary(ind: InducedModel, *, qual: Qualitative | None = None) -> AdversaryPolicy:
    """One concrete adversary that is worst in every sense we report.

    On states reached with probability 1 against every adversary it maximises the expected steps;
    on the rest it minimises the probability of ever reaching the goal, and where that probability
    can be made 0 it keeps the robot out forever.
    """
    q = qual if qual is not None else qualitative(ind)
    es = expected_steps(ind, adversary="worst", qual=q)
    rp = reach_probability(ind, qual=q)
    return _combine_worst(ind, q, es.policy, rp.policy)


def _combine_worst(ind: InducedModel, q: Qualitative, es_policy: AdversaryPolicy,
                   rp_policy: AdversaryPolicy) -> AdversaryPolicy:
    """The adversary of :func:`worst_adversary` from the worst-steps and Pmin policies."""
    es, rp = es_policy, rp_policy
    sc = np.where(q.almost_sure, es.sc_choice, rp.sc_choice)
    pair_fin = q.almost_sure[ind.model.pair_state]
    rows = np.where(pair_fin, es.row_choice, rp.row_choice)
    # states with Pmin = 0: stay out of the "positive" set
    zero = ~q.positive
    if zero.any():
        m = ind.model
        avoid_row = ~((m.rows @ q.positive.astype(np.float64)) > 0)
        pair_avoid, first_avoid = segment_argbest(avoid_row.astype(np.float64), m.pair_ptr,
                                                  maximize=True)
        wpos = ind.W.copy()
        wpos.data[:] = 1.0
        sc_avoid = (wpos @ (pair_avoid < 0.5).astype(np.float64)) == 0
        _, first_sc = segment_argbest(sc_avoid.astype(np.float64), ind.sc_ptr, maximize=True)
        pz = zero[m.pair_state] & (pair_avoid > 0.5)
        rows = np.where(pz, first_avoid, rows)
        sc = np.where(zero, first_sc, sc)
    return AdversaryPolicy(sc, rows)


__all__ += ["worst_adversary"]
_ = attractor
