"""Counting step functions (rings, learned chain) and study defaults; entry: :mod:`jostle.learn.plane`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from jostle.continuous.plane.model import FeedbackLoop, PlaneEpisodes
from jostle.continuous.plane.sim import feedback_init, feedback_step
from jostle.errors import ModelValidationError, ParameterError
from jostle.learn.confidence import LearnedTask
from jostle.learn.logs import Discretiser

__all__ = [
    "DEFAULT_EDGES",
    "DEFAULT_GOAL_RADIUS",
    "DEFAULT_START",
    "THESIS_RUNS",
    "ChainCountParams",
    "RingParams",
    "chain_count_init",
    "chain_count_step",
    "ring_discretiser",
    "ring_init",
    "ring_step",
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
