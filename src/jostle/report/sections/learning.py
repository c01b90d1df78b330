"""Report section: the peg-in-hole learned from logged runs, with confidence (issue 17).

The thesis gave a point estimate (15 motions, from a rough quadrant chain; "fourteen motions ...
taken over fifty trials", thesis-ch1.txt L793-794, L817-829).  Here the quadrant chain is learned
from N simulated runs with confidence sets at 95 %, and the certified best and worst expected
motions over those sets give a band that must contain the chain's true expected time with
probability >= 95 % over the data.  The checks test that claim against the Markov estimate of a
large independent batch (the abstraction's expected time), and the band's shrinking with N.
"""

from __future__ import annotations

import itertools
import math

from jostle.report.framework import Check, ReportContext, Section

__all__ = ["build"]

_WHERE = "thesis-ch1.txt L793-794 (fifty trials), L817-829 (the chain estimate, 15)"


def _inside(name: str, value: float, lo: float, hi: float, note: str) -> Check:
    mid = (lo + hi) / 2 if math.isfinite(hi) else lo
    tol = (hi - lo) / 2 if math.isfinite(hi) else math.inf
    return Check(name=name, computed=float(value), expected=float(mid), tolerance=float(tol),
                 passed=bool(lo <= value <= hi), where="ours", note=note, kind="prediction")


def build(ctx: ReportContext) -> list[Section]:
    """The learning section of ``jostle reproduce`` (quick: N up to 10^4; full: up to 10^5)."""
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
