"""Loops around probabilistic actions (thesis §1.2): a jammed drawer, a wedged part, a needle, a key.

Each model is a frozen, validated value whose per-attempt success probability follows from its
mechanics (:mod:`jostle.continuous.loops.jamming` for the contact states); the probability is
computed here by quadrature over the attempt's random perturbation, independently of the Monte-Carlo
step functions in :mod:`jostle.continuous.loops.sim`, which sample the mechanics themselves.

Which parts are ours: the thesis gives these examples in prose only (thesis-ch1.txt L942-970).  The
jamming diagram and the wedging condition follow Whitney (1982); the jiggle, tap, needle and key
perturbation laws (uniform jiggles, uniform-magnitude taps of uniform direction, Gaussian sensing and
proportional velocity errors as in the planar loop, a uniform lateral sweep for the key) are ours,
stated in each class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import special

from jostle._validate import check_real
from jostle.continuous.loops.jamming import Slot
from jostle.errors import ParameterError

__all__ = ["Drawer", "Key", "Needle", "Tap", "gauss_legendre_pieces"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def gauss_legendre_pieces(f: Any, breaks: np.ndarray) -> float:
    """∫ f over [breaks[0], breaks[-1]] by 24-point Gauss-Legendre on each piece (f vectorised).

    Exact to rounding for piecewise polynomials of degree < 48 with the breakpoints given; the
    integrands here are smooth on each piece, so the error is far below the Monte-Carlo noise.
    """
    b = np.unique(np.asarray(breaks, dtype=np.float64))
    if b.size < 2:
        return 0.0
    lo, hi = b[:-1], b[1:]
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    x = mid[:, None] + half[:, None] * _GL_X[None, :]
    return float(np.sum(half[:, None] * _GL_W[None, :] * f(x)))


def _amp(name: str, value: Any, hi: float | None = None) -> float:
    x = check_real(name, value, nonneg=True)
    if hi is not None and x > hi:
        raise ParameterError(f"{name}={value!r}: expected a value <= {hi}")
    return x


# --------------------------------------------------------------------------------------------
# The jammed drawer, jiggled while pushed


@dataclass(frozen=True)
class Drawer:
    """A jammed drawer pushed with a randomly jiggled force direction and moment (thesis §1.2.2).

    Each attempt pushes with force direction ``φ = push_angle + angle_amp·ξ`` from the insertion
    axis (``u = tan φ``) and normalised moment ``v = push_moment + moment_amp·η``, with ξ, η
    independent and uniform on [-1, 1] (ours).  The attempt succeeds when the load lies in the
    sliding band of the slot's jamming diagram; a load in the mirrored jamming region turns the
    drawer to the opposite two-point contact, where it jams again (ours), so too large a jiggle
    stops helping.

    Examples
    --------
    >>> d = Drawer(angle_amp=10.0, moment_amp=1.0)
    >>> 0.0 < d.p_attempt() < 1.0
    True
    """

    slot: Slot = field(default_factory=lambda: Slot(width=1.0, clearance=0.01, mu=0.3, depth=0.6))
    push_angle: float = 20.0      # degrees from the insertion axis: a push off to one side
    push_moment: float = -2.5     # normalised moment M / (r F_z): jammed at the nominal push
    angle_amp: float = 10.0       # degrees
    moment_amp: float = 1.5

    def __post_init__(self) -> None:
        if not isinstance(self.slot, Slot):
            raise ParameterError(f"slot={self.slot!r}: expected a Slot")
        check_real("push_angle", self.push_angle)
        check_real("push_moment", self.push_moment)
        if abs(self.push_moment) > 1e6:
            raise ParameterError(f"push_moment={self.push_moment!r}: expected |value| <= 1e6")
        _amp("angle_amp", self.angle_amp)
        _amp("moment_amp", self.moment_amp, 1e6)
        if abs(self.push_angle) + self.angle_amp >= 89.0:
            raise ParameterError(
                f"push_angle={self.push_angle!r} with angle_amp={self.angle_amp!r}: the force must "
                "stay within 89 degrees of the insertion axis (|push_angle| + angle_amp < 89)")

    def scaled(self, s: float) -> Drawer:
        """The same drawer with both jiggle amplitudes multiplied by ``s``."""
        return Drawer(slot=self.slot, push_angle=self.push_angle, push_moment=self.push_moment,
                      angle_amp=self.angle_amp * s, moment_amp=self.moment_amp * s)

    def slides_at(self, phi_deg: Any, v: Any) -> np.ndarray:
        """True where a push at direction ``phi_deg`` (degrees) and moment ``v`` slides."""
        u = np.tan(np.radians(np.asarray(phi_deg, dtype=np.float64)))
        return self.slot.slides(u, v)

    def _interval_len(self, phi: np.ndarray) -> np.ndarray:
        """Measure of the moment jiggle's interval inside the sliding band, at directions ``phi``."""
        u = np.tan(np.radians(phi))
        lo = self.slot.boundary(u)
        hi = -self.slot.boundary(-u)
        a = self.push_moment - self.moment_amp
        b = self.push_moment + self.moment_amp
        return np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0.0, None)

    def p_attempt(self) -> float:
        """Probability that one jiggled push slides, by piecewise Gauss-Legendre quadrature.

        Notes
        -----
        ``p = (1 / 2A_φ) ∫ |[v0 - A_v, v0 + A_v] ∩ (g(u), -g(-u))| / (2A_v) dφ`` with ``u = tan φ``
        and ``g`` the jamming boundary; the breakpoints are the directions where a boundary line
        crosses the interval's ends or changes piece, so the integrand is smooth on each piece.
        """
        slot = self.slot
        if slot.wedged:
            return 0.0
        v0, av = self.push_moment, self.moment_amp
        f0, af = self.push_angle, self.angle_amp
        if af == 0.0 and av == 0.0:
            return float(bool(self.slides_at(f0, v0)))
        lam, mu = slot.lam, slot.mu
        lines = [(0.0, 1.0), ((1 + lam) * mu, -lam), (2 * lam * mu, -1.0),
                 (0.0, -1.0), ((1 + lam) * mu, lam), (2 * lam * mu, 1.0)]
        us = [1.0 / mu, -1.0 / mu]
        for slope, icpt in lines:
            if slope > 0:
                us += [(v0 - av - icpt) / slope, (v0 + av - icpt) / slope]
        if af == 0.0:  # only the moment jiggles: the interval at the one direction
            return float(self._interval_len(np.array([f0]))[0]) / (2 * av)
        cuts = np.degrees(np.arctan(np.asarray(us)))
        breaks = np.concatenate([[f0 - af, f0 + af], cuts[(cuts > f0 - af) & (cuts < f0 + af)]])
        if av == 0.0:
            inside = lambda phi: self.slides_at(phi, v0).astype(np.float64)  # noqa: E731
            return min(1.0, gauss_legendre_pieces(inside, breaks) / (2 * af))
        return min(1.0, gauss_legendre_pieces(self._interval_len, breaks) / (4 * af * av))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return {"slot": self.slot.to_dict(), "push_angle_deg": self.push_angle,
                "push_moment": self.push_moment, "angle_amp_deg": self.angle_amp,
                "moment_amp": self.moment_amp}


# --------------------------------------------------------------------------------------------
# Tapping a wedged part


@dataclass(frozen=True)
class Tap:
    """A part wedged in two-point contact, released by taps of random direction and size (ours).

    A tap is an impulse of magnitude ``J ~ U[0, j_max]`` in direction ``ψ ~ U[-π, π)`` (ψ = 0 along
    the insertion axis).  Its axial part drives the part deeper by ``gain·J cos ψ``; the part is
    released when that carries the contact depth past the wedging depth ``mu·width`` (Whitney's
    condition), or when the lateral part ``J |sin ψ|`` exceeds ``hold``, the lateral impulse the
    wedge's friction can absorb (ours).  Pushing harder never releases a wedged part: the
    deterministic action has probability 0.

    Examples
    --------
    >>> t = Tap(j_max=2.0)
    >>> 0.0 < t.p_attempt() < 1.0
    True
    """

    slot: Slot = field(default_factory=lambda: Slot(width=1.0, clearance=0.01, mu=0.3, depth=0.2))
    gain: float = 0.1
    hold: float = 1.5
    j_max: float = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.slot, Slot):
            raise ParameterError(f"slot={self.slot!r}: expected a Slot")
        check_real("gain", self.gain, positive=True)
        check_real("hold", self.hold, positive=True)
        check_real("j_max", self.j_max, nonneg=True)

    @property
    def gap(self) -> float:
        """Depth still to go to leave the wedging cone (0 when the part is not wedged)."""
        return max(0.0, self.slot.wedging_depth - self.slot.depth)

    def released(self, psi: Any, j: Any) -> np.ndarray:
        """True where a tap of direction ``psi`` (radians) and size ``j`` releases the part."""
        p = np.asarray(psi, dtype=np.float64)
        jj = np.asarray(j, dtype=np.float64)
        if not self.slot.wedged:
            return np.ones(np.broadcast(p, jj).shape, dtype=bool)
        axial = self.slot.depth + self.gain * jj * np.cos(p) >= self.slot.wedging_depth
        return axial | (jj * np.abs(np.sin(p)) >= self.hold)

    def _p_given_psi(self, psi: np.ndarray) -> np.ndarray:
        c, s = np.cos(psi), np.abs(np.sin(psi))
        with np.errstate(divide="ignore"):
            j_ax = np.where(c > 0, self.gap / (self.gain * np.where(c > 0, c, 1.0)), np.inf)
            j_lat = np.where(s > 0, self.hold / np.where(s > 0, s, 1.0), np.inf)
        jstar = np.minimum(j_ax, j_lat)
        if self.j_max == 0.0:
            return (jstar <= 0.0).astype(np.float64)
        return np.clip(1.0 - jstar / self.j_max, 0.0, 1.0)

    def p_attempt(self) -> float:
        """Probability that one tap releases the part, by quadrature over the tap direction."""
        if not self.slot.wedged:
            return 1.0
        if self.j_max == 0.0:
            return 0.0
        # breakpoints: where either threshold reaches j_max, and where the two thresholds cross
        cands = [0.0, math.pi / 2, -math.pi / 2]
        r = self.gap / (self.gain * self.j_max)
        if r <= 1.0:
            cands += [math.acos(r), -math.acos(r)]
        q = self.hold / self.j_max
        if q <= 1.0:
            a = math.asin(q)
            cands += [a, math.pi - a, -a, -(math.pi - a)]
        # gap / (gain cos ψ) = hold / sin ψ  <=>  tan ψ = hold·gain / gap
        t = math.atan2(self.hold * self.gain, self.gap)
        cands += [t, -t]
        breaks = np.concatenate([[-math.pi, math.pi], [x for x in cands if -math.pi < x < math.pi]])
        return min(1.0, gauss_legendre_pieces(self._p_given_psi, breaks) / (2 * math.pi))

    def scaled(self, j_max: float) -> Tap:
        """The same wedge tapped with another largest impulse."""
        return Tap(slot=self.slot, gain=self.gain, hold=self.hold, j_max=j_max)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return {"slot": self.slot.to_dict(), "gain": self.gain, "hold": self.hold,
                "j_max": self.j_max}


# --------------------------------------------------------------------------------------------
# Threading a needle

_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(160)
_GH_W = _GH_W / math.sqrt(2 * math.pi)


@dataclass(frozen=True)
class Needle:
    """Threading a needle: sense the lateral offset, correct it, push through the eye (thesis §1.2.1).

    The thread tip is a lateral offset ``x`` from the eye's centre.  An attempt senses
    ``x* = x + e`` with ``e ~ N(0, sigma_sense²)``, commands the correction ``c = -x*`` and executes
    ``c (1 + sigma_vel ζ)``, ζ ~ N(0, 1) (the planar loop's Gaussian sensing and proportional
    velocity errors, one-dimensional), ending at ``x' = -e + |x*| sigma_vel ζ'``; it threads the eye
    when ``|x'| <= (eye - thread) / 2``.  A miss leaves the tip at ``x'``, where the next attempt
    starts.  With errors bounded at ``k_sigma`` standard deviations a guaranteed strategy exists
    only when the worst final offset fits the eye.

    Examples
    --------
    >>> n = Needle()
    >>> 0.0 < float(n.p_attempt(0.0)) < 1.0
    True
    """

    eye: float = 0.8
    thread: float = 0.3
    sigma_sense: float = 0.25
    sigma_vel: float = 0.1
    start: float = 2.0
    k_sigma: float = 3.0

    def __post_init__(self) -> None:
        check_real("eye", self.eye, positive=True)
        check_real("thread", self.thread, positive=True)
        if self.thread >= self.eye:
            raise ParameterError(f"thread={self.thread!r}: expected a thread thinner than eye={self.eye!r}")
        check_real("sigma_sense", self.sigma_sense, nonneg=True)
        check_real("sigma_vel", self.sigma_vel, nonneg=True)
        check_real("start", self.start)
        if abs(self.start) > 1e6:
            raise ParameterError(f"start={self.start!r}: expected |start| <= 1e6")
        check_real("k_sigma", self.k_sigma, positive=True)

    @property
    def half(self) -> float:
        """Half the clearance: the largest final offset that threads the eye."""
        return 0.5 * (self.eye - self.thread)

    def _p_given_e(self, x: np.ndarray, e: np.ndarray) -> np.ndarray:
        h = self.half
        scale = np.abs(x + e) * self.sigma_vel
        with np.errstate(divide="ignore", invalid="ignore"):
            hit = special.ndtr((h + e) / scale) - special.ndtr((-h + e) / scale)
        return np.where(scale > 0, hit, (np.abs(e) <= h).astype(np.float64))

    def p_attempt(self, x: Any) -> Any:
        """Probability that an attempt from offset ``x`` threads the eye (Gauss-Hermite, 160 nodes)."""
        xx = np.asarray(x, dtype=np.float64)
        if self.sigma_vel == 0.0 and self.sigma_sense > 0.0:
            # x' = -e exactly: the attempt threads iff |e| <= half, whatever x is
            return np.full(xx.shape, math.erf(self.half / (self.sigma_sense * math.sqrt(2.0))))
        if self.sigma_sense == 0.0:
            return self._p_given_e(xx, np.zeros_like(xx))
        e = self.sigma_sense * _GH_X
        vals = self._p_given_e(xx[..., None], e)
        return np.sum(vals * _GH_W, axis=-1)

    def worst_offset(self, x: float) -> float:
        """Largest final offset from ``x`` with errors bounded at ``k_sigma`` deviations."""
        es = self.k_sigma * self.sigma_sense
        return es + (abs(x) + es) * self.k_sigma * self.sigma_vel

    def guaranteed(self) -> bool:
        """True when, with errors bounded at ``k_sigma``, one attempt from ``start`` always threads."""
        return self.worst_offset(self.start) <= self.half

    def kernel(self, centers: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Transition probabilities between offset cells and into the eye, from each cell centre.

        Returns ``(K, p)``: ``K[i, j]`` the probability that a missed attempt from ``centers[i]``
        ends in cell ``j`` (``edges`` has one more entry than ``centers``; the outer cells extend
        to ±inf) and ``p[i]`` the probability of threading.  A miss lands outside the eye, so
        ``K[i].sum() + p[i] = 1`` up to quadrature error, which is renormalised.
        """
        x = np.asarray(centers, dtype=np.float64)[:, None, None]
        e = (self.sigma_sense * _GH_X)[None, :, None]
        h = self.half
        ed = np.asarray(edges, dtype=np.float64)
        # refine the cell edges by the eye's ends, so every refined interval is inside or outside it
        inner = np.unique(np.concatenate([ed[1:-1], [-h, h]]))
        cuts = np.concatenate([[-np.inf], inner, [np.inf]])
        # x' ~ N(-e, (|x + e| sigma_vel)^2): its CDF at every refined edge, once
        scale = np.abs(x + e) * self.sigma_vel
        with np.errstate(divide="ignore", invalid="ignore"):
            z = (cuts[None, None, :] + e) / scale
            cdf = np.where(scale > 0, special.ndtr(z), (cuts[None, None, :] >= -e).astype(np.float64))
        mass = np.einsum("ijk,j->ik", np.diff(cdf, axis=2), _GH_W)
        if self.sigma_vel == 0.0 and self.sigma_sense > 0.0:  # x' = -e ~ N(0, sigma_sense^2)
            mass = np.broadcast_to(np.diff(special.ndtr(cuts / self.sigma_sense)), mass.shape)
        mid = 0.5 * (np.maximum(cuts[:-1], -1e300) + np.minimum(cuts[1:], 1e300))
        outside = (mid < -h) | (mid > h)
        cell = np.clip(np.searchsorted(ed, mid, side="right") - 1, 0, ed.size - 2)
        k = np.zeros((x.shape[0], ed.size - 1))
        np.add.at(k.T, cell[outside], np.clip(mass[:, outside], 0.0, None).T)
        p = np.asarray(self.p_attempt(np.asarray(centers, dtype=np.float64)), dtype=np.float64)
        tot = k.sum(axis=1) + p
        return k / tot[:, None], p / tot

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return {"eye": self.eye, "thread": self.thread, "sigma_sense": self.sigma_sense,
                "sigma_vel": self.sigma_vel, "start": self.start, "k_sigma": self.k_sigma}


# --------------------------------------------------------------------------------------------
# Inserting a key


@dataclass(frozen=True)
class Key:
    """Inserting a key: approach with lateral oscillation, then jiggle while pushing (thesis §1.2.2).

    After the approach the key tip's lateral offset from the keyhole is ``x0 ~ N(0, sigma²)``
    (ours).  A straight approach enters only when ``|x0| <= hole / 2``; an approach that
    oscillates sideways with amplitude ``a`` while closing the distance sweeps ``[x0 - a, x0 + a]``
    and drops into the hole when it passes over it, ``|x0| <= a + hole / 2``, at the price of a
    longer attempt, ``time = t_approach + t_per_amp·a`` (ours).  Once in, the key is pushed home
    by the jiggle loop of :class:`Drawer` on the key's own slot.

    Examples
    --------
    >>> k = Key()
    >>> k.p_attempt(0.0) < k.p_attempt(1.0)
    True
    """

    hole: float = 0.5
    sigma: float = 1.0
    t_approach: float = 1.0
    t_per_amp: float = 1.0
    jiggle: Drawer = field(default_factory=lambda: Drawer(
        slot=Slot(width=1.0, clearance=0.02, mu=0.25, depth=0.8), push_angle=15.0,
        push_moment=-2.5, angle_amp=8.0, moment_amp=1.5))
    t_jiggle: float = 0.5

    def __post_init__(self) -> None:
        check_real("hole", self.hole, positive=True)
        check_real("sigma", self.sigma, positive=True)
        check_real("t_approach", self.t_approach, positive=True)
        check_real("t_per_amp", self.t_per_amp, nonneg=True)
        check_real("t_jiggle", self.t_jiggle, nonneg=True)
        if not isinstance(self.jiggle, Drawer):
            raise ParameterError(f"jiggle={self.jiggle!r}: expected a Drawer")

    def p_attempt(self, amplitude: Any) -> Any:
        """Probability that an approach with oscillation ``amplitude`` enters the keyhole."""
        a = np.asarray(amplitude, dtype=np.float64)
        if np.any(~np.isfinite(a)) or np.any(a < 0):
            raise ParameterError(f"amplitude={amplitude!r}: expected finite values >= 0")
        out = special.erf((a + 0.5 * self.hole) / (self.sigma * math.sqrt(2.0)))
        return float(out) if out.ndim == 0 else out

    def attempt_time(self, amplitude: Any) -> Any:
        """Duration of one approach with oscillation ``amplitude``."""
        return self.t_approach + self.t_per_amp * np.asarray(amplitude, dtype=np.float64)

    def expected_time(self, amplitude: Any) -> Any:
        """Expected total time: approaches until entry, then the jiggle loop to push home."""
        pj = self.jiggle.p_attempt()
        tail = math.inf if pj == 0.0 else self.t_jiggle / pj
        return self.attempt_time(amplitude) / self.p_attempt(amplitude) + tail

    def best_amplitude(self, *, a_max: float | None = None) -> tuple[float, float]:
        """The oscillation amplitude minimising the expected approach time, and that time."""
        hi = 6.0 * self.sigma if a_max is None else check_real("a_max", a_max, positive=True)
        grid = np.linspace(0.0, hi, 601)
        vals = np.asarray(self.attempt_time(grid)) / np.asarray(self.p_attempt(grid))
        i = int(np.argmin(vals))
        lo_, hi_ = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        if hi_ <= lo_:
            return float(grid[i]), float(vals[i])

        def obj(a: float) -> float:
            return float(self.attempt_time(a) / self.p_attempt(a))

        res = _bounded_min(obj, float(lo_), float(hi_))
        return (res, obj(res)) if obj(res) <= vals[i] else (float(grid[i]), float(vals[i]))

    def helps_range(self, *, a_max: float | None = None) -> tuple[float, float] | None:
        """Amplitudes ``(0, a_hi)`` at which oscillating beats the straight approach's expected time.

        ``a_hi`` is where the expected approach time climbs back to the straight approach's (found
        by bisection on a grid bracket); beyond it oscillating stops helping.  ``None`` when no
        amplitude helps.
        """
        hi = 6.0 * self.sigma if a_max is None else check_real("a_max", a_max, positive=True)
        grid = np.linspace(0.0, hi, 1201)
        t = np.asarray(self.attempt_time(grid)) / np.asarray(self.p_attempt(grid))
        worse = np.nonzero((grid > 0) & (t >= t[0]))[0]
        if t[1] >= t[0]:
            return None
        if worse.size == 0:
            return (0.0, float(hi))
        lo_a, hi_a = float(grid[worse[0] - 1]), float(grid[worse[0]])
        for _ in range(60):
            mid = 0.5 * (lo_a + hi_a)
            if float(self.attempt_time(mid) / self.p_attempt(mid)) < t[0]:
                lo_a = mid
            else:
                hi_a = mid
        return (0.0, 0.5 * (lo_a + hi_a))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return {"hole": self.hole, "sigma": self.sigma, "t_approach": self.t_approach,
                "t_per_amp": self.t_per_amp, "t_jiggle": self.t_jiggle,
                "jiggle": self.jiggle.to_dict()}


def _bounded_min(f: Any, lo: float, hi: float) -> float:
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    return float(res.x)

