"""Batched step functions of the loops for :mod:`jostle.mc`: the mechanics sampled, attempt by attempt.

Each step is one attempt.  The step functions draw the attempt's random perturbation and test the
contact condition directly (the jamming inequalities, the tap's release conditions, the needle's
final offset, the key's sweep); they never use the per-attempt probability that
:mod:`jostle.continuous.loops.model` computes by quadrature, so the two are independent checks.
"""

from __future__ import annotations

import numpy as np

from jostle.continuous.loops.model import Drawer, Key, Needle, Tap

__all__ = [
    "drawer_step",
    "key_step",
    "loop_init",
    "needle_init",
    "needle_step",
    "tap_step",
]

State = tuple[np.ndarray, ...]


def loop_init(params: object, n: int, rng: np.random.Generator) -> State:
    """Memoryless loops carry no state beyond the engine's step counter: a dummy array."""
    return (np.zeros(n, dtype=np.float64),)


def drawer_step(params: Drawer, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    """One jiggled push of a jammed drawer: done where the load falls in the sliding band."""
    n = state[0].shape[0]
    xi = rng.uniform(-1.0, 1.0, size=(2, n))
    phi = params.push_angle + params.angle_amp * xi[0]
    v = params.push_moment + params.moment_amp * xi[1]
    return state, params.slides_at(phi, v)


def tap_step(params: Tap, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    """One tap of a wedged part: uniform direction, uniform size in [0, j_max]."""
    n = state[0].shape[0]
    psi = rng.uniform(-np.pi, np.pi, size=n)
    j = rng.uniform(0.0, params.j_max, size=n)
    return state, params.released(psi, j)


def needle_init(params: Needle, n: int, rng: np.random.Generator) -> State:
    """Every episode starts at the needle's ``start`` offset."""
    return (np.full(n, params.start, dtype=np.float64),)


def needle_step(params: Needle, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    """Sense, correct, push: done when the final offset threads the eye; otherwise start from it."""
    x = state[0]
    e = params.sigma_sense * rng.standard_normal(x.shape[0])
    zeta = rng.standard_normal(x.shape[0])
    sensed = x + e
    x_new = x - sensed + np.abs(sensed) * params.sigma_vel * zeta
    return (x_new,), np.abs(x_new) <= params.half


def key_step(params: tuple[Key, float], state: State, rng: np.random.Generator
             ) -> tuple[State, np.ndarray]:
    """One approach of the key with oscillation amplitude ``params[1]``: enters when it sweeps the hole."""
    key, amp = params
    x0 = key.sigma * rng.standard_normal(state[0].shape[0])
    return state, np.abs(x0) <= amp + 0.5 * key.hole
