"""The planar sense-or-randomize feedback loop and its diffusion analysis (thesis ch. 5, figure 1.9).

The task (thesis-ch1.txt L832-851): move a point into the goal disk ``|x| <= goal_radius`` centred
at the origin; the goal is recognised on entry.  The loop (thesis-ch1.txt L856-861, L926-929):

1. sense: reading ``x* = x + bias + N(0, sigma_sense² I)``;
2. if ``|x*| >= threshold`` (the guaranteed-progress threshold from the 3-sigma bounds, 8.083 for
   the thesis's errors), command a step of length ``step`` toward the origin, ``-step x*/|x*|``;
3. otherwise command a random motion (``motion="direction"``: uniform direction at full step;
   ``motion="disk"``: uniform in the disk of radius ``step``; the thesis's law is NOT FOUND, ours);
4. execute with velocity error ``|c| * sigma_vel * N(0, I)`` for a command ``c``;
5. stop when the true position enters the goal.

Modules: :mod:`.model` (the loop as a value), :mod:`.sim` (the batched step function on
:mod:`jostle.mc`), :mod:`.analysis` (expected radial velocity and variance), :mod:`.diffusion` (the
approximating radial diffusion and its passage times).
"""

from __future__ import annotations

from jostle.continuous.plane.analysis import (
    MomentEstimate,
    RadialMoments,
    estimate_radial_moments,
    radial_moments,
    step_for_zero,
    zero_velocity_radius,
)
from jostle.continuous.plane.diffusion import (
    DEFAULT_OUTER,
    RadialDiffusion,
    TimeGrid,
    TimeGridRow,
    bessel_time,
    brownian_interval_time,
    drift_bound,
    loop_diffusion,
    passage_time,
    time_grid,
)
from jostle.continuous.plane.model import (
    DEFAULT_STEP,
    HIT_RULES,
    MOTIONS,
    START_LAWS,
    FeedbackLoop,
    PlaneEpisodes,
)
from jostle.continuous.plane.sim import (
    Trajectories,
    convergence_times,
    feedback_init,
    feedback_step,
    sample_displacement,
    sample_trajectories,
)

__all__ = [
    "DEFAULT_OUTER",
    "DEFAULT_STEP",
    "HIT_RULES",
    "MOTIONS",
    "START_LAWS",
    "FeedbackLoop",
    "MomentEstimate",
    "PlaneEpisodes",
    "RadialDiffusion",
    "RadialMoments",
    "TimeGrid",
    "TimeGridRow",
    "Trajectories",
    "bessel_time",
    "brownian_interval_time",
    "convergence_times",
    "drift_bound",
    "estimate_radial_moments",
    "feedback_init",
    "feedback_step",
    "loop_diffusion",
    "passage_time",
    "radial_moments",
    "sample_displacement",
    "sample_trajectories",
    "step_for_zero",
    "time_grid",
    "zero_velocity_radius",
]
