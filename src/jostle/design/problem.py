"""Design problems and their results.

A :class:`DesignProblem` names a parameter :class:`~jostle.design.space.Space`, an objective (a
module-level function from a parameter point to a number, built on any jostle model), whether it
is minimised or maximised, and whether it is exact or Monte Carlo.  :class:`DesignResult` is what
an optimiser returns: the optimum with its uncertainty, the runner-up, and the landscape.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from jostle._atomic import json_safe
from jostle._validate import check_choice
from jostle.design.space import Space
from jostle.errors import ParameterError

__all__ = ["METHODS", "SENSES", "DesignProblem", "DesignResult", "LandscapePoint", "design_problem"]

#: Objective senses.
SENSES: tuple[str, ...] = ("min", "max")
#: Optimiser names (``"auto"`` picks by the problem: see :func:`jostle.design.optimise`).
METHODS: tuple[str, ...] = ("auto", "grid", "scalar", "lbfgsb", "de", "halving", "exhaustive",
                            "greedy")


@dataclass(frozen=True)
class DesignProblem:
    """A design problem: parameters -> model -> objective.

    Parameters
    ----------
    name : str
        Problem name (recorded in results and resume keys).
    space : Space
        The design parameters.
    evaluate : callable
        ``evaluate(point, **options) -> float`` for an exact objective, or
        ``evaluate(point, *, rng, **options) -> float`` (one replicate: ``rng`` a
        ``SeedSequence``) when ``stochastic``.  It may return ``(value, standard_error)``.
        Module-level (picklable) for the Dask backend.
    objective : str
        Name of the objective.
    sense : {"min", "max"}
    stochastic : bool
        Monte-Carlo objective: each call is one replicate on its own random stream; replicate
        ``r`` of every design uses the same stream (common random numbers).
    options : mapping
        Keyword arguments for ``evaluate`` (JSON-able: they enter the resume keys).
    lower_bound : float, optional
        A proven bound on the objective over the whole space (below it for ``"min"``, above for
        ``"max"``): an exhaustive search stops once it is attained.
    method : str
        Preferred optimiser (one of :data:`METHODS`).
    description : str
    """

    name: str
    space: Space
    evaluate: Callable[..., Any] = field(repr=False)
    objective: str = "value"
    sense: str = "min"
    stochastic: bool = False
    options: Mapping[str, Any] = field(default_factory=dict)
    lower_bound: float | None = None
    method: str = "auto"
    description: str = ""

    def __post_init__(self) -> None:
        check_choice("sense", self.sense, SENSES)
        check_choice("method", self.method, METHODS)
        if not isinstance(self.space, Space):
            raise ParameterError(f"space={self.space!r}: expected a jostle.design.Space")
        if not callable(self.evaluate):
            raise ParameterError(f"evaluate={self.evaluate!r}: expected a callable")
        object.__setattr__(self, "options", dict(self.options))

    @property
    def sign(self) -> float:
        """+1 for ``"min"``, -1 for ``"max"`` (optimisers minimise ``sign * value``)."""
        return 1.0 if self.sense == "min" else -1.0


def design_problem(name: str, space: Space, evaluate: Callable[..., Any], *, sense: str = "min",
                   objective: str = "value", stochastic: bool = False,
                   options: Mapping[str, Any] | None = None) -> DesignProblem:
    """A user's own design problem (see :class:`DesignProblem`).

    Examples
    --------
    >>> from jostle.design import Continuous, Space, optimise
    >>> prob = design_problem("bowl", Space((Continuous("x", -1, 2),)), _square_demo, sense="min")
    >>> res = optimise(prob, budget=21)
    >>> round(res.best_params["x"], 4), res.evaluations > 0
    (0.5, True)
    """
    return DesignProblem(name=name, space=space, evaluate=evaluate, objective=objective,
                         sense=sense, stochastic=stochastic, options=dict(options or {}))


def _square_demo(point: Mapping[str, Any]) -> float:
    """``(x - 1/2)^2``: the docstring example's objective."""
    return (float(point["x"]) - 0.5) ** 2


@dataclass(frozen=True)
class LandscapePoint:
    """One evaluated design: its parameters, value, standard error and replicate count."""

    params: dict[str, Any]
    value: float
    se: float | None = None
    replicates: int = 1

    def to_dict(self) -> dict[str, Any]:
        """``{"params", "value"}`` plus ``se`` and ``replicates`` when Monte Carlo."""
        out: dict[str, Any] = {"params": dict(self.params), "value": self.value}
        if self.se is not None:
            out["se"] = self.se
        if self.replicates != 1:
            out["replicates"] = self.replicates
        return out


@dataclass(frozen=True)
class DesignResult:
    """The optimum of a design problem with its uncertainty, and the landscape around it.

    Attributes
    ----------
    problem, objective, sense, method : str
    best_params : dict
    best_value : float
    ci95 : (float, float) or None
        95% interval of the optimum's value: a t interval over its replicates (Monte Carlo), the
        objective's own standard error (``value ± 1.96 se``), or ``None`` when exact.
    runner_up : dict or None
        ``{"params", "value", "difference", "difference_ci95", "replicates"}``: the second-best
        design and the paired 95% t interval of ``value(best) - value(runner-up)`` over common
        random numbers (Monte Carlo only; exact problems give the difference alone).
    evaluations : int
        Objective evaluations (replicates count one each), including those loaded on resume.
    landscape : tuple of LandscapePoint
        Every design evaluated, in evaluation order.
    lower_bound : float or None
        The problem's proven bound, when it has one.
    seed : int
    details : dict
        Method-specific records (rungs of successive halving, pruned candidates, refinement).
    """

    problem: str
    objective: str
    sense: str
    method: str
    best_params: dict[str, Any]
    best_value: float
    ci95: tuple[float, float] | None
    runner_up: dict[str, Any] | None
    evaluations: int
    landscape: tuple[LandscapePoint, ...]
    lower_bound: float | None = None
    seed: int = 0
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON shape of ``jostle design --json`` (issue 16)."""
        return json_safe({
            "problem": self.problem, "objective": self.objective, "sense": self.sense,
            "method": self.method, "seed": self.seed,
            "best": {"params": dict(self.best_params), "value": self.best_value,
                     "ci95": None if self.ci95 is None else list(self.ci95)},
            "runner_up": self.runner_up, "lower_bound": self.lower_bound,
            "evaluations": self.evaluations,
            "landscape": [p.to_dict() for p in self.landscape],
            "details": self.details,
        })

    def plot(self, **kwargs: Any) -> Any:
        """The landscape figure (:func:`jostle.plotting.design.plot_landscape`)."""
        from jostle.plotting.design import plot_landscape

        return plot_landscape(self, **kwargs)

    def __repr__(self) -> str:
        return (f"DesignResult({self.problem!r}, {self.objective}={self.best_value:.6g} at "
                f"{self.best_params!r}, evaluations={self.evaluations})")
