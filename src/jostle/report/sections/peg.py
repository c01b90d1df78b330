"""Report sections for the camera-guided peg-in-hole (thesis ch. 1.1, thesis-ch1.txt L583-840).

Four sections: the calibration of the sensed gain (with its sensitivity sweep), the experiment
by start quadrant, the quadrant-level Markov estimate, and the baselines (the loop without
randomization, the spiral search).  The thesis's numbers are :class:`Claim` objects, used for
comparison only, except that the fast quadrant's "about 3" is the target the sensed gain is
fitted to (:data:`jostle.continuous.peg.model.SENSED_GAIN`): that check is a calibration, and
the slower quadrants and the Markov estimate are predictions.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from jostle.report.framework import Check, Claim, ReportContext, Section

__all__ = ["CLAIMS", "build"]

CLAIMS: dict[str, Claim] = {
    "fast": Claim(
        key="ch1.1/fast-quadrant-motions", where="thesis-ch1.txt L806-809, L819-821",
        text="From the quadrant diagonally opposite the camera the assembly took three motions "
             "on average (two to insert, one to recognise).", value=3.0, abs_tol=1.0),
    "others": Claim(
        key="ch1.1/other-quadrants-motions", where="thesis-ch1.txt L809-811",
        text="For the other regions fourteen motions seems to have been a rough average "
             "(taken over fifty trials).", value=14.0, abs_tol=5.0),
    "markov": Claim(
        key="ch1.1/markov-rough-estimate", where="thesis-ch1.txt L817-829",
        text="Rough Markov analysis: a start outside the fast quadrant needs about "
             "(2 + 1) x 4 + 3 = 15 motions.", value=15.0, abs_tol=5.0),
}

_MODEL = ("31 x 18 mm peg over a 31.75 x 19 mm hole, 3 DOF on the plate; camera at "
          "({cx:g}, {cy:g}, {cz:g}) mm looking down, peg {hp:g} mm tall occluding the backlit "
          "hole in perspective; edges with noise {en:g} mm and blooming {bl:g} mm; a reading "
          "needs two perpendicular pairs of close, parallel peg and hole edges; the loop "
          "commands {g:g} of the suggested motion (sensed gain, CALIBRATED: fitted so that the "
          "fast quadrant's mean comes as close to the thesis's 3 as the model allows); "
          "calibration bias sd {cr:g} deg / {cs:g} / {co:g} mm per run; random motions up to "
          "{rs:g} mm; starts uniform within {sr:g} mm; false slit rate {fp:g} per picture "
          "(docs/peg.md; every parameter but the gain is ours or the thesis's, none fitted).")


def _model_text(p: Any) -> str:
    return _MODEL.format(cx=p.camera_x, cy=p.camera_y, cz=p.camera_z, hp=p.peg_height,
                         en=p.edge_noise, bl=p.blooming, g=p.sensed_gain, cr=p.calib_rot_deg,
                         cs=p.calib_scale, co=p.calib_offset, rs=p.random_step,
                         sr=p.start_radius, fp=p.false_positive)


def _lands(check: Check) -> str:
    d = check.deviation
    if d is None or check.expected is None:
        return ""
    return (f"lands {d:+.2f} from the thesis's {check.expected:g} "
            f"({100 * d / check.expected:+.0f}%; tolerance ±{check.tolerance:g})")


def _with_lands(check: Check, note: str) -> Check:
    return dataclasses.replace(check, note=note.format(lands=_lands(check)))


def _fig(ctx: ReportContext, handles: Any, name: str) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(handles.figure, path)
    return ctx.rel(path)


def build(ctx: ReportContext) -> list[Section]:
    """The peg-in-hole sections of ``jostle reproduce`` (``ctx.quick``: fewer trials)."""
    from jostle.continuous.peg import PegParams, compare, experiment, trajectories
    from jostle.continuous.peg.model import SENSED_GAIN
    from jostle.plotting.calibration import plot_peg_sensitivity
    from jostle.plotting.peg import (
        plot_comparison,
        plot_histograms,
        plot_scene,
        plot_start_plane,
        plot_trajectories,
    )
    from jostle.report.calibration import PEG_GAIN_GRID, peg_gain_sweep

    # the fit's search: the full grid (step 0.05) in the full run, every other gain when quick
    grid = PEG_GAIN_GRID[::2] if ctx.quick else PEG_GAIN_GRID
    from jostle.solvers import foundation_solver

    n = 3000 if ctx.quick else 20000
    n_cmp = 300 if ctx.quick else 2000
    sections: list[Section] = []

    # --- 0. the calibration: the fast quadrant against the gain (the fit's search) ---
    t0 = time.perf_counter()
    with ctx.timed(f"peg calibration: {len(grid)} gains x {n} runs"):
        sweep = peg_gain_sweep(PegParams(), gains=grid, n_episodes=n, seed=ctx.seed,
                               target=CLAIMS["fast"].value, log=ctx.log)
    fresh = sweep.calibrated()
    use = fresh if ctx.refit else SENSED_GAIN
    params = dataclasses.replace(PegParams(), sensed_gain=use.value)
    cached = SENSED_GAIN.fit
    same_budget = (cached.seed == ctx.seed and cached.budget == fresh.fit.budget
                   and cached.evaluations == fresh.fit.evaluations)
    tol = 1e-9 if same_budget else SENSED_GAIN.fit.resolution
    current = Check(
        name="cached calibration is current: this run's fit gives the declared gain",
        computed=fresh.value, expected=SENSED_GAIN.value, tolerance=tol,
        passed=abs(fresh.value - SENSED_GAIN.value) <= tol,
        where="jostle.continuous.peg.model.SENSED_GAIN",
        note=(f"this run: optimum {fresh.fit.optimum:.4f} ({fresh.fit.budget}, seed "
              f"{fresh.fit.seed}); cached: {cached.optimum:.4f} ({cached.budget}, seed "
              f"{cached.seed}); " + ("same budget and seed: must agree exactly"
                                     if same_budget else "other budget or seed: within one "
                                     "grid step")),
        kind="calibration", role="consistency")
    fig_sens = _fig(ctx, plot_peg_sensitivity(
        sweep, gain=use.value,
        others=(float(CLAIMS["others"].value or 0.0), CLAIMS["others"].abs_tol),
        markov=(float(CLAIMS["markov"].value or 0.0), CLAIMS["markov"].abs_tol)),
        "peg-sensitivity-gain")
    i_fit = sweep.fit.best_index
    sections.append(Section(
        id="peg-calibration", title="Peg-in-hole: calibrating the sensed gain (ch. 1.1)",
        claim="The sensed gain (the fraction of the camera's suggested motion the loop "
              "commands; the thesis does not give it) is fitted so that the fast quadrant's "
              "mean is as close as the model allows to the thesis's 3 motions; every other "
              "figure of the peg sections is then a prediction.",
        thesis="about 3 motions from the fast quadrant (the fit's target, L806-809)",
        ours={"calibrated": use.to_dict(), "this_run_fit": fresh.to_dict(),
              "sweep": sweep.to_dict()},
        model=_model_text(params) + f" The sweep: gains {grid[0]:g} to "
              f"{grid[-1]:g} in steps of {grid[1] - grid[0]:.2g}, {n} runs each from one seed (common "
              "random numbers), objective (fast-quadrant mean - 3)^2, refined by the vertex of "
              "the parabola through the best gain and its neighbours, rounded to 0.05.",
        command=f"jostle reproduce --only peg --seed {ctx.seed}"
                + (" --quick" if ctx.quick else "") + " (add --refit to use this run's fit)",
        checks=[current], figures=[fig_sens], table=sweep.rows(), calibrated=[use],
        notes=f"The fast quadrant's mean has its minimum {sweep.fast[i_fit]:.2f} at gain "
              f"{sweep.gains[i_fit]:g}: the thesis's 3 lies just below what the model reaches, "
              "so the fit goes to the minimum.  Over the same range the slower quadrants move "
              f"from {sweep.others[0]:.1f} (gain {sweep.gains[0]:g}) to {sweep.others[-1]:.1f} "
              f"(gain {sweep.gains[-1]:g}) and the Markov estimate from "
              f"{sweep.markov_others[0]:.1f} to {sweep.markov_others[-1]:.1f}: the "
              "predictions depend on the gain, and the one chosen is the fast quadrant's best, "
              "not theirs.  " + ("--refit: this run's fit is used."
                                 if ctx.refit else "The report uses the declared (cached) gain; "
                                 "--refit uses this run's."),
        seconds=time.perf_counter() - t0))

    # --- 1. the experiment by start quadrant ---
    t0 = time.perf_counter()
    exp = sweep.at(params.sensed_gain)
    if exp is None:  # the gain is off the sweep's grid
        with ctx.timed(f"peg experiment ({n} runs)"):
            exp = experiment(params, n_episodes=n, rng=ctx.seed, markov_solver=foundation_solver)
    d = exp.to_dict()
    opp = f"Q{params.opposite_quadrant}"
    opp_stats = exp.quadrants[opp]
    others_check = CLAIMS["others"].check(exp.others_mean, kind="prediction")
    checks = [
        Check(name="the fast quadrant is the one diagonally opposite the camera",
              computed=float(exp.fast_quadrant == opp), expected=1.0, tolerance=0.0,
              passed=exp.fast_quadrant == opp, where="thesis-ch1.txt L806-809",
              note=f"fastest {exp.fast_quadrant}, camera towards Q{params.camera_quadrant}"),
        CLAIMS["fast"].check(opp_stats.mean_motions, kind="calibration",
                             note=f"the gain was fitted to this figure; ours over "
                                  f"{opp_stats.inserted} runs, 95% CI "
                                  f"[{opp_stats.ci95[0]:.2f}, {opp_stats.ci95[1]:.2f}]"),
        dataclasses.replace(
            others_check,
            note=f"prediction: {_lands(others_check)}; ours over the other three quadrants, "
                 f"95% CI [{exp.others_ci95[0]:.2f}, {exp.others_ci95[1]:.2f}]; the thesis's "
                 "figure is a rough average over 50 trials"),
    ]
    figs: list[str] = []
    figs.append(_fig(ctx, plot_scene(params, (4.0, 3.0, 0.01), rng=ctx.seed),
                     "peg-scene-blind"))
    figs.append(_fig(ctx, plot_scene(params, (-4.0, -3.0, 0.01), rng=ctx.seed),
                     "peg-scene-clear"))
    figs.append(_fig(ctx, plot_trajectories(trajectories(params, n_episodes=6, rng=ctx.seed),
                                            params), "peg-trajectories"))
    figs.append(_fig(ctx, plot_start_plane(exp.trials), "peg-start-plane"))
    figs.append(_fig(ctx, plot_histograms(exp), "peg-histograms"))
    table: list[list[Any]] = [["start quadrant", "runs", "mean motions", "95% CI", "median",
                               "Markov", "false slit", "censored"]]
    for q, st in exp.quadrants.items():
        table.append([q, st.trials, round(st.mean_motions, 2),
                      f"[{st.ci95[0]:.2f}, {st.ci95[1]:.2f}]", st.median_motions,
                      round(st.markov, 2), st.false_recognitions, st.censored])
    ours = {k: d[k] for k in ("trials", "overall_mean_motions", "overall_ci95", "fast_quadrant",
                              "others_mean_motions", "others_ci95", "never_inserted",
                              "false_recognitions", "censored", "camera")}
    ours["quadrants"] = {q: {"mean_motions": v["mean_motions"], "ci95": v["ci95"],
                             "trials": v["trials"]} for q, v in d["quadrants"].items()}
    ours["sensed_gain"] = params.sensed_gain
    sections.append(Section(
        id="peg-experiment", title="Randomized peg-in-hole: motions by start quadrant (ch. 1.1)",
        claim="Starting within 10 mm of the hole, the quadrant diagonally opposite the camera "
              "inserts in about 3 motions; the others take about 14 on average.",
        thesis="3 motions (fast quadrant); about 14 elsewhere, over 50 trials (L804-811)",
        ours=ours, model=_model_text(params),
        command=f"jostle peg experiment --trials {n} --seed {ctx.seed} "
                f"--sensed-gain {params.sensed_gain:g} --json",
        checks=checks, figures=figs, table=table, calibrated=[use],
        notes="Means are over runs that inserted; runs ended by a false slit are counted apart. "
              "Which quadrant is fast, and that the others are slow, come out of the camera "
              "geometry (parallax hides the far gap when the peg lies between camera and hole); "
              "no parameter is set per quadrant.  The fast quadrant's ~3 motions are the "
              f"calibration target of the sensed gain ({params.sensed_gain:g}, section "
              "peg-calibration), not a prediction; the slower quadrants' mean is a prediction.",
        seconds=time.perf_counter() - t0))

    # --- 2. the Markov estimate ---
    t0 = time.perf_counter()
    mk = exp.markov
    if mk is not None:
        tr = exp.trials
        fq = params.opposite_quadrant
        w = np.array([np.sum(tr.start_quadrant == q) for q in range(1, 5)], dtype=np.float64)
        w[fq - 1] = 0.0
        others = float(np.sum(w * mk.expected) / max(w.sum(), 1.0))
        rows: list[list[Any]] = [["from", "P->Q1", "P->Q2", "P->Q3", "P->Q4", "P->IN",
                                  "E[motions] chain", "simulated"]]
        for i, q in enumerate(("Q1", "Q2", "Q3", "Q4")):
            rows.append([q, *[round(float(x), 3) for x in mk.probabilities[i]],
                         round(float(mk.expected[i]), 2),
                         round(exp.quadrants[q].mean_motions, 2)])
        sections.append(Section(
            id="peg-markov", title="The rough Markov estimate of the peg-in-hole (ch. 1.1)",
            claim="A quadrant-level Markov chain explains the observed times: (2+1) x 4 + 3 = 15.",
            thesis="15 motions for a start outside the fast quadrant (L817-829)",
            ours={"markov_others": others, "markov_overall": mk.overall,
                  "simulated_overall": exp.overall_mean, "simulated_others": exp.others_mean,
                  "expected_by_quadrant": dict(zip(("Q1", "Q2", "Q3", "Q4"),
                                                   mk.expected.tolist())),
                  "probabilities": mk.probabilities.tolist(), "solver": mk.solver},
            model="Chain on {Q1, Q2, Q3, Q4, IN}: the peg's quadrant at each picture, "
                  "transition probabilities counted from every motion of the experiment's runs, "
                  "solved by jostle.analysis.expected_steps; +1 motion to recognise.",
            command=f"jostle peg experiment --trials {n} --seed {ctx.seed} --json",
            checks=[
                _with_lands(CLAIMS["markov"].check(others), "prediction: {lands}; ours: the "
                            "chain's expectation averaged over starts outside the fast "
                            "quadrant"),
                Check(name="chain agrees with the simulation it was estimated from",
                      computed=mk.overall, expected=exp.overall_mean,
                      tolerance=0.2 * exp.overall_mean,
                      passed=abs(mk.overall - exp.overall_mean) <= 0.2 * exp.overall_mean,
                      note="the quadrant process is not exactly Markov (position within a "
                           "quadrant and the run's calibration matter), so only rough "
                           "agreement is expected (20%)"),
            ],
            table=rows, calibrated=[use], seconds=time.perf_counter() - t0))

    # --- 3. baselines ---
    t0 = time.perf_counter()
    with ctx.timed(f"peg baselines ({n_cmp} runs each)"):
        cmp_ = compare(params, n_episodes=n_cmp, rng=ctx.seed)
    cd = cmp_.to_dict()
    fig = _fig(ctx, plot_comparison(cmp_), "peg-compare")
    rows2: list[list[Any]] = [["strategy", "mean motions", "Q1", "Q2", "Q3", "Q4", "censored",
                               "censored in (final quadrant)"]]
    for k, v in cd.items():
        qs = v["quadrants"]
        rows2.append([k, round(v["overall_mean_motions"], 2),
                      *[round(qs[q]["mean_motions"], 1) if math.isfinite(qs[q]["mean_motions"])
                        else "-" for q in qs], v["censored"],
                      ", ".join(f"{q}:{c}" for q, c in v["censored_final_quadrants"].items() if c)])
    det = {k: v for k, v in cd.items() if k.startswith("deterministic")}
    worst_det = max(v["censored"] for v in det.values()) / n_cmp if det else 0.0
    rand_cens = cd["randomized"]["censored"] / n_cmp
    sections.append(Section(
        id="peg-baselines", title="Peg-in-hole baselines: no randomization, spiral search",
        claim="Without randomization the loop can get stuck cycling between a blind spot and "
              "the place the camera sends it back to; random motions break the loop.",
        thesis="qualitative (L828-839); no number stated",
        ours={k: {"mean_motions": v["overall_mean_motions"], "censored": v["censored"],
                  "never_inserted": v["never_inserted"]} for k, v in cd.items()},
        model=_model_text(params) + " Baselines: deterministic fallback motion of 2.5 mm in a "
              "fixed direction; blind Archimedean spiral about the start (pitch and step "
              f"{params.spiral_pitch:g} mm); false slit rate 0 so that cycles show as censored.",
        command=f"jostle peg compare --trials {n_cmp} --seed {ctx.seed} --json",
        checks=[Check(name="a deterministic fallback cycles where the randomized loop does not",
                      computed=worst_det, expected=None, tolerance=0.0,
                      passed=worst_det > 0.0 and rand_cens == 0.0,
                      where="thesis-ch1.txt L828-839",
                      note=f"largest censored share among fixed fallbacks {worst_det:.3f}; "
                           f"randomized {rand_cens:.3f} (horizon 300)")],
        figures=[fig], table=rows2, calibrated=[use], seconds=time.perf_counter() - t0))
    return sections
