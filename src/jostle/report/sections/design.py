"""Report sections for design from convergence analysis (thesis §6.2.3; issue 16).

The thesis's design chapter is lost (only its headings survive: "A Sensor Placement Example",
"Parts Design"), so no number here is the thesis's: every figure is computed by the design layer
on the models of the other wings, and each check holds it against an independent value (a closed
form, the perfect-information bound, a fine grid, or a fresh Monte-Carlo estimate).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from jostle.mc.results import Z95
from jostle.report.framework import Check, ReportContext, Section

__all__ = ["build"]

_WHERE = "§6.2.3 (text lost; headings only)"
_TASKS = Path(__file__).resolve().parents[4] / "examples" / "tasks"


def _figure(ctx: ReportContext, name: str, res: Any) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(res.plot().figure, path)
    return ctx.rel(path)


def _check(name: str, computed: float, expected: float, tol: float, where: str, note: str,
           passed: bool | None = None) -> Check:
    ok = (abs(computed - expected) <= tol if math.isfinite(expected) else computed == expected)
    return Check(name=name, computed=float(computed), expected=float(expected), tolerance=tol,
                 passed=bool(ok if passed is None else passed), where=where, note=note,
                 kind="prediction")


def _grid_check(name: str, res: Any, grid_best: float, sense: str, note: str) -> Check:
    """The optimiser's optimum is at least as good as the best of an independent fine grid."""
    tol = 1e-6 * max(1.0, abs(grid_best))
    better = res.best_value <= grid_best + tol if sense == "min" else res.best_value >= grid_best - tol
    return _check(name, res.best_value, grid_best, tol, "ours", note, passed=better)


def _sensor(ctx: ReportContext) -> Section:
    from jostle.design import run

    three = str(_TASKS / "three-state.toml")
    keys = str(_TASKS / "keys-arrangements.toml")
    r1 = run("sensor-partition", task=three, readings=1, seed=ctx.seed)
    r2 = run("sensor-partition", task=three, readings=2, seed=ctx.seed)
    k1 = run("sensor-partition", task=keys, readings=1, seed=ctx.seed)
    k2 = run("sensor-partition", task=keys, readings=2, seed=ctx.seed)
    checks = [
        _check("three-state, 1 reading (goal only): best worst-case expected steps", r1.best_value,
               2.0, 1e-9, "thesis fig. 1.17 (thesis-ch1.txt L1383-1388)",
               "random action selection takes 2 expected steps; no guaranteed plan exists"),
        _check("three-state, 2 readings: optimum = perfect-information bound", r2.best_value,
               r2.lower_bound or math.nan, 1e-9, "perfect-information optimal strategy",
               "the sensor s1 | s2 lets the robot act as with perfect sensing: 1 step"),
        _check("keys (5 keys, 2 good), 1 reading: n/k", k1.best_value, 5 / 2, 1e-9,
               "thesis-ch1.txt L1189-1201 (n/k expected tries)", "uniform tries"),
        _check("keys, 2 readings (greedy): value >= perfect-information bound", k2.best_value,
               k2.lower_bound or math.nan, 1e-9, "perfect-information optimal strategy",
               "a bound no sensor can beat; the check fails if the greedy value were below it",
               passed=k2.best_value >= (k2.lower_bound or 0) - 1e-9),
    ]
    return Section(
        id="design/sensor-partition", title="Sensor placement: which partition a K-reading sensor reports",
        claim="Choose the sensor so that the best strategy converges fastest; one extra reading is "
              "worth the drop in the certified worst-case expected steps.",
        thesis="§6.2.3 'A Sensor Placement Example' (text lost)",
        ours={"three_state": {"1": r1.best_value, "2": r2.best_value,
                              "best_partition_2": r2.best_params["partition"]},
              "keys": {"1": k1.best_value, "2": k2.best_value, "bound": k2.lower_bound,
                       "best_partition_2": k2.best_params["partition"],
                       "evaluations_2": k2.evaluations},
              "extra_reading_worth": {"three_state": r1.best_value - r2.best_value,
                                      "keys": k1.best_value - k2.best_value}},
        model="sensor: K readings on a partition of the non-goal states, goal recognised; objective: "
              "least certified worst-case expected steps over the guaranteed, feedback, guess and "
              "uniform planners; bound: the perfect-information optimum",
        command="jostle design sensor-partition --task examples/tasks/keys-arrangements.toml --readings 2",
        checks=checks, figures=[_figure(ctx, "design-sensor-keys", k2)],
        table=[["task", "1 reading", "2 readings", "bound", "best 2-reading partition"],
               ["three-state (fig. 1.17)", r1.best_value, r2.best_value, r2.lower_bound,
                r2.best_params["partition"]],
               ["keys 5/2 arrangements", k1.best_value, k2.best_value, k2.lower_bound,
                k2.best_params["partition"]]],
        notes=f"keys, 2 readings: {k2.method} search, {k2.evaluations} partitions evaluated "
              f"(of {2 ** 9} with at most two blocks).")


def _peg(ctx: ReportContext) -> Section:
    import numpy as np

    from jostle.continuous.peg import PegParams, run_trials
    from jostle.design import run

    eps = 20 if ctx.quick else 100
    res = run("peg-camera", budget=56 if ctx.quick else 160, episodes=eps, seed=ctx.seed)
    # an independent estimate of the optimum on a fresh stream (not the search's replicates)
    bp = res.best_params
    params = PegParams(camera_x=bp["camera_x"], camera_y=bp["camera_y"], camera_z=bp["camera_z"])
    n_fresh = 4 * eps
    fresh = run_trials(params, n_episodes=n_fresh, horizon=150,
                       rng=np.random.SeedSequence(ctx.seed).spawn(1)[0], progress=False)
    m = fresh.motions.astype(np.float64)
    se_f = float(m.std(ddof=1) / math.sqrt(m.size))
    se_b = (res.ci95[1] - res.ci95[0]) / (2 * Z95) if res.ci95 else 0.0
    tol = 4.5 * math.hypot(se_f, se_b)
    quad = {f"Q{q}": float(m[fresh.start_quadrant == q].mean()) if (fresh.start_quadrant == q).any()
            else None for q in (1, 2, 3, 4)}
    ru = res.runner_up or {}
    checks = [_check("peg: optimum's mean motions vs a fresh independent run", res.best_value,
                     float(m.mean()), tol, "ours", "4.5 combined standard errors; successive halving "
                     "picks the smallest of noisy means, so a large winner's curse would show here")]
    return Section(
        id="design/peg-camera", title="Camera placement for the peg-in-hole",
        claim="Where to put the camera: expected motions over random starts against camera position "
              "and height, searched with common random numbers and successive halving; where the "
              "fast quadrant goes.",
        thesis="§6.2.3 (lost); the setting of ch. 1.1",
        ours={"best": bp, "motions": res.best_value, "ci95": res.ci95, "runner_up": ru,
              "evaluations": res.evaluations, "camera_quadrant": params.camera_quadrant,
              "opposite_quadrant": params.opposite_quadrant,
              "fresh_mean_by_start_quadrant": quad},
        model=f"PegParams with camera_x, camera_z varied (camera_y 40); {eps} runs per replicate, "
              "horizon 150 (censored runs count 150: a lower bound)",
        command="jostle design peg-camera --budget 160 --episodes 100",
        checks=checks, figures=[_figure(ctx, "design-peg-camera", res)],
        table=[["", "design", "mean motions", "paired 95% of best - runner-up"],
               ["best", str(bp), res.best_value, ""],
               ["runner-up", str(ru.get("params")), ru.get("value"), str(ru.get("difference_ci95"))],
               ["fresh run at best, by start quadrant", str(quad), float(m.mean()),
                f"camera in Q{params.camera_quadrant}; opposite (thesis's fast) Q"
                f"{params.opposite_quadrant}"]])


def _plane(ctx: ReportContext) -> Section:
    from jostle.design import run
    from jostle.design.problems import plane_time

    budget = 20 if ctx.quick else 60
    res = run("plane-sensor", objective="ratio", budget=budget, seed=ctx.seed)
    import numpy as np

    n = 4 if ctx.quick else 7
    fine = [plane_time({"sigma_sense": s, "goal_radius": g, "step": res.best_params["step"]},
                       objective="ratio")
            for s in np.linspace(0.5, 4.0, n) for g in np.linspace(0.5, 3.0, n)]
    worst = max((p for p in res.landscape), key=lambda p: p.value)
    from jostle.design.problems import sensor_for_speedup

    radii = (1.0, 3.0) if ctx.quick else (0.5, 1.0, 2.0, 3.0)
    curve = [[g, sensor_for_speedup(g, 10.0), sensor_for_speedup(g, 100.0)] for g in radii]
    return Section(
        id="design/plane-sensor", title="Sensor quality against randomization in the planar loop",
        claim="How much better a sensor must be to beat randomizing: the loop's expected time over "
              "the time of random motion alone, against the sensing error and the goal radius.",
        thesis="§6.2.3 (lost); the loop of ch. 5",
        ours={"best": res.best_params, "ratio": res.best_value,
              "worst": {"params": worst.params, "ratio": worst.value},
              "evaluations": res.evaluations,
              "sigma_for_speedup": {str(g): {"10x": a, "100x": b} for g, a, b in curve}},
        table=[["goal radius", "largest σ for 10x faster than randomizing", "for 100x"], *curve],
        model="FeedbackLoop (thesis errors, step L calibrated), radial diffusion passage time from "
              "radius 20 with a reflecting wall at 80; randomizing: the Bessel process of the same "
              "random step",
        command="jostle design plane-sensor --objective ratio",
        checks=[_grid_check("plane: optimiser's ratio vs best of an independent grid", res, min(fine),
                            "min", f"{n}x{n} grid over sigma_sense in [0.5, 4], goal radius [0.5, 3]")],
        figures=[_figure(ctx, "design-plane-sensor", res)])


def _part(ctx: ReportContext) -> Section:
    import numpy as np

    from jostle.continuous.parts import rectangle_long_edge_probability
    from jostle.design import run
    from jostle.design.problems import part_pose_probability

    res = run("part-shape", budget=25 if ctx.quick else 61, seed=ctx.seed)
    a = 2.0
    p0 = part_pose_probability({"aspect": a, "com_x": 0.0, "com_y": 0.0})
    fine = [part_pose_probability({"aspect": x, "com_x": 0.0, "com_y": y})
            for x in np.linspace(1, 3, 11) for y in np.linspace(-0.6, 0.6, 11)]
    checks = [
        _check("part: centred 2x1 rectangle, P(bottom long edge) vs closed form", p0,
               rectangle_long_edge_probability(a, 1.0) / 2, 1e-9, "closed form (parts wing)",
               "(1/π) atan(L/S) for one long edge"),
        _grid_check("part: optimiser's P(pose) vs best of an independent 11x11 grid", res, max(fine),
                    "max", "aspect in [1, 3], com offset in [-0.6, 0.6]"),
    ]
    return Section(
        id="design/part-shape", title="Parts design: aspect ratio and centre of mass for a wanted pose",
        claim="A shape parameter that maximises the probability of the wanted stable pose "
              "(the bottom long edge) in the quasi-static resting distribution.",
        thesis="§6.2.3 'Parts Design' (lost); [BRPM] resting distributions",
        ours={"best": res.best_params, "probability": res.best_value,
              "expected_shakes": 1 / res.best_value, "evaluations": res.evaluations},
        model="rectangle aspect x 1, centre of mass at (0, -com_y/2); resting_distribution",
        command="jostle design part-shape", checks=checks,
        figures=[_figure(ctx, "design-part-shape", res)])


def _sieve(ctx: ReportContext) -> Section:
    import numpy as np

    from jostle.continuous.preimage.sieve import strip_bound_closed_form
    from jostle.design import run

    res = run("sieve-hole", budget=21 if ctx.quick else 41, seed=ctx.seed)
    mc = run("sieve-hole", objective="pass-probability", budget=24 if ctx.quick else 120,
             episodes=500 if ctx.quick else 2000, seed=ctx.seed)
    a = res.best_params["hole"]
    cf = 1 / strip_bound_closed_form(a, 4.0, math.radians(10.0), 4.0)
    b_mc = mc.best_params["hole"]
    bound_there = strip_bound_closed_form(b_mc, 4.0, math.radians(10.0), 4.0)
    lo = mc.ci95[0] if mc.ci95 else mc.best_value
    checks = [
        _check("sieve: 1/strong-preimage bound at the optimum vs closed form", res.best_value, cf,
               1e-6 * cf, "thesis-notes §6 (fig. 1.16)", "a²/(4bH tan θ) or (a - H tan θ)/b"),
        _check("sieve: Monte-Carlo pass probability >= strong-preimage bound", mc.best_value,
               bound_there, 0.0, "thesis-ch1.txt L1128-1142",
               "a strong preimage guarantees success, so the pass probability can only exceed it "
               "(lower 95% end compared)", passed=bool(lo >= bound_there)),
    ]
    del np
    return Section(
        id="design/sieve-hole", title="Sieve hole width against expected attempts",
        claim="The hole width against the expected attempts to pass the sieve: the guaranteed bound "
              "1/strong-preimage fraction, and the Monte-Carlo pass probability with CRN.",
        thesis="§6.2.3 (lost); sieve of §1.2.3",
        ours={"bound_best": res.best_params, "attempts_bound": res.best_value,
              "mc_best": mc.best_params, "pass_probability": mc.best_value, "mc_ci95": mc.ci95,
              "mc_runner_up": mc.runner_up},
        model="flat sieve, period 4, strip height 4, cone 10°", command="jostle design sieve-hole",
        checks=checks, figures=[_figure(ctx, "design-sieve-hole", res),
                                _figure(ctx, "design-sieve-hole-mc", mc)])


def _gear(ctx: ReportContext) -> Section:
    from jostle.design import run

    res = run("gear-backlash", budget=5 if ctx.quick else 10, seed=ctx.seed)
    b = res.best_params["backlash"]
    p = 1 / res.best_value
    se_p = (res.ci95[1] - res.ci95[0]) / (2 * Z95) * p * p if res.ci95 else 0.0
    checks = [_check("gears: p at the best backlash vs involute conjugate band b/(π m)", p,
                     b / math.pi, 4.5 * se_p + 1e-3, "gears module docstring (conjugate action)",
                     "4.5 standard errors of the grid estimate, plus 1e-3 for the polygonal involute")]
    return Section(
        id="design/gear-backlash", title="Gear backlash against expected twirl-and-try attempts",
        claim="More backlash, fewer attempts: 1/p from the collision geometry against the backlash.",
        thesis="§6.2.3 (lost); gears of §1.2.3, fig. 1.11",
        ours={"best": res.best_params, "attempts": res.best_value, "ci95": res.ci95,
              "landscape": [lp.to_dict() for lp in res.landscape]},
        model="involute gears 20 and 30 teeth, module 1, grid 32", command="jostle design gear-backlash",
        checks=checks, figures=[_figure(ctx, "design-gear-backlash", res)])


def build(ctx: ReportContext) -> list[Section]:
    """The design sections: sensor placement, camera placement, sensor quality, parts, sieve, gears."""
    out = []
    for name, fn in (("sensor", _sensor), ("peg", _peg), ("plane", _plane), ("part", _part),
                     ("sieve", _sieve), ("gear", _gear)):
        with ctx.timed(f"design {name}"):
            import time

            t0 = time.perf_counter()
            try:
                sec = fn(ctx)
            except Exception as exc:  # one failing example must not hide the others
                sec = Section(id=f"design/{name}", title=f"design: {name}", claim="", thesis=_WHERE,
                              ours={}, model="", command="", error=f"{type(exc).__name__}: {exc}")
            sec.seconds = time.perf_counter() - t0
            out.append(sec)
    return out
