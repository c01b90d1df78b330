"""The planar sense-or-randomize feedback loop and its expected radial velocity (thesis §5.3–5.4).

The task (thesis-ch1.txt L832-851): move a point into the goal disk ``|x| <= goal_radius`` centred
at the origin; the goal is recognised on entry.  The loop (thesis-ch1.txt L856-861, L926-929):

1. sense: reading ``x* = x + bias + N(0, sigma_sense² I)``;
2. if ``|x*| >= threshold`` (the guaranteed-progress threshold from the 3-sigma bounds, 8.083 for
   the thesis's errors), command a step of length ``step`` toward the origin, ``-step x*/|x*|``;
3. otherwise command a random motion (``motion="direction"``: uniform direction at full step;
   ``motion="disk"``: uniform in the disk of radius ``step``; the thesis's law is NOT FOUND, ours);
4. execute with velocity error ``|c| * sigma_vel * N(0, I)`` for a command ``c``;
5. stop when the true position enters the goal: by default when the straight segment of the step
   meets the goal disk (``hit="segment"``), or only at step end points (``hit="endpoint"``).

One iteration is one time unit, so the one-iteration displacement moments are the infinitesimal
parameters of the approximating diffusion (thesis-notes §5.1.1, §5.4.1).  The semi-analytic
moments below integrate the reading's distribution exactly (noncentral chi densities and Bessel
ratios; thesis-notes §5.4.1 for ``dim=2``, our generalisation to any ``dim``); the Monte-Carlo
estimator samples the very displacement the simulator uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_generator
from jostle._validate import check_real
from jostle.continuous.errors import (
    THESIS_SIGMA_SENSE,
    THESIS_SIGMA_VEL,
    GaussianSensing,
    ProportionalVelocityError,
    Thresholds,
    guaranteed_thresholds,
)
from jostle.errors import ParameterError

__all__ = [
    "DEFAULT_STEP",
    "HIT_RULES",
    "MOTIONS",
    "START_LAWS",
    "FeedbackLoop",
    "MomentEstimate",
    "PlaneEpisodes",
    "RadialMoments",
    "Trajectories",
    "convergence_times",
    "estimate_radial_moments",
    "feedback_init",
    "feedback_step",
    "radial_moments",
    "sample_displacement",
    "sample_trajectories",
    "step_for_zero",
    "zero_velocity_radius",
]

#: Random-motion laws of the randomizing branch (the thesis's law is NOT FOUND).
MOTIONS: tuple[str, ...] = ("direction", "disk")
#: When a step counts as reaching the goal.
HIT_RULES: tuple[str, ...] = ("segment", "endpoint")
#: Start laws: on the first axis at distance ``start``, or uniform on the sphere of that radius.
START_LAWS: tuple[str, ...] = ("axis", "sphere")
#: Default step length (ours: with it and ``motion="direction"`` the zero a0 of the expected radial
#: velocity is about 3, as in thesis figure 1.9; see :func:`zero_velocity_radius`).
DEFAULT_STEP: float = 0.25


def _option(name: str, value: Any, valid: tuple[str, ...]) -> str:
    if value not in valid:
        raise ParameterError(f"{name}={value!r}: expected one of {', '.join(map(repr, valid))}")
    return str(value)


_real = check_real  # shared with the rest of jostle (jostle._validate)


@dataclass(frozen=True)
class FeedbackLoop:
    """The sense-or-randomize loop of thesis §5.3 with its free parameters exposed.

    Parameters
    ----------
    goal_radius : float
        Radius of the goal disk about the origin, positive.
    step : float
        Commanded displacement per iteration (``L``; ours, default :data:`DEFAULT_STEP`).
    motion : {"direction", "disk"}
        Random-motion law (ours; the thesis's is NOT FOUND).
    sigma_sense : float
        Sensing standard deviation per axis (thesis 7/3).
    sigma_vel : float
        Velocity-error standard deviation relative to the commanded speed (thesis 1/6).
    k_sigma : float
        Standard deviations in the bounds that fix the threshold (thesis-notes §5.2: 3).
    dim : int
        Dimension (2 for the thesis; 3 for our extension).
    bias : tuple of float, optional
        Constant sensor bias (our experiment of thesis-notes §5.4.3).
    hit : {"segment", "endpoint"}
        Goal test: the step's straight segment meets the goal disk, or its end point lies in it.

    Attributes
    ----------
    thresholds : Thresholds
        Guaranteed-progress thresholds from the bounds (derived, not a free field).
    threshold : float
        ``thresholds.sensed``: readings at least this far give a step toward the origin.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.3;
       thesis-ch1.txt L856-861, L926-934.

    Examples
    --------
    >>> round(FeedbackLoop(goal_radius=1.0).threshold, 3)
    8.083
    """

    goal_radius: float = 1.0
    step: float = DEFAULT_STEP
    motion: str = "direction"
    sigma_sense: float = THESIS_SIGMA_SENSE
    sigma_vel: float = THESIS_SIGMA_VEL
    k_sigma: float = 3.0
    dim: int = 2
    bias: tuple[float, ...] | None = None
    hit: str = "segment"
    thresholds: Thresholds = field(init=False, repr=False, compare=False)
    threshold: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal_radius", _real("goal_radius", self.goal_radius,
                                                      positive=True))
        object.__setattr__(self, "step", _real("step", self.step, positive=True))
        object.__setattr__(self, "motion", _option("motion", self.motion, MOTIONS))
        object.__setattr__(self, "hit", _option("hit", self.hit, HIT_RULES))
        sensing = GaussianSensing(sigma=self.sigma_sense, dim=self.dim, bias=self.bias)
        velocity = ProportionalVelocityError(rel_sigma=self.sigma_vel, dim=self.dim)
        object.__setattr__(self, "sigma_sense", sensing.sigma)
        object.__setattr__(self, "sigma_vel", velocity.rel_sigma)
        object.__setattr__(self, "dim", sensing.dim)
        object.__setattr__(self, "bias", sensing.bias)
        th = guaranteed_thresholds(sensing, velocity, k_sigma=self.k_sigma)
        object.__setattr__(self, "k_sigma", float(self.k_sigma))
        object.__setattr__(self, "thresholds", th)
        object.__setattr__(self, "threshold", th.sensed)

    @property
    def sensing(self) -> GaussianSensing:
        """The sensing-error model."""
        return GaussianSensing(sigma=self.sigma_sense, dim=self.dim, bias=self.bias)

    @property
    def velocity(self) -> ProportionalVelocityError:
        """The velocity-error model."""
        return ProportionalVelocityError(rel_sigma=self.sigma_vel, dim=self.dim)

    @property
    def random_second_moment(self) -> float:
        """``E|c|²`` of a random command: ``L²`` (direction) or ``L² d/(d+2)`` (disk)."""
        if self.motion == "direction":
            return self.step**2
        return self.step**2 * self.dim / (self.dim + 2.0)

    def replace(self, **changes: Any) -> FeedbackLoop:
        """A copy with some fields changed (validated again)."""
        kw = {k: getattr(self, k) for k in ("goal_radius", "step", "motion", "sigma_sense",
                                            "sigma_vel", "k_sigma", "dim", "bias", "hit")}
        kw.update(changes)
        return FeedbackLoop(**kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "goal_radius": self.goal_radius, "step": self.step, "motion": self.motion,
            "sigma_sense": self.sigma_sense, "sigma_vel": self.sigma_vel,
            "k_sigma": self.k_sigma, "dim": self.dim,
            "bias": None if self.bias is None else list(self.bias), "hit": self.hit,
            "threshold_sensed": self.thresholds.sensed, "threshold_true": self.thresholds.true,
        }


@dataclass(frozen=True)
class PlaneEpisodes:
    """Parameters of a batch of episodes: the loop and where episodes start.

    Parameters
    ----------
    loop : FeedbackLoop
        The strategy and errors.
    start : float
        Distance of the start from the origin (must be outside the goal).
    start_law : {"axis", "sphere"}
        Start on the first axis (no loss by symmetry without bias) or uniformly on the sphere of
        radius ``start`` (use with a bias).
    """

    loop: FeedbackLoop
    start: float
    start_law: str = "axis"

    def __post_init__(self) -> None:
        if not isinstance(self.loop, FeedbackLoop):
            raise ParameterError(f"loop={self.loop!r}: expected a FeedbackLoop")
        start = _real("start", self.start, nonneg=True)
        if start <= self.loop.goal_radius:
            raise ParameterError(
                f"start={self.start!r}: expected a start outside the goal disk of radius "
                f"{self.loop.goal_radius!r}"
            )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "start_law", _option("start_law", self.start_law, START_LAWS))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"loop": self.loop.to_dict(), "start": self.start, "start_law": self.start_law}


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


# --------------------------------------------------------------------------------------------
# Expected radial velocity and variance, semi-analytic (thesis-notes §5.4.1) and Monte Carlo.


@dataclass(frozen=True, eq=False)
class RadialMoments:
    """One-iteration displacement moments as functions of the distance ``a`` from the origin.

    Attributes
    ----------
    a : ndarray
        Distances.
    p_directed : ndarray
        ``J0 = P(|x*| >= threshold)``.
    j1 : ndarray
        ``J1 = E[cos φ; directed]`` (φ: angle between reading and position).
    cos2 : ndarray
        ``E[cos² φ; directed]``.
    mean_radial : ndarray
        ``E[x̂·Δx] = -L J1`` (the radial component of the mean displacement).
    second_radial : ndarray
        ``E[(x̂·Δx)²]``.
    second_perp : ndarray
        ``E[|Δx - (x̂·Δx) x̂|²]``.
    drift : ndarray
        Radial drift of the approximating diffusion (Itô): ``mean_radial + second_perp/(2a)``.
    variance : ndarray
        Radial variance: ``second_radial`` (``variance="second-moment"``) or that minus
        ``mean_radial²`` (``"covariance"``).
    loop : FeedbackLoop
    """

    a: np.ndarray
    p_directed: np.ndarray
    j1: np.ndarray
    cos2: np.ndarray
    mean_radial: np.ndarray
    second_radial: np.ndarray
    second_perp: np.ndarray
    drift: np.ndarray
    variance: np.ndarray
    loop: FeedbackLoop
    variance_form: str = "second-moment"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {k: getattr(self, k).tolist() for k in (
            "a", "p_directed", "j1", "cos2", "mean_radial", "second_radial", "second_perp",
            "drift", "variance")} | {"loop": self.loop.to_dict(),
                                     "variance_form": self.variance_form}


VARIANCE_FORMS: tuple[str, ...] = ("second-moment", "covariance")

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


def _reading_integrals(a: np.ndarray, sigma: float, tau: float, dim: int, *,
                       panels: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(J0, J1, E[cos²φ; |x*| >= tau])`` for true distances ``a`` (vectorised).

    The reading's distance ρ has the noncentral chi density
    ``f(ρ) = (1/σ)(ρ/σ)^{d/2}(a/σ)^{-ν} exp(-(ρ-a)²/(2σ²)) ive(ν, aρ/σ²)``, ``ν = d/2 - 1``, and
    given ρ, ``E[cos φ | ρ] = I_{ν+1}(κ)/I_ν(κ)`` and
    ``E[cos² φ | ρ] = (I_{ν+2}(κ) + I_{ν+1}(κ)/κ)/I_ν(κ)``
    with ``κ = aρ/σ²``.  Integrated over ρ ≥ τ by composite Gauss–Legendre on
    ``[max(τ, a - 14σ), max(τ, a) + 14σ]`` (the rest weighs below e^{-98}).
    """
    from scipy.special import chdtrc, ive

    a = np.asarray(a, dtype=np.float64)
    nu = dim / 2.0 - 1.0
    if sigma == 0.0:
        directed = (a >= tau).astype(np.float64)
        return directed, directed, directed
    small = a < 1e-9 * sigma
    ae = np.where(small, 1e-9 * sigma, a)
    lo = np.maximum(tau, ae - 14.0 * sigma)
    hi = np.maximum(tau, ae) + 14.0 * sigma
    edges = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, panels + 1)[None, :]
    half = 0.5 * (edges[:, 1:] - edges[:, :-1])
    mid = 0.5 * (edges[:, 1:] + edges[:, :-1])
    rho = (mid[:, :, None] + half[:, :, None] * _GL_X[None, None, :]).reshape(a.size, -1)
    w = (half[:, :, None] * _GL_W[None, None, :]).reshape(a.size, -1)
    A = ae[:, None]
    kappa = A * rho / sigma**2
    base = (1.0 / sigma) * (rho / sigma) ** (dim / 2.0) * (A / sigma) ** (-nu) * \
        np.exp(-((rho - A) ** 2) / (2.0 * sigma**2))
    i0 = ive(nu, kappa)
    i1 = ive(nu + 1.0, kappa)
    i2 = ive(nu + 2.0, kappa)
    j0 = np.sum(w * base * i0, axis=1)
    j1 = np.sum(w * base * i1, axis=1)
    c2 = np.sum(w * base * (i2 + i1 / kappa), axis=1)
    # exact limits at the origin: isotropic readings
    p0 = chdtrc(dim, (tau / sigma) ** 2)
    j0 = np.where(small, p0, j0)
    j1 = np.where(small, 0.0, j1)
    c2 = np.where(small, p0 / dim, c2)
    return j0, j1, c2


def radial_moments(loop: FeedbackLoop, a: Any, *, variance: str = "second-moment"
                   ) -> RadialMoments:
    """Semi-analytic one-iteration moments and the radial diffusion coefficients.

    Parameters
    ----------
    loop : FeedbackLoop
        An unbiased loop (a bias breaks the radial symmetry; use
        :func:`estimate_radial_moments`).
    a : array_like
        Distances from the origin, non-negative.
    variance : {"second-moment", "covariance"}
        Radial variance as the second moment (thesis-notes §5.4.1) or the covariance.

    Returns
    -------
    RadialMoments

    Notes
    -----
    With ``p = J0``, ``s_v = sigma_vel``, ``m = E|c|²`` of a random command and ``d = dim``:

    * ``E[x̂·Δx] = -L J1``;
    * ``E[(x̂·Δx)²] = L² E[cos²φ; D] + L² s_v² p + (1 - p) m (1/d + s_v²)``;
    * ``E[|Δx_⊥|²] = L² (p - E[cos²φ; D]) + (d - 1) L² s_v² p + (1 - p) m (d - 1)(1/d + s_v²)``;
    * drift ``μ_r = E[x̂·Δx] + E[|Δx_⊥|²]/(2a)`` (Itô's formula for ``r = |x|``), variance
      ``σ_r² = E[(x̂·Δx)²]``.

    For ``d = 2``, ``motion="direction"`` this is thesis-notes §5.4.1:
    ``μ_r = -L J1 + L²[(1 - J2)/2 + 1/36]/(2a)``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.1.
    """
    if loop.bias is not None:
        raise ParameterError(
            f"bias={loop.bias!r}: semi-analytic moments assume an unbiased sensor; "
            "use estimate_radial_moments for a biased one"
        )
    variance = _option("variance", variance, VARIANCE_FORMS)
    arr = np.atleast_1d(np.asarray(a, dtype=np.float64))
    if arr.ndim != 1 or np.any(~np.isfinite(arr)) or np.any(arr < 0):
        raise ParameterError(f"a={a!r}: expected finite non-negative distances")
    d = loop.dim
    L = loop.step
    sv2 = loop.sigma_vel**2
    m = loop.random_second_moment
    p, j1, c2 = _reading_integrals(arr, loop.sigma_sense, loop.threshold, d)
    mean_r = -L * j1
    sec_r = L**2 * c2 + L**2 * sv2 * p + (1.0 - p) * m * (1.0 / d + sv2)
    sec_p = L**2 * (p - c2) + (d - 1) * L**2 * sv2 * p + (1.0 - p) * m * (d - 1) * (1.0 / d + sv2)
    with np.errstate(divide="ignore"):
        drift = mean_r + np.where(arr > 0, sec_p / (2.0 * np.where(arr > 0, arr, 1.0)), np.inf)
    var = sec_r if variance == "second-moment" else sec_r - mean_r**2
    return RadialMoments(a=arr, p_directed=p, j1=j1, cos2=c2, mean_radial=mean_r,
                         second_radial=sec_r, second_perp=sec_p, drift=drift, variance=var,
                         loop=loop, variance_form=variance)


def zero_velocity_radius(loop: FeedbackLoop, *, a_max: float | None = None,
                         tol: float = 1e-10) -> float:
    """The zero ``a0`` of the expected radial velocity (thesis figure 1.9: about 3).

    The drift is positive near the origin (randomization pushes outward) and negative far out;
    ``a0`` is its first sign change, located on a grid and refined by Brent's method.

    Parameters
    ----------
    loop : FeedbackLoop
        An unbiased loop.
    a_max : float, optional
        Search up to this distance (default: ``threshold_true + 10 sigma``).
    tol : float
        Absolute tolerance of the root.

    Returns
    -------
    float
        ``a0``, or ``inf`` when the drift never turns inward up to ``a_max``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.2;
       thesis-ch1.txt L886-899.

    Examples
    --------
    >>> 2.5 < zero_velocity_radius(FeedbackLoop()) < 3.5
    True
    """
    from scipy.optimize import brentq

    hi = a_max if a_max is not None else (loop.thresholds.true + 10.0 * loop.sigma_sense
                                          + 10.0 * loop.step)
    grid = np.geomspace(1e-3 * loop.step, hi, 400)
    mu = radial_moments(loop, grid).drift
    neg = np.flatnonzero(mu < 0)
    if neg.size == 0:
        return math.inf
    k = int(neg[0])
    if k == 0:
        return float(grid[0])

    def f(x: float) -> float:
        return float(radial_moments(loop, [x]).drift[0])

    return float(brentq(f, grid[k - 1], grid[k], xtol=tol, rtol=4 * np.finfo(float).eps))


def step_for_zero(target: float = 3.0, *, motion: str = "direction",
                  loop: FeedbackLoop | None = None, tol: float = 1e-8) -> float:
    """The step length ``L`` at which the zero of the expected radial velocity equals ``target``.

    The zero ``a0`` grows with ``L`` (larger random steps push outward harder); Brent's method on
    ``L`` in ``[0.01, 10]`` finds the setting that reproduces a stated ``a0`` (thesis figure 1.9:
    about 3).

    Parameters
    ----------
    target : float
        The wanted ``a0`` (positive).
    motion : {"direction", "disk"}
        Random-motion law.
    loop : FeedbackLoop, optional
        Other parameters (errors, dimension); its ``step`` and ``motion`` are replaced.
    tol : float
        Absolute tolerance on ``L``.

    Returns
    -------
    float
        ``L``.

    Raises
    ------
    ParameterError
        When ``target`` is not reached for any ``L`` in the bracket.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.2.
    """
    from scipy.optimize import brentq

    target = _real("target", target, positive=True)
    base = (loop or FeedbackLoop()).replace(motion=_option("motion", motion, MOTIONS))

    def f(L: float) -> float:
        return zero_velocity_radius(base.replace(step=L)) - target

    lo, hi = 0.01, 10.0
    flo, fhi = f(lo), f(hi)
    if not (flo < 0 < fhi):
        raise ParameterError(
            f"target={target!r}: a0 ranges over [{flo + target:.4g}, {fhi + target:.4g}] for "
            f"step lengths in [{lo}, {hi}]; expected a target inside it"
        )
    return float(brentq(f, lo, hi, xtol=tol))


@dataclass(frozen=True, eq=False)
class MomentEstimate:
    """Monte-Carlo estimates of the one-iteration moments at distances ``a``.

    Each quantity has a mean and a standard error (``*_se``) over ``n_samples`` independent
    one-step samples from the position ``a e1`` (or uniform on the sphere with a bias).

    Attributes
    ----------
    drift, drift_se : ndarray
        Per-sample ``x̂·Δx + |Δx_⊥|²/(2a)``: the Itô radial drift (same target as
        :attr:`RadialMoments.drift`).
    second_radial, second_radial_se : ndarray
        ``(x̂·Δx)²``: the second-moment radial variance.
    mean_radial, mean_radial_se : ndarray
        ``x̂·Δx``.
    delta_r, delta_r_se : ndarray
        The chain's exact one-step radial change ``|x + Δx| - |x|`` (differs from the Itô drift
        by O(L³/a²)).
    p_directed : ndarray
        Fraction of directed steps.
    """

    a: np.ndarray
    n_samples: int
    drift: np.ndarray
    drift_se: np.ndarray
    second_radial: np.ndarray
    second_radial_se: np.ndarray
    mean_radial: np.ndarray
    mean_radial_se: np.ndarray
    delta_r: np.ndarray
    delta_r_se: np.ndarray
    p_directed: np.ndarray
    entropy: int | None
    loop: FeedbackLoop

    def ci95(self, name: str = "drift") -> tuple[np.ndarray, np.ndarray]:
        """Normal 95% confidence band ``(lo, hi)`` for one of the estimated quantities."""
        if name not in ("drift", "second_radial", "mean_radial", "delta_r"):
            raise ParameterError(
                f"name={name!r}: expected 'drift', 'second_radial', 'mean_radial' or 'delta_r'"
            )
        m, se = getattr(self, name), getattr(self, name + "_se")
        return m - 1.959963984540054 * se, m + 1.959963984540054 * se

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        keys = ("a", "drift", "drift_se", "second_radial", "second_radial_se", "mean_radial",
                "mean_radial_se", "delta_r", "delta_r_se", "p_directed")
        return {k: getattr(self, k).tolist() for k in keys} | {
            "n_samples": self.n_samples, "entropy": self.entropy, "loop": self.loop.to_dict()}


def estimate_radial_moments(loop: FeedbackLoop, a: Any, *, n_samples: int = 100_000,
                            rng: RNGLike = None) -> MomentEstimate:
    """Monte-Carlo estimates of the radial drift and variance from the simulator's own step.

    Parameters
    ----------
    loop : FeedbackLoop
        The loop (a bias is allowed: then positions are uniform on the sphere of radius ``a`` and
        the estimates are averages over directions).
    a : array_like
        Distances, positive.
    n_samples : int
        One-step samples per distance.
    rng : int, SeedSequence, Generator or None
        Randomness; distance ``i`` uses child ``i`` of it.

    Returns
    -------
    MomentEstimate

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.1.
    """
    from jostle._rng import as_seed_sequence, entropy_of

    arr = np.atleast_1d(np.asarray(a, dtype=np.float64))
    if arr.ndim != 1 or np.any(~np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError(f"a={a!r}: expected finite positive distances")
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples < 2:
        raise ParameterError(f"n_samples={n_samples!r}: expected an integer of at least 2")
    root = as_seed_sequence(rng)
    seeds = root.spawn(arr.size)
    out: dict[str, list[float]] = {k: [] for k in (
        "drift", "drift_se", "second_radial", "second_radial_se", "mean_radial",
        "mean_radial_se", "delta_r", "delta_r_se", "p_directed")}
    d = loop.dim
    sqrt_n = math.sqrt(n_samples)
    for ai, seed in zip(arr, seeds):
        gen = np.random.default_rng(seed)
        if loop.bias is None:
            pos = tuple([np.full(n_samples, ai)] + [np.zeros(n_samples) for _ in range(d - 1)])
        else:
            pos = feedback_init(PlaneEpisodes(loop.replace(goal_radius=min(loop.goal_radius,
                                                                           ai / 2)), ai, "sphere"),
                                n_samples, gen)
        disp, directed = _displacement(loop, pos, gen)
        radial = sum(pos[i] * disp[i] for i in range(d)) / ai
        tot2 = sum(disp[i] * disp[i] for i in range(d))
        perp2 = tot2 - radial * radial
        g = radial + perp2 / (2.0 * ai)
        h = radial * radial
        new_r = np.sqrt(sum((pos[i] + disp[i]) ** 2 for i in range(d)))
        dr = new_r - ai
        for name, v in (("drift", g), ("second_radial", h), ("mean_radial", radial),
                        ("delta_r", dr)):
            out[name].append(float(v.mean()))
            out[name + "_se"].append(float(v.std(ddof=1)) / sqrt_n)
        out["p_directed"].append(float(np.mean(directed)))
    arrays = {k: np.array(v) for k, v in out.items()}
    return MomentEstimate(a=arr, n_samples=n_samples, entropy=entropy_of(rng)
                          if entropy_of(rng) is not None else
                          (int(root.entropy) if isinstance(root.entropy, int) else None),
                          loop=loop, **arrays)
