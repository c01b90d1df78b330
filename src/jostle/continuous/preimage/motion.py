"""Simulation of one generalised-damper motion and its Monte-Carlo success probability (thesis §4.2).

:func:`simulate_motion` is the deterministic mechanics (a batch of starts, each with its actual
velocity).  The Monte Carlo over velocity errors and random starts runs on :mod:`jostle.mc`: a
motion is a one-shot episode (horizon 1) whose :func:`motion_init` draws the start and the actual
velocity and whose :func:`motion_step` moves it, so every estimate here runs on the serial or the
Dask backend with the same numbers for the same seed, and success frequencies are
:class:`jostle.mc.Proportion` values (Wilson intervals).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle._rng import RNGLike
from jostle._validate import check_choice, check_int
from jostle.continuous.preimage._shapes import (
    _EPS,
    _ESCAPED,
    _GOAL,
    _JAMMED,
    _LIMIT,
    _RUNNING,
    _STUCK,
    OUTCOMES,
    _shapely,
)
from jostle.continuous.preimage.cones import VelocityCone
from jostle.continuous.preimage.scene import Scene
from jostle.errors import ParameterError
from jostle.mc.engine import DEFAULT_CHUNK_SIZE, simulate
from jostle.mc.results import Proportion, SimulationResult

__all__ = [
    "MotionParams",
    "MotionResult",
    "ProbabilityField",
    "monte_carlo_estimate",
    "motion_init",
    "motion_step",
    "probability_field",
    "run_motions",
    "simulate_motion",
    "success_probability",
]

# ------------------------------------------------------------------------------------------------
# Simulation of one motion (generalised damper) and Monte Carlo
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MotionResult:
    """Outcome of :func:`simulate_motion` for a batch of starts.

    Attributes
    ----------
    outcome : ndarray of int8, shape (n,)
        Index into :data:`OUTCOMES` (``goal``, ``stuck``, ``jammed``, ``escaped``,
        ``event_limit``).
    final : ndarray, shape (n, 2)
        Final positions.
    n_events : ndarray of int, shape (n,)
        Contact events processed for each start.
    """

    outcome: NDArray[np.int8]
    final: NDArray[np.float64]
    n_events: NDArray[np.int64]

    @property
    def success(self) -> NDArray[np.bool_]:
        """Whether each motion reached the goal."""
        return self.outcome == _GOAL

    def counts(self) -> dict[str, int]:
        """Number of motions per outcome."""
        return {name: int(np.count_nonzero(self.outcome == i)) for i, name in enumerate(OUTCOMES)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"n": int(self.outcome.size), "counts": self.counts()}


def _first_hit(pos: NDArray[np.float64], vel: NDArray[np.float64], p: NDArray[np.float64],
               q: NDArray[np.float64], *, max_t: NDArray[np.float64] | float = np.inf,
               normals: NDArray[np.float64] | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """First crossing of rays ``pos + t vel`` (t > eps) with segments; (t, index), inf when none."""
    n = pos.shape[0]
    if n == 0 or p.shape[0] == 0:
        return np.full(n, np.inf), np.full(n, -1, dtype=np.int64)
    d = q - p  # (E, 2)
    denom = vel[:, None, 0] * d[None, :, 1] - vel[:, None, 1] * d[None, :, 0]  # cross(v, d)
    w = p[None, :, :] - pos[:, None, :]  # (N, E, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * d[None, :, 1] - w[..., 1] * d[None, :, 0]) / denom
        u = (w[..., 0] * vel[:, None, 1] - w[..., 1] * vel[:, None, 0]) / denom
    ok = (np.abs(denom) > 1e-14) & (t > _EPS) & (u >= -1e-12) & (u <= 1 + 1e-12)
    if normals is not None:  # only edges approached from their free side
        ok &= (vel @ normals.T) < -1e-12
    t = np.where(ok, t, np.inf)
    if np.ndim(max_t):
        t = np.where(t <= np.asarray(max_t)[:, None], t, np.inf)
    idx = np.argmin(t, axis=1)
    return t[np.arange(n), idx], idx.astype(np.int64)


def simulate_motion(scene: Scene, starts: ArrayLike, velocities: ArrayLike, *,
                    max_events: int = 64, chunk: int = 20000) -> MotionResult:
    """Simulate one commanded motion from each start with its own constant actual velocity.

    Parameters
    ----------
    scene : Scene
        Configuration space, goal and friction.
    starts : array_like, shape (n, 2)
        Start configurations (points of free space or of the goal).
    velocities : array_like, shape (n, 2) or (2,)
        Actual velocity of each motion (directions matter, not magnitudes).
    max_events : int
        Bound on contact events per motion; motions still running get ``event_limit``.
    chunk : int
        Starts processed at once (memory: about ``chunk * n_edges * 40`` bytes).

    Returns
    -------
    MotionResult

    Notes
    -----
    The generalised damper of the module docstring: free flight along ``v``; on contact with an
    edge of normal ``n``, stick if ``-v·n >= |v| cos(atan mu)``, else slide along the edge to its
    downstream end, where the point leaves into free space or meets the next edge (the same rule,
    a jam when the slide would go back into the corner).  Vectorised over starts: the Python loop
    runs over contact events only.

    References
    ----------
    .. [1] M. Erdmann, 1989, §4.2.2 (collisions and friction; forward projections on surfaces).
    """
    pos_all = np.array(starts, dtype=np.float64).reshape(-1, 2)
    vel_all = np.broadcast_to(np.asarray(velocities, dtype=np.float64), pos_all.shape).copy()
    if not np.all(np.isfinite(pos_all)) or not np.all(np.isfinite(vel_all)):
        raise ParameterError("starts/velocities: expected finite values")
    speed = np.hypot(vel_all[:, 0], vel_all[:, 1])
    if np.any(speed <= 0):
        raise ParameterError(f"velocities: expected non-zero velocities, got "
                             f"{int((speed <= 0).sum())} zero rows")
    vel_all /= speed[:, None]
    if max_events < 0 or chunk <= 0:
        raise ParameterError(f"max_events={max_events}, chunk={chunk}: expected max_events >= 0 "
                             f"and chunk > 0")
    n = pos_all.shape[0]
    outcome = np.zeros(n, dtype=np.int8)
    final = pos_all.copy()
    events = np.zeros(n, dtype=np.int64)
    for lo in range(0, n, chunk):
        sl = slice(lo, min(n, lo + chunk))
        o, f, ev = _simulate_chunk(scene, pos_all[sl], vel_all[sl], max_events)
        outcome[sl], final[sl], events[sl] = o, f, ev
    return MotionResult(outcome, final, events)


def _simulate_chunk(scene: Scene, pos: NDArray[np.float64], vel: NDArray[np.float64],
                    max_events: int) -> tuple[NDArray[np.int8], NDArray[np.float64],
                                              NDArray[np.int64]]:
    n = pos.shape[0]
    pos = pos.copy()
    cos_phi = math.cos(math.atan(scene.friction))
    P, Q, N = scene.edges_p, scene.edges_q, scene.normals
    T = Q - P
    T = T / np.hypot(T[:, 0], T[:, 1])[:, None]
    status = np.zeros(n, dtype=np.int8)
    events = np.zeros(n, dtype=np.int64)
    sliding = np.zeros(n, dtype=bool)
    edge = np.full(n, -1, dtype=np.int64)
    ddir = np.zeros(n, dtype=np.int64)  # +1 toward q, -1 toward p
    status[scene.in_goal(pos)] = _GOAL
    outside = (status == _RUNNING) & ~scene.in_free(pos)
    # Starts on the boundary of free space count as free (they may lie on a surface).
    if outside.any():
        shp = _shapely()
        near = np.asarray(shp.dwithin(scene.free, shp.points(pos[outside]), 1e-9), dtype=bool)
        idx = np.flatnonzero(outside)
        status[idx[~near]] = _STUCK  # a start inside an obstacle cannot move

    def contact(ii: NDArray[np.int64], ee: NDArray[np.int64], from_corner: NDArray[np.int64]
                ) -> None:
        """Apply the friction rule at edge ee for motions ii (from_corner: +1 at p, -1 at q, 0)."""
        v = vel[ii]
        vn = np.einsum("ij,ij->i", v, N[ee])
        vt = np.einsum("ij,ij->i", v, T[ee])
        stick = -vn >= cos_phi - 1e-12
        sgn = np.where(vt > 0, 1, -1)
        jam = (from_corner != 0) & (sgn != from_corner)
        status[ii[stick]] = _STUCK
        jm = ~stick & jam
        status[ii[jm]] = _JAMMED
        ok = ~stick & ~jam
        sliding[ii[ok]] = True
        edge[ii[ok]] = ee[ok]
        ddir[ii[ok]] = sgn[ok]

    for _ in range(max_events):
        run = status == _RUNNING
        if not run.any():
            break
        fr = np.flatnonzero(run & ~sliding)
        if fr.size:
            t_obs, e_obs = _first_hit(pos[fr], vel[fr], P, Q, normals=N)
            t_goal, _ = _first_hit(pos[fr], vel[fr], scene.goal_p, scene.goal_q)
            events[fr] += 1
            g = t_goal <= t_obs
            gi = fr[g & np.isfinite(t_goal)]
            pos[gi] += vel[gi] * t_goal[g & np.isfinite(t_goal)][:, None]
            status[gi] = _GOAL
            esc = ~g & ~np.isfinite(t_obs)
            status[fr[esc]] = _ESCAPED
            hi = ~g & np.isfinite(t_obs)
            ii = fr[hi]
            pos[ii] += vel[ii] * t_obs[hi][:, None]
            contact(ii, e_obs[hi], np.zeros(ii.size, dtype=np.int64))
        sd = np.flatnonzero((status == _RUNNING) & sliding)
        if sd.size:
            events[sd] += 1
            e = edge[sd]
            target = np.where((ddir[sd] > 0)[:, None], Q[e], P[e])
            step = target - pos[sd]
            dist = np.hypot(step[:, 0], step[:, 1])
            dirn = T[e] * ddir[sd][:, None]
            t_goal, _ = _first_hit(pos[sd] - dirn * 2 * _EPS, dirn, scene.goal_p, scene.goal_q,
                                   max_t=dist + 2 * _EPS)
            g = np.isfinite(t_goal)
            gi = sd[g]
            pos[gi] += dirn[g] * np.maximum(t_goal[g] - 2 * _EPS, 0.0)[:, None]
            status[gi] = _GOAL
            rest = sd[~g]
            pos[rest] = target[~g]
            sliding[rest] = False
            in_g = scene.in_goal(pos[rest])
            status[rest[in_g]] = _GOAL
            rest = rest[~in_g]
            if rest.size:
                e = edge[rest]
                fwd = ddir[rest] > 0
                e2 = np.where(fwd, scene.next_edge[e], scene.prev_edge[e])
                corner = np.where(fwd, scene.corner_at_q[e], scene.corner_at_q[e2])
                away = np.where(fwd, 1, -1)
                vn2 = np.einsum("ij,ij->i", vel[rest], N[e2])
                # corner of free space: the next edge takes over; obstacle vertex: the next edge
                # only when the velocity presses into it, else free flight.
                touch = corner | (vn2 < -1e-12)
                ci = rest[touch]
                contact(ci, e2[touch], away[touch])
                fi = rest[~touch]
                pos[fi] += vel[fi] * 1e-9
    status[status == _RUNNING] = _LIMIT
    return status, pos, events


@dataclass(frozen=True, eq=False)
class MotionParams:
    """One commanded motion with random velocity error: the parameter point of :func:`motion_step`.

    Attributes
    ----------
    scene : Scene
        Configuration space, goal and friction.
    cone : VelocityCone
        Commanded velocity and error cone.
    error_law : {"uniform", "normal"}
        Law of the velocity error inside the cone (see :meth:`VelocityCone.sample`).
    region : (x0, y0, x1, y1) or None
        Starts uniform in ``[x0, x1] × (y0, y1]`` (a start on the bottom edge, e.g. a sieve's
        top, is not a start above it); None when the starts are given as per-episode inputs.
    max_events : int
        Passed to :func:`simulate_motion`.
    """

    scene: Scene
    cone: VelocityCone
    error_law: str = "uniform"
    region: tuple[float, float, float, float] | None = None
    max_events: int = 64

    def __post_init__(self) -> None:
        check_choice("error_law", self.error_law, ("uniform", "normal"))
        check_int("max_events", self.max_events, minimum=0)
        if self.region is not None:
            x0, y0, x1, y1 = (float(v) for v in self.region)
            if not (x1 > x0 and y1 >= y0):
                raise ParameterError(f"region={self.region!r}: expected x0 < x1 and y0 <= y1")
            object.__setattr__(self, "region", (x0, y0, x1, y1))


def _uniform_in(region: tuple[float, float, float, float], n: int,
                gen: np.random.Generator) -> NDArray[np.float64]:
    x0, y0, x1, y1 = region
    # y in (y0, y1]: a start exactly on the slab top is not a start above the sieve
    y = y1 - gen.uniform(0.0, y1 - y0, size=n)
    return np.stack([gen.uniform(x0, x1, size=n), y], axis=1)


def motion_init(params: MotionParams, n: int, rng: np.random.Generator, *,
                inputs: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, ...]:
    """Starts and actual velocities of ``n`` motions.

    Parameters
    ----------
    params : MotionParams
    n : int
    rng : numpy.random.Generator
        Draws the starts (when not given) and then one velocity error per motion.
    inputs : (ndarray of shape (n, 2),), optional
        Given starts (required when ``params.region`` is None).

    Returns
    -------
    tuple of ndarray
        ``(x, y, vx, vy, outcome)``, the outcome code -1 (not yet moved).
    """
    if inputs is not None:
        starts = np.asarray(inputs[0], dtype=np.float64).reshape(n, 2)
    elif params.region is not None:
        starts = _uniform_in(params.region, n, rng)
    else:
        raise ParameterError("motion_init: expected a start region or given starts (inputs)")
    vel = params.cone.sample(n, rng=rng, error_law=params.error_law)
    return (starts[:, 0].copy(), starts[:, 1].copy(), vel[:, 0].copy(), vel[:, 1].copy(),
            np.full(n, -1.0))


def motion_step(params: MotionParams, state: tuple[np.ndarray, ...], rng: np.random.Generator
                ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Execute the motions of a batch (the whole motion is one step): ``done`` where they reach the goal.

    Parameters
    ----------
    params : MotionParams
    state : tuple of ndarray
        From :func:`motion_init`.
    rng : numpy.random.Generator
        Unused (the mechanics are deterministic given the velocity).

    Returns
    -------
    (state, done)
        Final positions and outcome codes (indices into :data:`OUTCOMES`), and the successes.
    """
    x, y, vx, vy, _ = state
    res = simulate_motion(params.scene, np.column_stack([x, y]), np.column_stack([vx, vy]),
                          max_events=params.max_events)
    out = (res.final[:, 0].copy(), res.final[:, 1].copy(), vx, vy,
           res.outcome.astype(np.float64))
    return out, res.success


def run_motions(params: MotionParams, *, n_episodes: int, rng: RNGLike = None,
                starts: ArrayLike | None = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                backend: Any = "serial", keep_final: bool = False) -> SimulationResult:
    """Run ``n_episodes`` one-shot motions on the Monte-Carlo engine.

    Parameters
    ----------
    params : MotionParams
    n_episodes : int
    rng : Generator, int, SeedSequence or None
        Chunk ``i`` draws its starts and velocities from child ``i`` of the root.
    starts : array_like, shape (n_episodes, 2), optional
        Given starts (else drawn uniformly in ``params.region``).
    chunk_size : int
        Motions per chunk (the numbers depend on it, never on the backend or the worker count).
    backend : {"serial", "dask"} or a backend object
        Where the chunks run.
    keep_final : bool
        Keep the final positions and outcome codes (``final`` = ``(x, y, vx, vy, outcome)``).

    Returns
    -------
    SimulationResult
        Horizon 1: ``success`` marks the motions that reached the goal, and
        :attr:`SimulationResult.proportion` is the success frequency with its Wilson interval.
    """
    inputs = None
    if starts is not None:
        pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] != n_episodes:
            raise ParameterError(f"starts: {pts.shape[0]} starts; expected n_episodes="
                                 f"{n_episodes}")
        inputs = (pts,)
    return simulate(motion_step, motion_init, params, n_episodes=n_episodes, horizon=1, rng=rng,
                    chunk_size=chunk_size, backend=backend, keep_final=keep_final, inputs=inputs)


def success_probability(scene: Scene, cone: VelocityCone, starts: ArrayLike, *,
                        n_samples: int = 1, rng: RNGLike = None,
                        error_law: Literal["uniform", "normal"] = "uniform",
                        max_events: int = 64, chunk_size: int = DEFAULT_CHUNK_SIZE,
                        backend: Any = "serial") -> NDArray[np.float64]:
    """Monte-Carlo probability of reaching the goal from each start under random velocity error.

    Parameters
    ----------
    scene : Scene
    cone : VelocityCone
    starts : array_like, shape (n, 2)
    n_samples : int
        Velocity draws per start.
    rng : Generator, int, SeedSequence or None
        Root randomness of the motions (see :func:`run_motions`).
    error_law : {"uniform", "normal"}
        See :meth:`VelocityCone.sample`.
    max_events : int
        Passed to :func:`simulate_motion`.
    chunk_size : int
        Motions per engine chunk.
    backend : {"serial", "dask"} or a backend object
        Where the chunks run.

    Returns
    -------
    ndarray, shape (n,)
        Fraction of the ``n_samples`` motions from each start that reached the goal.
    """
    n_samples = check_int("n_samples", n_samples, minimum=1)
    pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        return np.zeros(0)
    rep = np.repeat(pts, n_samples, axis=0)
    res = run_motions(MotionParams(scene, cone, error_law, max_events=max_events),
                      n_episodes=rep.shape[0], rng=rng, starts=rep, chunk_size=chunk_size,
                      backend=backend)
    return res.success.reshape(-1, n_samples).mean(axis=1)


def monte_carlo_estimate(scene: Scene, cone: VelocityCone, starts: ArrayLike, *,
                         rng: RNGLike = None, error_law: Literal["uniform", "normal"] = "uniform",
                         max_events: int = 64, chunk_size: int = DEFAULT_CHUNK_SIZE,
                         backend: Any = "serial") -> Proportion:
    """Success frequency of one random-velocity motion from each of the given starts.

    Parameters
    ----------
    scene, cone, starts, rng, error_law, max_events, chunk_size, backend
        As for :func:`success_probability` (one motion per start).

    Returns
    -------
    Proportion
        Successes among the motions, with the Wilson interval and the seed entropy.

    Raises
    ------
    ParameterError
        If no start is given.
    """
    pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise ParameterError("starts: expected at least one start, got none")
    res = run_motions(MotionParams(scene, cone, error_law, max_events=max_events),
                      n_episodes=pts.shape[0], rng=rng, starts=pts, chunk_size=chunk_size,
                      backend=backend)
    return res.proportion


@dataclass(frozen=True, eq=False)
class ProbabilityField:
    """Monte-Carlo success probability on a grid of starts (one motion, random velocity error).

    Attributes
    ----------
    xs, ys : ndarray
        Grid coordinates (cell centres).
    p : ndarray, shape (len(ys), len(xs))
        Success frequency from each start (NaN where the start is not in free space).
    n_samples : int
        Motions per start.
    """

    xs: NDArray[np.float64]
    ys: NDArray[np.float64]
    p: NDArray[np.float64]
    n_samples: int
    scene: Scene
    cone: VelocityCone

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"xs": self.xs.tolist(), "ys": self.ys.tolist(), "p": self.p.tolist(),
                "n_samples": self.n_samples, "cone": self.cone.to_dict()}


def probability_field(scene: Scene, cone: VelocityCone, *,
                      bounds: tuple[float, float, float, float],
                      shape: tuple[int, int] = (60, 120), n_samples: int = 64,
                      rng: RNGLike = None,
                      error_law: Literal["uniform", "normal"] = "uniform",
                      backend: Any = "serial") -> ProbabilityField:
    """Success probability from each start of a grid, by Monte Carlo over velocity errors.

    Parameters
    ----------
    scene, cone
        The configuration space and the commanded motion.
    bounds : (xmin, ymin, xmax, ymax)
        Region of the grid.
    shape : (int, int)
        Rows (y) and columns (x).
    n_samples : int
        Random velocities per start.
    rng, error_law, backend
        See :func:`success_probability`.

    Returns
    -------
    ProbabilityField
    """
    ny, nx = int(shape[0]), int(shape[1])
    if nx < 1 or ny < 1:
        raise ParameterError(f"shape={shape!r}: expected positive grid dimensions")
    x0, y0, x1, y1 = (float(b) for b in bounds)
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = scene.in_free(pts) | scene.in_goal(pts)
    p = np.full(pts.shape[0], np.nan)
    if free.any():
        p[free] = success_probability(scene, cone, pts[free], n_samples=n_samples, rng=rng,
                                      error_law=error_law, backend=backend)
    return ProbabilityField(xs, ys, p.reshape(ny, nx), n_samples, scene, cone)


