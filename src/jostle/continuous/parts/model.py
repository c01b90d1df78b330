"""Shaking and tapping mechanics of a part as values (design §1.8: no simulation here).

A :class:`ShakeModel` holds a part's stable poses (from the exact resting distribution), the
resting distribution that a *hard shake* redraws, and our *tap* model:

- **tap (ours):** a tap gives the resting part kinetic energy ``E`` (in units of ``m g ×
  length``, i.e. a height) drawn from an exponential law with mean ``tap_energy``, rocking it
  towards either basin end with probability 1/2.  The part tips into the neighbouring pose when
  ``E`` exceeds the barrier (the rise of the centre of mass to the radius function's maximum at
  that end) and otherwise settles back, all kinetic energy being lost at the next impact (it never
  crosses two barriers).  So pose ``i`` goes to its neighbour across end ``e`` with probability
  ``½·exp(-ΔU_e / tap_energy)``.  The thesis names tapping but gives no model; this is ours.
- **vibration (ours):** the floor tilts by a random angle ``δ`` uniform in ``±vibration_deg``
  and back; the down direction in the part frame moves by ``δ``, and the part rolls into the
  neighbouring basin when that leaves its own basin (the basin ends are the radius function's
  maxima), so it tips across end ``e`` with probability ``max(0, a - m_e) / (2a)``, ``m_e`` the
  angular margin from the stable direction to that end and ``a`` the amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle.continuous.parts.resting import RestingDistribution
from jostle.errors import ModelValidationError

__all__ = ["ShakeModel"]


def _ro(a: Any, dtype: type = np.float64) -> np.ndarray:
    out: np.ndarray = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ShakeModel:
    """Stable poses, the hard-shake distribution and the tap model of a part.

    Parameters
    ----------
    name : str
    probabilities : array_like, shape (n,)
        Resting distribution (the outcome of a hard shake from any pose).
    heights : array_like, shape (n,)
        Centre-of-mass height in each pose.
    barriers : array_like, shape (n, 2)
        Barrier heights to tip over the lower and upper basin end.
    neighbours : array_like of int, shape (n, 2)
        The pose across each end.
    basin_starts : array_like, shape (n,)
        Lower basin ends (radians, part frame), increasing; the simulator maps a random drop
        direction to its pose with them.
    margins : array_like, shape (n, 2)
        Angular distance (radians) from each stable direction to its lower and upper basin end.
    tap_energy : float, optional
        Mean tap energy (a height).  Default: the median barrier, so a tap crosses a median barrier
        with probability ``½·e^{-1}``.
    vibration_deg : float
        Amplitude of the vibration's random tilt (degrees, default 20).

    Examples
    --------
    >>> from jostle.continuous.parts import builtin_part, resting_distribution
    >>> m = ShakeModel.from_distribution(resting_distribution(builtin_part("rectangle-2x1")),
    ...                                  tap_energy=1.0)
    >>> np.round(m.tap_matrix()[1], 4).tolist()   # long edge down: barriers sqrt(1.25) - 0.5
    [0.2695, 0.461, 0.2695, 0.0]
    >>> round(0.5 * math.exp(-(math.hypot(1, 0.5) - 0.5)), 4)
    0.2695
    """

    name: str
    probabilities: np.ndarray
    heights: np.ndarray
    barriers: np.ndarray
    neighbours: np.ndarray
    basin_starts: np.ndarray
    margins: np.ndarray
    tap_energy: float | None = None
    vibration_deg: float = 20.0
    tap_energy_default: bool = field(init=False, default=False)

    def __post_init__(self) -> None:
        p = _ro(self.probabilities)
        n = len(p)
        if n < 1 or (p < 0).any() or abs(float(p.sum()) - 1.0) > 1e-9:
            raise ModelValidationError(
                f"shake model {self.name!r}: probabilities sum to {float(p.sum())!r}; expected 1")
        b = _ro(self.barriers)
        nb = _ro(self.neighbours, np.int64)
        if b.shape != (n, 2) or nb.shape != (n, 2) or (b < -1e-12).any():
            raise ModelValidationError(
                f"shake model {self.name!r}: barriers and neighbours must be (n, 2), barriers >= 0")
        object.__setattr__(self, "probabilities", p)
        object.__setattr__(self, "heights", _ro(self.heights))
        object.__setattr__(self, "barriers", np.maximum(b, 0.0))
        object.__setattr__(self, "neighbours", nb)
        object.__setattr__(self, "basin_starts", _ro(self.basin_starts))
        mg = _ro(self.margins)
        if mg.shape != (n, 2) or (mg < 0).any():
            raise ModelValidationError(
                f"shake model {self.name!r}: margins must be (n, 2) and >= 0")
        object.__setattr__(self, "margins", mg)
        v = float(self.vibration_deg)
        if not (math.isfinite(v) and 0 < v <= 180):
            raise ModelValidationError(
                f"vibration_deg={self.vibration_deg!r}; expected an angle in (0, 180]")
        object.__setattr__(self, "vibration_deg", v)
        if self.tap_energy is None:
            e = float(np.median(b)) if n > 1 else 1.0
            object.__setattr__(self, "tap_energy", e if e > 0 else 1.0)
            object.__setattr__(self, "tap_energy_default", True)
        else:
            e = float(self.tap_energy)
            if not (math.isfinite(e) and e > 0):
                raise ModelValidationError(
                    f"tap_energy={self.tap_energy!r}; expected a positive number")
            object.__setattr__(self, "tap_energy", e)

    @classmethod
    def from_distribution(cls, dist: RestingDistribution, *, tap_energy: float | None = None,
                          vibration_deg: float = 20.0) -> ShakeModel:
        """The shake model of an exact resting distribution."""
        poses = dist.poses
        margins = np.radians([[p.down_angle_deg - p.basin_deg[0]
                               if p.basin_deg[0] <= p.down_angle_deg
                               else p.down_angle_deg + 360.0 - p.basin_deg[0],
                               p.basin_deg[1] - p.down_angle_deg
                               if p.basin_deg[1] >= p.down_angle_deg
                               else p.basin_deg[1] + 360.0 - p.down_angle_deg] for p in poses])
        return cls(dist.part.name, np.array([p.probability for p in poses]),
                   np.array([p.height for p in poses]),
                   np.array([p.barrier_heights for p in poses]),
                   np.array([p.neighbours for p in poses], dtype=np.int64),
                   np.radians([p.basin_deg[0] for p in poses]), margins, tap_energy,
                   vibration_deg)

    @property
    def n_poses(self) -> int:
        """Number of stable poses."""
        return len(self.probabilities)

    def shake_matrix(self) -> np.ndarray:
        """(n, n) transition matrix of a hard shake: every row is the resting distribution."""
        return np.tile(self.probabilities, (self.n_poses, 1))

    def tip_probabilities(self) -> np.ndarray:
        """(n, 2) probability of tipping over each end in one tap: ``½·exp(-ΔU/tap_energy)``."""
        assert self.tap_energy is not None
        return 0.5 * np.exp(-self.barriers / self.tap_energy)

    def tap_matrix(self) -> np.ndarray:
        """(n, n) transition matrix of a tap (staying put with the remaining probability)."""
        n = self.n_poses
        tip = self.tip_probabilities()
        Q = np.zeros((n, n))
        rows = np.repeat(np.arange(n), 2)
        np.add.at(Q, (rows, self.neighbours.ravel()), tip.ravel())
        stay = 1.0 - tip.sum(axis=1)
        Q[np.arange(n), np.arange(n)] += stay
        return Q

    def vibrate_matrix(self) -> np.ndarray:
        """(n, n) transition matrix of a vibration: tip across end ``e`` w.p. ``max(0, a - m_e)/(2a)``."""
        n = self.n_poses
        a = math.radians(self.vibration_deg)
        tip = np.maximum(0.0, a - self.margins) / (2 * a)
        Q = np.zeros((n, n))
        rows = np.repeat(np.arange(n), 2)
        np.add.at(Q, (rows, self.neighbours.ravel()), tip.ravel())
        Q[np.arange(n), np.arange(n)] += 1.0 - tip.sum(axis=1)
        return Q

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"part": self.name, "probabilities": self.probabilities.tolist(),
                "heights": self.heights.tolist(), "barriers": self.barriers.tolist(),
                "neighbours": self.neighbours.tolist(), "tap_energy": self.tap_energy,
                "tap_energy_default": self.tap_energy_default,
                "tap_model": "ours: E ~ Exp(tap_energy), either end with 1/2, tip iff E > barrier",
                "vibration_deg": self.vibration_deg,
                "vibration_model": "ours: floor tilt uniform in ±vibration_deg; tip when the down "
                                   "direction leaves the basin"}
