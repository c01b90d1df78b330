"""Analyses of induced models: qualitative sets, expected steps, time to success (design §1.6)."""

from jostle.analysis.expected import (
    AdversaryPolicy,
    ExpectedSteps,
    ReachProbability,
    expected_steps,
    reach_probability,
    worst_adversary,
)
from jostle.analysis.overview import Analysis, analyze
from jostle.analysis.qualitative import Qualitative, qualitative

__all__ = [
    "AdversaryPolicy",
    "Analysis",
    "ExpectedSteps",
    "Qualitative",
    "ReachProbability",
    "analyze",
    "expected_steps",
    "qualitative",
    "reach_probability",
    "worst_adversary",
]
