"""Time to success on interval models: the worst- and best-case CDF of the robot steps (issue 17).

For a horizon ``t`` the adversary of an :class:`~jostle.analysis.interval.IntervalModel` (sensor
choices, rows, and a distribution inside every row's set, all chosen at every visit) minimises
(``"worst"``) or maximises (``"best"``) the probability ``P[T <= t]`` of reaching the goal within
``t`` robot steps.  Step-bounded reachability is a backward recursion,

``F_0 = 1_goal``,  ``F_{t+1}(x) = 1`` on the goal, else ``ext_sc W ext_rows ext_{p in set} p . F_t``,

whose inner problem is solved exactly per row by sorting (the same operator as
:func:`jostle.analysis.interval.interval_reach_probability`).  Each ``t`` has its own optimal
adversary, so the curve ``t -> F_t(x0)`` is the pointwise envelope over adversaries: a bound on
every adversary's CDF (below for ``"worst"``, above for ``"best"``), not itself the CDF of one
adversary, and labelled ``kind="envelope"`` as in :func:`jostle.analysis.distribution.time_to_success`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._validate import check_choice, check_nonnegative_int
from jostle.analysis.interval import (
    IntervalModel,
    IntervalQualitative,
    _sweep,
    interval_expected_steps,
    interval_qualitative,
    interval_reach_probability,
)
from jostle.errors import ParameterError

__all__ = ["MAX_WORK", "IntervalTimeToSuccess", "interval_time_to_success"]

#: Default work budget of the default horizon, in set entries processed (one robot step costs
#: the sets' ``nnz``).  An interval step sorts and costs about 10x a point step per entry
#: (measured: 3 ms for 2·10^5 entries), so this is a tenth of
#: :data:`jostle.analysis.distribution.MAX_WORK`: about half a second per envelope.
MAX_WORK = 40_000_000


@dataclass(frozen=True, eq=False)
class IntervalTimeToSuccess:
    """The worst- or best-case time-to-success envelope from one start state.

    Attributes
    ----------
    cdf : ndarray of float, shape (horizon + 1,)
        ``cdf[t]``: the smallest (``"worst"``) or largest (``"best"``) probability over the
        ambiguity sets' adversaries of reaching the goal within ``t`` robot steps.
    adversary : {"worst", "best"}
    start_state : str
    expected_steps : float
        The certified worst- or best-case expected steps from the start
        (:func:`~jostle.analysis.interval.interval_expected_steps`), ``inf`` when not finite.
    limit : float
        An upper bound on the value ``cdf[t]`` tends to as ``t`` grows: the worst case's Pmin
        (upper end of its certified bracket), 1 for the best case.
    kind : str
        ``"envelope"``: a pointwise bound over adversaries, not one adversary's distribution.
    stopped : str
        Why the curve ends: ``"horizon"`` (the one asked for), ``"limit"`` (within ``tail_tol``
        of ``limit``), ``"fixed point"`` (constant from there), ``"max_horizon"`` or
        ``"work budget"`` (the default horizon cut short: the curve is incomplete).
    """

    cdf: np.ndarray
    adversary: str
    start_state: str
    expected_steps: float
    limit: float
    kind: str = "envelope"
    stopped: str = "horizon"

    @property
    def horizon(self) -> int:
        """Largest t computed."""
        return len(self.cdf) - 1

    @property
    def pmf(self) -> np.ndarray:
        """Differences of the envelope (not a probability mass function of one adversary)."""
        return np.diff(self.cdf, prepend=0.0)

    @property
    def tail(self) -> float:
        """``1 - cdf[horizon]``."""
        return float(1.0 - self.cdf[-1])

    def quantile(self, q: float) -> float:
        """Smallest t with ``cdf[t] >= q``; ``inf`` when not reached within the horizon.

        Parameters
        ----------
        q : float
            A probability in [0, 1].

        Returns
        -------
        float

        Raises
        ------
        ParameterError
            When ``q`` is not in [0, 1].
        """
        if not 0.0 <= q <= 1.0:
            raise ParameterError(f"q={q!r}: expected a probability in [0, 1]")
        hit = np.flatnonzero(self.cdf >= q - 1e-15)
        return float(hit[0]) if len(hit) else float("inf")

    def horizon_for(self, eps: float) -> float:
        """Smallest t with ``cdf[t] >= 1 - eps`` (``inf`` when not reached within the horizon).

        Parameters
        ----------
        eps : float
            A probability in [0, 1].

        Returns
        -------
        float
        """
        if not 0.0 <= eps <= 1.0:
            raise ParameterError(f"eps={eps!r}: expected a probability in [0, 1]")
        return self.quantile(1.0 - eps)

    @property
    def mean_truncated(self) -> float:
        """``sum_{t < horizon} (1 - cdf[t])``.

        For ``"worst"`` it grows, as the horizon does, to a bound at least the worst-case
        expected steps (the envelope lies below every adversary's CDF); for ``"best"`` it stays
        at most the best-case expected steps.
        """
        return float(np.sum(1.0 - self.cdf[:-1]))

    def to_dict(self, *, curve: bool = True, eps: float = 1e-6) -> dict[str, Any]:
        """JSON-ready summary: quantiles (median, 90%, 95%, 99%), the start, the curve.

        Parameters
        ----------
        curve : bool
            Include ``cdf`` (the whole curve).
        eps : float
            ``horizon_eps`` is :meth:`horizon_for` ``(eps)``.

        Returns
        -------
        dict
        """
        out = {"kind": self.kind, "adversary": self.adversary, "start_state": self.start_state,
               "horizon": self.horizon, "expected_steps": self.expected_steps,
               "limit": self.limit, "stopped": self.stopped, "tail": self.tail,
               "median": self.quantile(0.5),
               "p90": self.quantile(0.9), "p95": self.quantile(0.95),
               "p99": self.quantile(0.99), "eps": eps, "horizon_eps": self.horizon_for(eps)}
        if curve:
            out["cdf"] = self.cdf.tolist()
        return out

    def describe(self, *, eps: float = 1e-6) -> str:
        """One line: the quantiles and the horizon where the envelope reaches ``1 - eps``.

        Parameters
        ----------
        eps : float

        Returns
        -------
        str
        """
        def f(x: float) -> str:
            return "inf" if not np.isfinite(x) else f"{x:.10g}"

        bound = "at least" if self.adversary == "worst" else "at most"
        return (f"{self.adversary}-case time to success over the sets from {self.start_state} "
                f"(P[T <= t] is {bound} this envelope for every adversary): median "
                f"{f(self.quantile(0.5))}, 90% {f(self.quantile(0.9))}, 99% "
                f"{f(self.quantile(0.99))} steps; P[T <= t] >= 1 - {eps:g} from t = "
                f"{f(self.horizon_for(eps))} (horizon {self.horizon}, mass beyond {self.tail:.2g})")


def interval_time_to_success(
    im: IntervalModel,
    *,
    adversary: str = "worst",
    horizon: int | None = None,
    start: str | None = None,
    qual: IntervalQualitative | None = None,
    max_horizon: int = 100_000,
    tail_tol: float = 1e-9,
    max_work: int = MAX_WORK,
) -> IntervalTimeToSuccess:
    """Worst- or best-case probability of success within t robot steps, t = 0..horizon.

    Parameters
    ----------
    im : IntervalModel
    adversary : {"worst", "best"}
        The adversary minimises (``"worst"``) or maximises (``"best"``) ``P[T <= t]``, for each
        t separately.
    horizon : int, optional
        Largest t.  By default the curve is extended until it is within ``tail_tol`` of its
        limit (1 where the goal is reached with probability 1 under this quantifier, else the
        worst case's certified Pmin), or stops changing, or reaches ``max_horizon``.
    start : str, optional
        Start state; by default the start state with the largest expected steps under the same
        quantifier (the adversary picks the start, as in
        :func:`jostle.analysis.distribution.time_to_success`; ties to the first).
    qual : IntervalQualitative, optional
        Precomputed qualitative sets.
    max_horizon : int
        Limit on the default horizon.
    tail_tol : float
        Default-horizon stopping distance to the limit.
    max_work : int
        Work budget of the default horizon, in set entries processed (each step costs the
        sets' ``nnz``); the curve then ends with ``stopped="work budget"``.  Not applied to an
        explicit ``horizon``.

    Returns
    -------
    IntervalTimeToSuccess

    Raises
    ------
    ParameterError
        On an unknown start state, a negative horizon, or ``"best"`` without a horizon from a
        start whose best-case probability of success is below 1 (its limit is not computed).

    Notes
    -----
    ``F_{t+1} = T F_t`` with ``T`` the zero-cost Bellman operator of the interval model (sensor
    choice, row and member of the set extremal per state, the member found by sorting the row's
    successors by ``F_t``), ``F = 1`` on the goal.  ``F_t`` is non-decreasing in ``t`` and, for
    ``"worst"``, at most Pmin (each adversary's ``P[T <= t] <= P[T < inf]``), which is the
    default horizon's stopping limit.  With point intervals ``[p, p]`` the recursion is the
    point model's envelope (:func:`jostle.analysis.distribution.time_to_success` with
    ``adversary="envelope"``), and without adversary choices that model's distribution.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> from jostle.model.ambiguity import IntervalSet
    >>> task = jostle.tasks.three_state()
    >>> ind = induce(task, uniform(task))
    >>> m = ind.model
    >>> im = IntervalModel(ind, IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob))
    >>> interval_time_to_success(im, horizon=3).cdf.tolist()
    [0.0, 0.5, 0.75, 0.875]
    """
    adversary = check_choice("adversary", adversary, ("worst", "best"))
    if horizon is not None:
        check_nonnegative_int("horizon", horizon)
    check_nonnegative_int("max_horizon", max_horizon)
    check_nonnegative_int("max_work", max_work)
    maximize = adversary == "best"
    q = qual if qual is not None else interval_qualitative(im)
    names = im.induced.state_names
    es = interval_expected_steps(im, adversary=adversary, qual=q)
    if start is not None:
        if start not in names:
            raise ParameterError(f"start={start!r}: not a state of task {im.induced.task.name!r}")
        s0 = names.index(start)
    else:
        idx = np.flatnonzero(im.induced.start)
        s0 = int(idx[np.argmax(es.values[idx])])
    goal = im.goal
    if adversary == "worst":
        if q.almost_sure[s0]:
            limit = 1.0
        elif q.avoidable[s0]:
            limit = 0.0
        else:
            limit = float(interval_reach_probability(im, qual=q).upper[s0])
    else:
        if not q.possible[s0]:
            limit = 0.0
        elif q.almost_sure_some[s0]:
            limit = 1.0
        elif horizon is None:
            raise ParameterError(
                f"start {names[s0]!r} reaches the goal with best-case probability below 1; "
                "expected an explicit horizon")
        else:
            limit = 1.0
    f = goal.astype(np.float64)
    out = [float(f[s0])]
    stopped = "horizon"
    if horizon is not None:
        kmax = horizon
    else:
        by_work = max_work // max(1, im.ambiguity.nnz)
        kmax = min(max_horizon, by_work)
        stopped = "work budget" if by_work < max_horizon else "max_horizon"
    for _ in range(kmax):
        if horizon is None and limit - out[-1] <= tail_tol:
            stopped = "limit"
            break
        nf = _sweep(im, f, maximize=maximize, cost=0.0)
        nf[goal] = 1.0
        np.clip(nf, 0.0, 1.0, out=nf)
        if horizon is None and np.array_equal(nf, f):
            stopped = "fixed point"  # the curve is constant from here
            break
        f = nf
        out.append(float(f[s0]))
    else:
        if horizon is None and limit - out[-1] <= tail_tol:
            stopped = "limit"
    return IntervalTimeToSuccess(np.array(out), adversary, names[s0], float(es.values[s0]), limit,
                                 stopped=stopped)
