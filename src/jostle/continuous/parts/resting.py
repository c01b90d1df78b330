"""Quasi-static resting distributions of planar parts, exact from the radius function.

Dropped in a uniformly random orientation onto a flat floor, a part that moves quasi-statically
rolls down its radius function (the height of its centre of mass, :mod:`.support`) to a stable edge;
the probability of an edge is the measure of its basin, whose ends are the radius function's
local maxima (the directions from the centre of mass to the hull vertices).  Thesis §1.4.11 cites the
natural resting distributions of parts in vibratory bowl feeders ([BRPM]); this quasi-static capture
model is the standard first approximation, and the physics check (:mod:`.physics`) shows where it
fails.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle.continuous.parts.polygon import Part
from jostle.continuous.parts.support import TWO_PI, critical_points, edge_normals

__all__ = ["RestingDistribution", "StablePose", "resting_distribution"]


@dataclass(frozen=True)
class StablePose:
    """One stable edge of a part.

    Attributes
    ----------
    pose : int
        Index in the distribution (poses sorted by ``down_angle_deg``).
    edge : int
        Hull edge ``hull[edge] -> hull[edge + 1]`` the part rests on.
    down_angle_deg : float
        Outward normal of the resting edge (the direction from the centre of mass to the floor) in
        the part's frame, degrees in [0, 360).
    height : float
        Height of the centre of mass over the floor.
    probability : float
        Measure of the basin over 2π.
    basin_deg : tuple of float
        The basin's ends (local maxima of the radius function), lifted so that
        ``basin_deg[0] < down_angle_deg < basin_deg[1]`` (may leave [0, 360)).
    barrier_heights : tuple of float
        Potential-energy barriers (rise of the centre of mass) to tip over the lower (``[0]``,
        clockwise in the part frame) and upper (``[1]``) basin end.
    neighbours : tuple of int
        The pose reached by tipping over each end.
    """

    pose: int
    edge: int
    down_angle_deg: float
    height: float
    probability: float
    basin_deg: tuple[float, float]
    barrier_heights: tuple[float, float]
    neighbours: tuple[int, int]

    def to_dict(self) -> dict[str, Any]:
        """The fixed JSON record ``{"pose", "down_angle_deg", "height", "probability"}``."""
        return {"pose": self.pose, "down_angle_deg": self.down_angle_deg, "height": self.height,
                "probability": self.probability}


@dataclass(frozen=True, eq=False)
class RestingDistribution:
    """The quasi-static resting distribution of a part.

    Attributes
    ----------
    part : Part
    poses : tuple of StablePose
    model : str
        ``"quasi-static"``.
    """

    part: Part
    poses: tuple[StablePose, ...]
    model: str = "quasi-static"
    _ends: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ends = np.array([p.basin_deg[0] for p in self.poses], dtype=np.float64)
        ends.setflags(write=False)
        object.__setattr__(self, "_ends", np.radians(ends))

    @property
    def probabilities(self) -> np.ndarray:
        """Probability of each pose, shape (n_poses,)."""
        return np.array([p.probability for p in self.poses])

    @property
    def n_poses(self) -> int:
        """Number of stable poses."""
        return len(self.poses)

    def pose_of(self, theta: np.ndarray) -> np.ndarray:
        """Pose index reached from down-directions ``theta`` (radians, part frame), vectorised."""
        t = np.asarray(theta, dtype=np.float64)
        lo = self._ends[0]
        rel = np.mod(t - lo, TWO_PI)
        return np.asarray(np.searchsorted(np.mod(self._ends - lo, TWO_PI), rel, side="right") - 1,
                          dtype=np.int64)

    def to_dict(self) -> dict[str, Any]:
        """The fixed JSON shape of ``jostle parts rest --json``."""
        return {"part": self.part.name, "model": self.model,
                "stable": [p.to_dict() for p in self.poses]}

    def __repr__(self) -> str:
        return (f"RestingDistribution({self.part.name!r}, n_poses={len(self.poses)}, "
                f"model={self.model!r})")


def resting_distribution(part: Part) -> RestingDistribution:
    """Exact quasi-static resting distribution of a planar part.

    Parameters
    ----------
    part : Part

    Returns
    -------
    RestingDistribution
        Stable poses sorted by ``down_angle_deg``; their probabilities sum to 1 (up to rounding).

    Notes
    -----
    The radius function ``r(θ)`` of the hull about the centre of mass is ``(v - c)·u(θ)`` on the
    normal cone of vertex ``v``; an edge is stable when the foot of the perpendicular from ``c``
    falls strictly inside it, and its basin runs between the neighbouring local maxima
    ``arg(v - c)`` (:func:`~jostle.continuous.parts.support.critical_points`).  For an a x b
    rectangle (a >= b) the two long edges together get ``(2/π)·atan(a/b)``.

    Examples
    --------
    >>> from jostle.continuous.parts import builtin_part
    >>> d = resting_distribution(builtin_part("rectangle-2x1"))
    >>> [round(p.probability, 6) for p in d.poses]
    [0.147584, 0.352416, 0.147584, 0.352416]
    >>> import math
    >>> round(math.atan(2) / math.pi, 6)   # half of (2/π)·atan(2): one long edge
    0.352416
    """
    hull = part.hull_vertices
    c = np.asarray(part.com)
    n = len(hull)
    phi = edge_normals(hull)
    order = np.argsort(phi)
    br = phi[order]
    q = hull[(order + 1) % n] - c  # the end vertex of edge order[j] is extreme after br[j]
    tol = 1e-12 * part.size
    crit = critical_points(br, q, tol=tol)
    edges = order[crit.min_break]
    ang = crit.min_angle
    heights = ((hull[edges] - c) * np.column_stack([np.cos(ang), np.sin(ang)])).sum(axis=1)
    prob = crit.basin_width / TWO_PI
    k = len(edges)
    idx = np.arange(k)
    poses = tuple(
        StablePose(pose=int(i), edge=int(edges[i]), down_angle_deg=float(np.degrees(ang[i])) % 360.0,
                   height=float(heights[i]), probability=float(prob[i]),
                   basin_deg=(float(np.degrees(crit.max_angle_before[i])),
                              float(np.degrees(crit.max_angle_after[i]))),
                   barrier_heights=(float(crit.max_value_before[i] - heights[i]),
                                    float(crit.max_value_after[i] - heights[i])),
                   neighbours=(int((i - 1) % k), int((i + 1) % k)))
        for i in idx)
    return RestingDistribution(part, poses)

