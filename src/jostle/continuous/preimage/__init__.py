"""Configuration-space preimages, sieves and gears under a velocity error cone (thesis §1.2.3, §4.1-4.2).

Modules: :mod:`.cones` (velocity error cones), :mod:`.cspace` (Minkowski sums, C-obstacles),
:mod:`.scene` (scenes), :mod:`.strong` (the strong preimage), :mod:`.motion` (one generalised-damper
motion and Monte Carlo), :mod:`.sieve`, :mod:`.gears`, :mod:`.backchain` (backchaining preimages).
"""

from __future__ import annotations

from jostle.continuous.preimage.backchain import (
    BackchainResult,
    ChainNode,
    GuessingLoopResult,
    GuessingParams,
    SelectResult,
    backchain,
    demo_scene,
    guessing_init,
    guessing_step,
    select_probabilities,
    simulate_guessing_loop,
)
from jostle.continuous.preimage.cones import (
    VelocityCone,
)
from jostle.continuous.preimage.cspace import (
    c_obstacles,
    convex_parts,
    minkowski_sum,
)
from jostle.continuous.preimage.gears import (
    GearLoopResult,
    GearModel,
    GearResult,
    analyse_gears,
    simulate_twirl_loop,
)
from jostle.continuous.preimage.motion import (
    MotionParams,
    MotionResult,
    ProbabilityField,
    monte_carlo_estimate,
    motion_init,
    motion_step,
    probability_field,
    run_motions,
    simulate_motion,
    success_probability,
)
from jostle.continuous.preimage.scene import (
    Scene,
)
from jostle.continuous.preimage.sieve import (
    NonuniformSieveResult,
    SieveResult,
    analyse_nonuniform_sieve,
    analyse_sieve,
    flat_sieve_scene,
    nonuniform_sieve_scene,
    strip_bound_closed_form,
    trapezoid_sieve_scene,
    triangle_area_closed_form,
)
from jostle.continuous.preimage.strong import (
    StrongPreimage,
    scene_window,
    strong_preimage,
)

__all__ = [
    "BackchainResult",
    "ChainNode",
    "GearLoopResult",
    "GearModel",
    "GearResult",
    "GuessingLoopResult",
    "GuessingParams",
    "MotionParams",
    "MotionResult",
    "NonuniformSieveResult",
    "ProbabilityField",
    "Scene",
    "SelectResult",
    "SieveResult",
    "StrongPreimage",
    "VelocityCone",
    "analyse_gears",
    "analyse_nonuniform_sieve",
    "analyse_sieve",
    "backchain",
    "c_obstacles",
    "convex_parts",
    "demo_scene",
    "flat_sieve_scene",
    "guessing_init",
    "guessing_step",
    "minkowski_sum",
    "monte_carlo_estimate",
    "motion_init",
    "motion_step",
    "nonuniform_sieve_scene",
    "probability_field",
    "run_motions",
    "scene_window",
    "select_probabilities",
    "simulate_guessing_loop",
    "simulate_motion",
    "simulate_twirl_loop",
    "strip_bound_closed_form",
    "strong_preimage",
    "success_probability",
    "trapezoid_sieve_scene",
    "triangle_area_closed_form",
]
