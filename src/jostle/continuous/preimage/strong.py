"""Edge classification and the strong preimage under a velocity cone (thesis §1.2.3, §4.2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle.continuous.preimage._shapes import _shapely
from jostle.continuous.preimage.cones import VelocityCone
from jostle.continuous.preimage.scene import Scene
from jostle.errors import ConvergenceError, ParameterError

__all__ = [
    "StrongPreimage",
    "scene_window",
    "strong_preimage",
]

# ------------------------------------------------------------------------------------------------
# Edge classification and the strong preimage
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _EdgeClass:
    sticky: NDArray[np.bool_]  # some velocity of the cone sticks on the edge
    contactable: NDArray[np.bool_]  # some velocity of the cone presses into the edge
    slide_sign: NDArray[np.int64]  # +1 slides toward q, -1 toward p, 0 inconsistent
    downhill: NDArray[np.bool_]  # the sliding direction makes progress along v*


def _classify(scene: Scene, cone: VelocityCone, n_dirs: int = 721) -> _EdgeClass:
    """Classify every edge against the whole cone (dense sampling of directions plus the edges)."""
    phi = math.atan(scene.friction)
    a = cone.direction + np.linspace(-cone.half_angle, cone.half_angle, n_dirs)
    v = np.stack([np.cos(a), np.sin(a)], axis=1)  # (D, 2)
    n = scene.normals  # (E, 2)
    t = np.stack([n[:, 1], -n[:, 0]], axis=1)  # direction p -> q
    vn = n @ v.T  # (E, D)
    vt = t @ v.T
    press = vn < -1e-12
    stick = press & (-vn >= math.cos(phi) - 1e-12)
    # the exact check for the direction -n itself (dense sampling could step over it)
    ang = np.arccos(np.clip(-(n @ cone.commanded), -1.0, 1.0))
    sticky = stick.any(axis=1) | (ang <= cone.half_angle + phi + 1e-12)
    contactable = press.any(axis=1)
    pos = (press & (vt > 0)).any(axis=1)
    neg = (press & (vt < 0)).any(axis=1)
    sign = np.where(pos & ~neg, 1, np.where(neg & ~pos, -1, 0)).astype(np.int64)
    downhill = (sign * (t @ cone.commanded)) > 1e-9
    return _EdgeClass(sticky, contactable, sign, downhill)


def _shadow_hulls(p: NDArray[np.float64], q: NDArray[np.float64], cone: VelocityCone,
                  length: float) -> Any:
    """Polygons ``seg ⊕ (−C_L)``: starts from which some cone path meets each segment."""
    shp = _shapely()
    back = -cone.edges * length  # (2, 2)
    pts = np.stack([p, q, p + back[0], p + back[1], q + back[0], q + back[1]], axis=1)  # (k, 6, 2)
    return shp.convex_hull(shp.multipoints(pts))


def _convex_pieces(geom: Any) -> list[NDArray[np.float64]]:
    """Segments and triangles whose union is ``geom`` (points are dropped: measure zero)."""
    shp = _shapely()
    out: list[NDArray[np.float64]] = []
    for part in shp.get_parts(geom):
        if part.is_empty:
            continue
        kind = part.geom_type
        if kind in ("MultiPolygon", "MultiLineString", "GeometryCollection"):
            out.extend(_convex_pieces(part))
        elif kind == "LineString" or kind == "LinearRing":
            c = np.asarray(part.coords, dtype=np.float64)
            out.extend(c[i:i + 2] for i in range(len(c) - 1))
        elif kind == "Polygon":
            if part.area <= 0:
                continue
            for tri in shp.get_parts(shp.constrained_delaunay_triangles(part)):
                if tri.area > 0:
                    out.append(np.asarray(tri.exterior.coords, dtype=np.float64)[:-1])
    return out


def _upstream(geom: Any, d: NDArray[np.float64], length: float, clip: Any) -> Any:
    """``(geom ⊕ [0, −L d]) ∩ clip``: the points whose ray along ``d`` meets ``geom``."""
    shp = _shapely()
    pieces = _convex_pieces(geom)
    if not pieces:
        return shp.Polygon()
    hulls = [shp.MultiPoint(np.vstack([c, c - length * d])).convex_hull for c in pieces]
    return shp.intersection(shp.union_all(hulls), clip)


def _first_hit_sweep(sources: Sequence[Any], blocker: Any, d: NDArray[np.float64], length: float,
                     clip: Any, max_levels: int = 64) -> Any:
    """Points whose ray along ``d`` meets one of ``sources`` before the interior of ``blocker``.

    Peels the alternations source/blocker along a ray: ``X_0 = U(R)``, ``Y_k = U(G ∩ X_k)``,
    ``X_{k+1} = U(R ∩ Y_k)``; the answer is the union of ``X_k \\ Y_k`` (``U`` is
    :func:`_upstream`).  ``sources`` are kept apart by dimension (segments, polygons), which keeps
    GEOS overlays well defined.
    """
    shp = _shapely()
    out = []
    src = [g for g in sources if not g.is_empty]
    x = shp.union_all([_upstream(g, d, length, clip) for g in src]) if src else shp.Polygon()
    tol = 1e-12 * max(1.0, length * length)
    prev = math.inf
    for _ in range(max_levels):
        if x.is_empty or x.area <= tol:
            break
        if x.area >= prev - tol:
            # No progress: the peeling is degenerate.  Keep all of X_k in the shadow (the
            # conservative choice: the preimage can only shrink).
            out.append(x)
            break
        prev = x.area
        y = _upstream(_regular(_overlay(shp.intersection, blocker, x)), d, length, clip)
        out.append(_overlay(shp.difference, x, y))
        ry = [_overlay(shp.intersection, g, y) for g in src]
        ry = [g for g in ry if not g.is_empty]
        if not ry:
            break
        x = shp.union_all([_upstream(g, d, length, clip) for g in ry])
    else:
        raise ConvergenceError("first-hit sweep: more than max_levels source/blocker alternations",
                               n_iter=max_levels)
    return shp.union_all(out) if out else shp.Polygon()


def _overlay(op: Any, a: Any, b: Any) -> Any:
    """A Shapely overlay, retried on a fine precision grid when GEOS reports a robustness error."""
    shp = _shapely()
    try:
        return op(a, b)
    except shp.errors.GEOSException:
        size = 1e-9 * max(1.0, *(abs(v) for v in (*a.bounds, *b.bounds) if math.isfinite(v)))
        return op(shp.set_precision(a, size), shp.set_precision(b, size), grid_size=size)


def _regular(geom: Any) -> Any:
    """The polygonal (positive-area) part of a geometry."""
    shp = _shapely()
    polys = [g for g in shp.get_parts(geom) if g.geom_type in ("Polygon", "MultiPolygon")
             and g.area > 0]
    return shp.union_all(polys) if polys else shp.Polygon()


def _blocked_shadow(p: NDArray[np.float64], q: NDArray[np.float64], cone: VelocityCone,
                    length: float, blocker: Any, clip: Any, *, max_iter: int = 200) -> Any:
    """Starts from which some cone path (velocity varying in time) meets a bad segment first.

    Without blocking this is the union of ``seg ⊕ (−C)``.  Paths that enter ``blocker`` (the goal)
    are absorbed, so the shadow is the backward reachable set of the segments avoiding the goal:
    the fixed point of straight sweeps along the two cone edges (any path with velocities in the
    cone is the limit of staircases of its two edge directions).
    """
    shp = _shapely()
    plain = shp.union_all(_shadow_hulls(p, q, cone, length))
    if blocker is None or blocker.is_empty or not plain.intersects(blocker):
        return plain
    if shp.intersection(plain, blocker).area <= 0:
        return plain
    segs = shp.union_all(shp.linestrings(np.stack([p, q], axis=1)))
    # Paths are absorbed only inside a slightly shrunken goal: conservative, and it keeps bad
    # segments that touch the goal from degenerating the sweeps.
    blocker = _regular(blocker.buffer(-1e-7 * length))
    if blocker.is_empty:
        return plain
    dirs = cone.edges if cone.half_angle > 0 else cone.edges[:1]
    tol = 1e-12 * max(1.0, plain.area)
    # Derived (polygonal) sources that touch the goal make the peeling degenerate (a ray meets
    # source and goal at the same point); sources within ``guard`` of the goal are dropped, which
    # changes the shadow only within that distance of the goal (about 1e-6 of the scene size).
    guard = blocker.buffer(1e-6 * length)
    region = shp.Polygon()
    area = -1.0
    for it in range(max_iter):
        src = [segs, _regular(_overlay(shp.difference, region, guard))] if it else [segs]
        parts = [region, *[_first_hit_sweep(src, blocker, d, length, clip) for d in dirs]]
        region = _regular(shp.union_all(parts))
        if abs(region.area - area) <= tol and it > 0:
            break
        area = region.area
    else:
        raise ConvergenceError(f"blocked shadow: no fixed point after {max_iter} sweeps",
                               n_iter=max_iter)
    return region


@dataclass(frozen=True, eq=False)
class StrongPreimage:
    """The strong preimage of a scene's goal for one commanded velocity cone.

    Attributes
    ----------
    region : shapely geometry
        Starts in free space (outside the goal) from which every motion with velocity in the cone
        reaches the goal (thesis §1.2.3, figure 1.16; §4.1).
    shadow : shapely geometry
        The union of the backward cones of the bad boundary pieces.
    funnel_edges : ndarray of int
        Edges credited as safe funnels (contact on them slides to the goal for sure).
    cone : VelocityCone
    friction : float
    n_iter : int
        Rounds of the greatest-fixed-point pruning of funnel edges.
    """

    region: Any
    shadow: Any
    funnel_edges: NDArray[np.int64]
    cone: VelocityCone
    friction: float
    n_iter: int

    @property
    def area(self) -> float:
        """Area of the strong preimage."""
        return float(self.region.area)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the strong preimage (closed region)."""
        shp = _shapely()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.asarray(shp.intersects_xy(self.region, pts[:, 0], pts[:, 1]), dtype=bool)

    def fraction_of(self, region: Any) -> float:
        """Area of ``region ∩ preimage`` over the area of ``region`` (a Shapely polygon)."""
        if region.is_empty or region.area <= 0:
            raise ParameterError("start region: expected a region of positive area, got an empty "
                                 "one")
        return float(region.intersection(self.region).area / region.area)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the region as WKT)."""
        return {"area": self.area, "cone": self.cone.to_dict(), "friction": self.friction,
                "funnel_edges": self.funnel_edges.tolist(), "n_iter": self.n_iter,
                "region_wkt": self.region.wkt}

    def __repr__(self) -> str:
        return (f"StrongPreimage(area={self.area:.6g}, n_funnel_edges={len(self.funnel_edges)}, "
                f"cone={self.cone.to_dict()})")


def strong_preimage(scene: Scene, cone: VelocityCone, *, goal: Any = None,
                    sliding: bool = True, max_iter: int = 1000) -> StrongPreimage:
    """Strong preimage of the goal for a commanded velocity with an error cone.

    Parameters
    ----------
    scene : Scene
        Configuration space, obstacles, friction.
    cone : VelocityCone
        Commanded direction and error cone; the actual velocity may vary in time inside it.
    goal : shapely geometry, optional
        A goal to use instead of ``scene.goal`` (for backchaining to subgoals).
    sliding : bool
        Credit edges on which every touching velocity slides to the goal (funnels).  With
        ``False`` every contact outside the goal counts as failure.
    max_iter : int
        Bound on the pruning rounds (each removes at least one funnel edge).

    Returns
    -------
    StrongPreimage

    Notes
    -----
    A start ``x`` fails for some admissible motion exactly when some cone path from ``x`` touches
    a *bad* boundary point (a contactable edge piece outside the goal that is not a funnel) before
    the goal.  Cone paths from ``x`` stay in ``x + C``, so the starts that may touch a bad segment
    ``s`` lie in ``s ⊕ (−C)``; the strong preimage is free space minus the goal minus the union of
    those shadows.  Funnel edges are found as a greatest fixed point: start from every edge that is
    not sticky, on which all touching velocities slide the same way, downhill along ``v*`` (the
    progress that rules out cycles), and repeatedly drop those that meet a shadow's interior or
    whose downstream end is neither in the goal nor continued by a funnel.

    Raises
    ------
    ParameterError
        On a bad ``max_iter``.

    References
    ----------
    .. [1] M. Erdmann, 1989, §1.2.3 (figures 1.15, 1.16), §4.1.

    Examples
    --------
    >>> import numpy as np
    >>> from jostle.continuous.preimage.sieve import flat_sieve_scene
    >>> scene = flat_sieve_scene(hole=1.0, period=4.0, height=3.0)
    >>> sp = strong_preimage(scene, VelocityCone.from_degrees(-90, 30))
    >>> round(sp.region.intersection(scene_window(scene, 0.0, 4.0, 0.0, 3.0)).area, 6)
    0.433013
    """
    shp = _shapely()
    if max_iter < 0:
        raise ParameterError(f"max_iter={max_iter}: expected a non-negative integer")
    goal_geom = scene.goal_geometry if goal is None else goal
    cls = _classify(scene, cone)
    length = 2.0 * scene.diameter + 1.0
    tol = 1e-9 * max(1.0, scene.diameter)
    # Edge pieces outside the (closed) goal.
    segs = shp.linestrings(np.stack([scene.edges_p, scene.edges_q], axis=1))
    outside = shp.difference(segs, goal_geom)
    piece_p: list[NDArray[np.float64]] = []
    piece_q: list[NDArray[np.float64]] = []
    piece_edge: list[int] = []
    for e, g in enumerate(outside):
        for part in shp.get_parts(g):
            if part.is_empty or part.length <= tol:
                continue
            c = np.asarray(part.coords, dtype=np.float64)
            piece_p.append(c[0])
            piece_q.append(c[-1])
            piece_edge.append(e)
    pe = np.asarray(piece_edge, dtype=np.int64)
    pp = np.asarray(piece_p, dtype=np.float64).reshape(-1, 2)
    pq = np.asarray(piece_q, dtype=np.float64).reshape(-1, 2)
    free_region = scene.free.difference(goal_geom)
    if len(pe) == 0:
        return StrongPreimage(free_region, shp.Polygon(), np.zeros(0, dtype=np.int64), cone,
                              scene.friction, 0)
    contact = cls.contactable[pe]
    cand = np.zeros(len(pe), dtype=bool)
    if sliding:
        cand = contact & ~cls.sticky[pe] & (cls.slide_sign[pe] != 0) & cls.downhill[pe]
    # Downstream end of each piece and whether it lies in the goal.
    sign = cls.slide_sign[pe]
    down = np.where((sign >= 0)[:, None], pq, pp)
    edge_end = np.where(sign >= 0, scene.edges_q[pe].T, scene.edges_p[pe].T).T
    at_vertex = np.hypot(*(down - edge_end).T) <= tol
    down_in_goal = np.asarray(shp.dwithin(goal_geom, shp.points(down), tol), dtype=bool)
    piece_geoms = shp.linestrings(np.stack([pp, pq], axis=1))
    # The piece that starts at each edge's p (for continuation across vertices).
    first_piece = {int(e): i for i, e in enumerate(pe)
                   if np.hypot(*(pp[i] - scene.edges_p[e])) <= tol}
    last_piece = {int(e): i for i, e in enumerate(pe)
                  if np.hypot(*(pq[i] - scene.edges_q[e])) <= tol}
    n_iter = 0
    while True:
        bad = contact & ~cand
        shadow = (_blocked_shadow(pp[bad], pq[bad], cone, length, goal_geom,
                                   scene.world_geometry)
                  if bad.any() else shp.Polygon())
        if not cand.any() or n_iter >= max_iter:
            break
        n_iter += 1
        inside = shp.intersection(piece_geoms[cand], shadow)
        hit = np.zeros(len(pe), dtype=bool)
        hit[np.flatnonzero(cand)] = shp.length(inside) > tol
        new = cand & ~hit
        for i in np.flatnonzero(new):
            if down_in_goal[i] or not at_vertex[i]:
                continue
            e = int(pe[i])
            if sign[i] > 0:
                e2, corner, j = (int(scene.next_edge[e]), bool(scene.corner_at_q[e]),
                                 first_piece.get(int(scene.next_edge[e])))
                away = 1
            else:
                e2 = int(scene.prev_edge[e])
                corner, j, away = bool(scene.corner_at_q[e2]), last_piece.get(e2), -1
            if corner:
                ok = j is not None and bool(new[j]) and int(sign[j]) == away
            else:
                ok = (not bool(cls.contactable[e2])) or (j is not None and bool(new[j])
                                                       and int(sign[j]) == away)
            if not ok:
                new[i] = False
        if np.array_equal(new, cand):
            break
        cand = new
    region = free_region.difference(shadow)
    region = shp.make_valid(region) if not region.is_valid else region
    return StrongPreimage(region, shadow, np.unique(pe[cand]), cone, scene.friction, n_iter)


def scene_window(scene: Scene, x0: float, x1: float, y0: float | None = None,
                 y1: float | None = None) -> Any:
    """A box ``[x0, x1] × [y0, y1]`` (y defaults to the world's range) as a Shapely polygon."""
    shp = _shapely()
    return shp.box(x0, scene.world[1] if y0 is None else y0, x1,
                   scene.world[3] if y1 is None else y1)




