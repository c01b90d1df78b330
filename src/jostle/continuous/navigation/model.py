"""Navigation strategies as values: what each one commands, and the parameters it takes.

The robot is a point in the plane (cell units; cell ``(i, j)`` covers ``[i, i+1) x [j, j+1)``).
One step of every strategy moves it at most ``step``; a motion whose end point is not free fails
(the robot stays; the step still counts).  The strategies (thesis abstract, §1.4.11; our laws where
the cited work leaves a choice):

- ``gradient``: lattice steepest descent on Khatib's potential (cell centre to the lowest
  neighbour's centre); it stops at a local minimum, a **trap**.
- ``navfn``: the same descent on the navigation function (no local minima): the guaranteed
  reference under perfect sensing and control.
- ``noise`` (Arkin): the potential's descent direction plus Gaussian noise of amplitude ``eta``
  (``d = -∇U + eta·N(0, I)``, the slope of the conic well being 1), a step of length ``step`` along ``d``.
- ``rpp`` (Barraquand & Latombe's Randomized Path Planner): descend until a local minimum, then a
  random walk of ``walk`` uniform-direction steps, then descend again.
- ``feedback`` (the thesis's simple feedback loop): sense the position with Gaussian error
  ``sigma_sense``; where the reading guarantees progress
  (:func:`~jostle.continuous.navigation.fields.guaranteed_readings`) move along the navigation
  function's direction at the reading, executed with a Gaussian angular error ``sigma_ctrl``;
  otherwise move in a uniformly random direction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle._validate import check_choice, check_int, check_real
from jostle.continuous.navigation.fields import Fields, fields, guaranteed_readings
from jostle.continuous.navigation.world import GridWorld
from jostle.errors import ParameterError

__all__ = ["STRATEGIES", "NavParams", "navigation_params"]

#: The strategies of :func:`navigation_params`.
STRATEGIES: tuple[str, ...] = ("gradient", "navfn", "noise", "rpp", "feedback")


@dataclass(frozen=True, eq=False)
class NavParams:
    """A world, its fields and one strategy with its parameters (build with :func:`navigation_params`)."""

    world: GridWorld
    fields: Fields
    strategy: str
    step: float = 1.0
    eta: float = 1.0
    walk: int = 20
    sigma_sense: float = 1.0
    sigma_ctrl: float = 0.1
    k_sigma: float = 3.0
    guaranteed: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool), repr=False)
    theta: np.ndarray = field(default_factory=lambda: np.zeros((2, 0, 0)), repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters (the strategy's own ones only)."""
        out: dict[str, Any] = {"strategy": self.strategy, "step": self.step}
        if self.strategy == "noise":
            out["eta"] = self.eta
        if self.strategy == "rpp":
            out["walk"] = self.walk
        if self.strategy == "feedback":
            out.update(sigma_sense=self.sigma_sense, sigma_ctrl=self.sigma_ctrl, k_sigma=self.k_sigma,
                       guaranteed_fraction=float(self.guaranteed[self.world.free & ~self.world.goal].mean()))
        return out


_FIELDS_CACHE: dict[int, tuple[GridWorld, Fields]] = {}


def _fields_of(world: GridWorld) -> Fields:
    hit = _FIELDS_CACHE.get(id(world))
    if hit is not None and hit[0] is world:
        return hit[1]
    f = fields(world)
    if len(_FIELDS_CACHE) > 8:
        _FIELDS_CACHE.clear()
    _FIELDS_CACHE[id(world)] = (world, f)
    return f


def navigation_params(world: GridWorld, *, strategy: str, step: float = 1.0, eta: float = 1.0,
                      walk: int = 20, sigma_sense: float = 1.0, sigma_ctrl: float = 0.1,
                      k_sigma: float = 3.0) -> NavParams:
    """Validate a strategy's parameters and compute the fields it needs (once per world).

    Examples
    --------
    >>> from jostle.continuous.navigation.world import builtin_world
    >>> p = navigation_params(builtin_world("u-trap"), strategy="noise", eta=0.8)
    >>> p.strategy, p.eta
    ('noise', 0.8)
    """
    if not isinstance(world, GridWorld):
        raise ParameterError(f"world={world!r}: expected a GridWorld")
    check_choice("strategy", strategy, STRATEGIES)
    s = check_real("step", step, positive=True)
    if s > 1.5:
        raise ParameterError(f"step={step!r}: expected at most 1.5 cells (a step may not jump a wall)")
    e = check_real("eta", eta, nonneg=True)
    if e > 1e3:
        raise ParameterError(f"eta={eta!r}: expected at most 1000")
    L = check_int("walk", walk, minimum=1, maximum=100_000)
    ss = check_real("sigma_sense", sigma_sense, nonneg=True)
    sc = check_real("sigma_ctrl", sigma_ctrl, nonneg=True)
    if ss > 50 or sc > 10:
        raise ParameterError(f"sigma_sense={sigma_sense!r}, sigma_ctrl={sigma_ctrl!r}: expected at most "
                             "50 cells and 10 radians")
    k = check_real("k_sigma", k_sigma, positive=True)
    f = _fields_of(world)
    if not np.isfinite(f.navigation[world.start_cell]):
        raise ParameterError(f"world {world.name!r}: the goal cannot be reached from the start at all")
    g = np.zeros((0, 0), dtype=bool)
    th = np.zeros((2, 0, 0))
    if strategy == "feedback":
        g, th = guaranteed_readings(world, f.navigation, sigma_sense=ss, sigma_ctrl=sc, step=s, k_sigma=k)
        g.setflags(write=False)
        th.setflags(write=False)
    return NavParams(world=world, fields=f, strategy=strategy, step=s, eta=e, walk=L, sigma_sense=ss,
                     sigma_ctrl=sc, k_sigma=k, guaranteed=g, theta=th)
