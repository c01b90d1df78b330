"""Planners: strategies found from a task, with their figures from the analysis engine (design §1.7).

The modules, bottom to top (each imports only from the ones below it; the import-linter contract
"planning: one-way modules" in pyproject.toml holds this):

* :mod:`~jostle.planning.andor`: the AND-OR graph of knowledge states and beliefs, shared;
* :mod:`~jostle.planning.plan`: the :class:`Plan` record, its typed table rows and
  :func:`evaluate` (the analysis engine's figures);
* :mod:`~jostle.planning.guaranteed` (backchaining over knowledge states) and
  :mod:`~jostle.planning.families` (task families);
* :mod:`~jostle.planning.guesser` (the guessing strategies' engine),
  :mod:`~jostle.planning.belief_graph` (beliefs reachable from a prior),
  :mod:`~jostle.planning.optimal` (perfect information) and :mod:`~jostle.planning.progress`
  (progress measures, feedback loops), :mod:`~jostle.planning.robust` (the optimal planner on
  interval models: the adversary picks inside each action's set);
* :mod:`~jostle.planning.guessing` (guess-and-commit, multi-guess), :mod:`~jostle.planning.select`
  (SELECT covers), :mod:`~jostle.planning.belief` (Bayes-optimal over beliefs) and
  :mod:`~jostle.planning.connectivity`;
* :mod:`~jostle.planning.dispatch`: one plan record per kind, :func:`make_plan`.

Every planner and record is importable from here; the connectivity check is
:func:`jostle.planning.connectivity.connectivity` (its name is the module's).
"""

from jostle.planning.andor import AndOrGraph, worst_case_labels
from jostle.planning.belief import BeliefPlan, belief_mdp, belief_strategy, plan_belief
from jostle.planning.belief_graph import BeliefGraph, check_admissible, explore_beliefs
from jostle.planning.connectivity import Connectivity
from jostle.planning.dispatch import (
    PLAN_KINDS,
    make_plan,
    plan_feedback_loop,
    plan_optimal,
    plan_uniform,
)
from jostle.planning.guaranteed import (
    AttractorPlan,
    GuaranteedPlan,
    KnowledgeGraph,
    attractor_plan,
    explore_knowledge,
    knowledge_strategy,
    plan_guaranteed,
)
from jostle.planning.guesser import GuessCover, Guesser, GuessTable
from jostle.planning.guessing import plan_guessing
from jostle.planning.optimal import (
    MaxWithin,
    MinExpected,
    almost_sure_region,
    plan_max_within,
    plan_min_expected,
)
from jostle.planning.plan import (
    BeliefRow,
    CoverGuessRow,
    DistributionRow,
    GuessingInfo,
    GuessRow,
    KnowledgeRow,
    Plan,
    PlanFigures,
    PlanRow,
    evaluate,
    worst_case_steps,
)
from jostle.planning.progress import ProgressCheck, nominal_labels, plan_feedback, progress_check
from jostle.planning.robust import (
    RobustMinExpected,
    plan_robust_min_expected,
    robust_almost_sure_region,
)
from jostle.planning.select import (
    COVER_KINDS,
    CoverLP,
    ExecutedCover,
    SelectCover,
    plan_cover_guessing,
    select_cover,
    select_lp,
)

__all__ = [
    "COVER_KINDS", "PLAN_KINDS", "AndOrGraph", "AttractorPlan", "BeliefGraph", "BeliefPlan",
    "BeliefRow", "Connectivity", "CoverGuessRow", "CoverLP", "DistributionRow", "ExecutedCover",
    "GuaranteedPlan", "GuessCover", "GuessRow", "GuessTable", "Guesser", "GuessingInfo",
    "KnowledgeGraph", "KnowledgeRow", "MaxWithin", "MinExpected", "Plan", "PlanFigures", "PlanRow",
    "ProgressCheck", "RobustMinExpected", "SelectCover", "almost_sure_region", "attractor_plan", "belief_mdp",
    "belief_strategy", "check_admissible", "evaluate", "explore_beliefs", "explore_knowledge",
    "knowledge_strategy", "make_plan", "nominal_labels", "plan_belief", "plan_cover_guessing",
    "plan_feedback", "plan_feedback_loop", "plan_guaranteed", "plan_guessing", "plan_max_within",
    "plan_min_expected", "plan_optimal", "plan_robust_min_expected", "plan_uniform",
    "progress_check", "robust_almost_sure_region", "select_cover",
    "select_lp", "worst_case_labels", "worst_case_steps",
]
