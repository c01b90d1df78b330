"""Velocity error cones (thesis §1.2.3, §4.1): commanded direction, half-angle and error law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jostle._rng import RNGLike, as_generator
from jostle.errors import ParameterError

__all__ = [
    "VelocityCone",
]

# ------------------------------------------------------------------------------------------------
# Velocity cones
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VelocityCone:
    """A commanded direction with a velocity error cone.

    Parameters
    ----------
    direction : float
        Angle of the commanded velocity, radians from the +x axis (``-pi/2`` is straight down).
    half_angle : float
        Half-angle ``theta`` of the error cone, radians, in ``[0, pi/2)``.

    References
    ----------
    .. [1] M. Erdmann, 1989, §1.2.3 ("the actual motion lies within some velocity error cone
       about the nominal commanded velocity"), §5.2.

    Examples
    --------
    >>> cone = VelocityCone.from_degrees(-90.0, 30.0)
    >>> [round(float(x), 6) for x in cone.commanded]
    [0.0, -1.0]
    """

    direction: float
    half_angle: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.direction):
            raise ParameterError(f"direction={self.direction!r}: expected a finite angle (radians)")
        if not (math.isfinite(self.half_angle) and 0.0 <= self.half_angle < math.pi / 2):
            raise ParameterError(f"half_angle={self.half_angle!r}: expected a cone half-angle in "
                                 f"[0, pi/2) radians")

    @classmethod
    def from_degrees(cls, direction_deg: float, half_angle_deg: float) -> VelocityCone:
        """Build a cone from angles in degrees."""
        if not (math.isfinite(half_angle_deg) and 0.0 <= half_angle_deg < 90.0):
            raise ParameterError(f"cone half-angle {half_angle_deg!r} deg: expected a value in "
                                 f"[0, 90) degrees")
        return cls(math.radians(direction_deg), math.radians(half_angle_deg))

    @property
    def commanded(self) -> NDArray[np.float64]:
        """Unit commanded velocity ``v*``."""
        return np.array([math.cos(self.direction), math.sin(self.direction)])

    @property
    def edges(self) -> NDArray[np.float64]:
        """The two extreme unit velocities of the cone, shape (2, 2)."""
        a = np.array([self.direction - self.half_angle, self.direction + self.half_angle])
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    def sample(self, n: int, *, rng: RNGLike = None, error_law: str = "uniform",
               k_sigma: float = 3.0) -> NDArray[np.float64]:
        """Draw ``n`` actual unit velocities inside the cone.

        Parameters
        ----------
        n : int
            Number of velocities.
        rng : Generator, int, SeedSequence or None
            Randomness.
        error_law : {"uniform", "normal"}
            Law of the angle offset: uniform in ``[-theta, theta]``, or normal with
            ``sigma = theta / k_sigma`` truncated to the cone (ours; thesis §5.2 converts
            Gaussian errors to bounded cones with ``k_sigma = 3``).
        k_sigma : float
            Width of the cone in standard deviations for ``error_law="normal"``.

        Returns
        -------
        ndarray, shape (n, 2)
        """
        if n < 0:
            raise ParameterError(f"n={n}: expected a non-negative number of velocities")
        gen = as_generator(rng)
        psi = _draw_offsets(gen, n, self.half_angle, error_law, k_sigma)
        a = self.direction + psi
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (angles in degrees)."""
        return {"direction_deg": math.degrees(self.direction),
                "half_angle_deg": math.degrees(self.half_angle)}


def _draw_offsets(gen: np.random.Generator, n: int, theta: float, error_law: str,
                  k_sigma: float) -> NDArray[np.float64]:
    if error_law == "uniform":
        return gen.uniform(-theta, theta, size=n) if theta > 0 else np.zeros(n)
    if error_law == "normal":
        if not (math.isfinite(k_sigma) and k_sigma > 0):
            raise ParameterError(f"k_sigma={k_sigma!r}: expected a positive number")
        if theta == 0:
            return np.zeros(n)
        sigma = theta / k_sigma
        out = gen.normal(0.0, sigma, size=n)
        bad = np.abs(out) > theta
        while np.any(bad):  # rejection: at most a few rounds (P(reject) = 0.27% at k_sigma=3)
            out[bad] = gen.normal(0.0, sigma, size=int(bad.sum()))
            bad = np.abs(out) > theta
        return out
    raise ParameterError(f"error_law={error_law!r}: expected one of 'uniform', 'normal'")


