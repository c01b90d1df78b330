"""The batched Monte-Carlo engine: chunks, child seeds, censoring (design §1.8).

A *step function* is a pure module-level callable ``step(params, state, rng) -> (state, done)``
over a batch: ``state`` is a tuple of numeric arrays (float64 as a rule, int64 for the discrete
chains of :mod:`jostle.sim`) whose leading axis is the episode, ``done`` a boolean array marking
episodes that reached the goal on this step.  An *init function* ``init(params, n, rng) -> state``
draws ``n`` starting states; given per-episode ``inputs`` (arrays with a leading episode axis,
e.g. fixed start poses), the engine slices them by chunk and calls
``init(params, n, rng, inputs=chunk_inputs)``.  Both must pickle (module-level functions, frozen
dataclass parameters) to run on Dask.

Final states: with ``keep_final`` the engine keeps each episode's state row at the step it first
reported ``done`` (at the horizon when censored) and returns it in
:attr:`SimulationResult.final`, so that a simulator can read per-episode records (counters,
outcome codes, end poses) that its step function keeps in the state.

A one-shot experiment (one attempt per episode, e.g. one guarded motion) is an episode of horizon 1:
``done`` marks the successes, and :attr:`SimulationResult.proportion` the success probability.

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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from jostle._atomic import atomic_write_bytes, atomic_write_json
from jostle._rng import RNGLike, root_and_entropy
from jostle._validate import check_int
from jostle.errors import ParameterError
from jostle.mc.results import SimulationResult, SweepResult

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
    """``init(params, n, rng) -> state`` drawing ``n`` starting states.

    An init run with per-episode ``inputs`` also takes them as the keyword ``inputs``.
    """

    def __call__(self, params: Any, n: int, rng: np.random.Generator) -> State: ...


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
    keep_final: bool = False
    inputs: tuple[np.ndarray, ...] | None = None

    @property
    def key(self) -> str:
        """File-name key of the unit, ``p00003_c00012``."""
        return f"p{self.point:05d}_c{self.chunk:05d}"


@dataclass(frozen=True, eq=False)
class ChunkResult:
    """What one chunk returns: per-episode steps and success, and the steps actually simulated.

    ``final`` holds the episodes' final states when the unit asked for them (``keep_final``).
    """

    point: int
    chunk: int
    steps: np.ndarray
    success: np.ndarray
    episode_steps: int
    final: tuple[np.ndarray, ...] | None = None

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
        if self.final is not None:
            object.__setattr__(self, "final", tuple(np.ascontiguousarray(a) for a in self.final))

    def to_bytes(self) -> bytes:
        """An ``.npz`` serialisation (what :class:`ChunkStore` writes)."""
        buf = io.BytesIO()
        arrays: dict[str, Any] = {"point": self.point, "chunk": self.chunk, "steps": self.steps,
                                  "success": self.success, "episode_steps": self.episode_steps}
        for j, a in enumerate(self.final or ()):
            arrays[f"final_{j}"] = a
        np.savez(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_file(cls, path: Path) -> ChunkResult:
        """Read a chunk written by :meth:`to_bytes`."""
        with np.load(path) as z:
            n_final = sum(1 for k in z.files if k.startswith("final_"))
            final = tuple(z[f"final_{j}"] for j in range(n_final)) if n_final else None
            return cls(point=int(z["point"]), chunk=int(z["chunk"]), steps=z["steps"],
                       success=z["success"], episode_steps=int(z["episode_steps"]), final=final)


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
        ``horizon`` when it was censored (``success[i]`` False); with ``unit.keep_final``,
        ``final`` holds each episode's state at that step.
    """
    rng = np.random.default_rng(unit.seed)
    n = unit.n_episodes
    if unit.inputs is None:
        raw = unit.init(unit.params, n, rng)
    else:
        raw = unit.init(unit.params, n, rng, inputs=unit.inputs)
    state = tuple(np.asarray(a) for a in raw)
    for a in state:
        if a.shape[:1] != (n,):
            raise ParameterError(
                f"init returned an array of shape {a.shape}; expected a leading axis of {n}"
            )
        if a.dtype.kind not in "biuf":
            raise ParameterError(f"init returned an array of dtype {a.dtype}; expected a number")
    # integer components (discrete states) are kept as they are, real ones in float64
    state = tuple(a if a.dtype.kind in "biu" else a.astype(np.float64, copy=False)
                  for a in state)
    final = [np.array(a, copy=True) for a in state] if unit.keep_final else None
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
            if final is not None:
                for f, a in zip(final, state):
                    f[hit] = a[new]
            live &= ~new
            n_live = int(np.count_nonzero(live))
            if n_live <= (1.0 - unit.compact_fraction) * live.size:
                keep = np.flatnonzero(live)
                state = _take(state, keep)
                ids = ids[keep]
                live = np.ones(keep.size, dtype=bool)
    if final is not None and n_live:
        for f, a in zip(final, state):
            f[ids[live]] = a[live]
    return ChunkResult(point=unit.point, chunk=unit.chunk, steps=steps, success=success,
                       episode_steps=simulated,
                       final=None if final is None else tuple(final))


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
            try:
                old = json.loads(manifest.read_text())
                if not isinstance(old, dict):
                    raise ValueError("not a JSON object")
            except (OSError, ValueError) as exc:  # a corrupt manifest: one line, not a traceback
                raise ParameterError(
                    f"store {str(self.path)!r}: its sweep.json is unreadable ({exc}); delete "
                    "the folder or use another") from None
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
        if res.steps.size != unit.n_episodes or (unit.keep_final and res.final is None):
            return None
        return res

    def save(self, unit: WorkUnit, result: ChunkResult) -> None:
        """Store ``result`` atomically."""
        atomic_write_bytes(self.file(unit), result.to_bytes())


def _fingerprint(step: Any, init: Any, points: Sequence[Any], n_episodes: int, horizon: int,
                 chunk_size: int, root: np.random.SeedSequence, keep_final: bool,
                 inputs: tuple[np.ndarray, ...] | None) -> dict[str, Any]:
    def name(f: Any) -> str:
        return f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', repr(f))}"

    out: dict[str, Any] = {
        "step": name(step), "init": name(init), "points": [repr(p) for p in points],
        "n_episodes": n_episodes, "horizon": horizon, "chunk_size": chunk_size,
        "entropy": str(root.entropy), "spawn_key": list(root.spawn_key),
    }
    if keep_final:  # only when set, so that stores written before the option keep their digest
        out["keep_final"] = True
    if inputs is not None:
        h = hashlib.sha256()
        for a in inputs:
            h.update(str((a.dtype.str, a.shape)).encode())
            h.update(np.ascontiguousarray(a).tobytes())
        out["inputs"] = h.hexdigest()
    return out


def _check_inputs(inputs: Sequence[Any] | None, n_episodes: int) -> tuple[np.ndarray, ...] | None:
    if inputs is None:
        return None
    arrays = tuple(np.asarray(a) for a in inputs)
    for a in arrays:
        if a.shape[:1] != (n_episodes,):
            raise ParameterError(
                f"inputs: an array of shape {a.shape}; expected a leading axis of "
                f"n_episodes={n_episodes}"
            )
    return arrays


def _units(step: Any, init: Any, points: Sequence[Any], n_episodes: int, horizon: int,
           chunk_size: int, root: np.random.SeedSequence, single: bool, keep_final: bool,
           inputs: tuple[np.ndarray, ...] | None) -> list[WorkUnit]:
    n_chunks = math.ceil(n_episodes / chunk_size)
    point_seeds = [root] if single else root.spawn(len(points))
    units = []
    for p, (params, pseed) in enumerate(zip(points, point_seeds)):
        for c, cseed in enumerate(pseed.spawn(n_chunks)):
            lo = c * chunk_size
            n = min(chunk_size, n_episodes - lo)
            part = None if inputs is None else tuple(a[lo:lo + n] for a in inputs)
            units.append(WorkUnit(point=p, chunk=c, n_episodes=n, seed=cseed, step=step,
                                  init=init, params=params, horizon=horizon,
                                  keep_final=keep_final, inputs=part))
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
    keep_final: bool = False,
    inputs: Sequence[Any] | None = None,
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
    keep_final : bool
        Keep every episode's final state (:attr:`SimulationResult.final`).
    inputs : sequence of array_like, optional
        Per-episode inputs, each with a leading axis of ``n_episodes`` (the same for every
        point); chunk ``i`` hands its slice to ``init(params, n, rng, inputs=...)``.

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

    n_episodes = check_int("n_episodes", n_episodes, minimum=1)
    horizon = check_int("horizon", horizon, minimum=1)
    chunk_size = check_int("chunk_size", chunk_size, minimum=1)
    points = list(points)
    if not points:
        raise ParameterError("points=[]: expected at least one parameter point")
    root, entropy = root_and_entropy(rng)
    keep_final = bool(keep_final)
    arrays = _check_inputs(inputs, n_episodes)
    units = _units(step, init, points, n_episodes, horizon, chunk_size, root, _single,
                   keep_final, arrays)
    chunk_store = None
    if store is not None:
        chunk_store = ChunkStore(store)
        chunk_store.open(_fingerprint(step, init, points, n_episodes, horizon, chunk_size, root,
                                      keep_final, arrays))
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
        final = None
        if keep_final:
            finals = [r.final for r in parts]
            if any(f is None for f in finals):
                raise ParameterError(f"point {p}: a chunk came back without its final states")
            final = tuple(np.concatenate(cols) for cols in zip(*finals))
        out.append(SimulationResult(
            steps=np.concatenate([r.steps for r in parts]),
            success=np.concatenate([r.success for r in parts]),
            horizon=horizon, chunk_size=chunk_size, n_chunks=n_chunks, entropy=entropy,
            episode_steps=int(sum(r.episode_steps for r in parts)), params=params, final=final,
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
    keep_final: bool = False,
    inputs: Sequence[Any] | None = None,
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
    keep_final : bool
        Keep every episode's final state (:attr:`SimulationResult.final`).
    inputs : sequence of array_like, optional
        Per-episode inputs (leading axis ``n_episodes``), sliced by chunk and handed to
        ``init(params, n, rng, inputs=...)``.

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
                 n_workers=n_workers, store=store, progress=progress, keep_final=keep_final,
                 inputs=inputs, _single=True)[0]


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
