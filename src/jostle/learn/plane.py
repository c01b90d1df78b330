"""The planar loop learned in rings: a confidence band on its expected steps (issue 17).

The sense-or-randomize loop of thesis figure 1.9 (:mod:`jostle.continuous.plane`) is simulated on
the Monte-Carlo engine; its state, the true distance ``r = |x|`` to the goal's centre, is binned
into rings by a :class:`~jostle.learn.logs.Discretiser` on the feature ``r`` with the edges
``(goal_radius, e1, e2, ...)`` (the ``jostle learn --discretise r=E1,E2,...`` machinery): ring
``r0`` is the goal disk, ``r1 = [goal_radius, e1)``, ..., the last ring ``[e_last, inf)``.  Every
step of every run is one logged transition (ring before, ring after; a step that reaches the goal
goes to ``r0``, the goal being recognised on entry), counted inside the step function so that the
engine's chunks and child seeds are used unchanged.  The ring chain is then learned with
confidence sets (:func:`jostle.learn.confidence.learn_task`) and its expected steps from the start
ring banded.

A ring discretisation is *not* Markov: the loop's next ring depends on the exact radius (and on
the heading) inside the ring, so the learned chain's transition probabilities are averages over
where the runs happened to be, and the confidence sets, which assume independent draws given the
ring, overstate how much the correlated steps of one run tell.  Whether the band covers the loop's
true mean time is therefore an empirical question, which :func:`ring_learning_study` measures
against a large independent batch.  One identity holds whatever the dynamics: with no censored
run, the empirical ring chain's expected steps from the start equal the runs' own mean steps
exactly (flow conservation: visits to a ring = starts there + arrivals there), so the point
estimate is the sample mean, and only the band's width is at stake.

Modules: :mod:`jostle.learn.plane_steps` (the counting step functions, the defaults),
:mod:`jostle.learn.plane_runs` (counted runs, the step-log writer), :mod:`jostle.learn.plane_study`
(the study and its coverage); every public name is re-exported here.
"""

from __future__ import annotations

from jostle.learn.plane_runs import RingRuns, ring_runs, simulate_learned_chain, write_ring_log
from jostle.learn.plane_steps import (
    DEFAULT_EDGES,
    DEFAULT_GOAL_RADIUS,
    DEFAULT_START,
    THESIS_RUNS,
    ChainCountParams,
    RingParams,
    chain_count_init,
    chain_count_step,
    ring_discretiser,
    ring_init,
    ring_step,
)
from jostle.learn.plane_steps import _ring_of as _ring_of  # imported by tests/learn/test_learn_plane.py
from jostle.learn.plane_study import (
    RingBand,
    RingCoverage,
    RingLearningStudy,
    ring_coverage,
    ring_learning_study,
)

__all__ = [
    "DEFAULT_EDGES",
    "DEFAULT_GOAL_RADIUS",
    "DEFAULT_START",
    "THESIS_RUNS",
    "ChainCountParams",
    "RingBand",
    "RingCoverage",
    "RingLearningStudy",
    "RingParams",
    "RingRuns",
    "chain_count_init",
    "chain_count_step",
    "ring_coverage",
    "ring_discretiser",
    "ring_init",
    "ring_learning_study",
    "ring_runs",
    "ring_step",
    "simulate_learned_chain",
    "write_ring_log",
]
