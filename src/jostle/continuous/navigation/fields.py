"""Fields on a world's raster: Khatib's potential, its local minima, a navigation function, directions.

- :func:`potential`: attractive ``ζ d_goal`` (the conic well, gradient magnitude ζ) plus repulsive
  ``½ η (1/ρ − 1/ρ0)²`` within ``ρ0`` of an obstacle (Khatib 1986), with ``d_goal`` and ``ρ``
  Euclidean distances between cell centres (``scipy.ndimage.distance_transform_edt``; the raster's
  outside counts as obstacle).
- :func:`descent_next`: lattice steepest descent: each cell's lowest 8-neighbour if it is strictly
  lower, else the cell itself (a local minimum: :func:`local_minima`).
- :func:`navigation_function`: the wavefront distance to the goal on the 8-connected free cells
  (diagonal steps cost √2 and may not cut an obstacle's corner), by Dijkstra
  (``scipy.sparse.csgraph``); it has no local minimum by construction (Latombe 1991, ch. 4).
- :func:`guaranteed_readings`: for the thesis's feedback loop, the reading cells at which moving
  along the navigation function's direction decreases it for every position consistent with the
  reading (within ``k_sigma`` sensing deviations) and every control error within ``k_sigma``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csgraph, csr_array

from jostle._validate import check_real
from jostle.continuous.navigation.world import GridWorld

__all__ = [
    "OFFSETS",
    "Fields",
    "descent_next",
    "direction_field",
    "fields",
    "guaranteed_readings",
    "local_minima",
    "navigation_function",
    "potential",
]

#: The 8 neighbour offsets (row, col), counter-clockwise from east.
OFFSETS: np.ndarray = np.array([(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)])


def potential(world: GridWorld, *, zeta: float = 1.0, eta: float = 20.0, rho0: float = 4.0
              ) -> np.ndarray:
    """Khatib's attractive + repulsive potential at each cell centre (``inf`` on obstacles)."""
    check_real("zeta", zeta, nonneg=True), check_real("eta", eta, nonneg=True)
    check_real("rho0", rho0, positive=True)
    d_goal = ndimage.distance_transform_edt(~world.goal)
    padded = np.pad(world.free, 1, constant_values=False)
    rho = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    with np.errstate(divide="ignore"):
        rep = np.where(rho < rho0, 0.5 * eta * (1.0 / np.maximum(rho, 1e-9) - 1.0 / rho0) ** 2, 0.0)
    u = zeta * d_goal + rep
    return np.where(world.free, u, np.inf)


def _neighbour_values(field: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``(8, H, W)``: the field at each neighbour, ``inf`` outside or at an obstacle or a cut corner."""
    h, w = field.shape
    pad = np.pad(np.where(free, field, np.inf), 1, constant_values=np.inf)
    fpad = np.pad(free, 1, constant_values=False)
    out = np.empty((8, h, w))
    for k, (dr, dc) in enumerate(OFFSETS):
        v = pad[1 + dr:1 + dr + h, 1 + dc:1 + dc + w].copy()
        if dr and dc:  # a diagonal step must not cut an obstacle's corner
            ok = fpad[1 + dr:1 + dr + h, 1:1 + w] & fpad[1:1 + h, 1 + dc:1 + dc + w]
            v[~ok] = np.inf
        out[k] = v
    return out


def descent_next(world: GridWorld, field: np.ndarray) -> np.ndarray:
    """Flat index of each cell's lowest 8-neighbour when strictly lower, else of the cell itself."""
    h, w = world.shape
    nb = _neighbour_values(field, world.free)
    k = np.argmin(nb, axis=0)
    best = np.take_along_axis(nb, k[None], axis=0)[0]
    rr, cc = np.mgrid[0:h, 0:w]
    nr, nc = rr + OFFSETS[k, 0], cc + OFFSETS[k, 1]
    move = (best < field) & world.free & ~world.goal
    return np.where(move, nr * w + nc, rr * w + cc).ravel()


def local_minima(world: GridWorld, field: np.ndarray) -> np.ndarray:
    """Free non-goal cells where lattice descent stops (no strictly lower free neighbour)."""
    nxt = descent_next(world, field).reshape(world.shape)
    idx = np.arange(world.free.size).reshape(world.shape)
    return (nxt == idx) & world.free & ~world.goal


def navigation_function(world: GridWorld) -> np.ndarray:
    """Octile wavefront distance to the goal over free cells (``inf`` where unreachable)."""
    h, w = world.shape
    idx = np.arange(h * w).reshape(h, w)
    nb_ok = np.isfinite(_neighbour_values(np.zeros((h, w)), world.free)) & world.free[None]
    rows, cols, wts = [], [], []
    for k, (dr, dc) in enumerate(OFFSETS):
        src = idx[nb_ok[k]]
        rows.append(src)
        cols.append(src + dr * w + dc)
        wts.append(np.full(src.size, np.sqrt(2.0) if dr and dc else 1.0))
    g = csr_array((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w))
    goals = idx[world.goal]
    # distances from every goal cell at once: a super-source by min over the goal rows
    d = csgraph.dijkstra(g, directed=False, indices=goals, min_only=True)
    return np.where(world.free, np.asarray(d).reshape(h, w), np.inf)


def direction_field(world: GridWorld, field: np.ndarray) -> np.ndarray:
    """``-∇field`` ``(dr, dc)`` by finite differences over free neighbours, ``(2, H, W)``.

    Central differences where both neighbours along an axis are free, one-sided where one is,
    zero where neither is; its length is the field's slope (obstacles contribute through the
    repulsive term, not through made-up values inside them).
    """
    f = np.pad(np.where(world.free & np.isfinite(field), field, np.nan), 1, constant_values=np.nan)
    out = np.zeros((2, *field.shape))
    centre = f[1:-1, 1:-1]
    for axis, (fwd, bwd) in enumerate(((f[2:, 1:-1], f[:-2, 1:-1]), (f[1:-1, 2:], f[1:-1, :-2]))):
        d_f = fwd - centre
        d_b = centre - bwd
        both = np.isfinite(d_f) & np.isfinite(d_b)
        g = np.where(both, 0.5 * (np.where(both, d_f, 0) + np.where(both, d_b, 0)),
                     np.where(np.isfinite(d_f), d_f, np.where(np.isfinite(d_b), d_b, 0.0)))
        out[axis] = -g
    return np.where(world.free[None], out, 0.0)


def guaranteed_readings(world: GridWorld, nav: np.ndarray, *, sigma_sense: float, sigma_ctrl: float,
                        step: float, k_sigma: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Reading cells whose commanded motion decreases ``nav`` for every consistent true cell.

    The command at reading cell ``r`` is a step of length ``step`` from the robot toward the centre
    of ``r``'s best navigation-function neighbour, i.e. along the unit vector ``θ_r`` between the two
    centres.  ``r`` guarantees progress when, for every free cell ``c`` whose centre lies within
    ``k_sigma·sigma_sense + √2/2`` of ``r``'s centre and each executed direction ``θ_r`` rotated by
    ``-k_sigma·sigma_ctrl, 0, +k_sigma·sigma_ctrl``, the step from ``c``'s centre lands in a free
    cell with a smaller navigation value (ours: the 3-sigma bounds of thesis §5.2, on a raster).

    Returns ``(guaranteed, theta)`` with ``theta`` the commanded unit vectors, ``(2, H, W)``.
    """
    h, w = world.shape
    nxt = descent_next(world, nav).reshape(h, w)
    rr, cc = np.mgrid[0:h, 0:w]
    theta = np.stack([nxt // w - rr, nxt % w - cc]).astype(np.float64)
    norm = np.hypot(theta[0], theta[1])
    theta = np.where(norm > 0, theta / np.where(norm > 0, norm, 1.0), 0.0)
    radius = k_sigma * sigma_sense + np.sqrt(0.5)
    reach = int(np.ceil(radius))
    ok = world.free & ~world.goal & (norm > 0) & np.isfinite(nav)
    navp = np.pad(np.where(np.isfinite(nav), nav, np.inf), reach + 1, constant_values=np.inf)
    freep = np.pad(world.free, reach + 1, constant_values=False)
    rot = k_sigma * sigma_ctrl
    angles = (0.0, -rot, rot) if rot > 0 else (0.0,)
    for dr in range(-reach, reach + 1):
        for dc in range(-reach, reach + 1):
            if dr * dr + dc * dc > radius * radius:
                continue
            cr, ccol = rr + dr, cc + dc  # a consistent true cell
            inside = (cr >= 0) & (cr < h) & (ccol >= 0) & (ccol < w)
            cfree = freep[cr + reach + 1, ccol + reach + 1] & inside
            here = navp[cr + reach + 1, ccol + reach + 1]
            for a in angles:
                ca, sa = np.cos(a), np.sin(a)
                tr = theta[0] * ca - theta[1] * sa
                tc = theta[0] * sa + theta[1] * ca
                er = np.floor(cr + 0.5 + step * tr).astype(np.int64)
                ec = np.floor(ccol + 0.5 + step * tc).astype(np.int64)
                er_c = np.clip(er + reach + 1, 0, navp.shape[0] - 1)
                ec_c = np.clip(ec + reach + 1, 0, navp.shape[1] - 1)
                progress = freep[er_c, ec_c] & (navp[er_c, ec_c] < here)
                ok &= ~cfree | progress
    return ok, theta


@dataclass(frozen=True, eq=False)
class Fields:
    """The fields every strategy reads, computed once per world (see :func:`fields`)."""

    potential: np.ndarray
    potential_next: np.ndarray
    potential_dir: np.ndarray
    navigation: np.ndarray
    navigation_next: np.ndarray
    minima: np.ndarray


def fields(world: GridWorld, *, zeta: float = 1.0, eta: float = 20.0, rho0: float = 4.0) -> Fields:
    """Potential, its descent table, direction field and local minima; navigation function and table."""
    check_real("zeta", zeta, nonneg=True), check_real("eta", eta, nonneg=True)
    check_real("rho0", rho0, positive=True)
    u = potential(world, zeta=zeta, eta=eta, rho0=rho0)
    nav = navigation_function(world)
    out = Fields(potential=u, potential_next=descent_next(world, u),
                 potential_dir=direction_field(world, u), navigation=nav,
                 navigation_next=descent_next(world, nav), minima=local_minima(world, u))
    for a in (out.potential, out.potential_next, out.potential_dir, out.navigation,
              out.navigation_next, out.minima):
        a.setflags(write=False)
    return out
