"""Fields: the navigation function against the octile closed form, minima, guaranteed readings."""

from __future__ import annotations

import itertools
import math

import numpy as np

from jostle.continuous.navigation import (
    GridWorld,
    builtin_world,
    descent_next,
    guaranteed_readings,
    local_minima,
    navigation_function,
    potential,
)


def _open(n: int = 12) -> GridWorld:
    goal = np.zeros((n, n), bool)
    goal[2, 3] = True
    return GridWorld("open", np.ones((n, n), bool), goal, (9.5, 8.5))


def test_navigation_function_is_octile_distance_in_the_open() -> None:
    w = _open()
    nav = navigation_function(w)
    rr, cc = np.mgrid[0:12, 0:12]
    dr, dc = np.abs(rr - 2), np.abs(cc - 3)
    octile = np.maximum(dr, dc) + (math.sqrt(2) - 1) * np.minimum(dr, dc)
    np.testing.assert_allclose(nav, octile, atol=1e-12)


def test_navigation_function_has_no_local_minima_but_the_potential_does() -> None:
    w = builtin_world("u-trap")
    nav = navigation_function(w)
    assert not local_minima(w, nav).any()
    nxt = descent_next(w, nav)
    reach = np.isfinite(nav).ravel() & ~w.goal.ravel()
    assert np.all(nav.ravel()[nxt[reach]] < nav.ravel()[reach])  # strict progress everywhere
    mins = local_minima(w, potential(w))
    r, c = w.start_cell
    assert mins[r - 4:r + 1, c - 6:c + 7].any()  # a minimum inside the U


def test_guaranteed_readings_shrink_with_sensing_error() -> None:
    w = builtin_world("u-trap")
    nav = navigation_function(w)
    fr = [guaranteed_readings(w, nav, sigma_sense=s, sigma_ctrl=0.05, step=1.0)[0][w.free & ~w.goal].mean()
          for s in (0.0, 0.5, 1.0, 2.0)]
    assert fr[0] > 0.99 and all(b <= a for a, b in itertools.pairwise(fr)) and fr[-1] < fr[0]
