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

When the double-precision certificate misses ``tol`` (long horizons), the value is refined and the
residuals recomputed in extended precision (``np.longdouble``) before giving up; a
:class:`~jostle.errors.ConvergenceError` then names the tightest gap reached and a tolerance that
would pass.  Probabilities are clipped to their certified bracket within [0, 1].

``exact=True`` re-evaluates the optimal policy in exact rational arithmetic from the task's exact
probabilities and verifies exactly that no adversary switch improves (switching and re-solving
until none does): exact policy iteration, without the floating-point certificate.  Each exact
evaluation is sparse (a verified rational search, else sparse rational elimination:
:func:`jostle.analysis._linalg.solve_exact_sparse`).

The engine lives in package-internal modules: policy iteration and its certificates in
:mod:`jostle.analysis._policy`, the exact rational solver in :mod:`jostle.analysis._exact`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from jostle._validate import check_choice, check_int, check_real
from jostle.analysis import _topo
from jostle.analysis._exact import exact_policy_iteration
from jostle.analysis._linalg import segment_argbest
from jostle.analysis._policy import (
    AdversaryPolicy,
    LazyPolicy,
    bracket,
    bracket_extended,
    default_policy,
    gap_error,
    policy_iteration,
    refine_extended,
    residual,
    residual_extended,
)
from jostle.analysis.qualitative import Qualitative, attractor, qualitative
from jostle.errors import ConvergenceError, ParameterError
from jostle.induced import InducedModel

__all__ = ["AdversaryPolicy", "ExpectedSteps", "ReachProbability", "expected_steps",
           "reach_probability"]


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
    residual : tuple of float or None
        ``(d+, d-)``: the largest Bellman residual of :attr:`values` on the states solved, in
        each direction (``cost + T v - v`` and ``v - cost - T v``, each at least 0; ``T`` the
        adversary's best response), as the certificate measured them, or where one pass
        bounded the values on a set without cycles, the bounds ``max (upper - v)`` and
        ``max (v - lower)`` (``T v`` lies in the bracket); None where neither gave them (other
        engines, exact mode, nothing to solve).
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
    residual: tuple[float, float] | None = field(default=None, repr=False)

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
        Also compute exact rational values (exact policy iteration from the float policy, with
        sparse exact solves; no floating-point certificate is run or required).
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
    check_real("tol", tol, positive=True)
    check_int("max_iter", max_iter, minimum=0)
    check_choice("linear_solver", linear_solver, ("auto", "superlu", "pardiso"))
    q = qual if qual is not None else qualitative(ind)
    maximize = adversary == "worst"
    finite = q.almost_sure if maximize else q.almost_sure_some
    F = finite & ~ind.goal
    outside = np.where(ind.goal, 0.0, np.inf)
    outside[F] = 0.0
    allowed_rows = allowed_sc = None
    if not F.any():  # every value decided by the qualitative sets: 0 at the goal, else inf
        exact_q = tuple(Fraction(0) if g else None for g in ind.goal) if exact else None
        return ExpectedSteps(outside, outside.copy(), outside.copy(), adversary,
                             AdversaryPolicy(*default_policy(ind)), "qualitative", 0, True, tol,
                             ind.start, ind.state_names, exact_q)
    if not maximize:
        # the rows staying in the Pmax = 1 set, the sensor choices all of whose pairs have one
        allowed_rows, allowed_sc = q.prob1e_safe

    def start() -> tuple[np.ndarray, np.ndarray]:
        """The proper policy the solvers start from: in the best case the Pmax = 1
        witness and the first rows staying in that set (made only where a solver needs it)."""
        sc0, row0 = default_policy(ind)
        if not maximize:
            scw, _ = q.prob1e_witness
            sc0 = np.where(F & (scw >= 0), scw, sc0)
            row0 = q.prob1e_rows
        return sc0, row0

    if not exact and max_iter > 0 and _topo.use_kernels(ind):
        # the Pmax > 0 attractor's breadth-first ranks start and order the best case's sweeps
        # (computed for the Pmax = 1 set); the Pmin > 0 attractor's (computed for the Pmin = 1
        # set) order the worst case's over-relaxed ones (_topo.steps)
        got = _topo.steps(ind, F, outside, maximize=maximize, tol=tol, sc0=start, row0=None,
                          allowed_rows=allowed_rows, allowed_sc=allowed_sc,
                          linear_solver=linear_solver,
                          distance=lambda: q.forced_distance if maximize else q.possible_distance)
        if got is not None:
            v, pol, lower, upper, method, measured = got
            return ExpectedSteps(v, lower, upper, adversary, pol, method, 0, True, tol,
                                 ind.start, ind.state_names, None, measured)
    last: dict[str, Any] = {}

    def certify(vv: np.ndarray, pp: AdversaryPolicy) -> bool:
        res = residual(ind, vv, F, 1.0, maximize=maximize, policy=pp)
        last.update(v=vv, res=res)
        return bracket(vv, F, res, maximize=maximize)[2] <= tol

    sc0, row0 = start()
    v, pol, it = policy_iteration(ind, F, 1.0, outside, maximize=maximize, sc0=sc0, row0=row0,
                                   max_iter=max_iter, allowed_rows=allowed_rows,
                                   allowed_sc=allowed_sc, certify=certify,
                                   linear_solver=linear_solver)
    exact_vals: tuple[Fraction | None, ...] | None = None
    if exact:  # exact policy iteration from the float policy: no floating-point certificate
        outside_x: list[Fraction | None] = [Fraction(0) if g else None for g in ind.goal]
        xs, pol = exact_policy_iteration(ind, F, Fraction(1), outside_x, pol, maximize=maximize)
        exact_vals = tuple(xs)
        v = np.array([float(x) if x is not None else np.inf for x in xs])
        return ExpectedSteps(v, v, v, adversary, pol, "exact policy iteration", it, True, tol,
                             ind.start, ind.state_names, exact_vals)
    res = last["res"] if last.get("v") is v else residual(ind, v, F, 1.0, maximize=maximize,
                                                          policy=pol)
    lower, upper, gap = bracket(v, F, res, maximize=maximize)
    method = "policy-iteration+residual-certificate"
    if gap > tol and F.any():
        v2, lo2, up2, gap2 = bracket_extended(ind, v, F, pol, 1.0, maximize=maximize)
        if gap2 < gap:
            v, lower, upper, gap = v2, lo2, up2, gap2
            method += " (extended precision)"
    if gap > tol:
        raise gap_error("certified relative gap", gap, tol, it,
                         "extended precision tried; exact=True (CLI: --exact) computes exactly")
    v = np.clip(v, lower, upper)
    return ExpectedSteps(v, lower, upper, adversary, pol, method, it, True, tol, ind.start,
                         ind.state_names, None)


def reach_probability(
    ind: InducedModel,
    *,
    adversary: str = "worst",
    tol: float = 1e-9,
    max_iter: int = 1000,
    exact: bool = False,
    qual: Qualitative | None = None,
    relative: bool = False,
) -> ReachProbability:
    """Probability of eventually reaching the goal against the worst adversary (Pmin).

    With ``adversary="best"``: the maximal probability (Pmax), certified by
    :func:`jostle.analysis.maxreach.max_reach_probability`.

    Parameters
    ----------
    ind : InducedModel
    adversary : {"worst", "best"}
        The adversary minimises ("worst", Pmin) or maximises ("best", Pmax) the probability.
    tol : float
        Certified gap required on every state: ``upper - lower <= tol`` (absolute), or with
        ``relative`` ``upper - lower <= tol * lower`` (Storm's relative precision: small
        probabilities get as many significant digits as large ones).
    max_iter : int
        Policy-iteration limit.
    exact : bool
        Also compute exact rational values (no floating-point certificate is run or required).
        For Pmax only where the maybe set has no end component (else ParameterError).
    qual : Qualitative, optional
    relative : bool
        Relative gap: certified in one pass by the compiled engine where it runs and the
        smallest values are well above its rounding slack; otherwise the model is solved to the
        absolute gap ``tol`` first, then again to ``tol / 4`` times its smallest positive value
        until every state meets the relative gap (at most three rounds).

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
    check_choice("adversary", adversary, ("worst", "best"))
    check_real("tol", tol, positive=True)
    check_int("max_iter", max_iter, minimum=0)
    if not isinstance(relative, bool):
        raise ParameterError(f"relative={relative!r}; expected True or False")
    if relative and not exact:
        return _relative_reach(ind, adversary=adversary, tol=tol, max_iter=max_iter, qual=qual)
    if adversary == "best":
        if exact:
            return _exact_max_reach(ind, tol=tol, qual=qual)
        from jostle.analysis.maxreach import max_reach_probability

        return max_reach_probability(ind, tol=tol, max_iter=max_iter, qual=qual)
    q = qual if qual is not None else qualitative(ind)
    one = q.almost_sure
    F = q.positive & ~one
    outside = np.where(one, 1.0, 0.0)
    sc0, row0 = default_policy(ind)
    if not F.any() and not exact:
        return _qualitative_pmin(ind, q, outside, sc0, row0, tol)
    it = 0
    v = outside.copy()
    pol = AdversaryPolicy(sc0, row0)
    lower = v.copy()
    upper = v.copy()
    method = "qualitative"
    if not exact and max_iter > 0:
        fast = _kernel_reach(ind, q, adversary="worst", tol=tol, relative=False)
        if fast is not None:
            return fast
    if F.any():
        v, pol, it = policy_iteration(ind, F, 0.0, outside, maximize=False, sc0=sc0, row0=row0,
                                       max_iter=max_iter)
        method = "policy-iteration+residual-certificate"
    if exact:  # exact policy iteration from the float policy: no floating-point certificate
        outside_x: list[Fraction | None] = [Fraction(1) if o else Fraction(0) for o in one]
        xs, pol = exact_policy_iteration(ind, F, Fraction(0), outside_x, pol, maximize=False)
        exact_vals = tuple(xs)
        v = np.array([float(x) if x is not None else np.inf for x in xs])
        return ReachProbability(v, v, v, "worst", _avoiding(ind, q, pol),
                                "exact policy iteration", it, True, tol, ind.start,
                                ind.state_names, exact_vals)
    if F.any():
        v, lower, upper, gap, ext = _certify_reach(ind, v, F, pol, outside, tol=tol,
                                                   max_iter=max_iter)
        if ext:
            method += " (extended precision)"
        if gap > tol:
            raise gap_error("certified gap", gap, tol, it, "extended precision tried; "
                             "exact=True (CLI: --exact) computes exactly")
    return ReachProbability(v, lower, upper, "worst", _avoiding(ind, q, pol), method, it, True,
                            tol, ind.start, ind.state_names, None)


def _qualitative_pmin(ind: InducedModel, q: Qualitative, outside: np.ndarray, sc0: np.ndarray,
                      row0: np.ndarray, tol: float) -> ReachProbability:
    """Pmin where the qualitative sets decide every state (1 on Pmin = 1, else 0)."""
    return ReachProbability(outside, outside.copy(), outside.copy(), "worst",
                            _avoiding(ind, q, AdversaryPolicy(sc0, row0)), "qualitative", 0,
                            True, tol, ind.start, ind.state_names, None)


def _avoiding(ind: InducedModel, q: Qualitative, pol: AdversaryPolicy) -> AdversaryPolicy:
    """``pol`` with, at the states of Pmin = 0, choices that never leave them (so the run
    never reaches the goal): a sensor choice each of whose pairs has a row with every successor
    at Pmin = 0, which exists there by definition (the complement of Pmin > 0 is a trap the
    adversary can keep the run in).  Elsewhere ``pol`` is kept; the engines choose only on the
    set they solve, and the value of a state there depends on these choices too.  Made on
    first access (:class:`jostle.analysis._policy.LazyPolicy`)."""
    Z = ~np.asarray(q.positive, dtype=bool)
    if not Z.any():
        return pol

    def make() -> tuple[np.ndarray, np.ndarray]:
        if _topo.use_kernels(ind):  # the first staying choices, each row read to its first exit
            from jostle.analysis._kernels_qual import stay_in

            return stay_in(ind, Z, pol.sc_choice, pol.row_choice)
        from jostle.analysis._linalg import segment_argbest

        m = ind.model
        qr = m.rows @ np.where(Z, 0.0, 1.0)  # a row's mass leaving Z: 0 where it stays
        _, best_row = segment_argbest(qr, m.pair_ptr, maximize=False)
        _, best_sc = segment_argbest(ind.W @ qr[best_row], ind.sc_ptr, maximize=False)
        return (np.where(Z, best_sc, pol.sc_choice),
                np.where(Z[m.pair_state], best_row, pol.row_choice))

    return LazyPolicy(make)


def _qualitative_reach(ind: InducedModel, q: Qualitative, *, adversary: str, tol: float
                       ) -> ReachProbability | None:
    """Pmin or Pmax where the qualitative sets decide every state, as the absolute paths
    return it; None where something is left to solve."""
    if adversary == "best":
        from jostle.analysis.maxreach import qualitative_max_reach

        return qualitative_max_reach(ind, q, tol=tol)
    one = q.almost_sure
    if (q.positive & ~one).any():
        return None
    sc0, row0 = default_policy(ind)
    return _qualitative_pmin(ind, q, np.where(one, 1.0, 0.0), sc0, row0, tol)


def _kernel_reach(ind: InducedModel, q: Qualitative, *, adversary: str, tol: float,
                  relative: bool) -> ReachProbability | None:
    """Pmin or Pmax by the compiled engine alone (:func:`jostle.analysis._topo.reach`), or None
    without the kernels, with nothing to solve, or when its certificate misses ``tol``."""
    if adversary == "best":
        from jostle.analysis.maxreach import fast_max_reach

        return fast_max_reach(ind, q, tol=tol, relative=relative)
    one = q.almost_sure
    F = q.positive & ~one
    if not F.any() or not _topo.use_kernels(ind):
        return None
    sc0, row0 = default_policy(ind)
    got = _topo.reach(ind, F, np.where(one, 1.0, 0.0), tol=tol, sc0=sc0, row0=row0,
                      relative=relative)
    if got is None:
        return None
    v, pol, lower, upper, method = got
    return ReachProbability(v, lower, upper, "worst", _avoiding(ind, q, pol), method, 0, True,
                            tol, ind.start, ind.state_names, None)


def _exact_max_reach(ind: InducedModel, *, tol: float, qual: Qualitative | None
                     ) -> ReachProbability:
    """Exact Pmax by exact policy iteration where the maybe set has no end component.

    There every adversary leaves the maybe set almost surely, so every policy's system is
    nonsingular and exact policy iteration (from the proper adversary that reaches the Pmax = 1
    set) ends at the unique fixed point; no floating-point certificate runs.  With end
    components in the maybe set exact Pmax is not implemented (ParameterError).
    """
    from jostle.analysis.maxreach import _end_component_free, _policy_on_targets

    q = qual if qual is not None else qualitative(ind)
    one = np.asarray(q.almost_sure_some, dtype=bool)
    M = ~one & np.asarray(q.possible, dtype=bool)
    if not _end_component_free(ind, M):
        raise ParameterError("exact=True with adversary='best': the maybe set has end "
                             "components, where exact Pmax is not implemented; expected "
                             "exact=False (the certified float engine handles them)")
    sc, rows = _policy_on_targets(ind, q)
    pol = AdversaryPolicy(sc, rows)
    outside_x: list[Fraction | None] = [Fraction(1) if o else Fraction(0) for o in one]
    xs = list(outside_x)
    if M.any():
        xs, pol = exact_policy_iteration(ind, M, Fraction(0), outside_x, pol, maximize=True)
    v = np.array([float(x) if x is not None else np.inf for x in xs])
    return ReachProbability(v, v, v, "best", pol, "exact policy iteration", 0, True, tol,
                            ind.start, ind.state_names, tuple(xs))


def _relabelled(r: ReachProbability, suffix: str) -> ReachProbability:
    """``r``, made here and not yet seen by anyone, with ``suffix`` on its method (set in
    place: ``dataclasses.replace`` was 1.3% of a query, sampled)."""
    object.__setattr__(r, "method", r.method + suffix)
    return r


def _relative_reach(ind: InducedModel, *, adversary: str, tol: float, max_iter: int,
                    qual: Qualitative | None) -> ReachProbability:
    """:func:`reach_probability` to a relative gap, by rounds of absolute gaps (its docstring)."""
    q = qual if qual is not None else qualitative(ind)
    r0 = _qualitative_reach(ind, q, adversary=adversary, tol=tol)
    if r0 is not None:  # nothing to solve: as the rounds below would return it, at once
        if not float(r0.upper.max(initial=0.0)) > 0.0:
            return r0
        return _relabelled(r0, f" (relative gap {tol:g})")
    if max_iter > 0:  # the compiled engine certifies it directly, where it runs
        fast = _kernel_reach(ind, q, adversary=adversary, tol=tol, relative=True)
        if fast is not None:
            return _relabelled(fast, f" (relative gap {tol:g})")
    abs_tol = tol
    worst = float("inf")
    for rnd in range(3):
        try:
            r = reach_probability(ind, adversary=adversary, tol=abs_tol, max_iter=max_iter,
                                  qual=q)
        except ConvergenceError as e:
            if rnd == 0:
                raise
            abs_tol = e.gap  # the absolute gap this round could certify
            break
        pos = r.upper > 0
        if not pos.any():
            return r
        width = r.upper[pos] - r.lower[pos]
        low = r.lower[pos]
        if (width <= tol * low).all():
            return replace(r, tol=tol, method=r.method + f" (relative gap {tol:g})")
        worst = float(np.max(np.where(low > 0, width / np.where(low > 0, low, 1.0), np.inf)))
        smallest = float(r.values[pos & (r.values > 0)].min(initial=np.inf))
        nxt = 0.25 * tol * smallest
        if not (np.isfinite(nxt) and nxt >= 1e-300 and nxt < abs_tol):
            break
        abs_tol = nxt
    raise ConvergenceError(
        f"relative certified gap {worst:.3g} exceeds tol={tol:g} (absolute gap reached "
        f"{abs_tol:.3g}); relative=False gives the absolute gap tol={tol:g}",
        n_iter=0, gap=worst, tol=tol)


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
    def bracket(val: np.ndarray, dplus: float, dminus: float
                ) -> tuple[np.ndarray, np.ndarray, float]:
        lo, up = val.copy(), val.copy()
        lo[F] = np.maximum(0.0, val[F] - dminus * h_up[F])
        up[F] = np.minimum(1.0, val[F] + dplus * h_up[F])
        return lo, up, float((up[F] - lo[F]).max())

    dplus, dminus, _, _ = residual(ind, v, F, 0.0, maximize=False)
    near = _near_optimal_time(ind, F, v, pol, d_hard=dminus, tol=tol, max_iter=max_iter)
    if near is not None:  # the time bound over the near-optimal choices (_topo.reach)
        h_up = near
        lower, upper, gap = bracket(v, dplus, dminus)
        if gap <= tol:
            return np.clip(v, lower, upper), lower, upper, gap, False
    sc0, row0 = default_policy(ind)
    h, _, _ = policy_iteration(ind, F, 1.0, np.zeros(ind.n_states), maximize=True, sc0=sc0,
                                row0=row0, max_iter=max_iter)
    hp = residual(ind, h, F, 1.0, maximize=True)[0]
    h_up = h / (1.0 - hp) if hp < 1 else np.full_like(h, np.inf)
    lower, upper, gap = bracket(v, dplus, dminus)
    extended = False
    if gap > tol and np.isfinite(gap):
        x, R, W, P = refine_extended(ind, v, F, pol, 0.0, outside)
        dp, dm, _, _ = residual_extended(ind, x, R, W, P, F, 0.0, maximize=False)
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


def _near_optimal_time(ind: InducedModel, F: np.ndarray, v: np.ndarray, pol: AdversaryPolicy,
                       *, d_hard: float, tol: float, max_iter: int) -> np.ndarray | None:
    """Pmin's time bound over the near-optimal choices, by policy iteration (the NumPy engine's
    counterpart of :func:`jostle.analysis._topo._near_optimal_time`, whose docstring has the
    argument), or None when it does not certify the lower side."""
    from jostle.analysis._policy import sweep

    scale = float(np.abs(v[F]).max()) + 1.0
    sl = 16.0 * float(np.finfo(np.float64).eps) * scale
    for delta in sorted({1e3 * d_hard, 0.25 * tol}):
        if delta < d_hard:
            continue
        masks = _topo.near_optimal_masks(ind, v, maximize=False, delta=delta, sl=sl)
        if masks is None:
            return None
        keep_row, keep_sc = masks
        try:
            g, _, _ = policy_iteration(ind, F, 1.0, np.zeros(ind.n_states), maximize=True,
                                       sc0=pol.sc_choice, row0=pol.row_choice,
                                       max_iter=max_iter, allowed_rows=keep_row,
                                       allowed_sc=keep_sc)
        except (ConvergenceError, RuntimeError, ValueError):  # a near-optimal end component
            continue
        if not np.isfinite(g[F]).all():
            continue
        gs = float(np.abs(g[F]).max()) + 1.0
        tg = 1.0 + sweep(ind, g, maximize=True, allowed_rows=keep_row, allowed_sc=keep_sc)
        gp = float((tg[F] - g[F]).max()) + 16.0 * float(np.finfo(np.float64).eps) * gs
        g_up = _topo.accept_time_bound(g, gp, F, d_hard=d_hard, delta=delta)
        if g_up is not None:
            return g_up
    return None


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
