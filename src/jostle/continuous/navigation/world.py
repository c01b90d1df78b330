"""Planar workspaces for a mobile robot: occupancy rasters, polygon worlds and the built-ins.

A :class:`GridWorld` is the ground truth of a workspace: a raster of square cells (``cell`` world
units each) that are free or occupied, a goal region (a mask of free cells) and a start point.  The
robot itself moves in the plane (:mod:`jostle.continuous.navigation.sim`); a point is free when its
raster cell is, and the raster's outside is an obstacle.  Polygon worlds are rasterised by the
even-odd rule at cell centres.

Built-ins (ours, drawn after the obstacle shapes the potential-field literature uses): ``u-trap``
(a U open away from the goal with the start inside), ``box-canyon`` (a box with a narrow mouth
facing away from the goal), ``comb`` (a wall with many teeth: a local minimum between each pair),
``narrow-passage`` (two rooms joined by a narrow gap off the straight line), ``random-polygons-SEED``
and ``maze-WxH-SEED``.  ``u-trap``, ``box-canyon``, ``comb`` and ``narrow-passage`` take an optional
size suffix, ``u-trap-128`` (default 64 cells a side).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import as_generator
from jostle._validate import check_real
from jostle.errors import ModelValidationError, ParameterError, StateLimitError

__all__ = ["BUILTIN_WORLDS", "MAX_CELLS", "GridWorld", "builtin_world", "rasterize_polygons"]

#: The largest raster accepted (cells), about 200 MB of analysis tables at most.
MAX_CELLS: int = 4096 * 4096

#: Names of the built-in worlds (``SEED``, ``W``, ``H`` and the size suffix are integers).
BUILTIN_WORLDS: tuple[str, ...] = ("u-trap", "box-canyon", "comb", "narrow-passage",
                                   "random-polygons-SEED", "maze-WxH-SEED")


@dataclass(frozen=True, eq=False)
class GridWorld:
    """An occupancy raster with a goal region and a start point.

    Parameters
    ----------
    name : str
    free : ndarray of bool, shape (H, W)
        True where the cell is free; row 0 is the top (y grows downwards, as in image and map
        files).
    goal : ndarray of bool, shape (H, W)
        The goal cells (free, at least one).
    start : (float, float)
        Start point ``(row, col)`` in cell units (cell ``(i, j)`` covers ``[i, i+1) x [j, j+1)``);
        its cell must be free.
    cell : float
        Side of a cell in world units (for reporting lengths; the dynamics work in cells).
    """

    name: str
    free: np.ndarray
    goal: np.ndarray
    start: tuple[float, float]
    cell: float = 1.0

    def __post_init__(self) -> None:
        free = np.array(self.free, dtype=bool, copy=True)
        goal = np.array(self.goal, dtype=bool, copy=True)
        if free.ndim != 2 or free.shape[0] < 2 or free.shape[1] < 2:
            raise ModelValidationError(f"world {self.name!r}: the raster must be 2-D, at least 2x2; "
                                       f"got shape {free.shape}")
        if free.size > MAX_CELLS:
            raise StateLimitError(f"world {self.name!r}: {free.size} cells exceed the limit "
                                  f"{MAX_CELLS} (about {free.size * 64 / 1e9:.1f} GB of tables)")
        if goal.shape != free.shape:
            raise ModelValidationError(f"world {self.name!r}: goal mask {goal.shape} differs from "
                                       f"the raster {free.shape}")
        goal &= free
        if not goal.any():
            raise ModelValidationError(f"world {self.name!r}: the goal region has no free cell")
        r, c = (check_real("start row", self.start[0]), check_real("start col", self.start[1]))
        i, j = int(np.floor(r)), int(np.floor(c))
        if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]) or not free[i, j]:
            raise ModelValidationError(f"world {self.name!r}: start ({r:g}, {c:g}) is not in a free cell")
        check_real("cell", self.cell, positive=True)
        free.setflags(write=False)
        goal.setflags(write=False)
        object.__setattr__(self, "free", free)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "start", (r, c))

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.free.shape[0]), int(self.free.shape[1]))

    @property
    def start_cell(self) -> tuple[int, int]:
        """The cell holding the start point."""
        return (int(np.floor(self.start[0])), int(np.floor(self.start[1])))

    def with_start(self, start: Sequence[float]) -> GridWorld:
        """The same world from another start point."""
        return GridWorld(self.name, self.free, self.goal, (float(start[0]), float(start[1])), self.cell)

    def with_goal_cells(self, cells: Sequence[Sequence[float]], radius: float = 0.0) -> GridWorld:
        """The same world with the goal made of the free cells within ``radius`` of ``cells``."""
        h, w = self.shape
        rr, cc = np.mgrid[0:h, 0:w]
        goal = np.zeros((h, w), dtype=bool)
        for r, c in cells:
            goal |= (rr - r) ** 2 + (cc - c) ** 2 <= radius**2
        return GridWorld(self.name, self.free, goal & self.free, self.start, self.cell)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the raster itself is not included)."""
        return {"name": self.name, "shape": list(self.shape), "free_cells": int(self.free.sum()),
                "goal_cells": int(self.goal.sum()), "start": list(self.start), "cell": self.cell}


def rasterize_polygons(shape: tuple[int, int], polygons: Sequence[Any], *,
                       bounds: tuple[float, float, float, float] | None = None) -> np.ndarray:
    """Cells whose centres lie inside any polygon (even-odd rule), as a bool raster ``(H, W)``.

    ``polygons`` hold ``(x, y)`` vertices; with ``bounds = (xmin, ymin, xmax, ymax)`` the raster
    covers those bounds with ``y`` up (row 0 at ``ymax``); without, vertices are ``(col, row)``.
    """
    h, w = shape
    if bounds is None:
        xs = np.arange(w) + 0.5
        ys = np.arange(h) + 0.5
    else:
        x0, y0, x1, y1 = bounds
        xs = x0 + (np.arange(w) + 0.5) * (x1 - x0) / w
        ys = y1 - (np.arange(h) + 0.5) * (y1 - y0) / h
    px, py = np.meshgrid(xs, ys)
    inside = np.zeros((h, w), dtype=bool)
    for poly in polygons:
        v = np.asarray(poly, dtype=np.float64)
        if v.ndim != 2 or v.shape[0] < 3 or v.shape[1] != 2 or not np.all(np.isfinite(v)):
            raise ModelValidationError(f"obstacle polygon {poly!r}: expected >= 3 finite (x, y) vertices")
        odd = np.zeros((h, w), dtype=bool)
        xa, ya = v[:, 0], v[:, 1]
        xb, yb = np.roll(xa, -1), np.roll(ya, -1)
        for k in range(v.shape[0]):
            if ya[k] == yb[k]:
                continue
            crosses = (ya[k] > py) != (yb[k] > py)
            xint = xa[k] + (py - ya[k]) * (xb[k] - xa[k]) / (yb[k] - ya[k])
            odd ^= crosses & (px < xint)
        inside |= odd
    return inside


def _box(free: np.ndarray, r0: int, r1: int, c0: int, c1: int) -> None:
    free[max(r0, 0):max(r1, 0), max(c0, 0):max(c1, 0)] = False


def _disk_goal(shape: tuple[int, int], r: float, c: float, radius: float) -> np.ndarray:
    rr, cc = np.mgrid[0:shape[0], 0:shape[1]]
    return (rr + 0.5 - r) ** 2 + (cc + 0.5 - c) ** 2 <= radius**2


def _u_trap(n: int) -> GridWorld:
    free = np.ones((n, n), dtype=bool)
    s = n / 64
    t = max(1, round(2 * s))
    top, bottom, left, right = round(24 * s), round(30 * s), round(26 * s), round(39 * s)
    _box(free, top, top + t, left, right)                 # the U's closed side faces the goal
    _box(free, top, bottom, left, left + t)
    _box(free, top, bottom, right - t, right)
    goal = _disk_goal((n, n), 10 * s, n / 2, max(1.5, 2.5 * s))
    return GridWorld("u-trap" if n == 64 else f"u-trap-{n}", free, goal,
                     (round(27 * s) + 0.5, n // 2 + 0.5))


def _box_canyon(n: int) -> GridWorld:
    free = np.ones((n, n), dtype=bool)
    s = n / 64
    t = max(1, round(2 * s))
    top, bottom, left, right = round(20 * s), round(50 * s), round(16 * s), round(48 * s)
    mouth = max(2, round(3 * s))
    _box(free, top, top + t, left, right)
    _box(free, top, bottom, left, left + t)
    _box(free, top, bottom, right - t, right)
    mid = n // 2
    _box(free, bottom - t, bottom, left, mid - mouth)     # a floor with a narrow mouth
    _box(free, bottom - t, bottom, mid + mouth, right)
    goal = _disk_goal((n, n), 7 * s, n / 2, max(1.5, 2.5 * s))
    return GridWorld("box-canyon" if n == 64 else f"box-canyon-{n}", free, goal,
                     (35 * s + 0.5, n / 2 + 0.5))


def _comb(n: int) -> GridWorld:
    free = np.ones((n, n), dtype=bool)
    s = n / 64
    t = max(1, round(2 * s))
    wall = round(20 * s)
    _box(free, wall, wall + t, round(4 * s), n - round(4 * s))
    pitch = max(3 * t, round(8 * s))
    for c in range(round(4 * s), n - round(4 * s) + 1, pitch):
        _box(free, wall, round(36 * s), c, c + t)        # teeth hanging away from the goal
    goal = _disk_goal((n, n), 6 * s, n / 2, max(1.5, 2.5 * s))
    start_c = round(4 * s) + pitch * ((n // 2 - round(4 * s)) // pitch) + pitch / 2 + t / 2
    return GridWorld("comb" if n == 64 else f"comb-{n}", free, goal, (28 * s + 0.5, start_c))


def _narrow(n: int) -> GridWorld:
    free = np.ones((n, n), dtype=bool)
    s = n / 64
    t = max(1, round(2 * s))
    mid = n // 2
    gap = max(2, round(2 * s))
    _box(free, 0, n, mid - t // 2, mid - t // 2 + t)     # a wall between two rooms...
    g0 = round(10 * s)
    free[g0:g0 + gap, mid - t // 2:mid - t // 2 + t] = True  # ...with a narrow gap near the top
    goal = _disk_goal((n, n), 50 * s, 54 * s, max(1.5, 2.5 * s))
    return GridWorld("narrow-passage" if n == 64 else f"narrow-passage-{n}", free, goal,
                     (50 * s + 0.5, 10 * s + 0.5))


def _reachable(free: np.ndarray, a: tuple[int, int]) -> np.ndarray:
    from scipy import ndimage

    lab, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    return lab == lab[a]


def _random_polygons(seed: int, n: int = 64) -> GridWorld:
    gen = as_generator(seed)
    for _ in range(100):
        polys = []
        for _k in range(int(gen.integers(8, 16))):
            cx, cy = gen.uniform(4, n - 4, size=2)
            m = int(gen.integers(3, 7))
            ang = np.sort(gen.uniform(0, 2 * np.pi, m))
            rad = gen.uniform(2, 8, m)
            polys.append(np.c_[cx + rad * np.cos(ang), cy + rad * np.sin(ang)])
        free = ~rasterize_polygons((n, n), polys)
        start, goalc = (n - 5, 4), (4, n - 5)
        if free[start] and free[goalc] and _reachable(free, start)[goalc]:
            goal = _disk_goal((n, n), goalc[0] + 0.5, goalc[1] + 0.5, 2.0) & free
            return GridWorld(f"random-polygons-{seed}", free, goal, (start[0] + 0.5, start[1] + 0.5))
    raise ModelValidationError(f"random-polygons-{seed}: no connected draw in 100 tries")


def _maze(wc: int, hc: int, seed: int) -> GridWorld:
    if not (1 <= wc <= 200 and 1 <= hc <= 200):
        raise ParameterError(f"maze-{wc}x{hc}: expected 1..200 maze cells a side")
    gen = as_generator(seed)
    k = 4  # raster cells per maze cell: 3 free + 1 wall
    free = np.zeros((hc * k + 1, wc * k + 1), dtype=bool)
    seen = np.zeros((hc, wc), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    free[1:k, 1:k] = True
    while stack:  # randomized depth-first search: a perfect maze
        r, c = stack[-1]
        nbrs = [(r + dr, c + dc) for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
                if 0 <= r + dr < hc and 0 <= c + dc < wc and not seen[r + dr, c + dc]]
        if not nbrs:
            stack.pop()
            continue
        nr, nc = nbrs[int(gen.integers(len(nbrs)))]
        seen[nr, nc] = True
        free[nr * k + 1:nr * k + k, nc * k + 1:nc * k + k] = True
        r0, r1 = sorted((r, nr))
        c0, c1 = sorted((c, nc))
        free[r0 * k + 1:r1 * k + k, c0 * k + 1:c1 * k + k] = True
        stack.append((nr, nc))
    goal = np.zeros_like(free)
    goal[(hc - 1) * k + 1:hc * k, (wc - 1) * k + 1:wc * k] = True
    return GridWorld(f"maze-{wc}x{hc}-{seed}", free, goal, (2.5, 2.5))


_SIZED = {"u-trap": _u_trap, "box-canyon": _box_canyon, "comb": _comb, "narrow-passage": _narrow}


def builtin_world(name: str) -> GridWorld:
    """A built-in world by name (see :data:`BUILTIN_WORLDS`).

    Examples
    --------
    >>> w = builtin_world("u-trap")
    >>> w.shape, w.start_cell
    ((64, 64), (27, 32))
    """
    if not isinstance(name, str) or len(name) > 64:
        raise ParameterError(f"world={str(name)[:64]!r}: expected a built-in name or a world file")
    m = re.fullmatch(r"(u-trap|box-canyon|comb|narrow-passage)(?:-(\d{1,4}))?", name)
    if m:
        n = 64 if m.group(2) is None else int(m.group(2))
        if not 16 <= n <= 4096:
            raise ParameterError(f"world {name!r}: expected a size in 16..4096")
        return _SIZED[m.group(1)](n)
    m = re.fullmatch(r"random-polygons-(\d{1,9})", name)
    if m:
        return _random_polygons(int(m.group(1)))
    m = re.fullmatch(r"maze-(\d{1,3})x(\d{1,3})-(\d{1,9})", name)
    if m:
        return _maze(int(m.group(1)), int(m.group(2)), int(m.group(3)))
    raise ParameterError(f"world={name!r}: expected one of {', '.join(BUILTIN_WORLDS)} "
                         "(or a .map, .npy, .png, .toml or .json world file)")
