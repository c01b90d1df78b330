"""Core subcommands: ``analyze``, ``export``, ``reproduce`` (the foundation, issue 2)."""

from __future__ import annotations

import argparse
import math
from fractions import Fraction
from typing import Any

import numpy as np

from jostle.commands._common import CHECK_FAILED, OK, emit_json, format_table, info
from jostle.commands._model_files import add_model_arguments, is_model_file, load_model_task

__all__ = ["analyze_report", "register"]


def register(sub: Any) -> None:
    """Add the core subcommands to ``sub``."""
    p = sub.add_parser("analyze", help="exact convergence analysis of a task under a strategy",
                       description="Qualitative reachability, worst/best expected steps and the "
                       "time-to-success distribution of TASK under a strategy.")
    p.add_argument("task", metavar="TASK",
                   help="task file (.toml or .json), or a model file: Storm DRN (.drn) or PRISM "
                   "explicit (.tra with .lab) with --goal LABEL")
    add_model_arguments(p)
    p.add_argument("--strategy", default="uniform",
                   help="uniform (default), a strategy named in the task file, or a strategy file")
    p.add_argument("--exact", action="store_true", help="exact rational results (small models)")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.add_argument("--horizon", type=int, default=None,
                   help="time-to-success horizon in steps (default: until the tail is < 1e-9)")
    p.add_argument("--tol", type=float, default=1e-9,
                   help="certified tolerance: relative for expected steps, absolute for "
                   "probabilities (relative with --relative)")
    p.add_argument("--relative", action="store_true",
                   help="certify P(reach) to a relative gap: upper - lower <= tol * lower at "
                   "every state (small probabilities keep their digits)")
    p.set_defaults(func=_analyze)

    e = sub.add_parser("export", help="export a task under a strategy (PRISM, DRN, DOT)",
                       description="Write the induced model (adversary choices as nondeterminism) "
                       "for PRISM/Storm, Storm's explicit DRN format, or Graphviz DOT.")
    e.add_argument("task", metavar="TASK")
    e.add_argument("--strategy", default="uniform")
    e.add_argument("--to", choices=("prism", "drn", "dot"), required=True)
    e.add_argument("-o", "--output", required=True, metavar="FILE")
    e.add_argument("--steps", type=int, default=10,
                   help="k for the bounded property Pmin=? [F<=m \"goal\"] (PRISM)")
    e.set_defaults(func=_export)

    r = sub.add_parser("reproduce", help="recompute the thesis's results into a report folder",
                       description="Build every thesis example, compute its figures and compare "
                       "them with the thesis's stated values; writes index.html, results.json and "
                       "PNG figures.")
    r.add_argument("--out", default="jostle-report", metavar="DIR")
    r.add_argument("--quick", action="store_true", help="smaller runs (under a minute)")
    r.add_argument("--seed", type=int, default=20261213)
    r.add_argument("--only", default=None, help="comma-separated topics to run (default all)")
    r.add_argument("--refit", action="store_true",
                   help="re-run every cached calibration fit and use its result (default: the "
                   "values declared in the models)")
    r.set_defaults(func=_reproduce)


def _max_gap(reach: Any, relative: bool) -> float:
    """The largest certified gap of P(reach) over the states: ``upper - lower``, or relative
    to ``lower`` (where the value is positive)."""
    w = np.asarray(reach.upper, dtype=float) - np.asarray(reach.lower, dtype=float)
    if not relative:
        return float(w.max(initial=0.0))
    lo = np.asarray(reach.lower, dtype=float)
    pos = np.asarray(reach.upper, dtype=float) > 0
    return float((w[pos] / np.where(lo[pos] > 0, lo[pos], np.inf)).max(initial=0.0)) \
        if not (pos & (lo <= 0)).any() else float("inf")


def _fmt_exact(x: Fraction | None) -> str:
    return "inf" if x is None else str(x)


def analyze_report(task: Any, strategy: Any, *, exact: bool = False, tol: float = 1e-9,
                   horizon: int | None = None, relative: bool = False) -> dict[str, Any]:
    """Everything ``jostle analyze`` prints, as a dictionary (also used by the report)."""
    from jostle.analysis import analyze
    from jostle.induced import induce

    ind = induce(task, strategy)
    # each figure solved once; the worst policy reused
    a = analyze(ind, exact=exact, tol=tol, relative=relative)
    worst = a.worst
    dist = None
    if np.isfinite(worst.start) or horizon is not None:
        dist = a.time_to_success(horizon=horizon if horizon is not None
                                 else (None if np.isfinite(worst.start) else 100))
    return {
        "induced": ind, "qual": a.qual, "worst": worst, "best": a.best, "reach": a.reach,
        "best_start": a.best_start, "dist": dist, "analysis": a,
    }


def _analyze(args: argparse.Namespace) -> int:
    import time

    from jostle.io.files import load_strategy, load_task_with_sets

    model_file = is_model_file(args.task)
    sets = None  # ambiguity sets (intervals, L1 balls) of a task file: analysed after the nominal
    if model_file:
        task, _, t_load = load_model_task(args.task, args)
    else:
        task, sets = load_task_with_sets(args.task)
    strategy = load_strategy(task, args.strategy)
    t0 = time.perf_counter()
    rep = analyze_report(task, strategy, exact=args.exact, tol=args.tol, horizon=args.horizon,
                         relative=args.relative)
    irep = None
    if sets is not None:
        from jostle.commands._intervals import interval_report

        irep = interval_report(rep["induced"], sets, tol=args.tol)
    t_solve = time.perf_counter() - t0
    worst, best, reach, q = rep["worst"], rep["best"], rep["reach"], rep["qual"]
    names = task.state_names
    if args.json:
        emit_json({
            "task": task.name,
            "strategy": strategy.name,
            "states": {
                s: {"p_reach_worst": float(reach.values[i]),
                    "expected_steps_worst": float(worst.values[i]),
                    "expected_steps_best": float(best.values[i])}
                for i, s in enumerate(names)},
            "start": {"p_reach_worst": reach.start, "expected_steps_worst": worst.start,
                      "expected_steps_best": rep["best_start"]},
            # with --relative only (the foundation's schema is unchanged without it)
            **({"certified": {"tol": args.tol, "p_reach_gap": "relative",
                              "p_reach_worst_max_gap": _max_gap(reach, True)}}
               if args.relative else {}),
            **({"seconds": {"load": t_load, "solve": t_solve}} if model_file else {}),
            **({"intervals": irep.to_dict()} if irep is not None else {}),
        })
        return OK
    print(f"task {task.name!r} under strategy {strategy.name!r}: {task.n_states} states, "
          f"sensor {task.sensor.kind!r}"  # type: ignore[union-attr]
          + ("" if task.goal_recognizable else " (goal NOT recognizable by the sensor)"))
    rows = []
    shown = range(min(len(names), 50)) if model_file else range(len(names))
    for i in shown:
        s = names[i]
        if args.exact:
            vals: list[Any] = [_fmt_exact(reach.exact[i]) if reach.exact else "",
                               _fmt_exact(worst.exact[i]) if worst.exact else "",
                               _fmt_exact(best.exact[i]) if best.exact else ""]
        else:
            vals = [float(reach.values[i]), float(worst.values[i]), float(best.values[i])]
        role = "goal" if task.goal[i] else ("start" if task.start[i] else "")
        rows.append([s, role, q.category[i], *vals])
    print(format_table(rows, header=["state", "role", "reached", "P(reach) worst",
                                     "E[steps] worst", "E[steps] best"]))
    if len(shown) < len(names):
        info(f"({len(names) - len(shown)} more states; use --json for all)")
    ws = worst.start_exact if args.exact else worst.start
    print(f"\nstart {{{', '.join(names[i] for i in np.flatnonzero(task.start))}}} "
          f"(the adversary picks): P(reach) >= {reach.start:.6g}, "
          f"E[steps] worst = {ws if args.exact and ws is not None else _num(worst.start)} "
          f"(from {worst.start_state}), best = {_num(rep['best_start'])}")
    if not args.exact:
        fin = np.isfinite(worst.values)
        gap = float((worst.upper[fin] - worst.lower[fin]).max()) if fin.any() else 0.0
        print(f"certified: worst-case bracket width <= {gap:.3g} "
              f"(policy iteration, {worst.n_iter} steps, residual certificate, tol {args.tol:g}); "
              f"P(reach) {'relative' if args.relative else 'absolute'} gap <= "
              f"{_max_gap(reach, args.relative):.3g}")
    d = rep["dist"]
    if d is not None:
        print(f"time to success from {d.start_state} under the worst adversary: mean "
              f"{_num(d.mean)}, sd {_num(math.sqrt(d.variance)) if np.isfinite(d.variance) else 'inf'}, "
              f"median {_quantile(d, 0.5)}, 95th percentile {_quantile(d, 0.95)} "
              f"(horizon {d.horizon}, mass beyond {d.tail:.2g})")
    if irep is not None:
        from jostle.commands._intervals import print_interval_report

        print_interval_report(irep)
    return OK


def _num(x: float) -> str:
    return "inf" if not math.isfinite(x) else f"{x:.10g}"


def _quantile(d: Any, q: float) -> str:
    """A quantile, with its certified interval when it lies beyond the exact horizon (issue 12)."""
    x, (lo, hi) = d.quantile(q), d.quantile_bounds(q)
    if lo == hi:
        return _num(x)
    if not math.isfinite(x):
        return f"not determined (certified in [{_num(lo)}, {_num(hi)}])"
    return f"~{_num(x)} (geometric-tail estimate; certified in [{_num(lo)}, {_num(hi)}])"


def _export(args: argparse.Namespace) -> int:
    from jostle.induced import induce
    from jostle.io import export
    from jostle.io.files import load_strategy, load_task

    task = load_task(args.task)
    ind = induce(task, load_strategy(task, args.strategy))
    if args.to == "prism":
        export.write_prism(ind, args.output, k=args.steps)
    elif args.to == "drn":
        export.write_drn(ind, args.output)
    else:
        export.write_dot(ind, args.output)
    info(f"wrote {args.output}")
    return OK


def _reproduce(args: argparse.Namespace) -> int:
    from jostle.report.reproduce import reproduce

    only = tuple(t.strip() for t in args.only.split(",")) if args.only else None
    rep = reproduce(args.out, quick=args.quick, seed=args.seed, only=only, log=info,
                    refit=args.refit)
    failed = [s for s in rep if not s.passed]
    from jostle.report.reproduce import headline, summary

    info(f"report written to {args.out}/index.html: {len(rep)} sections, "
         f"{headline(summary(rep))}")
    for s in failed:
        reason = s.error or "; ".join(c.name for c in s.checks if not c.passed)
        info(f"  FAILED {s.id}: {reason}")
    return CHECK_FAILED if failed else OK
