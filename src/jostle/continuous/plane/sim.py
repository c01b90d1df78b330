"""The planar loop's batched step function on :mod:`jostle.mc` and its trajectories (thesis §5.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_generator
from jostle.continuous.plane.model import FeedbackLoop, PlaneEpisodes
from jostle.errors import ParameterError

__all__ = [
    "Trajectories",
    "convergence_times",
    "feedback_init",
    "feedback_step",
    "sample_displacement",
    "sample_trajectories",
]

# --------------------------------------------------------------------------------------------
# The vectorised step (hot path).


def sample_displacement(loop: FeedbackLoop, pos: tuple[np.ndarray, ...],
                        rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """One iteration's displacement for a batch of true positions (see :func:`_displacement`).

    Parameters
    ----------
    loop : FeedbackLoop
        The loop.
    pos : tuple of ndarray
        ``dim`` float64 arrays of shape ``(n,)``: the true positions.
    rng : numpy.random.Generator
        Randomness.

    Returns
    -------
    tuple of ndarray
        The displacement per axis.
    """
    return _displacement(loop, pos, rng)[0]


def _displacement(loop: FeedbackLoop, pos: tuple[np.ndarray, ...],
                  rng: np.random.Generator) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """One iteration's displacement for a batch of true positions (one array per axis).

    Parameters
    ----------
    loop : FeedbackLoop
        The loop.
    pos : tuple of ndarray
        ``dim`` float64 arrays of shape ``(n,)``: the true positions.
    rng : numpy.random.Generator
        Randomness: ``2 dim`` Gaussians per episode (reading and velocity error), plus a uniform
        angle in 2-D or ``dim`` Gaussians in higher dimensions for the random direction, plus a
        uniform radius with ``motion="disk"``.

    Returns
    -------
    (displacement, directed)
        The displacement per axis (command plus velocity error) and the directed-step mask.

    Notes
    -----
    Directed command ``-L x*/|x*|`` when ``|x*| >= threshold``; otherwise a random command.  The
    velocity error is ``|c| sigma_vel N(0, I)``.  Both commands are blended arithmetically,
    ``c = kD x* + kR u`` with ``kD = -L/|x*|`` on directed rows and 0 elsewhere, ``kR`` the random
    step length on random rows and 0 elsewhere, which is cheaper than masked copies.

    In 2-D the random direction is ``(cos θ, sin θ)`` with θ drawn and its cosine and sine taken in
    float32 (angle resolution 2π/2^24, unit length to ~1e-7), then widened to float64: a float64
    cosine costs more than the four Gaussians of the step together (ours, for throughput).  In
    higher dimensions it is a normalised float64 Gaussian vector.
    """
    d = loop.dim
    n = pos[0].shape[0]
    L = loop.step
    z = rng.standard_normal((2 * d, n))
    w = np.empty((d + 2, n))
    sensed, err = z[:d], z[d:]
    cmd = w[:d]
    r2, tmp = w[d], w[d + 1]
    bias = loop.bias
    # sensing: x* = x + bias + sigma z
    for i in range(d):
        si = sensed[i]
        si *= loop.sigma_sense
        si += pos[i]
        if bias is not None:
            si += bias[i]
    np.multiply(sensed[0], sensed[0], out=r2)
    for i in range(1, d):
        np.multiply(sensed[i], sensed[i], out=tmp)
        r2 += tmp
    directed = r2 >= loop.threshold * loop.threshold
    np.maximum(r2, 1e-300, out=r2)  # a reading exactly at the origin would give 0 * inf
    kd = r2
    np.sqrt(r2, out=kd)
    np.divide(-L, kd, out=kd)
    kd *= directed
    random = ~directed
    # random command: direction times length
    if loop.motion == "disk":
        rad = rng.random(n)
        rad **= 1.0 / d
        rad *= L
    if d == 2:
        theta = np.asarray(rng.random(n, dtype=np.float32))
        np.multiply(theta, np.float32(2.0 * math.pi), out=theta)
        rnd: tuple[np.ndarray, ...] = (np.cos(theta), np.sin(theta))
    else:
        g = rng.standard_normal((d, n))
        norm = np.sqrt(np.einsum("ij,ij->j", g, g))
        np.maximum(norm, 1e-300, out=norm)
        g /= norm
        rnd = tuple(g)
    kr = tmp
    if loop.motion == "disk":
        np.multiply(random, rad, out=kr)
    else:
        np.multiply(random, L, out=kr)
    for i in range(d):
        np.multiply(sensed[i], kd, out=cmd[i])
        sensed[i] = rnd[i]
        sensed[i] *= kr
        cmd[i] += sensed[i]
    # velocity error proportional to the commanded speed
    if loop.motion == "disk":
        speed = np.where(directed, L, rad)
        speed *= loop.sigma_vel
        err *= speed
    else:
        err *= L * loop.sigma_vel
    cmd += err
    return tuple(cmd), directed


def _hit(pos: tuple[np.ndarray, ...], disp: tuple[np.ndarray, ...], rg2: float,
         segment: bool) -> np.ndarray:
    """Whether the step from ``pos`` by ``disp`` reaches the goal disk of squared radius rg2.

    With ``p = pos``, ``v = disp``: the end point is in the goal iff ``|p|² + 2 p·v + |v|² <= rg2``;
    the segment's closest point to the origin is interior iff ``p·v < 0 < p·v + |v|²``, and then
    the segment meets the goal iff ``|p|²|v|² - (p·v)² <= rg2 |v|²`` (no division).
    """
    d = len(pos)
    w = np.empty((4, pos[0].shape[0]))
    p2, pd, dd, tmp = w
    np.multiply(pos[0], pos[0], out=p2)
    np.multiply(pos[0], disp[0], out=pd)
    np.multiply(disp[0], disp[0], out=dd)
    for i in range(1, d):
        np.multiply(pos[i], pos[i], out=tmp)
        p2 += tmp
        np.multiply(pos[i], disp[i], out=tmp)
        pd += tmp
        np.multiply(disp[i], disp[i], out=tmp)
        dd += tmp
    np.add(p2, dd, out=tmp)
    tmp += pd
    tmp += pd
    done = tmp <= rg2
    if not segment:
        return done
    inner = pd < 0.0
    np.add(pd, dd, out=tmp)
    inner &= tmp > 0.0
    np.multiply(p2, dd, out=tmp)
    np.multiply(pd, pd, out=p2)
    tmp -= p2
    np.multiply(dd, rg2, out=p2)
    inner &= tmp <= p2
    done |= inner
    return done


def feedback_step(params: PlaneEpisodes, state: tuple[np.ndarray, ...],
                  rng: np.random.Generator) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """The Monte-Carlo step function of the loop: one iteration for a batch of episodes.

    Parameters
    ----------
    params : PlaneEpisodes
        The loop (and start, unused here).
    state : tuple of ndarray
        Positions, one float64 array of shape ``(n,)`` per axis.
    rng : numpy.random.Generator
        Randomness.

    Returns
    -------
    (state, done)
        New positions and whether each episode reached the goal during this step.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.3, §5.4.3.
    """
    loop = params.loop
    disp = sample_displacement(loop, state, rng)
    done = _hit(state, disp, loop.goal_radius**2, loop.hit == "segment")
    for i in range(loop.dim):
        np.add(disp[i], state[i], out=disp[i])
    return disp, done


def feedback_init(params: PlaneEpisodes, n: int, rng: np.random.Generator
                  ) -> tuple[np.ndarray, ...]:
    """Starting positions: on the first axis at ``start``, or uniform on that sphere.

    Parameters
    ----------
    params : PlaneEpisodes
        The loop, the start distance and the start law.
    n : int
        Number of episodes.
    rng : numpy.random.Generator
        Randomness (used by ``start_law="sphere"`` only).

    Returns
    -------
    tuple of ndarray
        ``dim`` float64 arrays of shape ``(n,)``.
    """
    d = params.loop.dim
    if params.start_law == "axis":
        pos = [np.full(n, params.start)] + [np.zeros(n) for _ in range(d - 1)]
        return tuple(pos)
    g = rng.standard_normal((d, n))
    g *= params.start / np.sqrt(np.einsum("ij,ij->j", g, g))
    return tuple(g)


def convergence_times(
    loop: FeedbackLoop,
    start: float,
    *,
    n_episodes: int = 2000,
    horizon: int = 100_000,
    rng: RNGLike = None,
    start_law: str = "axis",
    chunk_size: int | None = None,
    backend: Any = "serial",
    scheduler: str | None = None,
    n_workers: int | None = None,
    store: Any = None,
    progress: bool | None = None,
) -> Any:
    """Monte-Carlo times (iterations) for the loop to reach the goal from distance ``start``.

    Parameters
    ----------
    loop : FeedbackLoop
        The loop.
    start : float
        Start distance (outside the goal).
    n_episodes, horizon, rng, chunk_size, backend, scheduler, n_workers, store, progress
        As for :func:`jostle.mc.engine.simulate`.
    start_law : {"axis", "sphere"}
        Where on the sphere of radius ``start`` episodes begin.

    Returns
    -------
    jostle.mc.engine.SimulationResult
        Per-episode times, censoring, mean with CI, quantiles and the distribution.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.3 (figures
       5.8-5.10).
    """
    from jostle.mc.engine import DEFAULT_CHUNK_SIZE, simulate

    return simulate(feedback_step, feedback_init, PlaneEpisodes(loop, start, start_law),
                    n_episodes=n_episodes, horizon=horizon, rng=rng,
                    chunk_size=chunk_size or DEFAULT_CHUNK_SIZE, backend=backend,
                    scheduler=scheduler, n_workers=n_workers, store=store, progress=progress)


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Sample paths of the loop.

    Attributes
    ----------
    paths : ndarray, shape (n, horizon + 1, dim)
        Positions; entries after the step that reached the goal are NaN, so plots stop there.
    steps : ndarray of int64, shape (n,)
        Step at which each episode reached the goal, ``horizon`` if it did not.
    success : ndarray of bool, shape (n,)
    loop : FeedbackLoop
    """

    paths: np.ndarray
    steps: np.ndarray
    success: np.ndarray
    loop: FeedbackLoop

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (paths as nested lists, NaN as "nan")."""
        return {"loop": self.loop.to_dict(), "steps": self.steps.tolist(),
                "success": self.success.tolist(), "paths": self.paths.tolist()}


def sample_trajectories(loop: FeedbackLoop, start: float, *, n: int = 5, horizon: int = 500,
                        rng: RNGLike = None, start_law: str = "axis") -> Trajectories:
    """Record ``n`` sample paths of the loop (for plots), vectorised over the episodes.

    Parameters
    ----------
    loop : FeedbackLoop
        The loop.
    start : float
        Start distance.
    n : int
        Number of paths.
    horizon : int
        Steps recorded at most.
    rng : int, SeedSequence, Generator or None
        Randomness.
    start_law : {"axis", "sphere"}
        Start law.

    Returns
    -------
    Trajectories
        Paths are NaN after the goal is reached (the last recorded point is the step's end).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"n={n!r}: expected a positive integer")
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
        raise ParameterError(f"horizon={horizon!r}: expected a positive integer")
    gen = as_generator(rng)
    params = PlaneEpisodes(loop, start, start_law)
    state = feedback_init(params, n, gen)
    paths = np.full((n, horizon + 1, loop.dim), np.nan)
    paths[:, 0, :] = np.stack(state, axis=1)
    steps = np.full(n, horizon, dtype=np.int64)
    live = np.ones(n, dtype=bool)
    for k in range(1, horizon + 1):
        if not live.any():
            break
        state, done = feedback_step(params, state, gen)
        paths[live, k, :] = np.stack(state, axis=1)[live]
        new = done & live
        steps[new] = k
        live &= ~done
    return Trajectories(paths=paths, steps=steps, success=steps < horizon, loop=loop)


