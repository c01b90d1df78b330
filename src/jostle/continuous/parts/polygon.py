"""Planar parts: validated polygons with a centre of mass, their convex hull, and the built-ins.

A :class:`Part` is a simple polygon (convex or not) given by its vertices in the part's own frame,
with a centre of mass (default: the area centroid).  Resting and squeezing depend only on the convex
hull and the centre of mass, which the part computes once (design §2.1).

Built-in parts (:func:`builtin_part`): ``rectangle-AxB``, ``triangle-A-B-C`` (side lengths),
``ngon-N`` (regular, unit circumradius), ``L-shape``, ``trapezoid`` and ``thesis-peg``.  All shapes
are ours except ``thesis-peg``, the 31 x 18 mm peg of the thesis's peg-in-hole (ch. 1.1); no part
of the orienting literature was reconstructed (the papers' figures give no coordinates).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from jostle.errors import ModelValidationError

__all__ = ["BUILTIN_PARTS", "Part", "builtin_part", "convex_hull", "polygon_centroid"]

#: Built-in part names and patterns (A, B, C positive numbers, N an integer >= 3).
BUILTIN_PARTS = ("rectangle-AxB", "triangle-A-B-C", "ngon-N", "L-shape", "trapezoid", "thesis-peg")


def _ro(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def polygon_centroid(vertices: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed area and area centroid of a simple polygon (shoelace formula).

    Parameters
    ----------
    vertices : ndarray, shape (n, 2)

    Returns
    -------
    (area, centroid)
        The signed area (positive for counter-clockwise order) and the centroid, shape (2,).

    Examples
    --------
    >>> a, c = polygon_centroid(np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float))
    >>> a, c.tolist()
    (2.0, [1.0, 0.5])
    """
    v = np.asarray(vertices, dtype=np.float64)
    ref = v[0]
    p = v - ref  # centred for accuracy
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * float(cross.sum())
    if area == 0.0:
        return 0.0, ref.copy()
    c = ((p + q) * cross[:, None]).sum(axis=0) / (6.0 * area)
    return area, c + ref


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Indices of the convex hull of ``points``, counter-clockwise, collinear points dropped.

    Qhull through :class:`scipy.spatial.ConvexHull` (which omits points on the hull's edges).

    Examples
    --------
    >>> convex_hull(np.array([[0, 0], [1, 0], [2, 0], [1, 1], [0.5, 0.2]])).tolist()
    [0, 2, 3]
    """
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=np.float64)
    idx = np.asarray(ConvexHull(pts).vertices, dtype=np.int64)
    k = int(np.argmin(idx))
    return np.roll(idx, -k)


def _segments_cross(v: np.ndarray) -> tuple[int, int] | None:
    """First pair of non-adjacent edges of the closed polygon ``v`` that touch or cross."""
    n = len(v)
    x0, y0 = v[:, 0], v[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    # a convex outline (all turns one way, total turning 2π) is simple: skip the O(n²) test
    ex, ey = x1 - x0, y1 - y0
    turn = ex * np.roll(ey, -1) - ey * np.roll(ex, -1)
    ang = np.arctan2(turn, ex * np.roll(ex, -1) + ey * np.roll(ey, -1))
    if ((turn > 0).all() or (turn < 0).all()) and abs(abs(ang.sum()) - 2 * np.pi) < 1e-9:
        return None
    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))  # the last edge is adjacent to the first
    i, j = i[keep], j[keep]
    if len(i) == 0:
        return None
    px, py, rx, ry = x0[i], y0[i], ex[i], ey[i]
    qx, qy, sx, sy = x0[j], y0[j], ex[j], ey[j]
    o1 = rx * (qy - py) - ry * (qx - px)
    o2 = rx * (qy + sy - py) - ry * (qx + sx - px)
    o3 = sx * (py - qy) - sy * (px - qx)
    o4 = sx * (py + ry - qy) - sy * (px + rx - qx)
    scale = float(np.ptp(v, axis=0).max()) ** 2
    eps = 1e-12 * scale
    proper = (o1 * o2 < -eps * eps) & (o3 * o4 < -eps * eps)
    near = (np.abs(o1) <= eps) | (np.abs(o2) <= eps) | (np.abs(o3) <= eps) | (np.abs(o4) <= eps)
    bad = proper.copy()
    if near.any():  # collinear contacts: check the touching point lies on the other segment
        k = np.flatnonzero(near)
        rr = rx[k] ** 2 + ry[k] ** 2
        ss = sx[k] ** 2 + sy[k] ** 2

        def on(t: np.ndarray, length2: np.ndarray, o: np.ndarray) -> np.ndarray:
            return (np.abs(o) <= eps) & (t >= -eps) & (t <= length2 + eps)

        t1 = (qx[k] - px[k]) * rx[k] + (qy[k] - py[k]) * ry[k]
        t2 = (qx[k] + sx[k] - px[k]) * rx[k] + (qy[k] + sy[k] - py[k]) * ry[k]
        t3 = (px[k] - qx[k]) * sx[k] + (py[k] - qy[k]) * sy[k]
        t4 = (px[k] + rx[k] - qx[k]) * sx[k] + (py[k] + ry[k] - qy[k]) * sy[k]
        bad[k] |= (on(t1, rr, o1[k]) | on(t2, rr, o2[k]) | on(t3, ss, o3[k])
                   | on(t4, ss, o4[k]))
    if bad.any():
        m = int(np.flatnonzero(bad)[0])
        return int(i[m]), int(j[m])
    return None


@dataclass(frozen=True, eq=False)
class Part:
    """A planar part: a simple polygon and its centre of mass, validated once.

    Parameters
    ----------
    name : str
    vertices : array_like, shape (n, 2)
        The outline in the part's own frame, either winding (stored counter-clockwise).
    com : array_like, shape (2,), optional
        Centre of mass; default the area centroid.  It must lie strictly inside the convex hull.

    Raises
    ------
    ModelValidationError
        With one line: fewer than three vertices, a NaN or infinite coordinate, repeated
        consecutive vertices, zero area, a self-intersection (naming the two edges), or a centre of
        mass outside (or on) the convex hull.

    Examples
    --------
    >>> p = Part("box", [[0, 0], [2, 0], [2, 1], [0, 1]])
    >>> p.com.tolist(), p.area, len(p.hull)
    ([1.0, 0.5], 2.0, 4)
    """

    name: str
    vertices: np.ndarray
    com: np.ndarray | None = None
    com_given: bool = field(init=False, default=False)
    area: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        try:
            v = np.array(self.vertices, dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelValidationError(
                f"part {self.name!r}: vertices must be [[x, y], ...] numbers") from None
        if v.ndim != 2 or v.shape[1] != 2:
            raise ModelValidationError(
                f"part {self.name!r}: vertices have shape {v.shape}; expected (n, 2)")
        if len(v) < 3:
            raise ModelValidationError(
                f"part {self.name!r}: {len(v)} vertices; expected at least 3")
        if not np.isfinite(v).all():
            k = int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])
            raise ModelValidationError(
                f"part {self.name!r}: vertex {k} is {v[k].tolist()}; expected finite numbers")
        step = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        if (step == 0).any():
            k = int(np.flatnonzero(step == 0)[0])
            raise ModelValidationError(
                f"part {self.name!r}: vertices {k} and {(k + 1) % len(v)} coincide; expected "
                "distinct consecutive vertices")
        cross = _segments_cross(v)
        if cross is not None:
            raise ModelValidationError(
                f"part {self.name!r}: edges {cross[0]} and {cross[1]} intersect; expected a "
                "simple polygon")
        area, centroid = polygon_centroid(v)
        if abs(area) <= 1e-14 * float(np.ptp(v, axis=0).max()) ** 2:
            raise ModelValidationError(f"part {self.name!r}: zero area; expected a polygon")
        if area < 0:
            v = v[::-1].copy()
            area = -area
        given = self.com is not None
        if given:
            c = np.array(self.com, dtype=np.float64).ravel()
            if c.shape != (2,) or not np.isfinite(c).all():
                raise ModelValidationError(
                    f"part {self.name!r}: com={np.asarray(self.com).tolist()}; expected two "
                    "finite numbers")
        else:
            c = centroid
        object.__setattr__(self, "vertices", _ro(v))
        object.__setattr__(self, "com", _ro(c))
        object.__setattr__(self, "com_given", given)
        object.__setattr__(self, "area", float(area))
        h = self.hull_vertices
        e = np.roll(h, -1, axis=0) - h
        side = e[:, 0] * (c[1] - h[:, 1]) - e[:, 1] * (c[0] - h[:, 0])
        scale = float(np.ptp(v, axis=0).max())
        if (side <= 1e-12 * scale * scale).any():
            raise ModelValidationError(
                f"part {self.name!r}: centre of mass {c.tolist()} is not strictly inside the "
                "convex hull; expected a point inside")

    @cached_property
    def hull(self) -> np.ndarray:
        """Indices of the convex hull's vertices (counter-clockwise, no collinear points)."""
        idx = convex_hull(self.vertices)
        idx.setflags(write=False)
        return idx

    @cached_property
    def hull_vertices(self) -> np.ndarray:
        """The convex hull's vertices, shape (m, 2), counter-clockwise."""
        return _ro(self.vertices[self.hull])

    @property
    def n_vertices(self) -> int:
        """Number of outline vertices."""
        return len(self.vertices)

    @property
    def convex(self) -> bool:
        """True when every outline vertex is a hull vertex."""
        return len(self.hull) == len(self.vertices)

    @cached_property
    def size(self) -> float:
        """The hull's diameter (largest vertex distance), the part's length scale."""
        h = self.hull_vertices
        d = h[:, None, :] - h[None, :, :]
        return float(np.sqrt((d * d).sum(axis=2)).max())

    def rotated(self, psi: float) -> np.ndarray:
        """Outline vertices rotated counter-clockwise by ``psi`` (radians) about the centre of mass."""
        c, s = math.cos(psi), math.sin(psi)
        rel = self.vertices - self.com
        return np.column_stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]])

    @cached_property
    def symmetry(self) -> int:
        """Order of the outline's rotational symmetry about the centre of mass (1: none)."""
        n = len(self.vertices)
        rel = self.vertices - self.com
        tol = 1e-9 * self.size
        for k in range(n, 1, -1):
            if n % k:
                continue
            t = 2 * math.pi / k
            c, s = math.cos(t), math.sin(t)
            rot = np.column_stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]])
            d = np.sqrt(((rot[:, None, :] - rel[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
            if (d < tol).all():
                return k
        return 1

    def to_dict(self) -> dict[str, Any]:
        """The part file's contents (``format = "jostle-part/1"``)."""
        out: dict[str, Any] = {"format": "jostle-part/1", "name": self.name,
                               "vertices": self.vertices.tolist()}
        if self.com_given:
            assert self.com is not None
            out["com"] = self.com.tolist()
        return out

    def __repr__(self) -> str:
        try:
            return (f"Part({self.name!r}, n_vertices={len(self.vertices)}, "
                    f"area={self.area:.6g}, convex={self.convex})")
        except Exception:
            return "Part(<invalid>)"


_NUM = r"((?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)"  # one group, the exponent inside it
_MAX_SIZE = 1e9  # as jostle.io.parts.MAX_COORDINATE


def _num(text: str, name: str) -> float:
    x = float(text)
    if not (math.isfinite(x) and 0 < x <= _MAX_SIZE):
        raise ModelValidationError(f"built-in part {name[:60]!r}: {text[:60]!r} must be a "
                                   f"positive number at most {_MAX_SIZE:g}")
    return x


def _triangle(a: float, b: float, c: float, name: str) -> np.ndarray:
    s = sorted((a, b, c))
    if s[0] + s[1] <= s[2] * (1 + 1e-12):
        raise ModelValidationError(
            f"built-in part {name!r}: sides {a:g}, {b:g}, {c:g} violate the triangle inequality; "
            "expected each side shorter than the other two together")
    # side a from (0,0) to (a,0); b from (a,0) to the apex; c back to the origin
    x = (a * a + c * c - b * b) / (2 * a)
    y = math.sqrt(max(c * c - x * x, 0.0))
    return np.array([[0.0, 0.0], [a, 0.0], [x, y]])


def builtin_part(name: str) -> Part:
    """A built-in part by name (see :data:`BUILTIN_PARTS`).

    ``rectangle-AxB`` is A wide (along x) and B tall; ``triangle-A-B-C`` has sides A (along x from
    the origin), B and C counter-clockwise; ``ngon-N`` is regular with unit circumradius;
    ``L-shape`` is a 3 x 2 L with arms of width 1; ``trapezoid`` has bases 4 and 2 and height 1.5,
    its top base shifted left by 0.5 (so it has no mirror symmetry); ``thesis-peg`` is the 31 x
    18 mm peg of thesis ch. 1.1.

    Raises
    ------
    ModelValidationError
        An unknown name (listing the built-ins) or bad dimensions.

    Examples
    --------
    >>> builtin_part("rectangle-2x1").hull_vertices.tolist()
    [[-1.0, -0.5], [1.0, -0.5], [1.0, 0.5], [-1.0, 0.5]]
    """
    m = re.fullmatch(rf"rectangle-{_NUM}x{_NUM}", name)
    if m:
        a, b = _num(m.group(1), name), _num(m.group(2), name)
        return Part(name, np.array([[-a / 2, -b / 2], [a / 2, -b / 2], [a / 2, b / 2], [-a / 2, b / 2]]))
    m = re.fullmatch(rf"triangle-{_NUM}-{_NUM}-{_NUM}", name)
    if m:
        a, b, c = (_num(m.group(k), name) for k in (1, 2, 3))
        return Part(name, _triangle(a, b, c, name))
    m = re.fullmatch(r"ngon-(\d+)", name)
    if m:
        n = int(m.group(1))
        if n < 3 or n > 100_000:
            raise ModelValidationError(f"built-in part {name!r}: N={n}; expected 3 <= N <= 100000")
        t = 2 * np.pi * np.arange(n) / n
        return Part(name, np.column_stack([np.cos(t), np.sin(t)]))
    if name == "L-shape":
        return Part(name, np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]], float))
    if name == "trapezoid":
        return Part(name, np.array([[0, 0], [4, 0], [2.5, 1.5], [0.5, 1.5]]))
    if name == "thesis-peg":
        return Part(name, np.array([[-15.5, -9], [15.5, -9], [15.5, 9], [-15.5, 9]], float))
    raise ModelValidationError(
        f"unknown part {name!r}; expected a part file or one of {', '.join(BUILTIN_PARTS)}")
