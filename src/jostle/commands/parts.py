"""``jostle parts rest|orient|shake``: parts that orient themselves (thesis §1.4.6, §1.4.11).

The bridged tasks of :mod:`jostle.continuous.parts.analysis` are analysed above the continuous
layer (which may not import ``jostle.analysis`` or ``jostle.planning``, design §1.11), by
:func:`orient_crosscheck` (jostle's guaranteed planner on the squeezing problem) and
:func:`shake_analysis` (the shake-until-sensed loop's certified expected shakes, its time to
success, the simulated loop, the planner's best mix of taps and shakes).  Both live in
:mod:`jostle.report.sections.parts`, shared by the report and this CLI, and are re-exported here.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from jostle.commands._common import OK, emit_json, format_table, print_usage, save_plot
from jostle.report.sections.parts import (
    jaw_error_analysis,
    orient_crosscheck,
    shake_analysis,
    tilt_analysis,
)

__all__ = ["jaw_error_analysis", "orient_crosscheck", "register", "shake_analysis", "tilt_analysis"]


# --- the CLI -------------------------------------------------------------------------------------
def register(sub: Any) -> None:
    """Add the ``parts`` topic group to the CLI's subparsers."""
    parts = sub.add_parser("parts", help="parts that orient themselves: rest, squeeze, shake, tilt",
                           description="Resting distributions, sensorless squeezing and "
                           "shake/tap loops of planar parts (docs/parts.md).")
    psub = parts.add_subparsers(dest="parts_command", metavar="SUBCOMMAND")
    part_help = ("a part file (.toml/.json, format jostle-part/1), a built-in name, or for rest a "
                 "3-D part: box-AxBxC or a mesh file (.stl/.obj/.ply, extra mesh)")

    rest = psub.add_parser("rest", help="the resting distribution of a part")
    rest.add_argument("part", metavar="PART", help=part_help)
    rest.add_argument("--model", choices=("quasi-static", "physics"), default="quasi-static")
    rest.add_argument("--drops", type=int, default=2000, help="physics drops (default 2000)")
    rest.add_argument("--restitution", type=float, default=0.2)
    rest.add_argument("--friction", type=float, default=0.6)
    rest.add_argument("--height", type=float, default=0.5,
                      help="drop height over the floor, in part diameters (physics)")
    rest.add_argument("--seed", type=int, default=0)
    rest.add_argument("--json", action="store_true")
    rest.add_argument("--figure", type=Path, default=None)
    rest.set_defaults(func=_rest)

    orient = psub.add_parser("orient", help="the shortest sensorless squeeze plan (Goldberg)")
    orient.add_argument("part", metavar="PART", help=part_help)
    orient.add_argument("--json", action="store_true")
    orient.add_argument("--crosscheck", action="store_true",
                        help="also run jostle's guaranteed planner on the discretised problem")
    orient.add_argument("--jaw-error", type=float, nargs="+", default=None, metavar="DEG",
                        help="jaw angle errors ±ε (degrees): the largest ε with a guaranteed "
                             "plan, and the randomized plan with a pose check at each ε")
    orient.add_argument("--figure", type=Path, default=None)
    orient.set_defaults(func=_orient)

    shake = psub.add_parser("shake", help="shake and tap until a target pose is sensed")
    shake.add_argument("part", metavar="PART", help=part_help)
    shake.add_argument("--target", type=int, required=True, metavar="POSE",
                       help="target pose index (see `jostle parts rest`)")
    shake.add_argument("--sensor", choices=("none", "camera", "sets"), default="none")
    shake.add_argument("--tap-energy", type=float, default=None,
                       help="mean tap energy as a height (default: the median barrier)")
    shake.add_argument("--vibration", type=float, default=20.0, metavar="DEG",
                       help="amplitude of the vibration's random tilt (degrees, default 20)")
    shake.add_argument("--episodes", type=int, default=20_000)
    shake.add_argument("--seed", type=int, default=0)
    shake.add_argument("--json", action="store_true")
    shake.add_argument("--figure", type=Path, default=None)
    shake.set_defaults(func=_shake)

    tilt = psub.add_parser("tilt", help="tray tilting: the guaranteed or a randomized plan")
    tilt.add_argument("part", metavar="PART", help=part_help)
    tilt.add_argument("--tray", type=float, nargs=2, required=True, metavar=("W", "H"),
                      help="tray width and height (the part's units)")
    tilt.add_argument("--slop", type=float, default=2.0, metavar="DEG",
                      help="settling ambiguity (degrees, default 2; the adversary's)")
    tilt.add_argument("--check", type=int, default=0, metavar="N",
                      help="check the transition model against N pymunk trials (extra physics)")
    tilt.add_argument("--seed", type=int, default=0)
    tilt.add_argument("--json", action="store_true")
    tilt.add_argument("--figure", type=Path, default=None)
    tilt.set_defaults(func=_tilt)
    parts.set_defaults(func=lambda args: print_usage(parts))


_MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb")


def _rest_3d(args: argparse.Namespace) -> int:
    from jostle.continuous.parts.mesh import (
        box_part,
        descent_distribution_3d,
        mesh_part,
        resting_distribution_3d,
    )
    from jostle.errors import ParameterError

    if args.model == "physics":
        raise ParameterError("--model physics: the physics check is planar only; expected "
                             "quasi-static for a 3-D part")
    part = box_part(args.part) if args.part.startswith("box-") else mesh_part(args.part)
    dist = resting_distribution_3d(part)
    d = dist.to_dict()
    d["model"] = "quasi-static"
    if args.json:
        emit_json(d)
        return OK
    desc = descent_distribution_3d(part)
    rows = [[f.pose, ", ".join(f"{x:.4f}" for x in f.down), f.height, f.probability,
             float(desc.probabilities[i])] for i, f in enumerate(dist.faces)]
    print(format_table(rows, header=["pose", "down (part frame)", "height", "solid angle",
                                     "sphere descent"]))
    print(f"part {part.name!r}: {len(part.vertices)} vertices; solid-angle-and-toppling model "
          f"(exact) and descent on the sphere (accuracy {desc.accuracy:.3f})")
    return OK


def _rest(args: argparse.Namespace) -> int:
    from jostle.continuous.parts import resting_distribution
    from jostle.io.parts import resolve_part

    if args.part.startswith("box-") or args.part.lower().endswith(_MESH_SUFFIXES):
        return _rest_3d(args)
    part = resolve_part(args.part)
    dist = resting_distribution(part)
    if args.model == "physics":
        from jostle.continuous.parts.physics import DropParams, physical_distribution

        phys = physical_distribution(part, DropParams(restitution=args.restitution,
                                                      friction=args.friction,
                                                      height=args.height),
                                     n_drops=args.drops, rng=args.seed)
        if args.figure is not None:
            from jostle.plotting.parts import plot_rest_comparison

            save_plot(plot_rest_comparison(phys), args.figure)
        if args.json:
            emit_json(phys.to_dict())
            return OK
        rows = [[p.pose, p.down_angle_deg, p.height, p.probability, float(phys.probabilities[i]),
                 f"[{phys.ci95[i][0]:.3f}, {phys.ci95[i][1]:.3f}]"]
                for i, p in enumerate(dist.poses)]
        print(format_table(rows, header=["pose", "down deg", "height", "quasi-static", "physics",
                                         "95% CI"]))
        print(f"{phys.n_drops} pymunk drops, restitution {args.restitution:g}, friction "
              f"{args.friction:g}, height {args.height:g} diameters; {phys.unsettled} unsettled "
              f"(seed {args.seed})")
        return OK
    if args.figure is not None:
        from jostle.plotting.parts import plot_resting

        save_plot(plot_resting(dist), args.figure)
    if args.json:
        emit_json(dist.to_dict())
        return OK
    rows = [[p.pose, p.down_angle_deg, p.height, p.probability, p.edge] for p in dist.poses]
    print(format_table(rows, header=["pose", "down deg", "height", "probability", "hull edge"]))
    print(f"part {part.name!r}: {part.n_vertices} vertices ({len(part.hull)} on the hull), "
          f"centre of mass {np.round(np.asarray(part.com), 6).tolist()}, quasi-static model")
    return OK


def _orient(args: argparse.Namespace) -> int:
    from jostle.continuous.parts import squeeze_function, squeeze_plan
    from jostle.io.parts import resolve_part

    part = resolve_part(args.part)
    s = squeeze_function(part)
    plan = squeeze_plan(s)
    d = plan.to_dict()
    if args.crosscheck:
        d["crosscheck"] = orient_crosscheck(s)
    if args.jaw_error:
        d["jaw_error"] = jaw_error_analysis(s, eps_deg=tuple(args.jaw_error))
    if args.figure is not None:
        from jostle.plotting.parts import plot_squeeze

        save_plot(plot_squeeze(plan), args.figure)
    if args.json:
        emit_json(d)
        return OK
    rows = [[i + 1, a] for i, a in enumerate(d["plan_deg"])]
    print(format_table(rows, header=["squeeze", "closing direction deg"]))
    print(f"part {part.name!r}: {plan.length} squeezes leave every orientation at "
          f"{d['final_orientation_deg']:.6g} deg (mod {d['period_deg']:.6g}); "
          f"{s.n_steps} stable orientations per period")
    if args.crosscheck:
        c = d["crosscheck"]
        length = c["length"] if math.isinf(c["length"]) else int(c["length"])
        print(f"guaranteed planner over knowledge states: {length} squeezes "
              f"({c['knowledge_states']} knowledge states, {c['n_actions']} actions)")
    if args.jaw_error:
        j = d["jaw_error"]
        print(format_table([[r["eps_deg"], r["guaranteed_squeezes"],
                             r["randomized_expected_squeezes"]] for r in j["rows"]],
                           header=["jaw error ± deg", "guaranteed squeezes",
                                   "random angle + pose check (expected)"]))
        print(f"a guaranteed plan exists up to ε = {j['eps_star_deg']:.4g} deg "
              f"(bisection to {j['tol_deg']:g} deg)")
    return OK


def _shake(args: argparse.Namespace) -> int:
    from jostle.continuous.parts import ShakeModel, resting_distribution
    from jostle.io.parts import resolve_part

    part = resolve_part(args.part)
    dist = resting_distribution(part)
    model = ShakeModel.from_distribution(dist, tap_energy=args.tap_energy,
                                         vibration_deg=args.vibration)
    res = shake_analysis(model, args.target, sensor=args.sensor, n_episodes=args.episodes,
                         rng=args.seed)
    res["seed"] = args.seed
    if args.figure is not None:
        from jostle.plotting.parts import plot_time_to_success

        save_plot(plot_time_to_success(res), args.figure)
    if args.json:
        emit_json(res)
        return OK
    h = res["hard_shake"]
    print(f"part {part.name!r}, target pose {args.target} (p = {h['probability']:.6g}), "
          f"sensor {args.sensor}")
    rows = [["closed form 1/p", h["closed_form"]],
            ["certified engine", h["certified"]["value"]],
            ["simulated mean", h["simulated"]["mean"]],
            ["median / p90 / p99", f"{h['time_to_success']['median']:g} / "
             f"{h['time_to_success']['p90']:g} / {h['time_to_success']['p99']:g}"]]
    print(format_table(rows, header=["hard shakes until sensed", "value"]))
    mix = res["best_mix"]
    if "strategy" in mix:
        print(format_table([[k, v, mix["expected_by_pose"][k]] for k, v in mix["strategy"].items()],
                           header=["pose", "best action", "expected steps"]))
    if "expected_from_drop" in mix:
        print(f"best mix ({mix['method']}): {mix['expected_from_drop']:.6g} expected steps from a "
              "drop")
    print(f"tap model (ours): mean tap energy {res['tap_energy']:.6g} (a height); vibration (ours): "
          f"tilt ±{model.vibration_deg:g} deg; seed {args.seed}")
    return OK


def _tilt(args: argparse.Namespace) -> int:
    from jostle.io.parts import resolve_part

    part = resolve_part(args.part)
    res = tilt_analysis(part, (args.tray[0], args.tray[1]), slop_deg=args.slop,
                        check_trials=args.check, rng=args.seed)
    res["seed"] = args.seed
    if args.figure is not None:
        from jostle.plotting.parts import plot_tilt_storyboard

        save_plot(plot_tilt_storyboard(res, part), args.figure)
    if args.json:
        emit_json(res)
        return OK
    if res["guaranteed_exists"]:
        rows = [[i + 1, "{" + ", ".join(st["knowledge"]) + "}", st["action"]]
                for i, st in enumerate(res["storyboard"])]
        print(format_table(rows, header=["step", "knowledge state", "action"]))
        print(f"part {part.name!r}: guaranteed plan of {res['tilts']} tilts ends at "
              f"{res['final_state']} (contact@orientation deg, sensorless)")
    else:
        r = res["randomized"]
        print(f"part {part.name!r}: no guaranteed tilting plan; {r['strategy']}: "
              f"{r['expected_tilts']:.6g} expected tilts (target {r['target']})")
    if "pymunk_check" in res:
        c = res["pymunk_check"]
        print(f"pymunk check: {c['agree']} of {c['n_checked']} trials agree with the model "
              f"({c['unsettled']} unsettled; damping {c['damping']:g})")
    return OK
