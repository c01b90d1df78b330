"""The ring-learning study: bands from N runs and their coverage (entry: :mod:`jostle.learn.plane`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_seed_sequence
from jostle._validate import check_int, check_real
from jostle.continuous.plane.model import FeedbackLoop
from jostle.errors import ParameterError
from jostle.learn.confidence import BOUNDS, LearnedTask, learn_task
from jostle.learn.plane_runs import RingRuns, ring_runs, simulate_learned_chain
from jostle.learn.plane_steps import DEFAULT_EDGES, DEFAULT_GOAL_RADIUS, DEFAULT_START, THESIS_RUNS

__all__ = [
    "RingBand",
    "RingCoverage",
    "RingLearningStudy",
    "ring_coverage",
    "ring_learning_study",
]


@dataclass(frozen=True)
class RingBand:
    """Expected steps from the start ring from N runs: the point estimate and the band.

    Attributes
    ----------
    n_runs : int
    steps_logged : int
        Transitions logged (the sample the confidence sets are built from).
    point, lower, upper : float
        The learned chain's expected steps from the start ring: empirical, certified best case
        over the confidence sets, certified worst case.
    runs_mean : float
        The same runs' mean steps (equal to ``point`` when no run is censored).
    runs_ci95 : tuple of float
        Its normal 95% interval.
    n_censored : int
    """

    n_runs: int
    steps_logged: int
    point: float
    lower: float
    upper: float
    runs_mean: float
    runs_ci95: tuple[float, float]
    n_censored: int

    @property
    def width(self) -> float:
        """``upper - lower``."""
        return self.upper - self.lower

    @property
    def sim_mean(self) -> float:
        """Alias of :attr:`runs_mean` for the band plots shared with the peg study."""
        return self.runs_mean

    def covers(self, value: float) -> bool:
        """Whether ``lower <= value <= upper``."""
        return bool(self.lower <= value <= self.upper)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, ``"inf"`` for infinite ends."""
        def f(x: float) -> float | str:
            return x if math.isfinite(x) else "inf"
        return {"n_runs": self.n_runs, "steps_logged": self.steps_logged, "point": f(self.point),
                "lower": f(self.lower), "upper": f(self.upper), "runs_mean": self.runs_mean,
                "runs_ci95": list(self.runs_ci95), "n_censored": self.n_censored}


def _band(runs: RingRuns, *, confidence: float, bound: str, support: str) -> RingBand:
    lt = learn_task(runs.counts, ["r0"], confidence=confidence, bound=bound, support=support,
                    name="plane-rings")
    b = lt.expected_steps()
    return RingBand(runs.n_runs, runs.counts.n_steps, b.point, b.lower, b.upper, runs.mean,
                    runs.ci95, int(runs.result.n_censored))


@dataclass(frozen=True)
class RingLearningStudy:
    """Bands for several N, and a large independent batch as the loop's true mean.

    Attributes
    ----------
    bands : dict of str to tuple of RingBand
        Per bound name, one band per N (the same runs for every bound).
    confidence : float
    support : str
        Outcomes of the confidence sets (:func:`~jostle.learn.confidence.learn_task`).
    loop : FeedbackLoop
    start : float
    edges : tuple of float
        All ring edges, the goal radius first.
    reference_runs : int
    reference_mean : float
        Mean steps of an independent batch of ``reference_runs`` runs: the loop's true mean
        within ``reference_ci95``.
    reference_ci95 : tuple of float
    reference_censored : int
    entropy : int or None
        Root seed entropy.
    """

    bands: dict[str, tuple[RingBand, ...]]
    confidence: float
    support: str
    loop: FeedbackLoop
    start: float
    edges: tuple[float, ...]
    reference_runs: int
    reference_mean: float
    reference_ci95: tuple[float, float]
    reference_censored: int
    entropy: int | None = None

    @property
    def ns(self) -> tuple[int, ...]:
        """The numbers of runs, in order."""
        return tuple(b.n_runs for b in next(iter(self.bands.values())))

    def coverage(self, bound: str) -> tuple[bool, ...]:
        """Per N, whether the ``bound`` band contains the reference (true) mean."""
        return tuple(b.covers(self.reference_mean) for b in self.bands[bound])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"confidence": self.confidence, "support": self.support,
                "loop": self.loop.to_dict(), "start": self.start, "edges": list(self.edges),
                "entropy": self.entropy,
                "reference": {"runs": self.reference_runs, "mean": self.reference_mean,
                              "ci95": list(self.reference_ci95),
                              "censored": self.reference_censored},
                "bands": {k: [b.to_dict() for b in v] for k, v in self.bands.items()},
                "covers_reference": {k: list(self.coverage(k)) for k in self.bands}}


def ring_learning_study(ns: Sequence[int] = (THESIS_RUNS, 100, 1000, 10_000), *,
                        loop: FeedbackLoop | None = None, start: float = DEFAULT_START,
                        edges: Sequence[float] = DEFAULT_EDGES, confidence: float = 0.95,
                        bounds: Sequence[str] = BOUNDS, support: str = "states",
                        reference_runs: int = 10_000, horizon: int = 100_000,
                        rng: RNGLike = None) -> RingLearningStudy:
    """Learn the loop's ring chain from N runs for each N in ``ns``; band its expected steps.

    Parameters
    ----------
    ns : sequence of int
        Numbers of runs, each an independent batch.
    loop : FeedbackLoop, optional
        Default ``FeedbackLoop(goal_radius=DEFAULT_GOAL_RADIUS)`` (the thesis's errors, the
        calibrated step).
    start : float
        Start distance.
    edges : sequence of float
        Outer ring edges (default :data:`DEFAULT_EDGES`).
    confidence : float
        ``1 - delta`` of the confidence sets.
    bounds : sequence of {"weissman", "clopper-pearson"}
        Bounds applied to the same runs.
    support : {"states", "observed"}
        Outcomes of each set (:func:`~jostle.learn.confidence.learn_task`).
    reference_runs : int
        Size of an independent batch whose mean steps stand for the loop's true mean.
    horizon : int
        Step limit per run.
    rng : Generator, SeedSequence, int or None
        Batch ``i`` (and the reference, last) runs on child ``i`` of the root SeedSequence.

    Returns
    -------
    RingLearningStudy

    Raises
    ------
    ParameterError
        On an empty ``ns`` or a non-positive number of runs.

    Examples
    --------
    >>> st = ring_learning_study((30,), reference_runs=30, rng=3)
    >>> b = st.bands["clopper-pearson"][0]
    >>> bool(b.lower < b.point < b.upper), abs(round(b.point - b.runs_mean, 9))
    (True, 0.0)
    """
    if not ns:
        raise ParameterError("ns=(): expected at least one number of runs")
    ns = [check_int("n", n, minimum=1) for n in ns]
    reference_runs = check_int("reference_runs", reference_runs, minimum=2)
    lp = loop if loop is not None else FeedbackLoop(goal_radius=DEFAULT_GOAL_RADIUS)
    start = check_real("start", start, positive=True)
    root = as_seed_sequence(rng)
    kids = root.spawn(len(ns) + 1)
    batches = [ring_runs(lp, start, edges, n_episodes=n, horizon=horizon, rng=k)
               for n, k in zip(ns, kids, strict=False)]
    bands = {b: tuple(_band(r, confidence=confidence, bound=b, support=support) for r in batches)
             for b in bounds}
    ref = ring_runs(lp, start, edges, n_episodes=reference_runs, horizon=horizon, rng=kids[-1])
    ent = root.entropy if isinstance(root.entropy, int) else None
    return RingLearningStudy(bands, float(confidence), support, lp, float(start), ref.edges,
                             reference_runs, ref.mean, ref.ci95, int(ref.result.n_censored), ent)


@dataclass(frozen=True)
class RingCoverage:
    """How often the band of N runs covers a truth, over independent repetitions.

    Attributes
    ----------
    source : {"loop", "chain"}
        ``"loop"``: batches of the planar loop, truth = the reference batch's mean (known within
        its CI only); ``"chain"``: batches of the learned point chain itself (a truly Markov
        ring chain), truth = its exact expected steps.
    n_runs, repetitions : int
    truth : float
    covered : dict of str to int
        Per bound, the repetitions whose band contains ``truth``.
    widths : dict of str to float
        Per bound, the median band width (``inf`` when more than half the bands are unbounded).
    runs_ci_width : float
        Median width of the batches' own 95% CI of the mean steps.
    confidence : float
    """

    source: str
    n_runs: int
    repetitions: int
    truth: float
    covered: dict[str, int]
    widths: dict[str, float]
    runs_ci_width: float
    confidence: float

    def rate(self, bound: str) -> float:
        """Fraction of the repetitions covered by ``bound``'s band."""
        return self.covered[bound] / self.repetitions

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"source": self.source, "n_runs": self.n_runs, "repetitions": self.repetitions,
                "truth": self.truth, "covered": dict(self.covered),
                "rate": {k: self.rate(k) for k in self.covered},
                "median_width": {k: (w if math.isfinite(w) else "inf")
                                 for k, w in self.widths.items()},
                "runs_ci_width": self.runs_ci_width, "confidence": self.confidence}


def ring_coverage(n_runs: int, repetitions: int, *, source: str = "loop",
                  truth: float | None = None, learned: LearnedTask | None = None,
                  loop: FeedbackLoop | None = None, start: float = DEFAULT_START,
                  edges: Sequence[float] = DEFAULT_EDGES, confidence: float = 0.95,
                  bounds: Sequence[str] = BOUNDS, support: str = "states",
                  horizon: int = 100_000, rng: RNGLike = None) -> RingCoverage:
    """Empirical coverage of the ring band: ``repetitions`` independent batches of ``n_runs``.

    Parameters
    ----------
    n_runs, repetitions : int
    source : {"loop", "chain"}
        Simulate the planar loop (then ``truth`` is required: e.g. a reference batch's mean), or
        the point chain of ``learned`` (then the truth is its exact expected steps, computed).
    truth : float, optional
        The value to cover with ``source="loop"``.
    learned : LearnedTask, optional
        The chain to simulate with ``source="chain"``.
    loop, start, edges, horizon
        As for :func:`ring_runs` (``source="loop"``).
    confidence, bounds, support
        As for :func:`ring_learning_study`.
    rng : Generator, SeedSequence, int or None
        Repetition ``i`` runs on child ``i`` of the root SeedSequence.

    Returns
    -------
    RingCoverage

    Raises
    ------
    ParameterError
        On an unknown source or a missing ``truth`` / ``learned``.

    Notes
    -----
    With ``source="chain"`` the data are exactly what the confidence sets assume (independent
    draws given the ring), so each band covers the truth with probability at least
    ``confidence``; the number covered is then at least Binomial(repetitions, confidence) in
    distribution.  With ``source="loop"`` no such guarantee exists (the rings are not Markov).
    """
    from jostle._validate import check_choice

    source = check_choice("source", source, ("loop", "chain"))
    n_runs = check_int("n_runs", n_runs, minimum=1)
    repetitions = check_int("repetitions", repetitions, minimum=1)
    if source == "loop":
        if truth is None:
            raise ParameterError("truth=None: expected the value to cover with source='loop'")
        lp = loop if loop is not None else FeedbackLoop(goal_radius=DEFAULT_GOAL_RADIUS)
        value = float(truth)
        goal = ["r0"]
    else:
        if learned is None:
            raise ParameterError("learned=None: expected the learned task to simulate with "
                                 "source='chain'")
        chain = learned
        value = chain.expected_steps().point
        goal = [chain.task.state_names[int(i)] for i in np.flatnonzero(chain.task.goal)]
    kids = as_seed_sequence(rng).spawn(repetitions)
    covered = dict.fromkeys(bounds, 0)
    widths: dict[str, list[float]] = {b: [] for b in bounds}
    ci_w: list[float] = []
    for kid in kids:
        if source == "loop":
            runs = ring_runs(lp, start, edges, n_episodes=n_runs, horizon=horizon, rng=kid)
            counts, ci = runs.counts, runs.ci95
        else:
            counts = simulate_learned_chain(chain, n_episodes=n_runs, horizon=horizon, rng=kid)
            ci = (math.nan, math.nan)
        ci_w.append(ci[1] - ci[0])
        for b in bounds:
            band = learn_task(counts, goal, confidence=confidence, bound=b,
                              support=support).expected_steps()
            covered[b] += int(band.lower <= value <= band.upper)
            widths[b].append(band.upper - band.lower)
    med = {b: float(np.median(np.asarray(w))) for b, w in widths.items()}
    return RingCoverage(source, n_runs, repetitions, value, covered, med,
                        float(np.median(np.asarray(ci_w))), float(confidence))
