"""Meshing two spur gears by twirl-and-try (thesis §1.2.3, figure 1.11).

Model (ours; the thesis says the exact stripe shape "depends on the exact geometry of the parts
and on the coefficient of friction" and does not give one, thesis-ch1.txt L1003-1016):

* Two spur gears with ``n`` and ``m`` teeth of the same circular pitch (taken as the unit of
  length) are brought together along the line of centres, perfectly (the telescoping device of
  thesis-ch1.txt L983-987), while both may rotate compliantly.
* Near the contact the teeth are treated as two racks of trapezoidal teeth (base width
  ``base``, tip width ``tip``, height ``depth``, in pitches).  Rotating gear 1 by ``alpha`` moves
  its teeth past the contact by ``n alpha / 2 pi`` pitches and gear 2 by ``beta`` by
  ``m beta / 2 pi`` pitches the other way, so the relative phase is
  ``s = frac(n alpha / 2 pi + m beta / 2 pi)``; at ``alpha = beta = 0`` the teeth meet tip to tip.
* The configuration space of the relative motion is ``(s, d)`` with ``d`` the distance between the
  racks' base lines; its C-obstacles are the Minkowski sums of the teeth (computed by
  :func:`jostle.continuous.preimage.c_obstacles`), a periodic sieve in ``s``.  Bringing the gears
  together is the commanded motion straight down in ``d`` (optionally with a velocity error
  cone); rotational compliance is sliding in ``s`` under Coulomb friction (the generalised
  damper of :mod:`jostle.continuous.preimage`).  Tip-on-tip contact sticks (a jam); contact on a
  flank slides into mesh.  The mesh succeeds when the teeth are engaged to ``engage`` (fraction of
  the tooth height, default 1/2).

The successful set in ``[0, 2 pi]^2`` is then a set of diagonal stripes around the lines
``n alpha + m beta = pi (2k + 1)``: ``n + m`` of them cross the square (their count follows the
teeth) with slope ``d beta / d alpha = -n/m`` (the gear ratio), as figure 1.11 sketches.  Both
are *measured* on the simulated grid (connected components; the dominant Fourier mode), not
assumed.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.2.3, figure 1.11
   (thesis-ch1.txt L971-1038).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jostle._rng import RNGLike, as_generator, entropy_of
from jostle.continuous.preimage.cones import VelocityCone
from jostle.continuous.preimage.cspace import c_obstacles
from jostle.continuous.preimage.motion import simulate_motion
from jostle.continuous.preimage.scene import Scene
from jostle.errors import ParameterError

__all__ = ["GearLoopResult", "GearModel", "GearResult", "analyse_gears", "simulate_twirl_loop"]


@dataclass(frozen=True, eq=False)
class GearModel:
    """Two spur gears meshed by a compliant approach along the line of centres.

    Parameters
    ----------
    teeth : (int, int)
        Tooth counts ``(n, m)``, each at least 1.
    base, tip, depth : float
        Tooth base width, tip width and height, in circular pitches (ours: 0.48, 0.3, 0.5).
    friction : float
        Coulomb coefficient on the tooth surfaces.
    engage : float
        Engagement, as a fraction of the tooth height, that counts as meshed.
    cone_deg : float
        Half-angle of an error cone on the approach direction (degrees; 0: perfect approach).
    """

    teeth: tuple[int, int]
    base: float = 0.48
    tip: float = 0.3
    depth: float = 0.5
    friction: float = 0.3
    engage: float = 0.5
    cone_deg: float = 0.0

    def __post_init__(self) -> None:
        t = tuple(self.teeth)
        if len(t) != 2 or not all(isinstance(k, int | np.integer) and not isinstance(k, bool)
                                  and int(k) >= 1 for k in t):
            raise ParameterError(f"teeth={self.teeth!r}: expected two positive integers (n, m)")
        object.__setattr__(self, "teeth", (int(t[0]), int(t[1])))
        if not (0 < self.tip <= self.base < 0.5):
            raise ParameterError(f"base={self.base!r}, tip={self.tip!r}: expected "
                                 f"0 < tip <= base < 0.5 pitch (room for the other gear's tooth)")
        if not (math.isfinite(self.depth) and self.depth > 0):
            raise ParameterError(f"depth={self.depth!r}: expected a positive tooth height")
        if not (0 < self.engage < 1):
            raise ParameterError(f"engage={self.engage!r}: expected a fraction in (0, 1)")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ParameterError(f"friction={self.friction!r}: expected a coefficient >= 0")
        if not (0 <= self.cone_deg < 90):
            raise ParameterError(f"cone_deg={self.cone_deg!r}: expected a half-angle in [0, 90)")

    @property
    def cone(self) -> VelocityCone:
        """The approach motion: straight down in ``d`` with the error cone."""
        return VelocityCone.from_degrees(-90.0, self.cone_deg)

    @property
    def start_gap(self) -> float:
        """Initial base-line distance: the tips are a quarter pitch apart (ours)."""
        return 2 * self.depth + 0.25

    def scene(self) -> Scene:
        """The relative configuration space ``(s, d)`` with its periodic C-obstacles."""
        b, t, h = self.base, self.tip, self.depth
        tooth2 = [(-b / 2, 0.0), (b / 2, 0.0), (t / 2, -h), (-t / 2, -h)]  # pointing down
        spread = 1 + (math.ceil((self.start_gap + 1) * math.tan(math.radians(self.cone_deg))))
        rack1 = [[(j - b / 2, 0.0), (j + b / 2, 0.0), (j + t / 2, h), (j - t / 2, h)]
                 for j in range(-spread - 1, spread + 3)]
        cobs = c_obstacles(tooth2, rack1)
        x0, x1 = -float(spread), float(spread + 1)
        d_goal = 2 * h * (1 - self.engage)
        y0 = -0.5
        goal = np.asarray([(x0, y0), (x1, y0), (x1, d_goal), (x0, d_goal)])
        return Scene(world=(x0, y0, x1, self.start_gap + 0.5), obstacles=tuple(cobs), goal=goal,
                     friction=self.friction)

    def phase(self, alpha: NDArray[np.float64], beta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Relative phase ``s = frac(n alpha / 2 pi + m beta / 2 pi)`` in pitches."""
        n, m = self.teeth
        return np.mod((n * np.asarray(alpha) + m * np.asarray(beta)) / (2 * math.pi), 1.0)

    def mesh(self, alpha: NDArray[np.float64], beta: NDArray[np.float64], *,
             rng: RNGLike = None, scene: Scene | None = None) -> NDArray[np.bool_]:
        """Simulate the compliant approach from each pair of orientations; True when meshed."""
        sc = self.scene() if scene is None else scene
        s = self.phase(alpha, beta).ravel()
        starts = np.stack([s, np.full(s.shape, self.start_gap)], axis=1)
        if self.cone_deg > 0:
            vel = self.cone.sample(s.size, rng=rng)
        else:
            vel = np.broadcast_to(self.cone.commanded, starts.shape)
        return simulate_motion(sc, starts, vel).success.reshape(np.shape(alpha))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"teeth": list(self.teeth), "base": self.base, "tip": self.tip,
                "depth": self.depth, "friction": self.friction, "engage": self.engage,
                "cone_deg": self.cone_deg}


@dataclass(frozen=True, eq=False)
class GearResult:
    """The successful set of initial orientations, its probability and its stripes.

    Attributes
    ----------
    p : float
        Fraction of the orientation grid from which the gears mesh: a stratified estimate (one
        uniform sample per cell) of the area of the successful set over 4 pi².
    expected_attempts : float
        ``1 / p``, the expected attempts of the twirl-and-try loop (thesis-ch1.txt L994-1000).
    stripes : int
        Connected components of the successful set in the square (8-connectivity).
    slope : float
        Stripe slope ``d beta / d alpha`` from the dominant Fourier mode of the grid.
    mask : ndarray of bool, shape (G, G)
        ``mask[i, j]``: success from the sample of cell ``(alpha_j, beta_i)``.
    """

    p: float
    expected_attempts: float
    stripes: int
    slope: float
    mask: NDArray[np.bool_]
    model: GearModel

    @property
    def grid(self) -> int:
        """Grid size per axis."""
        return int(self.mask.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable shape of ``jostle preimage gears --json``."""
        return {"p": self.p, "expected_attempts": self.expected_attempts, "stripes": self.stripes}

    def details(self) -> dict[str, Any]:
        """A fuller record (slope, grid, model)."""
        return {**self.to_dict(), "slope": self.slope, "grid": self.grid,
                "model": self.model.to_dict()}


def _dominant_slope(mask: NDArray[np.bool_]) -> float:
    f = np.abs(np.fft.fft2(mask.astype(np.float64) - mask.mean()))
    g = mask.shape[0]
    k = np.fft.fftfreq(g, d=1.0 / g)
    f[0, 0] = 0.0
    i, j = np.unravel_index(int(np.argmax(f)), f.shape)
    kb, ka = k[i], k[j]  # rows are beta, columns alpha
    if kb == 0:
        return 0.0 if ka == 0 else math.inf
    return float(-ka / kb)


def analyse_gears(model: GearModel, *, grid: int | None = None, rng: RNGLike = None
                  ) -> GearResult:
    """Simulate the meshing from a grid of initial orientations in ``[0, 2 pi]^2``.

    Parameters
    ----------
    model : GearModel
    grid : int, optional
        Cells per axis (default ``max(256, 8 (n + m))``, at most 1024: enough that neighbouring
        stripes stay apart on the grid).
    rng : Generator, int, SeedSequence or None
        Places the sample inside each grid cell (and draws velocity errors when the model has a
        cone).

    Returns
    -------
    GearResult

    References
    ----------
    .. [1] M. Erdmann, 1989, §1.2.3, figure 1.11.
    """
    from scipy import ndimage

    n, m = model.teeth
    g = min(1024, max(256, 8 * (n + m))) if grid is None else int(grid)
    if g < 8:
        raise ParameterError(f"grid={grid!r}: expected at least 8 cells per axis")
    # One orientation pair per cell, placed uniformly at random inside it (stratified sampling):
    # the area estimate is unbiased, which cell centres are not (they alias with the stripes).
    gen = as_generator(rng)
    c = np.arange(g) * (2 * math.pi / g)
    alpha, beta = np.meshgrid(c, c)  # rows: beta, columns: alpha
    alpha = alpha + gen.uniform(0, 2 * math.pi / g, size=alpha.shape)
    beta = beta + gen.uniform(0, 2 * math.pi / g, size=beta.shape)
    mask = model.mesh(alpha, beta, rng=gen)
    p = float(mask.mean())
    _, k = ndimage.label(mask, structure=np.ones((3, 3), dtype=int))
    return GearResult(p, math.inf if p == 0 else 1.0 / p, int(k), _dominant_slope(mask), mask,
                      model)


@dataclass(frozen=True)
class GearLoopResult:
    """Simulated twirl-and-try loops: attempts until the gears mesh."""

    mean_attempts: float
    ci95: tuple[float, float]
    n_episodes: int
    censored: int
    max_attempts: int
    entropy: int | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mean_attempts": self.mean_attempts, "ci95": list(self.ci95),
                "n_episodes": self.n_episodes, "censored": self.censored,
                "max_attempts": self.max_attempts, "entropy": self.entropy}


def simulate_twirl_loop(model: GearModel, *, n_episodes: int = 2000, max_attempts: int = 1000,
                        rng: RNGLike = None) -> GearLoopResult:
    """Simulate the loop: twirl both gears to uniform orientations, approach, test, repeat.

    Each attempt simulates the compliant approach (:meth:`GearModel.mesh`) for every episode not
    yet meshed, vectorised over episodes.  Episodes still unmeshed after ``max_attempts`` are
    censored (counted with ``max_attempts``; the mean is then a lower bound).

    Returns
    -------
    GearLoopResult
        The mean number of attempts with a normal 95% interval; compare with ``1/p``.
    """
    if n_episodes <= 0 or max_attempts <= 0:
        raise ParameterError(f"n_episodes={n_episodes!r}, max_attempts={max_attempts!r}: "
                             f"expected positive integers")
    ent = entropy_of(rng)
    gen = as_generator(rng)
    sc = model.scene()
    attempts = np.zeros(n_episodes, dtype=np.int64)
    active = np.ones(n_episodes, dtype=bool)
    for _ in range(max_attempts):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        attempts[idx] += 1
        a = gen.uniform(0, 2 * math.pi, size=idx.size)
        b = gen.uniform(0, 2 * math.pi, size=idx.size)
        ok = model.mesh(a, b, rng=gen, scene=sc)
        active[idx[ok]] = False
    mean = float(attempts.mean())
    se = float(attempts.std(ddof=1) / math.sqrt(n_episodes)) if n_episodes > 1 else math.inf
    return GearLoopResult(mean, (mean - 1.96 * se, mean + 1.96 * se), n_episodes,
                          int(active.sum()), max_attempts, ent)
