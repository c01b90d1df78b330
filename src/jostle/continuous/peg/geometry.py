"""Geometry of the camera-guided peg-in-hole (thesis ch. 1.1, thesis-ch1.txt L583-840).

A rectangular peg rests on the plate around a rectangular hole.  Once it touches the plate it has
three degrees of freedom: the position ``(x, y)`` of its centre and its rotation ``theta`` about
the vertical (thesis-ch1.txt L625-640).  The hole is centred at the origin with its sides parallel
to the axes.  The peg drops in when its footprint fits inside the hole.

The hole is lit from below and seen by a camera at ``(cx, cy, h)`` looking straight down.  A point
``(X, Y, Z)`` images, in plate-equivalent coordinates (the image scaled so that the plate ``Z = 0``
maps to itself), to ``F + (X - F) * h / (h - Z)``, with ``F = (cx, cy)`` the camera's foot.  The
peg is a prism of height ``peg_height``; the dark region it casts on the lit hole, its *shadow* in
the image, is the central projection of the prism, i.e. ``conv(P ∪ ΛP)`` with ``P`` the footprint
and ``ΛP`` the top face scaled by ``Λ = h / (h - peg_height)`` about ``F`` (a central projection of
a convex body is convex).  On the sides of the peg facing the camera the shadow's edge is the peg's
bottom edge; on the far sides it is the projected top edge, displaced away from the camera (the
parallax that hides the far gap when the peg lies between the camera and the hole).  The visible
part of the hole is ``hole \\ shadow``.

Everything here is vectorised over a batch of poses in numpy: the shadow is an intersection of six
half-planes (four sides at ``max(e_i, Λ e_i)`` and the two tangent rays from ``F``), segments are
clipped against it by Cyrus-Beck.  :func:`visible_region_shapely` computes the same region with
Shapely (imported lazily) as the reference used by the tests and the scene plot.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, ch. 1.1 ("A
   Three-Degree-of-Freedom Strategy", "Errors in Sensing and Control").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._validate import check_real
from jostle.errors import ParameterError

__all__ = [
    "EdgeSet",
    "Rectangles",
    "extract_edges",
    "fits",
    "hole_sides",
    "peg_corners",
    "peg_sides",
    "quadrant_of",
    "rotation_tolerance",
    "shadow_corners",
    "shadow_halfplanes",
    "shadow_shapely",
    "visible_region_shapely",
]

#: Hole-side / peg-side order: +x, +y, -x, -y (outward normals at 0, 90, 180, 270 degrees).
SIDE_NAMES: tuple[str, ...] = ("+x", "+y", "-x", "-y")
_EPS = 1e-12


@dataclass(frozen=True)
class Rectangles:
    """A peg footprint and a hole, both rectangles (full widths in mm).

    Parameters
    ----------
    hole_w, hole_h : float
        Hole size along x and y (thesis: 31.75 x 19 mm, thesis-ch1.txt L732-733).
    peg_w, peg_h : float
        Peg footprint along its own x and y (thesis: 31 x 18 mm).

    Raises
    ------
    ParameterError
        If a size is not positive or the peg is not strictly smaller than the hole on both axes.
    """

    hole_w: float = 31.75
    hole_h: float = 19.0
    peg_w: float = 31.0
    peg_h: float = 18.0

    def __post_init__(self) -> None:
        for name in ("hole_w", "hole_h", "peg_w", "peg_h"):
            object.__setattr__(self, name, check_real(name, getattr(self, name), positive=True))
        if not (self.peg_w < self.hole_w and self.peg_h < self.hole_h):
            raise ParameterError(
                f"peg {self.peg_w} x {self.peg_h} mm in hole {self.hole_w} x {self.hole_h} mm: "
                "expected a peg strictly smaller than the hole along both axes (positive clearance)"
            )

    @property
    def clearance(self) -> tuple[float, float]:
        """Total clearance along x and y (0.75 and 1.0 mm for the thesis's parts)."""
        return (self.hole_w - self.peg_w, self.hole_h - self.peg_h)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"hole_w": self.hole_w, "hole_h": self.hole_h, "peg_w": self.peg_w,
                "peg_h": self.peg_h, "clearance": list(self.clearance)}


def _rot(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.cos(theta), np.sin(theta)


def peg_sides(theta: np.ndarray) -> np.ndarray:
    """Outward unit normals of the peg's sides +x, +y, -x, -y.

    Parameters
    ----------
    theta : ndarray, shape (n,)
        Peg rotations (rad).

    Returns
    -------
    ndarray, shape (n, 4, 2)
    """
    c, s = _rot(np.asarray(theta, dtype=np.float64))
    n0 = np.stack([c, s], axis=-1)
    n1 = np.stack([-s, c], axis=-1)
    return np.stack([n0, n1, -n0, -n1], axis=-2)


def peg_corners(rect: Rectangles, pose: np.ndarray) -> np.ndarray:
    """Footprint corners ``(+x,+y), (-x,+y), (-x,-y), (+x,-y)`` (CCW), shape ``(n, 4, 2)``.

    Parameters
    ----------
    rect : Rectangles
    pose : ndarray, shape (n, 3)
        Peg centre ``x, y`` (mm) and rotation ``theta`` (rad).
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    nrm = peg_sides(pose[:, 2])
    half = np.array([rect.peg_w, rect.peg_h, rect.peg_w, rect.peg_h]) / 2.0
    off = nrm * half[None, :, None]  # (n,4,2): centre -> side midpoint
    # corner j joins side j and side j+1
    return pose[:, None, :2] + off + np.roll(off, -1, axis=1)


def hole_sides(rect: Rectangles) -> np.ndarray:
    """The hole's four sides as segments: side, endpoint, xy (CCW, +x first).

    Parameters
    ----------
    rect : Rectangles

    Returns
    -------
    ndarray, shape (4, 2, 2)
    """
    hx, hy = rect.hole_w / 2.0, rect.hole_h / 2.0
    return np.array([
        [[hx, -hy], [hx, hy]],
        [[hx, hy], [-hx, hy]],
        [[-hx, hy], [-hx, -hy]],
        [[-hx, -hy], [hx, -hy]],
    ])


def fits(rect: Rectangles, pose: np.ndarray) -> np.ndarray:
    """True where the peg's footprint lies inside the hole (the peg drops in).

    A rectangle is inside a convex polygon iff its four corners are; a corner exactly on the
    boundary counts as inside.

    Parameters
    ----------
    rect : Rectangles
    pose : ndarray, shape (n, 3)

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    corners = peg_corners(rect, pose)
    hx, hy = rect.hole_w / 2.0, rect.hole_h / 2.0
    inside = (np.abs(corners[..., 0]) <= hx + _EPS) & (np.abs(corners[..., 1]) <= hy + _EPS)
    return np.asarray(inside.all(axis=1))


def rotation_tolerance(rect: Rectangles) -> float:
    """Largest ``|theta|`` (rad) at which the centred peg still fits in the hole.

    Parameters
    ----------
    rect : Rectangles

    Returns
    -------
    float

    Notes
    -----
    Solves ``(w/2) cos t + (h/2) sin t = W/2`` and ``(w/2) sin t + (h/2) cos t = H/2`` for the
    smallest positive root: with ``r = hypot(w, h)/2`` and ``a = atan2(h, w)``,
    ``t = min(a - acos(W/2r), asin(H/2r) - a)`` (0.0325 rad = 1.86 degrees for the thesis's parts,
    bound by the 1 mm clearance along y).
    """
    r = math.hypot(rect.peg_w, rect.peg_h) / 2.0
    alpha = math.atan2(rect.peg_h, rect.peg_w)
    # x extent: the (+x,-y) corner, at angle t - alpha: r cos(alpha - t) <= W/2.
    tx = alpha - math.acos(min(1.0, rect.hole_w / 2.0 / r))
    # y extent: the (+x,+y) corner at angle alpha: r sin(t + alpha) <= H/2.
    ty = math.asin(min(1.0, rect.hole_h / 2.0 / r)) - alpha
    return max(0.0, min(tx, ty, math.pi / 2))


def quadrant_of(xy: np.ndarray) -> np.ndarray:
    """Quadrant 1-4 (counter-clockwise from +x,+y) of points about the hole's centre.

    Points on an axis go to the quadrant counter-clockwise of it (``x >= 0, y >= 0`` is Q1).

    Parameters
    ----------
    xy : ndarray, shape (n, 2)

    Returns
    -------
    ndarray of int, shape (n,)
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    east = xy[:, 0] >= 0.0
    north = xy[:, 1] >= 0.0
    return np.where(north, np.where(east, 1, 2), np.where(east, 4, 3)).astype(np.int64)


def shadow_corners(rect: Rectangles, pose: np.ndarray, camera: np.ndarray,
                   peg_height: float) -> tuple[np.ndarray, np.ndarray]:
    """Footprint corners and projected top-face corners in plate-equivalent image coordinates.

    Parameters
    ----------
    rect : Rectangles
    pose : ndarray, shape (n, 3)
    camera : array_like, shape (3,)
    peg_height : float

    Returns
    -------
    (bottom, top) : tuple of ndarray, each (n, 4, 2)
        ``top = F + Λ (bottom - F)``, ``Λ = h / (h - peg_height)``.
    """
    cam = np.asarray(camera, dtype=np.float64)
    lam = cam[2] / (cam[2] - peg_height)
    bottom = peg_corners(rect, pose)
    top = cam[:2] + lam * (bottom - cam[:2])
    return bottom, top


def shadow_halfplanes(rect: Rectangles, pose: np.ndarray, camera: np.ndarray,
                      peg_height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shadow as an intersection of six half-planes ``n . q <= b``.

    Parameters
    ----------
    rect : Rectangles
    pose : ndarray, shape (n, 3)
    camera : array_like, shape (3,)
    peg_height : float

    Returns
    -------
    normals : ndarray, shape (n, 6, 2)
        Rows 0-3: the peg's side normals; rows 4-5: the normals of the two tangent rays from the
        camera's foot (zero rows, with ``b = 1``, when the foot lies over the footprint).
    offsets : ndarray, shape (n, 6)
    far : ndarray of bool, shape (n, 4)
        True where the shadow's side ``i`` is the projected top edge (a side facing away from the
        camera), False where it is the footprint's own edge (a side facing the camera).
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    cam = np.asarray(camera, dtype=np.float64)
    foot = cam[:2]
    lam = cam[2] / (cam[2] - peg_height)
    nrm = peg_sides(pose[:, 2])
    half = np.array([rect.peg_w, rect.peg_h, rect.peg_w, rect.peg_h]) / 2.0
    e = np.einsum("nij,nj->ni", nrm, pose[:, :2] - foot) + half  # support offsets relative to F
    far = e > 0.0
    off_side = np.einsum("nij,j->ni", nrm, foot) + np.maximum(e, lam * e)
    # tangent rays from F through the extreme corners (angles measured from F -> centre)
    corners = peg_corners(rect, pose)
    d = pose[:, :2] - foot
    rel = corners - foot
    cross = d[:, None, 0] * rel[..., 1] - d[:, None, 1] * rel[..., 0]
    dot = d[:, None, 0] * rel[..., 0] + d[:, None, 1] * rel[..., 1]
    ang = np.arctan2(cross, dot)
    rows = np.arange(pose.shape[0])
    a = rel[rows, np.argmax(ang, axis=1)]  # ccw-most tangent direction
    b = rel[rows, np.argmin(ang, axis=1)]  # cw-most
    # q in the wedge: cross(a, q-F) <= 0 and cross(b, q-F) >= 0
    na = np.stack([-a[:, 1], a[:, 0]], axis=-1)
    nb = np.stack([b[:, 1], -b[:, 0]], axis=-1)
    outside = (e < 0.0).any(axis=1)  # the foot is outside the footprint
    scale_a = np.where(outside, 1.0 / np.maximum(np.hypot(na[:, 0], na[:, 1]), _EPS), 0.0)
    scale_b = np.where(outside, 1.0 / np.maximum(np.hypot(nb[:, 0], nb[:, 1]), _EPS), 0.0)
    na = na * scale_a[:, None]
    nb = nb * scale_b[:, None]
    off_a = np.where(outside, na @ foot, 1.0)
    off_b = np.where(outside, nb @ foot, 1.0)
    normals = np.concatenate([nrm, na[:, None, :], nb[:, None, :]], axis=1)
    offsets = np.concatenate([off_side, off_a[:, None], off_b[:, None]], axis=1)
    return normals, offsets, far


def _clip(p0: np.ndarray, p1: np.ndarray, normals: np.ndarray,
          offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval ``[lo, hi]`` of segments ``p0 -> p1`` inside ``n . q <= b`` (Cyrus-Beck).

    ``p0, p1``: ``(n, m, 2)``; ``normals``: ``(n, k, 2)``; ``offsets``: ``(n, k)``.  Returns
    ``lo, hi`` of shape ``(n, m)``, clamped to ``[0, 1]``; empty where ``lo >= hi``.
    """
    den = np.einsum("nkj,nmj->nmk", normals, p1 - p0)
    num = offsets[:, None, :] - np.einsum("nkj,nmj->nmk", normals, p0)
    par = np.abs(den) <= _EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / np.where(par, 1.0, den)
    lo = np.max(np.where(den < -_EPS, t, 0.0), axis=-1, initial=0.0)
    hi = np.min(np.where(den > _EPS, t, 1.0), axis=-1, initial=1.0)
    blocked = (par & (num < 0.0)).any(axis=-1)
    lo = np.clip(lo, 0.0, 1.0)
    hi = np.where(blocked, lo, np.clip(hi, 0.0, 1.0))
    return lo, np.maximum(hi, lo)


@dataclass(frozen=True, eq=False)
class EdgeSet:
    """The straight edges bounding the visible (lit) part of the hole, for a batch of poses.

    Ten edges per pose: rows 0-3 the hole's sides (+x, +y, -x, -y), rows 4-7 the shadow's sides
    (the peg's bottom edge on sides facing the camera, the projected top edge on the far sides),
    rows 8-9 the shadow's two silhouette edges along rays from the camera's foot.  For a hole side
    the visible piece kept is the longer of the (at most two) pieces left uncovered by the shadow.

    Attributes
    ----------
    p0, p1 : ndarray, shape (n, 10, 2)
        Endpoints of each edge's visible piece (equal where nothing is visible).
    length : ndarray, shape (n, 10)
        Visible length (mm).
    normal : ndarray, shape (n, 10, 2)
        Unit normal pointing away from the lit region (outward of the hole for rows 0-3, outward
        of the shadow for rows 4-9).
    far : ndarray of bool, shape (n, 4)
        Which shadow sides are projected top edges.
    """

    p0: np.ndarray
    p1: np.ndarray
    length: np.ndarray
    normal: np.ndarray
    far: np.ndarray

    @property
    def midpoint(self) -> np.ndarray:
        """Midpoints of the visible pieces, ``(n, 10, 2)``."""
        return 0.5 * (self.p0 + self.p1)


def extract_edges(rect: Rectangles, pose: np.ndarray, camera: np.ndarray,
                  peg_height: float) -> EdgeSet:
    """The noise-free edges of the visible hole region, vectorised over poses ``(n, 3)``.

    Parameters
    ----------
    rect : Rectangles
    pose : ndarray, shape (n, 3)
    camera : array_like, shape (3,)
        Camera centre ``(cx, cy, h)`` in mm, ``h > peg_height``.
    peg_height : float
        Height of the occluding prism above the plate (mm).

    Returns
    -------
    EdgeSet
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    n = pose.shape[0]
    normals, offsets, far = shadow_halfplanes(rect, pose, camera, peg_height)
    # --- hole sides minus the shadow (keep the longer remaining piece) ---
    hs = hole_sides(rect)
    a = np.broadcast_to(hs[None, :, 0, :], (n, 4, 2))
    b = np.broadcast_to(hs[None, :, 1, :], (n, 4, 2))
    lo, hi = _clip(a, b, normals, offsets)
    covered = hi > lo
    first = np.where(covered, lo, 1.0)  # piece [0, lo]
    second = np.where(covered, 1.0 - hi, 0.0)  # piece [hi, 1]
    use_first = first >= second
    t0 = np.where(use_first, 0.0, hi)
    t1 = np.where(use_first, first, 1.0)
    h_p0 = a + t0[..., None] * (b - a)
    h_p1 = a + t1[..., None] * (b - a)
    h_len = np.hypot(*(h_p1 - h_p0).transpose(2, 0, 1))
    h_nrm = np.broadcast_to(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
                            (n, 4, 2))
    # --- shadow edges clipped to the hole ---
    bottom, top = shadow_corners(rect, pose, camera, peg_height)
    # side i runs from corner i-1 to corner i (CCW); bottom corners on near sides, top on far
    src = np.where(far[..., None], top, bottom)  # (n,4,2) side-i's polygon (per side)
    start_b = np.roll(bottom, 1, axis=1)
    start_t = np.roll(top, 1, axis=1)
    s_p0 = np.where(far[..., None], start_t, start_b)
    s_p1 = src
    # silhouette rays: the tangent corners, bottom -> top
    cam = np.asarray(camera, dtype=np.float64)
    foot = cam[:2]
    d = pose[:, :2] - foot
    rel = bottom - foot
    cross = d[:, None, 0] * rel[..., 1] - d[:, None, 1] * rel[..., 0]
    dot = d[:, None, 0] * rel[..., 0] + d[:, None, 1] * rel[..., 1]
    ang = np.arctan2(cross, dot)
    rows = np.arange(n)
    ja, jb = np.argmax(ang, axis=1), np.argmin(ang, axis=1)
    r_p0 = np.stack([bottom[rows, ja], bottom[rows, jb]], axis=1)
    r_p1 = np.stack([top[rows, ja], top[rows, jb]], axis=1)
    outside = np.abs(normals[:, 4:, :]).sum(axis=(1, 2)) > 0.0
    r_p1 = np.where(outside[:, None, None], r_p1, r_p0)  # no silhouette edges: zero length
    e_p0 = np.concatenate([s_p0, r_p0], axis=1)
    e_p1 = np.concatenate([s_p1, r_p1], axis=1)
    hx, hy = rect.hole_w / 2.0, rect.hole_h / 2.0
    hole_n = np.broadcast_to(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]),
                             (n, 4, 2))
    hole_b = np.broadcast_to(np.array([hx, hy, hx, hy]), (n, 4))
    lo2, hi2 = _clip(e_p0, e_p1, hole_n, hole_b)
    c_p0 = e_p0 + lo2[..., None] * (e_p1 - e_p0)
    c_p1 = e_p0 + hi2[..., None] * (e_p1 - e_p0)
    c_len = np.hypot(*(c_p1 - c_p0).transpose(2, 0, 1))
    # outward normals of the shadow's edges: sides use the peg normals; rays use the wedge normals
    s_nrm = np.concatenate([normals[:, :4, :], normals[:, 4:, :]], axis=1)
    return EdgeSet(
        p0=np.concatenate([h_p0, c_p0], axis=1),
        p1=np.concatenate([h_p1, c_p1], axis=1),
        length=np.concatenate([h_len, c_len], axis=1),
        normal=np.concatenate([h_nrm, s_nrm], axis=1),
        far=far,
    )


def shadow_shapely(rect: Rectangles, pose: np.ndarray, camera: np.ndarray,
                   peg_height: float) -> Any:
    """Reference: the peg's image (shadow on the lit hole) for one pose, as a Shapely polygon.

    Parameters
    ----------
    rect : Rectangles
    pose : array_like, shape (3,)
    camera : array_like, shape (3,)
    peg_height : float

    Returns
    -------
    shapely.Polygon
    """
    from jostle._optional import require

    geometry = require("shapely.geometry")
    bottom, top = shadow_corners(rect, np.atleast_2d(pose), camera, peg_height)
    return geometry.MultiPoint(np.concatenate([bottom[0], top[0]]).tolist()).convex_hull


def visible_region_shapely(rect: Rectangles, pose: np.ndarray, camera: np.ndarray,
                           peg_height: float) -> Any:
    """Reference: the visible part of the hole for one pose, as a Shapely geometry.

    ``hole.difference(convex_hull(bottom ∪ projected top))``, computed with Shapely (optional
    extra ``geometry``, imported here).

    Parameters
    ----------
    rect : Rectangles
    pose : array_like, shape (3,)
    camera : array_like, shape (3,)
    peg_height : float

    Returns
    -------
    shapely geometry
        A Polygon, MultiPolygon or empty geometry.
    """
    from jostle._optional import require

    geometry = require("shapely.geometry")
    shadow = shadow_shapely(rect, pose, camera, peg_height)
    hole = geometry.box(-rect.hole_w / 2.0, -rect.hole_h / 2.0, rect.hole_w / 2.0,
                        rect.hole_h / 2.0)
    return hole.difference(shadow)
