"""Every figure of an induced model in one typed result, each solved once (issue 10 §3, issue 11).

:func:`analyze` computes the qualitative sets, the worst- and best-case expected steps, the
worst-case reach probability (Pmin) and the concrete worst adversary that the time-to-success
distribution and the simulator use.  That adversary is assembled from the two policies already
computed (the steps maximiser where Pmin = 1, the Pmin minimiser elsewhere), so the worst case
and Pmin are solved once each, where calling :func:`~jostle.analysis.expected_steps`,
:func:`~jostle.analysis.reach_probability` and then
:func:`~jostle.analysis.distribution.time_to_success` solves them twice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from jostle._validate import check_nonnegative_int
from jostle.analysis.distribution import TimeToSuccess, _fixed_distribution
from jostle.analysis.expected import (
    AdversaryPolicy,
    ExpectedSteps,
    ReachProbability,
    _combine_worst,
    expected_steps,
    reach_probability,
)
from jostle.analysis.qualitative import Qualitative, qualitative
from jostle.induced import InducedModel

__all__ = ["Analysis", "analyze"]


@dataclass(frozen=True, eq=False)
class Analysis:
    """The figures of one induced model (see :func:`analyze`).

    Attributes
    ----------
    induced : InducedModel
    qual : Qualitative
        The qualitative sets (``sure``, ``almost_sure``, ``positive``, ... and ``category``).
    worst, best : ExpectedSteps
        Expected robot steps against the maximising and the minimising adversary, certified.
    reach : ReachProbability
        Probability of reaching the goal against the worst adversary (Pmin), certified.
    adversary : AdversaryPolicy
        One memoryless adversary worst in every sense reported (as
        :func:`~jostle.analysis.worst_adversary`).
    seconds : float
        Wall-clock time of :func:`analyze` (qualitative sets included).
    """

    induced: InducedModel
    qual: Qualitative
    worst: ExpectedSteps
    best: ExpectedSteps
    reach: ReachProbability
    adversary: AdversaryPolicy
    seconds: float

    @property
    def best_start(self) -> float:
        """Best-case expected steps from the worst start of the knowledge state."""
        return float(self.best.values[self.induced.start].max())

    def time_to_success(self, *, horizon: int | None = None, max_horizon: int = 100_000,
                        tail_tol: float = 1e-9) -> TimeToSuccess:
        """P[T <= k] under :attr:`adversary` from the worst start (as ``time_to_success``).

        Parameters
        ----------
        horizon : int, optional
            Largest k; by default until the mass beyond it is below ``tail_tol``.
        max_horizon : int
        tail_tol : float
        """
        if horizon is not None:
            check_nonnegative_int("horizon", horizon)
        return _fixed_distribution(self.induced, self.adversary, "worst", -1, horizon=horizon,
                                   max_horizon=max_horizon, tail_tol=tail_tol)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: per-state figures, start figures, categories and timing."""
        names = self.induced.state_names
        return {
            "states": {s: {"category": str(self.qual.category[i]),
                           "p_reach_worst": float(self.reach.values[i]),
                           "expected_steps_worst": float(self.worst.values[i]),
                           "expected_steps_best": float(self.best.values[i])}
                       for i, s in enumerate(names)},
            "start": {"p_reach_worst": self.reach.start, "expected_steps_worst": self.worst.start,
                      "expected_steps_best": self.best_start},
            "worst": self.worst.to_dict(), "best": self.best.to_dict(),
            "reach": self.reach.to_dict(), "seconds": self.seconds,
        }

    def __repr__(self) -> str:
        return (f"Analysis({self.induced.n_states} states, worst={self.worst.start:.6g}, "
                f"best={self.best_start:.6g}, p_reach={self.reach.start:.6g})")


def analyze(ind: InducedModel, *, exact: bool = False, tol: float = 1e-9, max_iter: int = 1000,
            qual: Qualitative | None = None, linear_solver: str = "auto",
            relative: bool = False) -> Analysis:
    """Qualitative sets, worst/best expected steps, Pmin and the worst adversary, each once.

    Parameters
    ----------
    ind : InducedModel
    exact : bool
        Exact rational values as well (exact policy iteration; small models).
    tol : float
        Certified tolerance: relative for expected steps, absolute for probabilities (relative
        too with ``relative``).
    max_iter : int
        Policy-iteration limit per solve.
    qual : Qualitative, optional
        Precomputed qualitative sets.
    linear_solver : {"auto", "superlu", "pardiso"}
        As in :func:`~jostle.analysis.expected_steps`.
    relative : bool
        Certify Pmin to ``upper - lower <= tol * lower`` at every state, as
        :func:`~jostle.analysis.reach_probability` with ``relative=True`` (small probabilities
        keep their digits; an absolute gap of 1e-9 says nothing about a value of 1e-12).

    Returns
    -------
    Analysis

    Raises
    ------
    ConvergenceError
        When a certificate misses ``tol`` (the message names the tolerance that would pass).

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> a = analyze(induce(jostle.tasks.three_state(), uniform(jostle.tasks.three_state())))
    >>> a.worst.start, a.best_start, a.reach.start
    (2.0, 2.0, 1.0)
    >>> a.time_to_success(horizon=3).cdf.tolist()
    [0.0, 0.5, 0.75, 0.875]
    """
    t0 = time.perf_counter()
    q = qual if qual is not None else qualitative(ind)
    worst = expected_steps(ind, adversary="worst", exact=exact, tol=tol, max_iter=max_iter,
                           qual=q, linear_solver=linear_solver)
    best = expected_steps(ind, adversary="best", exact=exact, tol=tol, max_iter=max_iter, qual=q,
                          linear_solver=linear_solver)
    reach = reach_probability(ind, exact=exact, tol=tol, max_iter=max_iter, qual=q,
                              relative=relative)
    adv = _combine_worst(ind, q, worst.policy, reach.policy)
    _ = q.category  # every qualitative set, inside the timing
    return Analysis(ind, q, worst, best, reach, adv, time.perf_counter() - t0)

