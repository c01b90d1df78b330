"""The planar loop learned in rings: a confidence band on its expected steps (issue 17).

The sense-or-randomize loop of thesis figure 1.9 (:mod:`jostle.continuous.plane`) is simulated on
the Monte-Carlo engine; its state, the true distance ``r = |x|`` to the goal's centre, is binned
into rings by a :class:`~jostle.learn.logs.Discretiser` on the feature ``r`` with the edges
``(goal_radius, e1, e2, ...)`` (the ``jostle learn --discretise r=E1,E2,...`` machinery): ring
``r0`` is the goal disk, ``r1 = [goal_radius, e1)``, ..., the last ring ``[e_last, inf)``.  Every
step of every run is one logged transition (ring before, ring after; a step that reaches the goal
goes to ``r0``, the goal being recognised on entry), counted inside the step function so that the
engine's chunks and child seeds are used unchanged.  The ring chain is then learned with
confidence sets (:func:`jostle.learn.confidence.learn_task`) and its expected steps from the start
ring banded.

A ring discretisation is *not* Markov: the loop's next ring depends on the exact radius (and on
the heading) inside the ring, so the learned chain's transition probabilities are averages over
where the runs happened to be, and the confidence sets, which assume independent draws given the
ring, overstate how much the correlated steps of one run tell.  Whether the band covers the loop's
true mean time is therefore an empirical question, which :func:`ring_learning_study` measures
against a large independent batch.  One identity holds whatever the dynamics: with no censored
run, the empirical ring chain's expected steps from the start equal the runs' own mean steps
exactly (flow conservation: visits to a ring = starts there + arrivals there), so the point
estimate is the sample mean, and only the band's width is at stake.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_generator, as_seed_sequence
from jostle._validate import check_int, check_real
from jostle.continuous.plane.model import FeedbackLoop, PlaneEpisodes
from jostle.continuous.plane.sim import feedback_init, feedback_step
from jostle.errors import ModelValidationError, ParameterError
from jostle.learn.confidence import BOUNDS, LearnedTask, learn_task
from jostle.learn.logs import Discretiser, TransitionCounts
from jostle.mc.engine import simulate

__all__ = [
    "DEFAULT_EDGES",
    "DEFAULT_GOAL_RADIUS",
    "DEFAULT_START",
    "THESIS_RUNS",
    "ChainCountParams",
    "RingBand",
    "RingCoverage",
    "RingLearningStudy",
    "RingParams",
    "RingRuns",
    "chain_count_init",
    "chain_count_step",
    "ring_coverage",
    "ring_discretiser",
    "ring_init",
    "ring_learning_study",
    "ring_runs",
    "ring_step",
    "simulate_learned_chain",
    "write_ring_log",
]

#: Goal radius of the study (ours: the zero a0 of figure 1.9's radial velocity is about 3).
DEFAULT_GOAL_RADIUS: float = 3.0
#: Start distance of the study (the starts of the report's figure 5.8-5.10 sweeps are 10 and 20).
DEFAULT_START: float = 10.0
#: Outer ring edges of the study (the goal radius is the first edge): width-1 rings from the goal
#: out to 9, the start ring [9, 11) centred on the start, and the outer ring [11, inf).
DEFAULT_EDGES: tuple[float, ...] = (4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 11.0)
#: The thesis's data size: "about fourteen motions ... taken over fifty trials" (the PUMA
#: experiment, thesis-ch1.txt L793-794), used as the first N of the study.
THESIS_RUNS: int = 50


def ring_discretiser(loop: FeedbackLoop, edges: Sequence[float]) -> Discretiser:
    """The discretiser of the distance ``r`` into rings: edges ``(goal_radius, *edges)``.

    Parameters
    ----------
    loop : FeedbackLoop
        Gives the goal radius (the inner edge: ring ``r0`` is the goal).
    edges : sequence of float
        Increasing outer ring edges, each larger than the goal radius.

    Returns
    -------
    Discretiser
        On the single feature ``"r"``; labels ``r0`` (goal) to ``r{len(edges) + 1}``.

    Raises
    ------
    ModelValidationError
        When an edge is not beyond the goal radius or the edges do not increase.

    Examples
    --------
    >>> d = ring_discretiser(FeedbackLoop(goal_radius=3.0), [5.0, 8.0])
    >>> d.labels({"r": np.array([1.0, 3.0, 6.0, 20.0])}).tolist()
    ['r0', 'r1', 'r2', 'r3']
    """
    e = np.asarray(edges, dtype=np.float64).ravel()
    if len(e) and not np.isfinite(e).all():
        raise ModelValidationError(f"ring edges {e.tolist()}; expected finite numbers")
    if len(e) and e[0] <= loop.goal_radius:
        raise ModelValidationError(f"ring edge {float(e[0])!r} is not beyond the goal radius "
                                   f"{loop.goal_radius!r}; expected outer edges only")
    return Discretiser({"r": (loop.goal_radius, *e.tolist())})


@dataclass(frozen=True)
class RingParams:
    """The engine's parameter point: a batch of loop episodes with ring counters.

    Parameters
    ----------
    episodes : PlaneEpisodes
        The loop and its start.
    edges : tuple of float
        All ring edges, the goal radius first (:func:`ring_discretiser`'s ``bins["r"]``).

    Attributes
    ----------
    n_rings : int
        ``len(edges) + 1`` rings, ``r0`` the goal.
    """

    episodes: PlaneEpisodes
    edges: tuple[float, ...]
    n_rings: int = field(init=False)

    def __post_init__(self) -> None:
        e = tuple(float(x) for x in self.edges)
        if not e or e[0] != self.episodes.loop.goal_radius:
            raise ParameterError(f"edges={e!r}: expected the goal radius "
                                 f"{self.episodes.loop.goal_radius!r} as the first edge")
        object.__setattr__(self, "edges", e)
        object.__setattr__(self, "n_rings", len(e) + 1)


def _bump(counts: np.ndarray, column: np.ndarray) -> None:
    """Add 1 to ``counts[i, column[i]]`` for every row ``i``, in place (flat indices: about 4x
    cheaper than a two-array fancy index); ``0 <= column < counts.shape[1]`` is the caller's."""
    if not counts.flags.c_contiguous:  # pragma: no cover - the engine keeps states contiguous
        raise ParameterError("transition counters must be C-contiguous")
    width = counts.shape[1]
    flat = counts.reshape(-1)
    flat[np.arange(0, counts.shape[0] * width, width) + column] += 1


def _ring_of(params: RingParams, pos: tuple[np.ndarray, ...]) -> np.ndarray:
    r2 = pos[0] * pos[0]
    for p in pos[1:]:
        r2 += p * p
    return np.searchsorted(np.asarray(params.edges), np.sqrt(r2), side="right").astype(np.int64)


def ring_init(params: RingParams, n: int, rng: np.random.Generator
              ) -> tuple[np.ndarray, ...]:
    """Start states: the loop's positions, their ring, and zeroed transition counters.

    Parameters
    ----------
    params : RingParams
    n : int
    rng : numpy.random.Generator
        Passed to :func:`jostle.continuous.plane.sim.feedback_init`.

    Returns
    -------
    tuple of ndarray
        ``dim`` position arrays, the ring (int64, shape ``(n,)``) and the counters (int32, shape
        ``(n, (n_rings - 1) * n_rings)``: entry ``(i - 1) * n_rings + j`` counts steps from ring
        ``i >= 1`` to ring ``j``).
    """
    pos = feedback_init(params.episodes, n, rng)
    k = params.n_rings
    return (*pos, _ring_of(params, pos), np.zeros((n, (k - 1) * k), dtype=np.int32))


def ring_step(params: RingParams, state: tuple[np.ndarray, ...], rng: np.random.Generator
              ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """One loop iteration (:func:`~jostle.continuous.plane.sim.feedback_step`), ring counted.

    Parameters
    ----------
    params : RingParams
    state : tuple of ndarray
        As returned by :func:`ring_init`.
    rng : numpy.random.Generator
        Used by the loop's step only.

    Returns
    -------
    (state, done)
        The new positions, rings and counters (the step from the old ring to the new one, to
        ``r0`` when the step reached the goal), and which episodes reached the goal.
    """
    d = params.episodes.loop.dim
    pos, ring, counts = state[:d], state[d], state[d + 1]
    new_pos, done = feedback_step(params.episodes, pos, rng)
    new_ring = _ring_of(params, new_pos)
    new_ring[done] = 0
    # an episode already in the goal (ring 0) is still stepped until the engine drops it; its
    # record was taken when it arrived, so its step goes to its own column 0, never to a
    # neighbour's row
    _bump(counts, np.where(ring > 0, (ring - 1) * params.n_rings + new_ring, 0))
    return (*new_pos, new_ring, counts), done


@dataclass(frozen=True)
class ChainCountParams:
    """A Markov chain over labelled states, sampled with transition counters (engine point).

    Parameters
    ----------
    key : ndarray of float64
        ``row + cumulative probability`` of every entry (a row's last one ``row + 1`` exactly),
        as :class:`jostle.sim.ChainParams` lays it out.
    succ : ndarray of int64
        Next state of every entry.
    goal : ndarray of bool
        Goal states (absorbing).
    start_weights : ndarray of float64
        Start distribution over the states.
    """

    key: np.ndarray = field(repr=False)
    succ: np.ndarray = field(repr=False)
    goal: np.ndarray = field(repr=False)
    start_weights: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        for name, dtype in (("key", np.float64), ("succ", np.int64), ("goal", bool),
                            ("start_weights", np.float64)):
            a = np.ascontiguousarray(getattr(self, name), dtype=dtype)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.goal.size)


def chain_count_init(params: ChainCountParams, n: int, rng: np.random.Generator
                     ) -> tuple[np.ndarray, ...]:
    """Start states drawn from ``start_weights``, a copy of them, and zeroed counters.

    Parameters
    ----------
    params : ChainCountParams
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    tuple of ndarray
        The states (int64, shape ``(n,)``), the start states (kept), and the counters (int32,
        shape ``(n, n_states**2)``, entry ``s * n_states + t`` for a step from ``s`` to ``t``).
    """
    cum = np.cumsum(params.start_weights)
    s = np.minimum(np.searchsorted(cum / cum[-1], rng.random(n), side="right"),
                   params.n_states - 1).astype(np.int64)
    return (s, s.copy(), np.zeros((n, params.n_states ** 2), dtype=np.int32))


def chain_count_step(params: ChainCountParams, state: tuple[np.ndarray, ...],
                     rng: np.random.Generator) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """One chain step by one ``searchsorted`` on the row keys, the transition counted.

    Parameters
    ----------
    params : ChainCountParams
    state : tuple of ndarray
        States (int64), start states and counters (:func:`chain_count_init`).
    rng : numpy.random.Generator
        One uniform per episode.

    Returns
    -------
    (state, done)
    """
    s, s0, counts = state
    k = np.searchsorted(params.key, s + rng.random(s.shape[0]), side="left")
    t = params.succ[k]
    _bump(counts, s * params.n_states + t)
    return (t, s0, counts), params.goal[t]


def _chain_of(learned: LearnedTask) -> ChainCountParams:
    """The learned point chain (empirical distributions) as :class:`ChainCountParams`."""
    c = learned.counts
    n = c.n_states
    goal = np.asarray(learned.task.goal, dtype=bool)
    keep = ~goal[c.state]
    s, t, w = c.state[keep], c.next_state[keep], c.count[keep].astype(np.float64)
    # goal rows: stay; every other state has logged rows (a ring with no departure is a dead end
    # of the learned task; it cannot be simulated as a chain)
    seen = np.zeros(n, dtype=bool)
    seen[s] = True
    dead = np.flatnonzero(~goal & ~seen)
    if len(dead):
        raise ModelValidationError(f"state {c.states[int(dead[0])]!r} has no logged step; the "
                                   "learned chain has no row to sample there")
    g = np.flatnonzero(goal)
    s = np.concatenate([s, g])
    t = np.concatenate([t, g])
    w = np.concatenate([w, np.ones(len(g))])
    order = np.lexsort((t, s))
    s, t, w = s[order], t[order], w[order]
    tot = np.bincount(s, weights=w, minlength=n)
    p = w / tot[s]
    c_all = np.cumsum(p)
    first = np.searchsorted(s, np.arange(n), side="left")
    offset = np.concatenate([[0.0], c_all])[first]
    cum = c_all - offset[s]
    last = np.concatenate([first[1:], [len(s)]]) - 1
    cum[last] = 1.0
    return ChainCountParams(s + cum, t, goal, learned.start_weights)


@dataclass(frozen=True, eq=False)
class RingRuns:
    """N simulated runs in rings: their transition counts and their times.

    Attributes
    ----------
    counts : TransitionCounts
        States ``r0`` (goal), ``r1``, ... in ring order, only the rings the runs visited; one
        action ``move``; every run starts in the start ring.
    result : SimulationResult
        The engine's record (steps, censoring, seed entropy).
    edges : tuple of float
        All ring edges, the goal radius first.
    """

    counts: TransitionCounts
    result: Any
    edges: tuple[float, ...]

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return int(self.result.n_episodes)

    @property
    def mean(self) -> float:
        """Mean steps of the runs (censored ones counted at the horizon)."""
        return float(self.result.mean)

    @property
    def ci95(self) -> tuple[float, float]:
        """Normal 95% interval of the mean steps."""
        lo, hi = self.result.ci95
        return (float(lo), float(hi))


def _final(res: Any) -> tuple[np.ndarray, ...]:
    if res.final is None:  # pragma: no cover - the engine keeps them when asked
        raise ParameterError("the engine returned no final states; expected keep_final")
    return tuple(res.final)


def _counts_from(matrix: np.ndarray, start: np.ndarray, labels: Sequence[str], n_steps: int,
                 n_runs: int, from_offset: int) -> TransitionCounts:
    """TransitionCounts of a ``(n_from, n_to)`` count matrix (row ``i`` is state
    ``i + from_offset``), restricted to the states that occur."""
    n_to = matrix.shape[1]
    full = np.zeros((n_to, n_to), dtype=np.int64)
    full[from_offset:from_offset + matrix.shape[0]] = matrix
    used = (full.sum(axis=0) > 0) | (full.sum(axis=1) > 0) | (start > 0)
    idx = np.flatnonzero(used)
    sub = full[np.ix_(idx, idx)]
    s, t = np.nonzero(sub)
    return TransitionCounts(tuple(labels[int(i)] for i in idx), ("move",), s.astype(np.int64),
                            np.zeros(len(s), dtype=np.int64), t.astype(np.int64),
                            sub[s, t].astype(np.int64), start[idx].astype(np.int64),
                            int(n_steps), int(n_runs))


def ring_runs(loop: FeedbackLoop, start: float, edges: Sequence[float] = DEFAULT_EDGES, *,
              n_episodes: int, horizon: int = 100_000, rng: RNGLike = None,
              backend: Any = "serial") -> RingRuns:
    """Simulate ``n_episodes`` runs of the loop and count their ring transitions.

    Parameters
    ----------
    loop : FeedbackLoop
    start : float
        Start distance (on the first axis), outside the goal.
    edges : sequence of float
        Outer ring edges (:func:`ring_discretiser`).
    n_episodes : int
    horizon : int
        Step limit per run; a censored run's steps are counted, but the point estimate then no
        longer equals the runs' mean.
    rng : Generator, SeedSequence, int or None
        Root randomness of the engine (chunk ``i`` draws from its child ``i``).
    backend : {"serial", "dask"} or a backend object
        Where the engine runs the chunks (the same numbers either way).

    Returns
    -------
    RingRuns

    Examples
    --------
    >>> runs = ring_runs(FeedbackLoop(goal_radius=3.0), 10.0, n_episodes=20, rng=1)
    >>> runs.counts.states[0], runs.counts.n_steps == int(runs.result.steps.sum())
    ('r0', True)
    """
    disc = ring_discretiser(loop, edges)
    params = RingParams(PlaneEpisodes(loop, start), tuple(disc.bins["r"]))
    res = simulate(ring_step, ring_init, params, n_episodes=n_episodes, horizon=horizon,
                   rng=rng, keep_final=True, backend=backend, progress=False)
    k = params.n_rings
    matrix = _final(res)[-1].sum(axis=0, dtype=np.int64).reshape(k - 1, k)
    labels = disc.labels({"r": np.array([0.0, *params.edges])}).tolist()
    start_ring = int(np.searchsorted(np.asarray(params.edges), float(start), side="right"))
    start_count = np.zeros(k, dtype=np.int64)
    start_count[start_ring] = res.n_episodes
    counts = _counts_from(matrix, start_count, labels, int(matrix.sum()), res.n_episodes, 1)
    return RingRuns(counts, res, params.edges)


def simulate_learned_chain(learned: LearnedTask, *, n_episodes: int, horizon: int = 1_000_000,
                           rng: RNGLike = None) -> TransitionCounts:
    """Runs of the learned *point* chain itself (a truly Markov ring chain), counted.

    Parameters
    ----------
    learned : LearnedTask
        A learned task with one action; its empirical distributions are sampled.
    n_episodes : int
    horizon : int
    rng : Generator, SeedSequence, int or None

    Returns
    -------
    TransitionCounts
        Over the same state labels as ``learned`` (only those the runs visit), for
        :func:`~jostle.learn.confidence.learn_task`.

    Raises
    ------
    ModelValidationError
        When the learned task has more than one action or a non-goal state without a logged step.
    """
    if len(learned.counts.actions) != 1:
        raise ModelValidationError(f"learned task has {len(learned.counts.actions)} actions; "
                                   "expected one (a chain)")
    params = _chain_of(learned)
    res = simulate(chain_count_step, chain_count_init, params, n_episodes=n_episodes,
                   horizon=horizon, rng=rng, keep_final=True, progress=False)
    final = _final(res)
    n = params.n_states
    matrix = final[2].sum(axis=0, dtype=np.int64).reshape(n, n)
    matrix[params.goal] = 0  # a goal is absorbing: nothing is logged from it
    first = np.bincount(final[1], minlength=n).astype(np.int64)
    return _counts_from(matrix, first, learned.counts.states, int(matrix.sum()),
                        res.n_episodes, 0)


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


def write_ring_log(path: str | Path, loop: FeedbackLoop, start: float, *, n_episodes: int,
                   horizon: int = 100_000, rng: RNGLike = None) -> int:
    """Write a step log of the loop for ``jostle learn LOG --goal r0 --discretise r=...``.

    Columns ``episode, step, action, r, next_r``: one row per step of each run, ``r`` the true
    distance before the step and ``next_r`` after it (0 when the step reached the goal, which is
    recognised on entry); ``action`` is ``move``.  With the edges of :func:`ring_discretiser`
    the command learns the ring chain of :func:`ring_runs` (from different draws: this writer
    steps one batch on one generator, not the engine's chunks).

    Parameters
    ----------
    path : str or Path
        The CSV file (written to a temporary file beside it, then moved into place).
    loop : FeedbackLoop
    start : float
        Start distance (on the first axis).
    n_episodes : int
    horizon : int
        Step limit per run (runs still out then end unlogged past it).
    rng : Generator, SeedSequence, int or None

    Returns
    -------
    int
        Rows written.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "rings.csv")
    >>> n = write_ring_log(p, FeedbackLoop(goal_radius=3.0), 10.0, n_episodes=3, rng=0)
    >>> from pathlib import Path
    >>> Path(p).read_text().splitlines()[0], n == len(Path(p).read_text().splitlines()) - 1
    ('episode,step,action,r,next_r', True)
    """
    from jostle._atomic import atomic_write_bytes

    n_episodes = check_int("n_episodes", n_episodes, minimum=1)
    horizon = check_int("horizon", horizon, minimum=1)
    gen = as_generator(rng)
    params = PlaneEpisodes(loop, start)
    pos = feedback_init(params, n_episodes, gen)
    ids = np.arange(n_episodes)
    r = np.full(n_episodes, float(start))
    parts: list[str] = ["episode,step,action,r,next_r\n"]
    rows = 0
    for k in range(horizon):
        if len(ids) == 0:
            break
        pos, done = feedback_step(params, pos, gen)
        nr = np.sqrt(sum(p * p for p in pos))
        nr[done] = 0.0
        parts.extend(f"{e},{k},move,{a!r},{b!r}\n"
                     for e, a, b in zip(ids.tolist(), r.tolist(), nr.tolist(), strict=True))
        rows += len(ids)
        keep = ~done
        pos = tuple(p[keep] for p in pos)
        ids, r = ids[keep], nr[keep]
    atomic_write_bytes(Path(path), "".join(parts).encode())
    return rows
