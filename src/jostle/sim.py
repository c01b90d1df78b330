"""Monte-Carlo simulation of an induced model under a concrete adversary, on :mod:`jostle.mc` (design §1.8).

A memoryless adversary turns an induced model into a Markov chain; :func:`chain_step` advances a
batch of episodes on it and :func:`simulate` runs that step function on the engine, so the
chunking, the child seeds, the censoring and the backends (serial or Dask, the same numbers for
the same seed) are the engine's.  The next state of every episode is drawn from its row of the
chain by per-row cumulative sums and one ``searchsorted``, each row's last cumulative value set to
exactly 1 so that no draw falls past the end.  Horizon truncation is recorded apart from success:
a mean over censored runs is only a lower bound.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._rng import RNGLike, root_and_entropy
from jostle._validate import check_int
from jostle.analysis.expected import AdversaryPolicy, worst_adversary
from jostle.errors import ParameterError
from jostle.induced import InducedModel
from jostle.mc.engine import DEFAULT_CHUNK_SIZE
from jostle.mc.engine import simulate as _engine_simulate
from jostle.mc.results import SimulationResult

__all__ = ["ChainParams", "SimulationResult", "chain_init", "chain_params", "chain_step",
           "simulate"]


@dataclass(frozen=True, eq=False)
class ChainParams:
    """A Markov chain laid out for sampling: the parameter point of :func:`chain_step`.

    Attributes
    ----------
    key : ndarray of float64, shape (nnz,)
        ``row + cumulative probability`` of every entry, increasing; a row's last one is
        ``row + 1`` exactly.
    succ : ndarray of int64, shape (nnz,)
        Next state of every entry.
    goal : ndarray of bool, shape (n_states,)
        Goal states (an episode is done when it enters one).
    start : int
        Start state of every episode.
    start_state : str
        Its name.
    task : str
        Name of the task (for records).
    """

    key: np.ndarray
    succ: np.ndarray
    goal: np.ndarray
    start: int
    start_state: str = ""
    task: str = ""

    def __post_init__(self) -> None:
        for name, dtype in (("key", np.float64), ("succ", np.int64), ("goal", bool)):
            a = np.ascontiguousarray(getattr(self, name), dtype=dtype)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.key.shape != self.succ.shape or self.key.ndim != 1:
            raise ParameterError(f"key {self.key.shape} and succ {self.succ.shape}: expected "
                                 "1-D arrays of equal length")
        check_int("start", self.start, minimum=0, maximum=self.goal.size - 1)

    @property
    def digest(self) -> str:
        """SHA-256 of the chain's arrays and start (a deterministic identity for the store)."""
        h = hashlib.sha256()
        for a in (self.key, self.succ, self.goal):
            h.update(a.tobytes())
        h.update(str(self.start).encode())
        return h.hexdigest()

    def __repr__(self) -> str:
        return (f"ChainParams(task={self.task!r}, start_state={self.start_state!r}, "
                f"n_states={self.goal.size}, nnz={self.key.size}, digest={self.digest[:16]})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (not the arrays)."""
        return {"task": self.task, "start_state": self.start_state, "n_states": int(self.goal.size),
                "nnz": int(self.key.size), "digest": self.digest}


def chain_params(ind: InducedModel, adversary: AdversaryPolicy | None = None, *,
                 start: str | None = None) -> ChainParams:
    """The chain of ``ind`` under ``adversary`` (default: the worst one), ready to sample.

    Parameters
    ----------
    ind : InducedModel
    adversary : AdversaryPolicy, optional
        A memoryless adversary; default :func:`jostle.analysis.worst_adversary`.
    start : str, optional
        Start state (default: the first state of the start knowledge state).

    Returns
    -------
    ChainParams

    Raises
    ------
    ParameterError
        If ``start`` is not a state of the model.
    """
    pol = adversary if adversary is not None else worst_adversary(ind)
    P = sp.csr_array(pol.chain(ind))
    P.sort_indices()
    names = ind.state_names
    if start is None:
        s0 = int(np.flatnonzero(ind.start)[0])
    elif start in names:
        s0 = names.index(start)
    else:
        raise ParameterError(f"start={start!r}: not a state of task {ind.task.name!r}")
    n = P.shape[0]
    counts = np.diff(P.indptr)
    if np.any(counts == 0):
        bad = int(np.flatnonzero(counts == 0)[0])
        raise ParameterError(f"state {names[bad]!r} has no successor in the chain; expected "
                             "every row to be a distribution")
    # per-row cumulative sums: global cumsum minus the row's offset
    c = np.cumsum(P.data)
    row_of = np.repeat(np.arange(n), counts)
    offset = np.concatenate([[0.0], c])[P.indptr[:-1]]
    cum = c - offset[row_of]
    cum[P.indptr[1:] - 1] = 1.0
    # global key: row index + cumulative value in (0, 1], so one searchsorted finds the entry
    return ChainParams(key=row_of + cum, succ=P.indices, goal=ind.goal, start=s0,
                       start_state=names[s0], task=ind.task.name)


def chain_init(params: ChainParams, n: int, rng: np.random.Generator) -> tuple[np.ndarray]:
    """Starting states of ``n`` episodes: the start state, as int64.

    Parameters
    ----------
    params : ChainParams
    n : int
    rng : numpy.random.Generator
        Unused (the start is fixed).

    Returns
    -------
    tuple of ndarray
        One int64 array of shape ``(n,)``.
    """
    return (np.full(n, params.start, dtype=np.int64),)


def chain_step(params: ChainParams, state: tuple[np.ndarray, ...], rng: np.random.Generator
               ) -> tuple[tuple[np.ndarray], np.ndarray]:
    """One induced step for a batch of episodes: next states by one ``searchsorted``.

    Parameters
    ----------
    params : ChainParams
    state : tuple of ndarray
        The current states (int64, shape ``(n,)``).
    rng : numpy.random.Generator
        One uniform per episode.

    Returns
    -------
    (state, done)
        The next states, and which of them are goal states.
    """
    (s,) = state
    u = rng.random(s.shape[0])
    k = np.searchsorted(params.key, s + u, side="left")
    nxt = params.succ[k]
    return (nxt,), params.goal[nxt]


def simulate(
    ind: InducedModel,
    adversary: AdversaryPolicy | None = None,
    *,
    n_episodes: int,
    horizon: int,
    start: str | None = None,
    rng: RNGLike = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    backend: Any = "serial",
    scheduler: str | None = None,
    n_workers: int | None = None,
    store: str | Path | None = None,
    progress: bool | None = None,
) -> SimulationResult:
    """Simulate ``n_episodes`` runs of ``ind`` under ``adversary`` (default: the worst one).

    Parameters
    ----------
    ind : InducedModel
    adversary : AdversaryPolicy, optional
        A memoryless adversary; default :func:`jostle.analysis.worst_adversary`.
    n_episodes : int
        Number of runs (at least 1).
    horizon : int
        Step limit in induced steps (runs still out then are censored).
    start : str, optional
        Start state (default: the first state of the start knowledge state).
    rng : Generator, int, SeedSequence or None
        Root randomness; chunk ``i`` uses child ``i`` of ``SeedSequence(rng).spawn(n_chunks)``.
    chunk_size, backend, scheduler, n_workers, store, progress
        As for :func:`jostle.mc.engine.simulate`; the numbers depend on ``chunk_size`` only.

    Returns
    -------
    SimulationResult
        ``steps`` are induced steps to the goal; ``params`` is the :class:`ChainParams`.

    Examples
    --------
    Uniform random actions on the three-state task of figure 1.17 reach the goal in a geometric
    number of steps with mean 2 against every adversary (thesis figure 1.17):

    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> from jostle.tasks import three_state
    >>> task = three_state()
    >>> res = simulate(induce(task, uniform(task)), n_episodes=10_000, horizon=1000, rng=0)
    >>> res.n_censored, res.ci95[0] < 2.0 < res.ci95[1]
    (0, True)
    """
    n_episodes = check_int("n_episodes", n_episodes, minimum=1)
    horizon = check_int("horizon", horizon, minimum=0)
    params = chain_params(ind, adversary, start=start)
    if horizon == 0 or params.goal[params.start]:
        # nothing to simulate: every run is at the goal at step 0, or censored there
        n_chunks = -(-n_episodes // check_int("chunk_size", chunk_size, minimum=1))
        _, entropy = root_and_entropy(rng)
        return SimulationResult(
            steps=np.zeros(n_episodes, dtype=np.int64),
            success=np.full(n_episodes, bool(params.goal[params.start])), horizon=horizon,
            chunk_size=chunk_size, n_chunks=n_chunks, entropy=entropy, episode_steps=0,
            params=params)
    return _engine_simulate(chain_step, chain_init, params, n_episodes=n_episodes,
                            horizon=horizon, rng=rng, chunk_size=chunk_size, backend=backend,
                            scheduler=scheduler, n_workers=n_workers, store=store,
                            progress=progress)
