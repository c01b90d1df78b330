"""Report sections for loops around probabilistic actions (thesis §1.2.1-1.2.2): drawer, tap, needle, key.

The thesis describes these tasks in prose only (thesis-ch1.txt L942-970) and states no numbers: its
claims are that a loop around an action with a definite chance of success guarantees eventual
success, in ``1/p`` expected attempts (thesis-notes §2.1, eventual-convergence lemma), and that
jiggling overcomes jamming.  Every probability below is computed from the contact mechanics or the
error model; every loop is simulated attempt by attempt; no parameter is fitted to anything.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jostle.mc.results import Z95, binomial_se
from jostle.report.framework import Check, ReportContext, Section

__all__ = ["build"]

_WHERE = "§1.2.1-1.2.2 (thesis-ch1.txt L942-970)"
_WHERE_LEMMA = "thesis-notes §2.1 (eventual convergence: E[#trials] = 1/p)"
_HEADER = ["loop", "p per attempt", "expected attempts (certified)", "simulated mean", "95% CI"]
_WHITNEY = "Whitney 1982 (ASME JDSMC 104:65-77): wedging iff depth < mu d"


def _figure(ctx: ReportContext, name: str, handles: Any) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(handles.figure, path)
    return ctx.rel(path)


def _within(name: str, computed: float, expected: float, se: float, where: str, note: str,
            role: str = "") -> Check:
    """``computed`` within 4.5 standard errors of ``expected`` (false alarms about 7e-6)."""
    tol = 4.5 * se
    return Check(name=name, computed=computed, expected=expected, tolerance=tol,
                 passed=bool(abs(computed - expected) <= tol), where=where, role=role,
                 note=note + " (4.5 standard errors)")


def _exact(name: str, computed: float, expected: float, where: str, note: str, tol: float = 1e-9,
           role: str = "") -> Check:
    ok = (computed == expected) if math.isinf(expected) else abs(computed - expected) <= tol
    return Check(name=name, computed=computed, expected=expected, tolerance=tol, passed=bool(ok),
                 where=where, note=note, role=role)


def _sim_se(sim: Any) -> float:
    lo, hi = sim.ci95
    return (hi - lo) / (2 * Z95)


def _certified(task: Any) -> float:
    from jostle.analysis import expected_steps
    from jostle.induced import induce
    from jostle.strategy import uniform

    return float(expected_steps(induce(task, uniform(task)), adversary="worst").start)


def _jamming(ctx: ReportContext) -> Section:
    from jostle.continuous.loops import (
        Drawer,
        Slot,
        Tap,
        drawer_curve,
        drawer_step,
        loop_init,
        loop_task,
        tap_curve,
        tap_step,
    )
    from jostle.continuous.loops.jamming import held_by_contacts, wedges_by_contacts
    from jostle.mc import simulate

    n_sim = 20_000 if ctx.quick else 200_000
    seeds = np.random.SeedSequence(ctx.seed).spawn(4)  # one child stream per simulation
    checks: list[Check] = []
    # (1) the diagram's closed form against the contact-force LP, and the wedging depth
    slot = Slot(width=1.0, clearance=0.01, mu=0.3, depth=0.6)
    rng = np.random.default_rng(seeds[3])
    u = rng.uniform(-3 / slot.mu, 3 / slot.mu, 60 if ctx.quick else 400)
    v = rng.uniform(-3 - 4 * slot.lam, 3 + 4 * slot.lam, u.size)
    keep = np.abs(v - slot.boundary(u)) > 1e-7
    agree = np.mean([bool(slot.jammed(a, b)) == held_by_contacts(slot, a, b)
                     for a, b in zip(u[keep], v[keep])])
    checks.append(_exact("jamming region: closed form = contact-force LP (fraction of loads)",
                         float(agree), 1.0, "ours, after Whitney 1982",
                         f"{int(keep.sum())} random loads; the LP decides jamming from its definition"))
    lo_d, hi_d = 0.0, 2.0
    for _ in range(30):  # bisection on the LP's wedging test, independent of the closed form
        mid = 0.5 * (lo_d + hi_d)
        if wedges_by_contacts(Slot(width=1.0, clearance=0.01, mu=0.3, depth=mid)):
            lo_d = mid
        else:
            hi_d = mid
    checks.append(_exact("wedging depth by LP bisection vs mu d", 0.5 * (lo_d + hi_d),
                         slot.wedging_depth, _WHITNEY,
                         "mu = 0.3, d = 1; to the LP's feasibility tolerance (HiGHS, 1e-7)", tol=1e-6))
    # (2) the jammed drawer, jiggled
    drawer = Drawer(slot=slot)
    p = drawer.p_attempt()
    sim = simulate(drawer_step, loop_init, drawer, n_episodes=n_sim, horizon=100_000, rng=seeds[0])
    exp = _certified(loop_task("drawer", p, action="jiggle-push"))
    curve = drawer_curve(drawer, n=61 if ctx.quick else 121)
    xi = np.random.default_rng(seeds[1]).uniform(-1, 1, (2, n_sim))
    hits = drawer.slides_at(drawer.push_angle + drawer.angle_amp * xi[0],
                            drawer.push_moment + drawer.moment_amp * xi[1])
    checks += [
        _within("drawer: p per jiggled push, quadrature vs sampled pushes", float(hits.mean()), p,
                binomial_se(p, n_sim), _WHERE, "two independent computations of p"),
        _exact("drawer: certified expected attempts = 1/p", exp, 1 / p, _WHERE_LEMMA,
               "the loop task is geometric by construction: a check of the engine", tol=1e-9 / p,
               role="solver-check"),
        _within("drawer: simulated jiggle loop vs 1/p", sim.mean, 1 / p, _sim_se(sim), _WHERE_LEMMA,
                f"{n_sim} simulated loops"),
        _exact("drawer: the nominal push alone never unjams (p at jiggle 0)", curve.p_deterministic,
               0.0, _WHERE, "the deterministic action: E = inf"),
    ]
    # (3) a wedged part, tapped
    tap = Tap()
    pt = tap.p_attempt()
    simt = simulate(tap_step, loop_init, tap, n_episodes=n_sim, horizon=100_000, rng=seeds[2])
    tcurve = tap_curve(tap, n=41 if ctx.quick else 81)
    checks += [
        _exact("tap: the part is wedged (depth 0.2 < mu d = 0.3)", float(tap.slot.wedged), 1.0,
               _WHITNEY, "pushing harder never frees it"),
        _within("tap: simulated tap loop vs 1/p", simt.mean, 1 / pt, _sim_se(simt), _WHERE_LEMMA,
                f"{n_sim} simulated loops"),
    ]
    from jostle.plotting.loops import plot_curve, plot_jamming

    figures = [_figure(ctx, "loops_drawer_jamming", plot_jamming(drawer, curve)),
               _figure(ctx, "loops_tap_curve", plot_curve(tcurve, xlabel="largest tap impulse j_max"))]
    stops = curve.stops_helping
    table: list[list[Any]] = [_HEADER,
             ["drawer (jiggle scale 1)", p, exp, sim.mean, list(sim.ci95)],
             [f"drawer (best scale {curve.best_amplitude:.3g})", curve.best_p, 1 / curve.best_p, "", ""],
             ["tap (j_max 2)", pt, 1 / pt, simt.mean, list(simt.ci95)]]
    return Section(
        id="loops-jamming",
        title="Jiggling a jammed drawer, tapping a wedged part",
        claim="A loop around an action with a definite chance of success guarantees eventual success; "
              "jiggling while pushing overcomes jamming (thesis §1.2.2), tapping frees wedged parts "
              "(abstract).",
        thesis="prose only; expected attempts 1/p (eventual-convergence lemma)",
        ours={"slot": slot.to_dict(), "drawer": drawer.to_dict(), "p_drawer": p,
              "expected_attempts": exp, "simulated": {"mean": sim.mean, "ci95": list(sim.ci95)},
              "jiggle_curve": curve.to_dict(), "tap": tap.to_dict(), "p_tap": pt,
              "tap_simulated": {"mean": simt.mean, "ci95": list(simt.ci95)},
              "tap_curve": tcurve.to_dict()},
        model="A rigid part of width 1 in two-point contact at depth 0.6 in a slot, friction 0.3 "
              "(Whitney's quasi-static jamming diagram, our derivation: jammed iff "
              "M/(rF_z) <= min(1, (1+λ)μ F_x/F_z - λ, -1 + 2λμ F_x/F_z), λ = depth/(μd)). The push "
              "(20° off axis, moment -2.5) jams; each attempt jiggles the direction ±10° and the moment "
              "±1.5 uniformly (ours); a load in the mirrored jamming region jams the drawer the other way. "
              f"Jiggling helps from scale {curve.helps[0] if curve.helps else float('nan'):.3g}; the "
              f"best scale is {curve.best_amplitude:.3g}"
              + (f"; beyond {stops:.3g} the expected attempts have doubled again" if stops else "")
              + ". Tap: depth 0.2 < μd wedges; a tap of uniform direction and size in [0, 2] frees it "
              "when its axial part carries the contact past μd (gain 0.1 per unit impulse) or its "
              "lateral part exceeds 1.5 (ours).",
        command="jostle loops drawer --json; jostle loops tap --json",
        checks=checks, figures=figures, table=table,
        notes="The certified 1/p is a check of the engine (the loop task is geometric by construction); "
              "the findings are p from the mechanics, confirmed by sampled attempts, and the jiggle "
              "amplitude range where randomizing helps.",
    )


def _needle_key(ctx: ReportContext) -> Section:
    from jostle.continuous.loops import (
        Key,
        Needle,
        key_step,
        loop_init,
        needle_init,
        needle_step,
        needle_task,
    )
    from jostle.mc import simulate

    n_sim = 20_000 if ctx.quick else 200_000
    seeds = np.random.SeedSequence(ctx.seed).spawn(2)
    checks: list[Check] = []
    needle = Needle()
    cells = (51, 101) if ctx.quick else (51, 101, 201, 401)
    chain = {c: _certified(needle_task(needle, n_cells=c)) for c in cells}
    e_fine = chain[cells[-1]]
    sim = simulate(needle_step, needle_init, needle, n_episodes=n_sim, horizon=100_000, rng=seeds[0])
    checks += [
        _exact("needle: no guaranteed strategy (3-sigma worst offset exceeds the clearance)",
               float(needle.guaranteed()), 0.0, _WHERE,
               f"worst offset {needle.worst_offset(needle.start):.3g} > half clearance {needle.half:.3g}"),
        _within(f"needle: certified expected attempts ({cells[-1]} cells) vs simulated continuous loop",
                sim.mean, e_fine, _sim_se(sim), _WHERE,
                f"{n_sim} simulated loops; discretisation change {cells[-2]}->{cells[-1]} cells: "
                f"{abs(chain[cells[-1]] - chain[cells[-2]]):.2g}"),
    ]
    key = Key()
    best_a, best_t = key.best_amplitude()
    straight = float(key.attempt_time(0.0) / key.p_attempt(0.0))
    helps = key.helps_range()
    pk = float(key.p_attempt(best_a))
    simk = simulate(key_step, loop_init, (key, best_a), n_episodes=n_sim, horizon=100_000,
                    rng=seeds[1])
    checks += [
        _within("key: simulated approaches at the best amplitude vs 1/p", simk.mean, 1 / pk,
                _sim_se(simk), _WHERE_LEMMA, f"{n_sim} simulated loops"),
        Check(name="key: oscillating approach faster than the straight one", computed=best_t,
              expected=straight, tolerance=0.0, passed=best_t < straight, where=_WHERE,
              note="expected approach time at the best amplitude must be below the straight approach's"),
    ]
    from jostle.plotting.loops import plot_key, plot_needle

    figures = [_figure(ctx, "loops_needle", plot_needle(needle)), _figure(ctx, "loops_key", plot_key(key))]
    table: list[list[Any]] = [_HEADER,
             ["needle (from offset 2)", float(needle.p_attempt(needle.start)), e_fine, sim.mean,
              list(sim.ci95)],
             [f"key (amplitude {best_a:.3g})", pk, 1 / pk, simk.mean, list(simk.ci95)]]
    return Section(
        id="loops-needle-key",
        title="Threading a needle, inserting a key",
        claim="Within a reasonable start near the eye there is a definite chance of success on each "
              "attempt, so success is guaranteed by trying repeatedly (§1.2.1); the key is moved back "
              "and forth while the distance shrinks (§1.2.2).",
        thesis="prose only",
        ours={"needle": needle.to_dict(), "chain_expected_attempts": {str(k): v for k, v in chain.items()},
              "simulated": {"mean": sim.mean, "ci95": list(sim.ci95)}, "key": key.to_dict(),
              "best_amplitude": best_a, "best_expected_time": best_t,
              "straight_expected_time": straight,
              "oscillation_helps": list(helps) if helps else None,
              "key_simulated": {"mean": simk.mean, "ci95": list(simk.ci95)}},
        model="Needle: eye 0.8, thread 0.3; the tip's lateral offset is sensed with Gaussian error "
              "0.25 and corrected with proportional control error 0.1 (the planar loop's error "
              "models, one-dimensional); a miss leaves the tip where it landed, so the loop is a "
              "Markov chain on the offset, discretised into cells for the certified engine. Key: "
              "offset after the approach N(0, 1), keyhole 0.5; an oscillation of amplitude a sweeps "
              "[x-a, x+a] at a time cost of 1 per unit amplitude (ours)"
              + (f"; oscillating beats the straight approach for 0 < a < {helps[1]:.3g} and stops "
                 "helping beyond" if helps else "") + ".",
        command="jostle loops needle --json; jostle loops key --json",
        checks=checks, figures=figures, table=table,
        notes="The needle's expected attempts come from the discretised chain (certified), checked "
              "against the continuous simulation; the discretisation error is shown as the cells shrink.",
    )


def build(ctx: ReportContext) -> list[Section]:
    """The loops sections."""
    with ctx.timed("loops: jamming"):
        a = _jamming(ctx)
    with ctx.timed("loops: needle and key"):
        b = _needle_key(ctx)
    return [a, b]
