"""Scenes: C-space obstacles, goal and bounds for the preimage computations (thesis §4.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle.continuous.preimage._shapes import _as_polygon_array, _polygon, _shapely
from jostle.errors import ModelValidationError

__all__ = [
    "Scene",
]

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


