"""Report sections for the planar feedback loop (thesis ch. 5; thesis-ch1.txt L832-940).

Sections: the guaranteed-progress thresholds 8.1 and 15.1; figure 1.9 and its zero a0; the
convergence times of figures 5.8-5.10 (diffusion against simulation); guaranteed against
randomized; constant sensor biases; the 3-D extension.  The thesis's numbers live only in the
:class:`Claim` objects below and are used for comparison.

One parameter is calibrated: the step ``L`` (:data:`jostle.continuous.plane.model.STEP`), fitted
in every run by :func:`jostle.report.calibration.fit_plane_step` so that a0 = 3 (figure 1.9).
The a0 check is therefore a calibration; the thresholds, the convergence times and the 3-D
extension are predictions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle.calibration import Calibrated
from jostle.report.framework import Check, Claim, ReportContext, Section

__all__ = ["CLAIMS", "build"]

CLAIMS: dict[str, Claim] = {
    "sensed": Claim(
        key="ch5/threshold-sensed", where="thesis-ch1.txt L922-925",
        text="The feedback strategy requires a sensory observation at least distance 8.1 from "
             "the origin in order to guarantee progress towards the goal.",
        value=8.1, abs_tol=0.05),
    "true": Claim(
        key="ch5/threshold-true", where="thesis-ch1.txt L926-930, L899-904",
        text="To guarantee that every sensor value is at least 8.1 from the origin the system "
             "must be at least 15.1 from the origin; guaranteed plans only for goal radii > 15.1.",
        value=15.1, abs_tol=0.05),
    "a0": Claim(
        key="fig1.9/a0", where="thesis-ch1.txt L886-899 (figure 1.9)",
        text="The expected radial velocity is positive for 0 < a < a0 and negative for a > a0, "
             "with a0 approximately 3.",
        value=3.0, abs_tol=0.25),
}

_MODEL = ("Goal disk at the origin; Gaussian sensing sd {ss:.4g} per axis; velocity error sd "
          "{sv:.4g} x commanded speed; 3-sigma bounds give the guaranteed threshold; step L = "
          "{L:g} per iteration ({Lsrc}); random motion '{m}' (ours: the thesis's law and step "
          "are not known); a step reaches the goal when its straight segment meets the disk "
          "(docs/plane.md).")


def _model(loop: Any) -> str:
    from jostle.continuous.plane.model import STEP

    src = ("calibrated: fitted so that a0 = 3, figure 1.9" if loop.step == STEP.value
           and loop.motion == "direction" else "ours, not calibrated")
    return _MODEL.format(ss=loop.sigma_sense, sv=loop.sigma_vel, L=loop.step, m=loop.motion,
                         Lsrc=src)


def _fig(ctx: ReportContext, handles: Any, name: str) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(handles.figure, path)
    return ctx.rel(path)


def _thresholds(ctx: ReportContext, cal: _Calibration) -> Section:
    from jostle.continuous.noise import guaranteed_thresholds, worst_case_thresholds

    t0 = time.perf_counter()
    closed = guaranteed_thresholds()
    with ctx.timed("plane thresholds (worst-case search)"):
        num = worst_case_thresholds()
    checks = [
        CLAIMS["sensed"].check(closed.sensed, name="8.1 (closed form)"),
        CLAIMS["true"].check(closed.true, name="15.1 (closed form)"),
        CLAIMS["sensed"].check(num.sensed, name="8.1 (worst-case search)"),
        CLAIMS["true"].check(num.true, name="15.1 (worst-case search)"),
        Check(name="closed form = worst-case search", computed=abs(num.sensed - closed.sensed)
              + abs(num.true - closed.true), expected=0.0, tolerance=1e-9,
              passed=abs(num.sensed - closed.sensed) + abs(num.true - closed.true) <= 1e-9,
              where="thesis-notes §5.3", note="sum of absolute differences"),
    ]
    return Section(
        id="plane/thresholds", title="Guaranteed-progress thresholds 8.1 and 15.1",
        claim=CLAIMS["sensed"].text + " " + CLAIMS["true"].text,
        thesis="8.1 and 15.1",
        ours={"closed_form": closed.to_dict(), "worst_case_search": num.to_dict()},
        model="3-sigma bounds: sensing ball radius 3 x 7/3 = 7, velocity error at most 3 x 1/6 = "
              "1/2 of the commanded speed (a 30-degree cone). sensed = eps_s/sqrt(1 - eps_v^2), "
              "true = eps_s + sensed.",
        command="jostle plane thresholds --json",
        checks=checks, seconds=time.perf_counter() - t0,
        notes="Predictions: the thresholds follow from the stated error bounds alone (no "
              "parameter of ours or calibrated one enters).",
        table=[["method", "sensed", "true"], ["closed form", closed.sensed, closed.true],
               ["worst-case search", num.sensed, num.true]],
    )


@dataclass(frozen=True)
class _Calibration:
    """The step used by this run's sections, the record listed, and this run's fit."""

    step: float
    record: Calibrated
    fresh: Calibrated
    seconds: float


def _calibrate(ctx: ReportContext) -> _Calibration:
    """Run the step's fit (cheap: semi-analytic) and choose the value the sections use."""
    from jostle.continuous.plane.model import STEP
    from jostle.report.calibration import fit_plane_step

    t0 = time.perf_counter()
    with ctx.timed("plane calibration: fit L to a0 = 3"):
        fresh = fit_plane_step(target=CLAIMS["a0"].value)
    use = fresh if ctx.refit else STEP
    return _Calibration(step=use.value, record=use, fresh=fresh,
                        seconds=time.perf_counter() - t0)


def _velocity(ctx: ReportContext, cal: _Calibration) -> Section:
    from jostle.continuous.plane import (
        MOTIONS,
        FeedbackLoop,
        estimate_radial_moments,
        radial_moments,
        step_for_zero,
        zero_velocity_radius,
    )
    from jostle.continuous.plane.model import STEP
    from jostle.plotting.calibration import plot_plane_sensitivity
    from jostle.plotting.plane import plot_radial_velocity
    from jostle.report.calibration import plane_step_sweep

    t0 = time.perf_counter()
    loop = FeedbackLoop(step=cal.step)
    a = np.linspace(0.05, 20.0, 200)
    m = radial_moments(loop, a)
    a0 = zero_velocity_radius(loop)
    n_mc = 20_000 if ctx.quick else 200_000
    a_mc = np.array([0.5, 1.5, 2.5, 3.5, 5.0, 7.0, 9.0, 12.0, 16.0, 20.0])
    with ctx.timed(f"plane radial velocity Monte Carlo ({n_mc} per point)"):
        est = estimate_radial_moments(loop, a_mc, n_samples=n_mc, rng=ctx.seed)
    semi = radial_moments(loop, a_mc)
    z = np.abs(est.drift - semi.drift) / est.drift_se
    steps = (0.1, 0.25, 0.5, 1.0, 2.0) if ctx.quick else (
        0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0)
    with ctx.timed(f"plane sensitivity to L ({len(steps)} steps)"):
        sweep = plane_step_sweep(steps, loop=loop, n_grid=300 if ctx.quick else 1500)
    table: list[list[Any]] = [["step L", *[f"a0 ({mo})" for mo in MOTIONS],
                               *[f"diffusion time {sweep.start:g} -> goal {g:g}"
                                 for g in sweep.goals]]]
    a0_grid: dict[str, dict[str, float]] = {mo: {} for mo in MOTIONS}
    for i, L in enumerate(sweep.steps.tolist()):
        row: list[Any] = [L]
        for mo in MOTIONS:
            v = float(sweep.a0[mo][i])
            a0_grid[mo][f"{L:g}"] = v
            row.append(v)
        row.extend(float(t) for t in sweep.diffusion_time[i])
        table.append(row)
    exact_step = {"direction": cal.fresh.fit.optimum,
                  "disk": step_for_zero(CLAIMS["a0"].value or 3.0, motion="disk", tol=1e-6)}
    fig = _fig(ctx, plot_radial_velocity(m, estimate=est, a0=a0), "plane_fig1_9_velocity")
    sens = _fig(ctx, plot_plane_sensitivity(sweep, step=cal.step,
                                            target=float(CLAIMS["a0"].value or 3.0),
                                            target_tol=CLAIMS["a0"].abs_tol,
                                            optimum=cal.fresh.fit.optimum),
                "plane_sensitivity_step")
    fresh_ok = (cal.fresh.value == STEP.value
                and abs(cal.fresh.fit.optimum - STEP.fit.optimum) <= 1e-5)
    checks = [
        CLAIMS["a0"].check(a0, name=f"a0 at the calibrated step L = {cal.step:g} (direction law)",
                           kind="calibration",
                           note=f"L was fitted to this figure (raw root {cal.fresh.fit.optimum:.4f}"
                                f", rounded to {STEP.fit.resolution:g}): passes by construction"),
        Check(name="cached calibration is current: this run's fit gives the declared L",
              computed=cal.fresh.fit.optimum, expected=STEP.fit.optimum, tolerance=1e-5,
              passed=fresh_ok, where="jostle.continuous.plane.model.STEP",
              note=f"rounded: {cal.fresh.value:g} (fit) vs {STEP.value:g} (declared); "
                   f"{cal.fresh.fit.evaluations} evaluations of a0",
              kind="calibration", role="consistency"),
        Check(name="semi-analytic drift within Monte-Carlo CI", computed=float(z.max()),
              expected=0.0, tolerance=4.5, passed=bool(z.max() <= 4.5),
              where="thesis-notes §5.4.1",
              note=f"largest |z| over {a_mc.size} distances, {n_mc} samples each (a 4.5-sigma "
                   "band fails falsely ~7e-5 of the time for 10 points)"),
    ]
    return Section(
        id="plane/fig1.9", title="Figure 1.9: expected radial velocity and its zero a0",
        claim=CLAIMS["a0"].text, thesis="a0 ≈ 3",
        ours={"a0": a0, "a0_by_step_and_motion": a0_grid, "step_giving_a0_3": exact_step,
              "sensitivity": sweep.to_dict(),
              "curve": [[float(x), float(y)] for x, y in zip(m.a[::10], m.drift[::10])],
              "monte_carlo": est.to_dict(), "thresholds": loop.thresholds.to_dict()},
        model=_model(loop) + " a0 depends on L and the random-motion law: the thesis's figure is "
              f"reproduced by L ≈ {exact_step['direction']:.3f} (direction law) or "
              f"L ≈ {exact_step['disk']:.3f} (disk law); the model uses the direction law "
              f"with L = {cal.step:g}, so a0 is a calibration, not a prediction.",
        command="jostle plane velocity --step 0.25 --motion direction --json "
                "--mc-samples 200000 --plot fig1_9.png",
        checks=checks, figures=[fig, sens], table=table, seconds=time.perf_counter() - t0,
        calibrated=[cal.record],
        notes="Sensitivity: a0 (the calibration target) and the diffusion's expected passage "
              f"times (predictions) for L in [{steps[0]:g}, {steps[-1]:g}]; the guaranteed "
              f"thresholds {sweep.thresholds[0]:.2f} and {sweep.thresholds[1]:.2f} do not "
              "depend on L.",
    )


def _times(ctx: ReportContext, cal: _Calibration) -> Section:
    from jostle.continuous.plane import FeedbackLoop
    from jostle.continuous.plane.diffusion import RadialDiffusion as RD
    from jostle.continuous.plane.diffusion import bessel_time, passage_time, time_grid
    from jostle.plotting.plane import plot_convergence_times, plot_time_distribution

    t0 = time.perf_counter()
    loop = FeedbackLoop(step=cal.step)
    goals = [0.5, 1.0, 3.0, 5.0, 8.0]
    starts = [10.0, 20.0]
    n = 300 if ctx.quick else 2000
    with ctx.timed(f"plane convergence-time grid ({n} episodes per cell)"):
        tg = time_grid(loop, goals, starts, n_episodes=n, rng=ctx.seed)
    table: list[list[Any]] = [["goal", "start", "diffusion", "drift bound", "sim mean",
                               "ci95 lo", "ci95 hi", "median", "q90", "censored"]]
    for r in tg.rows:
        s = r.simulated
        q50, q90 = s.quantiles([0.5, 0.9])
        table.append([r.goal_radius, r.start, r.diffusion, r.drift_bound, s.mean,
                      s.ci95[0], s.ci95[1], q50, q90, s.n_censored])
    figs = [_fig(ctx, plot_convergence_times(tg), "plane_fig5_8_times")]
    sel = [i for i, r in enumerate(tg.rows) if r.start == 10.0]
    figs.append(_fig(ctx, plot_time_distribution([tg.results[i] for i in sel],
                                                 [f"goal {tg.rows[i].goal_radius:g}"
                                                  for i in sel]), "plane_fig5_10_cdf"))
    # the solver against the 2-D Bessel closed form (same code path as the loop's times)
    s2 = 0.5
    bes = RD.from_functions(lambda r: s2 / (2 * r), lambda r: np.full_like(r, s2), r_min=0.5,
                            r_max=80.0)
    num, exact = passage_time(bes, 0.5, 10.0), bessel_time(10.0, goal_radius=0.5, outer=80.0,
                                                          sigma2=s2)
    checks = [Check(name="passage-time solver vs 2-D Bessel closed form",
                    computed=float(num), expected=float(exact), tolerance=1e-7 * exact,
                    passed=abs(num - exact) <= 1e-7 * exact, where="thesis-notes §5.1.4")]
    censored = sum(r.simulated.n_censored for r in tg.rows)
    checks.append(Check(name="every simulated run reached the goal", computed=float(censored),
                        expected=0.0, tolerance=0.0, passed=censored == 0,
                        where="thesis-ch1.txt L916-921 (converges for goals of any size)"))
    return Section(
        id="plane/times", title="Figures 5.8-5.10: convergence times, diffusion vs simulation",
        claim="Figures 5.8 through 5.10 indicate the expected convergence times of the feedback "
              "strategy for different starting locations and different goal radii.",
        thesis="the figures' numbers are not available (thesis-notes §5.4.2: NOT FOUND)",
        ours=tg.to_dict(),
        model=_model(loop) + f" Diffusion: radial drift and second-moment variance of one "
              f"iteration, reflecting at {tg.outer:g}; {n} simulated episodes per cell from a "
              "start on the x-axis.",
        command=f"jostle plane sweep --goal-radii 0.5,1,3,5,8 --starts 10,20 --trials {n} "
                f"--seed {ctx.seed} --json",
        checks=checks, figures=figs, table=table, seconds=time.perf_counter() - t0,
        calibrated=[cal.record],
        notes="Predictions at the calibrated step (their dependence on L is drawn in the "
              "figure-1.9 section's sensitivity figure).  The diffusion under-estimates the "
              "chain's times, most for the smallest goals "
              "(a step is then comparable to the goal); the drift bound applies only beyond a0.",
    )


def _guaranteed(ctx: ReportContext, cal: _Calibration) -> Section:
    from jostle.continuous.plane import FeedbackLoop, zero_velocity_radius
    from jostle.continuous.plane.diffusion import loop_diffusion, passage_time, time_grid

    t0 = time.perf_counter()
    loop = FeedbackLoop(step=cal.step)
    th = loop.thresholds
    goals = [0.25, 1.0, 3.0, 8.0, th.true, 16.0]
    start = 25.0
    n = 200 if ctx.quick else 1000
    with ctx.timed("plane guaranteed vs randomized"):
        tg = time_grid(loop, goals, [start], n_episodes=n, rng=ctx.seed)
    diff = loop_diffusion(loop, r_min=goals[0])
    table: list[list[Any]] = [["goal radius", "guaranteed plan exists", "randomized: sim mean",
                               "ci95 lo", "ci95 hi", "diffusion", "censored"]]
    for r in tg.rows:
        g = r.goal_radius
        s = r.simulated
        table.append([g, "yes" if g >= th.true else "no", s.mean, s.ci95[0],
                      s.ci95[1], passage_time(diff, g, start), s.n_censored])
    a0 = zero_velocity_radius(loop)
    censored = sum(r.simulated.n_censored for r in tg.rows)
    from jostle.continuous.plane import sample_trajectories
    from jostle.plotting.plane import plot_trajectories

    tr = sample_trajectories(loop.replace(goal_radius=1.0, step=1.0), 12.0, n=6, horizon=3000,
                             rng=ctx.seed)
    fig = _fig(ctx, plot_trajectories(tr), "plane_trajectories")
    checks = [
        CLAIMS["true"].check(th.true, name="guaranteed plans need goal radius >= 15.1"),
        Check(name="randomized loop reaches goals of every radius tried", computed=float(censored),
              expected=0.0, tolerance=0.0, passed=censored == 0, where="thesis-ch1.txt L934-940"),
    ]
    return Section(
        id="plane/guaranteed-vs-randomized",
        title="Guaranteed (radius 15.1 and up) against randomized (any radius)",
        claim="A planner wishing to guarantee progress would only construct plans for goals of "
              "radii larger than 15.1; the randomized feedback strategy converges to goals of "
              "arbitrary size, and quickly for radii as small as 3.",
        thesis="15.1; a0 ≈ 3",
        ours={"threshold_true": th.true, "a0": a0, "start": start, "rows": [r.to_dict() for r in tg.rows]},
        model=_model(loop),
        command=f"jostle plane sweep --goal-radii 0.25,1,3,8,15.083,16 --starts {start:g} "
                f"--trials {n} --seed {ctx.seed} --json",
        checks=checks, table=table, figures=[fig], seconds=time.perf_counter() - t0,
        calibrated=[cal.record],
        notes=f"a0 = {a0:.3f} is the figure L was fitted to (the figure-1.9 section), so it is "
              "not counted again here.  Sample trajectories (goal radius 1, step 1, start 12): "
              "directed steps outside the "
              "sensed threshold, a random walk with drift inside it.",
    )


def _bias(ctx: ReportContext, cal: _Calibration) -> Section:
    from jostle.continuous.plane import FeedbackLoop
    from jostle.continuous.plane.diffusion import time_grid

    t0 = time.perf_counter()
    loop = FeedbackLoop(step=1.0)
    biases = [0.0, 1.0, 2.0, 3.0, 5.0]
    n = 200 if ctx.quick else 1000
    with ctx.timed("plane bias sweep"):
        tg = time_grid(loop, [2.0, 3.0, 5.0], [10.0], biases=biases, n_episodes=n,
                       rng=ctx.seed)
    table: list[list[Any]] = [["bias", "goal", "sim mean", "ci95 lo", "ci95 hi", "q90",
                               "censored"]]
    for r in sorted(tg.rows, key=lambda r: (r.goal_radius, r.bias)):
        s = r.simulated
        table.append([r.bias, r.goal_radius, s.mean, s.ci95[0], s.ci95[1],
                      s.quantiles([0.9])[0], s.n_censored])
    censored = sum(r.simulated.n_censored for r in tg.rows)
    return Section(
        id="plane/bias", title="Constant sensor biases: the random motions keep the goal reachable",
        claim="(Thesis section 5.4.3 'Biases'; its content is not available.)  Randomization "
              "helped where biases would defeat a purely sensed strategy (thesis-ch1.txt "
              "L780-785).",
        thesis="not available (thesis-notes §5.4.3: NOT FOUND)",
        ours={"rows": [r.to_dict() for r in tg.rows]},
        model=_model(loop) + " A constant bias of the stated magnitude along the x-axis is "
              "added to every reading; starts uniform on the circle of radius 10 (ours).",
        command=f"jostle plane sweep --step 1 --goal-radii 2,3,5 --starts 10 --biases 0,1,2,3,5 "
                f"--trials {n} --seed {ctx.seed} --json",
        checks=[Check(name="every biased run reached the goal", computed=float(censored),
                      expected=0.0, tolerance=0.0, passed=censored == 0,
                      where="thesis-notes §5.4.3")],
        table=table, seconds=time.perf_counter() - t0,
    )


def _three_d(ctx: ReportContext, cal: _Calibration) -> Section:
    from jostle.continuous.plane import FeedbackLoop, zero_velocity_radius
    from jostle.continuous.plane.diffusion import bessel_time, loop_diffusion, passage_time, time_grid

    t0 = time.perf_counter()
    goals = [1.0, 3.0, 5.0]
    start = 10.0
    n = 200 if ctx.quick else 1000
    table: list[list[Any]] = [["dim", "a0", "goal", "diffusion", "sim mean", "ci95 lo",
                               "ci95 hi", "censored"]]
    ours: dict[str, Any] = {}
    for dim in (2, 3):
        loop = FeedbackLoop(step=1.0, dim=dim)
        a0 = zero_velocity_radius(loop)
        with ctx.timed(f"plane {dim}-D loop"):
            tg = time_grid(loop, goals, [start], n_episodes=n, rng=ctx.seed)
        diff = loop_diffusion(loop, r_min=goals[0])
        ours[f"dim{dim}"] = {"a0": a0, "rows": [r.to_dict() for r in tg.rows]}
        for r in tg.rows:
            s = r.simulated
            table.append([dim, a0, r.goal_radius, passage_time(diff, r.goal_radius, start),
                          s.mean, s.ci95[0], s.ci95[1], s.n_censored])
    # pure diffusion: the Bessel process, 2-D against 3-D (same per-axis variance, wall at 10)
    bes = {f"dim{d}": {str(g): bessel_time(start, goal_radius=g, outer=start, dim=d)
                       for g in (0.1, 0.5, 1.0)} for d in (2, 3)}
    ours["bessel_time_start10_wall10"] = bes
    return Section(
        id="plane/3d", title="Extension: the same loop in three dimensions",
        claim="Higher dimensional analyses of the discussion of chapter 5 apply more generally "
              "(thesis-ch1.txt L845-846); the thesis only indicates them.",
        thesis="not stated",
        ours=ours,
        model="Same loop and per-axis errors in 3-D (ours): the guaranteed threshold is "
              "unchanged (the worst case is planar), readings spread over a sphere, random "
              "directions uniform on the sphere; step L = 1 (ours, not calibrated: the "
              "comparison is between dimensions at one step).  Predictions: no number here "
              "was fitted.",
        command=f"jostle plane sweep --dim 3 --step 1 --goal-radii 1,3,5 --starts 10 --trials {n}"
                f" --seed {ctx.seed} --json",
        table=table, seconds=time.perf_counter() - t0,
        notes="Pure diffusion to a small goal is far slower in 3-D (time ∝ r_g^{2-d} against "
              "ln(1/r_g) in 2-D): see the Bessel times in 'ours'.  Where the drift points inward "
              "the sensed steps dominate and the dimension matters little.",
    )


def build(ctx: ReportContext) -> list[Section]:
    """The plane sections of ``jostle reproduce`` (``ctx.quick``: fewer samples and episodes)."""
    cal = _calibrate(ctx)
    out = []
    for make in (_thresholds, _velocity, _times, _guaranteed, _bias, _three_d):
        t0 = time.perf_counter()
        try:
            sec = make(ctx, cal)
        except Exception as exc:  # a failed section is reported, not fatal to the report
            sec = Section(id=f"plane/{make.__name__.strip('_')}", title=make.__name__, claim="",
                          thesis="", ours={}, model="", command="",
                          error=f"{type(exc).__name__}: {exc}")
        sec.seconds = time.perf_counter() - t0
        if make is _velocity:
            sec.seconds += cal.seconds
        out.append(sec)
    return out
