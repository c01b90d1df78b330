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
from jostle.analysis._linalg import chain_matrix, segment_argbest, solve_exact, solve_transient
from jostle.analysis.qualitative import Qualitative, attractor, qualitative
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel

__all__ = ["AdversaryPolicy", "ExpectedSteps", "ReachProbability", "expected_steps",
           "reach_probability"]

_EPS = np.finfo(np.float64).eps


@dataclass(frozen=True, eq=False)
class AdversaryPolicy:
    """A memoryless adversary: a sensor choice per state and a row per pair (global indices)."""

    sc_choice: np.ndarray
    row_choice: np.ndarray

    def chain(self, ind: InducedModel) -> Any:
        """The Markov chain matrix of ``ind`` under this adversary."""
        return chain_matrix(ind, self.sc_choice, self.row_choice)


@dataclass(frozen=True, eq=False)
class _Solved:
    value: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    policy: AdversaryPolicy
    n_iter: int
    exact: tuple[Fraction | None, ...] | None = None


@dataclass(frozen=True, eq=False)
class ExpectedSteps:
    """Expected robot steps to the goal against the worst or best adversary.

    Attributes
    ----------
    values, lower, upper : ndarray, shape (n_states,)
        The value and its certified bracket per state (``inf`` where the goal is not reached with
        probability 1 under this quantifier).
    adversary : {"worst", "best"}
    policy : AdversaryPolicy
        An extremal adversary (on the finite states).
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

    @property
    def start(self) -> float:
        """Worst value over the start knowledge state (the adversary picks the start)."""
        return float(self.values[self.start_mask].max())

    @property
    def start_state(self) -> str:
        """The start state attaining :attr:`start`."""
        idx = np.flatnonzero(self.start_mask)
        return self.state_names[int(idx[np.argmax(self.values[idx])])]

    @property
    def start_exact(self) -> Fraction | None:
        """Exact :attr:`start` when available (None if infinite or not exact)."""
        if self.exact is None:
            return None
        vals = [self.exact[i] for i in np.flatnonzero(self.start_mask)]
        if any(v is None for v in vals):
            return None
        return max(v for v in vals if v is not None)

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
class ReachProbability:
    """Probability of ever reaching the goal against the worst adversary (Pmin)."""

    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    adversary: str
    policy: AdversaryPolicy
    n_iter: int
    converged: bool
    tol: float
    start_mask: np.ndarray
    state_names: tuple[str, ...]
    exact: tuple[Fraction | None, ...] | None = field(default=None, repr=False)

    @property
    def start(self) -> float:
        """Worst (smallest) value over the start knowledge state."""
        return float(self.values[self.start_mask].min())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"adversary": self.adversary, "n_iter": self.n_iter, "converged": self.converged,
                "start": self.start, "values": dict(zip(self.state_names, self.values.tolist()))}


# ------------------------------------------------------------------------------------------------
def _bellman(ind: InducedModel, v: np.ndarray, *, maximize: bool) -> tuple[np.ndarray, np.ndarray,
                                                                            np.ndarray, np.ndarray]:
    """One Bellman step without cost: (state value, best sc, pair value, best row)."""
    m = ind.model
    q = m.rows @ v
    pv, prow = segment_argbest(q, m.pair_ptr, maximize=maximize)
    z = ind.W @ pv
    sv, ssc = segment_argbest(z, ind.sc_ptr, maximize=maximize)
    return sv, ssc, pv, prow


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
) -> tuple[np.ndarray, AdversaryPolicy, int]:
    """Policy iteration on the transient set F with fixed values ``outside`` elsewhere."""
    m = ind.model
    sc = sc0.copy()
    rows = row0.copy()
    b = np.where(F, cost, 0.0)
    pair_in_F = F[m.pair_state]
    sc_in_F = F[ind.sc_state]
    sign = 1.0 if maximize else -1.0
    for it in range(1, max_iter + 1):
        P = chain_matrix(ind, sc, rows)
        v = solve_transient(P, F, b, outside)
        q = m.rows @ v
        best_q, best_row = segment_argbest(q, m.pair_ptr, maximize=maximize)
        cur_q = q[rows]
        thr = 1e-12 * (1.0 + np.abs(np.nan_to_num(cur_q, posinf=0.0)))
        with np.errstate(invalid="ignore"):
            gain = sign * (best_q - cur_q)
        sw_row = pair_in_F & (gain > thr)
        new_rows = np.where(sw_row, best_row, rows)
        pv = q[new_rows]
        z = ind.W @ pv
        best_z, best_sc = segment_argbest(z, ind.sc_ptr, maximize=maximize)
        cur_z = z[sc]
        thr = 1e-12 * (1.0 + np.abs(np.nan_to_num(cur_z, posinf=0.0)))
        with np.errstate(invalid="ignore"):
            gz = sign * (best_z - cur_z)
        sw_sc = F & (gz > thr)
        sc_states = ind.sc_state[best_sc]
        _ = sc_in_F
        new_sc = np.where(sw_sc, best_sc, sc)
        if not sw_row.any() and not sw_sc.any():
            return v, AdversaryPolicy(sc, rows), it
        rows, sc = new_rows, new_sc
        _ = sc_states
    raise ConvergenceError(
        f"policy iteration did not converge within max_iter={max_iter} iterations",
        n_iter=max_iter, gap=float("inf"), tol=0.0)


def _residual(ind: InducedModel, v: np.ndarray, F: np.ndarray, cost: float, *,
              maximize: bool) -> tuple[float, float]:
    """(d⁺, d⁻): positive parts of T v - v and v - T v on F, plus a rounding slack."""
    if not F.any():
        return 0.0, 0.0
    sv, _, _, _ = _bellman(ind, v, maximize=maximize)
    tv = cost + sv
    d = (tv - v)[F]
    scale = float(np.abs(v[F]).max()) + 1.0
    slack = 64.0 * _EPS * scale
    return float(max(d.max(), 0.0)) + slack, float(max((-d).max(), 0.0)) + slack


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
        n = len(idx)
        A = [[Fraction(0)] * n for _ in range(n)]
        bvec = [cost] * n
        for k, s in enumerate(idx):
            A[k][k] += 1
            for p, w in n_sc_rows[int(sc[s])]:
                for t, pt in row_terms(int(rows[p])):
                    if t in pos:
                        A[k][pos[t]] -= w * pt
                    else:
                        vt = outside[t]
                        if vt is None:
                            raise ConvergenceError("exact evaluation met an infinite successor")
                        bvec[k] += w * pt * vt
        x = solve_exact(A, bvec) if n else []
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
            def sc_val(j: int) -> Fraction | None:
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
    q = qual if qual is not None else qualitative(ind)
    maximize = adversary == "worst"
    finite = q.almost_sure if maximize else q.almost_sure_some
    F = finite & ~ind.goal
    outside = np.where(ind.goal, 0.0, np.inf)
    outside[F] = 0.0
    sc0, row0 = _default_policy(ind)
    if not maximize and F.any():
        assert q.prob1e_witness is not None
        scw, pw = q.prob1e_witness
        safe_row = ~((ind.model.rows @ (~finite).astype(np.float64)) > 0)
        _, first_safe = segment_argbest(safe_row.astype(np.float64), ind.model.pair_ptr,
                                        maximize=True)
        sc0 = np.where(F & (scw >= 0), scw, sc0)
        row0 = np.where(pw >= 0, pw, first_safe)
    v, pol, it = _policy_iteration(ind, F, 1.0, outside, maximize=maximize, sc0=sc0, row0=row0,
                                   max_iter=max_iter)
    dplus, dminus = _residual(ind, v, F, 1.0, maximize=maximize)
    lower = v.copy()
    upper = v.copy()
    if F.any():
        if dplus >= 1.0:
            raise ConvergenceError(f"residual {dplus:g} too large to certify", n_iter=it,
                                   gap=dplus, tol=tol)
        lower[F] = v[F] / (1.0 + dminus)
        upper[F] = v[F] / (1.0 - dplus)
        gap = float(((upper - lower)[F] / np.maximum(1.0, lower[F])).max())
        if gap > tol:
            raise ConvergenceError(
                f"certified relative gap {gap:.3g} exceeds tol={tol:g} after {it} iterations",
                n_iter=it, gap=gap, tol=tol)
    exact_vals: tuple[Fraction | None, ...] | None = None
    if exact:
        outside_x: list[Fraction | None] = [Fraction(0) if g else None for g in ind.goal]
        xs, pol = _exact_pi(ind, F, Fraction(1), outside_x, pol, maximize=maximize)
        exact_vals = tuple(xs)
        v = np.array([float(x) if x is not None else np.inf for x in xs])
        lower = upper = v
    return ExpectedSteps(v, lower, upper, adversary, pol, "policy-iteration+residual-certificate",
                         it, True, tol, ind.start, ind.state_names, exact_vals)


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
    if F.any():
        v, pol, it = _policy_iteration(ind, F, 0.0, outside, maximize=False, sc0=sc0, row0=row0,
                                       max_iter=max_iter)
        # h: the largest expected time spent in F (all adversaries absorb), certified the same way
        h, _, _ = _policy_iteration(ind, F, 1.0, np.zeros(ind.n_states), maximize=True, sc0=sc0,
                                    row0=row0, max_iter=max_iter)
        hp, _ = _residual(ind, h, F, 1.0, maximize=True)
        h_up = h / (1.0 - hp) if hp < 1 else np.full_like(h, np.inf)
        dplus, dminus = _residual(ind, v, F, 0.0, maximize=False)
        lower[F] = np.maximum(0.0, v[F] - dminus * h_up[F])
        upper[F] = np.minimum(1.0, v[F] + dplus * h_up[F])
        gap = float((upper - lower)[F].max())
        if gap > tol:
            raise ConvergenceError(f"certified gap {gap:.3g} exceeds tol={tol:g}", n_iter=it,
                                   gap=gap, tol=tol)
    exact_vals: tuple[Fraction | None, ...] | None = None
    if exact:
        outside_x: list[Fraction | None] = [Fraction(1) if o else Fraction(0) for o in one]
        xs, pol = _exact_pi(ind, F, Fraction(0), outside_x, pol, maximize=False)
        exact_vals = tuple(xs)
        v = np.array([float(x) if x is not None else np.inf for x in xs])
        lower = upper = v
    return ReachProbability(v, lower, upper, "worst", pol, it, True, tol, ind.start,
                            ind.state_names, exact_vals)


def worst_adversary(ind: InducedModel, *, qual: Qualitative | None = None) -> AdversaryPolicy:
    """One concrete adversary that is worst in every sense we report.

    On states reached with probability 1 against every adversary it maximises the expected steps;
    on the rest it minimises the probability of ever reaching the goal, and where that probability
    can be made 0 it keeps the robot out forever.
    """
    q = qual if qual is not None else qualitative(ind)
    es = expected_steps(ind, adversary="worst", qual=q)
    rp = reach_probability(ind, qual=q)
    sc = np.where(q.almost_sure, es.policy.sc_choice, rp.policy.sc_choice)
    pair_fin = q.almost_sure[ind.model.pair_state]
    rows = np.where(pair_fin, es.policy.row_choice, rp.policy.row_choice)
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
