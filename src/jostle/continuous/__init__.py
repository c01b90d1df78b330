"""Continuous-space models, one subpackage per model, each shaped alike (design §1.8).

- :mod:`jostle.continuous.plane`: the planar sense-or-randomize loop and its diffusion (thesis ch. 5);
- :mod:`jostle.continuous.peg`: the camera-guided randomized peg-in-hole (thesis ch. 1.1);
- :mod:`jostle.continuous.preimage`: preimages, sieves, gears and backchaining (thesis §1.2.3, ch. 4);
- :mod:`jostle.continuous.noise`: the sensing and velocity error models they share.

This package re-exports the planar loop and the noise models (the names it had before the split);
the other wings are imported from their subpackages.
"""

from __future__ import annotations

from jostle.continuous.noise import (
    THESIS_SIGMA_SENSE,
    THESIS_SIGMA_VEL,
    BoundedSensing,
    BoundedVelocityError,
    GaussianSensing,
    ProportionalVelocityError,
    Thresholds,
    guaranteed_approach_length,
    guaranteed_thresholds,
    worst_case_thresholds,
)
from jostle.continuous.plane import (
    DEFAULT_STEP,
    HIT_RULES,
    MOTIONS,
    START_LAWS,
    FeedbackLoop,
    MomentEstimate,
    PlaneEpisodes,
    RadialMoments,
    Trajectories,
    convergence_times,
    estimate_radial_moments,
    feedback_init,
    feedback_step,
    radial_moments,
    sample_displacement,
    sample_trajectories,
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

__all__ = [
    "DEFAULT_OUTER",
    "DEFAULT_STEP",
    "HIT_RULES",
    "MOTIONS",
    "START_LAWS",
    "THESIS_SIGMA_SENSE",
    "THESIS_SIGMA_VEL",
    "BoundedSensing",
    "BoundedVelocityError",
    "FeedbackLoop",
    "GaussianSensing",
    "MomentEstimate",
    "PlaneEpisodes",
    "ProportionalVelocityError",
    "RadialDiffusion",
    "RadialMoments",
    "Thresholds",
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
    "guaranteed_approach_length",
    "guaranteed_thresholds",
    "loop_diffusion",
    "passage_time",
    "radial_moments",
    "sample_displacement",
    "sample_trajectories",
    "step_for_zero",
    "time_grid",
    "worst_case_thresholds",
    "zero_velocity_radius",
]
