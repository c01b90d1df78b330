"""The batched Monte-Carlo engine: chunks, child seeds, censoring (design §1.8).

A *step function* is a pure module-level callable ``step(params, state, rng) -> (state, done)``
over a batch: ``state`` is a tuple of float64 arrays whose leading axis is the episode, ``done`` a
boolean array marking episodes that reached the goal on this step.  An *init function*
``init(params, n, rng) -> state`` draws ``n`` starting states.  Both must pickle (module-level
functions, frozen dataclass parameters) to run on Dask.

Randomness: the episodes are cut into chunks of ``chunk_size`` (the last one shorter), chunk ``i``
draws everything from child ``i`` of ``SeedSequence(entropy).spawn(n_chunks)``; in a sweep, point
``p`` uses child ``p`` of the root and its chunks the children of that.  Chunking depends only on
``n_episodes`` and ``chunk_size``, never on the backend or the number of workers, so the same seed
gives the same numbers bit for bit wherever the chunks run.

Censoring: an episode still running after ``horizon`` steps is *censored*; it is recorded with
``success=False`` and ``steps=horizon``, and any mean over censored runs is a lower bound.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from jostle._atomic import atomic_write_bytes, atomic_write_json
from jostle._rng import RNGLike, as_seed_sequence, entropy_of
from jostle.errors import ParameterError

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "ChunkResult",
    "ChunkStore",
    "GeometricParams",
    "InitFunction",
    "SimulationResult",
    "StepFunction",
    "SweepResult",
    "WorkUnit",
    "geometric_init",
    "geometric_step",
    "run_chunk",
    "simulate",
    "sweep",
]

#: Episodes per chunk unless told otherwise.  Fixed, so results never depend on the worker count.
DEFAULT_CHUNK_SIZE: int = 32768

State = tuple[np.ndarray, ...]


class StepFunction(Protocol):
    """``step(params, state, rng) -> (state, done)`` over a batch of episodes."""

    def __call__(self, params: Any, state: State, rng: np.random.Generator
                 ) -> tuple[State, np.ndarray]: ...


class InitFunction(Protocol):
    """``init(params, n, rng) -> state`` drawing ``n`` starting states."""

    def __call__(self, params: Any, n: int, rng: np.random.Generator) -> State: ...


def _positive_int(name: str, value: Any, *, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < minimum:
        raise ParameterError(f"{name}={value!r}: expected an integer of at least {minimum}")
    return int(value)


@dataclass(frozen=True)
class WorkUnit:
    """One (parameter point, chunk) with its pre-spawned child seed: the unit of work."""

    point: int
    chunk: int
    n_episodes: int
    seed: np.random.SeedSequence
    step: Callable[..., Any]
    init: Callable[..., Any]
    params: Any
    horizon: int
    compact_fraction: float = 0.25

    @property
    def key(self) -> str:
        """File-name key of the unit, ``p00003_c00012``."""
        return f"p{self.point:05d}_c{self.chunk:05d}"


@dataclass(frozen=True, eq=False)
class ChunkResult:
    """What one chunk returns: per-episode steps and success, and the steps actually simulated."""

    point: int
    chunk: int
    steps: np.ndarray
    success: np.ndarray
    episode_steps: int

    def __post_init__(self) -> None:
        steps = np.ascontiguousarray(self.steps, dtype=np.int64)
        success = np.ascontiguousarray(self.success, dtype=bool)
        if steps.shape != success.shape or steps.ndim != 1:
            raise ParameterError(
                f"chunk {self.chunk}: steps {steps.shape} and success {success.shape} must be "
                "1-D of equal length"
            )
        steps.setflags(write=False)
        success.setflags(write=False)
        object.__setattr__(self, "steps", steps)
        object.__setattr__(self, "success", success)

    def to_bytes(self) -> bytes:
        """An ``.npz`` serialisation (what :class:`ChunkStore` writes)."""
        buf = io.BytesIO()
        np.savez(buf, point=self.point, chunk=self.chunk, steps=self.steps, success=self.success,
                 episode_steps=self.episode_steps)
        return buf.getvalue()

    @classmethod
    def from_file(cls, path: Path) -> ChunkResult:
        """Read a chunk written by :meth:`to_bytes`."""
        with np.load(path) as z:
            return cls(point=int(z["point"]), chunk=int(z["chunk"]), steps=z["steps"],
                       success=z["success"], episode_steps=int(z["episode_steps"]))


def _take(state: State, idx: np.ndarray) -> State:
    return tuple(a[idx] for a in state)


def run_chunk(unit: WorkUnit) -> ChunkResult:
    """Simulate one chunk: step every live episode until it finishes or the horizon passes.

    Finished episodes are dropped from the batch (compaction) once they make up
    ``unit.compact_fraction`` of it, so the work stays proportional to the live episodes; between
    compactions a finished episode's later steps are ignored (its first success counts).

    Parameters
    ----------
    unit : WorkUnit
        The chunk to run.

    Returns
    -------
    ChunkResult
        ``steps[i]`` is the step at which episode ``i`` first reported ``done`` (1-based), or
        ``horizon`` when it was censored (``success[i]`` False).
    """
    rng = np.random.default_rng(unit.seed)
    n = unit.n_episodes
    state = tuple(np.asarray(a, dtype=np.float64) for a in unit.init(unit.params, n, rng))
    for a in state:
        if a.shape[:1] != (n,):
            raise ParameterError(
                f"init returned an array of shape {a.shape}; expected a leading axis of {n}"
            )
    steps = np.full(n, unit.horizon, dtype=np.int64)
    success = np.zeros(n, dtype=bool)
    ids = np.arange(n)  # episode id of each batch row
    live = np.ones(n, dtype=bool)  # batch rows not yet finished
    n_live = n
    simulated = 0
    for k in range(1, unit.horizon + 1):
        if n_live == 0:
            break
        simulated += n_live
        state, done = unit.step(unit.params, state, rng)
        done = np.asarray(done, dtype=bool)
        new = done & live
        if new.any():
            hit = ids[new]
            steps[hit] = k
            success[hit] = True
            live &= ~new
            n_live = int(np.count_nonzero(live))
            if n_live <= (1.0 - unit.compact_fraction) * live.size:
                keep = np.flatnonzero(live)
                state = _take(state, keep)
                ids = ids[keep]
                live = np.ones(keep.size, dtype=bool)
    return ChunkResult(point=unit.point, chunk=unit.chunk, steps=steps, success=success,
                       episode_steps=simulated)


def _z95() -> float:
    return 1.959963984540054


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of a batch of episodes from one parameter point.

    Attributes
    ----------
    steps : ndarray of int64, shape (n_episodes,)
        Steps to success; ``horizon`` for a censored episode.
    success : ndarray of bool, shape (n_episodes,)
        Whether the episode reached the goal within the horizon.
    horizon : int
        The step limit.
    chunk_size, n_chunks : int
        The chunking (fixed by ``n_episodes`` and ``chunk_size`` only).
    entropy : int or None
        Root seed entropy, when it can be recovered.
    episode_steps : int
        Episode-steps actually simulated (for throughput figures).
    params : Any
        The parameter point.
    """

    steps: np.ndarray
    success: np.ndarray
    horizon: int
    chunk_size: int
    n_chunks: int
    entropy: int | None
    episode_steps: int
    params: Any = None

    def __post_init__(self) -> None:
        steps = np.ascontiguousarray(self.steps, dtype=np.int64)
        success = np.ascontiguousarray(self.success, dtype=bool)
        if steps.shape != success.shape or steps.ndim != 1 or steps.size == 0:
            raise ParameterError("steps and success must be non-empty 1-D arrays of equal length")
        steps.setflags(write=False)
        success.setflags(write=False)
        object.__setattr__(self, "steps", steps)
        object.__setattr__(self, "success", success)

    def __repr__(self) -> str:
        return (f"SimulationResult(n_episodes={self.n_episodes}, mean={self.mean:.6g}, "
                f"n_censored={self.n_censored}, horizon={self.horizon})")

    @property
    def n_episodes(self) -> int:
        """Number of episodes."""
        return int(self.steps.size)

    @property
    def n_censored(self) -> int:
        """Episodes cut off by the horizon."""
        return int(self.n_episodes - np.count_nonzero(self.success))

    @property
    def success_rate(self) -> float:
        """Fraction of episodes that reached the goal within the horizon."""
        return float(np.count_nonzero(self.success)) / self.n_episodes

    @property
    def mean_is_lower_bound(self) -> bool:
        """True when some episode was censored: :attr:`mean` then only bounds E[T] from below."""
        return self.n_censored > 0

    @property
    def mean(self) -> float:
        """Mean steps, censored episodes counted at the horizon (a lower bound if any)."""
        return float(self.steps.mean(dtype=np.float64))

    @property
    def std(self) -> float:
        """Sample standard deviation of the steps (ddof=1; 0 for one episode)."""
        if self.n_episodes < 2:
            return 0.0
        return float(self.steps.astype(np.float64).std(ddof=1))

    @property
    def ci95(self) -> tuple[float, float]:
        """Normal-approximation 95% confidence interval for the mean (CLT, ``n`` large)."""
        half = _z95() * self.std / math.sqrt(self.n_episodes)
        return (self.mean - half, self.mean + half)

    def quantiles(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Empirical quantiles of the time to success (inverted-CDF rule).

        A quantile that falls among censored episodes is ``inf`` (it lies beyond the horizon).
        """
        qs = np.asarray(q, dtype=np.float64)
        if np.any((qs < 0) | (qs > 1)):
            raise ParameterError(f"q={q!r}: expected probabilities in [0, 1]")
        t = np.where(self.success, self.steps, np.iinfo(np.int64).max)
        vals = np.quantile(t, qs, method="inverted_cdf")
        return np.where(vals == np.iinfo(np.int64).max, np.inf, vals.astype(np.float64))

    def cdf(self) -> tuple[np.ndarray, np.ndarray]:
        """The empirical distribution: ``(k, P[T <= k])`` for k = 1..horizon at success steps."""
        k, counts = np.unique(self.steps[self.success], return_counts=True)
        return k, np.cumsum(counts) / self.n_episodes

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (no per-episode arrays)."""
        q = self.quantiles([0.1, 0.25, 0.5, 0.75, 0.9, 0.99])
        return {
            "n_episodes": self.n_episodes,
            "mean": self.mean,
            "ci95": list(self.ci95),
            "std": self.std,
            "quantiles": {"0.1": q[0], "0.25": q[1], "0.5": q[2], "0.75": q[3], "0.9": q[4],
                          "0.99": q[5]},
            "n_censored": self.n_censored,
            "mean_is_lower_bound": self.mean_is_lower_bound,
            "horizon": self.horizon,
            "chunk_size": self.chunk_size,
            "n_chunks": self.n_chunks,
            "entropy": self.entropy,
        }

    def to_dict(self, *, arrays: bool = False) -> dict[str, Any]:
        """JSON-ready dictionary; with ``arrays`` the per-episode steps and success too."""
        d = self.summary()
        to_d = getattr(self.params, "to_dict", None)
        d["params"] = to_d() if callable(to_d) else repr(self.params)
        if arrays:
            d["steps"] = self.steps.tolist()
            d["success"] = self.success.tolist()
        return d


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Results of a sweep: one :class:`SimulationResult` per parameter point, in point order."""

    results: tuple[SimulationResult, ...]
    entropy: int | None
    n_computed: int = 0
    n_loaded: int = 0
    backend: str = "serial"
    labels: tuple[Any, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.results)

    def __getitem__(self, i: int) -> SimulationResult:
        return self.results[i]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"entropy": self.entropy, "backend": self.backend, "n_computed": self.n_computed,
                "n_loaded": self.n_loaded, "points": [r.to_dict() for r in self.results],
                "labels": list(self.labels)}


class ChunkStore:
    """A folder of finished chunks, each written atomically, for resumable sweeps.

    A manifest (``sweep.json``) holds a fingerprint of the sweep (step and init functions,
    parameter points, episodes, horizon, chunk size, root seed); a store whose fingerprint differs
    is refused rather than mixed.  Chunk ``(p, c)`` lives in ``p{p:05d}_c{c:05d}.npz``.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def open(self, fingerprint: dict[str, Any]) -> None:
        """Create the store or check that it belongs to the same sweep."""
        manifest = self.path / "sweep.json"
        digest = hashlib.sha256(json.dumps(fingerprint, sort_keys=True).encode()).hexdigest()
        if manifest.exists():
            old = json.loads(manifest.read_text())
            if old.get("digest") != digest:
                raise ParameterError(
                    f"store {str(self.path)!r} holds chunks of a different sweep "
                    f"(digest {old.get('digest', '?')[:12]}, expected {digest[:12]}); "
                    "use another folder or delete it"
                )
            return
        self.path.mkdir(parents=True, exist_ok=True)
        atomic_write_json(manifest, {"digest": digest, "fingerprint": fingerprint})

    def file(self, unit: WorkUnit) -> Path:
        """Where a unit's result is stored."""
        return self.path / f"{unit.key}.npz"

    def load(self, unit: WorkUnit) -> ChunkResult | None:
        """The stored result of ``unit``, or None when absent or unreadable."""
        f = self.file(unit)
        if not f.exists():
            return None
        try:
            res = ChunkResult.from_file(f)
        except (OSError, ValueError, KeyError):
            return None
        if res.steps.size != unit.n_episodes:
            return None
        return res

    def save(self, unit: WorkUnit, result: ChunkResult) -> None:
        """Store ``result`` atomically."""
        atomic_write_bytes(self.file(unit), result.to_bytes())


def _fingerprint(step: Any, init: Any, points: Sequence[Any], n_episodes: int, horizon: int,
                 chunk_size: int, root: np.random.SeedSequence) -> dict[str, Any]:
    def name(f: Any) -> str:
        return f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', repr(f))}"

    return {
        "step": name(step), "init": name(init), "points": [repr(p) for p in points],
        "n_episodes": n_episodes, "horizon": horizon, "chunk_size": chunk_size,
        "entropy": str(root.entropy), "spawn_key": list(root.spawn_key),
    }


def _units(step: Any, init: Any, points: Sequence[Any], n_episodes: int, horizon: int,
           chunk_size: int, root: np.random.SeedSequence, single: bool) -> list[WorkUnit]:
    n_chunks = math.ceil(n_episodes / chunk_size)
    point_seeds = [root] if single else root.spawn(len(points))
    units = []
    for p, (params, pseed) in enumerate(zip(points, point_seeds)):
        for c, cseed in enumerate(pseed.spawn(n_chunks)):
            n = min(chunk_size, n_episodes - c * chunk_size)
            units.append(WorkUnit(point=p, chunk=c, n_episodes=n, seed=cseed, step=step,
                                  init=init, params=params, horizon=horizon))
    return units


def sweep(
    step: StepFunction,
    init: InitFunction,
    points: Sequence[Any],
    *,
    n_episodes: int,
    horizon: int,
    rng: RNGLike = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    backend: Any = "serial",
    scheduler: str | None = None,
    n_workers: int | None = None,
    store: str | Path | None = None,
    progress: bool | None = None,
    labels: Sequence[Any] = (),
    _single: bool = False,
) -> SweepResult:
    """Run ``n_episodes`` episodes at every parameter point, chunk by chunk.

    Parameters
    ----------
    step : callable
        Module-level ``step(params, state, rng) -> (state, done)``.
    init : callable
        Module-level ``init(params, n, rng) -> state``.
    points : sequence
        Parameter points (picklable, with a deterministic ``repr`` for the store fingerprint).
    n_episodes : int
        Episodes per point.
    horizon : int
        Step limit per episode; episodes still running are censored.
    rng : int, SeedSequence, Generator or None
        Root randomness; point ``p`` uses child ``p`` of it and its chunks that child's children.
    chunk_size : int
        Episodes per chunk (default :data:`DEFAULT_CHUNK_SIZE`).
    backend : {"serial", "dask"} or a backend object
        Where the chunks run (see :mod:`jostle.mc.backends`).
    scheduler : str, optional
        Dask scheduler address (default: a LocalCluster for the call).
    n_workers : int, optional
        Workers of the LocalCluster (default: the number of cores).
    store : path, optional
        Folder for finished chunks; chunks found there are loaded, not recomputed.
    progress : bool, optional
        Show a progress bar on stderr (default: only when stderr is a terminal).
    labels : sequence
        Optional labels of the points, kept in the result.

    Returns
    -------
    SweepResult
        One :class:`SimulationResult` per point, identical whatever the backend and worker count.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.3.
    """
    from jostle._progress import progress as _progress
    from jostle.mc.backends import get_backend

    n_episodes = _positive_int("n_episodes", n_episodes)
    horizon = _positive_int("horizon", horizon)
    chunk_size = _positive_int("chunk_size", chunk_size)
    points = list(points)
    if not points:
        raise ParameterError("points=[]: expected at least one parameter point")
    root = as_seed_sequence(rng)
    entropy = entropy_of(rng) if not isinstance(rng, np.random.Generator) else None
    if entropy is None and isinstance(root.entropy, int):
        entropy = int(root.entropy)
    units = _units(step, init, points, n_episodes, horizon, chunk_size, root, _single)
    chunk_store = None
    if store is not None:
        chunk_store = ChunkStore(store)
        chunk_store.open(_fingerprint(step, init, points, n_episodes, horizon, chunk_size, root))
    done: dict[tuple[int, int], ChunkResult] = {}
    todo: list[WorkUnit] = []
    for u in units:
        got = chunk_store.load(u) if chunk_store is not None else None
        if got is not None:
            done[(u.point, u.chunk)] = got
        else:
            todo.append(u)
    n_loaded = len(done)
    be = get_backend(backend, scheduler=scheduler, n_workers=n_workers)
    results_iter = be.map(run_chunk, todo)
    by_key = {(u.point, u.chunk): u for u in todo}
    for res in _progress(results_iter, total=len(todo), desc="chunks", enabled=progress):
        unit = by_key.get((res.point, res.chunk))
        if unit is None:
            raise ParameterError(f"chunk (point={res.point}, chunk={res.chunk}) was not scheduled")
        if chunk_store is not None:
            chunk_store.save(unit, res)
        done[(res.point, res.chunk)] = res
    n_chunks = math.ceil(n_episodes / chunk_size)
    out = []
    for p, params in enumerate(points):
        parts = [done[(p, c)] for c in range(n_chunks)]
        out.append(SimulationResult(
            steps=np.concatenate([r.steps for r in parts]),
            success=np.concatenate([r.success for r in parts]),
            horizon=horizon, chunk_size=chunk_size, n_chunks=n_chunks, entropy=entropy,
            episode_steps=int(sum(r.episode_steps for r in parts)), params=params,
        ))
    return SweepResult(results=tuple(out), entropy=entropy, n_computed=len(todo),
                       n_loaded=n_loaded, backend=be.name, labels=tuple(labels))


def simulate(
    step: StepFunction,
    init: InitFunction,
    params: Any,
    *,
    n_episodes: int,
    horizon: int,
    rng: RNGLike = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    backend: Any = "serial",
    scheduler: str | None = None,
    n_workers: int | None = None,
    store: str | Path | None = None,
    progress: bool | None = None,
) -> SimulationResult:
    """Run ``n_episodes`` episodes at one parameter point (chunk ``i`` uses child ``i`` of ``rng``).

    Parameters
    ----------
    step : callable
        Module-level ``step(params, state, rng) -> (state, done)``.
    init : callable
        Module-level ``init(params, n, rng) -> state``.
    params : Any
        The parameter point (picklable).
    n_episodes : int
        Number of episodes.
    horizon : int
        Step limit; episodes still running are censored.
    rng : int, SeedSequence, Generator or None
        Root randomness; chunk ``i`` uses child ``i`` of ``SeedSequence(rng).spawn(n_chunks)``.
    chunk_size : int
        Episodes per chunk.
    backend : {"serial", "dask"} or a backend object
        Where the chunks run.
    scheduler : str, optional
        Dask scheduler address.
    n_workers : int, optional
        LocalCluster workers.
    store : path, optional
        Folder of finished chunks (resumable runs).
    progress : bool, optional
        Progress bar on stderr (default: only on a terminal).

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> res = simulate(geometric_step, geometric_init, GeometricParams(1.0), n_episodes=10,
    ...                horizon=5, rng=0)
    >>> res.mean, res.n_censored
    (1.0, 0)

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.3.
    """
    return sweep(step, init, [params], n_episodes=n_episodes, horizon=horizon, rng=rng,
                 chunk_size=chunk_size, backend=backend, scheduler=scheduler,
                 n_workers=n_workers, store=store, progress=progress, _single=True)[0]


@dataclass(frozen=True)
class GeometricParams:
    """A reference model for the engine: every step succeeds with probability ``p``.

    Its time to success is geometric, ``E[T] = 1/p`` and ``Var[T] = (1 - p)/p²``, so calibrated
    tests of the engine need no other model (design §2.11).
    """

    p: float = 0.5

    def __post_init__(self) -> None:
        if not (isinstance(self.p, float | int) and 0.0 < float(self.p) <= 1.0):
            raise ParameterError(f"p={self.p!r}: expected a success probability in (0, 1]")
        object.__setattr__(self, "p", float(self.p))


def geometric_init(params: GeometricParams, n: int, rng: np.random.Generator) -> State:
    """Starting state of the reference model: a step counter per episode.

    Parameters
    ----------
    params : GeometricParams
        The model.
    n : int
        Number of episodes.
    rng : numpy.random.Generator
        Unused (the start is deterministic).

    Returns
    -------
    tuple of ndarray
        One zero array of shape ``(n,)``.
    """
    return (np.zeros(n),)


def geometric_step(params: GeometricParams, state: State, rng: np.random.Generator
                   ) -> tuple[State, np.ndarray]:
    """One step of the reference model: success with probability ``p``, independently.

    Parameters
    ----------
    params : GeometricParams
        The model.
    state : tuple of ndarray
        The step counters.
    rng : numpy.random.Generator
        Randomness (one uniform per episode).

    Returns
    -------
    (state, done)
        Counters plus one, and the successes.
    """
    (count,) = state
    return (count + 1.0,), np.asarray(rng.random(count.shape[0]) < params.p, dtype=bool)
