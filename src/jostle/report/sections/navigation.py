"""Report section for mobile robots: potential-field traps and randomized escapes (thesis abstract, §1.4.11).

The thesis's chapter 6.2.2 (Mobile Robots) is lost; its abstract says that "randomization is also
useful for mobile robot navigation" and §1.4.11 cites Arkin (noise injected into potential fields)
and Barraquand & Latombe (random walks out of local minima).  No number is stated, so the claims
here are the qualitative ones and every figure is computed: simulated in the continuous world and
analysed, certified, on the discretised task.  Nothing is fitted.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from jostle.report.framework import Check, ReportContext, Section

__all__ = ["build"]

_WHERE = "abstract; §1.4.11 (thesis-ch1.txt); ch. 6.2.2 lost"


def _figure(ctx: ReportContext, name: str, fig: Any) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(fig, path)
    return ctx.rel(path)


def _analyse(params: Any, sub: int = 1, trap_raster: np.ndarray | None = None) -> dict[str, Any]:
    from jostle.solvers import analyse_navigation

    return analyse_navigation(params, sub=sub, trap_raster=trap_raster)


def _check(name: str, computed: float, expected: float, ok: bool, note: str, tol: float = 0.0) -> Check:
    return Check(name=name, computed=float(computed), expected=float(expected), tolerance=tol,
                 passed=bool(ok), where=_WHERE, note=note)


def build(ctx: ReportContext) -> list[Section]:
    """The navigation section on the built-in u-trap."""
    from jostle.continuous.navigation import (
        builtin_world,
        nav_init,
        nav_step,
        navigation_params,
        sample_paths,
    )
    from jostle.mc import simulate

    seeds = np.random.SeedSequence(ctx.seed).spawn(21)  # one child stream per simulation
    trials = 150 if ctx.quick else 4000
    horizon = 20_000
    # the two lattice strategies are deterministic: a few runs show it, the analysis certifies it
    lattice_trials, lattice_horizon = 20, 2000
    world = builtin_world("u-trap")
    settings = {"gradient": {}, "navfn": {}, "noise": {"eta": 8.0}, "rpp": {"walk": 30},
                "feedback": {"sigma_sense": 1.0, "sigma_ctrl": 0.1}}
    rows: list[list[Any]] = [["strategy", "success (simulated)", "mean steps", "95% CI",
                              "P(reach), discretised", "E[steps], discretised (cell centres: low)",
                              "trap cells"]]
    ours: dict[str, Any] = {"world": world.to_dict(), "trials": trials, "horizon": horizon}
    checks: list[Check] = []
    params_of: dict[str, Any] = {}
    trap = np.zeros(world.shape, dtype=bool)  # gradient descent's trap cells, for the figure
    with ctx.timed("navigation: strategies"):
        for k, (name, kw) in enumerate(settings.items()):
            p = navigation_params(world, strategy=name, **kw)  # type: ignore[arg-type]
            params_of[name] = p
            lattice = name in ("gradient", "navfn")
            n_t, hz = (lattice_trials, lattice_horizon) if lattice else (trials, horizon)
            sim = simulate(nav_step, nav_init, p, n_episodes=n_t, horizon=hz, rng=seeds[k])
            succ = 1.0 - sim.n_censored / n_t
            raster = trap if name == "gradient" else None
            an = None if (name == "rpp" and ctx.quick) else _analyse(p, trap_raster=raster)
            ours[name] = {"params": p.to_dict(), "success_rate": succ, "mean_steps": sim.mean,
                          "ci95": list(sim.ci95), "censored": int(sim.n_censored), "analysis": an}
            rows.append([name, succ, sim.mean, list(sim.ci95),
                         an["p_reach_worst"] if an else "not analysed (quick)",
                         an["expected_steps_worst"] if an else "", an["trap_cells"] if an else ""])
            if name == "gradient":
                checks.append(_check("gradient descent on the potential: success rate <= 5%", succ, 0.05,
                                     succ <= 0.05, "it stops at the U's local minimum"))
                assert an is not None
                checks.append(_check("gradient descent: the start is in the trap set (certified)",
                                     float(an["start_trapped"]), 1.0, an["start_trapped"],
                                     f"{an['trap_cells']:.0f} trap cells; "
                                     f"P(reach) = {an['p_reach_worst']:g}"))
            elif name == "navfn":
                assert an is not None
                checks.append(_check("navigation function: every run succeeds", succ, 1.0, succ == 1.0,
                                     "no local minima by construction"))
                checks.append(_check("navigation function: simulated steps = certified steps",
                                     sim.mean, an["expected_steps_worst"],
                                     abs(sim.mean - an["expected_steps_worst"]) < 1e-9,
                                     "deterministic lattice path: a check of the bridge", tol=1e-9))
            else:
                checks.append(_check(f"{name}: success within {hz} steps >= 99%", succ, 0.99,
                                     succ >= 0.99, "randomization escapes the trap"))
    # noise amplitude: too little is trapped, too much a random walk
    etas = [2.0, 8.0, 64.0] if ctx.quick else [1.0, 2.0, 4.0, 8.0, 16.0, 64.0]
    eta_trials, eta_horizon = (60, 5000) if ctx.quick else (1000, horizon)
    means, los, his, succs, analysed = [], [], [], [], []
    with ctx.timed("navigation: noise amplitude"):
        for k, eta in enumerate(etas):
            p = navigation_params(world, strategy="noise", eta=eta)
            sim = simulate(nav_step, nav_init, p, n_episodes=eta_trials, horizon=eta_horizon,
                           rng=seeds[10 + k])
            means.append(sim.mean)
            los.append(sim.ci95[0])
            his.append(sim.ci95[1])
            succs.append(1.0 - sim.n_censored / eta_trials)
            analysed.append(_analyse(p)["expected_steps_worst"])
    best = int(np.argmin(analysed))
    ours["noise_amplitude"] = {"eta": etas, "simulated_mean": means, "ci95": list(zip(los, his)),
                               "success_rate": succs, "discretised_expected_steps": analysed,
                               "best_eta_discretised": etas[best]}
    checks.append(_check("noise: an interior best amplitude (discretised, certified)", etas[best], etas[best],
                         0 < best < len(etas) - 1,
                         f"E = {analysed[0]:.4g} at η={etas[0]:g}, {analysed[best]:.4g} at η={etas[best]:g}, "
                         f"{analysed[-1]:.4g} at η={etas[-1]:g}"))
    # discretisation error of the certified task against the continuous simulation
    subs = (1, 2) if ctx.quick else (1, 2, 4)  # nested sub-cell grids
    p8 = params_of["noise"]
    with ctx.timed("navigation: discretisation"):
        ref = simulate(nav_step, nav_init, p8, n_episodes=600 if ctx.quick else 20_000, horizon=50_000,
                       rng=seeds[20])
        disc = [_analyse(p8, sub=s)["expected_steps_worst"] for s in subs]
    gaps = [abs(d - ref.mean) / ref.mean for d in disc]
    ours["discretisation"] = {"sub": list(subs), "expected_steps": disc, "simulated_mean": ref.mean,
                              "simulated_ci95": list(ref.ci95), "relative_gap": gaps}
    checks.append(_check("noise η=8: discretised-vs-continuous gap shrinks as the cells shrink",
                         gaps[-1], gaps[0], all(b < a for a, b in itertools.pairwise(gaps)),
                         "relative gaps " + ", ".join(f"{g:.3f}" for g in gaps) + f" at sub {list(subs)}"))
    # figures
    from jostle._optional import require

    require("matplotlib")
    from matplotlib.figure import Figure

    from jostle.plotting.navigation import plot_eta_curve, plot_world

    fig = Figure(figsize=(15, 3.4), layout="constrained")
    axs = fig.subplots(1, 5)
    for ax, (name, p) in zip(axs, params_of.items()):
        paths = sample_paths(p, n=4, horizon=3000, rng=seeds[0])
        plot_world(p, paths=paths, trap=trap if name == "gradient" else None, ax=ax,
                   show_potential=name in ("gradient", "noise"))
    figures = [_figure(ctx, "navigation_u_trap", fig)]
    h2 = plot_eta_curve(etas, means, los, his, succs, analysed=analysed)
    figures.append(_figure(ctx, "navigation_noise_amplitude", h2.figure))
    f3 = Figure(figsize=(5.5, 3.6), layout="constrained")
    ax3 = f3.add_subplot(1, 1, 1)
    ax3.plot(subs, disc, "s-", label="discretised task (certified)")
    ax3.axhspan(ref.ci95[0], ref.ci95[1], color="C1", alpha=0.3, label="continuous simulation, 95% CI")
    ax3.set_xlabel("sub-cells per cell side")
    ax3.set_ylabel("expected steps to the goal (η = 8)")
    ax3.legend(fontsize=8)
    figures.append(_figure(ctx, "navigation_discretisation", f3))
    fb = ours["feedback"]
    return [Section(
        id="navigation-u-trap",
        title="Mobile robots: a potential field's trap and randomized escapes",
        claim="Randomization is useful for mobile robot navigation: noise injected into potential fields "
              "(Arkin) and random walks out of local minima (Barraquand & Latombe) escape traps that defeat "
              "gradient descent; the thesis's sense-or-randomize loop does the same.",
        thesis="qualitative (abstract, §1.4.11); no figures survive",
        ours=ours,
        model=("u-trap: 64x64 cells, a U open away from the goal with the start inside; Khatib's "
               "potential (conic attraction of slope 1, repulsion 20 within 4 cells); unit steps in the "
               "plane, a blocked step stays. noise: direction of -∇U + η N(0, I); rpp: descend, walk 30 "
               "random steps at a local minimum; feedback: position sensed with Gaussian error 1 cell, "
               "the navigation function's direction where the reading guarantees progress at 3σ "
               "(control error 0.1 rad), else a random direction. The discretised task starts each "
               "step at a cell centre (sub-cells resolve that)."),
        command="jostle navigate u-trap --strategy gradient|navfn|noise|rpp|feedback --json",
        checks=checks, figures=figures, table=rows,
        notes=(f"Feedback loop: {fb['mean_steps']:.0f} steps on average against "
               f"{ours['navfn']['mean_steps']:.0f} for the navigation function under perfect sensing. "
               "Simulated means over censored runs are lower bounds (the table's success column says "
               "how many were censored). The discretised task is below the continuous figure at coarse "
               "cells because every step there starts at a cell centre; the gap shrinks with the "
               "sub-cells."),
    )]



