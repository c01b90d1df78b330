"""``jostle preimage``: preimages, sieves, gears and backchaining (thesis §1.2.3, ch. 4).

Subcommands: ``sieve`` (perfect a/b, strong-preimage bound, Monte Carlo), ``nonuniform`` (local
against randomized starts on a badly built sieve), ``gears`` (the meshing region from the tooth
outlines: p, its stripes, 1/p and the twirl-and-try loop), ``backchain`` (multi-step preimage
chains, else SELECT guessing).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from jostle.commands._common import OK, emit_json, format_table, save_plot

__all__ = ["register"]


def _add_seed(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")


def register(sub: Any) -> None:
    """Add the ``preimage`` topic group to ``sub``."""
    top = sub.add_parser("preimage", help="preimages, sieves, gears, backchaining (thesis §1.2, "
                         "ch. 4)", description=__doc__)
    ps = top.add_subparsers(dest="preimage_command", metavar="SUBCOMMAND")

    p = ps.add_parser("sieve", help="sieve in configuration space: a/b, strong-preimage bound, MC",
                      description="Uniform starts in a strip of height H above one period of a "
                      "configuration-space sieve (hole A per period B) move straight down with "
                      "a velocity error cone of half-angle T.")
    p.add_argument("--hole", type=float, required=True, help="hole length A")
    p.add_argument("--period", type=float, required=True, help="period B")
    p.add_argument("--cone-deg", type=float, default=10.0, help="cone half-angle T (degrees)")
    p.add_argument("--height", type=float, default=None, help="strip height H (default B)")
    p.add_argument("--trials", type=int, default=20000, help="Monte-Carlo motions (0: none)")
    p.add_argument("--friction", type=float, default=1.0,
                   help="Coulomb coefficient (default 1: flat tops stick for cones up to 45°)")
    p.add_argument("--thickness", type=float, default=None, help="slab thickness (default B/10)")
    p.add_argument("--error-law", choices=("uniform", "normal"), default="uniform",
                   help="law of the random velocity error inside the cone (ours)")
    p.add_argument("--plot", default=None, help="write the C-space sieve with preimages (PNG)")
    p.add_argument("--field-plot", default=None,
                   help="write the Monte-Carlo probability field (PNG)")
    _add_seed(p)
    p.set_defaults(func=_sieve)

    p = ps.add_parser("nonuniform", help="non-uniform sieve: local (a±e)/b against randomized a/b")
    p.add_argument("--hole", type=float, default=1.0, help="mean hole length a")
    p.add_argument("--period", type=float, default=4.0, help="period b")
    p.add_argument("--eps", type=float, default=0.6, help="hole error e, 0 < e < min(a, b-a)")
    p.add_argument("--n-each", type=int, default=4, help="periods of each type")
    p.add_argument("--trials", type=int, default=20000, help="simulated motions per start law")
    _add_seed(p)
    p.set_defaults(func=_nonuniform)

    p = ps.add_parser("gears", help="meshing two gears from their tooth outlines: p, stripes, 1/p",
                      description="Two spur gears (polygonal involute or trapezoidal teeth) are "
                      "brought together along the line of centres from orientations (alpha, beta) "
                      "by pure translation; an attempt succeeds when the working centre distance "
                      "is reached without the outlines overlapping.  The success region is "
                      "computed on a grid of one period cell; p is its area.")
    p.add_argument("--teeth", type=int, nargs=2, metavar=("N", "M"), required=True,
                   help="tooth counts of the two gears (3..400)")
    p.add_argument("--backlash", type=float, default=0.5,
                   help="circular backlash b, in the length unit of --module (default 0.5)")
    p.add_argument("--profile", default="involute", help="tooth profile: involute or trapezoid")
    p.add_argument("--pressure-angle", type=float, default=20.0,
                   help="pressure angle / trapezoid flank angle in degrees (default 20)")
    p.add_argument("--module", type=float, default=1.0, help="module m (default 1)")
    p.add_argument("--addendum", type=float, default=1.0, help="addendum in modules (default 1)")
    p.add_argument("--dedendum", type=float, default=1.25,
                   help="dedendum in modules (default 1.25)")
    p.add_argument("--grid", type=int, default=None,
                   help="cells per axis of the period cell (default 128)")
    p.add_argument("--dy", type=float, default=None,
                   help="line spacing of the swept-region collision test (default module/400)")
    p.add_argument("--loop", type=int, default=0,
                   help="also simulate this many twirl-and-try loops")
    p.add_argument("--plot", default=None, help="write the success region on the torus (PNG)")
    _add_seed(p)
    p.set_defaults(func=_gears)

    p = ps.add_parser("backchain", help="multi-step preimage backchaining, else SELECT guessing",
                      description="Backchain strong preimages from the goal of the demo scene (a "
                      "slot in a floor, a ledge) over commanded directions; if no chain covers "
                      "the start region, solve the SELECT linear program.")
    p.add_argument("--start", type=float, nargs=4, metavar=("X0", "Y0", "X1", "Y1"),
                   default=(1.0, 2.0, 2.0, 2.8), help="start region box")
    p.add_argument("--cone-deg", type=float, default=5.0, help="cone half-angle (degrees)")
    p.add_argument("--directions", type=int, default=12,
                   help="number of commanded directions, evenly spaced (default 12)")
    p.add_argument("--depth", type=int, default=2, help="longest chain explored")
    p.add_argument("--friction", type=float, default=1.5, help="Coulomb coefficient")
    p.add_argument("--margin", type=float, default=0.05, help="subgoal shrink distance")
    p.add_argument("--loop", type=int, default=0,
                   help="also simulate this many guessing loops (when SELECT is used)")
    p.add_argument("--plot", default=None, help="write the chain regions figure (PNG)")
    _add_seed(p)
    p.set_defaults(func=_backchain)


def _sieve(args: argparse.Namespace) -> int:
    from jostle.continuous.preimage import VelocityCone, probability_field
    from jostle.continuous.preimage.sieve import analyse_sieve, flat_sieve_scene

    height = args.period if args.height is None else args.height
    cone = VelocityCone.from_degrees(-90.0, args.cone_deg)
    scene = flat_sieve_scene(hole=args.hole, period=args.period, height=height,
                             thickness=args.thickness, friction=args.friction,
                             half_angle=cone.half_angle)
    res = analyse_sieve(scene, cone, window=(0.0, args.period), height=height,
                        trials=args.trials, rng=args.seed, error_law=args.error_law,
                        params={"hole": args.hole, "period": args.period, "seed": args.seed})
    if args.plot:
        from jostle.plotting.preimage import plot_sieve

        save_plot(plot_sieve(res), args.plot)
    if args.field_plot:
        from jostle.plotting.preimage import plot_probability_field

        b = args.period
        field = probability_field(scene, cone, bounds=(-b, 0.0, 2 * b, height), shape=(40, 120),
                                  n_samples=48, rng=args.seed, error_law=args.error_law)
        save_plot(plot_probability_field(field), args.field_plot)
    if args.json:
        emit_json(res.to_dict())
        return OK
    mc = res.monte_carlo
    rows = [["perfect control (a/b)", res.perfect],
            [f"strong-preimage bound (cone {args.cone_deg:g}°)", res.strong_preimage_bound]]
    if mc is not None:
        rows.append([f"Monte Carlo ({mc.n} motions, {args.error_law} error)",
                     f"{mc.p:.6g}  [{mc.ci95[0]:.4g}, {mc.ci95[1]:.4g}]"])
    print(format_table(rows, header=["probability of passing the sieve", "value"]))
    print(f"seed {args.seed}")
    return OK


def _nonuniform(args: argparse.Namespace) -> int:
    from jostle.continuous.preimage.sieve import analyse_nonuniform_sieve

    res = analyse_nonuniform_sieve(hole=args.hole, period=args.period, eps=args.eps,
                                   n_each=args.n_each, trials=args.trials, rng=args.seed)
    if args.json:
        emit_json(res.to_dict())
        return OK
    a, b, e = args.hole, args.period, args.eps
    rows = [["local start, Type One region", res.local_type_one, (a + e) / b],
            ["local start, Type Two region", res.local_type_two, (a - e) / b],
            ["randomized start, whole sieve", res.randomized, a / b]]
    for row, key in zip(rows, ("type_one", "type_two", "randomized")):
        if key in res.monte_carlo:
            row.append(res.monte_carlo[key].p)
    hdr = ["start", "strong preimage (perfect control)", "formula", "simulated"]
    print(format_table(rows, header=hdr[: len(rows[0])]))
    print(f"seed {args.seed}")
    return OK


def _gears(args: argparse.Namespace) -> int:
    from jostle._validate import check_int
    from jostle.continuous.preimage.gears import GearModel, analyse_gears, simulate_twirl_loop

    model = GearModel((args.teeth[0], args.teeth[1]), module=args.module, backlash=args.backlash,
                      profile=args.profile, pressure_angle_deg=args.pressure_angle,
                      addendum=args.addendum, dedendum=args.dedendum)
    loops = check_int("--loop", args.loop, minimum=0, maximum=10**7)
    res = analyse_gears(model, grid=args.grid, dy=args.dy, rng=args.seed)
    out = res.to_dict()
    loop = None
    if loops > 0:
        loop = simulate_twirl_loop(res, n_episodes=loops, rng=args.seed)
        out["loop"] = loop.to_dict()
    if args.plot:
        from jostle.plotting.preimage import plot_gear_stripes

        save_plot(plot_gear_stripes(res), args.plot)
    if args.json:
        emit_json(out)
        return OK
    n, m = model.teeth
    cf = out["conjugate_p"]
    rows: list[list[Any]] = [
        ["p (success area / 4π², collision geometry)", f"{res.p:.6g} ± {res.p_se:.2g}"],
        ["expected attempts 1/p", res.expected_attempts],
        ["stripes in [0, 2π)²", res.stripes],
        ["components on the torus", res.torus_components],
        ["stripe slope dβ/dα", res.slope],
        ["b/(π m) (involute conjugate action)", "n/a" if cf is None else cf],
        ["grid (one period cell), line spacing dy", f"{res.grid} x {res.grid}, {res.dy:.3g}"]]
    if loop is not None:
        rows.append([f"simulated loop ({loop.n_episodes} runs)",
                     f"{loop.mean_attempts:.4g}  [{loop.ci95[0]:.4g}, {loop.ci95[1]:.4g}]"])
    print(format_table(rows, header=[f"gears {n} x {m}, {model.profile}, backlash "
                                     f"{model.backlash:g}", "value"]))
    print(f"seed {args.seed}")
    return OK


def _backchain(args: argparse.Namespace) -> int:
    from jostle.continuous.preimage.backchain import (
        backchain,
        demo_scene,
        simulate_guessing_loop,
    )
    from jostle.errors import ParameterError

    if args.directions < 1:
        raise ParameterError(f"--directions {args.directions}: expected at least 1")
    dirs = [360.0 * k / args.directions for k in range(args.directions)]
    res = backchain(demo_scene(friction=args.friction), tuple(args.start),
                    half_angle_deg=args.cone_deg, directions_deg=dirs, depth=args.depth,
                    margin=args.margin)
    out = res.to_dict()
    loop = None
    if args.loop > 0 and res.select is not None and math.isfinite(res.select.expected_trials):
        loop = simulate_guessing_loop(res, n_episodes=args.loop, rng=args.seed)
        out["loop"] = loop.to_dict()
    if args.plot:
        from jostle.plotting.preimage import plot_backchain

        save_plot(plot_backchain(res), args.plot)
    if args.json:
        out["seed"] = args.seed
        emit_json(out)
        return OK
    if res.chain is not None:
        print("guaranteed chain: " + " -> ".join(f"{d:g} deg" for d in res.chain.directions))
    else:
        sel = res.select
        print("no guaranteed chain from the start region")
        if sel is None or not math.isfinite(sel.expected_trials):
            area = 0.0 if sel is None else sel.uncovered_area
            print(f"no guessing strategy either: area {area:.4g} of the start region is "
                  f"covered by no chain")
        else:
            rows = [[" -> ".join(f"{d:g}" for d in res.nodes[i].directions), float(q)]
                    for i, q in zip(res.candidates, sel.q) if q > 1e-9]
            print(format_table(rows, header=["chain (deg)", "SELECT probability"]))
            print(f"worst-case success per trial {sel.value:.6g}; expected trials "
                  f"{sel.expected_trials:.6g}")
            print(f"uniform start: success per trial {sel.uniform_start_success:.6g} (best single"
                  f" chain {sel.best_single_success:.6g})")
            if loop is not None:
                print(f"simulated loop from the worst start ({loop.n_episodes} runs): "
                      f"{loop.mean_trials:.4g} [{loop.ci95[0]:.4g}, {loop.ci95[1]:.4g}] trials")
    print(f"{len(res.nodes) - 1} chains explored (depth {args.depth}); seed {args.seed}")
    return OK
