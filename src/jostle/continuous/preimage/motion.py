"""Simulation of one generalised-damper motion and its Monte-Carlo success probability (thesis §4.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle._rng import RNGLike, as_generator, entropy_of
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

__all__ = [
    "MotionResult",
    "ProbabilityField",
    "SuccessEstimate",
    "monte_carlo_estimate",
    "probability_field",
    "simulate_motion",
    "success_probability",
    "wilson_interval",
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


def wilson_interval(successes: int, n: int, *, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95%)."""
    if n <= 0:
        raise ParameterError(f"n={n}: expected a positive number of trials")
    phat = successes / n
    den = 1 + z * z / n
    centre = (phat + z * z / (2 * n)) / den
    half = z * math.sqrt(phat * (1 - phat) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class SuccessEstimate:
    """A Monte-Carlo probability with its 95% Wilson interval and the seed entropy."""

    p: float
    ci95: tuple[float, float]
    n: int
    successes: int
    entropy: int | None = None

    def __post_init__(self) -> None:
        if self.n <= 0 or not (0 <= self.successes <= self.n):
            raise ParameterError(f"successes={self.successes}, n={self.n}: expected "
                                 f"0 <= successes <= n and n > 0")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary ``{"p", "ci95", "n", "successes", "entropy"}``."""
        return {"p": self.p, "ci95": list(self.ci95), "n": self.n, "successes": self.successes,
                "entropy": self.entropy}


def success_probability(scene: Scene, cone: VelocityCone, starts: ArrayLike, *,
                        n_samples: int = 1, rng: RNGLike = None,
                        error_law: Literal["uniform", "normal"] = "uniform",
                        max_events: int = 64) -> NDArray[np.float64]:
    """Monte-Carlo probability of reaching the goal from each start under random velocity error.

    Parameters
    ----------
    scene : Scene
    cone : VelocityCone
    starts : array_like, shape (n, 2)
    n_samples : int
        Velocity draws per start.
    rng : Generator, int, SeedSequence or None
    error_law : {"uniform", "normal"}
        See :meth:`VelocityCone.sample`.
    max_events : int
        Passed to :func:`simulate_motion`.

    Returns
    -------
    ndarray, shape (n,)
        Fraction of the ``n_samples`` motions from each start that reached the goal.
    """
    if n_samples <= 0:
        raise ParameterError(f"n_samples={n_samples}: expected a positive integer")
    pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    vel = cone.sample(pts.shape[0] * n_samples, rng=rng, error_law=error_law)
    rep = np.repeat(pts, n_samples, axis=0)
    res = simulate_motion(scene, rep, vel, max_events=max_events)
    return res.success.reshape(-1, n_samples).mean(axis=1)


def monte_carlo_estimate(scene: Scene, cone: VelocityCone, starts: ArrayLike, *,
                         rng: RNGLike = None, error_law: Literal["uniform", "normal"] = "uniform",
                         max_events: int = 64) -> SuccessEstimate:
    """Success fraction of one random-velocity motion from each of the given starts."""
    pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise ParameterError("starts: expected at least one start, got none")
    ent = entropy_of(rng)
    gen = as_generator(rng)
    p = success_probability(scene, cone, pts, rng=gen, error_law=error_law, max_events=max_events)
    k = int(np.count_nonzero(p > 0.5))
    return SuccessEstimate(k / pts.shape[0], wilson_interval(k, pts.shape[0]), pts.shape[0], k, ent)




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
                      error_law: Literal["uniform", "normal"] = "uniform") -> ProbabilityField:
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
    rng, error_law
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
                                      error_law=error_law)
    return ProbabilityField(xs, ys, p.reshape(ny, nx), n_samples, scene, cone)


