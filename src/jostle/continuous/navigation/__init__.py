"""Mobile robots: potential fields, navigation functions and randomized escapes (thesis abstract, §1.4.11).

Modules: :mod:`.world` (occupancy rasters, polygon worlds, built-ins), :mod:`.fields` (Khatib's
potential, local minima, the navigation function, guaranteed readings), :mod:`.model` (the
strategies as values), :mod:`.sim` (the batched step function for :mod:`jostle.mc`), :mod:`.analysis`
(the bridge: a strategy on a discretised world as a jostle task).
"""

from __future__ import annotations

from jostle.continuous.navigation.analysis import NavTask, navigation_task, projected_normal_density
from jostle.continuous.navigation.fields import (
    Fields,
    descent_next,
    fields,
    guaranteed_readings,
    local_minima,
    navigation_function,
    potential,
)
from jostle.continuous.navigation.model import STRATEGIES, NavParams, navigation_params
from jostle.continuous.navigation.sim import nav_init, nav_step, sample_paths
from jostle.continuous.navigation.world import BUILTIN_WORLDS, GridWorld, builtin_world, rasterize_polygons

__all__ = [
    "BUILTIN_WORLDS",
    "STRATEGIES",
    "Fields",
    "GridWorld",
    "NavParams",
    "NavTask",
    "builtin_world",
    "descent_next",
    "fields",
    "guaranteed_readings",
    "local_minima",
    "nav_init",
    "nav_step",
    "navigation_function",
    "navigation_params",
    "navigation_task",
    "potential",
    "projected_normal_density",
    "rasterize_polygons",
    "sample_paths",
]
