"""World files for the navigation wing: Moving AI maps, NPY and PNG rasters, ``jostle-world/1`` polygons.

- Moving AI grid maps (``.map``; Sturtevant 2012): ``type octile`` / ``height H`` / ``width W`` /
  ``map`` then H rows of W characters; ``.``, ``G`` and ``S`` are free, ``@``, ``O``, ``T`` and
  ``W`` are not (trees and water count as blocked).  Maps carry no start or goal: give them with
  ``start``/``goal`` (the CLI's ``--start R C --goal R C``).
- ``.npy``: a 2-D array, non-zero = obstacle; ``.png``: dark pixels (luminance < 0.5) = obstacle
  (read with matplotlib).
- ``jostle-world/1`` (TOML or JSON): ``bounds = [xmin, ymin, xmax, ymax]``, ``resolution`` (cell
  side), ``obstacles = [[[x, y], ...], ...]``, ``start = [x, y]``, ``goal = {center = [x, y],
  radius = r}``; y points up, rasterised at cell centres by the even-odd rule.

Every reader caps the file size and reads regular files only; errors are one line
(:class:`~jostle.errors.ModelValidationError`).
"""

from __future__ import annotations

import json
import math
import os
import stat
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from jostle.continuous.navigation.world import MAX_CELLS, GridWorld, builtin_world, rasterize_polygons
from jostle.errors import ModelValidationError, ParameterError, TaskFileError
from jostle.io._toml import loads_toml

__all__ = ["MAX_WORLD_BYTES", "load_world", "parse_moving_ai", "world_from_dict"]

#: Largest world file read (bytes).
MAX_WORLD_BYTES: int = 64 * 1024 * 1024

_FREE = set(".GS")
_BLOCKED = set("@OTW")


def _read(path: Path) -> bytes:
    try:
        st = os.stat(path)
    except OSError as exc:
        raise ModelValidationError(f"world file {str(path)[:200]!r}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ModelValidationError(f"world file {str(path)[:200]!r}: not a regular file")
    if st.st_size > MAX_WORLD_BYTES:
        raise ModelValidationError(f"world file {str(path)[:200]!r}: {st.st_size} bytes exceed "
                                   f"the limit {MAX_WORLD_BYTES}")
    with open(path, "rb") as fh:
        return fh.read(MAX_WORLD_BYTES + 1)


def _goal_mask(shape: tuple[int, int], goal: Sequence[float], radius: float, *, centre: bool = False
               ) -> np.ndarray:
    """Cells within ``radius`` of a goal cell ``(row, col)`` (or, ``centre=True``, of a point)."""
    rr, cc = np.mgrid[0:shape[0], 0:shape[1]]
    off = 0.5 if centre else 0.0
    return (rr + off - goal[0]) ** 2 + (cc + off - goal[1]) ** 2 <= max(radius, 0.5) ** 2


def _world(name: str, free: np.ndarray, start: Sequence[float] | None, goal: Sequence[float] | None,
           radius: float) -> GridWorld:
    if start is None or goal is None:
        raise ModelValidationError(f"world {name!r}: the file gives no start or goal; pass "
                                   "--start ROW COL --goal ROW COL")
    return GridWorld(name, free, _goal_mask(free.shape, goal, radius),
                     (float(start[0]) + 0.5, float(start[1]) + 0.5))


def parse_moving_ai(text: str, *, name: str = "map", start: Sequence[float] | None = None,
                    goal: Sequence[float] | None = None, goal_radius: float = 1.0) -> GridWorld:
    """Parse a Moving AI ``.map`` file's text (start and goal as ``(row, col)`` cells).

    Examples
    --------
    >>> w = parse_moving_ai("type octile\\nheight 2\\nwidth 3\\nmap\\n..@\\n...\\n",
    ...                     start=(1, 0), goal=(0, 1))
    >>> w.shape, int(w.free.sum())
    ((2, 3), 5)
    """
    lines = text.splitlines()
    head: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) != 2:
            raise ModelValidationError(f"map {name!r}, line {i + 1}: expected 'key value' before 'map'")
        head[parts[0].lower()] = parts[1]
        i += 1
    if i == len(lines):
        raise ModelValidationError(f"map {name!r}: no 'map' line")
    try:
        h, w = int(head["height"]), int(head["width"])
    except (KeyError, ValueError):
        raise ModelValidationError(f"map {name!r}: expected integer 'height' and 'width' lines") from None
    if not (1 <= h <= 100_000 and 1 <= w <= 100_000) or h * w > MAX_CELLS:
        raise ModelValidationError(f"map {name!r}: {h}x{w} is outside 1..100000 a side or over "
                                   f"{MAX_CELLS} cells")
    rows = lines[i + 1:i + 1 + h]
    if len(rows) != h:
        raise ModelValidationError(f"map {name!r}: expected {h} rows after 'map', found {len(rows)}")
    free = np.zeros((h, w), dtype=bool)
    for r, row in enumerate(rows):
        row = row.rstrip("\r\n")
        if len(row) != w:
            raise ModelValidationError(
                f"map {name!r}, row {r + 1}: expected {w} characters, found {len(row)}")
        bad = set(row) - _FREE - _BLOCKED
        if bad:
            raise ModelValidationError(f"map {name!r}, row {r + 1}: unknown terrain {sorted(bad)[0]!r}")
        free[r] = np.frombuffer(row.encode("ascii"), dtype=np.uint8) == ord(".")
        free[r] |= np.isin(np.frombuffer(row.encode("ascii"), dtype=np.uint8), [ord("G"), ord("S")])
    return _world(name, free, start, goal, goal_radius)


def world_from_dict(data: dict[str, Any], *, name: str = "world") -> GridWorld:
    """A ``jostle-world/1`` dictionary as a raster world."""
    if data.get("format") != "jostle-world/1":
        raise ModelValidationError(f"world {name!r}: expected format = \"jostle-world/1\"")
    nm = str(data.get("name", name))[:200]
    try:
        x0, y0, x1, y1 = (float(v) for v in data["bounds"])
        res = float(data.get("resolution", 1.0))
        sx, sy = (float(v) for v in data["start"])
        gx, gy = (float(v) for v in data["goal"]["center"])
        gr = float(data["goal"].get("radius", res))
    except (KeyError, TypeError, ValueError):
        raise ModelValidationError(f"world {nm!r}: expected bounds [xmin, ymin, xmax, ymax], "
                                   "start [x, y] and goal {center = [x, y], radius = r}") from None
    vals = (x0, y0, x1, y1, res, sx, sy, gx, gy, gr)
    if not all(math.isfinite(v) for v in vals) or x1 <= x0 or y1 <= y0 or res <= 0 or gr <= 0:
        raise ModelValidationError(f"world {nm!r}: bounds, resolution and radius must be finite, "
                                   "with xmin < xmax, ymin < ymax, resolution > 0, radius > 0")
    w = round((x1 - x0) / res)
    h = round((y1 - y0) / res)
    if w < 2 or h < 2 or w * h > MAX_CELLS:
        raise ModelValidationError(f"world {nm!r}: {h}x{w} cells is outside 2..{MAX_CELLS}")
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise ModelValidationError(f"world {nm!r}: obstacles must be a list of vertex lists")
    blocked = rasterize_polygons((h, w), obstacles, bounds=(x0, y0, x1, y1))
    def cell(x: float, y: float) -> tuple[float, float]:
        return ((y1 - y) / res, (x - x0) / res)
    start = cell(sx, sy)
    gc = cell(gx, gy)
    goal = _goal_mask((h, w), gc, gr / res, centre=True)
    return GridWorld(nm, ~blocked, goal, start, res)


def load_world(spec: str | os.PathLike[str], *, start: Sequence[float] | None = None,
               goal: Sequence[float] | None = None, goal_radius: float = 1.0) -> GridWorld:
    """A built-in world by name, or a world file by path (``.map``, ``.npy``, ``.png``, ``.toml``, ``.json``).

    ``start``/``goal`` (cells ``(row, col)``) override or supply the file's; ``goal_radius`` in cells.
    """
    text = os.fspath(spec)
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix not in (".map", ".npy", ".png", ".toml", ".json"):
        world = builtin_world(text)
    elif suffix == ".map":
        raw = _read(path)
        try:
            world = parse_moving_ai(raw.decode("ascii"), name=path.stem, start=start, goal=goal,
                                    goal_radius=goal_radius)
        except UnicodeDecodeError:
            raise ModelValidationError(f"map {path.name!r}: not ASCII text") from None
        start = goal = None
    elif suffix == ".npy":
        import io

        raw = _read(path)
        try:
            arr = np.load(io.BytesIO(raw), allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise ModelValidationError(f"world file {path.name!r}: not a NumPy array ({exc})"[:300]) from None
        if arr.ndim != 2 or arr.dtype.kind not in "biuf":
            raise ModelValidationError(f"world file {path.name!r}: expected a 2-D numeric array")
        world = _world(path.stem, ~(np.asarray(arr) != 0), start, goal, goal_radius)
        start = goal = None
    elif suffix == ".png":
        from jostle._optional import require

        require("matplotlib")
        import io

        import matplotlib.image as mpimg

        raw = _read(path)
        try:
            img = mpimg.imread(io.BytesIO(raw), format="png")
        except (ValueError, OSError, SyntaxError) as exc:
            raise ModelValidationError(f"world file {path.name!r}: not a PNG image ({exc})"[:300]) from None
        lum = img[..., :3].mean(axis=-1) if img.ndim == 3 else img
        world = _world(path.stem, lum >= 0.5, start, goal, goal_radius)
        start = goal = None
    else:
        raw = _read(path)
        try:
            data = (loads_toml(raw.decode("utf-8"), "") if suffix == ".toml"
                    else json.loads(raw))
        except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError, ValueError,
                TaskFileError) as exc:
            raise ModelValidationError(f"world file {path.name!r}: {exc}"[:300]) from None
        if not isinstance(data, dict):
            raise ModelValidationError(f"world file {path.name!r}: expected a table at the top level")
        world = world_from_dict(data, name=path.stem)
    if start is not None:
        world = world.with_start((float(start[0]) + 0.5, float(start[1]) + 0.5))
    if goal is not None:
        world = world.with_goal_cells([(float(goal[0]), float(goal[1]))], radius=goal_radius)
    if not isinstance(world, GridWorld):
        raise ParameterError("internal: a world loader returned no GridWorld")
    return world
