"""Gymnasium environments of jostle (optional extra ``gym``); ids registered on import.

``import jostle`` never imports this module (nor gymnasium).  Importing it registers
``jostle/PegInHole-v0``::

    import gymnasium, jostle.gym
    env = gymnasium.make("jostle/PegInHole-v0")

:class:`PegInHoleEnv` is the camera-guided peg-in-hole of thesis ch. 1.1 on the simulator of
:mod:`jostle.continuous.peg`: the observation is the camera's reading, the action a planar
motion.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, ch. 1.1.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jostle._optional import require

require("gymnasium")

import gymnasium  # noqa: E402
from gymnasium import spaces  # noqa: E402

from jostle.continuous.peg.geometry import fits, quadrant_of  # noqa: E402
from jostle.continuous.peg.model import (  # noqa: E402
    PegParams,
    camera_reading,
    draw_calibration,
    execute_motion,
)
from jostle.errors import ParameterError  # noqa: E402

__all__ = ["PEG_ENV_ID", "PegInHoleEnv"]

#: The registered id of :class:`PegInHoleEnv`.
PEG_ENV_ID = "jostle/PegInHole-v0"


class PegInHoleEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """The camera-guided peg-in-hole as a Gymnasium environment (thesis ch. 1.1).

    Observation (``Box`` of 5 float32): ``[reading, dx, dy, dtheta, slit]``.  ``reading`` is 1
    when the camera matched two perpendicular pairs of peg and hole edges, and then
    ``(dx, dy, dtheta)`` (mm, mm, rad) is the motion it suggests (the whole suggested motion,
    before ``sensed_gain``); with no reading they are 0.  ``slit`` is 1 when the picture shows
    the slit of light (true after the peg has dropped in; also, with probability
    ``false_positive``, when it has not).

    Action (``Box`` of 3 float32 in ``[-1, 1]``): a planar motion ``(dx, dy, dtheta)`` scaled by
    ``max_translation`` (mm) and ``max_rotation_deg``.  ``image_frame=True`` maps the
    translation through the run's biased calibration (as the thesis's sensed motions are);
    otherwise it is a robot-frame motion (as random motions are).  Every motion carries control
    error.

    Reward -1 per motion.  ``terminated`` when the peg has dropped in (the thesis counts one more
    pass to recognise it, L793-795); ``truncated`` after ``horizon`` motions.

    Parameters
    ----------
    params : PegParams, optional
    horizon : int
        Motions before truncation.
    max_translation : float
        Translation of a unit action (mm); must cover the sensed motions (default 20).
    max_rotation_deg : float
        Rotation of a unit action (degrees; default 10).
    image_frame : bool
        Whether actions are image-frame (calibrated) motions.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Env declares it so)

    def __init__(self, params: PegParams | None = None, *, horizon: int = 300,
                 max_translation: float = 20.0, max_rotation_deg: float = 10.0,
                 image_frame: bool = True) -> None:
        self.params = PegParams() if params is None else params
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise ParameterError(f"horizon={horizon!r}: expected a positive integer")
        if not (max_translation > 0 and math.isfinite(max_translation)):
            raise ParameterError(f"max_translation={max_translation!r}: expected a positive "
                                 "finite number (mm)")
        if not (max_rotation_deg > 0 and math.isfinite(max_rotation_deg)):
            raise ParameterError(f"max_rotation_deg={max_rotation_deg!r}: expected a positive "
                                 "finite number (degrees)")
        self.horizon = horizon
        self.max_translation = float(max_translation)
        self.max_rotation = math.radians(max_rotation_deg)
        self.image_frame = bool(image_frame)
        big = np.float32(1e3)
        self._obs_low = np.array([0.0, -big, -big, -np.pi, 0.0], dtype=np.float32)
        self._obs_high = np.array([1.0, big, big, np.pi, 1.0], dtype=np.float32)
        self.observation_space = spaces.Box(low=self._obs_low, high=self._obs_high,
                                            dtype=np.float32)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(3,), dtype=np.float32)
        self._pose = np.zeros((1, 3))
        self._cal = np.zeros((1, 4))
        self._inside = False
        self._t = 0

    def _observe(self) -> tuple[np.ndarray, dict[str, Any]]:
        p = self.params
        slit = self._inside or bool(self.np_random.random() < p.false_positive)
        reading = camera_reading(p, self._pose, rng=self.np_random)
        valid = bool(reading.valid[0])
        m = reading.motion[0] / p.sensed_gain if valid else np.zeros(3)
        m = np.clip(m, self._obs_low[1:4], self._obs_high[1:4])
        obs = np.array([float(valid), m[0], m[1], m[2], float(slit)], dtype=np.float32)
        info = {"pose": self._pose[0].copy(), "inserted": self._inside,
                "quadrant": int(quadrant_of(self._pose[:, :2])[0]), "motions": self._t,
                "aligned": bool(reading.aligned[0])}
        return obs, info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a start in the start disc and a calibration bias; ``options["start"]`` (x, y,
        theta in mm, mm, rad) fixes the start."""
        super().reset(seed=seed)
        p = self.params
        rng = self.np_random
        if options and "start" in options:
            start = np.asarray(options["start"], dtype=np.float64).reshape(1, 3)
        else:
            u = rng.random(3)
            r = p.start_radius * math.sqrt(u[0])
            a = 2.0 * math.pi * u[1]
            start = np.array([[r * math.cos(a), r * math.sin(a),
                               math.radians(p.start_rot_deg) * (2.0 * u[2] - 1.0)]])
        self._pose = start
        self._cal = draw_calibration(p, 1, rng=rng)
        self._inside = bool(fits(p.rect, start)[0])
        self._t = 0
        return self._observe()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Execute one planar motion; the peg drops in when it then fits."""
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -1.0, 1.0)
        command = np.array([[a[0] * self.max_translation, a[1] * self.max_translation,
                             a[2] * self.max_rotation]])
        if not self._inside:
            self._pose = execute_motion(self.params, self._pose, command, self._cal,
                                        np.array([self.image_frame]), rng=self.np_random)
            self._inside = bool(fits(self.params.rect, self._pose)[0])
        self._t += 1
        obs, info = self._observe()
        terminated = self._inside
        truncated = (not terminated) and self._t >= self.horizon
        return obs, -1.0, terminated, truncated, info

    def action_for_motion(self, motion: np.ndarray) -> np.ndarray:
        """The action that commands ``motion`` ``(dx, dy, dtheta)`` (clipped to the box)."""
        m = np.asarray(motion, dtype=np.float64).reshape(3)
        a = np.array([m[0] / self.max_translation, m[1] / self.max_translation,
                      m[2] / self.max_rotation])
        return np.clip(a, -1.0, 1.0).astype(np.float32)


if PEG_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=PEG_ENV_ID, entry_point="jostle.gym:PegInHoleEnv")
