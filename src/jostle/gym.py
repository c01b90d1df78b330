"""Gymnasium environments of jostle (optional extra ``gym``); ids registered on import.

``import jostle`` never imports this module (nor gymnasium).  Importing it registers
``jostle/PegInHole-v0`` and ``jostle/Navigate-v0``::

    import gymnasium, jostle.gym
    env = gymnasium.make("jostle/PegInHole-v0")

:class:`PegInHoleEnv` is the camera-guided peg-in-hole of thesis ch. 1.1 on the simulator of
:mod:`jostle.continuous.peg`: the observation is the camera's reading, the action a planar
motion.  :class:`NavigateEnv` is a mobile robot in a world of :mod:`jostle.continuous.navigation`:
the observation is the sensed position, the action a direction of motion.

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

from jostle._validate import shorten  # noqa: E402
from jostle.continuous.peg.geometry import fits, quadrant_of  # noqa: E402
from jostle.continuous.peg.model import (  # noqa: E402
    PegParams,
    camera_reading,
    draw_calibration,
    execute_motion,
)
from jostle.errors import ParameterError  # noqa: E402

__all__ = ["NAVIGATE_ENV_ID", "PEG_ENV_ID", "NavigateEnv", "PegInHoleEnv"]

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
        if params is not None and not isinstance(params, PegParams):
            raise ParameterError(f"params={shorten(params, 80)}: expected a PegParams")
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
        if not isinstance(image_frame, bool | np.bool_):
            raise ParameterError(f"image_frame={shorten(image_frame, 60)}: expected True or False")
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
            try:
                start = np.asarray(options["start"], dtype=np.float64).reshape(1, 3)
            except (TypeError, ValueError):
                raise ParameterError(f"options['start']={shorten(options['start'], 80)}: "
                                     "expected three numbers (x mm, y mm, theta rad)") from None
            if not np.isfinite(start).all():
                raise ParameterError(f"options['start']={shorten(options['start'], 80)}: "
                                     "expected finite numbers (x mm, y mm, theta rad)")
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
        try:
            raw = np.asarray(action, dtype=np.float64).reshape(3)
        except (TypeError, ValueError):
            raise ParameterError(f"action={shorten(action, 80)}: expected three numbers in "
                                 "[-1, 1]") from None
        if not np.isfinite(raw).all():  # a NaN motion would leave the peg nowhere, forever
            raise ParameterError(f"action={shorten(action, 80)}: expected finite numbers in "
                                 "[-1, 1]")
        a = np.clip(raw, -1.0, 1.0)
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


#: The registered id of :class:`NavigateEnv`.
NAVIGATE_ENV_ID = "jostle/Navigate-v0"


class NavigateEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """A mobile robot in a navigation world as a Gymnasium environment (thesis abstract, §1.4.11).

    Observation (``Box`` of 2 float32): the sensed position ``(row, col)`` in cells, the true
    position plus Gaussian error ``sigma_sense``.  Action (``Box`` of 1 float32 in ``[-1, 1]``):
    the direction ``a = π·action`` of a step of length ``step`` (``(d_row, d_col) = (sin a,
    cos a)``); a step whose
    end is not free fails.  Reward -1 per step; terminated in the goal region, truncated after
    ``horizon`` steps.  ``options={"start": (row, col)}`` in :meth:`reset` starts elsewhere.

    Parameters
    ----------
    world : str or GridWorld
        A built-in world name (default ``"u-trap"``) or a world.
    """

    metadata = {"render_modes": []}  # noqa: RUF012  (gymnasium declares it an instance attribute)

    def __init__(self, world: Any = "u-trap", *, sigma_sense: float = 1.0, step: float = 1.0,
                 horizon: int = 20_000) -> None:
        from jostle._validate import check_int, check_real
        from jostle.continuous.navigation.world import GridWorld, builtin_world

        self.world = builtin_world(world) if isinstance(world, str) else world
        if not isinstance(self.world, GridWorld):
            raise ParameterError(f"world={shorten(world, 80)}: expected a built-in name or a GridWorld")
        self.sigma_sense = check_real("sigma_sense", sigma_sense, nonneg=True)
        self.step_length = check_real("step", step, positive=True)
        if self.step_length > 1.5:
            raise ParameterError(f"step={step!r}: expected at most 1.5 cells")
        self.horizon = check_int("horizon", horizon, minimum=1, maximum=10**9)
        self.observation_space = spaces.Box(low=np.array([-1e6, -1e6], dtype=np.float32),
                                            high=np.array([1e6, 1e6], dtype=np.float32), dtype=np.float32)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(1,), dtype=np.float32)
        self._pos = np.array(self.world.start, dtype=np.float64)
        self._t = 0

    def _observe(self) -> tuple[np.ndarray, dict[str, Any]]:
        noise = self.sigma_sense * self.np_random.standard_normal(2)
        obs = (self._pos + noise).astype(np.float32)
        return obs, {"position": self._pos.copy(), "t": self._t}

    def _free(self, p: np.ndarray) -> bool:
        h, w = self.world.shape
        i, j = math.floor(p[0]), math.floor(p[1])
        return 0 <= i < h and 0 <= j < w and bool(self.world.free[i, j])

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode at the world's start (or ``options["start"]``)."""
        super().reset(seed=seed)
        start = self.world.start
        if options and "start" in options:
            try:
                start = tuple(float(x) for x in options["start"])
            except (TypeError, ValueError):
                raise ParameterError(f"options['start']={shorten(options['start'], 80)}: expected "
                                     "(row, col)") from None
            if len(start) != 2 or not all(math.isfinite(x) for x in start):
                raise ParameterError(f"options['start']={shorten(options['start'], 80)}: expected "
                                     "two finite numbers (row, col)")
            if not self._free(np.asarray(start)):
                raise ParameterError(f"options['start']={shorten(options['start'], 80)}: not a free cell")
        self._pos = np.array(start, dtype=np.float64)
        self._t = 0
        return self._observe()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move one step in the direction ``π·action``; a blocked step stays."""
        try:
            a = float(np.asarray(action, dtype=np.float64).reshape(1)[0])
        except (TypeError, ValueError):
            raise ParameterError(f"action={shorten(action, 80)}: expected one number in [-1, 1]") from None
        if not math.isfinite(a):
            raise ParameterError(f"action={shorten(action, 80)}: expected a finite number in [-1, 1]")
        a = math.pi * min(1.0, max(-1.0, a))
        end = self._pos + self.step_length * np.array([math.sin(a), math.cos(a)])
        if self._free(end):
            self._pos = end
        self._t += 1
        i, j = math.floor(self._pos[0]), math.floor(self._pos[1])
        terminated = bool(self.world.goal[i, j])
        truncated = (not terminated) and self._t >= self.horizon
        obs, info = self._observe()
        return obs, -1.0, terminated, truncated, info


if NAVIGATE_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=NAVIGATE_ENV_ID, entry_point="jostle.gym:NavigateEnv")
