"""Report sections of the parts wing: parts that orient themselves (thesis ch. 1 opening, §1.4.6,
§1.4.11).

Four sections: resting distributions (exact quasi-static, with the pymunk physics check), sensorless
orienting by squeezing (Goldberg's algorithm against jostle's guaranteed planner, and jaws that err),
the shake-until-sensed loop (certified engine, closed form, simulation, the planner's tap/shake
mix), and tray tilting (a guaranteed plan or none, the transition model against pymunk).
The thesis states no number for these examples, so no :class:`Claim` is used: every check is a
closed form or a cross-check, kind ``"prediction"``; a check that compares the code with a closed
form says so in its note.  Nothing here is calibrated.

:func:`orient_crosscheck` and :func:`shake_analysis` are shared with ``jostle parts`` (the CLI).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from jostle.report.framework import Check, ReportContext, Section

__all__ = ["build", "jaw_error_analysis", "orient_crosscheck", "physics_sweep", "shake_analysis",
           "tilt_analysis"]


def orient_crosscheck(squeeze: Any) -> dict[str, Any]:
    """Shortest squeeze plan by jostle's guaranteed planner over knowledge states.

    The squeezing problem after the first squeeze (:func:`~jostle.continuous.parts.squeeze_task`)
    is sensorless; the planner's worst-case bound ``ℓ(K0)`` counts the squeezes after the first plus
    one ``stop``, so the shortest plan has ``ℓ(K0)`` squeezes.

    Returns
    -------
    dict
        ``exists``, ``length`` (``ℓ(K0)``), ``n_states``, ``n_actions``, ``knowledge_states``.
    """
    from jostle.continuous.parts import squeeze_task
    from jostle.planning import plan_guaranteed

    task = squeeze_task(squeeze)
    plan = plan_guaranteed(task)
    length = plan.bound if plan.exists else math.inf
    return {"exists": plan.exists, "length": length, "n_states": task.n_states - 2,
            "n_actions": task.model.n_actions,
            "knowledge_states": plan.graph.n_priors + plan.graph.n_posts}


def _memoryless_mix(task: Any, prior: dict[str, float], *, tol: float, step: float = 0.1
                    ) -> dict[str, Any]:
    """The best fixed random mix of the task's actions (what goal recognition alone allows).

    Under goal recognition the reading stays "not-goal" until success, so a memoryless strategy
    is one distribution over the actions; a grid of mixes (``step`` apart on the simplex) is
    evaluated by the certified engine, from a drop (the resting distribution off the target).
    """
    from jostle.analysis import expected_steps
    from jostle.induced import induce
    from jostle.strategy.tabular import weighted

    names = task.action_names
    k = round(1 / step)
    best: dict[str, Any] = {"expected_from_drop": math.inf}
    w = np.array([prior.get(nm, 0.0) for nm in task.state_names])
    for i in range(k + 1):
        for j in range(k + 1 - i):
            wt = {names[0]: i / k, names[1]: j / k, names[2]: (k - i - j) / k}
            if max(wt.values()) == 0:
                continue
            weights: dict[str, object] = {a: x for a, x in wt.items()}
            es = expected_steps(induce(task, weighted(task, weights)), tol=tol)
            v = es.values[: len(w)]
            val = float(np.sum(w[np.isfinite(v)] * v[np.isfinite(v)])) if np.isfinite(
                v[w > 0]).all() else math.inf
            if val < best["expected_from_drop"]:
                best = {"weights": wt, "expected_from_drop": val, "worst_start": es.start,
                        "grid_step": step}
    return best


def _policy_table(task: Any, strategy: Any) -> dict[str, str]:
    table = strategy.table.toarray() if hasattr(strategy.table, "toarray") else strategy.table
    out = {}
    for s, name in enumerate(task.state_names):
        if task.goal[s]:
            continue
        row = np.asarray(table[s]).ravel()
        out[name] = task.action_names[int(np.argmax(row))] if row.sum() > 0 else "-"
    return out


def shake_analysis(model: Any, target: int, *, sensor: str = "none", n_episodes: int = 20_000,
                   horizon: int = 10_000, rng: Any = 0, tol: float = 1e-9) -> dict[str, Any]:
    """The shake-until-sensed loop and the best mix of taps and shakes for one target pose.

    Parameters
    ----------
    model : ShakeModel
    target : int
    sensor : {"none", "camera", "sets"}
    n_episodes, horizon : int
        The simulated loop (the continuous drop mechanics through :mod:`jostle.mc`).
    rng : int, SeedSequence, Generator or None
    tol : float
        Certification tolerance of the expected steps.

    Returns
    -------
    dict
        ``hard_shake`` (closed form ``1/p``, certified expected shakes with its bracket, time to
        success quantiles and the first terms of its CDF, the simulated loop) and ``best_mix``
        (the planner's strategy and its certified value: minimal expected steps under perfect
        information for the camera, Bayes-optimal over beliefs from the resting distribution
        otherwise).
    """
    from jostle.analysis import expected_steps
    from jostle.analysis.distribution import time_to_success
    from jostle.continuous.parts import ShakeLoopParams, shake_init, shake_step, shake_task
    from jostle.induced import induce
    from jostle.mc import simulate
    from jostle.planning import plan_belief
    from jostle.planning.optimal import plan_min_expected
    from jostle.strategy.tabular import strategy_from_table

    task = shake_task(model, target, sensor=sensor)
    p = float(model.probabilities[target])
    others = [f"pose{i}" for i in range(model.n_poses) if i != target]
    shake = strategy_from_table(task, "shake-until-sensed", "state", dict.fromkeys(others, "shake"))
    ind = induce(task, shake)
    es = expected_steps(ind, tol=tol)
    tts = time_to_success(ind)
    sim = simulate(shake_step, shake_init, ShakeLoopParams(model, target), n_episodes=n_episodes,
                   horizon=horizon, rng=rng)
    lo, hi = sim.ci95
    hard = {
        "probability": p, "closed_form": 1.0 / p,
        "certified": {"value": es.start, "lower": float(np.max(es.lower[es.start_mask])),
                      "upper": float(np.max(es.upper[es.start_mask])), "method": es.method},
        "time_to_success": {"mean": tts.mean, "variance": tts.variance,
                            "median": tts.quantile(0.5), "p90": tts.quantile(0.9),
                            "p99": tts.quantile(0.99), "cdf": tts.cdf[:31].tolist()},
        "simulated": {"mean": sim.mean, "ci95": [lo, hi], "n_episodes": sim.n_episodes,
                      "censored": sim.n_censored},
    }
    prior = {f"pose{i}": float(model.probabilities[i]) / (1.0 - p)
             for i in range(model.n_poses) if i != target}
    if sensor == "camera":
        best = plan_min_expected(task, tol=tol)
        strat = _policy_table(task, best.strategy)
        vals = {n: float(v) for n, v in zip(task.state_names, best.values) if n in prior}
        mix: dict[str, Any] = {"method": "minimal worst-case expected steps, perfect sensing",
                               "strategy": strat, "expected_by_pose": vals,
                               "expected_from_drop": float(sum(prior[k] * vals[k] for k in prior))}
        code = {"shake": 0, "tap": 1, "vibrate": 2}
        acts = tuple(code.get(strat.get(f"pose{i}", "shake"), 0) for i in range(model.n_poses))
        worst = max(vals, key=lambda k: vals[k])
        msim = simulate(shake_step, shake_init,
                        ShakeLoopParams(model, target, acts, start=int(worst[4:])),
                        n_episodes=n_episodes, horizon=horizon, rng=rng)
        mix["simulated_from_worst"] = {"start": worst, "mean": msim.mean,
                                       "ci95": list(msim.ci95), "certified": vals[worst]}
    else:
        from jostle.errors import StateLimitError

        try:
            bp = plan_belief(task, prior=prior, max_beliefs=5_000, tol=tol)
            mix = {"method": "Bayes-optimal over beliefs from the resting distribution",
                   "expected_from_drop": bp.value, "n_beliefs": bp.n_beliefs}
        except StateLimitError as exc:  # infinite belief sets: an answer, not a failure
            mix = {"method": "belief planning", "error": str(exc)}
        mix["memoryless"] = _memoryless_mix(task, prior, tol=tol)
        if "expected_from_drop" not in mix:
            mix["expected_from_drop"] = mix["memoryless"]["expected_from_drop"]
            mix["method"] = ("best memoryless random mix of shake/tap/vibrate (belief planning: "
                             "too many beliefs)")
    return {"part": model.name, "target": int(target), "sensor": sensor,
            "tap_energy": model.tap_energy, "tap_model": model.to_dict()["tap_model"],
            "hard_shake": hard, "best_mix": mix}


def jaw_error_analysis(squeeze: Any, *, eps_deg: tuple[float, ...] = (), tol_deg: float = 0.01,
                       max_states: int = 200_000) -> dict[str, Any]:
    """Where randomization helps: squeezing with jaws that err by up to ±ε (issue 13, item 5).

    The largest ε for which a guaranteed sensorless plan exists is found by bisection on
    :func:`~jostle.continuous.parts.squeeze_task` (existence only shrinks as ε grows), to
    ``tol_deg``.  For each ε in ``eps_deg``: the guaranteed plan's length (``inf`` when none), and
    the randomized plan with a pose check: squeeze at a uniformly random angle until the camera sees
    the target orientation, its certified worst-case expected squeezes (plus the first squeeze),
    for the best target.
    """
    from jostle.analysis import expected_steps
    from jostle.continuous.parts import squeeze_task
    from jostle.continuous.parts.analysis import squeeze_cell_widths
    from jostle.induced import induce
    from jostle.planning import plan_guaranteed
    from jostle.strategy.tabular import weighted

    T = squeeze.period

    def exists(eps: float) -> tuple[bool, float]:
        g = plan_guaranteed(squeeze_task(squeeze, eps=eps), max_states=max_states)
        return g.exists, float(g.bound)

    lo, hi = 0.0, T / 2 - 1e-9
    if exists(hi)[0]:
        eps_star = hi
    else:
        while math.degrees(hi - lo) > tol_deg:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if exists(mid)[0] else (lo, mid)
        eps_star = lo
    rows = []
    for e in eps_deg:
        eps = math.radians(e)
        if eps >= T / 2:
            continue
        ok, bound = exists(eps)
        widths = squeeze_cell_widths(squeeze, eps=eps)
        best, best_j = math.inf, -1
        for j in range(squeeze.n_steps):
            task = squeeze_task(squeeze, eps=eps, target=j)
            w: dict[str, object] = {a: float(x) for a, x in zip(task.action_names, widths)}
            v = expected_steps(induce(task, weighted(task, w))).start
            if v < best:
                best, best_j = v, j
        rows.append({"eps_deg": e, "guaranteed_exists": ok, "guaranteed_squeezes": bound,
                     "randomized_expected_squeezes": best + 1.0, "randomized_target": best_j})
    return {"part": squeeze.part.name, "eps_star_deg": math.degrees(eps_star),
            "tol_deg": tol_deg, "rows": rows}


def tilt_analysis(part: Any, tray: tuple[float, float], *, slop_deg: float = 2.0,
                  check_trials: int = 0, rng: Any = 0) -> dict[str, Any]:
    """Tray tilting (Erdmann & Mason 1988; issue 13, item 6): the guaranteed plan or a randomized one.

    The sensorless problem (:func:`~jostle.continuous.parts.tilt.tilt_task`) goes to jostle's
    guaranteed planner; its bound counts the tilts plus one ``stop``.  Without a guaranteed plan:
    random tilts (uniform over the eight directions) until a pose check sees a target state, with
    the certified worst-case expected tilts for the best target (``inf`` when no target is reached
    with probability 1).  ``check_trials > 0`` also checks the transition model against pymunk.
    """
    from jostle.analysis import expected_steps
    from jostle.continuous.parts import resting_distribution
    from jostle.continuous.parts.tilt import TiltModel, tilt_check_pymunk, tilt_task
    from jostle.induced import induce
    from jostle.planning import plan_guaranteed
    from jostle.strategy import uniform

    model = TiltModel.of(resting_distribution(part), slop_deg=slop_deg)
    task = tilt_task(model)
    g = plan_guaranteed(task)
    out: dict[str, Any] = {"part": part.name, "tray": list(tray), "model": model.to_dict(),
                           "slop_deg": slop_deg, "n_states": task.n_states - 2,
                           "guaranteed_exists": g.exists}
    if g.exists:
        rows = sorted(g.table(), key=lambda r: -r.to_dict()["label"])
        steps = [{"knowledge": list(r.to_dict()["knowledge"]), "action": r.to_dict()["action"]}
                 for r in rows]
        out["plan"] = [st["action"] for st in steps if st["action"].startswith("tilt-")]
        out["tilts"] = int(g.bound) - 1
        out["final_state"] = steps[-1]["action"].removeprefix("stop@")
        out["storyboard"] = steps
    else:
        best, best_t = math.inf, None
        for name in task.state_names[1:-2]:
            t = tilt_task(model, target=name)
            v = expected_steps(induce(t, uniform(t))).start
            if v < best:
                best, best_t = v, name
        out["randomized"] = {"strategy": "uniform random tilts until a pose check sees the target",
                             "target": best_t, "expected_tilts": best}
    if check_trials:
        from jostle.continuous.parts.tilt import _place

        _place(model, None, 0.0, tray, np.random.default_rng(0))  # the part must fit the tray
        out["pymunk_check"] = tilt_check_pymunk(model, tray, n_trials=check_trials, rng=rng)
    return out


def physics_sweep(part: Any, *, restitutions: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6),
                  heights: tuple[float, ...] = (0.0, 1.0, 3.0), n_drops: int = 600,
                  rng: Any = 0) -> dict[str, Any]:
    """Total variation between pymunk drops and the quasi-static distribution, on a grid.

    Each (height, restitution) point draws its drops from its own child of ``SeedSequence(rng)``.
    ``noise`` is the total variation that sampling alone gives when the quasi-static model is
    exact (normal approximation: ``½ Σ sqrt(2/π)·sqrt(p(1-p)/n)``, the mean absolute deviation of
    each frequency).
    """
    from jostle._rng import spawn
    from jostle.continuous.parts.physics import DropParams, physical_distribution

    seeds = spawn(rng, len(heights) * len(restitutions))
    curves: dict[str, list[float]] = {}
    noise: dict[str, list[float]] = {}
    k = 0
    for h in heights:
        tv, se = [], []
        for e in restitutions:
            d = physical_distribution(part, DropParams(restitution=e, height=h), n_drops=n_drops,
                                      rng=seeds[k])
            k += 1
            tv.append(d.total_variation)
            n = max(int(d.counts.sum()), 1)
            q = d.quasi_static.probabilities
            se.append(float(0.5 * np.sum(np.sqrt(q * (1 - q) / n)) * math.sqrt(2 / math.pi)))
        curves[f"{h:g}"] = tv
        noise[f"{h:g}"] = se
    return {"part": part.name, "restitution": list(restitutions), "heights": list(heights),
            "n_drops": n_drops, "curves": curves, "noise": noise}


def _fig(ctx: ReportContext, handles: Any, name: str) -> str:
    from jostle.plotting import save_figure

    path = ctx.figure_path(name)
    save_figure(handles.figure, path)
    return ctx.rel(path)


def _resting_section(ctx: ReportContext) -> Section:
    from jostle.continuous.parts import builtin_part, resting_distribution
    from jostle.continuous.parts.analysis import rectangle_long_edge_probability
    from jostle.plotting.parts import plot_physics_sweep, plot_resting

    t0 = time.perf_counter()
    checks: list[Check] = []
    table: list[list[Any]] = [["part", "pose", "down angle (deg)", "COM height", "probability"]]
    ours: dict[str, Any] = {}
    for a, b in ((2.0, 1.0), (3.0, 1.0), (31.0, 18.0)):
        d = resting_distribution(builtin_part(f"rectangle-{a:g}x{b:g}"))
        long_ = sum(p.probability for p in d.poses if p.down_angle_deg in (90.0, 270.0))
        gold = rectangle_long_edge_probability(a, b)
        checks.append(Check(f"rectangle {a:g}x{b:g}: P[long edge]", long_, gold, 1e-12,
                            abs(long_ - gold) <= 1e-12, where="(2/π)·atan(a/b)",
                            note="closed-form check of the code: the basins' ends are the "
                                 "diagonals"))
    figures = []
    for name in ("L-shape", "trapezoid", "triangle-3-4-5"):
        d = resting_distribution(builtin_part(name))
        ours[name] = d.to_dict()
        for p in d.poses:
            table.append([name, p.pose, round(p.down_angle_deg, 4), round(p.height, 6),
                          round(p.probability, 6)])
        figures.append(_fig(ctx, plot_resting(d), f"parts-rest-{name}"))
    notes = ""
    try:
        import pymunk  # noqa: F401

        have = True
    except ImportError:
        have = False
    if have:
        part = builtin_part("rectangle-2x1")
        with ctx.timed("parts: pymunk drops"):
            sw = physics_sweep(part, restitutions=(0.0, 0.6) if ctx.quick else
                               (0.0, 0.2, 0.4, 0.6), heights=(0.0, 2.0) if ctx.quick else
                               (0.0, 1.0, 3.0), n_drops=300 if ctx.quick else 800, rng=ctx.seed)
        ours["physics_sweep"] = sw
        figures.append(_fig(ctx, plot_physics_sweep(sw), "parts-physics-sweep"))
        gentle = sw["curves"]["0"][0]
        noise = sw["noise"]["0"][0]
        checks.append(Check("rectangle 2x1: pymunk drops at restitution 0, height 0 vs "
                            "quasi-static (total variation)", gentle, 0.0, 3 * noise + 0.03,
                            gentle <= 3 * noise + 0.03, where="quasi-static model",
                            note=f"prediction: gentle drops follow the radius function; "
                                 f"tolerance 3x the sampling noise ({noise:.3f}) plus 0.03 for "
                                 "the rolling inertia the quasi-static model ignores"))
        top = sw["curves"][f"{sw['heights'][-1]:g}"][-1]
        checks.append(Check("rectangle 2x1: total variation of the liveliest drop (highest "
                            "restitution and height)", top, None, 3 * noise, top > 3 * noise,
                            where="physics check",
                            note="prediction: bouncing drops depart from the quasi-static "
                                 "distribution beyond 3x the sampling noise"))
    else:
        notes = "pymunk is not installed (extra 'physics'): the physics check was skipped."
    return Section(
        id="parts-resting",
        title="Resting distributions of planar parts",
        claim="A part dropped in a random orientation lands in a stable pose with a natural "
              "resting distribution (thesis §1.4.11, [BRPM]; the shaken bin of the abstract).",
        thesis="prose only (no figure)",
        ours=ours, table=table, checks=checks, figures=figures, notes=notes,
        model="Quasi-static capture regions: the part rolls down its radius function (the height "
              "of the centre of mass over the floor as a function of the down direction) to a "
              "stable hull edge; basins end at the radius function's local maxima and are "
              "computed exactly. Physics check: pymunk rigid-body drops (unit diameter, friction "
              "0.6, random orientation and spin up to 2 rad/s, restitution and height varied).",
        command="jostle parts rest L-shape --json; jostle parts rest rectangle-2x1 --model physics",
        seconds=time.perf_counter() - t0)


def _squeeze_section(ctx: ReportContext) -> Section:
    from jostle.continuous.parts import Part, builtin_part, squeeze_function, squeeze_plan
    from jostle.continuous.parts.squeeze import apply_plan
    from jostle.plotting.parts import plot_squeeze

    t0 = time.perf_counter()
    checks: list[Check] = []
    table: list[list[Any]] = [["part", "stable orientations / period", "period (deg)",
                               "Goldberg squeezes", "guaranteed planner", "plan (deg)"]]
    ours: dict[str, Any] = {}
    rng = np.random.default_rng(ctx.seed)
    parts = [builtin_part(n) for n in ("rectangle-2x1", "rectangle-1x1", "L-shape", "trapezoid",
                                       "triangle-3-4-5", "thesis-peg")]
    for k in range(3 if ctx.quick else 8):
        n = int(rng.integers(6, 14))
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = 1 + 0.7 * rng.random(n)
        parts.append(Part(f"random-{k}", np.column_stack([r * np.cos(t), r * np.sin(t)])))
    agree = 0
    for part in parts:
        s = squeeze_function(part)
        plan = squeeze_plan(s)
        cc = orient_crosscheck(s)
        agree += int(cc["length"] == plan.length)
        psi = np.linspace(0, 2 * np.pi, 3601)
        fin = apply_plan(s, plan.angles, psi)
        dev = np.abs(fin - plan.final_orientation)
        spread = float(np.minimum(dev, s.period - dev).max())
        ours[part.name] = {**plan.to_dict(), "crosscheck": cc, "collapse_spread_rad": spread}
        table.append([part.name, s.n_steps, round(math.degrees(s.period), 4), plan.length,
                      cc["length"], ", ".join(f"{a:.2f}" for a in plan.to_dict()["plan_deg"])])
    checks.append(Check("non-square rectangle: squeezes needed", float(
        ours["rectangle-2x1"]["length"]), 2.0, 0.0, ours["rectangle-2x1"]["length"] == 2,
        where="Goldberg 1993", note="closed-form check of the code: two squeezes orient a "
                                    "rectangle, one a square"))
    checks.append(Check("square: squeezes needed", float(ours["rectangle-1x1"]["length"]), 1.0,
                        0.0, ours["rectangle-1x1"]["length"] == 1, where="Goldberg 1993",
                        note="closed-form check of the code"))
    checks.append(Check("Goldberg's plan length equals the guaranteed planner's (parts agreeing)",
                        float(agree), float(len(parts)), 0.0, agree == len(parts),
                        where="jostle.planning.plan_guaranteed over knowledge states",
                        note="cross-check by another solver: states = stable relative "
                             "orientations, actions = squeezes at the critical offsets, no sensor"))
    worst = max(v["collapse_spread_rad"] for v in ours.values())
    checks.append(Check("largest spread of final orientations over 3601 starts (rad)", worst, 0.0,
                        1e-9, worst <= 1e-9, where="the squeeze function applied to the plan",
                        note="prediction: every start ends in one orientation mod the period"))
    from jostle.continuous.parts.analysis import rectangle_jaw_tolerance

    jaw = jaw_error_analysis(squeeze_function(builtin_part("rectangle-2x1")),
                             eps_deg=(0.0, 10.0, 20.0, 30.0))
    ours["jaw_error"] = jaw
    gold = math.degrees(rectangle_jaw_tolerance(2.0, 1.0))
    checks.append(Check("rectangle 2x1: largest jaw error with a guaranteed plan (deg)",
                        jaw["eps_star_deg"], gold, 2 * jaw["tol_deg"],
                        abs(jaw["eps_star_deg"] - gold) <= 2 * jaw["tol_deg"],
                        where="π/4 - atan(b/a)",
                        note="closed-form check of the code: the two orientations left by the "
                             "first squeeze are π/2 apart and must both fit the wide step"))
    beyond = [r for r in jaw["rows"] if not r["guaranteed_exists"]]
    checks.append(Check("rectangle 2x1 beyond that error: random-angle squeezes with a pose check "
                        "(certified worst-case expected squeezes, finite)",
                        beyond[0]["randomized_expected_squeezes"] if beyond else math.nan, None,
                        0.0, bool(beyond) and math.isfinite(beyond[0]["randomized_expected_squeezes"]),
                        where="certified engine",
                        note="prediction: randomization recovers what the guaranteed plan loses"))
    for r in jaw["rows"]:
        table.append([f"rectangle-2x1, jaw error ±{r['eps_deg']:g}°", "", "",
                      r["guaranteed_squeezes"], "", f"random + check: "
                      f"{r['randomized_expected_squeezes']:.3f} expected"])
    fig = _fig(ctx, plot_squeeze(squeeze_plan(builtin_part("trapezoid"))), "parts-squeeze")
    return Section(
        id="parts-squeeze",
        title="Sensorless orienting by squeezing",
        claim="Goldberg's and Peshkin's sensorless orienting (thesis §1.4.6): a sequence of "
              "squeezes by frictionless parallel jaws leaves every initial orientation of a "
              "polygonal part in one final orientation, up to symmetry.",
        thesis="prose only (Goldberg, Algorithmica 1993)",
        ours=ours, table=table, checks=checks, figures=[fig],
        model="Width (diameter) function of the hull; the part turns quasi-statically to a local "
              "minimum of its width along the jaws; squeeze function of period T; Goldberg's "
              "shortest plan (widest intervals whose image is narrower than the last); the "
              "discretised problem solved again by jostle's guaranteed planner.",
        command="jostle parts orient trapezoid --json --crosscheck",
        seconds=time.perf_counter() - t0)


def _shake_section(ctx: ReportContext) -> Section:
    from jostle.continuous.parts import ShakeModel, builtin_part, resting_distribution
    from jostle.plotting.parts import plot_time_to_success

    t0 = time.perf_counter()
    model = ShakeModel.from_distribution(resting_distribution(builtin_part("L-shape")))
    target = int(np.argmin(model.probabilities))
    n = 5000 if ctx.quick else 40_000
    res = shake_analysis(model, target, sensor="camera", n_episodes=n, rng=ctx.seed)
    h = res["hard_shake"]
    p = h["probability"]
    se = math.sqrt(1 - p) / p / math.sqrt(h["simulated"]["n_episodes"])
    mix = res["best_mix"]
    none = shake_analysis(model, target, sensor="none", n_episodes=1000, rng=ctx.seed)
    checks = [
        Check("L-shape: expected hard shakes until the rarest pose is sensed (certified engine)",
              h["certified"]["value"], h["closed_form"], 1e-9 * h["closed_form"],
              abs(h["certified"]["value"] - h["closed_form"]) <= 1e-9 * h["closed_form"],
              where="1/p (geometric)", note="closed-form check of the code"),
        Check("L-shape: simulated shake loop (continuous drops) mean", h["simulated"]["mean"],
              h["closed_form"], 4.5 * se, abs(h["simulated"]["mean"] - h["closed_form"]) <= 4.5 * se,
              where="1/p", note=f"prediction: {h['simulated']['n_episodes']} simulated loops, "
                                "tolerance 4.5 standard errors of the geometric law"),
        Check("L-shape: the best tap/shake mix (camera) beats pure shaking from a drop",
              mix["expected_from_drop"], h["closed_form"], 0.0,
              mix["expected_from_drop"] < h["closed_form"],
              where="plan_min_expected", note="prediction: tapping from the neighbours of the "
                                              "target pays (our tap model)"),
        Check("L-shape: simulated best mix from its worst start",
              mix["simulated_from_worst"]["mean"], mix["simulated_from_worst"]["certified"],
              0.1 * mix["simulated_from_worst"]["certified"],
              abs(mix["simulated_from_worst"]["mean"] - mix["simulated_from_worst"]["certified"])
              <= 0.1 * mix["simulated_from_worst"]["certified"], where="certified engine",
              note="prediction: the mix run through the continuous tap mechanics"),
    ]
    fig = _fig(ctx, plot_time_to_success(res), "parts-shake")
    strat = mix["strategy"]
    table: list[list[Any]] = [["pose", "probability", "best action (camera)", "expected steps"]]
    for i in range(model.n_poses):
        key = f"pose{i}"
        table.append([key, round(float(model.probabilities[i]), 6),
                      "target" if i == target else strat[key],
                      0.0 if i == target else round(mix["expected_by_pose"][key], 6)])
    return Section(
        id="parts-shake",
        title="Shaking and tapping a part until it is sensed in the wanted pose",
        claim="Shaking a bin containing a part orients the part in a desired stable state with "
              "some high probability; repeated until sensed, the loop succeeds eventually "
              "(thesis ch. 1 opening and abstract).",
        thesis="prose only",
        ours={"camera": res, "goal_recognition_only": none["best_mix"], "target": target},
        table=table, checks=checks, figures=[fig],
        model="States = stable poses of the L-shape (exact quasi-static resting distribution); a "
              "hard shake redraws the resting distribution; a tap (our model) gives an energy "
              "E ~ Exp(mean = the median barrier) towards either basin end with probability 1/2 "
              "and tips the part into the neighbouring pose when E exceeds that end's barrier "
              "(the rise of the centre of mass). Sensors: camera (pose read exactly) and goal "
              "recognition only (belief planning).",
        command=f"jostle parts shake L-shape --target {target} --sensor camera --json",
        seconds=time.perf_counter() - t0)


def _tilt_section(ctx: ReportContext) -> Section:
    from jostle.continuous.parts import builtin_part
    from jostle.plotting.parts import plot_tilt_storyboard

    t0 = time.perf_counter()
    checks: list[Check] = []
    ours: dict[str, Any] = {}
    table: list[list[Any]] = [["part", "tray", "states", "guaranteed tilts", "plan",
                               "pymunk agreement"]]
    try:
        import pymunk  # noqa: F401

        n_check = 30 if ctx.quick else 300
    except ImportError:
        n_check = 0
    figures = []
    for name, tray in (("trapezoid", (9.0, 7.0)), ("triangle-3-4-5", (10.0, 8.0)),
                       ("rectangle-2x1", (6.0, 4.0)), ("rectangle-1x1", (5.0, 5.0))):
        part = builtin_part(name)
        res = tilt_analysis(part, tray, check_trials=n_check, rng=ctx.seed)
        ours[name] = {k: v for k, v in res.items() if k != "model"}
        chk = res.get("pymunk_check")
        table.append([name, f"{tray[0]:g} x {tray[1]:g}", res["n_states"],
                      res.get("tilts", "none"), " ".join(res.get("plan", [])) or
                      f"random + check: {res['randomized']['expected_tilts']}",
                      f"{chk['agree']}/{chk['n_checked']}" if chk else "-"])
        if chk:
            frac = chk["agree"] / max(chk["n_checked"], 1)
            checks.append(Check(f"{name}: tilt outcomes of pymunk (overdamped) the model allows "
                                "(fraction)", frac, 1.0, 0.05, frac >= 0.95,
                                where="pymunk, damping 1e-3, frictionless walls",
                                note="prediction: the quasi-static transition model, checked "
                                     f"on {chk['n_checked']} random (state, tilt) trials"))
        if name == "trapezoid":
            figures.append(_fig(ctx, plot_tilt_storyboard(res, part), "parts-tilt-storyboard"))
    checks.append(Check("square: tilts to orient it (one axis tilt)", float(
        ours["rectangle-1x1"].get("tilts", math.inf)), 1.0, 0.0,
        ours["rectangle-1x1"].get("tilts") == 1, where="symmetry",
        note="closed-form check of the code: any tilt towards a wall leaves a square flush, "
             "and its four flush orientations are one up to symmetry"))
    checks.append(Check("non-square rectangle: no tilting plan collapses its two orientations",
                        0.0 if not ours["rectangle-2x1"]["guaranteed_exists"] else 1.0, 0.0, 0.0,
                        not ours["rectangle-2x1"]["guaranteed_exists"], where="our model",
                        note="prediction of our frictionless model: a flush rectangle stays "
                             "flush, so 0 and 90 degrees never merge (with friction, Erdmann "
                             "and Mason's tilter can do more)"))
    notes = "" if n_check else "pymunk is not installed (extra 'physics'): no transition check."
    return Section(
        id="parts-tilt",
        title="Tray tilting",
        claim="Erdmann and Mason's tray-tilter orients parts without sensing by tilting the tray "
              "so the part slides to walls and corners (thesis §1.4.6).",
        thesis="prose only (Erdmann & Mason 1988)",
        ours=ours, table=table, checks=checks, figures=figures, notes=notes,
        model="States (contact, world orientation mod the part's symmetry) after the first tilt; "
              "eight tilt directions; a part pressed on a wall settles on the stable edge of the "
              "resting model; in a corner it turns down the corner potential; where it hits first "
              "and ±2 degrees of every settling are the adversary's (ours); sensorless collapsing "
              "by jostle's guaranteed planner; random tilts with a pose check otherwise.",
        command="jostle parts tilt trapezoid --tray 9 7 --check 200",
        seconds=time.perf_counter() - t0)


def build(ctx: ReportContext) -> list[Section]:
    """The parts sections of ``jostle reproduce`` (``ctx.quick``: fewer drops and loops)."""
    out = []
    for fn in (_resting_section, _squeeze_section, _shake_section, _tilt_section):
        with ctx.timed(f"parts: {fn.__name__.strip('_').replace('_', ' ')}"):
            out.append(fn(ctx))
    return out
