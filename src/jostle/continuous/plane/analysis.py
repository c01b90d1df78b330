"""Expected radial velocity and variance of the planar loop, semi-analytic and Monte Carlo (§5.4.1).

The semi-analytic moments integrate the reading's distribution exactly (noncentral chi densities and
Bessel ratios; thesis-notes §5.4.1 for ``dim=2``, our generalisation to any ``dim``); the Monte-Carlo
estimator samples the very displacement the simulator uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import RNGLike
from jostle._validate import check_real
from jostle.continuous.plane.model import MOTIONS, FeedbackLoop, PlaneEpisodes, _option
from jostle.continuous.plane.sim import _displacement, feedback_init
from jostle.errors import ParameterError
from jostle.mc.results import Z95

__all__ = [
    "MomentEstimate",
    "RadialMoments",
    "estimate_radial_moments",
    "radial_moments",
    "step_for_zero",
    "zero_velocity_radius",
]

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
    tol = check_real("tol", tol, positive=True)
    a_max = None if a_max is None else check_real("a_max", a_max, positive=True)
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
    target, tol = check_real("target", target, positive=True), check_real("tol", tol, positive=True)
    from scipy.optimize import brentq

    target = check_real("target", target, positive=True)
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
        return m - Z95 * se, m + Z95 * se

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
