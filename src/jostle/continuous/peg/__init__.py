"""The camera-guided randomized peg-in-hole (thesis ch. 1.1, figures 1.3-1.6).

Modules: :mod:`.geometry` (peg, hole, camera shadows), :mod:`.model` (parameters, camera reading,
motions; the calibrated parameters are declared there), :mod:`.sim` (the batched step function and
trial runner), :mod:`.analysis` (per-quadrant summaries, the thesis's Markov estimate, baselines).
"""

from __future__ import annotations

from jostle.continuous.peg.analysis import (
    MarkovEstimate,
    MarkovSolver,
    PegComparison,
    PegExperiment,
    QuadrantStats,
    compare,
    experiment,
    markov_chain_task,
    markov_estimate,
    summarize,
)
from jostle.continuous.peg.geometry import (
    EdgeSet,
    Rectangles,
    extract_edges,
    fits,
    hole_sides,
    peg_corners,
    peg_sides,
    quadrant_of,
    rotation_tolerance,
    shadow_corners,
    shadow_halfplanes,
    shadow_shapely,
    visible_region_shapely,
)
from jostle.continuous.peg.model import (
    STRATEGIES,
    CameraReading,
    PegParams,
    camera_reading,
    draw_calibration,
    execute_motion,
    random_motion,
    spiral_offset,
)
from jostle.continuous.peg.sim import (
    DEFAULT_CHUNK_SIZE,
    QUADRANTS,
    PegTrials,
    Trajectory,
    peg_init,
    peg_step,
    run_trials,
    trajectories,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "QUADRANTS",
    "STRATEGIES",
    "CameraReading",
    "EdgeSet",
    "MarkovEstimate",
    "MarkovSolver",
    "PegComparison",
    "PegExperiment",
    "PegParams",
    "PegTrials",
    "QuadrantStats",
    "Rectangles",
    "Trajectory",
    "camera_reading",
    "compare",
    "draw_calibration",
    "execute_motion",
    "experiment",
    "extract_edges",
    "fits",
    "hole_sides",
    "markov_chain_task",
    "markov_estimate",
    "peg_corners",
    "peg_init",
    "peg_sides",
    "peg_step",
    "quadrant_of",
    "random_motion",
    "rotation_tolerance",
    "run_trials",
    "shadow_corners",
    "shadow_halfplanes",
    "shadow_shapely",
    "spiral_offset",
    "summarize",
    "trajectories",
    "visible_region_shapely",
]
