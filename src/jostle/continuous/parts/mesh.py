"""3-D parts: boxes and meshes, their faces' resting probabilities.

A :class:`Part3D` is a point set (the vertices of a box or a mesh) with a centre of mass (a box's
centre; a mesh's volume centroid via ``trimesh``, optional extra ``mesh``).  Two quasi-static
models of the resting distribution are given:

- :func:`resting_distribution_3d` (**solid angle and toppling**, the capture-region model of
  Moll & Erdmann and of trimesh): the down direction is uniform on the sphere; the hull face that
  the ray from the centre of mass along it meets is the first contact; a face whose foot of the
  perpendicular from the centre of mass lies outside it topples over the edge that the segment from
  its centroid to that foot crosses, until a stable face is reached.  A face's probability is the
  solid angle of the faces draining into it over 4π, computed exactly.  For a box the stable faces
  are its six sides and each pair gets twice the solid angle one side subtends from the centre.
- :func:`descent_distribution_3d` (**descent on the sphere**): the part rolls down its radius
  function ``r(u) = max_v (v - c)·u`` on the sphere of down directions (projected subgradient
  steps), from ``n`` Fibonacci-lattice directions; a lattice cell is misassigned only within a
  step of a basin boundary, so the stated accuracy is the fraction of directions whose end
  changes when the step is halved.  In 2-D both models coincide (the radius function's maxima are
  the directions to the vertices); in 3-D they differ, and the report says by how much.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from jostle.errors import ModelValidationError

__all__ = ["Part3D", "Resting3D", "StableFace", "box_part", "compare_with_trimesh",
           "descent_distribution_3d", "mesh_part", "resting_distribution_3d"]


def _ro(a: Any) -> np.ndarray:
    out: np.ndarray = np.array(a, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Part3D:
    """A 3-D part: vertices (the convex hull matters) and a centre of mass strictly inside it.

    Raises
    ------
    ModelValidationError
        Fewer than four vertices, NaN/inf, a flat point set, or a centre of mass not strictly
        inside the hull.
    """

    name: str
    vertices: np.ndarray
    com: np.ndarray

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=np.float64)
        c = np.asarray(self.com, dtype=np.float64).ravel()
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
            raise ModelValidationError(
                f"part {self.name!r}: vertices have shape {v.shape}; expected (n >= 4, 3)")
        if not (np.isfinite(v).all() and np.isfinite(c).all() and c.shape == (3,)):
            raise ModelValidationError(f"part {self.name!r}: expected finite vertices and com")
        object.__setattr__(self, "vertices", _ro(v))
        object.__setattr__(self, "com", _ro(c))
        try:
            eq = self._hull.equations
        except Exception:
            raise ModelValidationError(f"part {self.name!r}: the vertices span no volume") from None
        scale = float(np.ptp(v, axis=0).max())
        if (eq[:, :3] @ c + eq[:, 3] >= -1e-12 * scale).any():
            raise ModelValidationError(
                f"part {self.name!r}: centre of mass {c.tolist()} is not strictly inside the "
                "convex hull; expected a point inside")

    @cached_property
    def _hull(self) -> Any:
        from scipy.spatial import ConvexHull

        return ConvexHull(self.vertices)

    @cached_property
    def size(self) -> float:
        """Largest extent along an axis."""
        return float(np.ptp(self.vertices, axis=0).max())


def box_part(name: str) -> Part3D:
    """The built-in ``box-AxBxC`` (centred; A, B, C along x, y, z)."""
    m = re.fullmatch(r"box-([\d.]+)x([\d.]+)x([\d.]+)", name)
    if not m:
        raise ModelValidationError(f"unknown 3-D part {name!r}; expected box-AxBxC or a mesh file")
    try:
        a, b, c = (float(m.group(k)) for k in (1, 2, 3))
    except ValueError:
        raise ModelValidationError(f"built-in part {name!r}: bad dimensions") from None
    if min(a, b, c) <= 0:
        raise ModelValidationError(f"built-in part {name!r}: dimensions must be positive")
    corners = np.array([[x, y, z] for x in (-a / 2, a / 2) for y in (-b / 2, b / 2)
                        for z in (-c / 2, c / 2)])
    return Part3D(name, corners, np.zeros(3))


def mesh_part(path: str, *, name: str | None = None) -> Part3D:
    """A part from a mesh file (STL/OBJ/PLY) via trimesh; centre of mass from the volume.

    Raises
    ------
    MissingDependencyError
        Without trimesh (``pip install 'jostle[mesh]'``).
    ModelValidationError
        When the mesh is not watertight (its volume, hence its centre of mass, is undefined).
    """
    from jostle._optional import require

    trimesh = require("trimesh")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:
        raise ModelValidationError(f"{path}: cannot read the mesh: {exc}") from None
    if not mesh.is_watertight:
        raise ModelValidationError(f"{path}: the mesh is not watertight; expected a closed "
                                   "surface (its centre of mass comes from its volume)")
    return Part3D(name or str(path), np.asarray(mesh.vertices), np.asarray(mesh.center_mass))


@dataclass(frozen=True)
class StableFace:
    """A stable face of a 3-D part: outward normal ``down`` (part frame), height, probability."""

    pose: int
    down: tuple[float, float, float]
    height: float
    probability: float

    def to_dict(self) -> dict[str, Any]:
        """``{"pose", "down", "height", "probability"}`` (the 3-D form of the rest JSON)."""
        return {"pose": self.pose, "down": list(self.down), "height": self.height,
                "probability": self.probability}


@dataclass(frozen=True, eq=False)
class Resting3D:
    """Resting distribution of a 3-D part under one model."""

    part: Part3D
    faces: tuple[StableFace, ...]
    model: str
    accuracy: float = 0.0

    @property
    def probabilities(self) -> np.ndarray:
        """Probability of each stable face."""
        return np.array([f.probability for f in self.faces])

    def to_dict(self) -> dict[str, Any]:
        """``{"part", "model", "stable": [...]}`` with ``down`` vectors."""
        out: dict[str, Any] = {"part": self.part.name, "model": self.model,
                               "stable": [f.to_dict() for f in self.faces]}
        if self.accuracy:
            out["accuracy"] = self.accuracy
        return out


def _facets(part: Part3D) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Group hull triangles into coplanar facets: (facet of each triangle, normals, offsets)."""
    h = part._hull
    eq = h.equations
    scale = part.size
    key = np.round(np.column_stack([eq[:, :3], eq[:, 3] / scale]) * 1e8).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    nf = int(inv.max()) + 1
    normals = np.zeros((nf, 3))
    offsets = np.zeros(nf)
    normals[inv] = eq[:, :3]
    offsets[inv] = eq[:, 3]
    return inv, normals, offsets


def _solid_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Solid angles of triangles (a, b, c) seen from the origin (Van Oosterom & Strackee)."""
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb \
        + np.einsum("ij,ij->i", b, c) * la
    return 2.0 * np.arctan2(num, den)


def resting_distribution_3d(part: Part3D) -> Resting3D:
    """Solid-angle-and-toppling resting distribution of a 3-D part (exact).

    Examples
    --------
    >>> d = resting_distribution_3d(box_part("box-1x1x1"))
    >>> len(d.faces), [round(float(p), 12) for p in d.probabilities]
    (6, [0.166666666667, 0.166666666667, 0.166666666667, 0.166666666667, 0.166666666667, 0.166666666667])
    """
    h = part._hull
    c = np.asarray(part.com)
    tri_facet, normals, offsets = _facets(part)
    nf = len(normals)
    simp = h.simplices
    P = h.points - c
    omega = _solid_angle(P[simp[:, 0]], P[simp[:, 1]], P[simp[:, 2]])
    weight = np.bincount(tri_facet, weights=omega, minlength=nf)
    dist = -(normals @ c + offsets)           # height of the COM over each facet plane (> 0)
    foot = c[None, :] + dist[:, None] * normals
    # is the foot inside its facet?  inside some triangle of it (barycentric >= -tol)
    A, B, C = h.points[simp[:, 0]], h.points[simp[:, 1]], h.points[simp[:, 2]]
    f = foot[tri_facet]
    v0, v1, v2 = B - A, C - A, f - A
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    bv = (d11 * d20 - d01 * d21) / den
    bw = (d00 * d21 - d01 * d20) / den
    bu = 1 - bv - bw
    tol = 1e-12
    inside_tri = (bu >= -tol) & (bv >= -tol) & (bw >= -tol)
    stable = np.zeros(nf, dtype=bool)
    np.logical_or.at(stable, tri_facet, inside_tri)
    # outer edges of each facet and the facet across them
    neigh = h.neighbors
    target = np.arange(nf)
    for fi in np.flatnonzero(~stable):
        tris = np.flatnonzero(tri_facet == fi)
        verts = np.unique(simp[tris])
        g = h.points[verts].mean(axis=0)
        p = foot[fi]
        best_t, best = math.inf, -1
        for t in tris:
            for k in range(3):
                nb = neigh[t, k]
                if tri_facet[nb] == fi:
                    continue
                e = np.delete(simp[t], k)
                q1, q2 = h.points[e[0]], h.points[e[1]]
                # intersect the ray g + s (p - g) with the edge line, in the facet plane
                d = p - g
                m = np.column_stack([d, q1 - q2])
                sol, *_ = np.linalg.lstsq(m, q1 - g, rcond=None)
                s, w = sol
                if 0 <= w <= 1 and 1e-12 < s < best_t:
                    best_t, best = s, int(tri_facet[nb])
        if best < 0:
            raise ModelValidationError(f"part {part.name!r}: facet {fi} has no toppling edge")
        target[fi] = best
    sink = target.copy()
    for _ in range(nf + 1):
        nxt = target[sink]
        if (nxt == sink).all():
            break
        sink = nxt
    else:  # pragma: no cover - toppling lowers the centre of mass, so no cycle
        raise ModelValidationError(f"part {part.name!r}: toppling does not terminate")
    prob = np.bincount(sink, weights=weight, minlength=nf) / (4 * math.pi)
    ids = np.flatnonzero(stable & (prob > 0))
    order = ids[np.lexsort((normals[ids, 0], normals[ids, 1], normals[ids, 2]))]
    def vec(x: np.ndarray) -> tuple[float, float, float]:
        return (float(x[0]) + 0.0, float(x[1]) + 0.0, float(x[2]) + 0.0)

    faces = tuple(StableFace(i, vec(normals[k]), float(dist[k]),
                             float(prob[k])) for i, k in enumerate(order))
    return Resting3D(part, faces, "quasi-static (solid angle, toppling)")


def _fibonacci(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    r = np.sqrt(1 - z * z)
    phi = math.pi * (3 - math.sqrt(5)) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _descend(rel: np.ndarray, u: np.ndarray, step: float, n_iter: int) -> np.ndarray:
    for i in range(n_iter):
        v = rel[np.argmax(u @ rel.T, axis=1)]
        g = v - (np.einsum("ij,ij->i", v, u))[:, None] * u
        eta = step / (1 + i / 50)
        u = u - eta * g
        u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u


def descent_distribution_3d(part: Part3D, *, n: int = 4000, step: float = 0.05,
                            n_iter: int = 200) -> Resting3D:
    """Resting distribution by descent of the radius function on the sphere (lattice, stated accuracy).

    Each of ``n`` Fibonacci-lattice down directions follows projected subgradient steps of
    ``r(u)`` (step ``step/(1 + i/50)`` at iteration ``i``) and is assigned to the nearest stable
    facet normal.  ``accuracy`` is the fraction of directions whose facet changes when the steps
    are halved and doubled in number (the discretisation error of the descent), plus the
    lattice's ``1/sqrt(n)``.
    """
    d0 = resting_distribution_3d(part)
    normals = np.array([f.down for f in d0.faces])
    rel = part._hull.points[part._hull.vertices] - np.asarray(part.com)
    u0 = _fibonacci(n)
    ua = _descend(rel, u0, step, n_iter)
    ub = _descend(rel, u0, step / 2, 2 * n_iter)
    fa = np.argmax(ua @ normals.T, axis=1)
    fb = np.argmax(ub @ normals.T, axis=1)
    prob = np.bincount(fa, minlength=len(normals)) / n
    acc = float(np.mean(fa != fb) + 1 / math.sqrt(n))
    faces = tuple(StableFace(f.pose, f.down, f.height, float(prob[i]))
                  for i, f in enumerate(d0.faces))
    return Resting3D(part, faces, "quasi-static (descent on the sphere)", acc)


def compare_with_trimesh(part: Part3D) -> dict[str, Any]:
    """Our solid-angle model against ``trimesh.poses.compute_stable_poses`` on the same hull.

    Returns ``{"ours": [...], "trimesh": [...], "max_abs_diff": d}``, faces matched by normal.
    """
    from jostle._optional import require

    trimesh = require("trimesh")
    h = part._hull
    simp = h.simplices.copy()
    a, b, c = (h.points[simp[:, k]] for k in range(3))
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), h.equations[:, :3]) < 0
    simp[flip] = simp[flip][:, ::-1]
    mesh = trimesh.Trimesh(vertices=h.points, faces=simp, process=True)
    tr, probs = trimesh.poses.compute_stable_poses(mesh, center_mass=np.asarray(part.com))
    ours = resting_distribution_3d(part)
    normals = np.array([f.down for f in ours.faces])
    got = np.zeros(len(normals))
    unmatched = 0.0
    for T, p in zip(tr, probs):
        down = np.asarray(T)[:3, :3].T @ np.array([0.0, 0.0, -1.0])
        k = int(np.argmax(normals @ down))
        if normals[k] @ down > 1 - 1e-6:
            got[k] += p
        else:
            unmatched += float(p)
    return {"ours": ours.probabilities.tolist(), "trimesh": got.tolist(),
            "trimesh_unmatched": unmatched,
            "max_abs_diff": float(np.abs(got - ours.probabilities).max() + unmatched)}
