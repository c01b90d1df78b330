"""Minkowski sums and C-obstacles of a translating polygonal part (thesis §4.1).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle.continuous.preimage._shapes import _as_polygon_array, _polygon, _shapely

__all__ = [
    "c_obstacles",
    "convex_parts",
    "minkowski_sum",
]

# ------------------------------------------------------------------------------------------------
# Minkowski sums and C-obstacles
# ------------------------------------------------------------------------------------------------


def convex_parts(polygon: ArrayLike) -> list[NDArray[np.float64]]:
    """Split a simple polygon into convex pieces (itself when convex, else triangles).

    Parameters
    ----------
    polygon : array_like, shape (k, 2)
        Vertices of a simple polygon.

    Returns
    -------
    list of ndarray
        Convex polygons whose union is the input.
    """
    shp = _shapely()
    coords = _as_polygon_array(polygon, "polygon")
    poly = _polygon(coords, "polygon")
    if abs(poly.convex_hull.area - poly.area) <= 1e-12 * max(1.0, poly.area):
        return [coords]
    tris = shp.get_parts(shp.constrained_delaunay_triangles(poly))
    return [np.asarray(t.exterior.coords, dtype=np.float64)[:-1] for t in tris if t.area > 0]


def minkowski_sum(a: ArrayLike, b: ArrayLike) -> Any:
    """Minkowski sum ``A ⊕ B`` of two simple polygons, as a Shapely geometry.

    Non-convex inputs are split by :func:`convex_parts`; the sum of two convex pieces is the convex
    hull of their pairwise vertex sums, and the pieces' sums are united.
    """
    shp = _shapely()
    pieces = []
    for pa in convex_parts(a):
        for pb in convex_parts(b):
            pts = (pa[:, None, :] + pb[None, :, :]).reshape(-1, 2)
            pieces.append(shp.MultiPoint(pts).convex_hull)
    return shp.union_all(pieces)


def c_obstacles(part: ArrayLike, obstacles: Sequence[ArrayLike], *,
                reference: ArrayLike = (0.0, 0.0)) -> list[NDArray[np.float64]]:
    """Configuration-space obstacles of a translating part among polygonal obstacles.

    The C-obstacle of obstacle ``O`` for part ``A`` (vertices given relative to the world with the
    reference point at ``reference``) is ``O ⊕ (−(A − r))``: the reference positions at which the
    part overlaps ``O`` (thesis §1.2.3, figure 1.13; Lozano-Pérez 1981).

    Parameters
    ----------
    part : array_like, shape (k, 2)
        The part's vertices.
    obstacles : sequence of array_like
        Obstacle polygons.
    reference : array_like, shape (2,)
        The part's reference point.

    Returns
    -------
    list of ndarray
        One exterior ring (k_i, 2) per connected C-obstacle (overlapping ones are united).

    Examples
    --------
    >>> sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    >>> co = c_obstacles(sq, [[(2, 0), (3, 0), (3, 1), (2, 1)]])
    >>> sorted(map(tuple, co[0].round(6).tolist()))
    [(1.0, -1.0), (1.0, 1.0), (3.0, -1.0), (3.0, 1.0)]
    """
    shp = _shapely()
    ref = np.asarray(reference, dtype=np.float64)
    neg = -(_as_polygon_array(part, "part") - ref)
    geoms = [minkowski_sum(_as_polygon_array(o, f"obstacles[{i}]"), neg)
             for i, o in enumerate(obstacles)]
    if not geoms:
        return []
    merged = shp.union_all(geoms)
    out = []
    for g in shp.get_parts(merged):
        g = shp.simplify(g, 0.0)
        out.append(np.asarray(g.exterior.coords, dtype=np.float64)[:-1])
    return out


