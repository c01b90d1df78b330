"""The sieve of thesis §1.2.3: perfect-control probability a/b, strong-preimage bound, Monte Carlo.

Three constructions, all analysed by the general machinery of :mod:`jostle.continuous.preimage`:

* :func:`flat_sieve_scene`: the sieve given directly in configuration space, a periodic slab with
  holes of length ``a`` per period ``b`` (figures 1.14–1.16);
* :func:`trapezoid_sieve_scene`: the real grating of trapezoidal elements (figure 1.12) and a
  translating square part (figure 1.13), turned into configuration space by Minkowski sums
  (figure 1.14);
* :func:`nonuniform_sieve_scene`: a badly built sieve whose regions have holes ``a + e`` or
  ``a − e`` (§1.2.3, "Type One" and "Type Two" sections).

:func:`analyse_sieve` computes, for uniform starts in a strip of height ``H`` above one period,
the perfect-control probability (the strong preimage for a zero cone), the strong-preimage lower
bound for a velocity error cone (the triangles of figure 1.16) and the Monte-Carlo probability
with random velocity errors (one-shot motions on :mod:`jostle.mc`, any backend, the same numbers
for the same seed; success frequencies are :class:`jostle.mc.Proportion` values).

Modelling choices (ours; the thesis gives the pictures, not the dimensions): the slab thickness,
the trapezoid dimensions, the friction coefficient, and the law of the random velocity error
(uniform angle in the cone by default) are parameters.  Passing the sieve means reaching the
region below the grating.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.2.3,
   figures 1.12–1.16 (thesis-ch1.txt L1040-1190).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from jostle._rng import RNGLike
from jostle._validate import check_int, check_real
from jostle.continuous.preimage.cones import VelocityCone
from jostle.continuous.preimage.cspace import c_obstacles
from jostle.continuous.preimage.motion import MotionParams, motion_init, motion_step, run_motions
from jostle.continuous.preimage.scene import Scene
from jostle.continuous.preimage.strong import StrongPreimage, scene_window, strong_preimage
from jostle.errors import ParameterError
from jostle.mc.engine import DEFAULT_CHUNK_SIZE, sweep
from jostle.mc.results import Proportion

__all__ = [
    "NonuniformSieveResult",
    "SieveResult",
    "analyse_nonuniform_sieve",
    "analyse_sieve",
    "flat_sieve_scene",
    "nonuniform_sieve_scene",
    "strip_bound_closed_form",
    "trapezoid_sieve_scene",
    "triangle_area_closed_form",
]


def triangle_area_closed_form(hole: float, half_angle: float) -> float:
    """Area ``a² / (4 tan θ)`` of the strong-preimage triangle over a hole (derived, notes §6)."""
    hole = check_real("hole", hole, nonneg=True)
    half_angle = check_real("half_angle", half_angle, nonneg=True, maximum=math.pi / 2)
    if half_angle <= 0:
        return math.inf
    return hole * hole / (4.0 * math.tan(half_angle))


def strip_bound_closed_form(hole: float, period: float, half_angle: float, height: float) -> float:
    """Closed-form strong-preimage bound for uniform starts in a strip of height ``H``.

    ``a² / (4 b H tan θ)`` when ``H >= a / (2 tan θ)``, else ``(a − H tan θ) / b`` (derived in
    thesis-notes §6 from figure 1.16); ``a / b`` when ``θ = 0``.
    """
    hole, period = check_real("hole", hole, nonneg=True), check_real("period", period, positive=True)
    half_angle = check_real("half_angle", half_angle, nonneg=True, maximum=math.pi / 2)
    height = check_real("height", height, positive=True)
    if hole <= 0:
        return 0.0
    t = math.tan(half_angle)
    if t == 0 or height <= hole / (2 * t):
        return (hole - height * t) / period
    return hole * hole / (4 * period * height * t)


def _periods_needed(period: float, height: float, half_angle: float) -> int:
    return math.ceil(height * math.tan(half_angle) / period) + 2


def flat_sieve_scene(*, hole: float, period: float, height: float, thickness: float | None = None,
                     friction: float = 0.5, half_angle: float = math.radians(45.0),
                     n_side: int | None = None) -> Scene:
    """The sieve given directly in configuration space (figures 1.14–1.16).

    A slab ``[−t, 0]`` in y with holes ``(k b + (b − a)/2, k b + (b + a)/2)``: the hole of the
    central period ``[0, b]`` is centred at ``b/2``.  The goal is the region below the slab.

    Parameters
    ----------
    hole, period : float
        Hole length ``a`` (``0 <= a <= b``; ``a = 0`` is a solid slab) and period ``b``.
    height : float
        Height ``H`` of the start strip above the slab (the world reaches above it).
    thickness : float, optional
        Slab thickness ``t`` (default ``b / 10``; ours).
    friction : float
        Coulomb coefficient on every C-surface.
    half_angle : float
        The largest cone half-angle the scene must accommodate (sets the number of side periods).
    n_side : int, optional
        Periods on each side of the central one (default: enough for the cone's spread).

    Returns
    -------
    Scene
    """
    check_real("half_angle", half_angle, nonneg=True, maximum=math.pi / 2)
    b = check_real("period", period, positive=True)
    a = check_real("hole", hole, nonneg=True)
    if a > b:
        raise ParameterError(f"hole={hole!r}: expected a hole no longer than the period {period!r}")
    h = check_real("height", height, positive=True)
    t = b / 10 if thickness is None else check_real("thickness", thickness, positive=True)
    k = _periods_needed(b, h, half_angle) if n_side is None else int(n_side)
    x0, x1 = -k * b, (k + 1) * b
    obstacles = []
    for j in range(-k - 1, k + 2):
        lo, hi = j * b + (b + a) / 2 - b, j * b + (b - a) / 2
        lo, hi = max(lo, x0), min(hi, x1)
        if hi > lo:
            obstacles.append([(lo, -t), (hi, -t), (hi, 0.0), (lo, 0.0)])
    ybot = -t - 0.5 * b
    goal = [(x0, ybot), (x1, ybot), (x1, -t), (x0, -t)]
    return Scene(world=(x0, ybot, x1, h + 0.25 * b),
                 obstacles=tuple(np.asarray(o) for o in obstacles), goal=np.asarray(goal),
                 friction=friction)


def trapezoid_sieve_scene(*, period: float = 4.0, bottom: float = 2.4, top: float = 0.8,
                          depth: float = 0.6, side: float = 0.6, height: float = 3.0,
                          friction: float = 1.0, n_side: int = 3) -> tuple[Scene, float]:
    """The real grating of trapezoids (figure 1.12) for a translating square (figure 1.13).

    Parameters
    ----------
    period : float
        Period ``b`` of the grating.
    bottom, top : float
        Widths of a trapezoidal element at its base and its top (ours: wider at the base).
    depth : float
        Height of an element.
    side : float
        Side of the square part; its reference point is its centre.
    height : float
        Height of the start strip above the C-space sieve.
    friction : float
        Coulomb coefficient.
    n_side : int
        Periods on each side of the central one.

    Returns
    -------
    scene : Scene
        The configuration-space sieve (figure 1.14); the goal is below it.
    hole : float
        The C-space hole length ``a = b − bottom − side`` measured on the C-obstacles (``<= 0``:
        the part is too large and the C-space sieve is a solid slab).
    """
    check_real("height", height, positive=True)
    b = check_real("period", period, positive=True)
    wb, wt = check_real("bottom", bottom, positive=True), check_real("top", top, nonneg=True)
    d = check_real("depth", depth, positive=True)
    s = check_real("side", side, positive=True)
    if wb > b or wt > wb:
        raise ParameterError(f"bottom={bottom!r}, top={top!r}: expected top <= bottom <= period")
    elements = [[(j * b - wb / 2, 0.0), (j * b + wb / 2, 0.0), (j * b + wt / 2, d),
                 (j * b - wt / 2, d)] for j in range(-n_side - 1, n_side + 3)]
    sq = [(-s / 2, -s / 2), (s / 2, -s / 2), (s / 2, s / 2), (-s / 2, s / 2)]
    cobs = c_obstacles(sq, elements)
    x0, x1 = -n_side * b, (n_side + 1) * b
    # Measure the hole on the C-obstacles: the free gap on the line just above their base.
    ymin = min(float(c[:, 1].min()) for c in cobs)
    ytop = max(float(c[:, 1].max()) for c in cobs)
    spans = []
    for c in cobs:
        xs = c[:, 0]
        spans.append((float(xs.min()), float(xs.max())))
    spans.sort()
    gaps = [spans[i + 1][0] - spans[i][1] for i in range(len(spans) - 1)]
    hole = min(gaps) if gaps else b - wb - s
    # Shift so that the C-space sieve's top is at y = 0 (the strip of starts begins there).
    shift = -ytop
    cobs = [c + np.array([0.0, shift]) for c in cobs]
    ybot = ymin + shift
    goal = [(x0, ybot - 0.5 * b), (x1, ybot - 0.5 * b), (x1, ybot), (x0, ybot)]
    world = (x0, ybot - 0.5 * b, x1, height + 0.25 * b)
    # the central hole lies between the elements at x = 0 and x = b: centred at b/2
    return Scene(world=world, obstacles=tuple(cobs), goal=np.asarray(goal), friction=friction), hole


def nonuniform_sieve_scene(*, hole: float, period: float, eps: float, n_each: int = 4,
                           height: float = 1.0, thickness: float | None = None,
                           friction: float = 0.5) -> Scene:
    """A badly built sieve: ``n_each`` Type One periods (hole ``a + e``), then ``n_each`` Type Two.

    Type One periods are ``[−n b, 0]``, Type Two ``[0, n b]``; each hole is centred in its period.
    The thesis requires ``0 < e < min(a, b − a)`` (thesis-ch1.txt L1169-1188).
    """
    b = check_real("period", period, positive=True)
    a = check_real("hole", hole, positive=True)
    e = check_real("eps", eps, positive=True)
    if not e < min(a, b - a):
        raise ParameterError(f"eps={eps!r}: expected 0 < eps < min(hole, period - hole) = "
                             f"{min(a, b - a)!r} (thesis §1.2.3)")
    if n_each < 1:
        raise ParameterError(f"n_each={n_each!r}: expected at least one period of each type")
    h = check_real("height", height, positive=True)
    t = b / 10 if thickness is None else check_real("thickness", thickness, positive=True)
    x0, x1 = -n_each * b, n_each * b
    # holes, one per period, centred in it
    holes = []
    for j in range(-n_each, n_each):
        w = a + e if j < 0 else a - e
        c = j * b + b / 2
        holes.append((c - w / 2, c + w / 2))
    obstacles = []
    edges = [x0, *[v for hl in holes for v in hl], x1]
    for lo, hi in zip(edges[0::2], edges[1::2]):
        if hi > lo:
            obstacles.append(np.asarray([(lo, -t), (hi, -t), (hi, 0.0), (lo, 0.0)]))
    ybot = -t - 0.5 * b
    goal = np.asarray([(x0, ybot), (x1, ybot), (x1, -t), (x0, -t)])
    return Scene(world=(x0, ybot, x1, h + 0.25 * b), obstacles=tuple(obstacles), goal=goal,
                 friction=friction)


@dataclass(frozen=True, eq=False)
class SieveResult:
    """Probabilities of passing a sieve from a uniform start in a strip above one period.

    Attributes
    ----------
    perfect : float
        Success probability with perfect control (strong preimage of a zero cone; figure 1.15).
    strong_preimage_bound : float
        Fraction of the strip inside the strong preimage for the cone (figure 1.16).
    monte_carlo : Proportion or None
        Success frequency with random velocity errors (``None`` when ``trials == 0``).
    preimage : StrongPreimage
        The strong preimage for the cone.
    perfect_preimage : StrongPreimage
        The strong preimage for perfect control.
    start_region : shapely Polygon
        The strip of starts.
    params : dict
        The inputs.
    """

    perfect: float
    strong_preimage_bound: float
    monte_carlo: Proportion | None
    preimage: StrongPreimage
    perfect_preimage: StrongPreimage
    start_region: Any
    scene: Scene
    params: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable shape of ``jostle preimage sieve --json``."""
        mc = (None if self.monte_carlo is None else
              {"p": self.monte_carlo.p, "ci95": list(self.monte_carlo.ci95)})
        return {"perfect": self.perfect, "strong_preimage_bound": self.strong_preimage_bound,
                "monte_carlo": mc}

    def details(self) -> dict[str, Any]:
        """A fuller record: parameters, Monte-Carlo counts, seed entropy, preimage area."""
        out = self.to_dict()
        out["params"] = dict(self.params)
        out["preimage_area_in_strip"] = float(self.start_region.intersection(
            self.preimage.region).area)
        if self.monte_carlo is not None:
            out["monte_carlo"] = self.monte_carlo.to_dict()
        return out


def analyse_sieve(scene: Scene, cone: VelocityCone, *, window: tuple[float, float],
                  height: float, trials: int = 20000, rng: RNGLike = None,
                  error_law: Literal["uniform", "normal"] = "uniform",
                  params: dict[str, Any] | None = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                  backend: Any = "serial") -> SieveResult:
    """Perfect, strong-preimage and Monte-Carlo probabilities of passing a sieve.

    Parameters
    ----------
    scene : Scene
        A sieve scene whose top is at ``y = 0`` (from the constructors of this module).
    cone : VelocityCone
        Commanded velocity (normally straight down) and error cone.
    window : (float, float)
        The x-range ``[x0, x1]`` of the starts (one period for a periodic sieve).
    height : float
        Starts are uniform in ``[x0, x1] × (0, H]``.
    trials : int
        Monte-Carlo motions (0 skips the simulation).
    rng : Generator, int, SeedSequence or None
        Root randomness of the motions (chunk ``i`` uses child ``i``).
    error_law : {"uniform", "normal"}
        Law of the random velocity error inside the cone.
    params : dict, optional
        Recorded in the result.
    chunk_size : int
        Motions per engine chunk (the numbers depend on it, not on the backend).
    backend : {"serial", "dask"} or a backend object
        Where the chunks run.

    Returns
    -------
    SieveResult

    Notes
    -----
    Because a strong preimage is a set of starts from which success is guaranteed whatever the
    velocity inside the cone, the Monte-Carlo probability can only exceed the bound (thesis-ch1.txt
    L1128-1142); at zero error both equal the perfect-control probability ``a/b`` of figure 1.15.

    References
    ----------
    .. [1] M. Erdmann, 1989, §1.2.3, figures 1.15, 1.16.
    """
    h = check_real("height", height, positive=True)
    trials = check_int("trials", trials, minimum=0)
    x0, x1 = float(window[0]), float(window[1])
    if not x1 > x0:
        raise ParameterError(f"window={window!r}: expected x0 < x1")
    start = scene_window(scene, x0, x1, 0.0, h)
    perfect_sp = strong_preimage(scene, VelocityCone(cone.direction, 0.0))
    sp = perfect_sp if cone.half_angle == 0 else strong_preimage(scene, cone)
    perfect = perfect_sp.fraction_of(start)
    bound = sp.fraction_of(start)
    mc = None
    if trials:
        mp = MotionParams(scene, cone, error_law, region=(x0, 0.0, x1, h))
        mc = run_motions(mp, n_episodes=trials, rng=rng, chunk_size=chunk_size,
                         backend=backend).proportion
    rec = {"window": [x0, x1], "height": h, "trials": trials, "error_law": error_law,
           "cone": cone.to_dict(), "friction": scene.friction, **(params or {})}
    return SieveResult(perfect, bound, mc, sp, perfect_sp, start, scene, rec)


@dataclass(frozen=True, eq=False)
class NonuniformSieveResult:
    """Local and randomized-start success probabilities on a non-uniform sieve (§1.2.3).

    Attributes
    ----------
    local_type_one, local_type_two : float
        Perfect-control probability for a start uniform over a Type One (resp. Two) region.
    randomized : float
        The same for a start uniform over the whole sieve (both regions).
    monte_carlo : dict of Proportion
        Simulated frequencies for the three start laws (keys ``type_one``, ``type_two``,
        ``randomized``).
    """

    local_type_one: float
    local_type_two: float
    randomized: float
    monte_carlo: dict[str, Proportion]
    scene: Scene
    params: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"local_type_one": self.local_type_one, "local_type_two": self.local_type_two,
                "randomized": self.randomized,
                "monte_carlo": {k: v.to_dict() for k, v in self.monte_carlo.items()},
                "params": dict(self.params)}


def analyse_nonuniform_sieve(*, hole: float, period: float, eps: float, n_each: int = 4,
                             height: float = 1.0, trials: int = 20000,
                             rng: RNGLike = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                             backend: Any = "serial") -> NonuniformSieveResult:
    """Perfect-control success on a non-uniform sieve: local starts against a randomized start.

    A start uniform in a region of Type Two sections passes with probability ``(a − e)/b``, one in
    a Type One region with ``(a + e)/b``; randomizing the start over the whole sieve restores
    ``a/b`` (thesis-ch1.txt L1169-1188).  All three come from the strong preimage of a zero cone
    (exact for perfect control) and from simulated motions.

    Parameters
    ----------
    hole, period, eps : float
        ``a``, ``b`` and ``e`` with ``0 < e < min(a, b − a)``.
    n_each : int
        Periods of each type.
    height : float
        Height of the start strips.
    trials : int
        Simulated motions per start law (0 skips the simulation).
    rng : Generator, int, SeedSequence or None
        Root randomness: start law ``j`` (in the order type_one, type_two, randomized) is point
        ``j`` of one engine sweep.
    chunk_size : int
        Motions per engine chunk.
    backend : {"serial", "dask"} or a backend object
        Where the chunks run.

    Returns
    -------
    NonuniformSieveResult
    """
    scene = nonuniform_sieve_scene(hole=hole, period=period, eps=eps, n_each=n_each,
                                   height=height)
    trials = check_int("trials", trials, minimum=0)
    down = VelocityCone(-math.pi / 2, 0.0)
    sp = strong_preimage(scene, down)
    L = n_each * period
    regions = {"type_one": (-L, 0.0), "type_two": (0.0, L), "randomized": (-L, L)}
    fr = {k: sp.fraction_of(scene_window(scene, lo, hi, 0.0, height))
          for k, (lo, hi) in regions.items()}
    mc: dict[str, Proportion] = {}
    if trials:
        points = [MotionParams(scene, down, region=(lo, 0.0, hi, height))
                  for lo, hi in regions.values()]
        sw = sweep(motion_step, motion_init, points, n_episodes=trials, horizon=1, rng=rng,
                   chunk_size=chunk_size, backend=backend, labels=tuple(regions))
        mc = {key: res.proportion for key, res in zip(regions, sw.results)}
    params = {"hole": hole, "period": period, "eps": eps, "n_each": n_each, "height": height,
              "trials": trials}
    return NonuniformSieveResult(fr["type_one"], fr["type_two"], fr["randomized"], mc, scene,
                                 params)
