"""Configuration-space preimages under a velocity error cone (thesis §1.2.3, §4.1–4.2).

This module holds the planar machinery shared by the sieve, gear and backchaining examples:

* :func:`c_obstacles`: configuration-space obstacles of a translating polygonal part among
  polygonal obstacles (Minkowski sums, non-convex shapes by constrained triangulation);
* :class:`Scene`: a bounded configuration space (world box, C-obstacles, goal region, Coulomb
  friction coefficient);
* :func:`strong_preimage`: the strong preimage (backprojection) of the goal for a commanded
  velocity with an error cone, as a Shapely polygon, with sticking and sliding on C-surfaces;
* :func:`simulate_motion`: a vectorised generalised-damper simulation of one commanded motion
  from a batch of starts, each with its own (random) actual velocity;
* :func:`success_probability`: Monte-Carlo probability of reaching the goal from given starts
  when the velocity error is random.

Models (the thesis text of chapter 4 is not available, see ``thesis-notes.md`` §4; these are ours)
---------------------------------------------------------------------------------------------
* **Velocity error.** The actual velocity lies in the cone of half-angle ``theta`` about the
  commanded direction.  For the *strong preimage* it may vary arbitrarily in time inside the cone
  (the worst case of LMT); for *Monte Carlo* it is constant during one motion, its angle offset
  drawn uniformly in ``[-theta, theta]`` (``error_law="uniform"``) or from a normal law with
  ``sigma = theta / k_sigma`` truncated to the cone (``error_law="normal"``).
* **Contact (generalised damper).** On contact with an edge of outward normal ``n`` (pointing
  into free space) the point sticks when the actual velocity ``v`` lies in the friction cone:
  ``angle(v, -n) <= atan(mu)``; otherwise it slides along the edge in the direction of the
  tangential part of ``v``.  At the end of the edge it leaves into free space (a vertex where
  free space wraps around the obstacle) or meets the next edge (a corner of free space), where the
  same rule applies; sliding back into the corner is a jam.
* **Goal.** The goal is a closed polygon; the motion succeeds when it first touches it (its
  termination is assumed recognisable, as in LMT preimages).

The strong preimage is computed exactly as a polygon for these rules, up to sets of measure zero,
and conservatively (a subset of the true strong preimage, so its area is still a valid lower
bound) in two places: an edge's shadow is cast through obstacles (a bad edge behind an obstacle
may exclude starts that can only reach it through the obstacle), and a contactable edge only
counts as a safe funnel when every velocity that can touch it slides the same way, downhill with
respect to the commanded direction.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.2.3 (figures
   1.12–1.16), §4.1 (preimages), §4.2.2 (forward projections on surfaces).
.. [2] T. Lozano-Pérez, M. T. Mason, R. H. Taylor, Automatic synthesis of fine-motion strategies
   for robots, IJRR 3(1), 1984 (strong preimages).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle._optional import require
from jostle._rng import RNGLike, as_generator, entropy_of
from jostle.errors import ConvergenceError, ModelValidationError, ParameterError

__all__ = [
    "OUTCOMES",
    "MotionResult",
    "Scene",
    "StrongPreimage",
    "SuccessEstimate",
    "VelocityCone",
    "c_obstacles",
    "convex_parts",
    "minkowski_sum",
    "simulate_motion",
    "strong_preimage",
    "success_probability",
    "wilson_interval",
]

#: Outcome codes of :func:`simulate_motion`, by index.
OUTCOMES: tuple[str, ...] = ("running", "goal", "stuck", "jammed", "escaped", "event_limit")
_RUNNING, _GOAL, _STUCK, _JAMMED, _ESCAPED, _LIMIT = range(6)
_EPS = 1e-9


def _shapely() -> Any:
    return require("shapely")


def _as_polygon_array(coords: ArrayLike, what: str) -> NDArray[np.float64]:
    arr = np.array(coords, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
        raise ModelValidationError(f"{what}: expected an (k, 2) array of k >= 3 vertices, got "
                                   f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelValidationError(f"{what}: vertices must be finite, got {arr.tolist()}")
    if np.allclose(arr[0], arr[-1]):
        arr = arr[:-1]
    arr.setflags(write=False)
    return arr


def _polygon(coords: NDArray[np.float64], what: str) -> Any:
    shp = _shapely()
    poly = shp.Polygon(coords)
    if not poly.is_valid or poly.area <= 0.0:
        raise ModelValidationError(f"{what}: not a valid simple polygon of positive area "
                                   f"({shp.is_valid_reason(poly)}, area {poly.area:g})")
    return poly


# ------------------------------------------------------------------------------------------------
# Velocity cones
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VelocityCone:
    """A commanded direction with a velocity error cone.

    Parameters
    ----------
    direction : float
        Angle of the commanded velocity, radians from the +x axis (``-pi/2`` is straight down).
    half_angle : float
        Half-angle ``theta`` of the error cone, radians, in ``[0, pi/2)``.

    References
    ----------
    .. [1] M. Erdmann, 1989, §1.2.3 ("the actual motion lies within some velocity error cone
       about the nominal commanded velocity"), §5.2.

    Examples
    --------
    >>> cone = VelocityCone.from_degrees(-90.0, 30.0)
    >>> [round(float(x), 6) for x in cone.commanded]
    [0.0, -1.0]
    """

    direction: float
    half_angle: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.direction):
            raise ParameterError(f"direction={self.direction!r}: expected a finite angle (radians)")
        if not (math.isfinite(self.half_angle) and 0.0 <= self.half_angle < math.pi / 2):
            raise ParameterError(f"half_angle={self.half_angle!r}: expected a cone half-angle in "
                                 f"[0, pi/2) radians")

    @classmethod
    def from_degrees(cls, direction_deg: float, half_angle_deg: float) -> VelocityCone:
        """Build a cone from angles in degrees."""
        if not (math.isfinite(half_angle_deg) and 0.0 <= half_angle_deg < 90.0):
            raise ParameterError(f"cone half-angle {half_angle_deg!r} deg: expected a value in "
                                 f"[0, 90) degrees")
        return cls(math.radians(direction_deg), math.radians(half_angle_deg))

    @property
    def commanded(self) -> NDArray[np.float64]:
        """Unit commanded velocity ``v*``."""
        return np.array([math.cos(self.direction), math.sin(self.direction)])

    @property
    def edges(self) -> NDArray[np.float64]:
        """The two extreme unit velocities of the cone, shape (2, 2)."""
        a = np.array([self.direction - self.half_angle, self.direction + self.half_angle])
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    def sample(self, n: int, *, rng: RNGLike = None, error_law: str = "uniform",
               k_sigma: float = 3.0) -> NDArray[np.float64]:
        """Draw ``n`` actual unit velocities inside the cone.

        Parameters
        ----------
        n : int
            Number of velocities.
        rng : Generator, int, SeedSequence or None
            Randomness.
        error_law : {"uniform", "normal"}
            Law of the angle offset: uniform in ``[-theta, theta]``, or normal with
            ``sigma = theta / k_sigma`` truncated to the cone (ours; thesis §5.2 converts
            Gaussian errors to bounded cones with ``k_sigma = 3``).
        k_sigma : float
            Width of the cone in standard deviations for ``error_law="normal"``.

        Returns
        -------
        ndarray, shape (n, 2)
        """
        if n < 0:
            raise ParameterError(f"n={n}: expected a non-negative number of velocities")
        gen = as_generator(rng)
        psi = _draw_offsets(gen, n, self.half_angle, error_law, k_sigma)
        a = self.direction + psi
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (angles in degrees)."""
        return {"direction_deg": math.degrees(self.direction),
                "half_angle_deg": math.degrees(self.half_angle)}


def _draw_offsets(gen: np.random.Generator, n: int, theta: float, error_law: str,
                  k_sigma: float) -> NDArray[np.float64]:
    if error_law == "uniform":
        return gen.uniform(-theta, theta, size=n) if theta > 0 else np.zeros(n)
    if error_law == "normal":
        if not (math.isfinite(k_sigma) and k_sigma > 0):
            raise ParameterError(f"k_sigma={k_sigma!r}: expected a positive number")
        if theta == 0:
            return np.zeros(n)
        sigma = theta / k_sigma
        out = gen.normal(0.0, sigma, size=n)
        bad = np.abs(out) > theta
        while np.any(bad):  # rejection: at most a few rounds (P(reject) = 0.27% at k_sigma=3)
            out[bad] = gen.normal(0.0, sigma, size=int(bad.sum()))
            bad = np.abs(out) > theta
        return out
    raise ParameterError(f"error_law={error_law!r}: expected one of 'uniform', 'normal'")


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


# ------------------------------------------------------------------------------------------------
# Scenes
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Scene:
    """A bounded planar configuration space with C-obstacles, a goal and Coulomb friction.

    Parameters
    ----------
    world : tuple of 4 floats
        ``(xmin, ymin, xmax, ymax)``; leaving it is impossible (its boundary is a wall).
    obstacles : sequence of array_like
        C-obstacle polygons (may overlap; they are united).
    goal : array_like, shape (k, 2)
        The goal polygon (closed); it may overlap obstacles.
    friction : float
        Coulomb coefficient ``mu >= 0`` on every C-surface (friction cone half-angle ``atan mu``).

    Notes
    -----
    Free space is ``world \\ union(obstacles)``; its boundary edges are stored oriented so that free
    space lies on their left, with unit normals pointing into free space.
    """

    world: tuple[float, float, float, float]
    obstacles: tuple[NDArray[np.float64], ...]
    goal: NDArray[np.float64]
    friction: float = 0.5
    edges_p: NDArray[np.float64] = field(init=False, repr=False)
    edges_q: NDArray[np.float64] = field(init=False, repr=False)
    normals: NDArray[np.float64] = field(init=False, repr=False)
    next_edge: NDArray[np.int64] = field(init=False, repr=False)
    prev_edge: NDArray[np.int64] = field(init=False, repr=False)
    corner_at_q: NDArray[np.bool_] = field(init=False, repr=False)
    goal_p: NDArray[np.float64] = field(init=False, repr=False)
    goal_q: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        shp = _shapely()
        w = tuple(float(x) for x in self.world)
        if len(w) != 4 or not all(math.isfinite(x) for x in w) or not (w[0] < w[2] and w[1] < w[3]):
            raise ModelValidationError(f"world={self.world!r}: expected (xmin, ymin, xmax, ymax) "
                                       f"with xmin < xmax and ymin < ymax")
        object.__setattr__(self, "world", w)
        obs = tuple(_as_polygon_array(o, f"obstacles[{i}]") for i, o in enumerate(self.obstacles))
        for i, o in enumerate(obs):
            _polygon(o, f"obstacles[{i}]")
        object.__setattr__(self, "obstacles", obs)
        goal = _as_polygon_array(self.goal, "goal")
        _polygon(goal, "goal")
        object.__setattr__(self, "goal", goal)
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ModelValidationError(f"friction={self.friction!r}: expected a Coulomb "
                                       f"coefficient >= 0")
        free = self.free
        if free.is_empty or free.area <= 0:
            raise ModelValidationError("scene: the obstacles cover the whole world; no free space")
        if not self.goal_geometry.intersects(free):
            raise ModelValidationError("scene: the goal does not meet free space")
        ps, qs, nxt, prv = [], [], [], []
        start = 0
        for poly in shp.get_parts(shp.orient_polygons(free, exterior_cw=False)):
            for ring in [poly.exterior, *poly.interiors]:
                c = np.asarray(shp.simplify(ring, 0.0).coords, dtype=np.float64)[:-1]
                k = len(c)
                ps.append(c)
                qs.append(np.roll(c, -1, axis=0))
                idx = np.arange(k)
                nxt.append(start + (idx + 1) % k)
                prv.append(start + (idx - 1) % k)
                start += k
        p = np.concatenate(ps)
        q = np.concatenate(qs)
        d = q - p
        length = np.hypot(d[:, 0], d[:, 1])
        t = d / length[:, None]
        normals = np.stack([-t[:, 1], t[:, 0]], axis=1)  # left normal: into free space
        nxt_a = np.concatenate(nxt)
        prv_a = np.concatenate(prv)
        # A left turn at q (free space on the left) is a corner of free space (concave for the
        # obstacle): sliding into it meets the next edge.  A right turn is an obstacle vertex
        # around which free space wraps: sliding past it leaves into free space.
        t_next = t[nxt_a]
        corner = (t[:, 0] * t_next[:, 1] - t[:, 1] * t_next[:, 0]) > 1e-12
        gc = np.asarray(self.goal_geometry.exterior.coords, dtype=np.float64)
        for name, arr in (("edges_p", p), ("edges_q", q), ("normals", normals),
                          ("next_edge", nxt_a), ("prev_edge", prv_a), ("corner_at_q", corner),
                          ("goal_p", gc[:-1].copy()), ("goal_q", gc[1:].copy())):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @cached_property
    def world_geometry(self) -> Any:
        """The world box as a Shapely polygon."""
        return _shapely().box(*self.world)

    @cached_property
    def obstacle_geometry(self) -> Any:
        """Union of the C-obstacles (clipped to the world)."""
        shp = _shapely()
        if not self.obstacles:
            return shp.Polygon()
        return shp.intersection(shp.union_all([shp.Polygon(o) for o in self.obstacles]),
                                self.world_geometry)

    @cached_property
    def free(self) -> Any:
        """Free configuration space ``world \\ obstacles``."""
        return self.world_geometry.difference(self.obstacle_geometry)

    @cached_property
    def goal_geometry(self) -> Any:
        """The goal polygon."""
        return _shapely().Polygon(self.goal)

    @property
    def n_edges(self) -> int:
        """Number of free-space boundary edges."""
        return int(self.edges_p.shape[0])

    @property
    def diameter(self) -> float:
        """Diagonal of the world box."""
        return math.hypot(self.world[2] - self.world[0], self.world[3] - self.world[1])

    def in_goal(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the closed goal."""
        shp = _shapely()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        g = self.goal_geometry
        return np.asarray(shp.intersects_xy(g, pts[:, 0], pts[:, 1]), dtype=bool)

    def in_free(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the interior of free space."""
        shp = _shapely()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.asarray(shp.contains_xy(self.free, pts[:, 0], pts[:, 1]), dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"world": list(self.world), "obstacles": [o.tolist() for o in self.obstacles],
                "goal": self.goal.tolist(), "friction": self.friction}

    def __repr__(self) -> str:
        return (f"Scene(world={self.world}, n_obstacles={len(self.obstacles)}, "
                f"n_edges={self.n_edges}, friction={self.friction})")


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
    >>> from jostle.continuous.preimage_sieve import flat_sieve_scene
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


__all__ += ["scene_window"]


# ------------------------------------------------------------------------------------------------
# Simulation of one motion (generalised damper) and Monte Carlo
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MotionResult:
    """Outcome of :func:`simulate_motion` for a batch of starts.

    Attributes
    ----------
    outcome : ndarray of int8, shape (n,)
        Index into :data:`OUTCOMES` (``goal``, ``stuck``, ``jammed``, ``escaped``,
        ``event_limit``).
    final : ndarray, shape (n, 2)
        Final positions.
    n_events : ndarray of int, shape (n,)
        Contact events processed for each start.
    """

    outcome: NDArray[np.int8]
    final: NDArray[np.float64]
    n_events: NDArray[np.int64]

    @property
    def success(self) -> NDArray[np.bool_]:
        """Whether each motion reached the goal."""
        return self.outcome == _GOAL

    def counts(self) -> dict[str, int]:
        """Number of motions per outcome."""
        return {name: int(np.count_nonzero(self.outcome == i)) for i, name in enumerate(OUTCOMES)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"n": int(self.outcome.size), "counts": self.counts()}


def _first_hit(pos: NDArray[np.float64], vel: NDArray[np.float64], p: NDArray[np.float64],
               q: NDArray[np.float64], *, max_t: NDArray[np.float64] | float = np.inf,
               normals: NDArray[np.float64] | None = None
               ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """First crossing of rays ``pos + t vel`` (t > eps) with segments; (t, index), inf when none."""
    n = pos.shape[0]
    if n == 0 or p.shape[0] == 0:
        return np.full(n, np.inf), np.full(n, -1, dtype=np.int64)
    d = q - p  # (E, 2)
    denom = vel[:, None, 0] * d[None, :, 1] - vel[:, None, 1] * d[None, :, 0]  # cross(v, d)
    w = p[None, :, :] - pos[:, None, :]  # (N, E, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * d[None, :, 1] - w[..., 1] * d[None, :, 0]) / denom
        u = (w[..., 0] * vel[:, None, 1] - w[..., 1] * vel[:, None, 0]) / denom
    ok = (np.abs(denom) > 1e-14) & (t > _EPS) & (u >= -1e-12) & (u <= 1 + 1e-12)
    if normals is not None:  # only edges approached from their free side
        ok &= (vel @ normals.T) < -1e-12
    t = np.where(ok, t, np.inf)
    if np.ndim(max_t):
        t = np.where(t <= np.asarray(max_t)[:, None], t, np.inf)
    idx = np.argmin(t, axis=1)
    return t[np.arange(n), idx], idx.astype(np.int64)


def simulate_motion(scene: Scene, starts: ArrayLike, velocities: ArrayLike, *,
                    max_events: int = 64, chunk: int = 20000) -> MotionResult:
    """Simulate one commanded motion from each start with its own constant actual velocity.

    Parameters
    ----------
    scene : Scene
        Configuration space, goal and friction.
    starts : array_like, shape (n, 2)
        Start configurations (points of free space or of the goal).
    velocities : array_like, shape (n, 2) or (2,)
        Actual velocity of each motion (directions matter, not magnitudes).
    max_events : int
        Bound on contact events per motion; motions still running get ``event_limit``.
    chunk : int
        Starts processed at once (memory: about ``chunk * n_edges * 40`` bytes).

    Returns
    -------
    MotionResult

    Notes
    -----
    The generalised damper of the module docstring: free flight along ``v``; on contact with an
    edge of normal ``n``, stick if ``-v·n >= |v| cos(atan mu)``, else slide along the edge to its
    downstream end, where the point leaves into free space or meets the next edge (the same rule,
    a jam when the slide would go back into the corner).  Vectorised over starts: the Python loop
    runs over contact events only.

    References
    ----------
    .. [1] M. Erdmann, 1989, §4.2.2 (collisions and friction; forward projections on surfaces).
    """
    pos_all = np.array(starts, dtype=np.float64).reshape(-1, 2)
    vel_all = np.broadcast_to(np.asarray(velocities, dtype=np.float64), pos_all.shape).copy()
    if not np.all(np.isfinite(pos_all)) or not np.all(np.isfinite(vel_all)):
        raise ParameterError("starts/velocities: expected finite values")
    speed = np.hypot(vel_all[:, 0], vel_all[:, 1])
    if np.any(speed <= 0):
        raise ParameterError(f"velocities: expected non-zero velocities, got "
                             f"{int((speed <= 0).sum())} zero rows")
    vel_all /= speed[:, None]
    if max_events < 0 or chunk <= 0:
        raise ParameterError(f"max_events={max_events}, chunk={chunk}: expected max_events >= 0 "
                             f"and chunk > 0")
    n = pos_all.shape[0]
    outcome = np.zeros(n, dtype=np.int8)
    final = pos_all.copy()
    events = np.zeros(n, dtype=np.int64)
    for lo in range(0, n, chunk):
        sl = slice(lo, min(n, lo + chunk))
        o, f, ev = _simulate_chunk(scene, pos_all[sl], vel_all[sl], max_events)
        outcome[sl], final[sl], events[sl] = o, f, ev
    return MotionResult(outcome, final, events)


def _simulate_chunk(scene: Scene, pos: NDArray[np.float64], vel: NDArray[np.float64],
                    max_events: int) -> tuple[NDArray[np.int8], NDArray[np.float64],
                                              NDArray[np.int64]]:
    n = pos.shape[0]
    pos = pos.copy()
    cos_phi = math.cos(math.atan(scene.friction))
    P, Q, N = scene.edges_p, scene.edges_q, scene.normals
    T = Q - P
    T = T / np.hypot(T[:, 0], T[:, 1])[:, None]
    status = np.zeros(n, dtype=np.int8)
    events = np.zeros(n, dtype=np.int64)
    sliding = np.zeros(n, dtype=bool)
    edge = np.full(n, -1, dtype=np.int64)
    ddir = np.zeros(n, dtype=np.int64)  # +1 toward q, -1 toward p
    status[scene.in_goal(pos)] = _GOAL
    outside = (status == _RUNNING) & ~scene.in_free(pos)
    # Starts on the boundary of free space count as free (they may lie on a surface).
    if outside.any():
        shp = _shapely()
        near = np.asarray(shp.dwithin(scene.free, shp.points(pos[outside]), 1e-9), dtype=bool)
        idx = np.flatnonzero(outside)
        status[idx[~near]] = _STUCK  # a start inside an obstacle cannot move

    def contact(ii: NDArray[np.int64], ee: NDArray[np.int64], from_corner: NDArray[np.int64]
                ) -> None:
        """Apply the friction rule at edge ee for motions ii (from_corner: +1 at p, -1 at q, 0)."""
        v = vel[ii]
        vn = np.einsum("ij,ij->i", v, N[ee])
        vt = np.einsum("ij,ij->i", v, T[ee])
        stick = -vn >= cos_phi - 1e-12
        sgn = np.where(vt > 0, 1, -1)
        jam = (from_corner != 0) & (sgn != from_corner)
        status[ii[stick]] = _STUCK
        jm = ~stick & jam
        status[ii[jm]] = _JAMMED
        ok = ~stick & ~jam
        sliding[ii[ok]] = True
        edge[ii[ok]] = ee[ok]
        ddir[ii[ok]] = sgn[ok]

    for _ in range(max_events):
        run = status == _RUNNING
        if not run.any():
            break
        fr = np.flatnonzero(run & ~sliding)
        if fr.size:
            t_obs, e_obs = _first_hit(pos[fr], vel[fr], P, Q, normals=N)
            t_goal, _ = _first_hit(pos[fr], vel[fr], scene.goal_p, scene.goal_q)
            events[fr] += 1
            g = t_goal <= t_obs
            gi = fr[g & np.isfinite(t_goal)]
            pos[gi] += vel[gi] * t_goal[g & np.isfinite(t_goal)][:, None]
            status[gi] = _GOAL
            esc = ~g & ~np.isfinite(t_obs)
            status[fr[esc]] = _ESCAPED
            hi = ~g & np.isfinite(t_obs)
            ii = fr[hi]
            pos[ii] += vel[ii] * t_obs[hi][:, None]
            contact(ii, e_obs[hi], np.zeros(ii.size, dtype=np.int64))
        sd = np.flatnonzero((status == _RUNNING) & sliding)
        if sd.size:
            events[sd] += 1
            e = edge[sd]
            target = np.where((ddir[sd] > 0)[:, None], Q[e], P[e])
            step = target - pos[sd]
            dist = np.hypot(step[:, 0], step[:, 1])
            dirn = T[e] * ddir[sd][:, None]
            t_goal, _ = _first_hit(pos[sd] - dirn * 2 * _EPS, dirn, scene.goal_p, scene.goal_q,
                                   max_t=dist + 2 * _EPS)
            g = np.isfinite(t_goal)
            gi = sd[g]
            pos[gi] += dirn[g] * np.maximum(t_goal[g] - 2 * _EPS, 0.0)[:, None]
            status[gi] = _GOAL
            rest = sd[~g]
            pos[rest] = target[~g]
            sliding[rest] = False
            in_g = scene.in_goal(pos[rest])
            status[rest[in_g]] = _GOAL
            rest = rest[~in_g]
            if rest.size:
                e = edge[rest]
                fwd = ddir[rest] > 0
                e2 = np.where(fwd, scene.next_edge[e], scene.prev_edge[e])
                corner = np.where(fwd, scene.corner_at_q[e], scene.corner_at_q[e2])
                away = np.where(fwd, 1, -1)
                vn2 = np.einsum("ij,ij->i", vel[rest], N[e2])
                # corner of free space: the next edge takes over; obstacle vertex: the next edge
                # only when the velocity presses into it, else free flight.
                touch = corner | (vn2 < -1e-12)
                ci = rest[touch]
                contact(ci, e2[touch], away[touch])
                fi = rest[~touch]
                pos[fi] += vel[fi] * 1e-9
    status[status == _RUNNING] = _LIMIT
    return status, pos, events


def wilson_interval(successes: int, n: int, *, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95%)."""
    if n <= 0:
        raise ParameterError(f"n={n}: expected a positive number of trials")
    phat = successes / n
    den = 1 + z * z / n
    centre = (phat + z * z / (2 * n)) / den
    half = z * math.sqrt(phat * (1 - phat) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class SuccessEstimate:
    """A Monte-Carlo probability with its 95% Wilson interval and the seed entropy."""

    p: float
    ci95: tuple[float, float]
    n: int
    successes: int
    entropy: int | None = None

    def __post_init__(self) -> None:
        if self.n <= 0 or not (0 <= self.successes <= self.n):
            raise ParameterError(f"successes={self.successes}, n={self.n}: expected "
                                 f"0 <= successes <= n and n > 0")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary ``{"p", "ci95", "n", "successes", "entropy"}``."""
        return {"p": self.p, "ci95": list(self.ci95), "n": self.n, "successes": self.successes,
                "entropy": self.entropy}


def success_probability(scene: Scene, cone: VelocityCone, starts: ArrayLike, *,
                        n_samples: int = 1, rng: RNGLike = None,
                        error_law: Literal["uniform", "normal"] = "uniform",
                        max_events: int = 64) -> NDArray[np.float64]:
    """Monte-Carlo probability of reaching the goal from each start under random velocity error.

    Parameters
    ----------
    scene : Scene
    cone : VelocityCone
    starts : array_like, shape (n, 2)
    n_samples : int
        Velocity draws per start.
    rng : Generator, int, SeedSequence or None
    error_law : {"uniform", "normal"}
        See :meth:`VelocityCone.sample`.
    max_events : int
        Passed to :func:`simulate_motion`.

    Returns
    -------
    ndarray, shape (n,)
        Fraction of the ``n_samples`` motions from each start that reached the goal.
    """
    if n_samples <= 0:
        raise ParameterError(f"n_samples={n_samples}: expected a positive integer")
    pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    vel = cone.sample(pts.shape[0] * n_samples, rng=rng, error_law=error_law)
    rep = np.repeat(pts, n_samples, axis=0)
    res = simulate_motion(scene, rep, vel, max_events=max_events)
    return res.success.reshape(-1, n_samples).mean(axis=1)


def monte_carlo_estimate(scene: Scene, cone: VelocityCone, starts: ArrayLike, *,
                         rng: RNGLike = None, error_law: Literal["uniform", "normal"] = "uniform",
                         max_events: int = 64) -> SuccessEstimate:
    """Success fraction of one random-velocity motion from each of the given starts."""
    pts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise ParameterError("starts: expected at least one start, got none")
    ent = entropy_of(rng)
    gen = as_generator(rng)
    p = success_probability(scene, cone, pts, rng=gen, error_law=error_law, max_events=max_events)
    k = int(np.count_nonzero(p > 0.5))
    return SuccessEstimate(k / pts.shape[0], wilson_interval(k, pts.shape[0]), pts.shape[0], k, ent)


__all__ += ["monte_carlo_estimate"]


@dataclass(frozen=True, eq=False)
class ProbabilityField:
    """Monte-Carlo success probability on a grid of starts (one motion, random velocity error).

    Attributes
    ----------
    xs, ys : ndarray
        Grid coordinates (cell centres).
    p : ndarray, shape (len(ys), len(xs))
        Success frequency from each start (NaN where the start is not in free space).
    n_samples : int
        Motions per start.
    """

    xs: NDArray[np.float64]
    ys: NDArray[np.float64]
    p: NDArray[np.float64]
    n_samples: int
    scene: Scene
    cone: VelocityCone

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"xs": self.xs.tolist(), "ys": self.ys.tolist(), "p": self.p.tolist(),
                "n_samples": self.n_samples, "cone": self.cone.to_dict()}


def probability_field(scene: Scene, cone: VelocityCone, *,
                      bounds: tuple[float, float, float, float],
                      shape: tuple[int, int] = (60, 120), n_samples: int = 64,
                      rng: RNGLike = None,
                      error_law: Literal["uniform", "normal"] = "uniform") -> ProbabilityField:
    """Success probability from each start of a grid, by Monte Carlo over velocity errors.

    Parameters
    ----------
    scene, cone
        The configuration space and the commanded motion.
    bounds : (xmin, ymin, xmax, ymax)
        Region of the grid.
    shape : (int, int)
        Rows (y) and columns (x).
    n_samples : int
        Random velocities per start.
    rng, error_law
        See :func:`success_probability`.

    Returns
    -------
    ProbabilityField
    """
    ny, nx = int(shape[0]), int(shape[1])
    if nx < 1 or ny < 1:
        raise ParameterError(f"shape={shape!r}: expected positive grid dimensions")
    x0, y0, x1, y1 = (float(b) for b in bounds)
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = scene.in_free(pts) | scene.in_goal(pts)
    p = np.full(pts.shape[0], np.nan)
    if free.any():
        p[free] = success_probability(scene, cone, pts[free], n_samples=n_samples, rng=rng,
                                      error_law=error_law)
    return ProbabilityField(xs, ys, p.reshape(ny, nx), n_samples, scene, cone)


__all__ += ["ProbabilityField", "probability_field"]
