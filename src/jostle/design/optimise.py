"""Optimisers for design problems, chosen to fit the objective.

* exact, discrete (or ``method="exhaustive"``): every point, in batches, stopping early once the
  problem's proven bound is attained (the rest is pruned);
* exact, continuous: a grid landscape, then ``scipy.optimize`` from its best point — bounded
  scalar search between the grid neighbours (one continuous parameter, ``"scalar"``), L-BFGS-B
  (several, ``"lbfgsb"``), or differential evolution (``"de"``, seeded);
* Monte Carlo (``"halving"``): successive halving over a grid with common random numbers —
  every design runs the same replicate streams, the better half survives each rung and gets twice
  the replicates, and the optimum is reported with a paired 95% t interval of its difference
  against the runner-up.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jostle._validate import check_choice
from jostle.design.problem import METHODS, DesignProblem, DesignResult, LandscapePoint
from jostle.design.space import Continuous
from jostle.design.sweep import Evaluator
from jostle.errors import ParameterError
from jostle.mc.results import Z95

__all__ = ["optimise", "paired_ci", "t_interval"]



def t_interval(x: np.ndarray) -> tuple[float, float]:
    """Two-sided 95% Student-t interval of the mean of ``x`` (at least two values)."""
    from scipy import stats

    x = np.asarray(x, dtype=np.float64)
    n = x.size
    if n < 2 or not np.isfinite(x).all():
        return (-math.inf, math.inf) if n else (math.nan, math.nan)
    m = float(x.mean())
    half = float(stats.t.ppf(0.975, n - 1)) * float(x.std(ddof=1)) / math.sqrt(n)
    return (m - half, m + half)


def paired_ci(a: np.ndarray, b: np.ndarray) -> tuple[float, tuple[float, float]]:
    """Mean difference ``a - b`` over common replicates and its paired 95% t interval."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return float(d.mean()), t_interval(d)


def optimise(problem: DesignProblem, *, budget: int | None = None, seed: int = 0,
             method: str | None = None, backend: Any = "serial", scheduler: str | None = None,
             resume: Any = None, progress: bool | None = None) -> DesignResult:
    """Find the best design of ``problem``.

    Parameters
    ----------
    problem : DesignProblem
    budget : int, optional
        Objective evaluations to spend (replicates count one each); default 41 for exact and
        160 for Monte-Carlo problems.
    seed : int
        Root seed of the replicate streams and of differential evolution.
    method : str, optional
        One of :data:`jostle.design.problem.METHODS`; default the problem's (``"auto"``: exhaustive
        for discrete exact problems, ``"scalar"`` for one continuous parameter, ``"lbfgsb"`` for
        several, ``"halving"`` for Monte Carlo).
    backend : {"serial", "dask"} or a backend object
    scheduler : str, optional
        Dask scheduler address (default: a LocalCluster per batch).
    resume : path, optional
        Directory of finished evaluations (see :mod:`jostle.design.sweep`).
    progress : bool or None

    Returns
    -------
    DesignResult

    Raises
    ------
    ParameterError
        On a bad budget or method, or a method that does not fit the problem.
    """
    m = check_choice("method", method or problem.method, METHODS)
    if budget is None:
        budget = 160 if problem.stochastic else 41
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or not 1 <= budget <= 10**6:
        raise ParameterError(f"budget={budget!r}: expected an integer in [1, 1000000]")
    budget = int(budget)
    ev = Evaluator(problem, seed=seed, backend=backend, scheduler=scheduler, resume=resume,
                   progress=progress)
    cont = [p for p in problem.space.varied if isinstance(p, Continuous)]
    if m == "auto":
        if problem.stochastic:
            m = "halving"
        elif not cont:
            m = "exhaustive"
        else:
            m = "scalar" if len(cont) == 1 else "lbfgsb"
    if problem.stochastic and m != "halving":
        raise ParameterError(f"method={m!r}: a Monte-Carlo objective needs method 'halving'")
    if not problem.stochastic and m == "halving":
        raise ParameterError("method='halving': expected a Monte-Carlo objective; this one is exact")
    if m == "scalar" and len(cont) != 1:
        raise ParameterError(f"method='scalar': expected one continuous parameter; "
                             f"{len(cont)} are varied")
    if m in ("lbfgsb", "de") and not cont:
        raise ParameterError(f"method={m!r}: expected a continuous parameter; none is varied")
    if m == "greedy":
        raise ParameterError(f"method='greedy': problem {problem.name!r} has no greedy search "
                             "(only sensor-partition does)")
    if m == "halving":
        return _halving(problem, ev, budget, seed)
    if m == "exhaustive":
        return _exhaustive(problem, ev, budget, seed)
    return _continuous(problem, ev, budget, seed, m)


# -- exact ----------------------------------------------------------------------------------------


def _result(problem: DesignProblem, ev: Evaluator, method: str, seed: int,
            land: list[LandscapePoint], details: dict[str, Any]) -> DesignResult:
    s = problem.sign
    order = sorted(range(len(land)), key=lambda i: (s * land[i].value if not math.isnan(land[i].value)
                                                    else math.inf, i))
    best = land[order[0]]
    ci = None if best.se is None else (best.value - Z95 * best.se, best.value + Z95 * best.se)
    ru = None
    others = [land[i] for i in order[1:] if land[i].params != best.params]
    if others:
        r = others[0]
        ru = {"params": dict(r.params), "value": r.value, "difference": best.value - r.value}
        if best.se is not None and r.se is not None:
            half = Z95 * math.hypot(best.se, r.se)
            d = best.value - r.value
            ru["difference_ci95"] = [d - half, d + half]
    return DesignResult(problem=problem.name, objective=problem.objective, sense=problem.sense,
                        method=method, best_params=dict(best.params), best_value=best.value,
                        ci95=ci, runner_up=ru, evaluations=ev.evaluations, landscape=tuple(land),
                        lower_bound=problem.lower_bound, seed=ev.seed, details=details)


def _attained(problem: DesignProblem, value: float) -> bool:
    lb = problem.lower_bound
    if lb is None or not math.isfinite(value):
        return False
    return problem.sign * (value - lb) <= 1e-9 * max(1.0, abs(lb))


def _exhaustive(problem: DesignProblem, ev: Evaluator, budget: int, seed: int) -> DesignResult:
    complete = problem.space.size <= budget
    points = problem.space.grid(int(min(problem.space.size, budget)))[:budget]
    batch = 16
    land: list[LandscapePoint] = []
    pruned = 0
    for start in range(0, len(points), batch):
        chunk = points[start:start + batch]
        vals = ev.batch(chunk, desc=f"{problem.name} exhaustive")
        land += [LandscapePoint(p, v[0][0], v[0][1]) for p, v in zip(chunk, vals)]
        if any(_attained(problem, lp.value) for lp in land):
            pruned = len(points) - start - len(chunk)
            break
    details = {"candidates": len(points), "pruned_by_bound": pruned, "complete": complete}
    return _result(problem, ev, "exhaustive", seed, land, details)


def _continuous(problem: DesignProblem, ev: Evaluator, budget: int, seed: int,
                method: str) -> DesignResult:
    from scipy import optimize

    space = problem.space
    s = problem.sign
    land: list[LandscapePoint] = []
    details: dict[str, Any] = {}
    cont = [p for p in space.varied if isinstance(p, Continuous)]
    if method == "de":
        grid_budget = 0
    elif method == "grid":
        grid_budget = budget
    else:
        grid_budget = max(2, (3 * budget) // 4)
    if grid_budget:
        pts = space.grid(grid_budget)
        vals = ev.batch(pts, desc=f"{problem.name} grid")
        land += [LandscapePoint(p, v[0][0], v[0][1]) for p, v in zip(pts, vals)]
        details["grid_points"] = len(pts)
    if method == "grid":
        return _result(problem, ev, method, seed, land, details)
    base = (dict(_result(problem, ev, method, seed, land, {}).best_params) if land
            else {p.name: p.grid(1)[0] for p in space.params})
    names = [p.name for p in cont]
    left = max(budget - ev.evaluations, 3)
    seen: dict[tuple[float, ...], float] = {}

    def f(x: np.ndarray) -> float:
        pt = dict(base)
        for nm, p, xi in zip(names, cont, np.atleast_1d(x)):
            pt[nm] = float(min(max(float(xi), p.low), p.high))
        key = tuple(pt[n] for n in names)
        if key not in seen:
            v, se = ev.one(pt)
            land.append(LandscapePoint(pt, v, se))
            seen[key] = s * v if math.isfinite(v) else 1e300
        return seen[key]

    if method == "scalar":
        p = cont[0]
        xs = sorted({float(lp.params[p.name]) for lp in land})
        x0 = float(base[p.name])
        i = xs.index(x0) if x0 in xs else 0
        lo, hi = xs[max(i - 1, 0)], xs[min(i + 1, len(xs) - 1)]
        if hi > lo:
            r = optimize.minimize_scalar(lambda x: f(np.array([x])), bounds=(lo, hi), method="bounded",
                                         options={"maxiter": left, "xatol": 1e-6 * (p.high - p.low)})
            details["refine"] = {"method": "minimize_scalar(bounded)", "bracket": [lo, hi],
                                 "nfev": int(r.nfev), "success": bool(r.success)}
    elif method == "lbfgsb":
        start = np.array([float(base[n]) for n in names])
        r = optimize.minimize(f, start, method="L-BFGS-B", bounds=[(p.low, p.high) for p in cont],
                              options={"maxfun": left, "eps": 1e-6 * max(p.high - p.low for p in cont)})
        details["refine"] = {"method": "L-BFGS-B", "start": start.tolist(), "nfev": int(r.nfev),
                             "success": bool(r.success), "message": str(r.message)}
    else:
        popsize = max(2, min(15, left // (10 * len(cont)) or 2))
        maxiter = max(1, left // (popsize * len(cont)) - 1)
        r = optimize.differential_evolution(f, [(p.low, p.high) for p in cont], seed=seed,
                                            popsize=popsize, maxiter=maxiter, polish=False, tol=0.0)
        details["refine"] = {"method": "differential_evolution", "popsize": popsize,
                             "maxiter": maxiter, "nfev": int(r.nfev), "seed": seed}
    return _result(problem, ev, method, seed, land, details)


# -- Monte Carlo ----------------------------------------------------------------------------------


def _halving_cost(n: int, r0: int, eta: int) -> int:
    cost, alive, reps, prev = 0, n, r0, 0
    while True:
        cost += alive * (reps - prev)
        if alive <= 2:
            return cost
        alive, prev, reps = max(2, math.ceil(alive / eta)), reps, reps * eta


def _halving(problem: DesignProblem, ev: Evaluator, budget: int, seed: int, *, r0: int = 2,
             eta: int = 2) -> DesignResult:
    space = problem.space
    s = problem.sign
    n_target = max(2, budget // r0)
    while n_target > 2 and _halving_cost(len(space.grid(n_target)), r0, eta) > budget:
        n_target -= 1
    cands = space.grid(n_target)
    if len(cands) < 2:
        raise ParameterError(f"problem {problem.name!r}: one design only; expected at least two "
                             "to compare (widen a --param range)")
    alive = list(range(len(cands)))
    values: dict[int, np.ndarray] = {}
    reps = r0
    rungs: list[dict[str, int]] = []
    while True:
        out = ev.batch([cands[i] for i in alive], list(range(reps)), desc=f"{problem.name} rung "
                       f"{len(rungs)}")
        for i, row in zip(alive, out):
            values[i] = np.array([v for v, _ in row])
        means = {i: float(values[i].mean()) for i in alive}
        rungs.append({"designs": len(alive), "replicates": reps})
        if len(alive) <= 2:
            break
        keep = max(2, math.ceil(len(alive) / eta))
        alive = sorted(alive, key=lambda i: (s * means[i] if math.isfinite(means[i]) else math.inf,
                                             i))[:keep]
        reps *= eta
    extra = (budget - ev.evaluations) // len(alive)
    if extra > 0:  # spend what is left on the final pair: a tighter paired interval
        out = ev.batch([cands[i] for i in alive], list(range(reps + extra)),
                       desc=f"{problem.name} final")
        for i, row in zip(alive, out):
            values[i] = np.array([v for v, _ in row])
        rungs.append({"designs": len(alive), "replicates": reps + extra})
    land = []
    for i, c in enumerate(cands):
        v = values[i]
        se = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else None
        land.append(LandscapePoint(c, float(v.mean()), se, int(v.size)))
    final = sorted(alive, key=lambda i: (s * float(values[i].mean()), i))
    b, r = final[0], final[1]
    diff, dci = paired_ci(values[b], values[r])
    ru = {"params": dict(cands[r]), "value": float(values[r].mean()), "difference": diff,
          "difference_ci95": list(dci), "replicates": int(values[b].size),
          "unpaired_difference_ci95": _unpaired(values[b], values[r])}
    best = land[b]
    return DesignResult(problem=problem.name, objective=problem.objective, sense=problem.sense,
                        method="halving", best_params=dict(best.params), best_value=best.value,
                        ci95=t_interval(values[b]), runner_up=ru, evaluations=ev.evaluations,
                        landscape=tuple(land), lower_bound=problem.lower_bound, seed=ev.seed,
                        details={"rungs": rungs, "eta": eta, "initial_replicates": r0,
                                 "crn": "replicate r of every design uses SeedSequence(seed, "
                                        "spawn_key=(r,))"})


def _unpaired(a: np.ndarray, b: np.ndarray) -> list[float]:
    """The Welch-style normal interval the difference would have without pairing (for contrast)."""
    d = float(a.mean() - b.mean())
    half = Z95 * math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    return [d - half, d + half]
