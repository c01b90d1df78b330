"""``jostle plane``: the planar sense-or-randomize loop (thesis ch. 5).

Subcommands: ``thresholds`` (8.1 and 15.1), ``velocity`` (figure 1.9 and a0), ``times`` (diffusion
against simulation at one point), ``sweep`` (grids of goal radii, starts and biases, serial or on
Dask, resumable), ``simulate`` (time distribution and sample trajectories).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from jostle.commands._common import OK, emit_json, format_table, info, print_usage, save_plot
from jostle.errors import ParameterError

__all__ = ["register"]


def _floats(text: str) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected comma-separated numbers, e.g. 0.5,1,3"
        ) from None
    if not vals:
        raise argparse.ArgumentTypeError(f"{text!r}: expected at least one number")
    return vals


def _add_errors(p: argparse.ArgumentParser) -> None:
    from jostle.continuous.noise import THESIS_SIGMA_SENSE, THESIS_SIGMA_VEL

    p.add_argument("--sigma-sense", type=float, default=THESIS_SIGMA_SENSE,
                   help="sensing standard deviation per axis (thesis: 7/3)")
    p.add_argument("--sigma-vel", type=float, default=THESIS_SIGMA_VEL,
                   help="velocity-error sd relative to the commanded speed (thesis: 1/6)")
    p.add_argument("--k-sigma", type=float, default=3.0,
                   help="standard deviations per worst-case bound (default 3)")


def _add_loop(p: argparse.ArgumentParser) -> None:
    from jostle.continuous.plane import DEFAULT_STEP, MOTIONS

    _add_errors(p)
    p.add_argument("--step", type=float, default=DEFAULT_STEP,
                   help=f"step length L per iteration (default {DEFAULT_STEP}; ours)")
    p.add_argument("--motion", choices=MOTIONS, default="direction",
                   help="random-motion law (ours; the thesis's is unknown)")
    p.add_argument("--dim", type=int, default=2, help="dimension (2; 3 for the extension)")


def _add_run(p: argparse.ArgumentParser, *, trials: int) -> None:
    p.add_argument("--trials", type=int, default=trials, help="episodes per point")
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--horizon", type=int, default=200_000,
                   help="step limit per episode; longer runs are censored")
    p.add_argument("--backend", choices=("serial", "dask"), default="serial")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster workers")


def _loop(args: argparse.Namespace, goal_radius: float = 1.0) -> Any:
    from jostle.continuous.plane import FeedbackLoop

    return FeedbackLoop(goal_radius=goal_radius, step=args.step, motion=args.motion,
                        sigma_sense=args.sigma_sense, sigma_vel=args.sigma_vel,
                        k_sigma=args.k_sigma, dim=args.dim)


def register(sub: Any) -> None:
    """Add the ``plane`` topic group to ``sub``."""
    plane = sub.add_parser("plane", help="planar sense-or-randomize feedback loop (thesis ch. 5)",
                           description=__doc__)
    ps = plane.add_subparsers(dest="plane_command", metavar="SUBCOMMAND")

    p = ps.add_parser("thresholds", help="guaranteed-progress thresholds (thesis 8.1 and 15.1)")
    _add_errors(p)
    p.add_argument("--json", action="store_true", help='print {"sensed": X, "true": Y}')
    p.set_defaults(func=_thresholds)

    p = ps.add_parser("velocity", help="expected radial velocity and its zero a0 (figure 1.9)")
    _add_loop(p)
    p.add_argument("--a-max", type=float, default=20.0, help="largest distance of the curve")
    p.add_argument("--points", type=int, default=81, help="points of the curve")
    p.add_argument("--mc-samples", type=int, default=0,
                   help="also estimate the drift by Monte Carlo with this many samples per point")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte-Carlo estimate")
    p.add_argument("--plot", default=None, metavar="PNG", help="write the figure here")
    p.add_argument("--json", action="store_true", help='print {"a0": A, "curve": [[a, v], ...]}')
    p.set_defaults(func=_velocity)

    p = ps.add_parser("times", help="expected convergence time: diffusion and simulation")
    _add_loop(p)
    p.add_argument("--goal-radius", type=float, required=True)
    p.add_argument("--start", type=float, required=True, help="start distance from the origin")
    p.add_argument("--outer", type=float, default=80.0, help="reflecting radius of the diffusion")
    _add_run(p, trials=2000)
    p.add_argument("--json", action="store_true",
                   help='print {"diffusion": T, "simulated": {"mean", "ci95", "trials"}}')
    p.set_defaults(func=_times)

    p = ps.add_parser("sweep", help="convergence times over goal radii x starts x biases")
    _add_loop(p)
    p.add_argument("--goal-radii", type=_floats, default=[0.5, 1.0, 3.0, 5.0, 8.0])
    p.add_argument("--starts", type=_floats, default=[10.0, 20.0])
    p.add_argument("--biases", type=_floats, default=[0.0],
                   help="sensor-bias magnitudes (along the first axis; starts then uniform on "
                   "the circle)")
    p.add_argument("--outer", type=float, default=80.0)
    _add_run(p, trials=2000)
    p.add_argument("--store", default=None, metavar="DIR",
                   help="keep finished chunks here; a rerun resumes from them")
    p.add_argument("--plot", default=None, metavar="PNG")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_sweep)

    p = ps.add_parser("simulate", help="time distribution and sample trajectories")
    _add_loop(p)
    p.add_argument("--goal-radius", type=float, required=True)
    p.add_argument("--start", type=float, required=True)
    _add_run(p, trials=2000)
    p.add_argument("--trajectories", type=int, default=8, help="sample paths to plot")
    p.add_argument("--plot", default=None, metavar="PNG", help="trajectory figure")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_simulate)

    plane.set_defaults(func=lambda args: print_usage(plane))


def _thresholds(args: argparse.Namespace) -> int:
    from jostle.continuous.noise import (
        GaussianSensing,
        ProportionalVelocityError,
        guaranteed_thresholds,
        worst_case_thresholds,
    )

    s = GaussianSensing(sigma=args.sigma_sense)
    v = ProportionalVelocityError(rel_sigma=args.sigma_vel)
    th = guaranteed_thresholds(s, v, k_sigma=args.k_sigma)
    if args.json:
        emit_json({"sensed": th.sensed, "true": th.true})
        return OK
    num = worst_case_thresholds(s, v, k_sigma=args.k_sigma)
    print(format_table([["closed form", th.sensed, th.true],
                        ["worst-case search", num.sensed, num.true]],
                       header=["method", "sensed", "true"]))
    print(f"bounds: sensing radius {th.sensing_radius:g}, relative velocity error "
          f"{th.velocity_bound:g} (k_sigma={args.k_sigma:g})")
    return OK


def _velocity(args: argparse.Namespace) -> int:
    from jostle.continuous.plane import (
        estimate_radial_moments,
        radial_moments,
        zero_velocity_radius,
    )

    loop = _loop(args)
    if args.points < 2 or not (args.a_max > 0):
        raise ParameterError(f"--points={args.points} --a-max={args.a_max}: expected at least "
                             "2 points and a positive distance")
    a = np.linspace(0.0, args.a_max, args.points)
    a[0] = min(args.a_max / (10 * args.points), 0.05)
    m = radial_moments(loop, a)
    a0 = zero_velocity_radius(loop)
    est = None
    if args.mc_samples:
        est = estimate_radial_moments(loop, a[:: max(1, args.points // 20)],
                                      n_samples=args.mc_samples, rng=args.seed)
    if args.plot:
        from jostle.plotting.plane import plot_radial_velocity

        h = plot_radial_velocity(m, estimate=est, a0=a0)
        save_plot(h, args.plot)
    if args.json:
        emit_json({"a0": a0, "curve": [[float(x), float(y)] for x, y in zip(m.a, m.drift)]})
        return OK
    print(f"a0 = {a0:.6g}  (step {loop.step:g}, motion {loop.motion}, dim {loop.dim}; "
          f"thesis figure 1.9: about 3)")
    try:
        from jostle.continuous.plane import step_for_zero

        print(f"step giving a0 = 3 with this motion law and these errors: "
              f"{step_for_zero(3.0, motion=loop.motion, loop=loop):.4g}")
    except ParameterError as exc:
        info(f"no step length gives a0 = 3 here ({exc})")
    rows = [[float(x), float(y), float(v), float(p)]
            for x, y, v, p in zip(m.a, m.drift, m.variance, m.p_directed)]
    print(format_table(rows, header=["a", "radial velocity", "radial variance", "P(directed)"]))
    if est is not None:
        lo, hi = est.ci95("drift")
        print(format_table([[float(x), float(y), float(a), float(b)]
                            for x, y, a, b in zip(est.a, est.drift, lo, hi)],
                           header=["a", "MC velocity", "ci95 lo", "ci95 hi"]))
    return OK


def _times(args: argparse.Namespace) -> int:
    from jostle.continuous.plane import convergence_times
    from jostle.continuous.plane.diffusion import loop_diffusion, passage_time

    loop = _loop(args, args.goal_radius)
    res = convergence_times(loop, args.start, n_episodes=args.trials, horizon=args.horizon,
                            rng=args.seed, backend=args.backend, scheduler=args.scheduler,
                            n_workers=args.workers)
    t_diff = math.nan
    if args.start <= args.outer:
        t_diff = passage_time(loop_diffusion(loop, outer=args.outer), args.goal_radius,
                              args.start, outer=args.outer)
    if args.json:
        emit_json({"diffusion": t_diff, "simulated": {"mean": res.mean, "ci95": list(res.ci95),
                                                      "trials": res.n_episodes}})
        return OK
    lo, hi = res.ci95
    print(f"goal radius {args.goal_radius:g}, start {args.start:g}, step {loop.step:g}, "
          f"motion {loop.motion}, dim {loop.dim}, seed {args.seed}")
    print(f"diffusion (reflecting at {args.outer:g}): {t_diff:.6g} steps")
    print(f"simulated: mean {res.mean:.6g} steps, 95% CI [{lo:.6g}, {hi:.6g}], "
          f"{res.n_episodes} trials, {res.n_censored} censored at {res.horizon}")
    return OK


def _sweep(args: argparse.Namespace) -> int:
    from jostle.continuous.plane.diffusion import time_grid

    loop = _loop(args)
    tg = time_grid(loop, args.goal_radii, args.starts, biases=args.biases,
                   n_episodes=args.trials, horizon=args.horizon, rng=args.seed,
                   outer=args.outer, backend=args.backend, scheduler=args.scheduler,
                   n_workers=args.workers, store=args.store)
    if args.plot:
        from jostle.plotting.plane import plot_convergence_times

        h = plot_convergence_times(tg, bias=min(args.biases))
        save_plot(h, args.plot)
    if args.store:
        info(f"store {args.store}: {tg.n_loaded} chunks loaded, {tg.n_computed} computed")
    if args.json:
        d = tg.to_dict()
        d["seed"] = args.seed
        emit_json(d)
        return OK
    rows = []
    for r in tg.rows:
        s = r.simulated
        q50, q90 = s.quantiles([0.5, 0.9])
        rows.append([r.goal_radius, r.start, r.bias, r.diffusion, r.drift_bound,
                     s.mean, s.ci95[0], s.ci95[1], q50, q90, s.n_censored])
    print(f"step {loop.step:g}, motion {loop.motion}, dim {loop.dim}, {args.trials} trials per "
          f"point, seed {args.seed}, backend {tg.backend}")
    print(format_table(rows, header=["goal", "start", "bias", "diffusion", "drift bound",
                                     "sim mean", "ci lo", "ci hi", "median", "q90",
                                     "censored"]))
    return OK


def _simulate(args: argparse.Namespace) -> int:
    from jostle.continuous.plane import convergence_times, sample_trajectories

    loop = _loop(args, args.goal_radius)
    res = convergence_times(loop, args.start, n_episodes=args.trials, horizon=args.horizon,
                            rng=args.seed, backend=args.backend, scheduler=args.scheduler,
                            n_workers=args.workers)
    if args.plot:
        from jostle.plotting.plane import plot_trajectories

        tr = sample_trajectories(loop, args.start, n=max(1, args.trajectories),
                                 horizon=min(args.horizon, 5000), rng=args.seed)
        h = plot_trajectories(tr)
        save_plot(h, args.plot)
    summary = res.summary() | {"seed": args.seed, "loop": loop.to_dict(), "start": args.start}
    if args.json:
        emit_json(summary)
        return OK
    q = summary["quantiles"]
    print(f"goal radius {args.goal_radius:g}, start {args.start:g}, step {loop.step:g}, "
          f"motion {loop.motion}, dim {loop.dim}, seed {args.seed}")
    print(f"mean {res.mean:.6g} steps, 95% CI [{res.ci95[0]:.6g}, {res.ci95[1]:.6g}], "
          f"sd {res.std:.6g}; {res.n_censored} of {res.n_episodes} censored at {res.horizon}")
    print(format_table([[k, v] for k, v in q.items()], header=["quantile", "steps"]))
    return OK
