"""Time to success: P[T <= k] for k = 0..horizon, its mean, variance and quantiles (design §1.6).

Under a *fixed* memoryless adversary the induced model is a Markov chain and T (robot steps to the
goal) has a true distribution: the CDF comes from propagating the start distribution, the mean and
variance from the linear systems ``m1 = 1 + P m1`` and ``m2 = 1 + 2 P m1 + P m2`` on the states
that reach the goal with probability 1 under that adversary.  Under ``adversary="envelope"`` the
curve is the pointwise lower envelope ``min over adversaries of P[T <= k]`` (each k its own
adversary; backward induction ``F_{k+1} = min-Bellman(F_k)``): a bound, not a distribution, and
labelled so.

Long horizons (issue 12 item 7).  The exact CDF costs one sparse product per robot step, so a
chain whose expected time is 10^10 steps cannot be propagated to its tail.  The propagation stops
at a work budget (``max_work`` stored entries processed); beyond that horizon K the survival
``S(K + t) = P[T > K + t]`` is described by a :class:`GeometricTail`, the quasi-stationary decay
``S(K + t) ~ c lambda^t`` of the chain's dominant (Perron) eigenvalue, with certified bounds (see
:func:`geometric_tail`), and quantiles beyond K come with certified intervals
(:meth:`TimeToSuccess.quantile_bounds`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_int, check_memory, check_nonnegative_int, check_real
from jostle.analysis._linalg import factorize, solve_transient
from jostle.analysis._policy import sweep
from jostle.analysis.expected import AdversaryPolicy, expected_steps, worst_adversary
from jostle.analysis.qualitative import Qualitative, attractor, qualitative
from jostle.errors import ParameterError
from jostle.induced import InducedModel

__all__ = ["GeometricTail", "TimeToSuccess", "attractor_chain", "geometric_tail",
           "time_to_success"]

#: Default work budget of the exact propagation: stored matrix entries processed (each robot
#: step costs the transient chain's nnz plus :data:`_STEP_OVERHEAD`).  Measured on the shared
#: 2-core machine: about 1 s of propagation.
MAX_WORK = 400_000_000
#: Per-step overhead of one propagation step (NumPy/SciPy call costs), in entry equivalents.
_STEP_OVERHEAD = 4_000
#: A geometric tail is *consistent* when the mean it implies is within this relative distance of
#: the exact mean (from the linear solve); only then do quantiles beyond the horizon use it.
TAIL_MEAN_RTOL = 1e-2
_EPS = float(np.finfo(np.float64).eps)
#: Probabilities below this are flushed to zero every :data:`_FLUSH_EVERY` propagation steps.
_TINY = 1e-290
_FLUSH_EVERY = 8


@dataclass(frozen=True)
class GeometricTail:
    """The survival beyond the exact horizon K: ``S(K + t) = P[T > K + t]`` for t >= 0.

    Attributes
    ----------
    start : int
        K, the last step of the exact CDF.
    survival : float
        ``S(K)``, exact (the mass beyond the exact curve).
    decay : float
        Estimated ``1 - lambda``, lambda the dominant eigenvalue of the transient chain (the
        quasi-stationary decay rate per robot step).
    decay_bounds : tuple of float
        Certified ``(lo, hi)`` with ``lo <= 1 - rho(Q) <= hi`` (Collatz-Wielandt bounds with a
        rounding margin); ``(0, 1)`` when nothing could be certified.
    log_coef : float
        ``log c`` of the estimate ``S(K + t) ~ min(S(K), c lambda^t)`` (t >= 1); c is the Perron
        mode's coefficient in the decomposition of the distribution at K.
    log_envelope : tuple of float
        Certified ``(log alpha, log beta)``: ``alpha (1 - hi)^t <= S(K + t) <= beta (1 - lo)^t``
        for every t >= 0 (``-inf``/``inf`` when not certified).
    mean_gap : float
        The relative gap between the moments the curve and the estimate imply and the exact
        ones (the larger of the mean's and the second moment's).
    consistent : bool
        ``mean_gap <= TAIL_MEAN_RTOL`` (only then do point quantiles beyond K use the estimate).
    n_iter : int
        Inverse-iteration steps spent on the eigenvectors.
    """

    start: int
    survival: float
    decay: float
    decay_bounds: tuple[float, float]
    log_coef: float
    log_envelope: tuple[float, float]
    mean_gap: float
    consistent: bool
    n_iter: int

    def survival_estimate(self, t: np.ndarray | float) -> np.ndarray:
        """Estimated ``S(K + t)`` (``min(S(K), c lambda^t)``; exactly ``S(K)`` at t = 0)."""
        t = np.asarray(t, dtype=np.float64)
        with np.errstate(over="ignore"):
            est = np.exp(np.minimum(self.log_coef + t * math.log1p(-self.decay), 0.0))
        return np.where(t <= 0, self.survival, np.minimum(self.survival, est))

    def survival_bounds(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Certified ``(lower, upper)`` bounds on ``S(K + t)``."""
        t = np.asarray(t, dtype=np.float64)
        lo_d, hi_d = self.decay_bounds
        la, lb = self.log_envelope
        with np.errstate(over="ignore", invalid="ignore"):
            lower = np.exp(np.minimum(la + t * _log1m(hi_d), 0.0)) if la > -np.inf else 0 * t
            upper = np.exp(np.minimum(lb + t * _log1m(lo_d), 0.0)) if lb < np.inf else 1 + 0 * t
        lower = np.where(t <= 0, self.survival, np.minimum(lower, self.survival))
        upper = np.where(t <= 0, self.survival, np.minimum(upper, self.survival))
        return lower, upper

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"start": self.start, "survival": self.survival, "decay": self.decay,
                "decay_bounds": list(self.decay_bounds), "log_coef": self.log_coef,
                "log_envelope": list(self.log_envelope), "mean_gap": self.mean_gap,
                "consistent": self.consistent, "n_iter": self.n_iter}


def _log1m(x: float) -> float:
    """log(1 - x) for x in [0, 1] (``-inf`` at 1)."""
    return -math.inf if x >= 1.0 else math.log1p(-x)


def _first_below(log_c: float, log_rate: float, log_level: float) -> float:
    """Smallest integer t >= 1 with ``log_c + t log_rate <= log_level`` (``inf`` if none)."""
    if log_c <= log_level:
        return 1.0
    if not log_rate < 0.0:
        return math.inf
    t = math.ceil((log_level - log_c) / log_rate)
    return float(max(t, 1))


@dataclass(frozen=True, eq=False)
class TimeToSuccess:
    """The time-to-success curve from one start state.

    Attributes
    ----------
    cdf : ndarray, shape (horizon + 1,)
        ``cdf[k]`` = P[T <= k] (fixed adversary) or its lower envelope over adversaries; exact.
    kind : {"distribution", "envelope"}
    start_state : str
    mean, variance : float
        Exact moments under the fixed adversary (``inf`` when the goal is missed with positive
        probability); NaN for an envelope.
    adversary : str
    tail_model : GeometricTail or None
        The survival beyond the horizon when the exact curve stopped at the work budget with
        mass left (a fixed adversary with finite mean only).
    reach : float
        P[T < inf] under the fixed adversary (a linear solve; 1 when the mean is finite), NaN
        for an envelope or when not computed.  Quantiles above it are ``inf``.
    """

    cdf: np.ndarray
    kind: str
    start_state: str
    mean: float
    variance: float
    adversary: str
    tail_model: GeometricTail | None = None
    reach: float = float("nan")

    def _never(self, q: float) -> bool:
        """True when the q-quantile is infinite: the goal is reached with probability < q."""
        return bool(self.reach < q - 1e-12)

    @property
    def horizon(self) -> int:
        """Largest k computed exactly."""
        return len(self.cdf) - 1

    @property
    def pmf(self) -> np.ndarray:
        """P[T = k] for k = 0..horizon (differences of the CDF)."""
        return np.diff(self.cdf, prepend=0.0)

    @property
    def tail(self) -> float:
        """Mass beyond the horizon, 1 - cdf[horizon]."""
        return float(1.0 - self.cdf[-1])

    def quantile(self, q: float) -> float:
        """Smallest k with cdf[k] >= q.

        Within the horizon the exact curve answers.  Beyond it, the :attr:`tail_model`'s
        estimate when that model is consistent with the exact mean; otherwise ``inf`` (not
        determined within the horizon: see :meth:`quantile_bounds`).
        """
        q = self._check_q(q)
        hit = np.flatnonzero(self.cdf >= q - 1e-15)
        if len(hit):
            return float(hit[0])
        tm = self.tail_model
        if tm is None or not tm.consistent or q >= 1.0 or self._never(q):
            return float("inf")
        t = _first_below(tm.log_coef, math.log1p(-tm.decay), math.log(1.0 - q + 1e-15))
        lo, hi = self.quantile_bounds(q)
        return float(min(max(tm.start + t, lo), hi))

    def quantile_bounds(self, q: float) -> tuple[float, float]:
        """Certified ``(lo, hi)`` with ``lo <= quantile <= hi`` (equal within the horizon).

        Beyond the horizon K: the intersection of ``[K + 1, inf)``, the interval the tail
        model's certified envelope gives, and Cantelli's one from the exact mean and variance
        (``mu - sigma sqrt((1-q)/q) <= x_q <= mu + sigma sqrt(q/(1-q))``).  An envelope's curve
        is a bound, so there the interval holds for the bounding curve.
        """
        q = self._check_q(q)
        hit = np.flatnonzero(self.cdf >= q - 1e-15)
        if len(hit):
            return float(hit[0]), float(hit[0])
        if self._never(q):
            return math.inf, math.inf
        lo, hi = float(self.horizon + 1), math.inf
        if q >= 1.0:
            return lo, hi
        level = math.log(1.0 - q + 1e-15)
        tm = self.tail_model
        if tm is not None:
            la, lb = tm.log_envelope
            if la > -math.inf:
                # S(K + t) >= alpha (1 - hi_d)^t > 1 - q for t below this: not yet reached
                lo = max(lo, tm.start + _first_below(la, _log1m(tm.decay_bounds[1]), level))
            if lb < math.inf:
                hi = min(hi, tm.start + _first_below(lb, _log1m(tm.decay_bounds[0]), level))
        mu, var = self.mean, self.variance
        if self.kind == "distribution" and math.isfinite(mu) and math.isfinite(var):
            sd = math.sqrt(max(var, 0.0))
            slack = 1e-9 * mu + 1.0  # solve accuracy and the integer grid
            if q > 0.0:
                lo = max(lo, math.floor(mu - sd * math.sqrt((1.0 - q) / q) - slack))
            hi = min(hi, math.ceil(mu + sd * math.sqrt(q / (1.0 - q)) + slack))
        return float(lo), float(max(hi, lo))

    @staticmethod
    def _check_q(q: float) -> float:
        try:
            x = float(q)
        except (TypeError, ValueError):
            raise ParameterError(f"q={q!r}: expected a probability in [0, 1]") from None
        if not 0.0 <= x <= 1.0:
            raise ParameterError(f"q={q!r}: expected a probability in [0, 1]")
        return x

    @property
    def mean_truncated(self) -> float:
        """sum_{k < horizon} (1 - cdf[k]): a lower bound on E[T] that approaches it."""
        return float(np.sum(1.0 - self.cdf[:-1]))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the curve, moments, quartiles and their certified intervals)."""
        return {"kind": self.kind, "adversary": self.adversary, "start_state": self.start_state,
                "horizon": self.horizon, "mean": self.mean, "variance": self.variance,
                "tail": self.tail, "median": self.quantile(0.5), "p95": self.quantile(0.95),
                "median_bounds": list(self.quantile_bounds(0.5)),
                "p95_bounds": list(self.quantile_bounds(0.95)),
                "tail_model": None if self.tail_model is None else self.tail_model.to_dict(),
                "cdf": self.cdf.tolist()}

    def plot(self, **kw: Any) -> Any:
        """Plot the curve (see :func:`jostle.plotting.discrete.plot_time_to_success`)."""
        from jostle.plotting.discrete import plot_time_to_success

        return plot_time_to_success(self, **kw)


def _check_budget(max_horizon: int, tail_tol: float, max_work: int) -> None:
    check_nonnegative_int("max_horizon", max_horizon)
    check_real("tail_tol", tail_tol, positive=True, maximum=1.0)
    check_int("max_work", max_work, minimum=1)


def time_to_success(
    ind: InducedModel,
    *,
    horizon: int | None = None,
    adversary: str | AdversaryPolicy = "worst",
    start: str | None = None,
    qual: Qualitative | None = None,
    max_horizon: int = 100_000,
    tail_tol: float = 1e-9,
    max_work: int = MAX_WORK,
) -> TimeToSuccess:
    """P[success within k robot steps] for k = 0..horizon.

    Parameters
    ----------
    ind : InducedModel
    horizon : int, optional
        Largest k; by default the curve is extended until the mass beyond it is below
        ``tail_tol``, or ``max_horizon`` is reached, or the work budget ``max_work`` is spent
        (then, under a fixed adversary with finite mean, the result carries a
        :class:`GeometricTail` for the mass beyond).
    adversary : {"worst", "envelope"} or AdversaryPolicy
        ``"worst"``: the fixed adversary that maximises expected steps (and minimises reach
        probability where that is below 1); ``"envelope"``: the pointwise worst case over
        adversaries; or any memoryless adversary.
    start : str, optional
        Start state; by default the worst start of the knowledge state (largest expected steps).
    qual : Qualitative, optional
        Precomputed qualitative sets.
    max_horizon : int
        Largest horizon of the default extension.
    tail_tol : float
        Mass beyond the horizon at which the default extension stops, in (0, 1].
    max_work : int
        Work budget of the default extension, in stored matrix entries processed (one robot
        step costs the transient chain's nonzeros plus a fixed overhead).  An explicit
        ``horizon`` may use at most 50 times this budget.

    Returns
    -------
    TimeToSuccess

    Raises
    ------
    ParameterError
        On a bad option, or an explicit ``horizon`` beyond 50 ``max_work`` or the memory.

    Notes
    -----
    Stopping rule of the default extension: stop at the first k with ``1 - cdf[k] <=
    tail_tol``, or at ``k = min(max_horizon, max_work // cost_per_step)``.  In the second case
    (fixed adversary, finite mean) the tail beyond k is :func:`geometric_tail`'s model, whose
    error bound is its certified envelope.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> t = jostle.tasks.three_state()
    >>> r = time_to_success(induce(t, uniform(t)), horizon=3)
    >>> r.cdf.tolist(), r.mean, r.variance
    ([0.0, 0.5, 0.75, 0.875], 2.0, 2.0)
    """
    if horizon is not None:
        check_nonnegative_int("horizon", horizon)
    _check_budget(max_horizon, tail_tol, max_work)
    q = qual if qual is not None else qualitative(ind)
    names = ind.state_names
    if start is not None:
        if start not in names:
            raise ParameterError(f"start={start!r}: not a state of task {ind.task.name!r}")
        s0 = names.index(start)
    else:
        s0 = -1
    goal = ind.goal.astype(np.float64)
    if isinstance(adversary, str) and adversary == "envelope":
        if s0 < 0:
            # worst start: the one with the largest worst-case expected steps, ties by index
            es = expected_steps(ind, qual=q)
            idx = np.flatnonzero(ind.start)
            s0 = int(idx[np.argmax(es.values[idx])])
        cost = ind.model.rows.nnz + ind.n_states + _STEP_OVERHEAD
        kmax = _steps_allowed(horizon, max_horizon, max_work, cost)
        f = goal.copy()
        out = [f[s0]]
        for _ in range(kmax):
            f = np.where(ind.goal, 1.0, sweep(ind, f, maximize=False))
            out.append(f[s0])
            if horizon is None and 1.0 - out[-1] <= tail_tol:
                break
        return TimeToSuccess(np.array(out), "envelope", names[s0], float("nan"), float("nan"),
                             "envelope")
    if isinstance(adversary, str):
        if adversary != "worst":
            raise ParameterError(
                f"adversary={adversary!r}: expected 'worst', 'envelope' or an AdversaryPolicy")
        pol = worst_adversary(ind, qual=q)
        label = "worst"
    else:
        pol = adversary
        label = "given"
    return _fixed_distribution(ind, pol, label, s0, horizon=horizon, max_horizon=max_horizon,
                               tail_tol=tail_tol, max_work=max_work)


def _steps_allowed(horizon: int | None, max_horizon: int, max_work: int, cost: int) -> int:
    """Number of propagation steps: the horizon asked for, or the default extension's cap."""
    if horizon is None:
        return int(min(max_horizon, max(max_work // cost, 1)))
    if horizon * cost > 50 * max_work:
        raise ParameterError(
            f"horizon={horizon}: would process about {horizon * cost:.3g} matrix entries "
            f"(limit 50 * max_work = {50 * max_work:.3g}); ask for a smaller horizon (the "
            "default extension adds a certified geometric tail)")
    check_memory(f"horizon={horizon}", 8.0 * (horizon + 1))
    return horizon


def _fixed_distribution(ind: InducedModel, pol: AdversaryPolicy, label: str, s0: int, *,
                        horizon: int | None, max_horizon: int, tail_tol: float,
                        max_work: int = MAX_WORK) -> TimeToSuccess:
    """The time-to-success distribution under the fixed adversary ``pol`` (``s0 < 0``: worst start)."""
    _check_budget(max_horizon, tail_tol, max_work)
    names = ind.state_names
    P = pol.chain(ind)
    # moments under the fixed chain
    n = ind.n_states
    Pc = sp.csr_array(P)
    reach_all = attractor_chain(Pc, ind.goal)
    F = reach_all & ~ind.goal
    lu: dict[str, Any] = {}  # one factorisation for both moments
    m1 = solve_transient(Pc, F, np.ones(n), np.where(ind.goal, 0.0, np.inf), cache=lu)
    m1 = np.where(reach_all, m1, np.inf)
    m2 = solve_transient(Pc, F, 1.0 + 2.0 * (Pc @ np.where(np.isfinite(m1), m1, 0.0)),
                         np.where(ind.goal, 0.0, np.inf), cache=lu)
    if s0 < 0:
        idx = np.flatnonzero(ind.start)
        s0 = int(idx[np.argmax(m1[idx])])
    mean = float(m1[s0])
    var = float(m2[s0] - m1[s0] ** 2) if np.isfinite(mean) else float("inf")
    var = max(var, 0.0)
    if np.isfinite(mean):
        reach = 1.0
    else:  # P[reach] = x with x = P x on the states that reach the goal with positive probability
        pos = _positive(Pc, ind.goal)
        x = solve_transient(Pc, pos & ~ind.goal, np.zeros(n), ind.goal.astype(np.float64))
        reach = float(min(max(x[s0], 0.0), 1.0)) if pos[s0] else 0.0
    if ind.goal[s0]:
        return TimeToSuccess(np.array([1.0]) if horizon is None else np.ones(horizon + 1),
                             "distribution", names[s0], mean, var, label, reach=1.0)
    # forward propagation of the start distribution on the transient states reachable from s0
    sub = _reachable(Pc, s0) & ~ind.goal
    idx = np.flatnonzero(sub)
    Psub = Pc[idx]
    Q = sp.csr_array(Psub[:, idx])
    QT = sp.csr_array(Q.T)
    r = np.asarray(Psub @ ind.goal.astype(np.float64))  # one-step absorption probabilities
    r_at = np.flatnonzero(r)  # the states one step from the goal
    r_val = r[r_at]
    d = np.zeros(len(idx))
    d[np.searchsorted(idx, s0)] = 1.0
    cost = QT.nnz + len(idx) + _STEP_OVERHEAD
    kmax = _steps_allowed(horizon, max_horizon, max_work, cost)
    out = np.empty(kmax + 1)
    out[0] = 0.0
    absorbed = 0.0
    k = 0
    while k < kmax:
        absorbed += float(r_val @ d[r_at])
        d = QT @ d
        k += 1
        out[k] = min(absorbed, 1.0)
        if k % _FLUSH_EVERY == 0:
            # subnormal products make the sparse product ~100x slower (measured: 5 of 8 s on a
            # 10^5-state walk); each flush drops at most len(d) * _TINY of mass
            d[d < _TINY] = 0.0
        if horizon is None and 1.0 - absorbed <= tail_tol:
            break
    cdf = out[:k + 1].copy()
    tail_model = None
    if horizon is None and 1.0 - absorbed > tail_tol and np.isfinite(mean):
        surv = 1.0 - cdf[:-1]
        kk = np.arange(len(surv), dtype=np.float64)
        tail_model = geometric_tail(Q, d, start=k, survival=float(1.0 - cdf[-1]), mean=mean,
                                    mean_truncated=float(np.sum(surv)),
                                    second=var + mean * mean,
                                    second_truncated=float(np.sum((2 * kk + 1) * surv)))
    return TimeToSuccess(cdf, "distribution", names[s0], mean, var, label, tail_model, reach)


def _rel_gap(a: float, b: float) -> float:
    """``|a - b| / b`` (``inf`` when undefined)."""
    g = abs(a - b) / b if b > 0 else math.inf
    return g if math.isfinite(g) else math.inf


def geometric_tail(Q: Any, d: np.ndarray, *, start: int, survival: float, mean: float,
                   mean_truncated: float, second: float | None = None,
                   second_truncated: float | None = None, rtol: float = 1e-6,
                   max_iter: int = 60) -> GeometricTail:
    """The quasi-stationary model of ``S(K + t) = d Q^t 1`` with its certificate.

    Parameters
    ----------
    Q : sparse array, shape (m, m)
        The chain among the transient states (every one reaching the goal with probability 1).
    d : ndarray, shape (m,)
        The (sub-)distribution at step K = ``start`` on those states.
    start : int
        K.
    survival : float
        ``S(K)`` (exactly ``1 - cdf[K]``).
    mean, mean_truncated : float
        The exact mean E[T] and ``sum_{k < K} S(k)``, for the consistency check.
    second, second_truncated : float, optional
        The exact E[T^2] and ``sum_{k < K} (2k + 1) S(k)``, checked likewise when given.
    rtol : float
        Inverse iteration stops when the certified bounds on ``1 - rho(Q)`` are within ``rtol``
        of each other, relatively, or within four times the rounding margin (no further
        progress is possible), or when the width has not halved in five steps (slow
        convergence), or after ``max_iter`` steps; the bounds are certified in every case.
    max_iter : int
        Limit of inverse-iteration steps.

    Returns
    -------
    GeometricTail

    Notes
    -----
    Inverse iteration ``v <- (I - Q)^{-1} v`` from ``v = 1`` (and ``w <- (I - Q)^{-T} w`` for
    the left vector) converges to the Perron pair at the rate ``(1 - lambda_1)/(1 - lambda_2)``
    per step; ``(I - Q)^{-1} >= I`` elementwise keeps ``v >= 1 > 0`` before scaling.

    Certificate (rigorous up to the rounding margin added, ``(nnz_i + 2) eps`` per row): for
    ``v > 0``, ``lo <= (v - Q v)_i / v_i <= hi`` for every i gives ``(1 - hi) v <= Q v <= (1 -
    lo) v``, hence ``1 - hi <= rho(Q) <= 1 - lo`` (Collatz-Wielandt) and, Q being nonnegative,
    ``(1 - hi)^t v <= Q^t v <= (1 - lo)^t v``.  With ``v_min 1 <= v <= v_max 1``::

        (d . v / v_max) (1 - hi)^t  <=  S(K + t)  <=  (d . v / v_min) (1 - lo)^t .

    The envelope is tight when v is flat on the states d charges; it is wide (but still true)
    on chains whose Perron vector is graded (a walk drifting to the goal), where the Perron mode
    shows only far in the tail.  The estimate is ``S(K + t) ~ min(S(K), c lambda^t)`` with
    ``c = (d . v)/(w . v)`` (w normalised to sum 1) and ``lambda`` the Rayleigh quotient
    ``w Q v / w v``: the Perron mode's share of d.  It is checked against the exact mean: the
    mean it implies, ``sum_{k<K} S(k) + sum_{t>=0} S(K + t)``, must be within
    :data:`TAIL_MEAN_RTOL` of E[T] (and the second moment ``sum_k (2k + 1) S(k)`` within it of
    E[T^2] when given), else the model is flagged ``consistent=False``.  ``mean_gap`` is the
    larger relative gap.
    """
    Q = sp.csr_array(Q)
    m = Q.shape[0]
    A = sp.csc_array(sp.eye_array(m, format="csc") - Q)
    Aabs_nnz = np.diff(Q.indptr).astype(np.float64) + 2.0  # per-row terms in (v - Qv)_i
    lu = factorize(A)
    luT = factorize(sp.csc_array(A.T))
    v = np.ones(m)
    w = np.full(m, 1.0 / m)
    lo_d, hi_d = 0.0, 1.0
    widths: list[float] = []
    n_iter = 0
    for n_iter in range(1, max_iter + 1):  # noqa: B007 - n_iter reported
        with np.errstate(all="ignore"):
            v = lu.solve(v)
            v = v / np.max(v)
            w = luT.solve(w)
            w = np.clip(w, 0.0, None)
            w = w / np.sum(w)
        if not (np.all(np.isfinite(v)) and np.all(v > 0)):
            lo_d, hi_d = 0.0, 1.0
            break
        Qv = Q @ v
        g = v - Qv
        margin = Aabs_nnz * _EPS * (v + Qv) * 1.01
        with np.errstate(all="ignore"):
            lo_d = max(float(np.min((g - margin) / v)), 0.0)
            hi_d = min(float(np.max((g + margin) / v)), 1.0)
            floor = 4.0 * float(np.max(margin / v))  # below this the rounding margin rules
        widths.append(hi_d - lo_d)
        if hi_d - lo_d <= max(rtol * lo_d, floor):
            break
        if len(widths) > 10 and widths[-1] > 0.5 * widths[-6]:
            break  # slow convergence (a graded Perron vector): keep the bounds reached
    cert = np.all(np.isfinite(v)) and np.all(v > 0) and lo_d <= hi_d
    dv = float(d @ v) if cert else float("nan")
    if cert and dv > 0:
        vmin, vmax = float(v.min()), float(v.max())
        log_env = (math.log(dv * (1 - 1e-12) / vmax), math.log(dv * (1 + 1e-12) / vmin))
    else:
        lo_d, hi_d = 0.0, 1.0
        log_env = (-math.inf, math.inf)
    wv = float(w @ v) if cert else float("nan")
    if cert and wv > 0 and dv > 0:
        decay = float((w @ (v - Q @ v)) / wv)
        decay = min(max(decay, lo_d), hi_d)
        log_c = math.log(dv) - math.log(wv)
    else:
        decay, log_c = (lo_d + hi_d) / 2, math.inf
    # the moments the model implies: S(K + t) = min(S(K), c lambda^t) for t >= 1
    log_rate = _log1m(decay)
    K = float(start)
    if survival <= 0:
        tail1 = tail2 = 0.0
    elif not (math.isfinite(log_c) and log_rate < 0):
        tail1 = tail2 = math.inf
    else:
        t0 = _first_below(log_c, log_rate, math.log(survival))  # first t >= 1 below S(K)
        lam = math.exp(log_rate)
        one_m = -math.expm1(log_rate)
        head = math.exp(log_c + t0 * log_rate)  # c lambda^t0
        geo0 = head / one_m  # sum_{t >= t0} c lambda^t
        geo1 = head * (t0 * one_m + lam) / one_m**2  # sum_{t >= t0} t c lambda^t
        tail1 = survival * t0 + geo0
        tail2 = survival * t0 * (2 * K + t0) + (2 * K + 1) * geo0 + 2 * geo1
    gap = _rel_gap(mean_truncated + tail1, mean)
    if second_truncated is not None and second is not None:
        gap = max(gap, _rel_gap(second_truncated + tail2, second))
    return GeometricTail(int(start), float(survival), float(decay), (float(lo_d), float(hi_d)),
                         float(log_c), (float(log_env[0]), float(log_env[1])), float(gap),
                         bool(gap <= TAIL_MEAN_RTOL), int(n_iter))


def _reachable(P: sp.csr_array, s0: int) -> np.ndarray:
    """States reachable from ``s0`` in the chain ``P`` (``s0`` included)."""
    from scipy.sparse.csgraph import breadth_first_order

    G = sp.csr_array((np.ones(P.nnz), P.indices, P.indptr), shape=P.shape)
    order = breadth_first_order(G, s0, directed=True, return_predecessors=False)
    out = np.zeros(P.shape[0], dtype=bool)
    out[order] = True
    return out


def _reach_back(AT: sp.csr_array, sources: np.ndarray) -> np.ndarray:
    """States from which a state of ``sources`` is reachable, given the transposed graph AT."""
    from scipy.sparse.csgraph import breadth_first_order

    n = len(sources)
    src = np.flatnonzero(sources)
    out = np.zeros(n, dtype=bool)
    if len(src) == 0:
        return out
    C = AT.tocoo()
    rows = np.concatenate([C.row, np.full(len(src), n)])
    cols = np.concatenate([C.col, src])
    G = sp.csr_array((np.ones(len(rows)), (rows, cols)), shape=(n + 1, n + 1))
    order = breadth_first_order(G, n, directed=True, return_predecessors=False)
    out[order[order < n]] = True
    return out


def _transposed_graph(P: sp.csr_array, goal: np.ndarray) -> sp.csr_array:
    """The transposed graph of ``P`` without the edges out of goal states."""
    keep = ~goal[np.repeat(np.arange(P.shape[0]), np.diff(P.indptr))]
    C = P.tocoo()
    return sp.csr_array((np.ones(int(keep.sum())), (C.col[keep], C.row[keep])), shape=P.shape)


def _positive(P: sp.csr_array, goal: np.ndarray) -> np.ndarray:
    """States of a Markov chain reaching ``goal`` with positive probability (goal included)."""
    goal = np.asarray(goal, dtype=bool)
    return _reach_back(_transposed_graph(sp.csr_array(P), goal), goal) | goal


def attractor_chain(P: sp.csr_array, goal: np.ndarray) -> np.ndarray:
    """States of a Markov chain reaching ``goal`` with probability 1 (graph computation).

    Two breadth-first searches on the transposed graph (linear in the entries): the states with
    a positive-probability path to the goal, then those that cannot reach a state without one
    while avoiding the goal.
    """
    goal = np.asarray(goal, dtype=bool)
    AT = _transposed_graph(sp.csr_array(P), goal)
    pos = _reach_back(AT, goal) | goal
    bad = _reach_back(AT, ~pos)
    return ~bad | goal


_ = attractor
