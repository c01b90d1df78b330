"""The navigation strategies' batched step function for :mod:`jostle.mc` (the robot in the plane).

State: ``(row, col, walk_left)`` float arrays over episodes.  Positions are continuous; the
lattice strategies (``gradient``, ``navfn`` and ``rpp``'s descent) move from cell centre to cell
centre.  Vectorised over episodes: one step of 10^6 robots is a handful of array operations.
"""

from __future__ import annotations

import numpy as np

from jostle.continuous.navigation.model import NavParams

__all__ = ["nav_init", "nav_step", "sample_paths"]

State = tuple[np.ndarray, ...]


def nav_init(params: NavParams, n: int, rng: np.random.Generator) -> State:
    """Every episode starts at the world's start point, descending (no walk in progress)."""
    r, c = params.world.start
    return (np.full(n, r), np.full(n, c), np.zeros(n))


def _cells(params: NavParams, r: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    h, w = params.world.shape
    i = np.floor(r).astype(np.int64)
    j = np.floor(c).astype(np.int64)
    inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
    return np.clip(i, 0, h - 1), np.clip(j, 0, w - 1), inside


def _move(params: NavParams, r: np.ndarray, c: np.ndarray, dr: np.ndarray, dc: np.ndarray,
          sel: np.ndarray) -> None:
    """Move the selected robots by ``step`` along the unit vectors ``(dr, dc)`` where the end is free."""
    er = r[sel] + params.step * dr
    ec = c[sel] + params.step * dc
    i, j, inside = _cells(params, er, ec)
    ok = inside & params.world.free[i, j]
    idx = np.nonzero(sel)[0][ok]
    r[idx] = er[ok]
    c[idx] = ec[ok]


def _lattice(params: NavParams, table: np.ndarray, r: np.ndarray, c: np.ndarray, sel: np.ndarray
             ) -> np.ndarray:
    """Move the selected robots to the centre of their cell's table entry; True where it moved."""
    w = params.world.shape[1]
    i, j, _ = _cells(params, r[sel], c[sel])
    here = i * w + j
    nxt = table[here]
    idx = np.nonzero(sel)[0]
    r[idx] = nxt // w + 0.5
    c[idx] = nxt % w + 0.5
    moved = np.zeros(r.shape[0], dtype=bool)
    moved[idx] = nxt != here
    return moved


def _unit(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    a = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.sin(a), np.cos(a)


def nav_step(params: NavParams, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    """One step of the strategy for every episode; done where the robot is in the goal region."""
    r, c, walk = (a.copy() for a in state)
    n = r.shape[0]
    s = params.strategy
    every = np.ones(n, dtype=bool)
    if s == "gradient":
        _lattice(params, params.fields.potential_next, r, c, every)
    elif s == "navfn":
        _lattice(params, params.fields.navigation_next, r, c, every)
    elif s == "noise":
        i, j, _ = _cells(params, r, c)
        d = params.fields.potential_dir[:, i, j] + params.eta * rng.standard_normal((2, n))
        norm = np.hypot(d[0], d[1])
        ok = norm > 0
        _move(params, r, c, d[0][ok] / norm[ok], d[1][ok] / norm[ok], ok)
    elif s == "rpp":
        descending = walk <= 0
        moved = _lattice(params, params.fields.potential_next, r, c, descending)
        start_walk = descending & ~moved
        walking = (walk > 0) | start_walk
        walk[start_walk] = params.walk
        dr, dc = _unit(rng, int(walking.sum()))
        _move(params, r, c, dr, dc, walking)
        walk[walking] -= 1
    else:  # feedback
        _h, _w = params.world.shape
        sr = r + params.sigma_sense * rng.standard_normal(n)
        sc = c + params.sigma_sense * rng.standard_normal(n)
        i, j, inside = _cells(params, sr, sc)
        guided = inside & params.guaranteed[i, j]
        a = params.sigma_ctrl * rng.standard_normal(n)
        tr, tc = params.theta[0, i, j], params.theta[1, i, j]
        ca, sa = np.cos(a), np.sin(a)
        dr = np.where(guided, tr * ca - tc * sa, 0.0)
        dc = np.where(guided, tr * sa + tc * ca, 0.0)
        ur, uc = _unit(rng, n)
        dr = np.where(guided, dr, ur)
        dc = np.where(guided, dc, uc)
        _move(params, r, c, dr, dc, every)
    i, j, _ = _cells(params, r, c)
    done = params.world.goal[i, j]
    return (r, c, walk), done


def sample_paths(params: NavParams, *, n: int = 5, horizon: int = 2000, rng: object = None
                 ) -> list[np.ndarray]:
    """A few robots' paths (``(steps + 1, 2)`` arrays of (row, col)) for figures, until the goal."""
    from jostle._rng import as_generator

    gen = as_generator(rng)  # type: ignore[arg-type]
    state = nav_init(params, n, gen)
    paths = [[(state[0][i], state[1][i])] for i in range(n)]
    live = np.ones(n, dtype=bool)
    for _ in range(horizon):
        if not live.any():
            break
        state, done = nav_step(params, state, gen)
        for i in np.nonzero(live)[0]:
            paths[i].append((state[0][i], state[1][i]))
        live &= ~done
    return [np.asarray(p) for p in paths]
