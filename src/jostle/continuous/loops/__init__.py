"""Loops around probabilistic actions (thesis §1.2): jammed drawers, wedged parts, needles and keys.

Modules: :mod:`.jamming` (the quasi-static jamming diagram and the wedging condition, after
Whitney 1982), :mod:`.model` (each loop as a value with its per-attempt success probability
computed by quadrature), :mod:`.sim` (the batched step functions for :mod:`jostle.mc`, sampling the
mechanics), :mod:`.analysis` (amplitude curves and the bridge to jostle tasks).
"""

from __future__ import annotations

from jostle.continuous.loops.analysis import (
    AmplitudeCurve,
    drawer_curve,
    loop_task,
    needle_task,
    tap_curve,
)
from jostle.continuous.loops.jamming import Slot, contact_tilt
from jostle.continuous.loops.model import Drawer, Key, Needle, Tap
from jostle.continuous.loops.sim import (
    drawer_step,
    key_step,
    loop_init,
    needle_init,
    needle_step,
    tap_step,
)

__all__ = [
    "AmplitudeCurve",
    "Drawer",
    "Key",
    "Needle",
    "Slot",
    "Tap",
    "contact_tilt",
    "drawer_curve",
    "drawer_step",
    "key_step",
    "loop_init",
    "loop_task",
    "needle_init",
    "needle_step",
    "needle_task",
    "tap_curve",
    "tap_step",
]
