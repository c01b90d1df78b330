"""``jostle navigate WORLD --strategy ...``: a mobile robot and randomized escapes (thesis abstract, §1.4.11).

Simulates the strategy in the continuous world (:mod:`jostle.continuous.navigation.sim`) and analyses
the discretised task with the certified engine: the trap set (cells from which the goal is never
reached), the probability of reaching the goal and the expected steps from the start.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from jostle.commands._common import OK, emit_json, format_table, info, save_plot

__all__ = ["register"]

#: Discretised tasks above this many states are analysed only when asked (``--analysis yes``).
AUTO_ANALYSIS_STATES: int = 300_000


def register(sub: Any) -> None:
    """Add the ``navigate`` command to the CLI's subparsers."""
    from jostle.continuous.navigation.model import STRATEGIES

    p = sub.add_parser("navigate", help="a mobile robot: potential fields, navigation functions, "
                       "randomized escapes", description="Simulate a navigation strategy in a world and "
                       "analyse its discretised task (trap set, P(reach), expected steps).")
    p.add_argument("world", help="built-in (u-trap, box-canyon, comb, narrow-passage, "
                   "random-polygons-SEED, maze-WxH-SEED) or a .map/.npy/.png/.toml/.json file")
    p.add_argument("--strategy", choices=STRATEGIES, default="feedback")
    p.add_argument("--eta", type=float, default=8.0, help="noise amplitude (noise; slope of the well = 1)")
    p.add_argument("--walk", type=int, default=30, help="random-walk length (rpp)")
    p.add_argument("--sigma-sense", type=float, default=1.0, help="position sensing error, cells (feedback)")
    p.add_argument("--sigma-ctrl", type=float, default=0.1, help="direction error, radians (feedback)")
    p.add_argument("--step", type=float, default=1.0, help="step length, cells")
    p.add_argument("--start", type=float, nargs=2, metavar=("ROW", "COL"), default=None)
    p.add_argument("--goal", type=float, nargs=2, metavar=("ROW", "COL"), default=None)
    p.add_argument("--goal-radius", type=float, default=1.0, help="goal radius in cells (with --goal)")
    p.add_argument("--trials", type=int, default=2000)
    p.add_argument("--horizon", type=int, default=20_000, help="steps per run before it is censored")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sub", type=int, default=1, help="sub-cells per cell side in the discretised task")
    p.add_argument("--analysis", choices=("auto", "yes", "no"), default="auto",
                   help=f"analyse the discretised task (auto: up to {AUTO_ANALYSIS_STATES} states)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--figure", type=Path, default=None, help="the world, potential, traps and runs (PNG)")
    p.set_defaults(func=_navigate)


def _fin(x: float) -> Any:
    return x if math.isfinite(x) else "inf"


def _navigate(args: argparse.Namespace) -> int:
    from jostle._validate import check_int, check_real
    from jostle.commands._common import check_output_path
    from jostle.continuous.navigation.model import navigation_params
    from jostle.continuous.navigation.sim import nav_init, nav_step
    from jostle.io.worlds import load_world
    from jostle.mc import simulate
    from jostle.solvers import analyse_navigation

    check_int("--trials", args.trials, minimum=1, maximum=10**7)
    check_int("--horizon", args.horizon, minimum=1, maximum=10**8)
    check_int("--seed", args.seed, minimum=0)
    check_int("--sub", args.sub, minimum=1, maximum=16)
    check_real("--goal-radius", args.goal_radius, positive=True)
    if args.trials * 24 > 4e9:
        raise_limit(args.trials)
    if args.figure is not None:
        check_output_path(args.figure, "--figure")
    world = load_world(args.world, start=args.start, goal=args.goal, goal_radius=args.goal_radius)
    params = navigation_params(world, strategy=args.strategy, step=args.step, eta=args.eta,
                               walk=args.walk, sigma_sense=args.sigma_sense, sigma_ctrl=args.sigma_ctrl)
    sim = simulate(nav_step, nav_init, params, n_episodes=args.trials, horizon=args.horizon, rng=args.seed)
    n_states = int(world.free.sum()) * args.sub**2 * (params.walk if args.strategy == "rpp" else 1)
    analysis: dict[str, Any] | None = None
    if args.analysis == "yes" or (args.analysis == "auto" and n_states <= AUTO_ANALYSIS_STATES):
        analysis = analyse_navigation(params, sub=args.sub)
    elif args.analysis == "auto":
        info(f"analysis skipped: {n_states} states > {AUTO_ANALYSIS_STATES} (use --analysis yes)")
    censored = int(sim.n_censored)
    rec: dict[str, Any] = {
        "world": world.name, "strategy": args.strategy, "trials": args.trials, "seed": args.seed,
        "horizon": args.horizon, "success_rate": 1.0 - censored / args.trials,
        "mean_steps": sim.mean, "ci95": list(sim.ci95), "censored": censored,
        "mean_is_lower_bound": censored > 0, "params": params.to_dict(), "world_info": world.to_dict(),
        "analysis": None if analysis is None else {
            "p_reach_worst": analysis["p_reach_worst"],
            "expected_steps_worst": _fin(analysis["expected_steps_worst"]),
            "trap_cells": analysis["trap_cells"], "start_trapped": analysis["start_trapped"],
            "states": analysis["states"], "sub": analysis["sub"]},
    }
    if args.figure is not None:
        from jostle.continuous.navigation.sim import sample_paths
        from jostle.plotting.navigation import plot_world

        paths = sample_paths(params, n=6, horizon=min(args.horizon, 3000), rng=args.seed)
        save_plot(plot_world(params, paths=paths), args.figure)
    if args.json:
        emit_json(rec)
        return OK
    rows: list[list[Any]] = [["world", world.name], ["strategy", args.strategy],
                             ["success rate (simulated)", rec["success_rate"]],
                             ["mean steps (simulated)" + (" >=" if censored else ""), sim.mean],
                             ["95% CI", f"[{sim.ci95[0]:.4g}, {sim.ci95[1]:.4g}]"],
                             ["censored runs", censored]]
    if analysis is not None:
        rows += [["P(reach), discretised (certified)", analysis["p_reach_worst"]],
                 ["expected steps, discretised (certified)", analysis["expected_steps_worst"]],
                 ["trap cells", analysis["trap_cells"]], ["start in the trap set", analysis["start_trapped"]]]
    print(format_table(rows, header=["quantity", "value"]))
    return OK


def raise_limit(trials: int) -> None:
    """Refuse a run whose per-episode state would not fit in memory."""
    from jostle.errors import StateLimitError

    raise StateLimitError(f"--trials {trials}: {trials * 24 / 1e9:.1f} GB of robot state; expected at most "
                          "about 4 GB")
