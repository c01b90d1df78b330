"""Report sections for preimages: the sieve, the non-uniform sieve, the gears, backchaining.

Thesis §1.2.3 (thesis-ch1.txt L971-1190) states formulas rather than numbers (``a/b``,
``(a ± e)/b``, ``1/p``, "a lower bound"); the claims below hold those formulas evaluated on *our*
model's parameters, for comparison only.  Every computed figure comes from the geometry
(C-obstacles, strong preimages) or from simulated motions.
"""

from __future__ import annotations

import math
from typing import Any

from jostle.mc.results import Z95, binomial_se
from jostle.report.framework import Check, Claim, ReportContext, Section

__all__ = ["build"]

_WHERE_SIEVE = "§1.2.3, figs. 1.12-1.16 (thesis-ch1.txt L1040-1142)"


def _figure(ctx: ReportContext, name: str, handles: Any) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(handles.figure, path)
    return ctx.rel(path)


def _mc_check(name: str, mc: Any, expected: float, where: str, note: str) -> Check:
    """Check that ``expected`` lies within 4.5 binomial standard errors of the Monte-Carlo p."""
    se = binomial_se(expected, mc.n, floor=1e-12)
    tol = 4.5 * se
    return Check(name=name, computed=mc.p, expected=expected, tolerance=tol,
                 passed=abs(mc.p - expected) <= tol, where=where,
                 note=note + f" (4.5 standard errors, n={mc.n}: false failure rate about 7e-6)")


def _sieve(ctx: ReportContext) -> Section:
    from jostle.continuous.preimage import VelocityCone
    from jostle.continuous.preimage.sieve import (
        analyse_sieve,
        flat_sieve_scene,
        strip_bound_closed_form,
        trapezoid_sieve_scene,
        triangle_area_closed_form,
    )

    trials = 10000 if ctx.quick else 200000
    b = 4.0
    checks: list[Check] = []
    ours: dict[str, Any] = {}
    figures: list[str] = []
    # (1) the real sieve: trapezoids and a square, turned into configuration space
    down = VelocityCone.from_degrees(-90.0, 0.0)
    for mu in (1.0,) if ctx.quick else (1.0, 0.2):
        scene, hole = trapezoid_sieve_scene(period=b, friction=mu)
        res = analyse_sieve(scene, down, window=(0.0, b), height=3.0, trials=trials,
                            rng=ctx.seed)
        ours[f"trapezoid_mu{mu:g}"] = {"c_space_hole_a": hole, "perfect": res.perfect,
                                       "monte_carlo": res.monte_carlo.to_dict()
                                       if res.monte_carlo else None}
        if mu == 1.0:
            claim = Claim("fig1.15/perfect-a-over-b",
                          "§1.2.3, fig. 1.15 (thesis-ch1.txt L1093-1100)",
                          "with perfect control the probability of passing is a/b",
                          value=hole / b, abs_tol=1e-9)
            checks.append(claim.check(res.perfect, name="trapezoid sieve, mu=1: strong preimage",
                                      note="a measured on the Minkowski-sum C-obstacles"))
            if res.monte_carlo is not None:
                checks.append(_mc_check("trapezoid sieve, mu=1: simulated", res.monte_carlo,
                                        hole / b, claim.where, "simulated motions against a/b"))
            from jostle.plotting.preimage import plot_sieve

            figures.append(_figure(ctx, "preimage_trapezoid_sieve", plot_sieve(res)))
    # (2) the sieve in configuration space with a velocity error cone (figure 1.16)
    a, h = 1.0, 2.0
    for deg in (0.0, 10.0, 30.0):
        cone = VelocityCone.from_degrees(-90.0, deg)
        scene = flat_sieve_scene(hole=a, period=b, height=h, friction=1.0,
                                 half_angle=cone.half_angle)
        res = analyse_sieve(scene, cone, window=(0.0, b), height=h, trials=trials, rng=ctx.seed)
        mc = res.monte_carlo
        if mc is None:  # pragma: no cover - trials > 0 above
            raise RuntimeError("sieve analysis returned no Monte-Carlo estimate")
        ours[f"flat_cone{deg:g}"] = res.details()
        closed = strip_bound_closed_form(a, b, cone.half_angle, h)
        checks.append(Check(name=f"cone {deg:g}°: strong-preimage bound vs closed form",
                            computed=res.strong_preimage_bound, expected=closed, tolerance=1e-9,
                            passed=abs(res.strong_preimage_bound - closed) <= 1e-9,
                            where="derived from fig. 1.16 (thesis-notes §6)",
                            note="a²/(4bH tan θ) or (a − H tan θ)/b"))
        if deg > 0:
            from jostle.continuous.preimage import scene_window

            tri = res.preimage.region.intersection(scene_window(scene, 0.0, b, 0.0, 10 * b)).area
            want = triangle_area_closed_form(a, cone.half_angle)
            checks.append(Check(name=f"cone {deg:g}°: triangle area", computed=tri,
                                expected=want, tolerance=1e-9, passed=abs(tri - want) <= 1e-9,
                                where="derived from fig. 1.16", note="a²/(4 tan θ)"))
            checks.append(Check(name=f"cone {deg:g}°: Monte Carlo above the bound",
                                computed=mc.p, expected=res.strong_preimage_bound, tolerance=0.0,
                                passed=mc.ci95[0] >= res.strong_preimage_bound,
                                where="thesis-ch1.txt L1128-1142",
                                note="the strong preimage gives a lower bound; passed when the "
                                "95% interval lies above it"))
        else:
            checks.append(_mc_check("cone 0°: Monte Carlo equals a/b", mc, a / b,
                                    "fig. 1.15", "zero error cone"))
        if deg == 30.0:
            from jostle.plotting.preimage import plot_sieve

            figures.append(_figure(ctx, "preimage_sieve_cone30", plot_sieve(res)))
            if not ctx.quick:
                from jostle.continuous.preimage import probability_field
                from jostle.plotting.preimage import plot_probability_field

                field = probability_field(scene, cone, bounds=(-b, 0.0, 2 * b, h),
                                          shape=(30, 90), n_samples=32, rng=ctx.seed)
                figures.append(_figure(ctx, "preimage_sieve_field",
                                       plot_probability_field(field)))
    return Section(
        id="preimage-sieve",
        title="Shaking a part through a sieve: a/b, the strong-preimage bound, Monte Carlo",
        claim="With perfect control a uniform start passes with probability a/b; with a velocity "
              "error cone the strong preimages are triangles above the holes and their area ratio "
              "is a lower bound on the true probability.",
        thesis="a/b (fig. 1.15); 'at least A/B' (fig. 1.16); no numbers for particular sieves",
        ours=ours,
        model="Real sieve: trapezoids (base 2.4, top 0.8, height 0.6, period 4) and a square of "
              "side 0.6, C-obstacles by Minkowski sums; C-space sieve: slab with holes a=1 per "
              "b=4, starts uniform in a strip of height H=2; friction mu as stated; generalised "
              "damper contacts; random error: uniform angle in the cone, constant per motion.",
        command="jostle preimage sieve --hole 1 --period 4 --cone-deg 30 --height 2 --trials "
                f"{trials} --seed {ctx.seed} --json",
        checks=checks,
        figures=figures,
        table=[["cone (deg)", "perfect", "strong-preimage bound", "Monte Carlo"],
               *[[k.removeprefix("flat_cone"), v["perfect"], v["strong_preimage_bound"],
                  v["monte_carlo"]["p"]] for k, v in ours.items() if k.startswith("flat_cone")]],
        notes="With low friction (mu=0.2, full run only) the trapezoids' flanks funnel the part "
              "into the holes and the perfect-control probability exceeds a/b (see "
              "ours['trapezoid_mu0.2']): the thesis's 'approximately a/b' depends on friction.",
    )


def _nonuniform(ctx: ReportContext) -> Section:
    from jostle.continuous.preimage.sieve import analyse_nonuniform_sieve

    a, b, e = 1.0, 4.0, 0.6
    trials = 20000 if ctx.quick else 200000
    res = analyse_nonuniform_sieve(hole=a, period=b, eps=e, trials=trials, rng=ctx.seed)
    where = "§1.2.3 (thesis-ch1.txt L1169-1188)"
    claims = {
        "type_one": Claim("sieve/nonuniform-type-one", where, "Type One region: (a+e)/b",
                          value=(a + e) / b, abs_tol=1e-9),
        "type_two": Claim("sieve/nonuniform-type-two", where, "Type Two region: (a-e)/b",
                          value=(a - e) / b, abs_tol=1e-9),
        "randomized": Claim("sieve/nonuniform-randomized", where, "randomized start: a/b",
                            value=a / b, abs_tol=1e-9),
    }
    vals = {"type_one": res.local_type_one, "type_two": res.local_type_two,
            "randomized": res.randomized}
    checks = [claims[k].check(vals[k], name=f"{k}: strong preimage") for k in claims]
    for k, mc in res.monte_carlo.items():
        checks.append(_mc_check(f"{k}: simulated", mc, float(claims[k].value or 0.0), where,
                                "simulated motions"))
    return Section(
        id="preimage-nonuniform-sieve",
        title="A badly built sieve: randomizing the start restores a/b",
        claim="Where only Type Two sections (holes a-e) occur a local start passes with "
              "probability (a-e)/b; a start randomized over the whole sieve passes with a/b.",
        thesis="(a+e)/b, (a-e)/b, a/b",
        ours=res.to_dict(),
        model=f"C-space slab, a={a}, b={b}, e={e}, 4 periods of each type, perfect control",
        command=f"jostle preimage nonuniform --hole {a} --period {b} --eps {e} --trials {trials} "
                f"--seed {ctx.seed}",
        checks=checks,
    )


def _gears(ctx: ReportContext) -> Section:
    from jostle.continuous.preimage.gears import (
        GearModel,
        analyse_gears,
        conjugate_p,
        idealised_p,
        simulate_twirl_loop,
    )
    from jostle.plotting.preimage import (
        plot_gear_backlash,
        plot_gear_outlines,
        plot_gear_stripes,
    )

    quick = ctx.quick
    pairs = [(20, 30), (12, 20)] if quick else [(20, 30), (12, 20), (7, 11), (40, 40)]
    grid = 96 if quick else 192
    n_loop = 4000 if quick else 40000
    backlash = 0.5
    checks: list[Check] = []
    rows: list[list[Any]] = [["teeth", "p (geometry)", "b/(π m)", "1/p", "stripes (n1+n2)",
                              "torus components (gcd)", "slope (−n1/n2)", "simulated attempts"]]
    ours: dict[str, Any] = {}
    figures = []
    where = "§1.2.3, fig. 1.11 (thesis-ch1.txt L994-1016)"
    geo = "implied by involute conjugate action (module notes of continuous/preimage/gears.py)"

    def p_tol(res: Any) -> float:
        # 5 standard errors, plus the one-sided biases of the line spacing and of the flank chords
        return 5 * res.p_se + (2 * res.dy + 4e-4) / res.model.circular_pitch

    for n, m in pairs:
        model = GearModel((n, m), backlash=backlash)
        res = analyse_gears(model, grid=grid, rng=ctx.seed)
        loop = simulate_twirl_loop(res, n_episodes=n_loop, rng=ctx.seed)
        cf = conjugate_p(model)
        ours[f"{n}x{m}"] = {**res.details(), "loop": loop.to_dict()}
        rows.append([f"{n}x{m}", res.p, "n/a" if cf is None else cf, res.expected_attempts,
                     res.stripes, res.torus_components, res.slope, loop.mean_attempts])
        g = math.gcd(n, m)
        checks.append(Check(name=f"{n}x{m}: stripes in the square (observed)",
                            computed=res.stripes, expected=n + m, tolerance=0,
                            passed=res.stripes == n + m, where=where,
                            note="components of the computed region; a band n1 α + n2 β ∈ I "
                                 "crosses the square n1+n2 times (" + geo + ")"))
        checks.append(Check(name=f"{n}x{m}: components on the torus (observed)",
                            computed=res.torus_components, expected=g, tolerance=0,
                            passed=res.torus_components == g, where=where,
                            note="labelled with the cell's edges identified; a band closes up "
                                 "into gcd(n1, n2) loops"))
        checks.append(Check(name=f"{n}x{m}: stripe slope (observed)", computed=res.slope,
                            expected=-n / m, tolerance=1e-9,
                            passed=abs(res.slope + n / m) <= 1e-9, where=where,
                            note="dominant Fourier mode of the computed cell; the gear ratio"))
        if cf is not None:
            tol = p_tol(res)
            checks.append(Check(name=f"{n}x{m}: p vs b/(π m) = 1 − 2·tip", computed=res.p,
                                expected=cf, tolerance=tol, passed=abs(res.p - cf) <= tol,
                                where="old idealised phase model (tip = s/(π m) pitches)",
                                note="closed form where it applies: involute, no interference, "
                                     "contact ratio ≥ 1 (conjugate action); tolerance 5 se + "
                                     "line-spacing and chord biases"))
        se = (loop.ci95[1] - loop.mean_attempts) / Z95
        tol = 4.5 * se
        checks.append(Check(name=f"{n}x{m}: loop attempts vs 1/p", computed=loop.mean_attempts,
                            expected=res.expected_attempts, tolerance=tol,
                            passed=abs(loop.mean_attempts - res.expected_attempts) <= tol,
                            where="thesis-ch1.txt L998-1000", role="consistency",
                            note="the loop draws (α, β) against the computed region, so this "
                                 "checks the loop (geometric law), not the geometry; 4.5 se"))
        if (n, m) == (20, 30):
            figures.append(_figure(ctx, "preimage_gears_20x30", plot_gear_stripes(res)))
            figures.append(_figure(ctx, "preimage_gears_outlines",
                                   plot_gear_outlines(model, math.pi / n, 0.0)))
        if (n, m) == (7, 11):
            figures.append(_figure(ctx, "preimage_gears_7x11", plot_gear_stripes(res)))
    # p against backlash, both profiles (20 x 30)
    bls = [0.0, 0.25, 0.5, 1.0] if quick else [0.0, 0.1, 0.25, 0.5, 0.75, 1.0]
    curves: dict[str, tuple[list[float], list[float], list[float]]] = {}
    sweep: dict[str, Any] = {}
    for profile in ("involute", "trapezoid"):
        ps, ses, prev, nested = [], [], None, True
        res0 = None
        for b in bls:
            r = analyse_gears(GearModel((20, 30), backlash=b, profile=profile), grid=grid // 2,
                              rng=ctx.seed)
            nested = nested and (prev is None or not bool((prev & ~r.mask).any()))
            prev = r.mask
            ps.append(r.p)
            ses.append(r.p_se)
            res0 = r if b == 0.0 else res0
        curves[f"{profile}, 20x30"] = (bls, ps, ses)
        sweep[profile] = {"backlash": bls, "p": ps, "p_se": ses, "nested": nested}
        viol = sum(int(ps[k + 1] < ps[k]) for k in range(len(ps) - 1))
        checks.append(Check(name=f"{profile}: p monotone in backlash", computed=viol,
                            expected=0, tolerance=0, passed=viol == 0 and nested,
                            where="thinner teeth are subsets of thicker ones",
                            note="decreases counted; the success sets at the same samples are "
                                 f"nested: {nested}"))
        if profile == "involute" and res0 is not None:
            bound = 2 * res0.dy / math.pi + 1 / res0.grid ** 2
            checks.append(Check(name="involute, zero backlash: p -> 0", computed=res0.p,
                                expected=0.0, tolerance=bound, passed=res0.p <= bound,
                                where="involute teeth with zero backlash mesh with zero "
                                      "clearance: the region has measure zero",
                                note="bound: line-spacing bias 2 dy/(π m) plus one cell"))
    figures.append(_figure(ctx, "preimage_gears_backlash", plot_gear_backlash(curves)))
    ours["backlash_sweep_20x30"] = sweep
    # the old formula's other limit: straight-sided teeth as the gears grow into racks
    ns = [40, 80] if quick else [40, 80, 160]
    straight = []
    for n in ns:
        model = GearModel((n, n), backlash=backlash, profile="trapezoid", pressure_angle_deg=0.0)
        r = analyse_gears(model, grid=grid // 2, rng=ctx.seed)
        straight.append({"teeth": n, "p": r.p, "p_se": r.p_se,
                         "deficit": idealised_p(model) - r.p})
    ours["straight_sided_rack_limit"] = straight
    defs = [d["deficit"] for d in straight]
    conv = all(0 < defs[k + 1] < defs[k] for k in range(len(defs) - 1))
    checks.append(Check(name="straight-sided teeth: p approaches 1 − 2·tip as n grows",
                        computed=defs[-1], expected=0.0, tolerance=defs[0],
                        passed=conv, where="old idealised phase model (rack limit)",
                        note="passed when the deficit 1 − 2·tip − p falls at every doubling "
                             f"of n = {ns} (measured deficits: "
                             + ", ".join(f"{d:.4f}" for d in defs) + ")"))
    return Section(
        id="preimage-gears",
        title="Twirling gears before meshing: the success region from the tooth outlines",
        claim="The successful initial orientations form diagonal stripes whose number follows the "
              "teeth and whose inclination follows the gear ratio; the twirl-and-try loop takes "
              "1/p attempts on average.",
        thesis="stripes (fig. 1.11, four teeth, schematic); E[attempts] = 1/p",
        ours=ours,
        model=f"Polygonal spur gears, module 1: involute teeth (pressure angle 20°, addendum 1, "
              f"dedendum 1.25, radial flank below the base circle, no undercut), backlash "
              f"{backlash:g} (each tooth thinned by b/2 at the pitch circle), and trapezoidal "
              f"teeth (straight flanks at 20° or 0°) for comparison.  Gear 2 approaches along "
              f"the line of centres by pure translation; success when the working distance "
              f"is reached without overlap (swept-region test, line spacing m/400).  The "
              f"region is computed on a {grid}x{grid} grid of one period cell (2π/n1 x 2π/n2; "
              f"the torus holds n1 x n2 copies); stripes, slope and p are observed on it.",
        command=f"jostle preimage gears --teeth 20 30 --backlash {backlash:g} --grid {grid} "
                f"--loop {n_loop} --seed {ctx.seed}",
        checks=checks,
        figures=figures,
        table=rows,
        notes="p comes from the collision geometry and moves with backlash (and, for tapered "
              "non-involute teeth or involute teeth with tip interference, with the tooth "
              "counts); it is not written into the model.  No parameter is fitted: the backlash "
              "0.5 m is ours (a loose mesh, so that the loop is short).  The loop check tests "
              "the simulation, since its attempts draw against the computed region.",
    )


def _backchain(ctx: ReportContext) -> Section:
    from jostle.continuous.preimage.backchain import (
        backchain,
        demo_scene,
        simulate_guessing_loop,
    )
    from jostle.plotting.preimage import plot_backchain

    nd = 4 if ctx.quick else 12
    dirs = [360.0 * k / nd for k in range(nd)]
    scene = demo_scene()
    starts = {"over the slot": (4.7, 1.5, 5.3, 2.0), "left, below the ledge": (1.0, 2.0, 2.0, 2.8),
              "wide band": (0.5, 4.0, 9.5, 5.0)}
    tree = None
    ours: dict[str, Any] = {}
    checks: list[Check] = []
    figures = []
    rows: list[list[Any]] = [["start region", "guaranteed chain", "SELECT value",
                              "expected trials", "simulated trials"]]
    for label, box in starts.items():
        res = backchain(scene, box, directions_deg=dirs, tree=tree)
        tree = res.nodes
        rec = res.to_dict()
        sim = None
        if res.select is not None and math.isfinite(res.select.expected_trials):
            loop = simulate_guessing_loop(res, n_episodes=2000 if ctx.quick else 20000,
                                          rng=ctx.seed)
            sim = loop.mean_trials
            rec["loop"] = loop.to_dict()
            se = (loop.ci95[1] - loop.mean_trials) / Z95
            checks.append(Check(name=f"{label}: simulated trials vs 1/t*", computed=sim,
                                expected=res.select.expected_trials, tolerance=4.5 * se,
                                passed=abs(sim - res.select.expected_trials) <= 4.5 * se,
                                where="§4.2.1 (reconstructed, thesis-notes §4.2.1)",
                                note="worst start; 4.5 standard errors"))
            figures.append(_figure(ctx, "preimage_backchain_select", plot_backchain(res)))
        elif res.chain is not None and len(res.chain.directions) > 1:
            figures.append(_figure(ctx, "preimage_backchain_chain", plot_backchain(res)))
        ours[label] = rec
        rows.append([label, " -> ".join(f"{d:g}" for d in res.chain.directions)
                     if res.chain else "none",
                     res.select.value if res.select else None,
                     res.select.expected_trials if res.select else None, sim])
    return Section(
        id="preimage-backchain",
        title="Multi-step preimage backchaining and SELECT guessing (ch. 4)",
        claim="Backchaining strong preimages from the goal gives a guaranteed chain of motions "
              "when one covers the start region; otherwise guessing among chains with "
              "probabilities from a linear program converges, in 1/t* expected trials.",
        thesis="no numbers (chapter 4 text not available; SELECT reconstructed)",
        ours=ours,
        model=f"Demo scene: floor with a slot (goal), a ledge; {nd} directions, cone 5°, "
              "mu=1.5, chains up to 2 motions, subgoals shrunk by 0.05.",
        command="jostle preimage backchain --start 0.5 4 9.5 5 --loop 2000 --seed "
                f"{ctx.seed} --directions {nd}",
        checks=checks,
        figures=figures,
        table=rows,
    )


def build(ctx: ReportContext) -> list[Section]:
    """The preimage sections of ``jostle reproduce``."""
    import time

    out = []
    for name, fn in (("sieve", _sieve), ("non-uniform sieve", _nonuniform), ("gears", _gears),
                     ("backchaining", _backchain)):
        t0 = time.perf_counter()
        with ctx.timed(f"preimage: {name}"):
            sec = fn(ctx)
        sec.seconds = time.perf_counter() - t0
        out.append(sec)
    return out
