"""Summaries of peg-in-hole trials: per-quadrant statistics, the Markov estimate, baselines (ch. 1.1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_seed_sequence
from jostle.continuous.peg.geometry import quadrant_of
from jostle.continuous.peg.model import (
    PegParams,
)
from jostle.continuous.peg.sim import DEFAULT_CHUNK_SIZE, QUADRANTS, PegTrials, _readonly, run_trials
from jostle.mc.results import Z95
from jostle.model.builders import from_coo
from jostle.model.task import Task

__all__ = [
    "MarkovEstimate",
    "MarkovSolver",
    "PegComparison",
    "PegExperiment",
    "QuadrantStats",
    "compare",
    "experiment",
    "markov_chain_task",
    "markov_estimate",
    "summarize",
]

# --- summaries -----------------------------------------------------------------------------------



@dataclass(frozen=True)
class QuadrantStats:
    """Motions to insertion of the runs started in one quadrant.

    ``mean_motions`` and ``ci95`` (normal approximation, ``mean +- 1.96 sd / sqrt(n)``) are over
    the runs that inserted; ``censored`` and ``false_recognitions`` count the others (with any
    censored run the mean is a lower bound).
    """

    quadrant: str
    trials: int
    inserted: int
    mean_motions: float
    ci95: tuple[float, float]
    median_motions: float
    censored: int
    false_recognitions: int
    markov: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mean_motions": self.mean_motions, "ci95": list(self.ci95),
                "trials": self.trials, "inserted": self.inserted,
                "median_motions": self.median_motions, "censored": self.censored,
                "false_recognitions": self.false_recognitions, "markov": self.markov}


def _mean_ci(x: np.ndarray) -> tuple[float, tuple[float, float]]:
    if x.size == 0:
        return math.nan, (math.nan, math.nan)
    m = float(x.mean())
    if x.size == 1:
        return m, (m, m)
    h = Z95 * float(x.std(ddof=1)) / math.sqrt(x.size)
    return m, (m - h, m + h)


def _quadrant_stats(trials: PegTrials, markov: Sequence[float] | None = None
                    ) -> dict[str, QuadrantStats]:
    out: dict[str, QuadrantStats] = {}
    for q in range(1, 5):
        sel = trials.start_quadrant == q
        ins = sel & trials.inserted
        mean, ci = _mean_ci(trials.motions[ins].astype(np.float64))
        med = float(np.median(trials.motions[ins])) if ins.any() else math.nan
        out[QUADRANTS[q - 1]] = QuadrantStats(
            quadrant=QUADRANTS[q - 1], trials=int(sel.sum()), inserted=int(ins.sum()),
            mean_motions=mean, ci95=ci, median_motions=med,
            censored=int((sel & (trials.outcome == 1)).sum()),
            false_recognitions=int((sel & (trials.outcome == 2)).sum()),
            markov=math.nan if markov is None else float(markov[q - 1]))
    return out


@dataclass(frozen=True, eq=False)
class MarkovEstimate:
    """The quadrant-level Markov chain of thesis-ch1.txt L817-829, estimated from a simulation.

    Attributes
    ----------
    probabilities : ndarray, shape (4, 5)
        Estimated probability that a motion from quadrant ``i`` ends in quadrant ``j`` or in the
        hole (column 4); rows of quadrants never left are a self-loop.
    counts : ndarray of int, shape (4, 5)
    expected : ndarray, shape (4,)
        Expected motions to insertion from each quadrant, recognition pass included (``inf``
        where the chain does not reach the hole with probability 1).
    overall : float
        ``expected`` averaged over the runs' start quadrants.
    task : Task
        The chain handed to the solver (:func:`markov_chain_task`).
    solver : str
        The solver's name (``"jostle.analysis.expected_steps"`` for the foundation's).
    """

    probabilities: np.ndarray
    counts: np.ndarray
    expected: np.ndarray
    overall: float
    task: Task
    solver: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"probabilities": self.probabilities.tolist(), "counts": self.counts.tolist(),
                "expected": dict(zip(QUADRANTS, self.expected.tolist())),
                "overall": self.overall, "solver": self.solver}


#: ``solver(task) -> values``: expected steps to ``IN`` from Q1, Q2, Q3, Q4 (``inf`` where not
#: reached with probability 1) for the chain :class:`~jostle.model.Task` of
#: :func:`markov_chain_task` (the foundation's: :func:`jostle.solvers.foundation_solver`).
MarkovSolver = Callable[[Task], np.ndarray]


def markov_chain_task(trials: PegTrials) -> tuple[Task, np.ndarray]:
    """The quadrant-level chain of ``trials`` as a :class:`~jostle.model.Task`, and its ``(4, 5)``
    probabilities (the bridge from the peg's simulation to the foundation's engine, design §1.8).

    States ``Q1..Q4`` (the peg's quadrant at a picture) and ``IN`` (the goal, recognised by the
    default goal sensor); one action ``move`` whose row from ``Qi`` is the observed frequency of
    each successor over every motion made from ``Qi`` (compiled by
    :func:`jostle.model.builders.from_coo`); a quadrant never left gets a self-loop (never
    reaches ``IN``).  The initial knowledge state is the set of quadrants some run started in
    (all four when there is none).

    Parameters
    ----------
    trials : PegTrials

    Returns
    -------
    (task, probabilities) : tuple
        The :class:`~jostle.model.Task` ``"peg-markov"`` and the ``(4, 5)`` array of row
        probabilities (columns ``Q1..Q4, IN``).

    Examples
    --------
    >>> from jostle.continuous.peg import PegParams, run_trials
    >>> task, prob = markov_chain_task(run_trials(PegParams(), n_episodes=20, rng=1))
    >>> task.state_names, task.action_names, [bool(g) for g in task.goal]
    (('Q1', 'Q2', 'Q3', 'Q4', 'IN'), ('move',), [False, False, False, False, True])
    >>> prob.shape, bool(np.allclose(prob.sum(axis=1), 1.0))
    ((4, 5), True)
    """
    weights = np.bincount(trials.start_quadrant - 1, minlength=4).astype(np.float64)
    return _chain_task(trials.transitions, weights)


def _chain_task(counts: np.ndarray, start_weights: np.ndarray) -> tuple[Task, np.ndarray]:
    counts = np.asarray(counts, dtype=np.float64)
    tot = counts.sum(axis=1)
    prob = np.zeros((4, 5))
    for i in range(4):
        if tot[i] > 0:
            prob[i] = counts[i] / tot[i]
        else:
            prob[i, i] = 1.0
    labels = (*QUADRANTS, "IN")
    src, nxt = np.nonzero(prob)  # row-major: sorted by (state, next state), as from_coo wants
    zeros = np.zeros(src.size, dtype=np.int64)
    model = from_coo(5, 1, src, zeros, zeros, nxt, prob[src, nxt], state_names=labels,
                     action_names=("move",))
    goal = np.zeros(5, dtype=bool)
    goal[4] = True
    start = np.zeros(5, dtype=bool)
    start[:4] = start_weights > 0
    if not start.any():
        start[:4] = True
    return Task("peg-markov", model, goal, start), prob


def markov_estimate(trials: PegTrials, solver: MarkovSolver, *,
                    solver_name: str = "jostle.analysis.expected_steps") -> MarkovEstimate:
    """Build the quadrant-level chain from ``trials.transitions`` and solve it with ``solver``.

    The chain's states are the peg's quadrant at each picture and ``IN``; each motion is one
    step.  With :func:`jostle.solvers.foundation_solver` the expected steps to ``IN`` come
    from the foundation's engine (``expected_steps(induce(task, uniform(task)),
    adversary="worst")``; the task has one action and no adversary choice, so "worst" is the
    plain expectation).  One pass is added for the recognition, as in the thesis's count
    (2 + 1) x 4 + 3 (L824-829).

    Parameters
    ----------
    trials : PegTrials
    solver : callable
        ``solver(task) -> values`` for Q1..Q4, ``task`` from :func:`markov_chain_task` (see
        :data:`MarkovSolver`).
    solver_name : str
        Recorded in the result.

    Returns
    -------
    MarkovEstimate
    """
    weights = np.bincount(trials.start_quadrant - 1, minlength=4).astype(np.float64)
    task, prob = _chain_task(trials.transitions, weights)
    values = np.asarray(solver(task), dtype=np.float64).reshape(4)
    expected = values + 1.0
    w = weights / max(weights.sum(), 1.0)
    finite = w > 0
    overall = float(np.sum(w[finite] * expected[finite]))
    return MarkovEstimate(probabilities=_readonly(prob),
                          counts=_readonly(np.asarray(trials.transitions)),
                          expected=_readonly(expected), overall=overall, task=task,
                          solver=solver_name)


def _solve_chain_linear(prob: np.ndarray) -> np.ndarray:
    """Reference: solve ``(I - P_QQ) E = 1`` directly (tests only; no inf handling)."""
    a = np.eye(4) - prob[:, :4]
    return np.asarray(np.linalg.solve(a, np.ones(4)))


@dataclass(frozen=True, eq=False)
class PegExperiment:
    """The experiment of thesis-ch1.txt L804-813: motions to insertion by start quadrant.

    Attributes
    ----------
    trials : PegTrials
    quadrants : dict of str to QuadrantStats
    overall_mean : float
        Mean motions over all inserted runs.
    overall_ci95 : tuple of float
    fast_quadrant : str
        The quadrant with the fewest mean motions.
    others_mean : float
        Mean motions over inserted runs started outside the fast quadrant.
    markov : MarkovEstimate
    """

    trials: PegTrials
    quadrants: dict[str, QuadrantStats]
    overall_mean: float
    overall_ci95: tuple[float, float]
    fast_quadrant: str
    others_mean: float
    others_ci95: tuple[float, float]
    markov: MarkovEstimate | None

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable shape of ``jostle peg experiment --json`` (issue 5)."""
        p = self.trials.params
        out = self.trials.outcome
        return {
            "trials": self.trials.n_trials,
            "seed": self.trials.entropy,
            "strategy": p.strategy,
            "horizon": self.trials.horizon,
            "overall_mean_motions": self.overall_mean,
            "overall_ci95": list(self.overall_ci95),
            "fast_quadrant": self.fast_quadrant,
            "others_mean_motions": self.others_mean,
            "others_ci95": list(self.others_ci95),
            "quadrants": {k: v.to_dict() for k, v in self.quadrants.items()},
            "markov_estimate": math.nan if self.markov is None else self.markov.overall,
            "markov": None if self.markov is None else self.markov.to_dict(),
            "never_inserted": int((out != 0).sum()),
            "censored": int((out == 1).sum()),
            "false_recognitions": int((out == 2).sum()),
            "camera": {"x": p.camera_x, "y": p.camera_y, "z": p.camera_z,
                       "offset_quadrant": QUADRANTS[p.camera_quadrant - 1],
                       "opposite_quadrant": QUADRANTS[p.opposite_quadrant - 1]},
            "quadrant_convention": "counter-clockwise from +x,+y about the hole centre",
            "params": p.to_dict(),
        }


def summarize(trials: PegTrials, *, markov_solver: MarkovSolver | None = None) -> PegExperiment:
    """Summarise runs by start quadrant (and the Markov estimate when a solver is given).

    Parameters
    ----------
    trials : PegTrials
    markov_solver : callable, optional
        See :func:`experiment`.

    Returns
    -------
    PegExperiment
    """
    mk = None if markov_solver is None else markov_estimate(trials, markov_solver)
    stats = _quadrant_stats(trials, None if mk is None else mk.expected.tolist())
    ins = trials.inserted
    mean, ci = _mean_ci(trials.motions[ins].astype(np.float64))
    means = {k: v.mean_motions for k, v in stats.items() if v.inserted > 0}
    fast = min(means, key=lambda k: means[k]) if means else "none"
    fq = QUADRANTS.index(fast) + 1 if fast in QUADRANTS else 0
    others = ins & (trials.start_quadrant != fq)
    om, oci = _mean_ci(trials.motions[others].astype(np.float64))
    return PegExperiment(trials=trials, quadrants=stats, overall_mean=mean, overall_ci95=ci,
                         fast_quadrant=fast, others_mean=om, others_ci95=oci, markov=mk)


def experiment(params: PegParams | None = None, *, n_episodes: int = 10_000, horizon: int = 300,
               rng: RNGLike = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
               progress: bool | None = None,
               markov_solver: MarkovSolver | None = None) -> PegExperiment:
    """Run the thesis's experiment: starts within ``start_radius`` of the hole's centre.

    Parameters
    ----------
    params : PegParams, optional
        Defaults to ``PegParams()`` (the randomized strategy).
    n_episodes, horizon, rng, chunk_size, progress
        As for :func:`run_trials`.
    markov_solver : callable, optional
        Solver of the quadrant-level Markov chain (:data:`MarkovSolver`), e.g.
        :func:`jostle.solvers.foundation_solver`; without one there is no Markov estimate
        (``markov_estimate`` is NaN in :meth:`PegExperiment.to_dict`).

    Returns
    -------
    PegExperiment

    References
    ----------
    .. [1] M. Erdmann, 1989, ch. 1.1, "Convergence Regions" and "Analysis of the Strategy",
       thesis-ch1.txt L804-829.
    """
    params = PegParams() if params is None else params
    trials = run_trials(params, n_episodes=n_episodes, horizon=horizon, rng=rng,
                        chunk_size=chunk_size, progress=progress)
    return summarize(trials, markov_solver=markov_solver)


@dataclass(frozen=True, eq=False)
class PegComparison:
    """Strategies compared on the same simulator and starts.

    ``results`` maps a label (``"randomized"``, ``"deterministic@0"`` ..., ``"spiral"``) to its
    experiment (without the Markov estimate).
    """

    results: dict[str, PegExperiment]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: per strategy, overall and per-quadrant figures."""
        out: dict[str, Any] = {}
        for k, e in self.results.items():
            d = e.to_dict()
            out[k] = {key: d[key] for key in ("trials", "overall_mean_motions", "overall_ci95",
                                               "fast_quadrant", "never_inserted", "censored",
                                               "false_recognitions", "quadrants")}
            fin = e.trials.final[e.trials.outcome == 1]
            out[k]["censored_final_quadrants"] = {
                q: int((quadrant_of(fin[:, :2]) == i + 1).sum()) if fin.size else 0
                for i, q in enumerate(QUADRANTS)}
            out[k]["censored_final_mean_xy"] = (fin[:, :2].mean(axis=0).tolist() if fin.size
                                                else None)
        return out


def compare(params: PegParams | None = None, *, n_episodes: int = 2000, horizon: int = 300,
            rng: RNGLike = None, fallback_angles_deg: Sequence[float] = (0.0, 90.0, 180.0, 270.0),
            spiral_horizon: int | None = None, false_positive: float | None = 0.0,
            progress: bool | None = None) -> PegComparison:
    """Compare the randomized loop with the deterministic loop (one run per fallback direction)
    and the spiral search, on the same starts and calibrations (same seed).

    Parameters
    ----------
    params : PegParams, optional
    n_episodes, horizon, rng, progress
        As for :func:`run_trials`; every strategy uses the same root seed, so the starts and
        calibration biases (drawn first in each chunk) are the same.
    fallback_angles_deg : sequence of float
        Directions of the deterministic fallback motion to try.
    spiral_horizon : int, optional
        Horizon for the spiral search (default ``max(horizon, 2000)``: a spiral covering a 10 mm
        disc at 0.6 mm spacing needs about 900 points).
    false_positive : float or None
        Override of ``params.false_positive`` for the comparison (default 0: a run ends only by
        insertion or at the horizon, so that a cycling loop shows as censored instead of being
        cut short by a false slit); None keeps the parameter's value.

    Returns
    -------
    PegComparison
    """
    params = PegParams() if params is None else params
    if false_positive is not None:
        params = params.replace(false_positive=false_positive)
    root = as_seed_sequence(rng)
    ent = root.entropy
    seed: RNGLike = int(ent) if isinstance(ent, int) else root
    res: dict[str, PegExperiment] = {}
    res["randomized"] = experiment(params.replace(strategy="randomized"), n_episodes=n_episodes,
                                   horizon=horizon, rng=seed, progress=progress)
    for a in fallback_angles_deg:
        p = params.replace(strategy="deterministic", fallback_angle_deg=float(a))
        res[f"deterministic@{float(a):g}"] = experiment(p, n_episodes=n_episodes, horizon=horizon,
                                                        rng=seed, progress=progress)
    sh = max(horizon, 2000) if spiral_horizon is None else spiral_horizon
    res["spiral"] = experiment(params.replace(strategy="spiral"), n_episodes=n_episodes,
                               horizon=sh, rng=seed, progress=progress)
    return PegComparison(results=res)


