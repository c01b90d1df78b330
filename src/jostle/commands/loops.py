"""``jostle loops drawer|tap|needle|key``: loops around probabilistic actions (thesis §1.2).

Each subcommand builds the loop's mechanics (:mod:`jostle.continuous.loops`), computes the
per-attempt success probability from them, analyses the loop's jostle task with the certified
engine (expected attempts), and simulates the mechanics with the Monte-Carlo engine beside it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from jostle.commands._common import OK, emit_json, format_table, print_usage, save_plot

__all__ = ["loop_report", "register"]

_DEFAULTS = {"trials": 20_000, "seed": 0, "horizon": 100_000}


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--trials", type=int, default=_DEFAULTS["trials"], help="simulated loops")
    p.add_argument("--seed", type=int, default=_DEFAULTS["seed"])
    p.add_argument("--horizon", type=int, default=_DEFAULTS["horizon"],
                   help="attempt limit per simulated loop (runs still going are censored)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--figure", type=Path, default=None,
                   help="write the loop's figure (jamming diagram or success curve) as PNG")


def _slot_args(p: argparse.ArgumentParser, *, depth: float) -> None:
    g = p.add_argument_group("slot (part width 1; see docs/loops.md)")
    g.add_argument("--width", type=float, default=1.0, help="part width d")
    g.add_argument("--clearance", type=float, default=0.01, help="slot width minus part width")
    g.add_argument("--mu", type=float, default=0.3, help="Coulomb friction at the walls")
    g.add_argument("--depth", type=float, default=depth, help="contact depth ℓ (two-point contact)")


def register(sub: Any) -> None:
    """Add the ``loops`` topic group to the CLI's subparsers."""
    top = sub.add_parser("loops", help="loops around probabilistic actions: drawer, tap, needle, key",
                         description="Loops around probabilistic actions (thesis §1.2): per-attempt "
                         "success from the mechanics, expected attempts certified, loops simulated.")
    lsub = top.add_subparsers(dest="loops_command", metavar="SUBCOMMAND")

    d = lsub.add_parser("drawer", help="a jammed drawer jiggled while pushed")
    _slot_args(d, depth=0.6)
    d.add_argument("--push-angle", type=float, default=20.0, help="nominal force direction (deg)")
    d.add_argument("--push-moment", type=float, default=-2.5, help="nominal moment M/(r F_z)")
    d.add_argument("--angle-amp", type=float, default=10.0, help="jiggle of the direction (deg)")
    d.add_argument("--moment-amp", type=float, default=1.5, help="jiggle of the moment")
    _common(d)
    d.set_defaults(func=_drawer)

    t = lsub.add_parser("tap", help="a wedged part released by random taps")
    _slot_args(t, depth=0.2)
    t.add_argument("--gain", type=float, default=0.1, help="depth gained per unit axial impulse")
    t.add_argument("--hold", type=float, default=1.5, help="lateral impulse the wedge absorbs")
    t.add_argument("--j-max", type=float, default=2.0, help="largest tap impulse")
    _common(t)
    t.set_defaults(func=_tap)

    n = lsub.add_parser("needle", help="threading a needle under sensing and control errors")
    n.add_argument("--eye", type=float, default=0.8, help="eye width")
    n.add_argument("--thread", type=float, default=0.3, help="thread width")
    n.add_argument("--sigma-sense", type=float, default=0.25, help="sensing error sd")
    n.add_argument("--sigma-vel", type=float, default=0.1, help="proportional control error sd")
    n.add_argument("--start", type=float, default=2.0, help="initial lateral offset")
    n.add_argument("--cells", type=int, default=201, help="cells of the discretised offset chain")
    _common(n)
    n.set_defaults(func=_needle)

    k = lsub.add_parser("key", help="inserting a key: oscillating approach, then jiggle")
    k.add_argument("--hole", type=float, default=0.5, help="keyhole capture width")
    k.add_argument("--sigma", type=float, default=1.0, help="lateral offset sd after the approach")
    k.add_argument("--amplitude", type=float, default=None,
                   help="oscillation amplitude (default: the best one)")
    k.add_argument("--t-approach", type=float, default=1.0, help="time of a straight approach")
    k.add_argument("--t-per-amp", type=float, default=1.0, help="extra time per unit amplitude")
    _common(k)
    k.set_defaults(func=_key)
    top.set_defaults(func=lambda args: print_usage(top))


def _check_run(args: argparse.Namespace) -> None:
    from jostle._validate import check_int

    check_int("--trials", args.trials, minimum=1, maximum=10**8)
    check_int("--seed", args.seed, minimum=0)
    check_int("--horizon", args.horizon, minimum=1, maximum=10**9)


def _slot(args: argparse.Namespace) -> Any:
    from jostle.continuous.loops import Slot

    return Slot(width=args.width, clearance=args.clearance, mu=args.mu, depth=args.depth)


def _certified(task: Any) -> float:
    from jostle.analysis import expected_steps
    from jostle.induced import induce
    from jostle.strategy import uniform

    return float(expected_steps(induce(task, uniform(task)), adversary="worst").start)


def _simulate(step: Any, init: Any, params: Any, args: argparse.Namespace) -> Any:
    from jostle.mc import simulate

    return simulate(step, init, params, n_episodes=args.trials, horizon=args.horizon, rng=args.seed)


def loop_report(name: str, p: float, expected: float, sim: Any, params: dict[str, Any],
                extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON record of a loop (issue 14's schema) with the simulated mean and its CI."""
    out: dict[str, Any] = {
        "task": name, "p_attempt": p, "p_attempt_ci95": None,
        "expected_attempts": expected if math.isfinite(expected) else "inf",
        "simulated_mean": sim.mean, "simulated_ci95": list(sim.ci95),
        "simulated_censored": int(sim.n_censored), "params": params,
    }
    if extra:
        out.update(extra)
    return out


def _emit(args: argparse.Namespace, rec: dict[str, Any], rows: list[list[Any]]) -> int:
    if args.json:
        emit_json(rec)
    else:
        print(format_table(rows, header=["quantity", "value"]))
    return OK


def _drawer(args: argparse.Namespace) -> int:
    from jostle.continuous.loops import Drawer, drawer_curve, drawer_step, loop_init, loop_task

    _check_run(args)
    drawer = Drawer(slot=_slot(args), push_angle=args.push_angle, push_moment=args.push_moment,
                    angle_amp=args.angle_amp, moment_amp=args.moment_amp)
    p = drawer.p_attempt()
    exp = _certified(loop_task("drawer", p, action="jiggle-push"))
    sim = _simulate(drawer_step, loop_init, drawer, args)
    curve = drawer_curve(drawer)
    if args.figure is not None:
        from jostle.plotting.loops import plot_jamming

        save_plot(plot_jamming(drawer, curve), args.figure)
    rec = loop_report("drawer", p, exp, sim, drawer.to_dict(), {"jiggle_scale": curve.to_dict()})
    rows = [["p per attempt (quadrature)", p], ["expected attempts (certified)", exp],
            ["simulated mean attempts", sim.mean], ["simulated 95% CI", _ci(sim)],
            ["nominal push jammed", not bool(drawer.slides_at(drawer.push_angle, drawer.push_moment))],
            ["best jiggle scale", curve.best_amplitude], ["best p", curve.best_p]]
    return _emit(args, rec, rows)


def _tap(args: argparse.Namespace) -> int:
    from jostle.continuous.loops import Tap, loop_init, loop_task, tap_curve, tap_step

    _check_run(args)
    tap = Tap(slot=_slot(args), gain=args.gain, hold=args.hold, j_max=args.j_max)
    p = tap.p_attempt()
    exp = _certified(loop_task("tap", p, action="tap"))
    sim = _simulate(tap_step, loop_init, tap, args)
    curve = tap_curve(tap)
    if args.figure is not None:
        from jostle.plotting.loops import plot_curve

        save_plot(plot_curve(curve, xlabel="largest tap impulse j_max"), args.figure)
    rec = loop_report("tap", p, exp, sim, tap.to_dict(), {"j_max_curve": curve.to_dict()})
    rows = [["wedged (depth < mu d)", tap.slot.wedged], ["p per tap (quadrature)", p],
            ["expected taps (certified)", exp], ["simulated mean taps", sim.mean],
            ["simulated 95% CI", _ci(sim)]]
    return _emit(args, rec, rows)


def _needle(args: argparse.Namespace) -> int:
    from jostle._validate import check_int
    from jostle.continuous.loops import Needle, needle_init, needle_step, needle_task

    _check_run(args)
    check_int("--cells", args.cells, minimum=3, maximum=5001)
    needle = Needle(eye=args.eye, thread=args.thread, sigma_sense=args.sigma_sense,
                    sigma_vel=args.sigma_vel, start=args.start)
    p = float(needle.p_attempt(needle.start))
    exp = _certified(needle_task(needle, n_cells=args.cells))
    sim = _simulate(needle_step, needle_init, needle, args)
    if args.figure is not None:
        from jostle.plotting.loops import plot_needle

        save_plot(plot_needle(needle), args.figure)
    rec = loop_report("needle", p, exp, sim, needle.to_dict(),
                      {"guaranteed": needle.guaranteed(), "worst_offset": needle.worst_offset(needle.start),
                       "half_clearance": needle.half, "cells": args.cells})
    rows = [["guaranteed strategy (k-sigma bounds)", needle.guaranteed()],
            ["p first attempt (quadrature)", p], ["expected attempts (certified chain)", exp],
            ["simulated mean attempts", sim.mean], ["simulated 95% CI", _ci(sim)]]
    return _emit(args, rec, rows)


def _key(args: argparse.Namespace) -> int:
    from jostle.continuous.loops import Key, key_step, loop_init, loop_task

    _check_run(args)
    key = Key(hole=args.hole, sigma=args.sigma, t_approach=args.t_approach, t_per_amp=args.t_per_amp)
    best_a, best_t = key.best_amplitude()
    amp = best_a if args.amplitude is None else args.amplitude
    p = float(key.p_attempt(amp))
    exp = _certified(loop_task("key", p, action="approach"))
    sim = _simulate(key_step, loop_init, (key, float(amp)), args)
    if args.figure is not None:
        from jostle.plotting.loops import plot_key

        save_plot(plot_key(key), args.figure)
    straight = float(key.attempt_time(0.0) / key.p_attempt(0.0))
    rec = loop_report("key", p, exp, sim, {**key.to_dict(), "amplitude": amp},
                      {"best_amplitude": best_a, "best_expected_time": best_t,
                       "straight_expected_time": straight,
                       "oscillation_helps": list(key.helps_range() or []) or None,
                       "jiggle_p_attempt": key.jiggle.p_attempt(),
                       "expected_time": float(key.expected_time(amp))})
    rows = [["amplitude", amp], ["p per approach (closed form)", p],
            ["expected approaches (certified)", exp], ["simulated mean approaches", sim.mean],
            ["simulated 95% CI", _ci(sim)], ["expected approach time, straight", straight],
            ["expected approach time, best amplitude", best_t]]
    return _emit(args, rec, rows)


def _ci(sim: Any) -> str:
    lo, hi = sim.ci95
    return f"[{lo:.4g}, {hi:.4g}]"
