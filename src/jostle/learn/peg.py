"""The peg-in-hole redone from logged runs: a confidence band on the expected motions (issue 17).

The thesis estimated 15 motions from a quadrant-level Markov chain fitted to observed transitions
(thesis-ch1.txt L817-829), a point estimate.  Here the same abstraction (states Q1..Q4 and IN,
one action ``move``; :func:`jostle.continuous.peg.analysis.markov_chain_task`) is learned from N
simulated runs with a confidence set per quadrant, and the expected motions (the recognition
pass added, as in :func:`~jostle.continuous.peg.analysis.markov_estimate`) get a certified band.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import RNGLike
from jostle.continuous.peg import PegParams, run_trials
from jostle.continuous.peg.analysis import QUADRANTS
from jostle.continuous.peg.sim import PegTrials
from jostle.learn.confidence import learn_task
from jostle.learn.logs import TransitionCounts

__all__ = ["PegBand", "PegLearningStudy", "peg_counts", "peg_learning_study"]

_STATES = (*QUADRANTS, "IN")


def peg_counts(trials: PegTrials) -> TransitionCounts:
    """The quadrant-level transition counts of ``trials`` as :class:`TransitionCounts`.

    Parameters
    ----------
    trials : PegTrials

    Returns
    -------
    TransitionCounts
        States Q1..Q4, IN; action ``move``; start counts from the runs' start quadrants.
    """
    tr = np.asarray(trials.transitions, dtype=np.int64)
    s, t = np.nonzero(tr)
    start = np.bincount(np.asarray(trials.start_quadrant) - 1, minlength=5).astype(np.int64)
    return TransitionCounts(_STATES, ("move",), s.astype(np.int64), np.zeros(len(s), np.int64),
                            t.astype(np.int64), tr[s, t], start, int(tr.sum()), trials.n_trials)


@dataclass(frozen=True)
class PegBand:
    """Expected motions from N runs: point estimate and certified band (recognition included).

    Attributes
    ----------
    n_runs : int
    motions : int
        Motions logged (the sample the sets are built from).
    point, lower, upper : float
    sim_mean : float
        Mean motions of the same runs' inserted trials.
    """

    n_runs: int
    motions: int
    point: float
    lower: float
    upper: float
    sim_mean: float

    @property
    def width(self) -> float:
        """``upper - lower``."""
        return self.upper - self.lower


@dataclass(frozen=True)
class PegLearningStudy:
    """Bands for several N, and a large independent run as the reference mean.

    Attributes
    ----------
    bands : dict of str to tuple of PegBand
        Per bound name, one band per N (the same runs for every bound).
    confidence : float
    reference_runs : int
    reference_mean : float
        Mean motions of an independent run of ``reference_runs`` runs.
    reference_ci95 : tuple of float
    reference_markov : float
        The point Markov estimate from the reference run.
    """

    bands: dict[str, tuple[PegBand, ...]]
    confidence: float
    reference_runs: int
    reference_mean: float
    reference_ci95: tuple[float, float]
    reference_markov: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"confidence": self.confidence,
                "reference": {"runs": self.reference_runs, "mean": self.reference_mean,
                              "ci95": list(self.reference_ci95), "markov": self.reference_markov},
                "bands": {k: [{"n_runs": b.n_runs, "motions": b.motions, "point": b.point,
                               "lower": b.lower, "upper": b.upper, "sim_mean": b.sim_mean}
                              for b in v] for k, v in self.bands.items()}}

    def plot(self, **kw: Any) -> Any:
        """Delegate to :func:`jostle.plotting.learning.plot_peg_band`."""
        from jostle.plotting.learning import plot_peg_band

        return plot_peg_band(self, **kw)


def _band(trials: PegTrials, *, confidence: float, bound: str) -> PegBand:
    lt = learn_task(peg_counts(trials), ["IN"], confidence=confidence, bound=bound, name="peg")
    b = lt.expected_steps()
    ins = trials.motions[trials.outcome == 0]
    return PegBand(trials.n_trials, int(np.asarray(trials.transitions).sum()), b.point + 1.0,
                   b.lower + 1.0, b.upper + 1.0, float(ins.mean()) if len(ins) else float("nan"))


def peg_learning_study(ns: Sequence[int] = (50, 100, 1000, 10_000), *, confidence: float = 0.95,
                       bounds: Sequence[str] = ("weissman", "clopper-pearson"),
                       reference_runs: int = 10_000,
                       params: PegParams | None = None, horizon: int = 300,
                       rng: RNGLike = None) -> PegLearningStudy:
    """Learn the peg's quadrant chain from N runs for each N in ``ns``; band its expected motions.

    Parameters
    ----------
    ns : sequence of int
        Numbers of runs, each an independent batch.
    confidence : float
    bounds : sequence of {"weissman", "clopper-pearson"}
        Bounds applied to the same runs.
    reference_runs : int
        Size of an independent batch whose mean motions stand for the true mean.
    params : PegParams, optional
        Defaults to ``PegParams()``.
    horizon : int
    rng : Generator, SeedSequence, int or None
        Batch ``i`` (and the reference, last) draws from child ``i`` of ``SeedSequence(rng)``.

    Returns
    -------
    PegLearningStudy
    """
    p = params if params is not None else PegParams()
    ss = rng if isinstance(rng, np.random.SeedSequence) else np.random.SeedSequence(
        None if rng is None else int(rng) if not isinstance(rng, np.random.Generator)
        else int(rng.integers(2**63)))
    kids = ss.spawn(len(ns) + 1)
    batches = [run_trials(p, n_episodes=int(n), horizon=horizon, rng=k, progress=False)
               for n, k in zip(ns, kids, strict=False)]
    bands = {b: tuple(_band(t, confidence=confidence, bound=b) for t in batches) for b in bounds}
    ref = run_trials(p, n_episodes=reference_runs, horizon=horizon, rng=kids[-1], progress=False)
    m = ref.motions[ref.outcome == 0].astype(np.float64)
    se = float(m.std(ddof=1) / np.sqrt(len(m)))
    rb = _band(ref, confidence=confidence, bound=bounds[0])
    return PegLearningStudy(bands, confidence, reference_runs, float(m.mean()),
                            (float(m.mean() - 1.96 * se), float(m.mean() + 1.96 * se)), rb.point)
