"""The approximating radial diffusion and its expected passage times (thesis §5.1, §5.4).

The one-iteration displacement moments of the feedback loop (:mod:`jostle.continuous.plane`)
are the infinitesimal parameters of a diffusion; its radial part ``r = |x|`` has drift ``μ(r)`` and
variance ``σ²(r)``.  The expected time to reach the goal radius ``r_g`` from ``r0``, with a
reflecting wall at ``R``, solves ``(σ²/2) u'' + μ u' = -1``, ``u(r_g) = 0``, ``u'(R) = 0``:

    ``u(r0) = ∫_{r_g}^{r0} dy ∫_y^R (2/σ²(z)) exp(∫_y^z 2μ(w)/σ²(w) dw) dz``.

(thesis-notes §5.1.2 prints the inner exponent with a minus sign; with μ the drift in the direction
of increasing r the sign is plus, as the closed forms below confirm: ours, derived.)  The integral
is evaluated on a grid by trapezoid sums with a backward recurrence that never exponentiates more
than one grid step at a time, so strongly inward drifts do not overflow.

Checks (thesis-notes §5.1.3-5.1.4): Brownian motion with drift on an interval, and the
d-dimensional Bessel process; and the expected-progress bound ``(r0 - r_g)/v`` when the drift is
at most ``-v < 0`` on ``[r_g, R]`` (thesis-ch1.txt L177-179, §3.5).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle._rng import RNGLike
from jostle._validate import check_real
from jostle.continuous.plane.analysis import radial_moments
from jostle.continuous.plane.model import FeedbackLoop, PlaneEpisodes
from jostle.continuous.plane.sim import feedback_init, feedback_step
from jostle.errors import ParameterError
from jostle.mc.results import SimulationResult

__all__ = [
    "DEFAULT_OUTER",
    "RadialDiffusion",
    "TimeGrid",
    "TimeGridRow",
    "bessel_time",
    "brownian_interval_time",
    "drift_bound",
    "loop_diffusion",
    "passage_time",
    "time_grid",
]

#: Reflecting outer radius of the loop's diffusion (thesis-notes §5.4.2: R = 80, where the drift
#: is strongly inward; ours, exposed as ``outer``).
DEFAULT_OUTER: float = 80.0


@dataclass(frozen=True, eq=False)
class RadialDiffusion:
    """A one-dimensional diffusion on ``r > 0``, coefficients tabulated on a grid.

    Parameters
    ----------
    r : ndarray
        Increasing grid of radii.
    drift : ndarray
        ``μ(r)`` at the grid points.
    variance : ndarray
        ``σ²(r) > 0`` at the grid points.
    label : str
        What the coefficients describe.

    Notes
    -----
    Between grid points the coefficients are interpolated by a cubic spline
    (:class:`scipy.interpolate.CubicSpline`); :meth:`from_functions` tabulates exact callables.
    """

    r: np.ndarray
    drift: np.ndarray
    variance: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        r = np.array(self.r, dtype=np.float64)
        mu = np.array(self.drift, dtype=np.float64)
        var = np.array(self.variance, dtype=np.float64)
        if r.ndim != 1 or r.size < 4 or mu.shape != r.shape or var.shape != r.shape:
            raise ParameterError("r, drift and variance must be 1-D arrays of one length >= 4")
        if np.any(np.diff(r) <= 0) or r[0] <= 0:
            raise ParameterError("r must be positive and strictly increasing")
        if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(var))) or np.any(var <= 0):
            bad = int(np.flatnonzero(~np.isfinite(mu) | ~np.isfinite(var) | (var <= 0))[0])
            raise ParameterError(
                f"coefficients at r={r[bad]!r}: drift={mu[bad]!r}, variance={var[bad]!r}; "
                "expected finite drift and positive variance"
            )
        for a in (r, mu, var):
            a.setflags(write=False)
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "drift", mu)
        object.__setattr__(self, "variance", var)

    @classmethod
    def from_functions(cls, drift: Callable[[np.ndarray], np.ndarray],
                       variance: Callable[[np.ndarray], np.ndarray], *, r_min: float,
                       r_max: float, n_grid: int = 4000, label: str = "") -> RadialDiffusion:
        """Tabulate vectorised callables on a grid dense near ``r_min`` (geometric + uniform).

        Parameters
        ----------
        drift, variance : callable
            Vectorised ``μ(r)`` and ``σ²(r)``.
        r_min, r_max : float
            Range of the grid.
        n_grid : int
            Grid size.
        label : str
            Description.

        Returns
        -------
        RadialDiffusion
        """
        r = _grid(check_real("r_min", r_min, positive=True),
                  check_real("r_max", r_max, positive=True), n_grid)
        return cls(r=r, drift=np.broadcast_to(drift(r), r.shape),
                   variance=np.broadcast_to(variance(r), r.shape), label=label)

    def coefficients(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(μ(r), σ²(r))`` at arbitrary radii within the grid (cubic spline).

        Parameters
        ----------
        r : ndarray
            Radii within the tabulated range.

        Returns
        -------
        (ndarray, ndarray)
            Drift and variance.
        """
        from scipy.interpolate import CubicSpline

        r = np.asarray(r, dtype=np.float64)
        if np.any(r < self.r[0] * (1 - 1e-12)) or np.any(r > self.r[-1] * (1 + 1e-12)):
            raise ParameterError(
                f"radii outside the tabulated range [{self.r[0]}, {self.r[-1]}]"
            )
        mu = CubicSpline(self.r, self.drift)(r)
        var = CubicSpline(self.r, self.variance)(r)
        return np.asarray(mu), np.asarray(var)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"label": self.label, "r": self.r.tolist(), "drift": self.drift.tolist(),
                "variance": self.variance.tolist()}


def _grid(lo: float, hi: float, n: int) -> np.ndarray:
    if hi <= lo:
        raise ParameterError(f"r_max={hi!r} must exceed r_min={lo!r}")
    half = max(n // 2, 8)
    g = np.unique(np.concatenate([np.geomspace(lo, hi, half), np.linspace(lo, hi, half)]))
    return g


def passage_time(diffusion: RadialDiffusion, goal_radius: float, start: float | Sequence[float] | np.ndarray,
                 *, outer: float | None = None, n_grid: int = 4000) -> Any:
    """Expected first-passage time to ``goal_radius`` from ``start``, reflecting at ``outer``.

    Parameters
    ----------
    diffusion : RadialDiffusion
        Radial drift and variance (tabulated over at least ``[goal_radius, outer]``).
    goal_radius : float
        Absorbing radius ``r_g > 0``.
    start : float or sequence of float
        Start radii in ``[r_g, outer]``.
    outer : float, optional
        Reflecting radius (default: the end of the diffusion's grid).
    n_grid : int
        Integration grid size (geometric near ``r_g`` plus uniform).

    Returns
    -------
    float or ndarray
        ``E[T]`` in the diffusion's time unit (iterations for the loop).

    Notes
    -----
    With ``Φ(y) = ∫_{r_g}^y 2μ/σ²``, ``u'(y) = H(y) = ∫_y^R (2/σ²(z)) e^{Φ(z) - Φ(y)} dz`` obeys the
    backward recurrence ``H_i = e^{Φ_{i+1} - Φ_i} H_{i+1} + (h_i/2)(2/σ²_i + e^{Φ_{i+1} - Φ_i}
    2/σ²_{i+1})`` (trapezoid), ``H_N = 0``; then ``u(r0) = ∫_{r_g}^{r0} H``.  Second-order accurate
    in the grid spacing.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.1.2, §5.4.2.

    Examples
    --------
    >>> bm = RadialDiffusion.from_functions(lambda r: -np.ones_like(r), lambda r: np.ones_like(r),
    ...                                     r_min=1.0, r_max=30.0)
    >>> round(float(passage_time(bm, 1.0, 11.0)), 4)  # about distance / speed
    10.0
    """
    rg = check_real("goal_radius", goal_radius, positive=True)
    R = float(diffusion.r[-1]) if outer is None else check_real("outer", outer, positive=True)
    starts = np.atleast_1d(np.asarray(start, dtype=np.float64))
    if np.any(~np.isfinite(starts)) or np.any(starts < rg) or np.any(starts > R):
        raise ParameterError(
            f"start={start!r}: expected radii between goal_radius={rg!r} and outer={R!r}"
        )
    if R <= rg:
        raise ParameterError(f"outer={R!r}: expected beyond goal_radius={rg!r}")
    y = np.unique(np.concatenate([_grid(rg, R, n_grid), starts]))
    y2 = np.empty(2 * y.size - 1)
    y2[0::2] = y
    y2[1::2] = 0.5 * (y[:-1] + y[1:])
    # Richardson extrapolation of the second-order trapezoid scheme on nested grids
    u = (4.0 * _passage_on_grid(diffusion, y2)[0::2] - _passage_on_grid(diffusion, y)) / 3.0
    out = np.interp(starts, y, u)
    if np.ndim(start) == 0:
        return float(out[0])
    return out


def _passage_on_grid(diffusion: RadialDiffusion, y: np.ndarray) -> np.ndarray:
    """``u`` at the grid points ``y`` (``y[0]`` the goal, ``y[-1]`` the wall), trapezoid rule."""
    mu, var = diffusion.coefficients(y)
    if np.any(var <= 0):
        raise ParameterError("the diffusion's variance must be positive on [goal_radius, outer]")
    f = 2.0 * mu / var
    h = np.diff(y)
    dphi = 0.5 * h * (f[:-1] + f[1:])  # Φ_{i+1} - Φ_i
    inv = 2.0 / var
    a = np.exp(dphi)
    H = np.empty(y.size)
    H[-1] = 0.0
    # Backward recurrence; one exponential of one grid step at a time (no overflow).
    Hn = 0.0
    a_l = a.tolist()
    h_l = h.tolist()
    inv_l = inv.tolist()
    for i in range(y.size - 2, -1, -1):
        ai = a_l[i]
        Hn = ai * Hn + 0.5 * h_l[i] * (inv_l[i] + ai * inv_l[i + 1])
        H[i] = Hn
    return np.concatenate([[0.0], np.cumsum(0.5 * h * (H[:-1] + H[1:]))])


def brownian_interval_time(x: Any, *, mu: float, sigma2: float, b: float,
                           boundary: str = "reflecting") -> Any:
    """Expected exit time of ``dX = μ dt + σ dW`` on ``[0, b]`` (thesis-notes §5.1.3).

    Parameters
    ----------
    x : array_like
        Starts in ``[0, b]``.
    mu : float
        Drift (negative: toward the goal at 0).
    sigma2 : float
        Variance per unit time, positive.
    b : float
        Interval end, positive.
    boundary : {"reflecting", "absorbing"}
        The condition at ``b`` (the goal at 0 is absorbing).

    Returns
    -------
    float or ndarray
        Closed form: reflecting, ``v = -μ``: ``x/v - (σ²/(2v²)) e^{-2vb/σ²}(e^{2vx/σ²} - 1)``
        (``x(2b - x)/σ²`` at ``μ = 0``); absorbing: ``-x/μ + (b/μ)(1 - e^{-2μx/σ²})/(1 -
        e^{-2μb/σ²})`` (``x(b - x)/σ²`` at ``μ = 0``).

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.1.3.
    """
    mu = check_real("mu", mu)
    s2 = check_real("sigma2", sigma2, positive=True)
    b = check_real("b", b, positive=True)
    if boundary not in ("reflecting", "absorbing"):
        raise ParameterError(f"boundary={boundary!r}: expected 'reflecting' or 'absorbing'")
    xs = np.asarray(x, dtype=np.float64)
    k = 2.0 * mu / s2
    if abs(k) * b < 1e-5:
        # series in k = 2μ/σ² (relative error below 1e-10): the closed forms cancel badly here.
        # Reflecting: u = (2/σ²)[bx - x²/2 + (k/6)(b³ - (b-x)³) + (k²/24)(b⁴ - (b-x)⁴)];
        # absorbing: u = x(b - x)/σ² [1 + k(b - 2x)/6] + O(k²).
        c = b - xs
        if boundary == "reflecting":
            out = (2.0 / s2) * (b * xs - xs * xs / 2 + (k / 6) * (b**3 - c**3)
                                + (k * k / 24) * (b**4 - c**4))
        else:
            out = xs * c / s2 * (1.0 + k * (b - 2 * xs) / 6.0)
        out = np.asarray(out)
    elif boundary == "reflecting":
        v = -mu
        out = xs / v - (s2 / (2 * v * v)) * np.exp(-2 * v * b / s2) * np.expm1(2 * v * xs / s2)
    else:
        out = -xs / mu + (b / mu) * (-np.expm1(-k * xs)) / (-np.expm1(-k * b))
    return float(out) if np.ndim(out) == 0 else out


def bessel_time(start: Any, *, goal_radius: float, outer: float, dim: int = 2,
                sigma2: float = 1.0) -> Any:
    """Expected time for the radius of d-dimensional Brownian motion to fall to ``goal_radius``.

    Reflecting at ``outer``; per-axis variance ``sigma2`` per unit time, so the radial process has
    drift ``(d - 1)σ²/(2r)`` and variance ``σ²`` (thesis-notes §5.1.4).

    Parameters
    ----------
    start : array_like
        Start radii ``r0`` in ``[goal_radius, outer]``.
    goal_radius : float
        Absorbing radius ``r_g``.
    outer : float
        Reflecting radius ``R``.
    dim : int
        Dimension ``d >= 2``.
    sigma2 : float
        Per-axis variance per unit time.

    Returns
    -------
    float or ndarray
        ``d = 2``: ``[R² ln(r0/r_g) - (r0² - r_g²)/2]/σ²``; ``d >= 3``:
        ``(r_g² - r0²)/(dσ²) + (2R^d/(d(d-2)σ²))(r_g^{2-d} - r0^{2-d})``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.1.4.
    """
    rg = check_real("goal_radius", goal_radius, positive=True)
    R = check_real("outer", outer, positive=True)
    s2 = check_real("sigma2", sigma2, positive=True)
    if isinstance(dim, bool) or not isinstance(dim, int) or dim < 2:
        raise ParameterError(f"dim={dim!r}: expected an integer of at least 2")
    r0 = np.asarray(start, dtype=np.float64)
    if dim == 2:
        out = (R * R * np.log(r0 / rg) - (r0 * r0 - rg * rg) / 2.0) / s2
    else:
        d = dim
        out = (rg * rg - r0 * r0) / (d * s2) + (2.0 * R**d / (d * (d - 2) * s2)) * (
            rg ** (2 - d) - r0 ** (2 - d))
    return float(out) if np.ndim(out) == 0 else out


def loop_diffusion(loop: FeedbackLoop, *, r_min: float | None = None,
                   outer: float = DEFAULT_OUTER, n_grid: int = 1500,
                   variance: str = "second-moment") -> RadialDiffusion:
    """The radial diffusion approximating the feedback loop (thesis-notes §5.4.1).

    Parameters
    ----------
    loop : FeedbackLoop
        An unbiased loop.
    r_min : float, optional
        Smallest radius tabulated (default: the loop's goal radius).
    outer : float
        Largest radius (the reflecting wall; default :data:`DEFAULT_OUTER`).
    n_grid : int
        Tabulation points (the semi-analytic moments are smooth; a spline interpolates them).
    variance : {"second-moment", "covariance"}
        Form of the radial variance.

    Returns
    -------
    RadialDiffusion

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.1-5.4.2.
    """
    lo = loop.goal_radius if r_min is None else check_real("r_min", r_min, positive=True)
    r = _grid(lo, check_real("outer", outer, positive=True), n_grid)
    m = radial_moments(loop, r, variance=variance)
    return RadialDiffusion(r=r, drift=m.drift, variance=m.variance,
                           label=f"feedback loop L={loop.step} motion={loop.motion}")


def drift_bound(diffusion: RadialDiffusion, goal_radius: float, start: float) -> float:
    """The expected-progress bound ``(r0 - r_g)/v`` with ``v = min_{[r_g, R]} (-μ)``.

    Applies only when the drift points inward on the whole of ``[r_g, R]`` (``v > 0``); returns
    ``inf`` otherwise (the theorem says nothing there, thesis-notes §3.5 remark iv).

    Parameters
    ----------
    diffusion : RadialDiffusion
        Radial coefficients.
    goal_radius : float
        Goal radius ``r_g``.
    start : float
        Start radius ``r0``.

    Returns
    -------
    float
        The bound, or ``inf`` where it does not apply.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §3.5, §5.1.2;
       thesis-ch1.txt L177-179.
    """
    rg = check_real("goal_radius", goal_radius, positive=True)
    r0 = check_real("start", start, positive=True)
    sel = diffusion.r >= rg
    rr = np.concatenate([[rg], diffusion.r[sel]])
    mu, _ = diffusion.coefficients(rr)
    v = float(np.min(-mu))
    if v <= 0:
        return math.inf
    return (r0 - rg) / v


@dataclass(frozen=True, eq=False)
class TimeGridRow:
    """One point of a :class:`TimeGrid`: simulated and diffusion-predicted convergence times.

    Attributes
    ----------
    goal_radius, start, bias : float
        The point (``bias`` is the magnitude along the first axis, 0 for none).
    diffusion : float
        The diffusion's expected passage time (NaN with a bias, or a start beyond ``outer``).
    drift_bound : float
        The expected-progress bound ``(start - goal_radius) / v`` (:func:`drift_bound`; inf where
        the drift is not inward throughout, NaN where the diffusion does not apply).
    simulated : SimulationResult
        The point's simulation.

    Examples
    --------
    >>> from jostle.mc.results import SimulationResult
    >>> res = SimulationResult(steps=[3, 5], success=[True, True], horizon=10, chunk_size=2,
    ...                        n_chunks=1, entropy=1, episode_steps=8)
    >>> row = TimeGridRow(goal_radius=1.0, start=4.0, bias=0.0, diffusion=3.5,
    ...                   drift_bound=6.0, simulated=res)
    >>> row.simulated.mean, row.to_dict()["simulated"]["n_censored"]
    (4.0, 0)
    """

    goal_radius: float
    start: float
    bias: float
    diffusion: float
    drift_bound: float
    simulated: SimulationResult = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary; ``simulated`` is the simulation's summary (no episode arrays)."""
        return {"goal_radius": self.goal_radius, "start": self.start, "bias": self.bias,
                "diffusion": self.diffusion, "drift_bound": self.drift_bound,
                "simulated": self.simulated.summary()}


@dataclass(frozen=True, eq=False)
class TimeGrid:
    """Convergence times over goal radii × starts × biases: simulation and diffusion.

    Attributes
    ----------
    rows : tuple of TimeGridRow
        One per point, ordered by bias, goal radius, start.
    results : tuple of SimulationResult
        The simulations, in row order (``rows[i].simulated is results[i]``).
    loop : FeedbackLoop
        The loop (its goal radius is replaced per row).
    outer : float
        Reflecting radius of the diffusion.
    n_computed, n_loaded : int
        Chunks simulated and chunks read from the store.
    backend : str
        The Monte-Carlo backend that ran the sweep.
    """

    rows: tuple[TimeGridRow, ...]
    results: tuple[SimulationResult, ...]
    loop: FeedbackLoop
    outer: float
    n_computed: int
    n_loaded: int
    backend: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"loop": self.loop.to_dict(), "outer": self.outer, "backend": self.backend,
                "n_computed": self.n_computed, "n_loaded": self.n_loaded,
                "rows": [r.to_dict() for r in self.rows]}


def time_grid(
    loop: FeedbackLoop,
    goal_radii: Sequence[float],
    starts: Sequence[float],
    *,
    biases: Sequence[float] = (0.0,),
    n_episodes: int = 2000,
    horizon: int = 200_000,
    rng: RNGLike = None,
    outer: float = DEFAULT_OUTER,
    start_law: str | None = None,
    chunk_size: int | None = None,
    backend: Any = "serial",
    scheduler: str | None = None,
    n_workers: int | None = None,
    store: Any = None,
    progress: bool | None = None,
) -> TimeGrid:
    """Simulated and diffusion-predicted convergence times over a grid (figures 5.8-5.10).

    Parameters
    ----------
    loop : FeedbackLoop
        The loop; its ``goal_radius`` and ``bias`` are replaced per point.
    goal_radii, starts : sequence of float
        The grid (points with ``start <= goal_radius`` are skipped).
    biases : sequence of float
        Sensor-bias magnitudes, applied along the first axis (our experiment, thesis-notes
        §5.4.3).
    n_episodes, horizon, rng, chunk_size, backend, scheduler, n_workers, store, progress
        As for :func:`jostle.mc.engine.sweep`; point ``p`` (row order) uses child ``p`` of ``rng``.
    outer : float
        Reflecting radius of the diffusion.
    start_law : {"axis", "sphere"}, optional
        Default ``"axis"`` without biases, ``"sphere"`` when any bias is non-zero.

    Returns
    -------
    TimeGrid

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.4.2-5.4.3.
    """
    from jostle.mc.engine import DEFAULT_CHUNK_SIZE, sweep

    gr = sorted({check_real("goal_radius", g, positive=True) for g in goal_radii})
    st = sorted({check_real("start", s, positive=True) for s in starts})
    bs = []
    for b in biases:
        try:
            bf = float(b)
        except (TypeError, ValueError):
            raise ParameterError(f"bias={b!r}: expected a real number") from None
        if not math.isfinite(bf) or bf < 0:
            raise ParameterError(f"bias={b!r}: expected a non-negative magnitude")
        bs.append(bf)
    bs = sorted(set(bs))
    if not gr or not st or not bs:
        raise ParameterError("goal_radii, starts and biases must each be non-empty")
    law = start_law or ("sphere" if any(b > 0 for b in bs) else "axis")
    points: list[PlaneEpisodes] = []
    keys: list[tuple[float, float, float]] = []
    for b in bs:
        for g in gr:
            for s in st:
                if s <= g:
                    continue
                bias = None if b == 0 else (b,) + (0.0,) * (loop.dim - 1)
                points.append(PlaneEpisodes(loop.replace(goal_radius=g, bias=bias), s, law))
                keys.append((g, s, b))
    if not points:
        raise ParameterError("every start lies inside its goal radius; nothing to simulate")
    sw = sweep(feedback_step, feedback_init, points, n_episodes=n_episodes, horizon=horizon,
               rng=rng, chunk_size=chunk_size or DEFAULT_CHUNK_SIZE, backend=backend,
               scheduler=scheduler, n_workers=n_workers, store=store, progress=progress,
               labels=keys)
    diff = None
    if any(b == 0 for b in bs):
        diff = loop_diffusion(loop.replace(bias=None, goal_radius=gr[0]), r_min=gr[0],
                              outer=outer)
    rows = []
    for (g, s, b), res in zip(keys, sw.results):
        if b == 0 and diff is not None and s <= outer:
            t_diff = passage_time(diff, g, s, outer=outer)
            bound = drift_bound(diff, g, s)
        else:
            t_diff, bound = math.nan, math.nan
        rows.append(TimeGridRow(goal_radius=g, start=s, bias=b, diffusion=t_diff,
                                drift_bound=bound, simulated=res))
    return TimeGrid(rows=tuple(rows), results=sw.results, loop=loop, outer=float(outer),
                    n_computed=sw.n_computed, n_loaded=sw.n_loaded, backend=sw.backend)
