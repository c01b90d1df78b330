"""Quasi-static jamming and wedging of a rigid part in a slot (after Whitney 1982; ours in detail).

A rigid peg (or drawer) of width ``d`` is pushed into a slot of width ``d + clearance`` against
Coulomb friction ``mu``.  In two-point contact the peg touches one wall at its tip and the other
wall at the slot's entrance, a distance ``depth`` (ℓ) up the peg.  The applied load is a force
``(F_x, F_z)`` (``F_z > 0`` pushes in) and a moment ``M`` about the tip's centre; we use Whitney's
normalised coordinates ``u = F_x / F_z`` and ``v = M / (r F_z)`` with ``r = d / 2`` and his
``lambda = depth / (mu d)``.

Derivation (ours, small-angle two-point contact, the method of Whitney [1]_): the contact forces
that the two walls can exert, each in its friction cone, span a cone of wrenches; the peg is
**jammed** when the applied wrench lies in the negative of that cone (the walls hold it).  With the
tip contact at ``(r, 0)`` and the entrance contact at ``(-r, -depth)`` the cone's slice at ``F_z = 1``
is the region below the concave broken line

    ``v = min(1,  (1 + lambda) mu u - lambda,  -1 + 2 lambda mu u)``

whose corners are ``(u, v) = (1/mu, 1)`` and ``(-1/mu, -1 - 2 lambda)``.  When ``depth < mu d``
(``lambda < 1``) the line joining the contacts lies inside both friction cones, the walls can
squeeze the peg with internal forces alone, and every push is held: the peg is **wedged** [1]_.
The mirrored contact configuration (the peg tilted the other way) jams in the mirrored region
``(u, v) -> (-u, -v)``.  Between the two lies the band of loads under which the peg slides in.

References
----------
.. [1] D. E. Whitney, "Quasi-static assembly of compliantly supported rigid parts", ASME J. Dyn.
   Sys., Meas., Control 104 (1982) 65-77: the jamming diagram and the wedging condition
   ``depth < mu d``.
.. [2] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.2.2 (jiggling a
   jamming drawer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._validate import check_real
from jostle.errors import ParameterError

__all__ = ["Slot", "contact_tilt", "held_by_contacts", "wedges_by_contacts"]


@dataclass(frozen=True)
class Slot:
    """A rigid part of width ``width`` in two-point contact at ``depth`` in a slot.

    Parameters
    ----------
    width : float
        Part width ``d`` (> 0).
    clearance : float
        Slot width minus part width (> 0, < width).
    mu : float
        Coulomb friction coefficient at both walls (> 0).
    depth : float
        Distance ℓ between the two contacts along the part (> 0).

    Examples
    --------
    >>> s = Slot(width=1.0, clearance=0.01, mu=0.3, depth=0.6)
    >>> s.wedging_depth, s.wedged, round(s.lam, 6)
    (0.3, False, 2.0)
    """

    width: float = 1.0
    clearance: float = 0.01
    mu: float = 0.3
    depth: float = 0.6

    def __post_init__(self) -> None:
        check_real("width", self.width, positive=True)
        check_real("clearance", self.clearance, positive=True)
        check_real("mu", self.mu, positive=True)
        check_real("depth", self.depth, positive=True)
        if self.clearance >= self.width:
            raise ParameterError(f"clearance={self.clearance!r}: expected a value below width={self.width!r}")
        if self.mu > 10.0:
            raise ParameterError(f"mu={self.mu!r}: expected a friction coefficient <= 10")

    @property
    def lam(self) -> float:
        """Whitney's ``lambda = depth / (mu width)``."""
        return self.depth / (self.mu * self.width)

    @property
    def wedging_depth(self) -> float:
        """The depth below which two-point contact wedges: ``mu * width`` (Whitney 1982)."""
        return self.mu * self.width

    @property
    def wedged(self) -> bool:
        """True when ``depth < mu width``: the walls hold every push by internal forces."""
        return self.depth < self.wedging_depth

    @property
    def corners(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The jamming region's two corners ``(1/mu, 1)`` and ``(-1/mu, -1 - 2 lambda)``."""
        return (1.0 / self.mu, 1.0), (-1.0 / self.mu, -1.0 - 2.0 * self.lam)

    def boundary(self, u: Any) -> np.ndarray:
        """Upper boundary ``g(u)`` of the jamming region (jammed iff ``v <= g(u)``)."""
        uu = np.asarray(u, dtype=np.float64)
        lam, mu = self.lam, self.mu
        return np.minimum(np.minimum(1.0, (1.0 + lam) * mu * uu - lam), -1.0 + 2.0 * lam * mu * uu)

    def jammed(self, u: Any, v: Any) -> np.ndarray:
        """True where the load ``(u, v)`` is held in this contact configuration (vectorised)."""
        uu = np.asarray(u, dtype=np.float64)
        vv = np.asarray(v, dtype=np.float64)
        if self.wedged:
            return np.ones(np.broadcast(uu, vv).shape, dtype=bool)
        return vv <= self.boundary(uu)

    def jammed_mirror(self, u: Any, v: Any) -> np.ndarray:
        """True where the load jams the part in the mirrored contact (tilted the other way)."""
        return self.jammed(-np.asarray(u, dtype=np.float64), -np.asarray(v, dtype=np.float64))

    def slides(self, u: Any, v: Any) -> np.ndarray:
        """True where the load jams neither configuration: the part slides in."""
        return ~(self.jammed(u, v) | self.jammed_mirror(u, v))

    def free_interval(self, u: float) -> tuple[float, float]:
        """The interval of ``v`` at which a load with ratio ``u`` slides (empty when wedged)."""
        if self.wedged:
            return (0.0, 0.0)
        lo = float(self.boundary(u))
        hi = -float(self.boundary(-u))
        return (lo, max(lo, hi))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters and derived quantities."""
        (ua, va), (ub, vb) = self.corners
        return {"width": self.width, "clearance": self.clearance, "mu": self.mu,
                "depth": self.depth, "lambda": self.lam, "wedging_depth": self.wedging_depth,
                "wedged": self.wedged, "corners": [[ua, va], [ub, vb]]}


def contact_tilt(width: float, clearance: float, depth: float) -> float:
    """Tilt θ (radians) at which a part spans the slot in two-point contact at ``depth``.

    Solves ``width cos θ + depth sin θ = width + clearance`` for the smaller root in (0, π/2).

    Examples
    --------
    >>> t = contact_tilt(1.0, 0.01, 0.5)
    >>> round(t, 6), round(math.cos(t) + 0.5 * math.sin(t), 12)  # on the contact equation
    (0.020418, 1.01)
    """
    check_real("width", width, positive=True)
    check_real("clearance", clearance, positive=True)
    check_real("depth", depth, positive=True)
    big = width + clearance
    rho = math.hypot(width, depth)
    if big > rho:
        raise ParameterError(
            f"depth={depth!r} is too shallow for two-point contact: width {width} and clearance "
            f"{clearance} need depth > {math.sqrt(big * big - width * width):.6g}")
    # width cos θ + depth sin θ = rho cos(θ - φ); the smaller root is φ - acos(big / rho) > 0
    return math.atan2(depth, width) - math.acos(big / rho)


def _contact_lp(slot: Slot, a_eq: np.ndarray, b_eq: np.ndarray) -> bool:
    from scipy.optimize import linprog

    mu = slot.mu
    a_ub = np.array([[-mu, 0, 1, 0], [-mu, 0, -1, 0], [0, -mu, 0, 1], [0, -mu, 0, -1]], float)
    res = linprog(np.zeros(4), A_ub=a_ub, b_ub=np.zeros(4), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(0, None), (0, None), (None, None), (None, None)], method="highs")
    return bool(res.status == 0)


def held_by_contacts(slot: Slot, u: float, v: float) -> bool:
    """Reference test of jamming from its definition, by a linear program (slow; for checks).

    Decides whether wall forces ``(N1, N2 >= 0, |F_i| <= mu N_i)`` at the tip contact ``(r, 0)``
    and the entrance contact ``(-r, -depth)`` balance the load ``(F_x, F_z, M) = (u, 1, v r)``:
    ``F_x = N1 - N2``, ``F1 + F2 = -1``, ``M = -r F1 + r F2 - depth N2``.  It shares no code with
    :meth:`Slot.jammed`, whose closed form it checks.
    """
    u, v = check_real("u", u), check_real("v", v)
    r, ell = slot.width / 2, slot.depth
    a_eq = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0, -ell, -r, r]])
    return _contact_lp(slot, a_eq, np.array([float(u), -1.0, float(v) * r]))


def wedges_by_contacts(slot: Slot) -> bool:
    """Reference test of wedging: wall forces that balance each other with no load (an LP)."""
    r, ell = slot.width / 2, slot.depth
    a_eq = np.array([[1.0, -1.0, 0, 0], [0, 0, 1.0, 1.0], [0, -ell, -r, r], [1.0, 1.0, 0, 0]])
    return _contact_lp(slot, a_eq, np.array([0.0, 0.0, 0.0, 1.0]))
