"""Calibrated parameters: values fitted to a thesis figure, declared with the fit that produced them.

A model parameter the thesis does not give is either *ours* (a documented choice, never tuned to a
thesis number) or *calibrated*: chosen by a search that makes one model output match one figure
the thesis states.  The figure a fit targets is then no evidence for the model, and the report
labels its check ``"calibration"``; every other check is a ``"prediction"``.

This module holds the declaration (:class:`Calibrated`, with its :class:`Fit` record) and the
small, model-free searches the fits use (:func:`grid_search`, :func:`round_to`).  It imports
nothing from jostle, so that model modules (``jostle.continuous.*.model``) can declare their
calibrated parameters where the parameters are defined; the fitting code itself, which needs the
simulators and the thesis's target, lives in :mod:`jostle.report.calibration`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle.errors import ParameterError

__all__ = ["Calibrated", "Fit", "GridFit", "grid_search", "round_to"]


@dataclass(frozen=True)
class Fit:
    """How a calibrated value was found.

    Parameters
    ----------
    method : str
        The search, in words (grid, refinement, root finder).
    range : tuple of float
        The interval searched, ``(lo, hi)``.
    objective : str
        What was minimised or solved, in words (e.g. ``"(mean fast-quadrant motions - 3)^2"``).
    objective_value : float
        Its value at the returned optimum (before rounding).
    evaluations : int
        Number of model evaluations the search made.
    optimum : float
        The search's raw optimum.
    resolution : float
        The value is ``optimum`` rounded to a multiple of this (0: not rounded).
    seed : int or None
        Seed of the simulations (common random numbers across the search); None when the
        objective is deterministic.
    budget : str
        Simulation budget per evaluation, in words ("" when deterministic).
    """

    method: str
    range: tuple[float, float]
    objective: str
    objective_value: float
    evaluations: int
    optimum: float
    resolution: float = 0.0
    seed: int | None = None
    budget: str = ""

    def __post_init__(self) -> None:
        lo, hi = (float(x) for x in self.range)
        if not lo <= hi:
            raise ParameterError(f"range={self.range!r}: expected lo <= hi")
        object.__setattr__(self, "range", (lo, hi))
        if self.evaluations < 0:
            raise ParameterError(f"evaluations={self.evaluations!r}: expected a count >= 0")

    @property
    def value(self) -> float:
        """The calibrated value: ``optimum`` rounded to ``resolution``."""
        return round_to(self.optimum, self.resolution)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"method": self.method, "range": list(self.range), "objective": self.objective,
                "objective_value": self.objective_value, "evaluations": self.evaluations,
                "optimum": self.optimum, "resolution": self.resolution, "seed": self.seed,
                "budget": self.budget}


@dataclass(frozen=True)
class Calibrated:
    """A model parameter fitted to a thesis figure.

    Parameters
    ----------
    name : str
        The parameter's name as in the model (e.g. ``"sensed_gain"``).
    value : float
        The value the model uses by default.
    target : str
        Key of the thesis claim the fit targets (``jostle.report`` claims, e.g.
        ``"ch1.1/fast-quadrant-motions"``).
    fit : Fit
        The fit that produced ``value`` (``fit.value == value`` is checked).
    fitter : str
        Dotted path of the function that runs the fit again (``module:function``).
    model : str
        Where the parameter is defined (dotted path).
    note : str
        Anything a reader needs (e.g. what the figure is fitted against).

    Raises
    ------
    ParameterError
        If ``value`` is not ``fit.value`` (a typed-in value is not a calibration).
    """

    name: str
    value: float
    target: str
    fit: Fit
    fitter: str = ""
    model: str = ""
    note: str = ""

    def __post_init__(self) -> None:
        if not math.isclose(self.fit.value, self.value, rel_tol=0.0, abs_tol=1e-12):
            raise ParameterError(f"{self.name}: value={self.value!r} is not its fit's value "
                             f"{self.fit.value!r}; expected the fit's output")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the report's ``calibrated`` entries)."""
        return {"name": self.name, "value": self.value, "target": self.target,
                "fit": self.fit.to_dict(), "fitter": self.fitter, "model": self.model,
                "note": self.note}


def round_to(x: float, step: float) -> float:
    """``x`` rounded to the nearest multiple of ``step`` (``step <= 0``: unchanged).

    Examples
    --------
    >>> round_to(0.2679, 0.05)
    0.25
    >>> round_to(0.8066, 0.05)
    0.8
    """
    if step <= 0:
        return float(x)
    k = round(x / step)
    decimals = max(0, -math.floor(math.log10(step)) + 2)
    return round(k * step, decimals)


@dataclass(frozen=True, eq=False)
class GridFit:
    """Result of :func:`grid_search`: the grid, the objective on it, and the refined optimum."""

    grid: np.ndarray
    values: np.ndarray
    best_index: int
    optimum: float
    objective_value: float
    method: str

    @property
    def evaluations(self) -> int:
        """Number of objective evaluations (one per grid point)."""
        return int(self.grid.size)


def grid_search(f: Callable[[float], float] | None, grid: Sequence[float] | np.ndarray, *,
                values: Sequence[float] | np.ndarray | None = None,
                refine: str = "parabola") -> GridFit:
    """Minimise ``f`` over a 1-D grid, then refine between the best point's neighbours.

    Parameters
    ----------
    f : callable or None
        The objective; called once per grid point (in order) unless ``values`` is given.
    grid : sequence of float
        Increasing, evenly spaced points.
    values : sequence of float, optional
        The objective already evaluated on ``grid`` (e.g. from a sensitivity sweep).
    refine : {"parabola", "none"}
        ``"parabola"``: the vertex of the parabola through the best point and its two
        neighbours, when the best point is interior and the parabola opens upward (clipped to
        the neighbours); otherwise the best grid point.

    Returns
    -------
    GridFit
        ``objective_value`` is the objective at the best grid point (the parabola's value at
        its vertex is not an evaluation of ``f``).

    Examples
    --------
    >>> r = grid_search(lambda x: (x - 0.33) ** 2, [0.0, 0.25, 0.5, 0.75, 1.0])
    >>> round(r.optimum, 12), r.evaluations
    (0.33, 5)
    """
    g = np.asarray(grid, dtype=np.float64)
    if g.ndim != 1 or g.size < 1 or not np.all(np.diff(g) > 0):
        raise ParameterError(f"grid={list(grid)!r}: expected increasing points")
    if values is None:
        if f is None:
            raise ParameterError("grid_search: expected an objective f or its values")
        v = np.array([float(f(float(x))) for x in g])
    else:
        v = np.asarray(values, dtype=np.float64)
        if v.shape != g.shape:
            raise ParameterError(f"values: expected {g.size} values, one per grid point; got {v.size}")
    if refine not in ("parabola", "none"):
        raise ParameterError(f"refine={refine!r}: expected one of 'parabola', 'none'")
    i = int(np.argmin(v))
    opt = float(g[i])
    method = f"grid of {g.size} points on [{g[0]:g}, {g[-1]:g}]"
    if refine == "parabola" and 0 < i < g.size - 1:
        x0, x1, x2 = g[i - 1], g[i], g[i + 1]
        y0, y1, y2 = v[i - 1], v[i], v[i + 1]
        den = (x0 - x1) * (x0 - x2) * (x1 - x2)
        a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
        b = (x2**2 * (y0 - y1) + x1**2 * (y2 - y0) + x0**2 * (y1 - y2)) / den
        if a > 0:
            opt = float(np.clip(-b / (2 * a), x0, x2))
        method += ", then the vertex of the parabola through the best point and its neighbours"
    return GridFit(grid=g, values=v, best_index=i, optimum=opt, objective_value=float(v[i]),
                   method=method)
