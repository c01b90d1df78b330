"""Planners: strategies found from a task, with their figures from the analysis engine (design §1.7)."""

from jostle.planning.belief import BeliefPlan, plan_belief
from jostle.planning.guaranteed import (
    AttractorPlan,
    GuaranteedPlan,
    KnowledgeGraph,
    attractor_plan,
    explore_knowledge,
    plan_guaranteed,
)

__all__ = ["AttractorPlan", "BeliefPlan", "GuaranteedPlan", "KnowledgeGraph", "attractor_plan",
           "explore_knowledge", "plan_belief", "plan_guaranteed"]
