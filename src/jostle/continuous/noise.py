"""Sensing and velocity errors of the planar feedback loop, probabilistic and bounded (thesis §5.2).

The thesis's chapter 5 model (thesis-ch1.txt L870-872, L905-909) uses

* an unbiased Gaussian **sensing** error, standard deviation 7/3 per axis, and
* a Gaussian **velocity** error whose standard deviation is 1/6 of the commanded speed.

Its non-deterministic (worst-case) counterparts replace each Gaussian by a ball of radius
``k_sigma`` standard deviations, ``k_sigma = 3`` by default: a sensing ball of radius 7 and a
velocity error of at most half the commanded speed, i.e. the actual velocity lies in the disk of
radius ``|v|/2`` about the command ``v`` (a cone of half-angle ``arcsin(1/2) = 30°``).  This
mapping is a reconstruction (thesis-notes §5.2): it reproduces the thesis's thresholds 8.1 and
15.1 exactly.

From the bounds follow the guaranteed-progress thresholds (thesis-notes §5.3): a step toward the
origin surely reduces the true distance iff the reading is farther than
``tau_sensed = eps_s / sqrt(1 - eps_v**2)``; every reading is that far iff the true distance is at
least ``tau_true = eps_s + tau_sensed``.  :func:`guaranteed_thresholds` gives the closed form and
:func:`worst_case_thresholds` an independent numerical worst-case search.

All classes work in ``dim`` dimensions (``dim >= 2``); the worst case is planar by symmetry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._validate import check_real
from jostle.errors import ParameterError

__all__ = [
    "THESIS_SIGMA_SENSE",
    "THESIS_SIGMA_VEL",
    "BoundedSensing",
    "BoundedVelocityError",
    "GaussianSensing",
    "ProportionalVelocityError",
    "Thresholds",
    "guaranteed_approach_length",
    "guaranteed_thresholds",
    "worst_case_thresholds",
]

#: Standard deviation of the thesis's planar sensing error (thesis-ch1.txt L870-872).
THESIS_SIGMA_SENSE: float = 7.0 / 3.0
#: Velocity-error standard deviation relative to the commanded speed (thesis-ch1.txt L905-909).
THESIS_SIGMA_VEL: float = 1.0 / 6.0


_finite = check_real  # shared with the rest of jostle (jostle._validate)


def _dim(dim: Any) -> int:
    if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or int(dim) < 2:
        raise ParameterError(f"dim={dim!r}: expected an integer dimension of at least 2")
    return int(dim)


def _k_sigma(k: float) -> float:
    return _finite("k_sigma", k, positive=True)


@dataclass(frozen=True)
class BoundedSensing:
    """Non-deterministic sensing: the reading lies in the ball of ``radius`` about the truth.

    Parameters
    ----------
    radius : float
        Radius ``eps_s`` of the sensing-error ball (thesis: 7), non-negative.
    dim : int
        Dimension of the space (default 2).

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §2.2.3, §5.2.2.
    """

    radius: float
    dim: int = 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _finite("radius", self.radius, nonneg=True))
        object.__setattr__(self, "dim", _dim(self.dim))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"type": "bounded-sensing", "radius": self.radius, "dim": self.dim}


@dataclass(frozen=True)
class BoundedVelocityError:
    """Non-deterministic control: ``|actual - commanded| <= rel_bound * |commanded|``.

    Parameters
    ----------
    rel_bound : float
        Relative bound ``eps_v`` in ``[0, 1)`` (thesis: 1/2).  At 1 or more the actual velocity may
        vanish or point anywhere, so no progress could ever be guaranteed; that is rejected.
    dim : int
        Dimension of the space (default 2).

    Notes
    -----
    The actual velocity lies in a ball of radius ``eps_v |v|`` about ``v``: its direction is within
    the half-angle ``arcsin(eps_v)`` of the command (30° for the thesis) and its speed within
    ``[(1 - eps_v)|v|, (1 + eps_v)|v|]``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.2.1.
    """

    rel_bound: float
    dim: int = 2

    def __post_init__(self) -> None:
        eps = _finite("rel_bound", self.rel_bound, nonneg=True)
        if eps >= 1.0:
            raise ParameterError(
                f"rel_bound={self.rel_bound!r}: a relative velocity error bound must be below 1 "
                "(at 1 or more the actual velocity can vanish, so no progress is guaranteed)"
            )
        object.__setattr__(self, "rel_bound", eps)
        object.__setattr__(self, "dim", _dim(self.dim))

    @property
    def half_angle(self) -> float:
        """Half-angle (radians) of the cone of actual directions, ``arcsin(rel_bound)``."""
        return math.asin(self.rel_bound)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"type": "bounded-velocity", "rel_bound": self.rel_bound, "dim": self.dim,
                "half_angle_deg": math.degrees(self.half_angle)}


@dataclass(frozen=True)
class GaussianSensing:
    """Gaussian sensing error: reading = true position + bias + N(0, sigma² I).

    Parameters
    ----------
    sigma : float
        Per-axis standard deviation (thesis: 7/3), non-negative.
    dim : int
        Dimension (default 2).
    bias : tuple of float, optional
        A constant sensor bias added to every reading (thesis-notes §5.4.3, our experiment); the
        default is no bias (the thesis's unbiased sensor).

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §2.2.3, §5.2.2.

    Examples
    --------
    >>> GaussianSensing().bounded().radius
    7.0
    """

    sigma: float = THESIS_SIGMA_SENSE
    dim: int = 2
    bias: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _finite("sigma", self.sigma, nonneg=True))
        object.__setattr__(self, "dim", _dim(self.dim))
        if self.bias is not None:
            b = tuple(_finite("bias", v) for v in np.asarray(self.bias, dtype=float).ravel())
            if len(b) != self.dim:
                raise ParameterError(
                    f"bias={self.bias!r}: expected {self.dim} components, one per axis"
                )
            object.__setattr__(self, "bias", None if not any(b) else b)

    @property
    def bias_vector(self) -> np.ndarray:
        """The bias as a float64 vector (zeros when unbiased)."""
        return np.zeros(self.dim) if self.bias is None else np.array(self.bias, dtype=np.float64)

    def bounded(self, *, k_sigma: float = 3.0) -> BoundedSensing:
        """The non-deterministic counterpart: a ball of radius ``k_sigma * sigma`` (§5.2.2).

        A bias is not part of the bound (the thesis's sensor is unbiased; ours is an experiment).
        """
        return BoundedSensing(radius=_k_sigma(k_sigma) * self.sigma, dim=self.dim)

    def sample(self, x: np.ndarray, *, rng: np.random.Generator) -> np.ndarray:
        """Readings for a batch of true positions ``x`` of shape ``(n, dim)``."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ParameterError(f"x has shape {x.shape}; expected (n, {self.dim})")
        return x + self.bias_vector + self.sigma * rng.standard_normal(x.shape)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"type": "gaussian-sensing", "sigma": self.sigma, "dim": self.dim,
                "bias": None if self.bias is None else list(self.bias)}


@dataclass(frozen=True)
class ProportionalVelocityError:
    """Gaussian velocity error proportional to the commanded speed.

    ``actual = v + |v| * rel_sigma * N(0, I)`` (thesis: ``rel_sigma = 1/6``).

    Parameters
    ----------
    rel_sigma : float
        Per-axis standard deviation relative to the commanded speed, in ``[0, 1)``.  A relative
        error of 1 or more is rejected (its 3-sigma bound could not guarantee anything either).
    dim : int
        Dimension (default 2).

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.2.1.

    Examples
    --------
    >>> ProportionalVelocityError().bounded().rel_bound
    0.5
    """

    rel_sigma: float = THESIS_SIGMA_VEL
    dim: int = 2

    def __post_init__(self) -> None:
        s = _finite("rel_sigma", self.rel_sigma, nonneg=True)
        if s >= 1.0:
            raise ParameterError(
                f"rel_sigma={self.rel_sigma!r}: a relative velocity error must be below 1 "
                "(a standard deviation of the commanded speed or more)"
            )
        object.__setattr__(self, "rel_sigma", s)
        object.__setattr__(self, "dim", _dim(self.dim))

    def bounded(self, *, k_sigma: float = 3.0) -> BoundedVelocityError:
        """The non-deterministic counterpart ``|error| <= k_sigma * rel_sigma * |v|`` (§5.2.1).

        Raises
        ------
        ParameterError
            When ``k_sigma * rel_sigma >= 1`` (no guaranteed progress is possible).
        """
        eps = _k_sigma(k_sigma) * self.rel_sigma
        if eps >= 1.0:
            raise ParameterError(
                f"rel_sigma={self.rel_sigma!r} with k_sigma={k_sigma!r} bounds the relative "
                f"velocity error by {eps:.6g}; expected below 1 for guaranteed progress"
            )
        return BoundedVelocityError(rel_bound=eps, dim=self.dim)

    def sample(self, v: np.ndarray, *, rng: np.random.Generator) -> np.ndarray:
        """Actual velocities for a batch of commands ``v`` of shape ``(n, dim)``."""
        v = np.asarray(v, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != self.dim:
            raise ParameterError(f"v has shape {v.shape}; expected (n, {self.dim})")
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        return v + self.rel_sigma * speed * rng.standard_normal(v.shape)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"type": "proportional-velocity", "rel_sigma": self.rel_sigma, "dim": self.dim}


@dataclass(frozen=True)
class Thresholds:
    """Guaranteed-progress thresholds (thesis-ch1.txt L926-934; thesis-notes §5.3).

    Attributes
    ----------
    sensed : float
        Reading distance beyond which a step toward the origin surely reduces the true distance
        (thesis: 8.1).
    true : float
        True distance from which every reading is beyond ``sensed`` (thesis: 15.1).
    sensing_radius, velocity_bound : float
        The bounds ``eps_s`` and ``eps_v`` they were computed from.
    method : str
        ``"closed-form"`` or ``"worst-case-search"``.
    """

    sensed: float
    true: float
    sensing_radius: float
    velocity_bound: float
    method: str

    def __post_init__(self) -> None:
        for name in ("sensed", "true", "sensing_radius", "velocity_bound"):
            object.__setattr__(self, name, _finite(name, getattr(self, name), nonneg=True))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"sensed": self.sensed, "true": self.true, "sensing_radius": self.sensing_radius,
                "velocity_bound": self.velocity_bound, "method": self.method}


def _bounds(sensing: GaussianSensing | BoundedSensing, velocity: ProportionalVelocityError
            | BoundedVelocityError, k_sigma: float) -> tuple[float, float]:
    s = sensing.bounded(k_sigma=k_sigma) if isinstance(sensing, GaussianSensing) else sensing
    v = (velocity.bounded(k_sigma=k_sigma) if isinstance(velocity, ProportionalVelocityError)
         else velocity)
    if not isinstance(s, BoundedSensing) or not isinstance(v, BoundedVelocityError):
        raise ParameterError(
            f"sensing={sensing!r}, velocity={velocity!r}: expected jostle.continuous error models"
        )
    return s.radius, v.rel_bound


def guaranteed_thresholds(
    sensing: GaussianSensing | BoundedSensing | None = None,
    velocity: ProportionalVelocityError | BoundedVelocityError | None = None,
    *,
    k_sigma: float = 3.0,
) -> Thresholds:
    """Closed-form guaranteed-progress thresholds from the error bounds.

    Parameters
    ----------
    sensing : GaussianSensing or BoundedSensing, optional
        Sensing error (default: the thesis's Gaussian, sigma 7/3); a Gaussian is bounded by
        ``k_sigma`` standard deviations.
    velocity : ProportionalVelocityError or BoundedVelocityError, optional
        Velocity error (default: the thesis's, 1/6 of the commanded speed).
    k_sigma : float
        Standard deviations per bound (default 3, thesis-notes §5.2).

    Returns
    -------
    Thresholds
        ``sensed = eps_s / sqrt(1 - eps_v**2)`` and ``true = eps_s + sensed``.

    Raises
    ------
    ParameterError
        When the velocity bound is 1 or more.

    Notes
    -----
    The true position lies in ``B(x*, eps_s)``, so the angle between it and the reading is at most
    ``arcsin(eps_s/|x*|)``; the actual velocity is within ``arcsin(eps_v)`` of the command.  The
    true distance surely decreases iff the two angles sum below 90°, i.e.
    ``|x*| cos(arcsin eps_v) > eps_s``.  Every reading satisfies ``|x*| >= |x| - eps_s``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.3;
       thesis-ch1.txt L926-934.

    Examples
    --------
    >>> t = guaranteed_thresholds()
    >>> round(t.sensed, 4), round(t.true, 4)
    (8.0829, 15.0829)
    """
    eps_s, eps_v = _bounds(sensing or GaussianSensing(), velocity or ProportionalVelocityError(),
                           k_sigma)
    sensed = eps_s / math.sqrt(1.0 - eps_v * eps_v)
    return Thresholds(sensed=sensed, true=eps_s + sensed, sensing_radius=eps_s,
                      velocity_bound=eps_v, method="closed-form")


def _worst_radial_rate(d: float, eps_s: float, eps_v: float) -> float:
    """Largest rate d|x|/dt over true x in B(x*, eps_s) and actual v in B(c, eps_v), |x*| = d.

    The command is the unit vector toward the origin, c = -x*/|x*|.  Found by a dense grid over
    (offset radius, offset angle, error angle) refined by a bounded quasi-Newton search; no
    geometric reduction is used, so it checks the closed form independently.
    """
    from scipy.optimize import minimize

    xs = np.array([d, 0.0])
    c = -xs / d

    def rate(z: np.ndarray) -> float:
        r, alpha, beta = z
        x = xs + r * np.array([math.cos(alpha), math.sin(alpha)])
        nx = math.hypot(x[0], x[1])
        if nx == 0.0:
            return 1.0 + eps_v  # at the origin every direction is "away"
        v = c + eps_v * np.array([math.cos(beta), math.sin(beta)])
        return float((x[0] * v[0] + x[1] * v[1]) / nx)

    rr = np.linspace(0.0, eps_s, 9)
    aa = np.linspace(-math.pi, math.pi, 73)
    bb = np.linspace(-math.pi, math.pi, 73)
    R, A, B = np.meshgrid(rr, aa, bb, indexing="ij")
    X = d + R * np.cos(A)
    Y = R * np.sin(A)
    N = np.hypot(X, Y)
    N = np.where(N == 0.0, 1.0, N)
    V0 = c[0] + eps_v * np.cos(B)
    V1 = eps_v * np.sin(B)
    F = (X * V0 + Y * V1) / N
    best = np.argsort(F.ravel())[-4:]
    bounds = [(0.0, eps_s), (-2 * math.pi, 2 * math.pi), (-2 * math.pi, 2 * math.pi)]
    out = -math.inf
    for k in best:
        i, j, m = np.unravel_index(k, F.shape)
        z0 = np.array([rr[i], aa[j], bb[m]])
        res = minimize(lambda z: -rate(z), z0, method="L-BFGS-B", bounds=bounds,
                       options={"ftol": 1e-15, "gtol": 1e-13, "maxiter": 500})
        out = max(out, -float(res.fun), float(F.flat[k]))
    return out


def worst_case_thresholds(
    sensing: GaussianSensing | BoundedSensing | None = None,
    velocity: ProportionalVelocityError | BoundedVelocityError | None = None,
    *,
    k_sigma: float = 3.0,
    tol: float = 1e-12,
) -> Thresholds:
    """Thresholds by a numerical worst-case search, independent of the closed form.

    ``sensed`` is the reading distance at which the largest radial rate (over every admissible true
    position and actual velocity, :func:`_worst_radial_rate`) crosses zero, found by Brent's method;
    ``true`` is the true distance at which the smallest reading distance (minimised numerically over
    the sensing sphere) reaches ``sensed``, also by bisection.

    Parameters
    ----------
    sensing, velocity, k_sigma
        As for :func:`guaranteed_thresholds`.
    tol : float
        Root searches stop when the bracket is narrower than ``tol`` times its upper end.

    Returns
    -------
    Thresholds
        With ``method="worst-case-search"``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.3.
    """
    eps_s, eps_v = _bounds(sensing or GaussianSensing(), velocity or ProportionalVelocityError(),
                           k_sigma)
    tol = _finite("tol", tol, positive=True)
    if eps_s == 0.0:
        return Thresholds(sensed=0.0, true=0.0, sensing_radius=0.0, velocity_bound=eps_v,
                          method="worst-case-search")
    from scipy.optimize import brentq

    lo, hi = eps_s, 2.0 * eps_s
    while _worst_radial_rate(hi, eps_s, eps_v) >= 0.0:
        lo, hi = hi, 2.0 * hi
    # the worst rate is continuous and increasing toward the origin; Brent's method brackets its
    # zero to ``tol`` relative
    sensed = float(brentq(lambda t: _worst_radial_rate(t, eps_s, eps_v), lo, hi,
                          xtol=tol * hi, rtol=4 * np.finfo(float).eps))

    from scipy.optimize import minimize_scalar

    def nearest_reading(t: float) -> float:
        def dist(theta: float) -> float:
            return math.hypot(t + eps_s * math.cos(theta), eps_s * math.sin(theta))

        grid = np.linspace(-math.pi, math.pi, 721)
        vals = np.hypot(t + eps_s * np.cos(grid), eps_s * np.sin(grid))
        k = int(np.argmin(vals))
        res = minimize_scalar(dist, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, 720)]),
                              method="bounded", options={"xatol": 1e-14})
        return min(float(res.fun), float(vals[k]))

    lo, hi = sensed, sensed + 2.0 * eps_s + 1.0
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        if nearest_reading(mid) >= sensed:
            hi = mid
        else:
            lo = mid
    return Thresholds(sensed=sensed, true=0.5 * (lo + hi), sensing_radius=eps_s,
                      velocity_bound=eps_v, method="worst-case-search")


def guaranteed_approach_length(
    reading_distance: Any,
    sensing: GaussianSensing | BoundedSensing | None = None,
    velocity: ProportionalVelocityError | BoundedVelocityError | None = None,
    *,
    k_sigma: float = 3.0,
) -> Any:
    """Path length along which a step toward the reading surely keeps approaching the origin.

    Moving from ``x`` along a unit direction ``w`` the distance to the origin decreases while the
    length travelled is below ``-x·w``; over every true ``x`` in ``B(x*, eps_s)`` and every actual
    direction within ``arcsin(eps_v)`` of ``-x*/|x*|`` the least value is
    ``l(d) = d sqrt(1 - eps_v²) - eps_s`` for a reading at distance ``d`` (thesis-notes §5.3,
    "maximum approach time"; the thesis's own formula is NOT FOUND).  At commanded speed ``V`` the
    actual speed is at most ``(1 + eps_v) V``, so a motion of duration ``l(d)/((1 + eps_v) V)`` is
    guaranteed to approach monotonically.  ``l`` is 0 at the sensed threshold and negative inside
    it (no guarantee).

    Parameters
    ----------
    reading_distance : float or array_like
        Distance ``d = |x*|`` of the reading from the origin.
    sensing, velocity, k_sigma
        As for :func:`guaranteed_thresholds`.

    Returns
    -------
    float or ndarray
        ``l(d)``.

    Examples
    --------
    >>> round(guaranteed_approach_length(10.0), 3)
    1.66
    """
    eps_s, eps_v = _bounds(sensing or GaussianSensing(), velocity or ProportionalVelocityError(),
                           k_sigma)
    d = np.asarray(reading_distance, dtype=np.float64)
    out = d * math.sqrt(1.0 - eps_v * eps_v) - eps_s
    return float(out) if out.ndim == 0 else out
