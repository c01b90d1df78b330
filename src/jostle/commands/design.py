"""``jostle design PROBLEM``: choose the system so that it converges fast (thesis §6.2.3, issue 16).

Built-in problems: ``sensor-partition`` (``--task FILE --readings K``), ``peg-camera``,
``plane-sensor``, ``part-shape``, ``sieve-hole``, ``gear-backlash``.  ``--param NAME=LO:HI``
varies a parameter over a range, ``--param NAME=VALUE`` fixes it.
"""

from __future__ import annotations

import argparse
from typing import Any

from jostle.commands._common import OK, emit_json, format_table, save_plot

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``design`` command to ``sub``."""
    from jostle.design.problem import METHODS
    from jostle.design.problems import OBJECTIVES, PROBLEMS

    objs = sorted({o for d in OBJECTIVES.values() for o in d})
    p = sub.add_parser("design", help="design from convergence analysis: sensors, cameras, parts "
                       "(thesis §6.2.3)", description=__doc__)
    p.add_argument("problem", metavar="PROBLEM", help=f"one of {', '.join(PROBLEMS)}")
    p.add_argument("--param", action="append", default=[], metavar="NAME=LO:HI",
                   help="vary a parameter over [LO, HI] (or fix it: NAME=VALUE); repeatable")
    p.add_argument("--objective", default=None, help=f"objective ({', '.join(objs)}; default: the "
                   "problem's first)")
    p.add_argument("--method", default=None, help=f"optimiser ({', '.join(METHODS)}; default auto)")
    p.add_argument("--budget", type=int, default=None,
                   help="objective evaluations to spend (default 41 exact, 160 Monte Carlo)")
    p.add_argument("--episodes", type=int, default=None,
                   help="Monte-Carlo episodes per replicate (peg-camera, sieve-hole)")
    p.add_argument("--task", default=None, help="task file (sensor-partition)")
    p.add_argument("--readings", type=int, default=None, help="sensor readings K (sensor-partition)")
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--backend", default="serial", help="serial or dask (default serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="Dask scheduler address (default: a LocalCluster)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="store every evaluation in DIR and reuse those already there")
    p.add_argument("--plot", default=None, help="write the landscape figure (PNG)")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(func=_design)


def _design(args: argparse.Namespace) -> int:
    from jostle._validate import check_choice
    from jostle.commands._common import check_output_path
    from jostle.design.problems import run
    from jostle.design.space import parse_param
    from jostle.errors import ParameterError
    from jostle.mc.backends import BACKENDS

    check_choice("--backend", args.backend, BACKENDS)
    if args.scheduler is not None and args.backend != "dask":
        raise ParameterError(f"--scheduler={args.scheduler!r} given with --backend={args.backend}; "
                             "use --backend dask")
    if args.budget is not None and not 1 <= args.budget <= 100_000:
        raise ParameterError(f"--budget={args.budget}: expected an integer in [1, 100000]")
    if args.readings is not None and not 1 <= args.readings <= 64:
        raise ParameterError(f"--readings={args.readings}: expected an integer in [1, 64]")
    if args.method is not None:
        from jostle.design.problem import METHODS

        check_choice("--method", args.method, METHODS)
    if args.resume is not None:
        check_output_path(args.resume, "--resume", kind="dir")
    if args.plot is not None:
        check_output_path(args.plot, "--plot", kind="file")
    params = [parse_param(t) for t in args.param]
    res = run(args.problem, objective=args.objective, params=params, task=args.task,
              readings=args.readings, episodes=args.episodes, budget=args.budget, seed=args.seed,
              method=args.method, backend=args.backend, scheduler=args.scheduler,
              resume=args.resume)
    if args.plot:
        save_plot(res.plot(), args.plot)
    if args.json:
        emit_json(res.to_dict())
        return OK
    rows: list[list[Any]] = [["problem", res.problem], ["objective", f"{res.objective} ({res.sense})"],
                             ["method", res.method], ["best design", _fmt(res.best_params)],
                             ["best value", res.best_value]]
    if res.ci95 is not None:
        rows.append(["95% interval", f"[{res.ci95[0]:.6g}, {res.ci95[1]:.6g}]"])
    if res.runner_up is not None:
        ru = res.runner_up
        rows.append(["runner-up", f"{_fmt(ru['params'])}: {ru['value']:.6g}"])
        d = ru.get("difference_ci95")
        rows.append(["best - runner-up", f"{ru['difference']:.6g}" + (
            f"  paired 95% [{d[0]:.4g}, {d[1]:.4g}]" if d is not None else "")])
    if res.lower_bound is not None:
        rows.append(["proven bound", res.lower_bound])
    rows.append(["evaluations", res.evaluations])
    print(format_table(rows, header=["design", "value"]))
    print(f"seed {args.seed}")
    return OK


def _fmt(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())
