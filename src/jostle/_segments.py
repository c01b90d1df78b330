"""Vectorised segment helpers shared by the layers (no jostle imports)."""

from __future__ import annotations

import numpy as np

__all__ = ["ranges"]


def ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated ``arange(lo[k], hi[k])``: (owner k of each element, element).

    Examples
    --------
    >>> owner, idx = ranges(np.array([2, 7]), np.array([4, 8]))
    >>> owner.tolist(), idx.tolist()
    ([0, 0, 1], [2, 3, 7])
    """
    lo = np.asarray(lo, dtype=np.int64)
    cnt = np.asarray(hi, dtype=np.int64) - lo
    owner = np.repeat(np.arange(len(lo)), cnt)
    start = np.cumsum(cnt) - cnt
    return owner, np.arange(int(cnt.sum()), dtype=np.int64) - np.repeat(start - lo, cnt)
