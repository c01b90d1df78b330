"""The randomized peg-in-hole: a simulated camera-guided insertion with random motions (ch. 1.1).

The thesis's implemented system (thesis-ch1.txt L583-840) inserts a 31 x 18 mm peg into a
31.75 x 19 mm hole using only a camera above the assembly and random motions::

    REPEAT until the peg is in the hole:
      1. take a picture; 2. extract edges; 3. try to match them to the peg and the hole;
      4. IF they match reliably THEN move the peg towards the hole ELSE make a random motion.

This module runs that loop, and two baselines on the same simulator, for batches of episodes:

* ``"randomized"``: the thesis's strategy (the camera model is :mod:`.peg_model`, the geometry
  :mod:`.peg_geometry`);
* ``"deterministic"``: the same loop with a fixed fallback motion instead of the random one; it
  can cycle forever between a blind configuration and the one the camera sends it back from;
* ``"spiral"``: the blind spiral search of industrial controllers about the start, relying on the
  slit of light alone.

Counting (thesis-ch1.txt L791-797): one *motion* is one pass of the loop.  The peg drops in when a
motion leaves its footprint inside the hole; the next picture shows the slit of light and ends the
run, and that recognising pass counts as a motion ("two motions were required to actually insert
the peg, and one motion to recognize", L793-795).  A picture of a peg not yet in shows a slit with
probability ``false_positive``; that ends the run as a *false recognition*.  A run still going after
``horizon`` motions is *censored*.

The simulation is the pure step function :func:`peg_step` over a batch with the initial states of
:func:`peg_init`, in the shape of :mod:`jostle.mc.engine` (``jostle.mc.engine.simulate(peg_step,
peg_init, params, ...)`` runs it, on Dask too).  :func:`run_trials` runs the same chunks with the
same child seeds and compaction rule and also keeps every episode's final state (start, outcome,
calibration, quadrant transitions), which the engine's result does not carry.

:func:`experiment` gives motions to insertion by start quadrant with 95% confidence intervals and
the quadrant-level Markov estimate of L817-829: a chain estimated from the simulator's own
transition counts (:func:`markov_chain_task`), solved by the callable given as ``markov_solver``.
The foundation's engine (``jostle.analysis.expected_steps``) sits beside this module in the layer
order (design §1.11), so it is not imported here: :func:`jostle.commands.peg.foundation_solver`
wraps it, and the CLI and the report pass that.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, ch. 1.1.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle._progress import progress as _progress
from jostle._rng import RNGLike, as_seed_sequence, entropy_of
from jostle.continuous.peg_geometry import Rectangles, fits, quadrant_of, rotation_tolerance
from jostle.continuous.peg_model import (
    STRATEGIES,
    CameraReading,
    PegParams,
    camera_reading,
    draw_calibration,
    execute_motion,
    random_motion,
    spiral_offset,
)
from jostle.errors import ParameterError

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "QUADRANTS",
    "STRATEGIES",
    "CameraReading",
    "MarkovEstimate",
    "MarkovSolver",
    "PegComparison",
    "PegExperiment",
    "PegParams",
    "PegTrials",
    "QuadrantStats",
    "Rectangles",
    "Trajectory",
    "camera_reading",
    "compare",
    "experiment",
    "fits",
    "markov_chain_task",
    "markov_estimate",
    "peg_init",
    "peg_step",
    "rotation_tolerance",
    "run_trials",
    "summarize",
    "trajectories",
]

#: Quadrant labels, counter-clockwise from +x,+y about the hole's centre.
QUADRANTS: tuple[str, ...] = ("Q1", "Q2", "Q3", "Q4")
#: Episodes per chunk (chunk i draws from child i of the root SeedSequence).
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
    u = rng.random((n, 3))
    r = params.start_radius * np.sqrt(u[:, 0])
    a = 2.0 * np.pi * u[:, 1]
    th = math.radians(params.start_rot_deg) * (2.0 * u[:, 2] - 1.0)
    start = np.column_stack([r * np.cos(a), r * np.sin(a), th])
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


def _positive_int(name: str, value: Any, *, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < minimum:
        raise ParameterError(f"{name}={value!r}: expected an integer of at least {minimum}")
    return int(value)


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


def _run_chunk(params: PegParams, n: int, horizon: int, seed: np.random.SeedSequence,
               compact_fraction: float = 0.25) -> tuple[np.ndarray, ...]:
    """One chunk, as :func:`jostle.mc.engine.run_chunk` runs it, keeping the final states."""
    rng = np.random.default_rng(seed)
    state = tuple(np.asarray(a, dtype=np.float64) for a in peg_init(params, n, rng))
    final = [np.array(a, copy=True) for a in state]
    ids = np.arange(n)
    live = np.ones(n, dtype=bool)
    n_live = n
    for _ in range(1, horizon + 1):
        if n_live == 0:
            break
        state, done = peg_step(params, state, rng)
        ended = live & (state[_STATUS] != _RUNNING)
        if ended.any():
            rows = np.flatnonzero(ended)
            for j in range(_N_STATE):
                final[j][ids[rows]] = state[j][rows]
        new = np.asarray(done, dtype=bool) & live
        if new.any():
            live &= ~new
            n_live = int(np.count_nonzero(live))
            if n_live <= (1.0 - compact_fraction) * live.size:
                keep = np.flatnonzero(live)
                state = tuple(a[keep] for a in state)
                ids = ids[keep]
                live = np.ones(keep.size, dtype=bool)
    rows = np.flatnonzero(live)
    for j in range(_N_STATE):
        final[j][ids[rows]] = state[j][rows]
    return tuple(final)


def run_trials(params: PegParams, *, n_episodes: int, horizon: int = 300, rng: RNGLike = None,
               chunk_size: int = DEFAULT_CHUNK_SIZE, progress: bool | None = None) -> PegTrials:
    """Run ``n_episodes`` peg-in-hole runs in chunks with child seeds.

    Parameters
    ----------
    params : PegParams
    n_episodes : int
    horizon : int
        Largest number of motions per run; longer runs are censored.
    rng : Generator, SeedSequence, int or None
        Chunk ``i`` draws from child ``i`` of ``SeedSequence(rng).spawn(n_chunks)``, as in
        :mod:`jostle.mc.engine`, so the same seed gives the same runs as
        ``jostle.mc.engine.simulate(peg_step, peg_init, params, ...)`` with the same chunk size.
    chunk_size : int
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
    n_episodes = _positive_int("n_episodes", n_episodes)
    horizon = _positive_int("horizon", horizon)
    chunk_size = _positive_int("chunk_size", chunk_size)
    root = as_seed_sequence(rng)
    n_chunks = math.ceil(n_episodes / chunk_size)
    seeds = root.spawn(n_chunks)
    parts: list[tuple[np.ndarray, ...]] = []
    for i in _progress(range(n_chunks), total=n_chunks, desc=f"peg {params.strategy}",
                       enabled=progress):
        m = min(chunk_size, n_episodes - i * chunk_size)
        parts.append(_run_chunk(params, m, horizon, seeds[i]))
    cat = [np.concatenate([p[j] for p in parts]) for j in range(_N_STATE)]
    status = cat[_STATUS]
    outcome = np.where(status == _SUCCESS, 0, np.where(status == _FALSE, 2, 1)).astype(np.int64)
    motions = np.where(outcome == 1, horizon, cat[_MOTIONS]).astype(np.int64)
    return PegTrials(
        params=params, horizon=horizon, motions=motions, outcome=outcome, start=cat[_START],
        start_quadrant=cat[_QSTART].astype(np.int64),
        final=np.column_stack([cat[_X], cat[_Y], cat[_TH]]), calibration=cat[_CAL],
        n_sensed=cat[_NSENSED].astype(np.int64), n_other=cat[_NOTHER].astype(np.int64),
        transitions=cat[_TRANS].sum(axis=0).reshape(4, 5).astype(np.int64),
        entropy=entropy_of(rng) if not isinstance(rng, np.random.Generator) else None)


# --- summaries -----------------------------------------------------------------------------------

_Z95 = 1.959963984540054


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
    h = _Z95 * float(x.std(ddof=1)) / math.sqrt(x.size)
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
    task : dict
        The chain in the task-file shape (``jostle-task/1``) handed to the solver.
    solver : str
        The solver's name (``"jostle.analysis.expected_steps"`` for the foundation's).
    """

    probabilities: np.ndarray
    counts: np.ndarray
    expected: np.ndarray
    overall: float
    task: dict[str, Any]
    solver: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"probabilities": self.probabilities.tolist(), "counts": self.counts.tolist(),
                "expected": dict(zip(QUADRANTS, self.expected.tolist())),
                "overall": self.overall, "solver": self.solver}


#: ``solver(task_dict) -> values``: expected steps to ``IN`` from Q1, Q2, Q3, Q4 (``inf`` where
#: not reached with probability 1) for a task dict in the ``jostle-task/1`` shape.
MarkovSolver = Callable[[dict[str, Any]], np.ndarray]


def markov_chain_task(trials: PegTrials) -> tuple[dict[str, Any], np.ndarray]:
    """The quadrant-level chain of ``trials`` as a task dict, and its ``(4, 5)`` probabilities.

    States ``Q1..Q4`` (the peg's quadrant at a picture) and ``IN`` (the goal); one action
    ``move`` whose row from ``Qi`` is the observed frequency of each successor over every motion
    made from ``Qi``; a quadrant never left gets a self-loop (never reaches ``IN``).

    Parameters
    ----------
    trials : PegTrials

    Returns
    -------
    (task, probabilities) : tuple
        The ``jostle-task/1`` dict and the ``(4, 5)`` array of row probabilities.
    """
    weights = np.bincount(trials.start_quadrant - 1, minlength=4).astype(np.float64)
    return _chain_task(trials.transitions, weights)


def _chain_task(counts: np.ndarray, start_weights: np.ndarray) -> tuple[dict[str, Any], np.ndarray]:
    counts = np.asarray(counts, dtype=np.float64)
    tot = counts.sum(axis=1)
    prob = np.zeros((4, 5))
    for i in range(4):
        if tot[i] > 0:
            prob[i] = counts[i] / tot[i]
        else:
            prob[i, i] = 1.0
    labels = [*QUADRANTS, "IN"]
    move: dict[str, dict[str, float]] = {}
    for i in range(4):
        row = {labels[j]: float(prob[i, j]) for j in range(5) if prob[i, j] > 0.0}
        s = sum(row.values())
        move[QUADRANTS[i]] = {k: v / s for k, v in row.items()}
    start = [QUADRANTS[i] for i in range(4) if start_weights[i] > 0] or list(QUADRANTS)
    task = {"format": "jostle-task/1", "name": "peg-markov", "states": labels, "goal": ["IN"],
            "start": start, "actions": {"move": move}}
    return task, prob


def markov_estimate(trials: PegTrials, solver: MarkovSolver, *,
                    solver_name: str = "jostle.analysis.expected_steps") -> MarkovEstimate:
    """Build the quadrant-level chain from ``trials.transitions`` and solve it with ``solver``.

    The chain's states are the peg's quadrant at each picture and ``IN``; each motion is one
    step.  With :func:`jostle.commands.peg.foundation_solver` the expected steps to ``IN`` come
    from the foundation's engine (``expected_steps(induce(task, uniform(task)),
    adversary="worst")``; the task has one action and no adversary choice, so "worst" is the
    plain expectation).  One pass is added for the recognition, as in the thesis's count
    (2 + 1) x 4 + 3 (L824-829).

    Parameters
    ----------
    trials : PegTrials
    solver : callable
        ``solver(task_dict) -> values`` for Q1..Q4 (see :data:`MarkovSolver`).
    solver_name : str
        Recorded in the result.

    Returns
    -------
    MarkovEstimate
    """
    weights = np.bincount(trials.start_quadrant - 1, minlength=4).astype(np.float64)
    task_dict, prob = _chain_task(trials.transitions, weights)
    values = np.asarray(solver(task_dict), dtype=np.float64).reshape(4)
    expected = values + 1.0
    w = weights / max(weights.sum(), 1.0)
    finite = w > 0
    overall = float(np.sum(w[finite] * expected[finite]))
    return MarkovEstimate(probabilities=_readonly(prob),
                          counts=_readonly(np.asarray(trials.transitions)),
                          expected=_readonly(expected), overall=overall, task=task_dict,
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
        :func:`jostle.commands.peg.foundation_solver`; without one there is no Markov estimate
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
    n_episodes = _positive_int("n_episodes", n_episodes)
    horizon = _positive_int("horizon", horizon)
    gen = np.random.default_rng(as_seed_sequence(rng))
    state = peg_init(params, n_episodes, gen)
    if start is not None:
        s = np.asarray(start, dtype=np.float64).reshape(n_episodes, 3)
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
