"""Loop and learned-chain runs counted in rings, the step-log writer; entry: :mod:`jostle.learn.plane`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_generator
from jostle._validate import check_int
from jostle.continuous.plane.model import FeedbackLoop, PlaneEpisodes
from jostle.continuous.plane.sim import feedback_init, feedback_step
from jostle.errors import ModelValidationError, ParameterError
from jostle.learn.confidence import LearnedTask
from jostle.learn.logs import TransitionCounts
from jostle.learn.plane_steps import (
    DEFAULT_EDGES,
    RingParams,
    _chain_of,
    chain_count_init,
    chain_count_step,
    ring_discretiser,
    ring_init,
    ring_step,
)
from jostle.mc.engine import simulate

__all__ = [
    "RingRuns",
    "ring_runs",
    "simulate_learned_chain",
    "write_ring_log",
]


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
