"""Built-in design problems, one per example of issue 16 (thesis §6.2.3).

Each builder returns a :class:`~jostle.design.problem.DesignProblem`; :func:`run` builds one by
name, applies ``--param`` overrides and runs the fitting optimiser.  The objectives are module-level
functions of a parameter point, so they pickle for the Dask backend.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from jostle._validate import check_real
from jostle.design.optimise import optimise
from jostle.design.problem import DesignProblem, DesignResult
from jostle.design.space import Continuous, Integer, Space
from jostle.errors import ParameterError

__all__ = ["OBJECTIVES", "PROBLEMS", "build", "gear_attempts", "part_pose_probability",
           "peg_motions", "plane_time", "random_walk_time", "run", "sensor_for_speedup",
           "sieve_attempts_bound",
           "sieve_pass_mc"]

#: Objectives of each built-in problem (the first is the default) and their senses.
OBJECTIVES: dict[str, dict[str, str]] = {
    "sensor-partition": {"worst-expected-steps": "min"},
    "peg-camera": {"motions": "min"},
    "plane-sensor": {"time": "min", "ratio": "min"},
    "part-shape": {"pose-probability": "max", "shakes": "min"},
    "sieve-hole": {"attempts": "min", "pass-probability": "max"},
    "gear-backlash": {"attempts": "min"},
}
#: Built-in problem names.
PROBLEMS: tuple[str, ...] = tuple(OBJECTIVES)


# -- plane-sensor ---------------------------------------------------------------------------------

def random_walk_time(*, goal_radius: float, step: float, start: float, outer: float,
                     sigma_vel: float) -> float:
    """Expected iterations of the loop with sensing switched off (randomizing only).

    A random command of length ``L`` in a uniform direction, executed with velocity error
    ``L σ_v N(0, I)``, has per-axis variance ``L²(1/2 + σ_v²)`` per iteration; the radius of that
    planar random walk is approximated by the Bessel process of
    :func:`jostle.continuous.plane.bessel_time` (thesis-notes §5.1.4).
    """
    check_real("goal_radius", goal_radius, positive=True), check_real("step", step, positive=True)
    check_real("start", start, nonneg=True), check_real("outer", outer, positive=True)
    check_real("sigma_vel", sigma_vel, nonneg=True)
    from jostle.continuous.plane import bessel_time

    return float(bessel_time(start, goal_radius=goal_radius, outer=outer, dim=2,
                             sigma2=step * step * (0.5 + sigma_vel * sigma_vel)))


def plane_time(point: Mapping[str, Any], *, objective: str = "time", start: float = 20.0,
               outer: float = 80.0, n_grid: int = 300) -> float:
    """Expected iterations of the sense-or-randomize loop from radius ``start`` (diffusion).

    ``objective="ratio"``: that time over :func:`random_walk_time` (below 1: sensing pays).
    """
    from jostle.continuous.plane import FeedbackLoop, loop_diffusion, passage_time

    loop = FeedbackLoop(goal_radius=float(point["goal_radius"]), sigma_sense=float(point["sigma_sense"]),
                        step=float(point["step"]))
    t = float(passage_time(loop_diffusion(loop, outer=outer, n_grid=n_grid), loop.goal_radius, start,
                           n_grid=4 * n_grid))
    if objective == "ratio":
        return t / random_walk_time(goal_radius=loop.goal_radius, step=loop.step, start=start,
                                    outer=outer, sigma_vel=loop.sigma_vel)
    return t


def sensor_for_speedup(goal_radius: float, speedup: float, *, low: float = 0.5, high: float = 400.0,
                       start: float = 20.0, outer: float = 80.0) -> float:
    """The largest sensing error σ at which the loop is ``speedup`` times faster than randomizing.

    Solves ``plane_time(σ, r_g, ratio) = 1/speedup`` for σ by Brent's method on ``log ratio``
    (the ratio rises with σ toward 1: a noisy reading still points roughly inward, so sensing helps
    at every finite σ, less and less).  Returns ``inf`` when even σ = ``high`` is fast enough and
    ``nan`` when σ = ``low`` is not.
    """
    check_real("goal_radius", goal_radius, positive=True), check_real("speedup", speedup, positive=True)
    check_real("low", low, positive=True), check_real("high", high, positive=True)
    check_real("start", start, nonneg=True), check_real("outer", outer, positive=True)
    from scipy import optimize

    from jostle.continuous.plane import DEFAULT_STEP

    def g(sig: float) -> float:
        pt = {"sigma_sense": sig, "goal_radius": goal_radius, "step": DEFAULT_STEP}
        return math.log(plane_time(pt, objective="ratio", start=start, outer=outer)) + math.log(speedup)

    g_lo, g_hi = g(low), g(high)
    if g_lo > 0:
        return math.nan
    if g_hi < 0:
        return math.inf
    return float(optimize.brentq(g, low, high, xtol=1e-3, rtol=1e-6))


def _plane(objective: str, **_: Any) -> DesignProblem:
    from jostle.continuous.plane import DEFAULT_STEP

    space = Space((Continuous("sigma_sense", 0.5, 4.0), Continuous("goal_radius", 0.5, 3.0),
                   Continuous("step", DEFAULT_STEP, DEFAULT_STEP)))
    return DesignProblem("plane-sensor", space, plane_time, objective=objective,
                         sense=OBJECTIVES["plane-sensor"][objective],
                         options={"objective": objective},
                         description="planar sense-or-randomize loop (thesis ch. 5): expected "
                         "iterations from radius 20 by the radial diffusion")


# -- peg-camera -----------------------------------------------------------------------------------

def peg_motions(point: Mapping[str, Any], *, rng: Any, episodes: int = 200, horizon: int = 150
                ) -> float:
    """Mean motions of ``episodes`` peg-in-hole runs with the camera at the point (censored at horizon).

    One replicate: the runs draw from ``rng``, the same stream for every camera placement.
    """
    from jostle.continuous.peg import PegParams, run_trials

    params = PegParams(camera_x=float(point["camera_x"]), camera_y=float(point["camera_y"]),
                       camera_z=float(point["camera_z"]))
    res = run_trials(params, n_episodes=episodes, horizon=horizon, rng=rng, progress=False)
    return float(res.motions.mean())


def _peg(objective: str, episodes: int | None = None, **_: Any) -> DesignProblem:
    space = Space((Continuous("camera_x", -120.0, 120.0), Continuous("camera_y", 40.0, 40.0),
                   Continuous("camera_z", 200.0, 800.0)))
    return DesignProblem("peg-camera", space, peg_motions, objective=objective, sense="min",
                         stochastic=True, options={"episodes": episodes or 200},
                         description="camera-guided peg-in-hole (thesis ch. 1.1): mean motions over "
                         "random starts, censored runs counted at the horizon (a lower bound)")


# -- part-shape -----------------------------------------------------------------------------------

def part_pose_probability(point: Mapping[str, Any], *, objective: str = "pose-probability") -> float:
    """Probability that an ``aspect x 1`` rectangle rests on its bottom long edge (quasi-static).

    The centre of mass sits at ``(com_x · aspect/2, -com_y/2)``: ``com_y > 0`` moves it toward the
    wanted edge.  ``objective="shakes"``: the expected hard shakes ``1/p`` until that pose.
    """
    from jostle.continuous.parts import Part, hard_shake_expected, resting_distribution

    a, cx, cy = float(point["aspect"]), float(point["com_x"]), float(point["com_y"])
    import numpy as np

    part = Part("design-rectangle",
                np.array([[-a / 2, -0.5], [a / 2, -0.5], [a / 2, 0.5], [-a / 2, 0.5]]),
                com=np.array([cx * a / 2, -cy / 2]))
    dist = resting_distribution(part)
    p = sum(q.probability for q in dist.poses if abs(q.down_angle_deg - 270.0) < 1e-6)
    return hard_shake_expected(p) if objective == "shakes" else float(p)


def _part(objective: str, **_: Any) -> DesignProblem:
    space = Space((Continuous("aspect", 1.0, 3.0), Continuous("com_x", 0.0, 0.0),
                   Continuous("com_y", -0.6, 0.6)))
    return DesignProblem("part-shape", space, part_pose_probability, objective=objective,
                         sense=OBJECTIVES["part-shape"][objective], options={"objective": objective},
                         description="rectangular part with an offset centre of mass: the wanted "
                         "stable pose is the bottom long edge (resting distribution, parts wing)")


# -- sieve-hole -----------------------------------------------------------------------------------

def _sieve_setup(hole: float, period: float, cone_deg: float) -> tuple[Any, Any]:
    from jostle.continuous.preimage import VelocityCone
    from jostle.continuous.preimage.sieve import flat_sieve_scene

    cone = VelocityCone.from_degrees(-90.0, cone_deg)
    scene = flat_sieve_scene(hole=hole, period=period, height=period, half_angle=cone.half_angle)
    return scene, cone


def sieve_attempts_bound(point: Mapping[str, Any]) -> float:
    """``1 / (strong-preimage fraction)``: a guaranteed upper bound on the expected attempts."""
    from jostle.continuous.preimage.sieve import analyse_sieve

    b = float(point["period"])
    scene, cone = _sieve_setup(float(point["hole"]), b, float(point["cone_deg"]))
    res = analyse_sieve(scene, cone, window=(0.0, b), height=b, trials=0)
    return math.inf if res.strong_preimage_bound <= 0 else 1.0 / res.strong_preimage_bound


def sieve_pass_mc(point: Mapping[str, Any], *, rng: Any, episodes: int = 2000) -> float:
    """Monte-Carlo probability of passing the sieve (one replicate of ``episodes`` motions)."""
    from jostle.continuous.preimage.sieve import analyse_sieve

    b = float(point["period"])
    scene, cone = _sieve_setup(float(point["hole"]), b, float(point["cone_deg"]))
    res = analyse_sieve(scene, cone, window=(0.0, b), height=b, trials=episodes, rng=rng)
    assert res.monte_carlo is not None
    return float(res.monte_carlo.p)


def _sieve(objective: str, episodes: int | None = None, **_: Any) -> DesignProblem:
    space = Space((Continuous("hole", 0.4, 3.6), Continuous("period", 4.0, 4.0),
                   Continuous("cone_deg", 10.0, 10.0)))
    if objective == "pass-probability":
        return DesignProblem("sieve-hole", space, sieve_pass_mc, objective=objective, sense="max",
                             stochastic=True, options={"episodes": episodes or 2000},
                             description="configuration-space sieve (thesis §1.2.3): Monte-Carlo "
                             "pass probability")
    return DesignProblem("sieve-hole", space, sieve_attempts_bound, objective=objective, sense="min",
                         description="configuration-space sieve (thesis §1.2.3): 1/strong-preimage "
                         "bound, an upper bound on the expected attempts")


# -- gear-backlash --------------------------------------------------------------------------------

def gear_attempts(point: Mapping[str, Any], *, grid: int = 32, jitter_seed: int = 0
                  ) -> tuple[float, float]:
    """Expected twirl-and-try attempts ``1/p`` and its standard error ``p_se/p²`` (delta method).

    ``p`` from :func:`jostle.continuous.preimage.gears.analyse_gears` on a ``grid x grid`` cell
    (every backlash jittered with the same seed: common random numbers).
    """
    from jostle.continuous.preimage.gears import GearModel, analyse_gears

    model = GearModel((int(point["teeth_1"]), int(point["teeth_2"])),
                      backlash=float(point["backlash"]))
    res = analyse_gears(model, grid=grid, rng=jitter_seed)
    if res.p <= 0:
        return math.inf, math.inf
    return 1.0 / res.p, res.p_se / res.p**2


def _gear(objective: str, **_: Any) -> DesignProblem:
    space = Space((Continuous("backlash", 0.1, 1.0), Integer("teeth_1", 20, 20),
                   Integer("teeth_2", 30, 30)))
    return DesignProblem("gear-backlash", space, gear_attempts, objective=objective, sense="min",
                         method="grid",
                         description="two spur gears meshed by twirl-and-try (thesis §1.2.3): 1/p "
                         "from the collision geometry")


def _sensor(objective: str, task: str | None = None, readings: int | None = None,
            **_: Any) -> DesignProblem:
    from jostle.design.sensor import partition_problem

    if task is None or readings is None:
        raise ParameterError("sensor-partition: expected --task FILE and --readings K")
    return partition_problem(task, readings)


_BUILDERS: dict[str, Callable[..., DesignProblem]] = {
    "sensor-partition": _sensor, "peg-camera": _peg, "plane-sensor": _plane, "part-shape": _part,
    "sieve-hole": _sieve, "gear-backlash": _gear}


def build(name: str, *, objective: str | None = None, params: Sequence[tuple[str, Any]] = (),
          task: str | None = None, readings: int | None = None, episodes: int | None = None
          ) -> DesignProblem:
    """A built-in problem by name, with ``--param`` overrides applied.

    Raises
    ------
    ParameterError
        For an unknown problem or objective (listing the valid ones), or a bad override.
    """
    if name not in _BUILDERS:
        raise ParameterError(f"problem={name!r}: expected one of {', '.join(PROBLEMS)}")
    objs = OBJECTIVES[name]
    obj = next(iter(objs)) if objective is None else objective
    if obj not in objs:
        raise ParameterError(f"--objective={obj!r} for {name}: expected one of {', '.join(objs)}")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int)
                                 or not 1 <= episodes <= 10**7):
        raise ParameterError(f"--episodes={episodes!r}: expected an integer in [1, 10000000]")
    if name != "sensor-partition" and (task is not None or readings is not None):
        raise ParameterError(f"--task/--readings apply to sensor-partition, not to {name}")
    prob = _BUILDERS[name](obj, task=task, readings=readings, episodes=episodes)
    if episodes is not None and not prob.stochastic:
        raise ParameterError(f"--episodes applies to Monte-Carlo objectives (peg-camera, sieve-hole "
                             f"pass-probability), not to {name} {obj}")
    if params:
        import dataclasses

        prob = dataclasses.replace(prob, space=prob.space.with_overrides(params))
    return prob


def run(name: str, *, objective: str | None = None, params: Sequence[tuple[str, Any]] = (),
        task: str | None = None, readings: int | None = None, episodes: int | None = None,
        budget: int | None = None, seed: int = 0, method: str | None = None,
        backend: Any = "serial", scheduler: str | None = None, resume: Any = None,
        progress: bool | None = None) -> DesignResult:
    """Build a built-in problem and optimise it (the ``jostle design`` entry point)."""
    prob = build(name, objective=objective, params=params, task=task, readings=readings,
                 episodes=episodes)
    if (method or prob.method) == "greedy":
        from jostle.design.sensor import greedy_partition
        from jostle.design.sweep import Evaluator

        if name != "sensor-partition":
            raise ParameterError(f"--method greedy applies to sensor-partition, not to {name}")
        ev = Evaluator(prob, seed=seed, backend=backend, scheduler=scheduler, resume=resume,
                       progress=progress)
        assert readings is not None
        return greedy_partition(prob, ev, readings)
    if name == "sensor-partition" and budget is None:
        budget = int(prob.space.size)
    return optimise(prob, budget=budget, seed=seed, method=method, backend=backend,
                    scheduler=scheduler, resume=resume, progress=progress)


