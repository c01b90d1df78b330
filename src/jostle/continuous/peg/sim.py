"""The randomized peg-in-hole's batched step function on :mod:`jostle.mc`, and trajectories (thesis ch. 1.1).

:func:`run_trials` runs :func:`peg_step` on the engine (any backend, the same numbers for the
same seed), keeping each run's final state, from which :class:`PegTrials` reads its per-run
records.  See :mod:`jostle.continuous.peg` for the model's description and the thesis references.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_seed_sequence
from jostle._validate import check_int
from jostle.continuous.peg.geometry import fits, quadrant_of
from jostle.continuous.peg.model import (
    PegParams,
    camera_reading,
    draw_calibration,
    execute_motion,
    random_motion,
    spiral_offset,
    uniform_pose,
)
from jostle.errors import ParameterError
from jostle.mc.engine import simulate

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "QUADRANTS",
    "PegTrials",
    "Trajectory",
    "peg_init",
    "peg_step",
    "run_trials",
    "trajectories",
]

#: Quadrant labels, counter-clockwise from +x,+y about the hole's centre.
QUADRANTS: tuple[str, ...] = ("Q1", "Q2", "Q3", "Q4")
#: Episodes per chunk for the peg (chunk i draws from child i of the root SeedSequence); smaller
#: than the engine's default, as a peg run's state is 13 arrays, three of them rows of 3 to 20.
DEFAULT_CHUNK_SIZE: int = 4096

# --- state layout: a tuple of float64 arrays with a leading episode axis -------------------------
_X, _Y, _TH = 0, 1, 2  # pose
_CAL = 3  # (n, 4) calibration bias
_IN = 4  # 1.0 once the peg has dropped in
_STATUS = 5  # 0 running, 1 recognised (success), 2 false recognition
_START = 6  # (n, 3) start pose
_QSTART = 7  # start quadrant 1-4
_NSENSED = 8
_NOTHER = 9  # random, fallback or spiral motions
_K = 10  # spiral index
_TRANS = 11  # (n, 20) quadrant transition counts: from q (0-3) * 5 + to (0-3 quadrant, 4 IN)
_MOTIONS = 12  # passes of the loop so far
_N_STATE = 13

_RUNNING, _SUCCESS, _FALSE = 0.0, 1.0, 2.0


def peg_init(params: PegParams, n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Initial states of ``n`` runs: start pose uniform in the start disc, calibration bias.

    Parameters
    ----------
    params : PegParams
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    tuple of ndarray
        The state tuple :func:`peg_step` works on.
    """
    start = uniform_pose(params.start_radius, params.start_rot_deg, n, rng=rng)
    cal = draw_calibration(params, n, rng=rng)
    zeros = np.zeros(n)
    state: list[np.ndarray] = [zeros] * _N_STATE
    state[_X], state[_Y], state[_TH] = start[:, 0].copy(), start[:, 1].copy(), start[:, 2].copy()
    state[_CAL] = cal
    state[_IN] = fits(params.rect, start).astype(np.float64)
    state[_STATUS] = zeros.copy()
    state[_START] = start
    state[_QSTART] = quadrant_of(start[:, :2]).astype(np.float64)
    state[_NSENSED] = zeros.copy()
    state[_NOTHER] = zeros.copy()
    state[_K] = zeros.copy()
    state[_TRANS] = np.zeros((n, 20))
    state[_MOTIONS] = zeros.copy()
    return tuple(state)


def _choose(params: PegParams, pose: np.ndarray, k: np.ndarray, start: np.ndarray,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The strategy's command for poses not yet in: ``(command, sensed, absolute, k_next)``.

    ``absolute`` marks spiral targets (absolute poses, not relative motions).
    """
    n = pose.shape[0]
    if params.strategy == "spiral":
        # the robot knows its own pose in its own frame: it goes to the next spiral point about
        # the start (the open-loop estimate of the hole), keeping the start rotation
        k_next = k + 1.0
        off = spiral_offset(params, k_next)
        target = np.column_stack([start[:, :2] + off, start[:, 2]])
        return target, np.zeros(n, dtype=bool), np.ones(n, dtype=bool), k_next
    reading = camera_reading(params, pose, rng=rng)
    useful = reading.useful
    if params.strategy == "randomized":
        other = random_motion(params, n, rng=rng)
    else:
        a = math.radians(params.fallback_angle_deg)
        other = np.tile([params.random_step * math.cos(a), params.random_step * math.sin(a), 0.0],
                        (n, 1))
    command = np.where(useful[:, None], reading.motion, other)
    return command, useful, np.zeros(n, dtype=bool), k


def peg_step(params: PegParams, state: tuple[np.ndarray, ...],
             rng: np.random.Generator) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """One pass of the loop for a batch of runs (engine-shaped step function).

    Picture: a peg that has dropped in is recognised (``done``); otherwise the picture may show
    a false slit (run ends, not done); otherwise the strategy commands a motion, the motion is
    executed with control error and the peg drops in if it then fits.

    Parameters
    ----------
    params : PegParams
    state : tuple of ndarray
        From :func:`peg_init` or a previous call (not modified).
    rng : numpy.random.Generator

    Returns
    -------
    (state, done) : tuple
        The new state, and where the run was recognised as inserted on this pass.
    """
    st = list(state)
    n = st[_X].shape[0]
    running = st[_STATUS] == _RUNNING
    inside = st[_IN] > 0.5
    u_fp = rng.random(n)
    done = running & inside
    false = running & ~inside & (u_fp < params.false_positive)
    move = running & ~inside & ~false
    status = st[_STATUS].copy()
    status[done] = _SUCCESS
    status[false] = _FALSE
    st[_STATUS] = status
    st[_MOTIONS] = st[_MOTIONS] + running
    idx = np.flatnonzero(move)
    if idx.size:
        pose = np.column_stack([st[_X][idx], st[_Y][idx], st[_TH][idx]])
        command, sensed, absolute, k_next = _choose(params, pose, st[_K][idx],
                                                    st[_START][idx], rng)
        if absolute.all():
            hop = command - pose
            moved = execute_motion(params, pose, hop, st[_CAL][idx] * 0.0, sensed, rng=rng)
        else:
            moved = execute_motion(params, pose, command, st[_CAL][idx], sensed, rng=rng)
        now_in = fits(params.rect, moved)
        q_from = quadrant_of(pose[:, :2]) - 1
        q_to = np.where(now_in, 4, quadrant_of(moved[:, :2]) - 1)
        trans = st[_TRANS].copy()
        trans[idx, q_from * 5 + q_to] += 1.0
        st[_TRANS] = trans
        for j, col in ((_X, 0), (_Y, 1), (_TH, 2)):
            a = st[j].copy()
            a[idx] = moved[:, col]
            st[j] = a
        ins = st[_IN].copy()
        ins[idx] = now_in
        st[_IN] = ins
        ns = st[_NSENSED].copy()
        ns[idx] += sensed
        st[_NSENSED] = ns
        no = st[_NOTHER].copy()
        no[idx] += ~sensed
        st[_NOTHER] = no
        kk = st[_K].copy()
        kk[idx] = k_next
        st[_K] = kk
    return tuple(st), done


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class PegTrials:
    """Per-run outcomes of a batch of peg-in-hole runs.

    Attributes
    ----------
    params : PegParams
    horizon : int
    motions : ndarray of int, shape (n,)
        Passes of the loop until the run ended (``horizon`` when censored).
    outcome : ndarray of int, shape (n,)
        0 inserted and recognised, 1 censored, 2 false recognition.
    start : ndarray, shape (n, 3)
    start_quadrant : ndarray of int, shape (n,)
        1-4.
    final : ndarray, shape (n, 3)
    calibration : ndarray, shape (n, 4)
    n_sensed, n_other : ndarray of int, shape (n,)
        Sensed motions and random (or fallback, or spiral) motions.
    transitions : ndarray of int, shape (4, 5)
        Counts of motions from quadrant ``i`` (rows Q1-Q4) to quadrant ``j`` or into the hole
        (column 4), summed over runs.
    entropy : int or None
        Root seed entropy.
    """

    params: PegParams
    horizon: int
    motions: np.ndarray
    outcome: np.ndarray
    start: np.ndarray
    start_quadrant: np.ndarray
    final: np.ndarray
    calibration: np.ndarray
    n_sensed: np.ndarray
    n_other: np.ndarray
    transitions: np.ndarray
    entropy: int | None = None

    def __post_init__(self) -> None:
        for name in ("motions", "outcome", "start", "start_quadrant", "final", "calibration",
                     "n_sensed", "n_other", "transitions"):
            object.__setattr__(self, name, _readonly(np.asarray(getattr(self, name))))

    @property
    def n_trials(self) -> int:
        """Number of runs."""
        return int(self.motions.size)

    @property
    def inserted(self) -> np.ndarray:
        """Runs that inserted the peg (and recognised it)."""
        return np.asarray(self.outcome == 0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (not the per-run arrays)."""
        return {"trials": self.n_trials, "horizon": self.horizon,
                "inserted": int(self.inserted.sum()),
                "censored": int((self.outcome == 1).sum()),
                "false_recognitions": int((self.outcome == 2).sum()),
                "transitions": self.transitions.tolist(), "strategy": self.params.strategy,
                "seed": self.entropy}


def run_trials(params: PegParams, *, n_episodes: int, horizon: int = 300, rng: RNGLike = None,
               chunk_size: int = DEFAULT_CHUNK_SIZE, backend: Any = "serial",
               progress: bool | None = None) -> PegTrials:
    """Run ``n_episodes`` peg-in-hole runs on the Monte-Carlo engine, keeping their final states.

    Parameters
    ----------
    params : PegParams
    n_episodes : int
    horizon : int
        Largest number of motions per run; longer runs are censored.
    rng : Generator, SeedSequence, int or None
        Chunk ``i`` draws from child ``i`` of ``SeedSequence(rng).spawn(n_chunks)``: this is
        ``jostle.mc.engine.simulate(peg_step, peg_init, params, keep_final=True, ...)``.
    chunk_size : int
        Runs per chunk (the numbers depend on it, never on the backend or the worker count).
    backend : {"serial", "dask"} or a backend object
        Where the chunks run (see :mod:`jostle.mc.backends`).
    progress : bool or None
        Progress bar on stderr (default: only on a terminal).

    Returns
    -------
    PegTrials

    Raises
    ------
    ParameterError
        If ``n_episodes``, ``horizon`` or ``chunk_size`` is not a positive integer.
    """
    n_episodes = check_int("n_episodes", n_episodes, minimum=1)
    horizon = check_int("horizon", horizon, minimum=1)
    chunk_size = check_int("chunk_size", chunk_size, minimum=1)
    res = simulate(peg_step, peg_init, params, n_episodes=n_episodes, horizon=horizon, rng=rng,
                   chunk_size=chunk_size, backend=backend, progress=progress, keep_final=True)
    assert res.final is not None
    cat = res.final
    status = cat[_STATUS]
    outcome = np.where(status == _SUCCESS, 0, np.where(status == _FALSE, 2, 1)).astype(np.int64)
    motions = np.where(outcome == 1, horizon, cat[_MOTIONS]).astype(np.int64)
    return PegTrials(
        params=params, horizon=horizon, motions=motions, outcome=outcome, start=cat[_START],
        start_quadrant=cat[_QSTART].astype(np.int64),
        final=np.column_stack([cat[_X], cat[_Y], cat[_TH]]), calibration=cat[_CAL],
        n_sensed=cat[_NSENSED].astype(np.int64), n_other=cat[_NOTHER].astype(np.int64),
        transitions=cat[_TRANS].sum(axis=0).reshape(4, 5).astype(np.int64),
        entropy=res.entropy)


# --- trajectories for figures and the CLI's ``run`` -------------------------------------------


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One run, step by step.

    Attributes
    ----------
    poses : ndarray, shape (m + 1, 3)
        Pose at each picture (the last one after the final motion).
    kinds : list of str
        Per motion: ``"sensed"``, ``"random"``, ``"fallback"`` or ``"spiral"``; the final
        ``"recognise"`` or ``"false"`` pass has no motion.
    outcome : str
        ``"inserted"``, ``"censored"`` or ``"false recognition"``.
    motions : int
        Passes of the loop (recognition included).
    calibration : ndarray, shape (4,)
    """

    poses: np.ndarray
    kinds: list[str]
    outcome: str
    motions: int
    calibration: np.ndarray
    start_quadrant: str = field(default="")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"poses": self.poses.tolist(), "kinds": list(self.kinds), "outcome": self.outcome,
                "motions": self.motions, "calibration": self.calibration.tolist(),
                "start_quadrant": self.start_quadrant}


def trajectories(params: PegParams | None = None, *, n_episodes: int = 8, horizon: int = 300,
                 rng: RNGLike = None, start: np.ndarray | None = None) -> list[Trajectory]:
    """Run a few episodes recording every pose and motion kind (one chunk, one generator).

    Parameters
    ----------
    params : PegParams, optional
    n_episodes : int
    horizon : int
    rng : Generator, SeedSequence, int or None
    start : ndarray, shape (n_episodes, 3), optional
        Start poses to use instead of random ones (calibrations are still drawn).

    Returns
    -------
    list of Trajectory
    """
    params = PegParams() if params is None else params
    n_episodes = check_int("n_episodes", n_episodes, minimum=1)
    horizon = check_int("horizon", horizon, minimum=1)
    gen = np.random.default_rng(as_seed_sequence(rng))
    state = peg_init(params, n_episodes, gen)
    if start is not None:
        try:
            s = np.asarray(start, dtype=np.float64).reshape(n_episodes, 3)
        except (TypeError, ValueError):
            raise ParameterError(f"start: expected an array of shape ({n_episodes}, 3) "
                                 "(x mm, y mm, theta rad)") from None
        if not np.all(np.isfinite(s)):
            raise ParameterError("start: expected finite poses (x mm, y mm, theta rad)")
        st = list(state)
        st[_X], st[_Y], st[_TH] = s[:, 0].copy(), s[:, 1].copy(), s[:, 2].copy()
        st[_START] = s.copy()
        st[_QSTART] = quadrant_of(s[:, :2]).astype(np.float64)
        st[_IN] = fits(params.rect, s).astype(np.float64)
        state = tuple(st)
    poses = [np.column_stack([state[_X], state[_Y], state[_TH]])]
    kinds: list[list[str]] = [[] for _ in range(n_episodes)]
    other = {"randomized": "random", "deterministic": "fallback", "spiral": "spiral"}[
        params.strategy]
    for _ in range(horizon):
        running = state[_STATUS] == _RUNNING
        if not running.any():
            break
        before_s = state[_NSENSED].copy()
        before_o = state[_NOTHER].copy()
        state, _done = peg_step(params, state, gen)
        poses.append(np.column_stack([state[_X], state[_Y], state[_TH]]))
        for j in np.flatnonzero(running).tolist():
            if state[_NSENSED][j] > before_s[j]:
                kinds[j].append("sensed")
            elif state[_NOTHER][j] > before_o[j]:
                kinds[j].append(other)
    out = []
    arr = np.stack(poses, axis=1)  # (n, steps+1, 3)
    for i in range(n_episodes):
        st_i = state[_STATUS][i]
        m = int(state[_MOTIONS][i])
        outcome = ("inserted" if st_i == _SUCCESS else
                   "false recognition" if st_i == _FALSE else "censored")
        n_moves = len(kinds[i])
        out.append(Trajectory(poses=_readonly(arr[i, : n_moves + 1].copy()), kinds=kinds[i],
                              outcome=outcome, motions=m,
                              calibration=_readonly(state[_CAL][i].copy()),
                              start_quadrant=QUADRANTS[int(state[_QSTART][i]) - 1]))
    return out
