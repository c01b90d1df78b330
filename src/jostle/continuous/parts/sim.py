"""The batched step function of the shake-and-tap loop, for :mod:`jostle.mc` (design §1.8).

Each episode holds a pose.  A step applies the action of the episode's pose from a stationary
table (``0`` hard shake, ``1`` tap, ``2`` vibrate): a hard shake drops the part in a uniformly
random direction and maps it through the exact basins (the continuous quasi-static mechanics, not
the discrete rows); a tap draws an energy ``E ~ Exp(tap_energy)`` and a side, and tips the part
when ``E`` exceeds that side's barrier; a vibration tilts the floor by ``δ`` uniform in
``±vibration_deg`` and tips the part when the down direction leaves its basin.  The episode is
done when the pose is the target (the sensor sees it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jostle.continuous.parts.model import ShakeModel
from jostle.continuous.parts.support import TWO_PI
from jostle.errors import ModelValidationError

__all__ = ["ShakeLoopParams", "shake_init", "shake_step"]


@dataclass(frozen=True, eq=False)
class ShakeLoopParams:
    """Parameters of the simulated loop: the mechanics, the target and the action per pose.

    Parameters
    ----------
    model : ShakeModel
    target : int
    actions : tuple of int, optional
        Action per pose (0 shake, 1 tap, 2 vibrate); default: shake everywhere.
    start : int, optional
        Start pose; default: a hard shake (the resting distribution).
    """

    model: ShakeModel
    target: int
    actions: tuple[int, ...] | None = None
    start: int | None = None
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.model.n_poses
        if not 0 <= int(self.target) < n:
            raise ModelValidationError(f"target pose {self.target!r}; expected 0..{n - 1}")
        acts = (0,) * n if self.actions is None else tuple(int(a) for a in self.actions)
        if len(acts) != n or any(a not in (0, 1, 2) for a in acts):
            raise ModelValidationError(
                f"actions={self.actions!r}; expected {n} entries each 0 (shake), 1 (tap) or "
                "2 (vibrate)")
        if self.start is not None and not 0 <= int(self.start) < n:
            raise ModelValidationError(f"start pose {self.start!r}; expected 0..{n - 1}")
        object.__setattr__(self, "_table", np.array(acts, dtype=np.int64))


def _drop(model: ShakeModel, n: int, rng: np.random.Generator) -> np.ndarray:
    ends = model.basin_starts
    theta = rng.random(n) * TWO_PI
    rel = np.mod(theta - ends[0], TWO_PI)
    return np.asarray(np.searchsorted(np.mod(ends - ends[0], TWO_PI), rel, side="right") - 1,
                      dtype=np.int64)


def shake_init(params: ShakeLoopParams, n: int, rng: np.random.Generator
               ) -> tuple[np.ndarray, ...]:
    """Start poses: ``params.start``, or a random drop (the resting distribution).

    Parameters
    ----------
    params : ShakeLoopParams
    n : int
        Number of episodes.
    rng : numpy.random.Generator

    Returns
    -------
    tuple of ndarray
        The pose of each episode, shape ``(n,)``, as float64 (the engine's state dtype).
    """
    if params.start is not None:
        return (np.full(n, float(params.start)),)
    return (_drop(params.model, n, rng).astype(np.float64),)


def shake_step(params: ShakeLoopParams, state: tuple[np.ndarray, ...], rng: np.random.Generator
               ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """One robot step of the loop: shake or tap by the pose's action, then sense the target.

    Parameters
    ----------
    params : ShakeLoopParams
    state : tuple of ndarray
        The poses, shape ``(n,)``.
    rng : numpy.random.Generator
        Four draws per episode (drop direction, tap energy, tap side, vibration tilt).

    Returns
    -------
    (state, done)
        New poses and whether each is the target.
    """
    (pose_f,) = state
    pose = pose_f.astype(np.int64)
    n = len(pose)
    m = params.model
    act = params._table[pose]
    dropped = _drop(m, n, rng)
    assert m.tap_energy is not None
    energy = rng.exponential(m.tap_energy, n)
    side = (rng.random(n) < 0.5).astype(np.int64)
    tips = energy > m.barriers[pose, side]
    tapped = np.where(tips, m.neighbours[pose, side], pose)
    a = np.radians(m.vibration_deg)
    delta = rng.uniform(-a, a, n)
    lower = -delta > m.margins[pose, 0]
    upper = delta > m.margins[pose, 1]
    vibrated = np.where(lower, m.neighbours[pose, 0], np.where(upper, m.neighbours[pose, 1], pose))
    new = np.where(act == 0, dropped, np.where(act == 1, tapped, vibrated))
    return (new.astype(np.float64),), new == int(params.target)



