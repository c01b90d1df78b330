"""Spur-gear tooth outlines and the collision test of a straight approach (thesis §1.2.3, fig. 1.11).

The gears are polygons, and meshing is decided by a collision test, not by a phase formula:

* **Profiles** (:class:`GearModel`): ``"involute"`` teeth (module ``m``, pressure angle ``φ``,
  addendum ``ha·m``, dedendum ``hf·m``; below the base circle the flank continues radially, no
  undercut is cut) or ``"trapezoid"`` teeth (straight flanks inclined by ``φ`` to the tooth's centre
  line, the wrapped shape of a rack tooth; ``φ = 0`` gives straight-sided teeth).  The backlash ``b``
  (a length) is a tangential tooth-thickness reduction: each gear's tooth is ``π m / 2 − b / 2``
  thick at its pitch circle, so the tooth space exceeds the mating tooth by ``b`` there.
* **Placement**: gear 1 (``n1`` teeth) turns about the origin, by ``α``, with a tooth centred on the
  ``+x`` axis at ``α = 0``; gear 2 (``n2`` teeth) turns about ``(x, 0)``, by ``β``, with a tooth
  centred on the ``−x`` direction at ``β = 0`` (so ``α = β = 0`` is tip on tip).
* **Approach**: gear 2 comes from far away along ``+x`` toward the working centre distance
  ``a = m (n1 + n2) / 2`` by pure translation (neither gear turns).  The attempt succeeds when it
  reaches ``a`` without the outlines' interiors overlapping at any point of the approach.

The sweep is tested exactly along the approach and discretised across it: the region gear 2 sweeps
from ``x = +∞`` to ``a`` is, on each horizontal line ``y``, the ray ``[a + L2(y), ∞)`` with ``L2(y)``
the leftmost material of gear 2 at height ``y``; the approach collides iff some line has gear-1
material to the right of it, ``R1(y) > a + L2(y)``.  The clearance ``min_y (a + L2 − R1)`` is
evaluated on lines ``dy`` apart (default ``m / 400``): an overlap thinner than ``dy`` in ``y`` can be
missed, which near the pitch point widens each edge of the success band by at most ``dy`` of arc.
Only the meshing zone matters: lines with ``|y|`` beyond the intersection of the tip circles at
distance ``a`` cannot collide, and only teeth that reach those lines are kept.  The envelopes
``R1``, ``L2`` are computed for all orientations at once (one ragged gather over polygon edges),
and the clearance is an outer minimum over ``(α, β, y)`` in memory-bounded chunks.  Shapely
outlines (:meth:`GearModel.outline`) serve plotting and the independent step-by-step test in the
test suite.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.2.3, figure 1.11
   (thesis-ch1.txt L971-1038).
.. [2] Involute geometry: the tooth half-angle at radius ``ρ`` is
   ``ψ(ρ) = s / (2 r) + inv φ − inv φ_ρ`` with ``cos φ_ρ = r_b / ρ`` and ``inv x = tan x − x``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle._validate import check_choice, check_int, check_real
from jostle.errors import ParameterError, StateLimitError

__all__ = ["PROFILES", "GearModel", "clearance", "envelopes"]

#: Tooth profiles understood by :class:`GearModel`.
PROFILES: tuple[str, ...] = ("involute", "trapezoid")

_MAX_TEETH = 400
#: Default memory budget of :func:`clearance` (bytes of its largest temporary arrays).
DEFAULT_MAX_BYTES = 512 * 2**20


def _inv(x: NDArray[np.float64] | float) -> Any:
    return np.tan(x) - x


@dataclass(frozen=True)
class GearModel:
    """Two spur gears of one module, brought together along the line of centres.

    Parameters
    ----------
    teeth : (int, int)
        Tooth counts ``(n1, n2)``, each in ``[3, 400]``.
    module : float
        Module ``m`` (the unit of length; default 1).
    backlash : float
        Circular backlash ``b`` at the pitch circles (same unit as ``module``), in ``[0, π m)``;
        each tooth is thinned by ``b / 2`` (default ``0.5 m``, ours: a loose mesh).
    profile : {"involute", "trapezoid"}
        Tooth shape (default involute).
    pressure_angle_deg : float
        Pressure angle (involute) or flank inclination to the tooth centre line (trapezoid), in
        degrees; ``(0, 45)`` for involute, ``[0, 45)`` for trapezoid.  Default 20.
    addendum, dedendum : float
        Tooth height above and below the pitch circle, in modules (default 1 and 1.25; the
        dedendum must exceed the addendum, the difference is the tip clearance).
    flank_points : int
        Polygon vertices per flank and per tip land (default 40; the chord error of the involute
        flank is then below ``1e-4 m`` for the tooth counts tested).

    Raises
    ------
    ParameterError
        On any value out of range, and when the teeth are pointed below the tip circle or overlap
        at the root circle.

    Examples
    --------
    >>> g = GearModel((20, 30), backlash=0.2)
    >>> g.centre_distance, round(g.tip_radius(0), 3)
    (25.0, 11.0)
    """

    teeth: tuple[int, int]
    module: float = 1.0
    backlash: float = 0.5
    profile: str = "involute"
    pressure_angle_deg: float = 20.0
    addendum: float = 1.0
    dedendum: float = 1.25
    flank_points: int = 40

    def __post_init__(self) -> None:
        t = tuple(self.teeth) if isinstance(self.teeth, tuple | list) else ()
        if len(t) != 2 or not all(isinstance(k, int | np.integer) and not isinstance(k, bool)
                                  and 3 <= int(k) <= _MAX_TEETH for k in t):
            raise ParameterError(f"teeth={self.teeth!r}: expected two integers (n1, n2) in "
                                 f"[3, {_MAX_TEETH}]")
        object.__setattr__(self, "teeth", (int(t[0]), int(t[1])))
        m = check_real("module", self.module, positive=True)
        object.__setattr__(self, "module", m)
        check_choice("profile", self.profile, PROFILES)
        phi = check_real("pressure_angle_deg", self.pressure_angle_deg)
        lo_ok = phi > 0 if self.profile == "involute" else phi >= 0
        if not (lo_ok and phi < 45):
            rng_txt = "(0, 45)" if self.profile == "involute" else "[0, 45)"
            raise ParameterError(f"pressure_angle_deg={self.pressure_angle_deg!r}: expected "
                                 f"degrees in {rng_txt} for {self.profile} teeth")
        object.__setattr__(self, "pressure_angle_deg", phi)
        b = check_real("backlash", self.backlash, nonneg=True)
        if b >= math.pi * m:
            raise ParameterError(f"backlash={self.backlash!r}: expected a length in [0, π·module"
                                 f" = {math.pi * m:.6g})")
        object.__setattr__(self, "backlash", b)
        ha = check_real("addendum", self.addendum, positive=True)
        hf = check_real("dedendum", self.dedendum, positive=True)
        if hf <= ha:
            raise ParameterError(f"dedendum={self.dedendum!r}: expected more than the addendum "
                                 f"{ha!r} (a positive tip clearance)")
        object.__setattr__(self, "addendum", ha)
        object.__setattr__(self, "dedendum", hf)
        object.__setattr__(self, "flank_points",
                           check_int("flank_points", self.flank_points, minimum=2, maximum=2000))
        for g in (0, 1):
            n = self.teeth[g]
            if self.root_radius(g) <= 0:
                raise ParameterError(f"teeth={self.teeth!r}: gear {g + 1} with {n} teeth has no "
                                     f"root circle (dedendum {hf} modules >= pitch radius)")
            if self._half_angle(g, self.tip_radius(g)) <= 0:
                raise ParameterError(f"teeth={self.teeth!r}, backlash={b!r}: the teeth of gear "
                                     f"{g + 1} are pointed below the tip circle")

    # ----------------------------------------------------------------- radii and basic geometry
    @property
    def phi(self) -> float:
        """Pressure angle in radians."""
        return math.radians(self.pressure_angle_deg)

    @property
    def centre_distance(self) -> float:
        """Working centre distance ``a = m (n1 + n2) / 2``."""
        return self.module * (self.teeth[0] + self.teeth[1]) / 2

    @property
    def circular_pitch(self) -> float:
        """``π m``."""
        return math.pi * self.module

    def pitch_radius(self, gear: int) -> float:
        """``r = m n / 2`` of gear 0 or 1."""
        return self.module * self.teeth[gear] / 2

    def tip_radius(self, gear: int) -> float:
        """``r + ha m``."""
        return self.pitch_radius(gear) + self.addendum * self.module

    def root_radius(self, gear: int) -> float:
        """``r − hf m``."""
        return self.pitch_radius(gear) - self.dedendum * self.module

    def base_radius(self, gear: int) -> float:
        """``r cos φ`` (the involute's base circle)."""
        return self.pitch_radius(gear) * math.cos(self.phi)

    @property
    def thickness(self) -> float:
        """Tooth thickness at the pitch circle, ``π m / 2 − b / 2``."""
        return self.circular_pitch / 2 - self.backlash / 2

    def _half_angle(self, gear: int, rho: float) -> float:
        """Angular half-thickness of a tooth at radius ``rho`` (radians)."""
        r = self.pitch_radius(gear)
        s = self.thickness
        if self.profile == "involute":
            rb = self.base_radius(gear)
            inv_rho = float(_inv(math.acos(rb / rho))) if rho > rb else 0.0
            return s / (2 * r) + float(_inv(self.phi)) - inv_rho
        p = self._trapezoid_point(gear, rho)
        return math.atan2(p[1], p[0])

    def _trapezoid_point(self, gear: int, rho: float) -> tuple[float, float]:
        """Where the upper straight flank meets the circle of radius ``rho``."""
        r = self.pitch_radius(gear)
        p0 = np.array([r, self.thickness / 2])
        d = np.array([math.cos(self.phi), -math.sin(self.phi)])
        pd = float(p0 @ d)
        disc = pd * pd - float(p0 @ p0) + rho * rho
        t = -pd + math.sqrt(max(disc, 0.0))
        q = p0 + t * d
        return float(q[0]), float(q[1])

    def interference_free(self) -> bool:
        """True when neither tip circle passes the other gear's interference point.

        The involute contact then stays on involute flanks: each tip radius satisfies
        ``ra² <= rb² + (a sin φ)²`` (the distance from the centre to the tangency point of the line
        of action on the *other* base circle).  Meaningful for involute teeth.
        """
        a, phi = self.centre_distance, self.phi
        return all(self.tip_radius(g) ** 2 <= self.base_radius(g) ** 2 + (a * math.sin(phi)) ** 2
                   for g in (0, 1))

    def contact_ratio(self) -> float:
        """Involute contact ratio ``(√(ra1² − rb1²) + √(ra2² − rb2²) − a sin φ) / (π m cos φ)``."""
        a, phi = self.centre_distance, self.phi
        s = sum(math.sqrt(self.tip_radius(g) ** 2 - self.base_radius(g) ** 2) for g in (0, 1))
        return (s - a * math.sin(phi)) / (self.circular_pitch * math.cos(phi))

    def zone_half_height(self) -> float:
        """Half-height ``Y`` of the lens where the tip circles overlap at the working distance."""
        a, r1, r2 = self.centre_distance, self.tip_radius(0), self.tip_radius(1)
        x = (a * a + r1 * r1 - r2 * r2) / (2 * a)
        return math.sqrt(max(r1 * r1 - x * x, 0.0))

    # ----------------------------------------------------------------------------- outlines
    def tooth(self, gear: int) -> NDArray[np.float64]:
        """One tooth of gear 0 or 1 as a polyline centred on angle 0, root to root, shape (K, 2).

        From the root circle up the lower flank (angle ``−ψ``), across the tip land, down the upper
        flank back to the root circle.  The tooth's body is the polygon closed by the root arc.
        """
        k = self.flank_points
        rf, ra = self.root_radius(gear), self.tip_radius(gear)
        if self.profile == "involute":
            rb = self.base_radius(gear)
            r0 = max(rf, rb)
            # vertices uniform in the roll angle tan(φ_ρ): the involute's natural parameter
            t = np.linspace(math.sqrt(max(r0 * r0 / (rb * rb) - 1, 0.0)),
                            math.sqrt(ra * ra / (rb * rb) - 1), k)
            rho = rb * np.sqrt(1 + t * t)
            psi = np.array([self._half_angle(gear, float(x)) for x in rho])
            if rf < rb:  # radial flank below the base circle (no undercut)
                rho = np.concatenate([[rf], rho])
                psi = np.concatenate([[psi[0]], psi])
            up = np.stack([rho * np.cos(psi), rho * np.sin(psi)], axis=1)
        else:
            up = np.array([self._trapezoid_point(gear, rf), self._trapezoid_point(gear, ra)])
        psi_a = math.atan2(up[-1, 1], up[-1, 0])
        tip = np.linspace(-psi_a, psi_a, k)[1:-1]
        land = np.stack([ra * np.cos(tip), ra * np.sin(tip)], axis=1)
        low = up * np.array([1.0, -1.0])
        return np.concatenate([low, land, up[::-1]], axis=0)

    def outline(self, gear: int, angle: float = 0.0, *, centre: tuple[float, float] = (0.0, 0.0),
                teeth: ArrayLike | None = None, root_points: int = 16) -> Any:
        """The gear (or some of its teeth plus the root disk) as a shapely polygon.

        Parameters
        ----------
        gear : {0, 1}
            Which gear; gear 1 (index 1) has a tooth centred on the ``−x`` direction at angle 0.
        angle : float
            Rotation about its centre (radians, counter-clockwise).
        centre : (float, float)
            Where its centre is.
        teeth : array_like of int, optional
            Tooth indices to include (default all); the root disk is always included.
        root_points : int
            Vertices of each root arc.
        """
        from jostle._optional import require

        shapely = require("shapely")
        n = self.teeth[gear]
        base = math.pi if gear == 1 else 0.0
        idx = np.arange(n) if teeth is None else np.asarray(teeth, dtype=np.int64)
        tooth = self.tooth(gear)
        rf = self.root_radius(gear)
        pieces = []
        for k in idx:
            th = base + angle + 2 * math.pi * int(k) / n
            c, s = math.cos(th), math.sin(th)
            pts = tooth @ np.array([[c, s], [-s, c]])
            pieces.append(shapely.Polygon(pts))
        disk = shapely.Point(0.0, 0.0).buffer(rf, quad_segs=max(4, root_points * n // 4))
        poly = shapely.union_all([disk, *pieces])
        return shapely.affinity.translate(poly, centre[0], centre[1])

    def zone_teeth(self, gear: int) -> NDArray[np.int64]:
        """Indices of the teeth that can reach the meshing zone for any turn in one pitch.

        Tooth ``k`` sits at ``2πk/n`` (gear 1: ``π + 2πk/n``); lines ``|y| <= Y`` meet only material
        within ``asin(Y / rf)`` of the centre line, and a turn in ``[0, 2π/n)`` moves a tooth by
        less than one pitch.
        """
        n = self.teeth[gear]
        y = self.zone_half_height()
        rf = self.root_radius(gear)
        reach = math.asin(min(1.0, y / rf)) if y < rf else math.pi / 2
        psi = self._half_angle(gear, rf)
        pitch = 2 * math.pi / n
        lo, hi = -reach - psi - pitch, reach + psi
        if hi - lo >= 2 * math.pi - pitch:
            return np.arange(n, dtype=np.int64)
        k = np.arange(math.floor(lo / pitch), math.ceil(hi / pitch) + 1)
        # gear 2 turns by β about π: its centre-line side is the mirror image, same index range
        return np.unique(np.mod(k, n)).astype(np.int64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the parameters."""
        return {"teeth": list(self.teeth), "module": self.module, "backlash": self.backlash,
                "profile": self.profile, "pressure_angle_deg": self.pressure_angle_deg,
                "addendum": self.addendum, "dedendum": self.dedendum,
                "flank_points": self.flank_points}


# --------------------------------------------------------------------------- the sweep test
def _zone_edges(model: GearModel, gear: int) -> NDArray[np.float64]:
    """Edges ``(E, 2, 2)`` of the zone teeth at rotation 0, in the gear's own frame."""
    n = model.teeth[gear]
    base = math.pi if gear == 1 else 0.0
    tooth = model.tooth(gear)
    edges = []
    for k in model.zone_teeth(gear):
        th = base + 2 * math.pi * int(k) / n
        c, s = math.cos(th), math.sin(th)
        pts = tooth @ np.array([[c, s], [-s, c]])
        edges.append(np.stack([pts[:-1], pts[1:]], axis=1))
    return np.concatenate(edges, axis=0)


def _ys(model: GearModel, dy: float) -> NDArray[np.float64]:
    y = model.zone_half_height()
    k = max(1, math.ceil(y / dy))
    return np.arange(-k, k + 1, dtype=np.float64) * dy


def _envelope(model: GearModel, gear: int, angles: NDArray[np.float64],
              ys: NDArray[np.float64], *, max_bytes: int) -> NDArray[np.float64]:
    """Rightmost (gear 0) or leftmost (gear 1) material on each line, shape (len(angles), len(ys))."""
    edges = _zone_edges(model, gear)
    g, ny = angles.size, ys.size
    dy = float(ys[1] - ys[0])
    rf = model.root_radius(gear)
    disk = np.sqrt(np.clip(rf * rf - ys * ys, 0.0, None))
    inside = np.abs(ys) < rf
    sign = 1.0 if gear == 0 else -1.0
    # extremal material as sign * x: start from the root disk, then every edge crossing
    out = np.where(inside, disk, -np.inf)
    out = np.broadcast_to(out, (g, ny)).copy()
    if g * ny * 8 > max_bytes:
        raise StateLimitError(f"envelope of gear {gear + 1}: {g} orientations x {ny} lines need "
                              f"{g * ny * 8 / 2**20:.0f} MiB; expected at most "
                              f"{max_bytes / 2**20:.0f} MiB (lower the grid or coarsen dy)",
                              n_states=g * ny)
    ne = edges.shape[0]
    flat_out = out.reshape(-1)
    # orientations in chunks so that the ragged gather stays within about 32 MiB
    per = int(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1).sum() / dy) + 2 * ne  # bound
    chunk = max(1, (32 * 2**20) // (48 * per))
    for i0 in range(0, g, chunk):
        ang = angles[i0:i0 + chunk]
        c, s = np.cos(ang), np.sin(ang)
        x = edges[None, :, :, 0] * c[:, None, None] - edges[None, :, :, 1] * s[:, None, None]
        y = edges[None, :, :, 0] * s[:, None, None] + edges[None, :, :, 1] * c[:, None, None]
        x0, x1 = x[..., 0].ravel(), x[..., 1].ravel()
        y0, y1 = y[..., 0].ravel(), y[..., 1].ravel()
        lo = np.ceil((np.minimum(y0, y1) - ys[0]) / dy - 1e-12).astype(np.int64)
        hi = np.floor((np.maximum(y0, y1) - ys[0]) / dy + 1e-12).astype(np.int64)
        lo, hi = np.clip(lo, 0, ny), np.clip(hi, -1, ny - 1)
        cnt = np.maximum(hi - lo + 1, 0)
        total = int(cnt.sum())
        e = np.repeat(np.arange(cnt.size), cnt)
        k = lo[e] + (np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt))
        den = y1[e] - y0[e]
        flat = den == 0
        t = np.where(flat, 0.0, (ys[k] - y0[e]) / np.where(flat, 1.0, den))
        xx = np.where(flat, sign * np.maximum(sign * x0[e], sign * x1[e]),
                      x0[e] + t * (x1[e] - x0[e]))
        np.maximum.at(flat_out, (i0 + e // ne) * ny + k, sign * xx)
    return np.asarray(sign * out, dtype=np.float64)


def envelopes(model: GearModel, alpha: ArrayLike, beta: ArrayLike, *, dy: float | None = None,
              max_bytes: int = DEFAULT_MAX_BYTES
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The lines ``y`` and the envelopes ``R1(α, y)``, ``L2(β, y)`` of the meshing zone.

    Parameters
    ----------
    model : GearModel
    alpha, beta : array_like, shape (Ga,), (Gb,)
        Orientations of gear 1 and gear 2 (radians).
    dy : float, optional
        Line spacing (default ``module / 400``).
    max_bytes : int
        Memory budget; exceeding it raises :class:`StateLimitError`.

    Returns
    -------
    ys : ndarray, shape (Ny,)
    r1 : ndarray, shape (Ga, Ny)
        Rightmost material of gear 1 on each line (``−inf`` where none).
    l2 : ndarray, shape (Gb, Ny)
        Leftmost material of gear 2, centred at the origin (``+inf`` where none).
    """
    step = model.module / 400 if dy is None else check_real("dy", dy, positive=True)
    ys = _ys(model, step)
    a = np.asarray(alpha, dtype=np.float64).ravel()
    b = np.asarray(beta, dtype=np.float64).ravel()
    # one pitch is a symmetry of each gear: reduce, so that the zone teeth suffice
    a = np.mod(a, 2 * math.pi / model.teeth[0])
    b = np.mod(b, 2 * math.pi / model.teeth[1])
    return ys, _envelope(model, 0, a, ys, max_bytes=max_bytes), _envelope(
        model, 1, b, ys, max_bytes=max_bytes)


def clearance(model: GearModel, alpha: ArrayLike, beta: ArrayLike, *, dy: float | None = None,
              max_bytes: int = DEFAULT_MAX_BYTES) -> NDArray[np.float64]:
    """Least gap of the straight approach for every pair ``(α_i, β_j)``, shape (Ga, Gb).

    ``gap = min_y (a + L2(β, y) − R1(α, y))``: the approach from far away along ``+x`` to the
    working distance ``a`` collides iff ``gap < 0`` (to the line spacing ``dy``, see the module
    notes); ``gap >= 0`` is a successful mesh (touching allowed).

    Parameters
    ----------
    model : GearModel
    alpha, beta : array_like
        Orientations of gear 1 (``Ga`` values) and gear 2 (``Gb``), radians.
    dy : float, optional
        Line spacing across the approach (default ``module / 400``).
    max_bytes : int
        Memory budget for the temporaries (chunks of the outer minimum are sized to it).

    Returns
    -------
    ndarray, shape (Ga, Gb)

    Raises
    ------
    StateLimitError
        When the envelopes alone exceed ``max_bytes``.

    Examples
    --------
    >>> import math
    >>> g = GearModel((20, 30), backlash=0.5)
    >>> bool(clearance(g, [0.0], [0.0])[0, 0] < 0)          # tip on tip: blocked
    True
    >>> bool(clearance(g, [math.pi / 20], [0.0])[0, 0] >= 0)  # a tooth space faces the tooth
    True
    """
    ys, r1, l2 = envelopes(model, alpha, beta, dy=dy, max_bytes=max_bytes)
    ga, gb, ny = r1.shape[0], l2.shape[0], ys.size
    if 8 * (ga + gb) * ny > max_bytes:
        raise StateLimitError(f"clearance: envelopes of {ga}+{gb} orientations x {ny} lines need "
                              f"{8 * (ga + gb) * ny / 2**20:.0f} MiB; expected at most "
                              f"{max_bytes / 2**20:.0f} MiB", n_states=(ga + gb) * ny)
    a = model.centre_distance
    out = np.empty((ga, gb))
    # chunks of about 8 MiB stay in cache-friendly territory (measured: 4x faster than 256 MiB)
    chunk = max(1, min(int(max_bytes // (16 * gb * ny)), (8 * 2**20) // (8 * gb * ny)))
    l2a = a + l2
    blk = np.empty((chunk, gb, ny))
    for i in range(0, ga, chunk):
        j = min(chunk, ga - i)
        np.subtract(l2a[None, :, :], r1[i:i + j, None, :], out=blk[:j])
        blk[:j].min(axis=2, out=out[i:i + j])
    return out
