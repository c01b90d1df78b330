"""Report sections of the foundation: figure 1.17, random walks, keys in the dark, the grid family.

Every number is computed by the analysis engine on a task built by ``jostle.tasks`` (the same
tasks ship as ``examples/tasks/*.toml``); the thesis's numbers appear only in :class:`Claim`
objects, and closed forms (derived in the thesis notes) only as independent checks.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from jostle.analysis import expected_steps, qualitative, reach_probability
from jostle.analysis.distribution import time_to_success
from jostle.induced import induce
from jostle.report.framework import Check, Claim, ReportContext, Section
from jostle.sim import simulate
from jostle.strategy import strategy_from_table, uniform
from jostle.tasks import grid, keys_in_the_dark, random_walk, three_state

__all__ = ["CLAIMS", "build"]

CLAIMS = {
    "uniform": Claim("fig1.17/uniform", "thesis-ch1.txt L1302-1305, L1355-1362 (figure 1.17)",
                     "uniform random choice between A1 and A2 attains the goal in two steps on "
                     "average, against every resolution of the non-determinism", 2.0, abs_tol=1e-9),
    "a1_s1": Claim("fig1.17/always-A1/s1", "thesis-ch1.txt L1383-1388",
                   "with probabilistic transitions of 1/2, always executing A1 succeeds from s1 in "
                   "a single step", 1.0, abs_tol=1e-9),
    "a1_s2": Claim("fig1.17/always-A1/s2", "thesis-ch1.txt L1383-1388",
                   "... and from s2 in the expected time of three steps", 3.0, abs_tol=1e-9),
}


def _finite(x: Fraction | None) -> Fraction:
    if x is None:
        raise ValueError("expected a finite exact value")
    return x


def _frac(x: Fraction | None) -> str:
    return "inf" if x is None else str(x)


def _fig117(ctx: ReportContext) -> Section:
    from jostle.plotting import save_figure
    from jostle.plotting.discrete import plot_time_to_success

    task = three_state()
    ind = induce(task, uniform(task))
    q = qualitative(ind)
    worst = expected_steps(ind, adversary="worst", exact=True, qual=q)
    best = expected_steps(ind, adversary="best", exact=True, qual=q)
    checks: list[Check] = []
    for s in ("s1", "s2"):
        i = task.state_index(s)
        checks.append(CLAIMS["uniform"].check(worst.values[i], name=f"uniform, worst adversary, from {s}",
                                              note=f"exact {_frac(worst.exact[i] if worst.exact else None)}"))
        checks.append(CLAIMS["uniform"].check(best.values[i], name=f"uniform, best adversary, from {s}"))
    # no deterministic stationary strategy (goal recognition only: one reading off the goal)
    det = {}
    for a in task.action_names:
        st = strategy_from_table(task, f"always-{a}", "reading", {"not-goal": a})
        r = reach_probability(induce(task, st))
        det[a] = r.start
        checks.append(Check(f"always {a} (deterministic), worst-case P(reach)", r.start, 0.0, 0.0,
                            r.start == 0.0, "thesis-ch1.txt L1320-1330",
                            "the adversary foils any fixed deterministic choice"))
    # probabilistic variant
    tp = three_state(probabilistic=True)
    ep = expected_steps(induce(tp, tp.strategies["always-A1"]), exact=True)  # type: ignore[arg-type]
    checks.append(CLAIMS["a1_s1"].check(ep.values[tp.state_index("s1")], name="always A1, from s1"))
    checks.append(CLAIMS["a1_s2"].check(ep.values[tp.state_index("s2")], name="always A1, from s2"))
    # distribution and simulation
    dist = time_to_success(ind, horizon=12, qual=q)
    env = time_to_success(ind, horizon=12, adversary="envelope", qual=q)
    n_ep = 20_000 if ctx.quick else 200_000
    sim = simulate(ind, n_episodes=n_ep, horizon=10_000, rng=ctx.seed)
    # T is geometric(1/2) under every adversary: sd of the mean = sqrt(2 / n); 4.5 sigma
    tol = 4.5 * np.sqrt(2.0 / n_ep)
    checks.append(Check("Monte Carlo mean steps (worst adversary), within 4.5 s.e. of the exact 2",
                        sim.mean, 2.0, tol, abs(sim.mean - 2.0) <= tol, "simulation",
                        f"{n_ep} episodes, seed {ctx.seed}, false-failure rate ~7e-6"))
    checks.append(Check("variance of T (geometric(1/2): 2)", dist.variance, 2.0, 1e-9,
                        abs(dist.variance - 2.0) <= 1e-9, "derived"))
    h = plot_time_to_success(dist, label="uniform, worst adversary (distribution)")
    plot_time_to_success(env, ax=h.ax, label="uniform, pointwise worst (envelope)", ls="--")
    h.ax.set_title("Figure 1.17: time to success of uniform randomization")
    path = ctx.figure_path("fig1.17-time-to-success")
    save_figure(h.figure, path)
    table: list[list[object]] = [["state", "E[steps] worst", "E[steps] best", "exact worst"]]
    for i, s in enumerate(task.state_names):
        table.append([s, float(worst.values[i]), float(best.values[i]),
                      _frac(worst.exact[i] if worst.exact else None)])
    return Section(
        id="fig1.17",
        title="Figure 1.17: three states, no guaranteed strategy, two expected steps by randomizing",
        claim=CLAIMS["uniform"].text + "; no deterministic strategy is guaranteed; with "
        "probabilistic branches always-A1 takes 1 step from s1 and 3 from s2.",
        thesis="2 steps (uniform); 1 and 3 steps (always A1, probabilistic)",
        ours={"uniform_worst": worst.to_dict(), "uniform_best_start": best.start,
              "always_deterministic_p_reach": det,
              "always_A1_probabilistic": dict(zip(tp.state_names, ep.values.tolist())),
              "time_to_success": dist.to_dict(), "simulation": sim.to_dict()},
        model="examples/tasks/three-state.toml and three-state-probabilistic.toml "
              "(jostle.tasks.three_state)",
        command="jostle analyze examples/tasks/three-state.toml --exact; "
                "jostle analyze examples/tasks/three-state-probabilistic.toml --strategy always-A1",
        checks=checks, figures=[ctx.rel(path)], table=table,
        notes="Exact values by exact policy iteration over the adversary's choices; "
              "the CDF is that of the worst adversary (a geometric law), the dashed curve the "
              "pointwise lower envelope over adversaries. The planner-level statement 'no "
              "guaranteed strategy from {s1, s2}' belongs to the knowledge-state planner.")


def _closed_form(n: int, p: Fraction) -> list[Fraction]:
    """E_i of the walk, i = 1..n (thesis-notes.md §3.4.2, derived there)."""
    q = 1 - p
    if p == q:
        return [Fraction(i * (2 * n - i + 1)) for i in range(1, n + 1)]
    r = q / p
    return [(i - (r ** (n - i + 1) - r ** (n + 1)) / (1 - r)) / (p - q) for i in range(1, n + 1)]


def _walks(ctx: ReportContext) -> Section:
    from jostle.plotting import save_figure
    from jostle.plotting.discrete import plot_expected_steps

    n = 10
    checks: list[Check] = []
    curves: dict[str, Sequence[float]] = {}
    marks: dict[str, Sequence[float]] = {}
    ours: dict[str, object] = {}
    for p in (Fraction(1, 2), Fraction(3, 5), Fraction(2, 5)):
        t = random_walk(n, p)
        e = expected_steps(induce(t, uniform(t)), exact=True)
        assert e.exact is not None
        vals = [_finite(e.exact[t.state_index(str(i))]) for i in range(1, n + 1)]
        cf = _closed_form(n, p)
        ok = all(v == c for v, c in zip(vals, cf))
        checks.append(Check(f"p={p}: E_i exactly equal to the closed form for i=1..{n}",
                            float(vals[-1]), float(cf[-1]), 0.0, ok, "thesis-notes.md §3.4.2",
                            f"E_{n} = {vals[-1]}"))
        curves[f"p={p} (jostle)"] = [float(v) for v in vals]
        marks[f"p={p} closed form"] = [float(c) for c in cf]
        ours[f"p={p}"] = {str(i + 1): float(v) for i, v in enumerate(vals)}
        if p > Fraction(1, 2):
            bound = [i / float(p - (1 - p)) for i in range(1, n + 1)]
            holds = all(float(v) <= b + 1e-12 for v, b in zip(vals, bound))
            checks.append(Check(f"p={p}: E_i <= i/(p-q) (label/velocity bound, §3.5)",
                                float(vals[-1]), bound[-1], 0.0, holds, "thesis-ch1.txt L177-179"))
    # exponential growth away from the goal
    growth = {}
    for nn in (10, 20, 30):
        t = random_walk(nn, Fraction(2, 5))
        growth[nn] = expected_steps(induce(t, uniform(t)), exact=True).values[t.state_index(str(nn))]
    cf30 = float(_closed_form(30, Fraction(2, 5))[-1])
    checks.append(Check("p=2/5, n=30: E_30 (drift away: exponential in n)", float(growth[30]),
                        cf30, 1e-9 * cf30, abs(growth[30] - cf30) <= 1e-9 * cf30,
                        "thesis-notes.md §3.4.2"))
    h = plot_expected_steps(list(range(1, n + 1)), curves, logy=True, markers=marks,
                            xlabel="start state i", ylabel="expected steps to 0")
    h.ax.set_title(f"1-D random walks on 0..{n}, reflecting at {n} (§3.4)")
    path = ctx.figure_path("random-walks")
    save_figure(h.figure, path)
    return Section(
        id="random-walks", title="§3.4: one-dimensional random walks (move towards the goal on average)",
        claim="The sign of the expected displacement decides between time linear in the distance "
              "(drift towards the goal, bounded by label/velocity) and time exponential in the size "
              "of the region (drift away).",
        thesis="§3.4 'Moral: move towards the goal on average' (numbers not in the available text)",
        ours={"values": ours, "p=2/5 growth": {str(k): float(v) for k, v in growth.items()}},
        model="jostle.tasks.random_walk(n, p); examples/tasks/random-walk-*.toml",
        command="jostle analyze examples/tasks/random-walk-unbiased.toml --exact",
        checks=checks, figures=[ctx.rel(path)],
        table=[["n", "E_n (p = 2/5)"]] + [[k, float(v)] for k, v in growth.items()])


def _keys(ctx: ReportContext) -> Section:
    checks: list[Check] = []
    table: list[list[object]] = [["n", "k", "fixed order (worst)", "random, with replacement",
                                  "random, without",
              "arrangements, uniform"]]
    ours: dict[str, object] = {}
    cases = [(10, 3), (5, 1), (8, 2)] if ctx.quick else [(10, 3), (5, 1), (8, 2), (12, 4), (100, 50)]
    for n, k in cases:
        row: list[object] = [n, k]
        res = {}
        for variant, expect, where in (
            ("fixed-order", Fraction(n - k + 1), "thesis-ch1.txt L1193-1195"),
            ("with-replacement", Fraction(n, k), "thesis-ch1.txt L1195-1197"),
            ("without-replacement", Fraction(n + 1, k + 1), "thesis-notes.md §2.4 (derived)"),
            ("arrangements", Fraction(n, k), "thesis-ch1.txt L1195-1197"),
        ):
            if variant == "arrangements" and n > 8:
                row.append("")
                continue
            t = keys_in_the_dark(n, k, variant=variant)
            e = expected_steps(induce(t, uniform(t)), exact=True)
            got = e.start_exact
            res[variant] = float(e.start)
            row.append(str(got))
            typed = variant != "arrangements"
            checks.append(Check(
                f"n={n}, k={k}, {variant}", float(e.start), float(expect), 0.0, got == expect,
                where, f"exact {got} vs {expect}; "
                + ("the chain's structure and per-try probabilities are typed in from the same "
                   "formula, so this checks the solver, not the result" if typed else
                   "derived: the engine finds n/k from the placements and the uniform choice "
                   "of key, with no per-try probability typed in"),
                role="solver-check" if typed else "derivation"))
        ours[f"n={n},k={k}"] = res
        table.append(row)
    return Section(
        id="keys", title="Keys in the dark: fixed order against random tries",
        claim="With n keys of which k open the door, trying keys in a fixed order needs n-k+1 tries "
              "in the worst case; trying them at random (with replacement) needs n/k on average; a "
              "random order without replacement needs (n+1)/(k+1).",
        thesis="n-k+1 (worst case, fixed order) and n/k (expected, random); (n+1)/(k+1) is derived "
               "in the notes",
        ours=ours, model="jostle.tasks.keys_in_the_dark(n, k, variant=...); "
                         "examples/tasks/keys-*.toml",
        command="jostle analyze examples/tasks/keys-with-replacement.toml --exact",
        checks=checks, table=table,
        notes="The fixed-order, with- and without-replacement chains have the per-try "
              "probabilities k/n and k/(n-i) (and the fixed order's length) typed in, so their "
              "checks are solver checks: they test the engine, not the thesis's result.  "
              "'arrangements' models the adversary's placement of the good keys as the unknown "
              "start state (C(n,k) states) and the robot trying a uniformly random key each step: "
              "n/k against every placement, derived.  The belief planner's (n+1)/(k+1) = 11/4 "
              "(section planning-belief) is the derivation of the without-replacement figure.")


def _grid(ctx: ReportContext) -> Section:
    from jostle.plotting import new_axes, save_figure

    sizes = (10, 30) if ctx.quick else (10, 30, 100, 300)
    table: list[list[object]] = [["N", "states", "adversary choices", "E worst from (N-1,N-1)",
                                  "certified bracket",
              "PI steps", "seconds", "Monte Carlo mean (95% CI)"]]
    checks: list[Check] = []
    ours: dict[str, object] = {}
    last = None
    # one child stream per grid size: the quick run's sizes draw what the full run's do
    streams = dict(zip((10, 30, 100, 300), np.random.SeedSequence(ctx.seed).spawn(4)))
    for N in sizes:
        t0 = time.perf_counter()
        g = grid(N)
        ind = induce(g, uniform(g))
        e = expected_steps(ind)
        dt = time.perf_counter() - t0
        i = N * N - 1
        n_ep = 2000 if ctx.quick else 5000
        sim = simulate(ind, e.policy, n_episodes=n_ep, horizon=100 * N, rng=streams[N])
        lo, hi = sim.ci95
        # a 99.99% normal interval: false failure ~1e-4 per size
        half = 3.89 * sim.sem
        ok = abs(sim.mean - e.values[i]) <= half and sim.n_censored == 0
        checks.append(Check(f"G({N}): Monte Carlo under the extremal adversary agrees (3.89 s.e.)",
                            sim.mean, float(e.values[i]), half, bool(ok), "simulation",
                            f"{n_ep} episodes"))
        width = float(e.upper[i] - e.lower[i])
        checks.append(Check(f"G({N}): certified relative bracket <= 1e-9", width / e.values[i],
                            0.0, 1e-9, width <= 1e-9 * e.values[i], "stopping rule"))
        table.append([N, N * N, int(ind.model.n_rows), float(e.values[i]),
                      f"[{e.lower[i]:.10g}, {e.upper[i]:.10g}]", e.n_iter, round(dt, 3),
                      f"{sim.mean:.2f} ({lo:.2f}, {hi:.2f})"])
        ours[f"N={N}"] = {"expected_steps_worst": float(e.values[i]), "lower": float(e.lower[i]),
                          "upper": float(e.upper[i]), "seconds": dt, "simulation": sim.to_dict()}
        last = (N, e)
    assert last is not None
    N, e = last
    fig, ax = new_axes(figsize=(5.5, 4.5))
    im = ax.imshow(e.values.reshape(N, N), origin="lower", cmap="viridis")
    fig.colorbar(im, ax=ax, label="worst-case expected steps")
    ax.set_xlabel("y")
    ax.set_ylabel("x")
    ax.set_title(f"G({N}): worst-case expected steps to (0, 0)")
    path = ctx.figure_path("grid-values")
    save_figure(fig, path)
    return Section(
        id="grid", title="Scale: the grid family G(N) (partial adversary choosing the axis)",
        claim="Worst-case expected steps of the grid loop, certified by policy iteration closed by "
              "a Bellman-residual bound, and cross-checked by simulating the extremal adversary.",
        thesis="(benchmark family of the foundation issue; not a thesis figure)",
        ours=ours, model="jostle.tasks.grid(N)", command="python benchmarks/bench_grid.py",
        checks=checks, figures=[ctx.rel(path)], table=table)


def build(ctx: ReportContext) -> list[Section]:
    """The foundation's sections."""
    out = []
    for fn in (_fig117, _walks, _keys, _grid):
        with ctx.timed(fn.__name__.strip("_")):
            t0 = time.perf_counter()
            s = fn(ctx)
            s.seconds = time.perf_counter() - t0
            out.append(s)
    return out
