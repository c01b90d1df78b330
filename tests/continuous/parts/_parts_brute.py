"""Brute-force references for the parts tests: descent on a fine grid of directions."""

from __future__ import annotations

import numpy as np


def grid_descent(values: np.ndarray) -> np.ndarray:
    """For each grid index of a periodic sampled function, the index of the grid minimum that
    steepest discrete descent reaches (pointer jumping)."""
    n = len(values)
    idx = np.arange(n)
    nb = np.stack([(idx - 1) % n, idx, (idx + 1) % n])
    nxt = nb[np.argmin(values[nb], axis=0), idx]
    for _ in range(int(np.ceil(np.log2(n))) + 2):
        nxt = nxt[nxt]
    return nxt


def random_star(n: int, seed: int, *, jitter: float = 0.4) -> np.ndarray:
    """A random star-shaped (generally non-convex) polygon with ``n`` vertices."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = 1 + jitter * rng.random(n)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])
