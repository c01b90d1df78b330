"""``jostle peg run|experiment|compare``: the camera-guided peg-in-hole (thesis ch. 1.1).

Also :func:`foundation_solver` (re-exported from :mod:`jostle.solvers`), which solves the
experiment's quadrant-level Markov chain (a :class:`~jostle.model.Task`) with the foundation's
engine: it lives above ``analysis`` in the layer order, because the simulator in
``jostle.continuous`` may not import the analysis engine (design §1.11).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from jostle.commands._common import OK, emit_json, format_table, print_usage, save_plot

__all__ = ["foundation_solver", "register"]


from jostle.solvers import foundation_solver

_PARAM_HELP = {
    "hole_w": "hole width along x (mm, 31.75)", "hole_h": "hole height along y (mm, 19)",
    "peg_w": "peg width (mm, 31)", "peg_h": "peg height in the plane (mm, 18)",
    "camera_x": "camera centre x (mm)", "camera_y": "camera centre y (mm)",
    "camera_z": "camera height above the plate (mm)",
    "peg_height": "height of the occluding peg above the plate (mm)",
    "random_step": "largest random translation (mm, thesis 2.5)",
    "calib_rot_deg": "sd of the calibration's rotation bias (deg)",
    "calib_scale": "sd of the calibration's relative scale bias",
    "calib_offset": "sd of the rotation axis offset (mm)",
}


def _add_params(p: argparse.ArgumentParser) -> None:
    from jostle.continuous.peg.model import STRATEGIES, PegParams

    g = p.add_argument_group("model parameters (defaults: PegParams; see docs/peg.md)")
    for f in fields(PegParams):
        if not f.init or f.name == "strategy":
            continue
        g.add_argument(f"--{f.name.replace('_', '-')}", dest=f"p_{f.name}", type=float,
                       default=None, metavar="V",
                       help=_PARAM_HELP.get(f.name, f"(default {getattr(PegParams, f.name)})"))
    g.add_argument("--strategy", choices=STRATEGIES, default=None,
                   help="randomized (thesis), deterministic (fixed fallback), spiral")


def _params(args: argparse.Namespace) -> Any:
    from jostle.continuous.peg.model import PegParams

    changes = {k[2:]: v for k, v in vars(args).items() if k.startswith("p_") and v is not None}
    if getattr(args, "strategy", None):
        changes["strategy"] = args.strategy
    return PegParams().replace(**changes)


def register(sub: Any) -> None:
    """Add the ``peg`` topic group to the CLI's subparsers."""
    peg = sub.add_parser("peg", help="camera-guided peg-in-hole with random motions (ch. 1.1)",
                         description="Simulate the thesis's randomized peg-in-hole (ch. 1.1).")
    psub = peg.add_subparsers(dest="peg_command", metavar="SUBCOMMAND")

    run = psub.add_parser("run", help="one run, motion by motion")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "THETA_DEG"),
                     default=None, help="start pose (default: random in the start disc)")
    run.add_argument("--horizon", type=int, default=300)
    run.add_argument("--json", action="store_true")
    run.add_argument("--figure", type=Path, default=None,
                     help="write the trajectory (and the start scene beside it) as PNG")
    _add_params(run)
    run.set_defaults(func=_run)

    exp = psub.add_parser("experiment", help="motions to insertion by start quadrant")
    exp.add_argument("--trials", type=int, default=10_000)
    exp.add_argument("--seed", type=int, default=0)
    exp.add_argument("--horizon", type=int, default=300)
    exp.add_argument("--json", action="store_true")
    exp.add_argument("--figures", type=Path, default=None,
                     help="folder for the scene, trajectories, start-plane and histogram PNGs")
    _add_params(exp)
    exp.set_defaults(func=_experiment)

    cmp_ = psub.add_parser("compare", help="randomized vs deterministic loop vs spiral search")
    cmp_.add_argument("--trials", type=int, default=2000)
    cmp_.add_argument("--seed", type=int, default=0)
    cmp_.add_argument("--horizon", type=int, default=300)
    cmp_.add_argument("--fallback-angles", type=float, nargs="+", default=[0, 90, 180, 270],
                      metavar="DEG", help="directions of the deterministic fallback motion")
    cmp_.add_argument("--keep-false-positives", action="store_true",
                      help="keep the false-slit rate (default: 0, so cycles show as censored)")
    cmp_.add_argument("--json", action="store_true")
    cmp_.add_argument("--figure", type=Path, default=None)
    _add_params(cmp_)
    cmp_.set_defaults(func=_compare)
    peg.set_defaults(func=lambda args: print_usage(peg))


def _run(args: argparse.Namespace) -> int:
    from jostle.continuous.peg import trajectories

    params = _params(args)
    start = None
    if args.start is not None:
        start = np.array([[args.start[0], args.start[1], math.radians(args.start[2])]])
    tr = trajectories(params, n_episodes=1, horizon=args.horizon, rng=args.seed, start=start)[0]
    if args.figure is not None:
        from jostle.plotting.peg import plot_scene, plot_trajectories

        save_plot(plot_trajectories([tr], params), args.figure)
        scene = args.figure.with_name(args.figure.stem + "-scene.png")
        save_plot(plot_scene(params, tr.poses[0], rng=args.seed), scene)
    if args.json:
        emit_json({"seed": args.seed, **tr.to_dict(), "params": params.to_dict()})
        return OK
    rows = []
    for i, kind in enumerate([*tr.kinds, "recognise" if tr.outcome == "inserted" else "-"]):
        p = tr.poses[min(i, len(tr.poses) - 1)]
        rows.append([i + 1, float(p[0]), float(p[1]), math.degrees(float(p[2])), kind])
    print(format_table(rows, header=["pass", "x mm", "y mm", "theta deg", "action"]))
    print(f"{tr.outcome} after {tr.motions} motions (start quadrant {tr.start_quadrant}, "
          f"seed {args.seed})")
    return OK


def _experiment(args: argparse.Namespace) -> int:
    from jostle.continuous.peg import experiment

    params = _params(args)
    exp = experiment(params, n_episodes=args.trials, horizon=args.horizon, rng=args.seed,
                     markov_solver=foundation_solver)
    if args.figures is not None:
        _experiment_figures(exp, args.figures, seed=args.seed)
    d = exp.to_dict()
    if args.json:
        emit_json(d)
        return OK
    rows = [[q, v["trials"], v["mean_motions"], f"[{v['ci95'][0]:.2f}, {v['ci95'][1]:.2f}]",
             v["median_motions"], v["markov"], v["censored"], v["false_recognitions"]]
            for q, v in d["quadrants"].items()]
    print(format_table(rows, header=["start", "trials", "mean motions", "95% CI", "median",
                                     "markov", "censored", "false slit"]))
    cam = d["camera"]
    print(f"camera offset towards {cam['offset_quadrant']}; fast quadrant {d['fast_quadrant']} "
          f"(diagonally opposite: {cam['opposite_quadrant']})")
    print(f"overall mean {d['overall_mean_motions']:.2f}, others {d['others_mean_motions']:.2f}, "
          f"Markov estimate {d['markov_estimate']:.2f}, never inserted {d['never_inserted']} "
          f"of {d['trials']} (seed {args.seed})")
    return OK


def _experiment_figures(exp: Any, folder: Path, *, seed: int) -> None:
    from jostle.continuous.peg import trajectories
    from jostle.plotting.peg import (
        plot_histograms,
        plot_scene,
        plot_start_plane,
        plot_trajectories,
    )

    params = exp.trials.params
    folder.mkdir(parents=True, exist_ok=True)
    save_plot(plot_scene(params, (4.0, 3.0, 0.01), rng=seed), folder / "peg-scene-blind.png")
    save_plot(plot_scene(params, (-4.0, -3.0, 0.01), rng=seed), folder / "peg-scene-clear.png")
    trs = trajectories(params, n_episodes=6, rng=seed)
    save_plot(plot_trajectories(trs, params), folder / "peg-trajectories.png")
    save_plot(plot_start_plane(exp.trials), folder / "peg-start-plane.png")
    save_plot(plot_histograms(exp), folder / "peg-histograms.png")


def _compare(args: argparse.Namespace) -> int:
    from jostle.continuous.peg import compare

    params = _params(args)
    res = compare(params, n_episodes=args.trials, horizon=args.horizon, rng=args.seed,
                  fallback_angles_deg=args.fallback_angles,
                  false_positive=None if args.keep_false_positives else 0.0)
    if args.figure is not None:
        from jostle.plotting.peg import plot_comparison

        save_plot(plot_comparison(res), args.figure)
    d = res.to_dict()
    if args.json:
        emit_json({"seed": args.seed, "strategies": d})
        return OK
    rows = []
    for k, v in d.items():
        qs = v["quadrants"]
        rows.append([k, v["overall_mean_motions"], *[qs[q]["mean_motions"] for q in qs],
                     v["never_inserted"], v["censored"]])
    print(format_table(rows, header=["strategy", "mean", "Q1", "Q2", "Q3", "Q4", "never in",
                                     "censored"]))
    print(f"{args.trials} runs per strategy, same starts and calibrations (seed {args.seed}); "
          "means over inserted runs")
    return OK
