"""Parts that orient themselves: resting, shaking, tapping and squeezing (thesis §1.4.6, §1.4.11).

Modules: :mod:`.polygon` (planar parts, built-ins), :mod:`.support` (radius and width functions),
:mod:`.resting` (exact quasi-static resting distributions), :mod:`.squeeze` (Goldberg's sensorless
orienting by squeezing), :mod:`.model` (shaking and tapping mechanics as values), :mod:`.sim` (the
batched step function of the shake loop), :mod:`.analysis` (the bridges to jostle tasks, closed
forms), :mod:`.tilt` (tray tilting and its bridge), :mod:`.physics` (pymunk drops, extra
``physics``), :mod:`.mesh` (3-D boxes and meshes, extra ``mesh`` for files).
"""

from __future__ import annotations

from jostle.continuous.parts.analysis import (
    SENSORS,
    hard_shake_expected,
    rectangle_long_edge_probability,
    shake_task,
    squeeze_actions,
    squeeze_task,
)
from jostle.continuous.parts.mesh import (
    Part3D,
    box_part,
    descent_distribution_3d,
    mesh_part,
    resting_distribution_3d,
)
from jostle.continuous.parts.model import ShakeModel
from jostle.continuous.parts.physics import DropParams, physical_distribution
from jostle.continuous.parts.polygon import (
    BUILTIN_PARTS,
    Part,
    builtin_part,
    convex_hull,
    polygon_centroid,
)
from jostle.continuous.parts.resting import RestingDistribution, StablePose, resting_distribution
from jostle.continuous.parts.sim import ShakeLoopParams, shake_init, shake_step
from jostle.continuous.parts.squeeze import (
    SqueezeFunction,
    SqueezePlan,
    apply_plan,
    squeeze_function,
    squeeze_plan,
)
from jostle.continuous.parts.tilt import TiltModel, tilt_task

__all__ = [
    "BUILTIN_PARTS",
    "SENSORS",
    "DropParams",
    "Part",
    "Part3D",
    "RestingDistribution",
    "ShakeLoopParams",
    "ShakeModel",
    "SqueezeFunction",
    "SqueezePlan",
    "StablePose",
    "TiltModel",
    "apply_plan",
    "box_part",
    "builtin_part",
    "convex_hull",
    "descent_distribution_3d",
    "hard_shake_expected",
    "mesh_part",
    "physical_distribution",
    "polygon_centroid",
    "rectangle_long_edge_probability",
    "resting_distribution",
    "resting_distribution_3d",
    "shake_init",
    "shake_step",
    "shake_task",
    "squeeze_actions",
    "squeeze_function",
    "squeeze_plan",
    "squeeze_task",
    "tilt_task",
]
