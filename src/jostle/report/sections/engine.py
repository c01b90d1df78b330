"""Report section of the analysis engine (issue 11): the shapes that once stalled it, timed.

The thesis states no number here. What this section shows is that the engine answers, certified
and within its CPU budget of one second per query, on the shapes issue 11 found it stuck on or
refusing:

- the fair gambler's ruin, whose horizon of about n^2/4 steps a double-precision residual
  certificate cannot bound to 1e-9 (it raised "certified gap exceeds tol");
- its best case, which Prob1E once peeled one state per round (80 s at 1 400 states);
- a corridor of 10^5 states with a lazy adversary (thesis-notes §3.4.2's biased walk).

Every value is held against its closed form, which follows from the model's probabilities:
these checks test the engine (``role="solver-check"``), not a model of the thesis.  The QVBS
benchmark against Storm needs the benchmark set and Storm, so it is not run here; its figures are
in docs/models.md.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from jostle.analysis import expected_steps, reach_probability
from jostle.analysis.shapes import corridor, corridor_closed_form, gamblers_ruin, ruin_closed_form
from jostle.induced import induce
from jostle.report.framework import Check, ReportContext, Section
from jostle.strategy import uniform

__all__ = ["build"]

_WHERE_RUIN = "fair gambler's ruin (derived: P_i = (n + 1 - i)/(n + 1))"
_WHERE_WALK = "thesis-notes §3.4.2 (biased walk, derived; the lazy worst case is twice it)"
#: the CPU budget issue 11 sets for each of these queries
BUDGET = 1.0


def _warm() -> None:
    """Load (or compile) the compiled kernels once, outside the timed solves: numba's cache
    load is a one-off per process, not part of a query (the regression tests do the same)."""
    from jostle.analysis import _kernels

    _kernels.warm()


def _timed(fn: Any) -> tuple[Any, float]:
    t0 = time.process_time()
    out = fn()
    return out, time.process_time() - t0


def _close(name: str, err: float, tol: float, where: str, note: str) -> Check:
    return Check(name=name, computed=err, expected=0.0, tolerance=tol, passed=bool(err <= tol),
                 where=where, note=note, role="solver-check")


def _budget(name: str, seconds: float) -> Check:
    return Check(name=f"{name}: CPU seconds under {BUDGET:g}", computed=seconds, expected=None,
                 tolerance=BUDGET, passed=bool(seconds < BUDGET),
                 where="issue 11 (done when: under a second)",
                 note="CPU seconds of the query alone (model built and kernels loaded before)")


def _engine(ctx: ReportContext) -> Section:
    _warm()
    n_ruin = 700 if ctx.quick else 1400
    n_corr = 10_000 if ctx.quick else 100_000
    ruin = induce(gamblers_ruin(n_ruin), uniform(gamblers_ruin(n_ruin)))
    want = ruin_closed_form(n_ruin)
    rp, t_rp = _timed(lambda: reach_probability(ruin))
    gap = float((rp.upper - rp.lower).max())
    err = float(np.abs(rp.values - want).max())
    holds = bool(((rp.lower <= want + 1e-15) & (want - 1e-15 <= rp.upper)).all())
    fresh = induce(gamblers_ruin(n_ruin), uniform(gamblers_ruin(n_ruin)))  # no sets cached
    best, t_best = _timed(lambda: expected_steps(fresh, adversary="best"))
    inf_inner = bool(np.isinf(best.values[1:]).all()) and best.values[0] == 0.0
    task = corridor(n_corr)
    corr = induce(task, uniform(task))
    cf = corridor_closed_form(n_corr)
    b, t_b = _timed(lambda: expected_steps(corr, adversary="best"))
    w, t_w = _timed(lambda: expected_steps(corr, adversary="worst"))
    rel_b = float(np.max(np.abs(b.values[1:] - cf[1:]) / cf[1:]))
    rel_w = float(np.max(np.abs(w.values[1:] - 2 * cf[1:]) / (2 * cf[1:])))
    gap_b = float(np.max((b.upper - b.lower)[1:] / b.lower[1:]))
    gap_w = float(np.max((w.upper - w.lower)[1:] / w.lower[1:]))
    checks = [
        _close(f"ruin n={n_ruin}: Pmin at every state against (n + 1 - i)/(n + 1)", err, 1e-9,
               _WHERE_RUIN, "largest absolute difference; tol 1e-9 (the default)"),
        Check(name=f"ruin n={n_ruin}: the certified bracket holds the closed form",
              computed=float(holds), expected=1.0, tolerance=0.0, passed=holds,
              where=_WHERE_RUIN, note=f"largest certified gap {gap:.2g}", role="solver-check"),
        _budget(f"ruin n={n_ruin}: Pmin", t_rp),
        Check(name=f"ruin n={n_ruin}: the best case is infinite on every inner state",
              computed=float(inf_inner), expected=1.0, tolerance=0.0, passed=inf_inner,
              where="Pmax = 1 only at the goal (the ruin is absorbing)", role="solver-check",
              note="Prob1E with the cascade: one round, not one state per round"),
        _budget(f"ruin n={n_ruin}: best-case expected steps", t_best),
        _close(f"corridor n={n_corr}: best case against the biased walk's closed form", rel_b,
               1e-9, _WHERE_WALK, "largest relative difference"),
        _close(f"corridor n={n_corr}: worst case against twice the closed form", rel_w, 1e-9,
               _WHERE_WALK, "largest relative difference"),
        _budget(f"corridor n={n_corr}: best-case expected steps", t_b),
        _budget(f"corridor n={n_corr}: worst-case expected steps", t_w),
    ]
    table: list[list[Any]] = [
        ["shape", "states", "query", "value at the start", "closed form", "certified gap",
         "CPU s", "method"],
        [f"fair ruin n={n_ruin}", n_ruin + 2, "Pmin", float(rp.values[1]), float(want[1]), gap,
         t_rp, rp.method],
        [f"fair ruin n={n_ruin}", n_ruin + 2, "best-case steps", float(best.values[1]), "inf",
         0.0, t_best, best.method],
        [f"corridor n={n_corr}", n_corr + 1, "best-case steps", float(b.start), float(cf[n_corr]),
         gap_b, t_b, b.method],
        [f"corridor n={n_corr}", n_corr + 1, "worst-case steps", float(w.start),
         float(2 * cf[n_corr]), gap_w, t_w, w.method],
    ]
    return Section(
        id="engine-shapes",
        title="The analysis engine on the shapes that stalled it",
        claim="Every query answers certified, within a second of CPU, on the shapes the engine "
              "was once stuck on or refused (issue 11): the fair gambler's ruin, its best case, "
              "and a corridor of 10^5 states.",
        thesis="no figure; thesis-notes §3.4.2 gives the biased walk's expected steps",
        ours={"ruin": {"n": n_ruin, "max_abs_err": err, "gap": gap, "seconds": t_rp,
                       "best_seconds": t_best, "method": rp.method},
              "corridor": {"n": n_corr, "best_rel_err": rel_b, "worst_rel_err": rel_w,
                           "best_gap": gap_b, "worst_gap": gap_w, "best_seconds": t_b,
                           "worst_seconds": t_w, "best_method": b.method,
                           "worst_method": w.method}},
        model="Built by jostle.analysis.shapes. The fair ruin: inner states 1..n step to i - 1 or "
              "i + 1 with probability 1/2, goal 0, absorbing ruin n + 1. The corridor 0..n: "
              "i steps to i - 1 with probability 0.6, else to min(i + 1, n); the adversary may "
              "instead hold the robot in place with probability 1/2 and otherwise make the "
              "same move. Uniform strategy (one action).",
        command="python -c \"from jostle.analysis.shapes import corridor; from jostle.induced "
                "import induce; from jostle.strategy import uniform; from jostle.analysis import "
                "expected_steps; t = corridor(100000); "
                "print(expected_steps(induce(t, uniform(t)), adversary='worst').start)\"",
        checks=checks, table=table,
        notes="The closed forms follow from the models' probabilities, so these are checks of the "
              "engine, not findings. The times are CPU seconds of each query alone, on this "
              "machine. The speed against Storm on the QVBS models and the grid needs Storm "
              "and the benchmark set, so it is measured by benchmarks/bench_models.py and "
              "benchmarks/bench_grid.py, with figures in docs/models.md.",
    )


def build(ctx: ReportContext) -> list[Section]:
    """The engine section."""
    with ctx.timed("engine: hostile shapes"):
        return [_engine(ctx)]
