"""Physics check of the resting distribution: planar drops with friction and restitution (pymunk).

The quasi-static model (:mod:`.resting`) assumes the part rolls down its radius function without
inertia.  A real drop bounces and spins: with restitution and drop height the distribution departs
from the quasi-static one (towards the poses with the widest "energy wells").  Each drop here is
a rigid body in pymunk (Chipmunk2D, optional extra ``physics``): the part, scaled to unit
diameter, with its true mass and moment of inertia (uniform density over the polygon, which may be
non-convex) but the convex hull as its collision shape (a flat floor touches only the hull),
released at a random orientation and spin from ``height`` diameters, until it sleeps on the floor.
Many drops share one pymunk space (a shape filter keeps them from colliding with each other).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._rng import RNGLike, as_generator, entropy_of
from jostle._validate import check_real
from jostle.continuous.parts.polygon import Part
from jostle.continuous.parts.resting import RestingDistribution, resting_distribution
from jostle.errors import ParameterError
from jostle.mc.results import wilson_interval

__all__ = ["DropParams", "PhysicalDistribution", "physical_distribution", "polygon_moment"]


@dataclass(frozen=True)
class DropParams:
    """A drop: restitution, friction, height and spin (the part has unit diameter, g = 9.81).

    Parameters
    ----------
    restitution : float
        Coefficient of restitution in [0, 1) (pymunk elasticity of part and floor alike).
    friction : float
        Coulomb friction coefficient >= 0.
    height : float
        Lowest point of the part above the floor at release, in part diameters (>= 0).
    spin : float
        Initial angular velocity uniform in ``[-spin, spin]`` rad/s.
    dt : float
        Time step (s).
    max_time : float
        Simulated time limit per batch (s); a drop not asleep then is counted as unsettled.
    """

    restitution: float = 0.2
    friction: float = 0.6
    height: float = 0.5
    spin: float = 2.0
    dt: float = 1.0 / 180.0
    max_time: float = 6.0

    def __post_init__(self) -> None:
        for name, lo, hi in (("restitution", 0.0, 0.999), ("friction", 0.0, 1e3),
                             ("height", 0.0, 1e3), ("spin", 0.0, 1e3), ("dt", 1e-6, 0.1),
                             ("max_time", 0.01, 1e4)):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and lo <= float(v) <= hi):
                raise ParameterError(f"{name}={v!r}; expected a number in [{lo:g}, {hi:g}]")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"restitution": self.restitution, "friction": self.friction,
                "height": self.height, "spin": self.spin, "dt": self.dt,
                "max_time": self.max_time}


#: Solver settings (not physical parameters): a body idle (speed below _IDLE_SPEED diameters/s)
#: for _SLEEP_TIME seconds sleeps and counts as at rest; pymunk's constraint iterations per step.
_SLEEP_TIME = 0.2
_IDLE_SPEED = 0.02
_ITERATIONS = 10


def polygon_moment(vertices: np.ndarray, about: np.ndarray) -> float:
    """Second moment of area of a simple CCW polygon about the point ``about`` (density 1).

    Examples
    --------
    >>> v = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float)
    >>> round(polygon_moment(v, np.array([1.0, 0.5])), 12), round(2 * (4 + 1) / 12, 12)
    (0.833333333333, 0.833333333333)
    """
    p = np.asarray(vertices, dtype=np.float64) - about
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    s = (p * p).sum(1) + (p * q).sum(1) + (q * q).sum(1)
    return float((cross * s).sum() / 12.0)


@dataclass(frozen=True, eq=False)
class PhysicalDistribution:
    """Resting frequencies of simulated drops beside the quasi-static distribution.

    Attributes
    ----------
    quasi_static : RestingDistribution
    params : DropParams
    counts : ndarray of int64, shape (n_poses,)
        Settled drops per pose.
    unsettled : int
        Drops not asleep at ``max_time`` or resting off every stable edge (excluded).
    n_drops : int
    entropy : int or None
        Seed entropy.
    """

    quasi_static: RestingDistribution
    params: DropParams
    counts: np.ndarray
    unsettled: int
    n_drops: int
    entropy: int | None

    @property
    def probabilities(self) -> np.ndarray:
        """Frequencies over the settled drops."""
        n = max(int(self.counts.sum()), 1)
        return np.asarray(self.counts / n)

    @property
    def ci95(self) -> list[tuple[float, float]]:
        """Wilson 95% intervals of each frequency."""
        n = max(int(self.counts.sum()), 1)
        return [wilson_interval(int(c), n) for c in self.counts]

    @property
    def total_variation(self) -> float:
        """``½ Σ |physical - quasi-static|``."""
        return float(0.5 * np.abs(self.probabilities - self.quasi_static.probabilities).sum())

    def to_dict(self) -> dict[str, Any]:
        """The ``jostle parts rest --model physics --json`` shape (the quasi-static one, extended)."""
        ci = self.ci95
        return {"part": self.quasi_static.part.name, "model": "physics",
                "params": self.params.to_dict(), "n_drops": self.n_drops,
                "unsettled": self.unsettled, "entropy": self.entropy,
                "total_variation": self.total_variation,
                "stable": [{**p.to_dict(), "probability": float(self.probabilities[i]),
                            "ci95": list(ci[i]), "quasi_static": p.probability}
                           for i, p in enumerate(self.quasi_static.poses)]}


def _batch(part: Part, hull: np.ndarray, params: DropParams, theta0: np.ndarray,
           omega0: np.ndarray, pymunk: Any) -> tuple[np.ndarray, np.ndarray]:
    """Drop one batch; return the final angles and whether each body settled."""
    space = pymunk.Space()
    space.gravity = (0.0, -9.81)
    space.sleep_time_threshold = _SLEEP_TIME
    space.idle_speed_threshold = _IDLE_SPEED
    space.iterations = _ITERATIONS
    floor = pymunk.Segment(space.static_body, (-1e4, 0.0), (1e4, 0.0), 0.0)
    floor.elasticity = params.restitution
    floor.friction = params.friction
    space.add(floor)
    scale = 1.0 / part.size
    verts = [tuple(v) for v in (hull * scale)]
    mass = part.area * scale * scale
    moment = polygon_moment(part.vertices * scale, np.asarray(part.com) * scale)
    rel = hull * scale
    bodies = []
    filt = pymunk.ShapeFilter(group=1)
    for k, (t0, w0) in enumerate(zip(theta0, omega0)):
        body = pymunk.Body(mass, moment)
        c, s = math.cos(t0), math.sin(t0)
        low = float(np.min(s * rel[:, 0] + c * rel[:, 1]))
        body.position = (3.0 * k, params.height - low)
        body.angle = float(t0)
        body.angular_velocity = float(w0)
        shape = pymunk.Poly(body, verts)
        shape.elasticity = params.restitution
        shape.friction = params.friction
        shape.filter = filt
        space.add(body, shape)
        bodies.append(body)
    steps = math.ceil(params.max_time / params.dt)
    for i in range(steps):
        space.step(params.dt)
        if i % 50 == 49 and all(b.is_sleeping for b in bodies):
            break
    ang = np.array([b.angle for b in bodies])
    slept = np.array([b.is_sleeping for b in bodies])
    return ang, slept


def physical_distribution(part: Part, params: DropParams | None = None, *, n_drops: int = 2000,
                          rng: RNGLike = None, batch: int = 250,
                          angle_tol_deg: float = 3.0) -> PhysicalDistribution:
    """Resting frequencies of ``n_drops`` pymunk drops at random orientation and spin.

    Parameters
    ----------
    part : Part
    params : DropParams, optional
    n_drops : int
    rng : int, SeedSequence, Generator or None
        Orientations and spins are drawn from it (pymunk itself is deterministic).
    batch : int
        Drops per pymunk space.
    angle_tol_deg : float
        A settled drop counts for the stable pose whose down direction is within this angle of
        the world's down direction in the part frame; otherwise it is unsettled.

    Returns
    -------
    PhysicalDistribution

    Raises
    ------
    MissingDependencyError
        Without pymunk (``pip install 'jostle[physics]'``).
    """
    angle_tol_deg = check_real("angle_tol_deg", angle_tol_deg, positive=True)
    from jostle._optional import require

    pymunk = require("pymunk")
    p = params if params is not None else DropParams()
    if isinstance(n_drops, bool) or not isinstance(n_drops, int) or n_drops < 1:
        raise ParameterError(f"n_drops={n_drops!r}; expected a positive integer")
    gen = as_generator(rng)
    dist = resting_distribution(part)
    hull = part.hull_vertices - part.com
    theta0 = gen.uniform(0.0, 2 * math.pi, n_drops)
    omega0 = gen.uniform(-p.spin, p.spin, n_drops)
    angs, slept = [], []
    for lo in range(0, n_drops, batch):
        a, s = _batch(part, hull, p, theta0[lo:lo + batch], omega0[lo:lo + batch], pymunk)
        angs.append(a)
        slept.append(s)
    ang = np.concatenate(angs)
    ok = np.concatenate(slept)
    down = np.mod(1.5 * math.pi - ang, 2 * math.pi)  # world -y in the part frame
    downs = np.radians([q.down_angle_deg for q in dist.poses])
    gap = np.abs(np.mod(down[:, None] - downs[None, :] + math.pi, 2 * math.pi) - math.pi)
    pose = gap.argmin(axis=1)
    ok &= gap.min(axis=1) <= math.radians(angle_tol_deg)
    counts = np.bincount(pose[ok], minlength=dist.n_poses).astype(np.int64)
    counts.setflags(write=False)
    return PhysicalDistribution(dist, p, counts, int((~ok).sum()), n_drops, entropy_of(rng))
