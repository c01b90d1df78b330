"""The public float parameters of the continuous wings, design and learn, with hostile values.

Each case is ``(id, call, parameter, values)``: ``call(**{parameter: value})`` must raise a typed
error naming the parameter (``tests/hostile/test_api_nan.py``).  ``values`` are those that are
meaningless for that parameter: NaN and the infinities always, negative (or zero) numbers where
the parameter is a length, a standard deviation, a probability or a count-like size.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np

__all__ = ["CASES", "NONFINITE", "Case"]

NAN, INF = float("nan"), float("inf")
NONFINITE = (NAN, INF, -INF)
NEG = (*NONFINITE, -1.0)
NONPOS = (*NEG, 0.0)
PROB = (*NEG, 1.5)

Case = tuple[str, Callable[..., Any], str, tuple[float, ...]]


@cache
def _part() -> Any:
    from jostle.continuous.parts import builtin_part

    return builtin_part("rectangle-3x1")


@cache
def _squeeze() -> Any:
    from jostle.continuous.parts.squeeze import squeeze_function

    return squeeze_function(_part())


@cache
def _world() -> Any:
    from jostle.continuous.navigation.world import builtin_world

    return builtin_world("u-trap")


@cache
def _loop() -> Any:
    from jostle.continuous.plane.model import FeedbackLoop

    return FeedbackLoop()


@cache
def _diffusion() -> Any:
    from jostle.continuous.plane.diffusion import loop_diffusion

    return loop_diffusion(_loop(), n_grid=200)


@cache
def _scene() -> Any:
    from jostle.continuous.preimage.backchain import demo_scene

    return demo_scene()


@cache
def _gears() -> Any:
    from jostle.continuous.preimage.gear_geometry import GearModel

    return GearModel((12, 20))


def _kw(fn: Callable[..., Any], *args: Any, **base: Any) -> Callable[..., Any]:
    """``call(**override)`` = ``fn(*args(), **{**base, **override})`` (args built lazily)."""
    def call(**override: Any) -> Any:
        built = [a() if callable(a) and getattr(a, "_lazy", False) else a for a in args]
        return fn(*built, **{**base, **override})
    return call


def _lazy(f: Callable[[], Any]) -> Callable[[], Any]:
    f._lazy = True  # type: ignore[attr-defined]
    return f


part, squeeze, world, loop, diffusion, scene, gears = (
    _lazy(_part), _lazy(_squeeze), _lazy(_world), _lazy(_loop), _lazy(_diffusion), _lazy(_scene),
    _lazy(_gears))


def _cases() -> list[Case]:
    from importlib import import_module

    def mod(name: str) -> Any:  # a package may re-export a function under its module's name
        return import_module(f"jostle.{name}")

    noise = mod("continuous.noise")
    la, jamming, lm = (mod(f"continuous.loops.{m}") for m in ("analysis", "jamming", "model"))
    nf, nm = mod("continuous.navigation.fields"), mod("continuous.navigation.model")
    pa, physics, sq = (mod(f"continuous.parts.{m}") for m in ("analysis", "physics", "squeeze"))
    pm = mod("continuous.peg.model")
    pla, pd, plm, ps = (mod(f"continuous.plane.{m}") for m in ("analysis", "diffusion", "model",
                                                              "sim"))
    bc, cones, gg, sieve = (mod(f"continuous.preimage.{m}") for m in ("backchain", "cones",
                                                                     "gear_geometry", "sieve"))
    dp, space, lc = mod("design.problems"), mod("design.space"), mod("learn.confidence")

    out: list[Case] = []

    def add(name: str, call: Callable[..., Any], table: dict[str, tuple[float, ...]]) -> None:
        out.extend((f"{name}:{p}", call, p, v) for p, v in table.items())

    # loops
    add("Slot", _kw(jamming.Slot), {"width": NONPOS, "clearance": NEG, "mu": NEG, "depth": NONPOS})
    add("contact_tilt", _kw(jamming.contact_tilt, width=1.0, clearance=0.01, depth=0.6),
        {"width": NONPOS, "clearance": NEG, "depth": NONPOS})
    add("held_by_contacts", _kw(jamming.held_by_contacts, jamming.Slot(), u=0.1, v=0.1),
        {"u": NONFINITE, "v": NONFINITE})
    add("Drawer", _kw(lm.Drawer), {"push_angle": NONFINITE, "push_moment": NONFINITE,
                                   "angle_amp": NEG, "moment_amp": NEG})
    add("Key", _kw(lm.Key), {"hole": NONPOS, "sigma": NEG, "t_approach": NEG,
                             "t_per_amp": NEG, "t_jiggle": NEG})
    add("Needle", _kw(lm.Needle), {"eye": NONPOS, "thread": NONPOS, "sigma_sense": NEG,
                                   "sigma_vel": NEG, "start": NONFINITE, "k_sigma": NONPOS})
    add("Tap", _kw(lm.Tap), {"gain": NONFINITE, "hold": NONFINITE, "j_max": NEG})
    add("loop_task", _kw(la.loop_task, "t", p=0.5), {"p": PROB})
    add("needle_task", _kw(la.needle_task, lm.Needle()), {"span": NONPOS})
    add("drawer_curve", _kw(la.drawer_curve, lm.Drawer(), n=11), {"s_max": NONPOS})
    add("tap_curve", _kw(la.tap_curve, lm.Tap(), n=11), {"j_hi": NONPOS})
    # navigation
    add("fields", _kw(nf.fields, world), {"zeta": NEG, "eta": NEG, "rho0": NONPOS})
    add("potential", _kw(nf.potential, world), {"zeta": NEG, "eta": NEG, "rho0": NONPOS})
    add("navigation_params", _kw(nm.navigation_params, world, strategy="gradient"),
        {"step": NONPOS, "eta": NEG, "sigma_sense": NEG, "sigma_ctrl": NEG, "k_sigma": NONPOS})
    # noise
    add("BoundedSensing", _kw(noise.BoundedSensing, radius=1.0), {"radius": NEG})
    add("BoundedVelocityError", _kw(noise.BoundedVelocityError, rel_bound=0.1),
        {"rel_bound": NEG})
    add("GaussianSensing", _kw(noise.GaussianSensing), {"sigma": NEG})
    add("ProportionalVelocityError", _kw(noise.ProportionalVelocityError), {"rel_sigma": NEG})
    add("guaranteed_thresholds", _kw(noise.guaranteed_thresholds, noise.GaussianSensing(),
                                     noise.ProportionalVelocityError()), {"k_sigma": NEG})
    add("worst_case_thresholds", _kw(noise.worst_case_thresholds, noise.GaussianSensing(),
                                     noise.ProportionalVelocityError()),
        {"k_sigma": NEG, "tol": NONPOS})
    add("guaranteed_approach_length", _kw(noise.guaranteed_approach_length, 5.0,
                                          noise.GaussianSensing(),
                                          noise.ProportionalVelocityError()), {"k_sigma": NEG})
    # parts
    add("hard_shake_expected", _kw(pa.hard_shake_expected, p=0.5), {"p": PROB})
    add("rectangle_long_edge_probability", _kw(pa.rectangle_long_edge_probability, a=3.0, b=1.0),
        {"a": NONPOS, "b": NONPOS})
    add("rectangle_jaw_tolerance", _kw(pa.rectangle_jaw_tolerance, a=3.0, b=1.0),
        {"a": NONPOS, "b": NONPOS})
    add("squeeze_actions", _kw(pa.squeeze_actions, squeeze), {"eps": NEG})
    add("squeeze_cell_widths", _kw(pa.squeeze_cell_widths, squeeze), {"eps": NEG})
    add("squeeze_task", _kw(pa.squeeze_task, squeeze), {"eps": NEG})
    add("DropParams", _kw(physics.DropParams), {"restitution": PROB, "friction": NEG,
                                               "height": NEG, "spin": NONFINITE, "dt": NONPOS,
                                               "max_time": NONPOS})
    add("physical_distribution", _kw(physics.physical_distribution, part, n_drops=4, batch=4),
        {"angle_tol_deg": NONPOS})
    add("apply_plan", lambda angles=0.5: sq.apply_plan(_squeeze(), (angles,), np.zeros(3)),
        {"angles": NONFINITE})
    # peg
    add("PegParams", _kw(pm.PegParams), {"hole_w": NONPOS, "peg_w": NONPOS, "camera_z": NONPOS,
                                         "peg_height": NEG, "pixel": NONPOS, "edge_noise": NEG,
                                         "false_positive": PROB, "start_radius": NEG,
                                         "random_step": NEG, "camera_x": NONFINITE})
    add("uniform_pose", _kw(pm.uniform_pose, radius=1.0, rot_deg=1.0, n=3,
                            rng=np.random.default_rng(0)), {"radius": NEG, "rot_deg": NEG})
    # plane
    add("FeedbackLoop", _kw(plm.FeedbackLoop), {"goal_radius": NONPOS, "step": NONPOS,
                                               "sigma_sense": NEG, "sigma_vel": NEG,
                                               "k_sigma": NONPOS})
    add("PlaneEpisodes", _kw(plm.PlaneEpisodes, loop, start=5.0), {"start": NEG})
    add("step_for_zero", _kw(pla.step_for_zero), {"target": NONPOS, "tol": NONPOS})
    add("zero_velocity_radius", _kw(pla.zero_velocity_radius, loop),
        {"a_max": NONPOS, "tol": NONPOS})
    add("bessel_time", _kw(pd.bessel_time, 5.0, goal_radius=1.0, outer=80.0),
        {"goal_radius": NONPOS, "outer": NONPOS, "sigma2": NONPOS})
    add("brownian_interval_time", _kw(pd.brownian_interval_time, 0.5, mu=0.1, sigma2=1.0, b=1.0),
        {"mu": NONFINITE, "sigma2": NONPOS, "b": NONPOS})
    add("drift_bound", _kw(pd.drift_bound, diffusion, goal_radius=1.0, start=5.0),
        {"goal_radius": NONPOS, "start": NEG})
    add("loop_diffusion", _kw(pd.loop_diffusion, loop, n_grid=200),
        {"r_min": NEG, "outer": NONPOS})
    add("passage_time", _kw(pd.passage_time, diffusion, goal_radius=1.0, start=5.0, n_grid=200),
        {"goal_radius": NONPOS, "start": NEG, "outer": NONPOS})
    add("convergence_times", _kw(ps.convergence_times, loop, start=5.0, n_episodes=4,
                                 horizon=10, rng=0), {"start": NEG})
    add("sample_trajectories", _kw(ps.sample_trajectories, loop, start=5.0, n=2, horizon=5,
                                   rng=0), {"start": NEG})
    # preimage
    add("backchain", _kw(bc.backchain, scene, start=(4.7, 1.5, 5.3, 2.0), directions_deg=(0, 90,
                                                                               180, 270)),
        {"half_angle_deg": NEG, "margin": NEG, "min_area": NEG})
    add("demo_scene", _kw(bc.demo_scene), {"friction": NEG})
    add("VelocityCone", _kw(cones.VelocityCone, direction=0.0, half_angle=0.1),
        {"direction": NONFINITE, "half_angle": NEG})
    add("GearModel", _kw(gg.GearModel, (12, 20)), {"module": NONPOS, "backlash": NEG,
                                                  "pressure_angle_deg": NEG,
                                                  "addendum": NONPOS, "dedendum": NONPOS})
    add("clearance", _kw(gg.clearance, gears, np.zeros(2), np.zeros(2)), {"dy": NONPOS})
    add("flat_sieve_scene", _kw(sieve.flat_sieve_scene, hole=1.0, period=4.0, height=1.0),
        {"hole": NEG, "period": NONPOS, "height": NONPOS, "thickness": NONPOS,
         "friction": NEG, "half_angle": NEG})
    add("nonuniform_sieve_scene", _kw(sieve.nonuniform_sieve_scene, hole=1.0, period=4.0,
                                      eps=0.1), {"hole": NONPOS, "period": NONPOS, "eps": NEG,
                                                 "height": NONPOS, "friction": NEG})
    add("strip_bound_closed_form", _kw(sieve.strip_bound_closed_form, hole=1.0, period=4.0,
                                       half_angle=0.2, height=1.0),
        {"hole": NEG, "period": NONPOS, "half_angle": NEG, "height": NONPOS})
    add("triangle_area_closed_form", _kw(sieve.triangle_area_closed_form, hole=1.0,
                                         half_angle=0.2), {"hole": NEG, "half_angle": NEG})
    add("trapezoid_sieve_scene", _kw(sieve.trapezoid_sieve_scene),
        {"period": NONPOS, "bottom": NONPOS, "top": NEG, "depth": NONPOS, "height": NONPOS,
         "friction": NEG})
    # design
    add("Continuous", _kw(space.Continuous, "x", low=0.0, high=1.0),
        {"low": NONFINITE, "high": NONFINITE})
    add("random_walk_time", _kw(dp.random_walk_time, goal_radius=1.0, step=0.5, start=5.0,
                                outer=20.0, sigma_vel=0.1),
        {"goal_radius": NONPOS, "step": NONPOS, "start": NEG, "outer": NONPOS,
         "sigma_vel": NEG})
    add("sensor_for_speedup", _kw(dp.sensor_for_speedup, goal_radius=1.0, speedup=2.0),
        {"goal_radius": NONPOS, "speedup": NONPOS, "low": NONPOS, "high": NONPOS,
         "start": NEG, "outer": NONPOS})
    add("plane_time", _kw(dp.plane_time, {"goal_radius": 1.0, "sigma_sense": 2.0, "step": 0.5},
                          n_grid=100),
        {"start": NEG, "outer": NONPOS})
    # learn
    add("clopper_pearson", _kw(lc.clopper_pearson, np.array([1]), np.array([4]), alpha=0.05),
        {"alpha": PROB})
    add("weissman_radius", _kw(lc.weissman_radius, np.array([4]), 2, delta=0.05),
        {"delta": PROB})
    return out


CASES: list[Case] = _cases()
