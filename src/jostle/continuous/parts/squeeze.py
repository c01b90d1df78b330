"""Sensorless orienting by squeezing (Goldberg, Algorithmica 1993).

Frictionless parallel jaws close along a world direction ``α``.  A part rotated counter-clockwise
by ``ψ`` (about its centre of mass) presents the part-frame direction ``θ = α - ψ`` to the jaws;
it turns quasi-statically downhill on its width function ``d(θ)`` to a local minimum (an edge
flush with a jaw), so the squeeze function ``s`` maps ``θ`` to that minimum and the part ends at
``ψ' = α - s(α - ψ)``.  ``s`` is a monotone step function with ``s(θ + T) = s(θ) + T`` for its
period ``T`` (π, or π/k for symmetric parts).  Goldberg's algorithm finds the shortest sequence of
squeezes after which every initial orientation ends in one orientation (mod ``T``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._validate import shorten
from jostle.continuous.parts.polygon import Part
from jostle.continuous.parts.support import TWO_PI, critical_points, width_pieces
from jostle.errors import InfeasibleError, ParameterError

__all__ = ["SqueezeFunction", "SqueezePlan", "apply_plan", "squeeze_function", "squeeze_plan"]

_ATOL = 1e-9  # radians: two critical angles closer than this are one (period detection)


@dataclass(frozen=True, eq=False)
class SqueezeFunction:
    """The squeeze function of a part over one period.

    Attributes
    ----------
    part : Part
    period : float
        ``T`` in radians (π divided by the part's symmetry order).
    steps_lo : ndarray, shape (k,)
        Left ends of the steps in [m0, m0 + T): local maxima of the width function, increasing.
    values : ndarray, shape (k,)
        The local minimum each step maps to, ``steps_lo[i] < values[i] < steps_lo[i+1]``.
    widths : ndarray, shape (k,)
        The width ``d`` at each local minimum.
    """

    part: Part
    period: float
    steps_lo: np.ndarray
    values: np.ndarray
    widths: np.ndarray

    @property
    def n_steps(self) -> int:
        """Steps per period."""
        return len(self.values)

    @property
    def steps_hi(self) -> np.ndarray:
        """Right ends of the steps."""
        return np.append(self.steps_lo[1:], self.steps_lo[0] + self.period)

    def lifted(self, n_periods: int) -> tuple[np.ndarray, np.ndarray]:
        """Step left ends and values over ``n_periods`` periods (``lo`` has one extra end)."""
        k = np.arange(n_periods)[:, None] * self.period
        lo = (self.steps_lo[None, :] + k).ravel()
        val = (self.values[None, :] + k).ravel()
        return np.append(lo, self.steps_lo[0] + n_periods * self.period), val

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        """``s(θ)`` on the real line (lifted: ``s(θ + T) = s(θ) + T``), vectorised."""
        t = np.asarray(theta, dtype=np.float64)
        m0 = self.steps_lo[0]
        k = np.floor((t - m0) / self.period)
        r = t - k * self.period
        i = np.clip(np.searchsorted(self.steps_lo, r, side="right") - 1, 0, self.n_steps - 1)
        return np.asarray(self.values[i] + k * self.period)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (degrees)."""
        return {"part": self.part.name, "period_deg": math.degrees(self.period),
                "steps_lo_deg": np.degrees(self.steps_lo).tolist(),
                "values_deg": np.degrees(self.values).tolist(), "widths": self.widths.tolist()}


def squeeze_function(part: Part) -> SqueezeFunction:
    """The squeeze function of a part, exactly from its width function.

    Examples
    --------
    >>> from jostle.continuous.parts import builtin_part
    >>> s = squeeze_function(builtin_part("rectangle-2x1"))
    >>> round(math.degrees(s.period)), np.round(np.degrees(s.values), 6).tolist()
    (180, [90.0, 180.0])
    """
    hull = part.hull_vertices
    br, q = width_pieces(hull)
    crit = critical_points(br, q, tol=1e-12 * part.size)
    mins = crit.min_angle
    maxs = np.mod(crit.max_angle_before, TWO_PI)
    n = len(mins)
    # the smallest period: T = 2π/p with the critical sets invariant under the shift
    period = math.pi
    for p in range(n, 1, -1):
        if n % p:
            continue
        t = TWO_PI / p
        if t > math.pi + 1e-12:
            continue

        def same(a: np.ndarray, t: float = t) -> bool:
            return bool((_circular_gap(np.mod(a + t, TWO_PI), a) < _ATOL).all())

        if same(mins) and same(maxs):
            period = t
            break
    lo = crit.max_angle_before
    order = np.argsort(np.mod(lo, TWO_PI))
    lo_s = np.mod(lo, TWO_PI)[order]
    val_s = (mins + (np.mod(lo, TWO_PI) - lo))[order]  # lifted with its basin start
    k = round(TWO_PI / period)
    per = n // k
    # width at a minimum (a breakpoint): q of the interval it starts, evaluated at the angle
    wv = (q[crit.min_break, 0] * np.cos(mins) + q[crit.min_break, 1] * np.sin(mins))[order]
    return SqueezeFunction(part, period, _ro(lo_s[:per]), _ro(val_s[:per]), _ro(wv[:per]))


def _circular_gap(x: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Circular distance from each ``x`` to the nearest angle of ``ref`` (both in [0, 2π))."""
    r = np.sort(np.mod(ref, TWO_PI))
    ext = np.concatenate([r[-1:] - TWO_PI, r, r[:1] + TWO_PI])
    k = np.searchsorted(ext, x)
    return np.minimum(np.abs(x - ext[k - 1]), np.abs(ext[np.minimum(k, len(ext) - 1)] - x))


def _ro(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class SqueezePlan:
    """The shortest squeeze plan that orients a part without sensors.

    Attributes
    ----------
    squeeze : SqueezeFunction
    angles : tuple of float
        World angles ``α_i`` (radians, in [0, 2π)) of the closing direction, in order.
    final_orientation : float
        ``ψ``, the part's final counter-clockwise rotation about its centre of mass, mod ``T``.
    interval_lengths : tuple of float
        Goldberg's ``l_1 < l_2 < ... < l_k`` (the last ``>= T``).
    """

    squeeze: SqueezeFunction
    angles: tuple[float, ...]
    final_orientation: float
    interval_lengths: tuple[float, ...]

    @property
    def length(self) -> int:
        """Number of squeezes."""
        return len(self.angles)

    def to_dict(self) -> dict[str, Any]:
        """The fixed JSON shape of ``jostle parts orient --json``."""
        return {"part": self.squeeze.part.name,
                "plan_deg": [math.degrees(a) for a in self.angles], "length": self.length,
                "final_orientation_deg": math.degrees(self.final_orientation),
                "period_deg": math.degrees(self.squeeze.period)}


def squeeze_plan(part: Part | SqueezeFunction) -> SqueezePlan:
    """Goldberg's shortest sensorless squeeze plan.

    Parameters
    ----------
    part : Part or SqueezeFunction

    Returns
    -------
    SqueezePlan

    Raises
    ------
    InfeasibleError
        If no interval grows (cannot happen for a polygon; raised rather than looping).

    Notes
    -----
    ``l_1`` is the widest step of ``s``; ``l_{i+1}`` the widest interval whose image under ``s``
    spans less than ``l_i`` (so a rotation fits it strictly inside an interval of length
    ``l_i``).  The plan has ``k`` squeezes for the first ``l_k >= T``.  It is built backwards: the
    first squeeze (any angle; we take 0) leaves the relative orientations inside the image of
    interval ``k``; each later squeeze is rotated so that the previous image sits centred in the
    next interval, down to a single step.  O(n²) on the ``n`` steps per period.

    References
    ----------
    .. [1] K. Y. Goldberg, "Orienting polygonal parts without sensors", Algorithmica 10 (1993)
       201-225.

    Examples
    --------
    >>> from jostle.continuous.parts import builtin_part
    >>> squeeze_plan(builtin_part("rectangle-2x1")).length
    2
    >>> squeeze_plan(builtin_part("rectangle-1x1")).length
    1
    """
    s = part if isinstance(part, SqueezeFunction) else squeeze_function(part)
    T, n = s.period, s.n_steps
    lo, val = s.lifted(2)
    j = np.arange(n)[:, None]
    kk = j + np.arange(n)[None, :]          # intervals of steps j..kk (at most one period)
    length = lo[kk + 1] - lo[j]
    spread = val[kk] - val[j]
    full = (kk - j) == n - 1
    w1 = np.diff(lo[: n + 1])
    b = int(np.argmax(w1))
    chosen: list[tuple[int, int]] = [(b, b)]
    lens = [float(w1[b])]
    spreads = [0.0]
    while not (chosen[-1][1] - chosen[-1][0] == n - 1 or lens[-1] >= T - _ATOL):
        ok = spread < lens[-1] - _ATOL
        cand = np.where(ok, length, -np.inf)
        flat = int(np.argmax(cand))
        jj, cc = divmod(flat, n)
        new = float(cand[jj, cc])
        if not new > lens[-1] + _ATOL:
            raise InfeasibleError(
                f"part {s.part.name!r}: squeeze intervals stop growing at {math.degrees(new):.6g} "
                f"deg < period {math.degrees(T):.6g} deg; no sensorless squeeze plan found")
        chosen.append((jj, int(kk[jj, cc])))
        lens.append(new)
        spreads.append(float(spread[jj, cc]))
        if full[jj, cc]:
            break
    k = len(chosen)
    # forward construction: squeeze 1 uses interval k (the whole circle), ... squeeze k uses 1
    alphas = [0.0]
    a_prev = 0.0
    jk = chosen[-1][0]
    img_lo = float(val[jk])            # relative orientation set after squeeze 1: [img_lo, +σ_k]
    sig = spreads[-1]
    for i in range(k - 2, -1, -1):
        ja, _jb = chosen[i]
        a_lo = float(lo[ja])
        delta = a_lo + 0.5 * (lens[i] - sig) - img_lo
        a_prev = a_prev + delta
        alphas.append(a_prev)
        img_lo = float(val[ja])
        sig = spreads[i]
    final = math.fmod(alphas[-1] - img_lo, T)
    final = final + T if final < 0 else final
    if final >= T - 1e-12 or final < 1e-12:
        final = 0.0
    return SqueezePlan(s, tuple(float(np.mod(a, TWO_PI)) for a in alphas), final, tuple(lens))


def apply_plan(squeeze: SqueezeFunction, angles: tuple[float, ...] | np.ndarray,
               psi: np.ndarray) -> np.ndarray:
    """Final orientations (radians, mod ``T``) of parts starting at ``psi`` after the squeezes.

    Each squeeze at ``α`` maps ``ψ`` to ``α - s(α - ψ)``.
    """
    if not np.isfinite(np.asarray(angles, dtype=np.float64)).all():
        raise ParameterError(f"angles={shorten(angles, 80)}: expected finite angles (radians)")
    p = np.asarray(psi, dtype=np.float64)
    for a in angles:
        p = a - squeeze(a - p)
    return np.mod(p, squeeze.period)
