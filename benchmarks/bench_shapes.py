"""Benchmark: the analysis engine on shapes it was not tuned on (issue 11 items 3-5).

Each line times one query (process CPU time and wall time, best of ``--repeat``) and prints its
value, so a run against another checkout (``PYTHONPATH=/other/src``) gives before/after figures:

* ``ruin``: the fair gambler's ruin with n inner states (goal 0, ruin n+1): Pmin (certified
  within 1e-9 although h ~ n^2/4) and the best case (Pmax = 1 only at the goal);
* ``corridor``: a 10^5-state corridor with a lazy adversary choice (worst = 2 x best, closed form);
* ``dag``: a random acyclic model of 10^5 states (two adversary rows per state);
* ``tiny``: per-query times of models under 10^3 states (three-state, corridor(500), grid(20));
* ``grid``: G(N) worst and best case (the tuned family; must not regress);
* ``analyze``: ``jostle analyze``'s figures on grid(200) (``analyze_report``);
* ``exact``: exact worst case on a 611-state corridor.

Usage::

    python benchmarks/bench_shapes.py [--only ruin,corridor,dag,...] [--repeat R] [--grid N]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "analysis"))

from _shapes import corridor, gamblers_ruin, random_dag

import jostle


def _time(f: Callable[[], Any], repeat: int) -> tuple[float, float, Any]:
    best_c = best_w = float("inf")
    out = None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = f()
        best_c = min(best_c, time.process_time() - c0)
        best_w = min(best_w, time.perf_counter() - w0)
    return best_c, best_w, out


def _line(label: str, f: Callable[[], Any], repeat: int, fmt: Callable[[Any], str]) -> None:
    try:
        c, w, out = _time(f, repeat)
        print(f"{label:48s} cpu {c:9.4f} s  wall {w:9.4f} s  {fmt(out)}", flush=True)
    except jostle.ConvergenceError as e:
        print(f"{label:48s} ConvergenceError: {e}", flush=True)


def _ind(task: Any) -> Any:
    return jostle.induce(task, jostle.uniform(task))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="ruin,corridor,dag,tiny,grid,analyze,exact")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--grid", type=int, default=300)
    ap.add_argument("--ruin", default="175,350,700,1400")
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    r = args.repeat
    if "ruin" in only:
        for n in (int(x) for x in args.ruin.split(",")):
            ind = _ind(gamblers_ruin(n))
            _line(f"ruin({n}) reach_probability", lambda ind=ind: jostle.reach_probability(ind),
                  r, lambda o: f"P(1) = {o.values[1]:.15f}, "
                  f"gap {float((o.upper - o.lower).max()):.2g}")
            _line(f"ruin({n}) expected_steps best", lambda ind=ind: jostle.expected_steps(
                ind, adversary="best"), r, lambda o: f"start {o.start}")
    if "corridor" in only:
        ind = _ind(corridor(100_000))
        for adv in ("worst", "best"):
            _line(f"corridor(1e5) expected_steps {adv}", lambda adv=adv: jostle.expected_steps(
                ind, adversary=adv), r, lambda o: f"start {o.start:.10f} ({o.method})")
    if "dag" in only:
        task, _, _ = random_dag(100_000)
        ind = _ind(task)
        for adv in ("worst", "best"):
            _line(f"random DAG(1e5) expected_steps {adv}", lambda adv=adv: jostle.expected_steps(
                ind, adversary=adv), r, lambda o: f"start {o.start:.10f}")
    if "tiny" in only:
        for name, t in (("three-state", jostle.tasks.three_state()), ("corridor(500)", corridor(500)),
                        ("grid(20)", jostle.tasks.grid(20))):
            ind = _ind(t)
            q = jostle.qualitative(ind)
            _ = q.category
            for adv in ("worst", "best"):
                _line(f"{name} ({ind.n_states} states) {adv}",
                      lambda ind=ind, adv=adv, q=q: jostle.expected_steps(ind, adversary=adv,
                                                                          qual=q),
                      max(r, 20), lambda o: f"start {o.start:.10g}")
            _line(f"{name} ({ind.n_states} states) reach",
                  lambda ind=ind, q=q: jostle.reach_probability(ind, qual=q), max(r, 20),
                  lambda o: f"start {o.start:.10g}")
    if "grid" in only:
        t = jostle.tasks.grid(args.grid)
        for adv in ("worst", "best"):
            _line(f"G({args.grid}) expected_steps {adv}", lambda adv=adv: jostle.expected_steps(
                _ind(t), adversary=adv), r, lambda o: f"start {o.start:.10f}, {o.n_iter} it")
    if "analyze" in only:
        from jostle.commands.core import analyze_report

        t = jostle.tasks.grid(200)
        s = jostle.uniform(t)
        _line("analyze_report(grid(200))", lambda: analyze_report(t, s), r,
              lambda o: f"worst {o['worst'].start:.10f} best {o['best_start']:.10f} "
              f"mean {o['dist'].mean:.10f}")
    if "exact" in only:
        ind = _ind(corridor(610))
        _line("corridor(610) exact worst", lambda: jostle.expected_steps(ind, exact=True), r,
              lambda o: f"start {o.start_exact}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
