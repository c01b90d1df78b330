"""Design from convergence analysis: choose the system so that it converges fast (thesis §6.2.3).

A design problem maps named parameters (:mod:`.space`) to a model and an objective from the
convergence analysis (:mod:`.problem`); :func:`optimise` picks the optimiser that fits it
(:mod:`.optimise`) and evaluates designs serially or on Dask, resumably (:mod:`.sweep`).  The
built-in problems are in :mod:`.problems` and :mod:`.sensor`.
"""

from __future__ import annotations

from jostle.design.optimise import optimise, paired_ci, t_interval
from jostle.design.problem import (
    METHODS,
    SENSES,
    DesignProblem,
    DesignResult,
    LandscapePoint,
    design_problem,
)
from jostle.design.problems import OBJECTIVES, PROBLEMS, build, run
from jostle.design.space import Categorical, Continuous, Integer, Space, parse_param
from jostle.design.sweep import Evaluator

__all__ = [
    "METHODS",
    "OBJECTIVES",
    "PROBLEMS",
    "SENSES",
    "Categorical",
    "Continuous",
    "DesignProblem",
    "DesignResult",
    "Evaluator",
    "Integer",
    "LandscapePoint",
    "Space",
    "build",
    "design_problem",
    "optimise",
    "paired_ci",
    "parse_param",
    "run",
    "t_interval",
]
