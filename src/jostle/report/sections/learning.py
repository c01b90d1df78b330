"""Report sections: the peg-in-hole and the planar loop learned from logged runs (issue 17).

The thesis gave a point estimate (15 motions, from a rough quadrant chain; "fourteen motions ...
taken over fifty trials", thesis-ch1.txt L793-794, L817-829).  Here the quadrant chain is learned
from N simulated runs with confidence sets at 95 %, and the certified best and worst expected
motions over those sets give a band that must contain the chain's true expected time with
probability >= 95 % over the data.  The checks test that claim against the Markov estimate of a
large independent batch (the abstraction's expected time), and the band's shrinking with N.

The planar loop of figure 1.9 gets the same treatment with its distance to the goal binned into
rings (:mod:`jostle.learn.plane`).  Rings are not Markov, so whether the band covers the loop's
true mean is measured (a table column and an empirical coverage rate over repeated batches), not
checked; what is checked is what holds whatever the dynamics (the point estimate equals the runs'
mean exactly), the band's shrinking, and its coverage on a truly Markov ring chain.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

from jostle.report.framework import Check, ReportContext, Section

__all__ = ["build"]

_WHERE = "thesis-ch1.txt L793-794 (fifty trials), L817-829 (the chain estimate, 15)"


def _inside(name: str, value: float, lo: float, hi: float, note: str) -> Check:
    mid = (lo + hi) / 2 if math.isfinite(hi) else lo
    tol = (hi - lo) / 2 if math.isfinite(hi) else math.inf
    return Check(name=name, computed=float(value), expected=float(mid), tolerance=float(tol),
                 passed=bool(lo <= value <= hi), where="ours", note=note, kind="prediction")


def build(ctx: ReportContext) -> list[Section]:
    """The learning sections of ``jostle reproduce``: the peg and the planar loop in rings."""
    return [*_peg(ctx), *_rings(ctx)]


def _peg(ctx: ReportContext) -> list[Section]:
    """The peg learned from N runs (quick: N up to 10^4; full: up to 10^5)."""
    import numpy as np

    from jostle.learn.peg import peg_learning_study
    from jostle.plotting import save_figure

    ns = (50, 100, 1000, 10_000) if ctx.quick else (50, 100, 1000, 10_000, 100_000)
    ref_runs = 5000 if ctx.quick else 100_000
    with ctx.timed("learning: peg runs"):
        study = peg_learning_study(ns, confidence=0.95, reference_runs=ref_runs,
                                   rng=np.random.SeedSequence(ctx.seed))
    ref_chain = study.reference_markov
    checks: list[Check] = []
    table: list[list[object]] = [["N runs", "motions logged", "point", "Weissman band",
                                  "Clopper-Pearson band", "runs' mean", "reference mean inside CP"]]
    w_bands, c_bands = study.bands["weissman"], study.bands["clopper-pearson"]
    for bw, bc in zip(w_bands, c_bands, strict=True):
        for name, b in (("weissman", bw), ("clopper-pearson", bc)):
            checks.append(_inside(
                f"N={b.n_runs}, {name}: band contains the chain's expected motions (reference "
                f"Markov estimate)", ref_chain, b.lower, b.upper,
                f"95% band [{b.lower:.4g}, {b.upper:.4g}]; expected within it with probability "
                ">= 0.95 per N and bound"))
        table.append([bc.n_runs, bc.motions, bc.point, f"[{bw.lower:.3g}, {bw.upper:.3g}]",
                      f"[{bc.lower:.3g}, {bc.upper:.3g}]", bc.sim_mean,
                      "yes" if bc.lower <= study.reference_mean <= bc.upper else "no"])
    widths = [b.width for b in c_bands]
    shrink = all(a > b for a, b in itertools.pairwise(widths))
    checks.append(Check(name="Clopper-Pearson band width shrinks as N grows",
                        computed=float(widths[-1]), expected=None, tolerance=0.0, passed=shrink,
                        where="ours", note="widths " + ", ".join(f"{w:.3g}" for w in widths),
                        kind="prediction"))
    # the rate: width ~ 1/sqrt(N) between the two largest N (ratio within a factor 2 of sqrt)
    if len(c_bands) >= 2 and math.isfinite(widths[-2]):
        rate = widths[-2] / widths[-1]
        want = math.sqrt(c_bands[-1].n_runs / c_bands[-2].n_runs)
        checks.append(Check(name="band width ratio between the two largest N ~ sqrt(N ratio)",
                            computed=float(rate), expected=float(want), tolerance=float(want / 2),
                            passed=bool(abs(rate - want) <= want / 2), where="ours",
                            note="confidence-set radii scale as 1/sqrt(n) per quadrant",
                            kind="prediction"))
    abstraction = ref_chain - study.reference_mean
    thesis = {name: study.bands[name][0] for name in study.bands}
    path = ctx.figure_path("learning-peg-band")
    save_figure(study.plot().figure, path)
    tw, tc = thesis["weissman"], thesis["clopper-pearson"]
    return [Section(
        id="learning/peg-band", title="The peg-in-hole learned from N runs: a band, not a point",
        claim="From logged runs the quadrant chain's expected motions get a certified band at 95%: "
              "with probability >= 0.95 over the data the chain's true expected time lies between "
              "the best and worst case over the confidence sets; the band shrinks as 1/sqrt(N).",
        thesis="ch. 1.1: 15 motions from a rough chain; about fourteen observed over fifty trials",
        ours={**study.to_dict(), "abstraction_error": abstraction,
              "thesis_size": {"n_runs": tw.n_runs, "weissman": [tw.lower, tw.upper],
                              "clopper_pearson": [tc.lower, tc.upper], "point": tc.point}},
        model="PegParams() runs (horizon 300), quadrant abstraction Q1..Q4/IN of "
              "jostle.continuous.peg.analysis.markov_chain_task; one confidence set per quadrant over "
              "the 5 states, delta = 0.05 split over the 4 quadrants (union bound); recognition pass "
              "added; start weights = the runs' start quadrants",
        command="jostle learn LOG --goal IN --bound clopper-pearson --json (on a log of the runs)",
        checks=checks, figures=[ctx.rel(path)], table=table,
        notes=(f"At the thesis's data size (N = {tw.n_runs} runs, {tw.motions} motions) the honest "
               f"95% band is [{tc.lower:.3g}, {tc.upper:.3g}] motions (Clopper-Pearson) and "
               f"[{tw.lower:.3g}, {'inf' if not math.isfinite(tw.upper) else f'{tw.upper:.3g}'}] "
               f"(Weissman), around a point estimate of {tc.point:.3g}.  The band covers the "
               f"quadrant chain, not the simulator: the reference batch's chain estimate "
               f"{ref_chain:.4g} exceeds its mean motions {study.reference_mean:.4g} by "
               f"{abstraction:.3g} (the abstraction's error: quadrant transitions are not Markov), so "
               "once the band is narrower than that, the simulated mean falls outside it ('no' in "
               "the table) while the chain value stays inside."),
    )]


def _fmt(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else "inf"


def _ring_figure(study: Any, path: Any) -> None:
    """Band against N (log axis) for both bounds, the point estimates and the true mean."""
    from jostle.plotting import new_axes, save_figure

    fig, ax = new_axes(None, figsize=(6.5, 4.2))
    colors = {"weissman": "tab:blue", "clopper-pearson": "tab:orange"}
    first = next(iter(study.bands.values()))
    ns = [b.n_runs for b in first]
    finite = [b.upper for v in study.bands.values() for b in v if math.isfinite(b.upper)]
    top = min(max(finite, default=4 * study.reference_mean), 4 * study.reference_mean)
    for k, (name, bands) in enumerate(study.bands.items()):
        c = colors.get(name, f"C{k}")
        x = [b.n_runs * (1.0 + 0.08 * (k - 0.5)) for b in bands]
        ax.vlines(x, [b.lower for b in bands], [min(b.upper, top) for b in bands], colors=c,
                  lw=3, alpha=0.8, label=f"{100 * study.confidence:g}% band ({name})")
        for xi, b in zip(x, bands, strict=True):
            if b.upper > top:
                ax.annotate("", xy=(xi, top), xytext=(xi, top * 0.9),
                            arrowprops={"arrowstyle": "->", "color": c})
    ax.plot(ns, [b.point for b in first], "ko", ms=4,
            label="point estimate (= the runs' mean steps)")
    lo, hi = study.reference_ci95
    ax.axhspan(lo, hi, color="tab:green", alpha=0.25, lw=0)
    ax.axhline(study.reference_mean, color="tab:green", lw=1, ls="--",
               label=f"true mean ({study.reference_runs:,} independent runs, 95% CI)")
    ax.set_xscale("log")
    ax.set_ylim(0, top * 1.02)
    ax.set_xlabel("runs logged (N)")
    ax.set_ylabel("expected steps from the start ring")
    ax.set_title("Planar loop learned in rings from N runs: best and worst case at 95%")
    ax.legend(fontsize=7, loc="upper right")
    save_figure(fig, path)


def _rings(ctx: ReportContext) -> list[Section]:
    """The planar loop (figure 1.9) learned in rings from N runs (quick: N up to 10^4)."""
    import numpy as np
    from scipy.stats import binom

    from jostle.learn.confidence import learn_task
    from jostle.learn.plane import (
        THESIS_RUNS,
        ring_coverage,
        ring_learning_study,
        ring_runs,
    )

    ns = (THESIS_RUNS, 100, 1000, 10_000) if ctx.quick else (THESIS_RUNS, 100, 1000, 10_000,
                                                               100_000)
    ref_runs = 10_000 if ctx.quick else 100_000
    reps, rep_n = (8, 500) if ctx.quick else (40, 1000)
    root = np.random.SeedSequence(ctx.seed)
    k_study, k_loop, k_src, k_chain = root.spawn(4)
    with ctx.timed("learning: planar loop in rings"):
        study = ring_learning_study(ns, confidence=0.95, reference_runs=ref_runs, rng=k_study)
    with ctx.timed("learning: ring coverage (loop, Markov chain)"):
        loop_cov = ring_coverage(rep_n, reps, source="loop", truth=study.reference_mean,
                                 loop=study.loop, start=study.start, edges=study.edges[1:],
                                 rng=k_loop)
        src = learn_task(ring_runs(study.loop, study.start, study.edges[1:], n_episodes=rep_n,
                                   rng=k_src).counts, ["r0"], name="plane-rings")
        chain_cov = ring_coverage(rep_n, reps, source="chain", learned=src, rng=k_chain)
    truth = study.reference_mean
    checks: list[Check] = []
    table: list[list[object]] = [["N runs", "steps logged", "point", "runs' mean (95% CI)",
                                  "Weissman band", "Clopper-Pearson band",
                                  "true mean inside W / CP"]]
    w_bands, c_bands = study.bands["weissman"], study.bands["clopper-pearson"]
    for bw, bc in zip(w_bands, c_bands, strict=True):
        if bc.n_censored == 0:
            gap = abs(bc.point - bc.runs_mean)
            tol = 1e-9 * max(1.0, bc.runs_mean)
            checks.append(Check(
                name=f"N={bc.n_runs}: the empirical ring chain's expected steps equal the runs' "
                     "mean steps", computed=float(bc.point), expected=float(bc.runs_mean),
                tolerance=float(tol), passed=bool(gap <= tol), where="ours",
                note="flow conservation (visits = starts + arrivals) makes the identity exact "
                     "for any dynamics when no run is censored", kind="prediction",
                role="consistency"))
        table.append([bc.n_runs, bc.steps_logged, bc.point,
                      f"{bc.runs_mean:.4g} [{bc.runs_ci95[0]:.4g}, {bc.runs_ci95[1]:.4g}]",
                      f"[{_fmt(bw.lower)}, {_fmt(bw.upper)}]",
                      f"[{_fmt(bc.lower)}, {_fmt(bc.upper)}]",
                      f"{'yes' if bw.covers(truth) else 'no'} / "
                      f"{'yes' if bc.covers(truth) else 'no'}"])
    widths = [b.width for b in c_bands]
    shrink = all(a > b for a, b in itertools.pairwise(widths))
    checks.append(Check(name="rings: Clopper-Pearson band width shrinks as N grows",
                        computed=float(widths[-1]), expected=None, tolerance=0.0, passed=shrink,
                        where="ours", note="widths " + ", ".join(_fmt(w) for w in widths),
                        kind="prediction"))
    if math.isfinite(widths[-2]):
        rate = widths[-2] / widths[-1]
        want = math.sqrt(c_bands[-1].n_runs / c_bands[-2].n_runs)
        checks.append(Check(name="rings: band width ratio between the two largest N ~ sqrt(N "
                                 "ratio)", computed=float(rate), expected=float(want),
                            tolerance=float(want / 2), passed=bool(abs(rate - want) <= want / 2),
                            where="ours", note="the sets' radii scale as 1/sqrt(steps per ring)",
                            kind="prediction"))
    # on a truly Markov ring chain every band holds with probability >= 0.95: the number covered
    # is stochastically at least Binomial(reps, 0.95); fail below its 1% quantile
    need = int(binom.ppf(0.01, reps, 0.95))
    for name in ("weissman", "clopper-pearson"):
        got = chain_cov.covered[name]
        checks.append(Check(
            name=f"rings, Markov chain ({name}): bands of {rep_n} runs cover the chain's exact "
                 f"expected steps in at least {need} of {reps} repetitions",
            computed=float(got), expected=float(reps), tolerance=float(reps - need),
            passed=bool(got >= need), where="ours",
            note="the learned point chain simulated itself (independent draws given the ring); "
                 f"{need} = 1% quantile of Binomial({reps}, 0.95)", kind="prediction"))
    path = ctx.figure_path("learning-plane-rings-band")
    _ring_figure(study, path)
    cov_w, cov_c = study.coverage("weissman"), study.coverage("clopper-pearson")
    th_w, th_c = w_bands[0], c_bands[0]
    ci_ratio = c_bands[-1].width / (c_bands[-1].runs_ci95[1] - c_bands[-1].runs_ci95[0])
    edges = ", ".join(f"{e:g}" for e in study.edges)
    return [Section(
        id="learning/plane-rings",
        title="The planar loop learned in rings from N runs: a band, and its measured coverage",
        claim="From N logged runs of the figure 1.9 loop, binned into rings by distance to the "
              "goal, the ring chain's expected steps from the start ring get a band at 95%; the "
              "band shrinks as 1/sqrt(N).  Rings are not Markov, so whether the band covers the "
              "loop's true mean is measured, not guaranteed.",
        thesis="ch. 1 figure 1.9 (the loop); ch. 1.1: about fifty trials as the thesis's data size",
        ours={**study.to_dict(), "coverage": {"loop": loop_cov.to_dict(),
                                              "markov_chain": chain_cov.to_dict()},
              "thesis_size": {"n_runs": th_c.n_runs, "weissman": [th_w.lower, th_w.upper],
                              "clopper_pearson": [th_c.lower, th_c.upper], "point": th_c.point},
              "band_to_ci_ratio_largest_n": ci_ratio},
        model=f"FeedbackLoop(goal_radius={study.loop.goal_radius:g}) (thesis errors, calibrated "
              f"step {study.loop.step:g}), start {study.start:g} on the x-axis, horizon 100000; "
              f"rings by r = |x| with edges {edges} (r0 = the goal; a step reaching the goal goes "
              "to r0); one action; confidence sets over all visited rings (support 'states'), "
              "delta = 0.05 split over the visited rings (union bound); start = the start ring",
        command="python -c 'from jostle.learn.plane import ring_learning_study as s; "
                "print(s(rng=1).to_dict())'  (no `jostle learn` demo mode: the steps are counted "
                "in the engine; a log from jostle.learn.plane.write_ring_log learned by `jostle "
                "learn LOG --goal r0 --discretise r=" + edges.replace(" ", "") + "` gives the "
                "same chain)",
        checks=checks, figures=[ctx.rel(path)], table=table,
        notes=(f"Truth: the mean steps of {study.reference_runs:,} independent runs, "
               f"{truth:.4g} [{study.reference_ci95[0]:.4g}, {study.reference_ci95[1]:.4g}].  "
               f"It lies inside the Weissman band at {sum(cov_w)} of {len(cov_w)} N and inside "
               f"the Clopper-Pearson band at {sum(cov_c)} of {len(cov_c)}.  Over {reps} "
               f"independent batches of {rep_n} runs the loop's bands covered the truth "
               f"{loop_cov.covered['weissman']} (Weissman) and "
               f"{loop_cov.covered['clopper-pearson']} (Clopper-Pearson) times; on the Markov "
               f"ring chain {chain_cov.covered['weissman']} and "
               f"{chain_cov.covered['clopper-pearson']} times.  This coverage is empirical: the "
               "ring chain is not Markov (the next ring depends on the exact radius), so the "
               "sets' guarantee does not transfer to the loop.  The likely reason it holds "
               "here: the point estimate is the runs' own mean exactly (an identity for any "
               f"dynamics), and the band at the largest N is {ci_ratio:.3g} times as wide as "
               "that mean's own 95% CI, so the bound's conservatism (a union bound over the "
               "rings, every ring a possible successor) leaves room for the within-run "
               "correlation the sets ignore; nothing guarantees that margin for other edges or "
               "loops.  At the thesis's data "
               f"size (N = {th_c.n_runs} runs, {th_c.steps_logged} steps logged) the honest "
               f"95% band is [{_fmt(th_c.lower)}, {_fmt(th_c.upper)}] steps (Clopper-Pearson) "
               f"and [{_fmt(th_w.lower)}, {_fmt(th_w.upper)}] (Weissman) around a point "
               f"estimate of {th_c.point:.4g}: fifty runs bound the worst case only loosely."),
    )]
