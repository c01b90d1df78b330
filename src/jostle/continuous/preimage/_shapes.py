"""Shared polygon helpers and outcome codes of the preimage wing (package-internal).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle._optional import require
from jostle.errors import ModelValidationError

__all__ = [
    "OUTCOMES",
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


