"""Report sections of planning (issue 3): figure 1.17, the progress theorem, complexity families.

Every figure is computed by the planners and re-checked by the analysis engine on the induced
model; the thesis's statements live only in :data:`CLAIMS`.  Constructions the thesis text does not
give (the guessing details, the families) are ours and labelled so.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from jostle.analysis import expected_steps
from jostle.induced import induce
from jostle.model.task import Task
from jostle.planning.dispatch import make_plan
from jostle.planning.families import (
    PRIMES,
    combination_lock,
    near_sensorless,
    odometer,
    prime_clocks,
    subset_elimination,
)
from jostle.planning.guaranteed import plan_guaranteed
from jostle.planning.progress import progress_check
from jostle.report.framework import Check, Claim, ReportContext, Section
from jostle.sim import simulate
from jostle.strategy import uniform
from jostle.tasks import keys_in_the_dark, random_walk, three_state

__all__ = ["CLAIMS", "build"]

CLAIMS = {
    "none": Claim("fig1.17/guaranteed-none", "thesis-ch1.txt L1302-1304 (figure 1.17)",
                  "no guaranteed strategy exists from {s1, s2}: the worst-case label of K0 is "
                  "infinite", math.inf),
    "uniform": Claim("fig1.17/uniform", "thesis-ch1.txt L1355-1362 (figure 1.17)",
                     "uniform random choice attains the goal in two expected steps against every "
                     "adversary", 2.0, abs_tol=1e-9),
    "guess": Claim("fig1.17/guess-bound", "thesis-notes.md §3.9 (derived reading of §3.9)",
                   "guess-and-commit with the cover {s1}, {s2}: M = 2, k = 1, E[T] <= M k = 2",
                   2.0, abs_tol=0.0),
    "progress": Claim("fig1.17/progress", "thesis-ch1.txt L177-179; thesis-notes.md §3.6",
                      "expected time <= max label / min expected velocity; on figure 1.17 with "
                      "uniform choice delta = 1/2 and the bound is 2", 2.0, abs_tol=1e-9),
    "walk_bound": Claim("3.4.2/walk-bound", "thesis-notes.md §3.4.2 (derived)",
                        "biased walk n = 10, p = 0.6: label/velocity bound 10/0.2 = 50", 50.0,
                        rel_tol=1e-9),
    "walk_exact": Claim("3.4.2/walk-exact", "thesis-notes.md §3.4.2 (derived)",
                        "biased walk n = 10, p = 0.6: E_10 = 40.17", 40.17, abs_tol=0.005),
    "belief_keys": Claim("keys/bayes-optimal", "thesis-notes.md (keys in the dark, derived)",
                         "keys in the dark, n = 10, k = 3, uniform prior: the Bayes-optimal plan "
                         "needs (n+1)/(k+1) = 11/4 expected tries", 11 / 4, abs_tol=1e-9),
    "belief_noisy": Claim("fig1.17-noisy/bayes-optimal", "ours (derived: V = 1 + V/3)",
                          "figure 1.17 with branches 1/2 and a 2/3-reliable position sensor: the "
                          "Bayes-optimal plan takes 3/2 expected steps", 1.5, abs_tol=1e-9),
    "lock": Claim("3.10/combination-lock", "thesis-notes.md §3.10 (d) (ours)",
                  "combination lock: random play needs 2^(n+1) - 2 expected steps against n for "
                  "the known plan"),
}


def _fig117(ctx: ReportContext) -> Section:
    task = three_state()
    t0 = time.perf_counter()
    g = make_plan(task, "guaranteed")
    gp = plan_guaranteed(task)
    u = make_plan(task, "uniform")
    q = make_plan(task, "guess")
    assert u.figures is not None and q.figures is not None and q.guessing is not None
    checks = [
        CLAIMS["none"].check(gp.bound, name="guaranteed planner: label of K0 = {s1, s2}"),
        Check("certificate: the blocking set {s1,s2} is closed under every action",
              float(gp.verify_certificate()), 1.0, 0.0, gp.verify_certificate(),
              "thesis-notes.md §3.2.4", "checked independently of the planner"),
        CLAIMS["uniform"].check(u.figures.expected_steps_worst,
                                name="uniform: worst-case expected steps (analysis engine)"),
        CLAIMS["uniform"].check(u.figures.expected_steps_best,
                                name="uniform: best-case expected steps (analysis engine)"),
        CLAIMS["guess"].check(q.guessing.bound, name="guessing: M k"),
        CLAIMS["uniform"].check(q.figures.expected_steps_worst,
                                name="guessing: exact worst-case expected steps (analysis engine)"),
    ]
    # from a known state a guaranteed plan exists (thesis-notes.md §3.2.4): label 1, checked on
    # the induced model
    known = {}
    for s in ("s1", "s2"):
        t1 = Task(task.name, task.model, task.goal,
                  np.array([x == s for x in task.state_names]), task.sensor)
        k1 = make_plan(t1, "guaranteed")
        assert k1.figures is not None
        known[s] = {"label": k1.planner_bound, "worst_case_steps": k1.figures.worst_case_steps}
        checks.append(Check(f"guaranteed from {{{s}}}: label = worst case on the induced model = 1",
                            k1.figures.worst_case_steps, 1.0, 0.0,
                            k1.figures.worst_case_steps == 1.0 == k1.planner_bound,
                            "thesis-notes.md §3.2.4 (derived)"))
    # Monte Carlo of the guessing strategy's product model: T is geometric(1/2) under every
    # adversary, so the mean of n runs has sd sqrt(2/n); 4.5 s.e. fail falsely ~7e-6 of the time
    n_ep = 20_000 if ctx.quick else 100_000
    assert q.induced is not None
    sim = simulate(q.induced, n_episodes=n_ep, horizon=10_000, rng=ctx.seed)
    tol = 4.5 * float(np.sqrt(2.0 / n_ep))
    checks.append(Check("guessing: Monte Carlo mean steps on the product model (worst adversary)",
                        sim.mean, 2.0, tol, abs(sim.mean - 2.0) <= tol, "simulation",
                        f"{n_ep} episodes, seed {ctx.seed}, 4.5 s.e., false-failure rate ~7e-6"))
    ours: dict[str, Any] = {
        "known_start": known, "guess_monte_carlo_mean": sim.mean,
        "guaranteed": {"exists": g.exists, "label_K0": gp.bound,
                       "blocking": [list(b) for b in gp.blocking]},
        "uniform": u.figures.to_dict(),
        "guess": {**q.figures.to_dict(), "M": q.guessing.M, "k": q.guessing.k,
                  "bound_Mk": q.guessing.bound},
    }
    table: list[list[Any]] = [["strategy", "exists", "worst-case steps", "E[steps] worst", "E[steps] best",
              "95th pct"],
             ["guaranteed", "no", "inf", "inf", "inf", "inf"],
             ["uniform", "yes", u.figures.worst_case_steps, u.figures.expected_steps_worst,
              u.figures.expected_steps_best, u.figures.p95_worst],
             ["guess (M k = 2)", "yes", q.figures.worst_case_steps, q.figures.expected_steps_worst,
              q.figures.expected_steps_best, q.figures.p95_worst]]
    return Section(
        id="planning-fig1.17", title="Figure 1.17: no guaranteed strategy, randomization succeeds",
        claim="From K0 = {s1, s2} no guaranteed strategy exists; choosing A1 or A2 at random "
              "reaches the goal in 2 expected steps whatever the adversary does.",
        thesis="guaranteed: none; uniform: 2 expected steps", ours=ours,
        model="jostle.tasks.three_state() (goal recognition only); guaranteed planning by "
              "backchaining over knowledge states; guessing with singleton covers (ours, §3.9).",
        command="jostle plan three-state --strategy guaranteed|uniform|guess --json",
        checks=checks, table=table, seconds=time.perf_counter() - t0,
        notes="The guessing strategy's details (singleton cover, re-guess on inconsistency) are "
              "our reconstruction of §3.9.")


def _progress(ctx: ReportContext) -> Section:
    t0 = time.perf_counter()
    task = three_state()
    c = progress_check(task, uniform(task))
    walk = random_walk(10, "0.6")
    w = progress_check(walk, uniform(walk))
    e10 = float(expected_steps(induce(walk, uniform(walk))).value_of("10"))
    checks = [
        Check("figure 1.17: min expected velocity delta", c.min_velocity, 0.5, 1e-12,
              abs(c.min_velocity - 0.5) <= 1e-12, "thesis-notes.md §3.6 (derived)"),
        CLAIMS["progress"].check(c.bound, name="figure 1.17: bound max label / delta"),
        Check("figure 1.17: exact expected time <= bound", c.expected_worst, c.bound, 0.0,
              c.expected_worst <= c.bound + 1e-9, "thesis-ch1.txt L177-179"),
        CLAIMS["walk_bound"].check(w.bound, name="walk n=10, p=0.6: bound 10 / delta"),
        CLAIMS["walk_exact"].check(e10, name="walk n=10, p=0.6: exact E_10 (analysis engine)"),
        Check("walk: exact expected time <= bound", w.expected_worst, w.bound, 0.0,
              w.expected_worst <= w.bound + 1e-9, "thesis-ch1.txt L177-179"),
    ]
    table: list[list[Any]] = [["task", "min velocity", "max label / velocity", "exact E[T] (worst)"],
             ["three-state, uniform", c.min_velocity, c.bound, c.expected_worst],
             ["walk n=10 p=0.6, step", w.min_velocity, w.bound, w.expected_worst]]
    return Section(
        id="planning-progress", title="The expected-progress theorem (§3.5-§3.6)",
        claim="Expected time to the goal is at most the maximum progress label over the minimum "
              "expected velocity.",
        thesis="figure 1.17: delta = 1/2, bound 2 (derived in the notes)",
        ours={"three_state": c.to_dict(), "walk_n10_p0.6": w.to_dict()},
        model="labels: distance to the goal of a nominal plan without uncertainty (ours); the "
              "velocity is the worst-case one-step expected decrease on the induced model.",
        command="python -c \"import jostle.tasks as T; from jostle.strategy import uniform; "
                "from jostle.planning.progress import progress_check as p; "
                "t=T.three_state(); print(p(t, uniform(t)).to_dict())\"",
        checks=checks, table=table, seconds=time.perf_counter() - t0)


def _families(ctx: ReportContext) -> Section:
    from jostle.plotting import new_axes, save_figure

    t0 = time.perf_counter()
    lock_n = list(range(1, 9 if ctx.quick else 13))
    ns_n = list(range(2, 9 if ctx.quick else 13))
    guess_n = list(range(2, 6 if ctx.quick else 8))
    checks: list[Check] = []
    lock_rows = []
    lock_u, lock_g = [], []
    for n in lock_n:
        t = combination_lock(n)
        gp = make_plan(t, "guaranteed")
        up = make_plan(t, "uniform")
        assert gp.figures is not None and up.figures is not None
        lock_u.append(up.figures.expected_steps_worst)
        lock_g.append(gp.figures.worst_case_steps)
        lock_rows.append([f"lock n={n}", gp.figures.worst_case_steps, up.figures.expected_steps_worst])
        closed = float(2 ** (n + 1) - 2)
        checks.append(Check(f"combination lock n={n}: uniform E = 2^(n+1) - 2", lock_u[-1], closed,
                            1e-9 * closed, abs(lock_u[-1] - closed) <= 1e-9 * closed,
                            CLAIMS["lock"].where))
        checks.append(Check(f"combination lock n={n}: guaranteed = n", lock_g[-1], float(n), 0.0,
                            lock_g[-1] == n, CLAIMS["lock"].where))
    ns_rows = []
    ns_g, ns_k, ns_u, ns_q, ns_mk, ns_mg = [], [], [], [], [], []
    for n in ns_n:
        t = near_sensorless(n)
        gp0 = plan_guaranteed(t)
        gp = make_plan(t, "guaranteed")
        up = make_plan(t, "uniform")
        assert gp.figures is not None and up.figures is not None
        ns_g.append(gp.figures.worst_case_steps)
        ns_k.append(int((~gp0.graph.post_goal).sum()))
        ns_u.append(up.figures.expected_steps_worst)
        checks.append(Check(f"near-sensorless n={n}: planner label = worst case on induced model",
                            gp.figures.worst_case_steps, gp.planner_bound, 0.0,
                            gp.figures.worst_case_steps == gp.planner_bound, "design §1.7"))
        row: list[Any] = [f"near-sensorless n={n}", gp.figures.worst_case_steps, ns_k[-1],
                          up.figures.expected_steps_worst]
        if n in guess_n:
            qp = make_plan(t, "guess")
            assert qp.figures is not None and qp.guessing is not None
            ns_q.append(qp.figures.expected_steps_worst)
            ns_mk.append(qp.guessing.bound)
            checks.append(Check(f"near-sensorless n={n}: guessing E <= M k",
                                qp.figures.expected_steps_worst, qp.guessing.bound, 0.0,
                                qp.figures.expected_steps_worst <= qp.guessing.bound + 1e-9,
                                "thesis-notes.md §3.9"))
            mg = make_plan(t, "multiguess")
            assert mg.figures is not None
            ns_mg.append(mg.figures.expected_steps_worst)
            checks.extend(_multi_checks(f"near-sensorless n={n}", gp, qp, mg))
            row += [qp.figures.expected_steps_worst, qp.guessing.bound,
                    mg.figures.expected_steps_worst, mg.planner_bound]
        else:
            row += ["", "", "", ""]
        ns_rows.append(row)
    clock_m = list(range(1, 5 if ctx.quick else 6))
    clock_rows = []
    ck_g, ck_q, ck_mk, ck_u, ck_mg, ck_mgb = [], [], [], [], [], []
    for mm in clock_m:
        t = prime_clocks(mm)
        gp = make_plan(t, "guaranteed")
        qp = make_plan(t, "guess")
        up = make_plan(t, "uniform")
        mg = make_plan(t, "multiguess")
        assert gp.figures is not None and qp.figures is not None and qp.guessing is not None
        assert up.figures is not None and mg.figures is not None
        prim = float(math.prod(PRIMES[:mm]))
        ck_mg.append(mg.figures.expected_steps_worst)
        ck_mgb.append(mg.planner_bound)
        checks.extend(_multi_checks(f"prime clocks m={mm}", gp, qp, mg))
        ck_g.append(gp.figures.worst_case_steps)
        ck_q.append(qp.figures.expected_steps_worst)
        ck_mk.append(qp.guessing.bound)
        ck_u.append(up.figures.expected_steps_worst)
        checks.append(Check(f"prime clocks m={mm}: guaranteed = p_1...p_m (worst case on the "
                            "induced model)", ck_g[-1], prim, 0.0, ck_g[-1] == prim,
                            "families.prime_clocks (ours, derived)"))
        checks.append(Check(f"prime clocks m={mm}: guessing E <= M k", ck_q[-1], ck_mk[-1], 0.0,
                            ck_q[-1] <= ck_mk[-1] + 1e-9, "thesis-notes.md §3.9"))
        clock_rows.append([f"prime clocks m={mm} ({t.n_states} states)", ck_g[-1], "", ck_u[-1],
                           ck_q[-1], ck_mk[-1], ck_mg[-1], ck_mgb[-1]])
    se_n = list(range(1, 9 if ctx.quick else 13))
    se_k, se_g, se_u = [], [], []
    extra_rows: list[list[Any]] = []
    for n in se_n:
        t = subset_elimination(n)
        gp0 = plan_guaranteed(t)
        gp = make_plan(t, "guaranteed")
        up = make_plan(t, "uniform")
        assert gp.figures is not None and up.figures is not None
        se_k.append(int((~gp0.graph.post_goal).sum()))
        se_g.append(gp.figures.worst_case_steps)
        se_u.append(up.figures.expected_steps_worst)
        checks.append(Check(f"subset elimination n={n}: backchaining labels 2^n - 1 non-goal "
                            "knowledge states", float(se_k[-1]), float(2 ** n - 1), 0.0,
                            se_k[-1] == 2 ** n - 1, "families.subset_elimination (ours, derived)"))
        checks.append(Check(f"subset elimination n={n}: guaranteed = n (induced model)",
                            se_g[-1], float(n), 0.0, se_g[-1] == n == gp.planner_bound,
                            "families.subset_elimination (ours, derived)"))
        extra_rows.append([f"subset elimination n={n}", se_g[-1], se_k[-1], se_u[-1], "", "",
                           "", ""])
    od_d = list(range(1, 4 if ctx.quick else 5))
    od_g, od_q, od_mg, od_k = [], [], [], []
    for d in od_d:
        t = odometer(d)
        gp0 = plan_guaranteed(t)
        gp = make_plan(t, "guaranteed")
        qp = make_plan(t, "guess")
        mg = make_plan(t, "multiguess")
        assert gp.figures is not None and qp.figures is not None and mg.figures is not None
        assert qp.guessing is not None
        closed = float(2 + (2 ** (d - 1) - 1) * 3)
        od_g.append(gp.figures.worst_case_steps)
        od_q.append(qp.figures.expected_steps_worst)
        od_mg.append(mg.figures.expected_steps_worst)
        od_k.append(int((~gp0.graph.post_goal).sum()))
        checks.append(Check(f"odometer d={d} (base 2): guaranteed = 2 + 3 (2^(d-1) - 1) on the "
                            "induced model", od_g[-1], closed, 0.0,
                            od_g[-1] == closed == gp.planner_bound,
                            "families.odometer (ours, derived)"))
        checks.extend(_multi_checks(f"odometer d={d}", gp, qp, mg))
        extra_rows.append([f"odometer d={d} ({t.n_states} states)", od_g[-1], od_k[-1], "",
                           od_q[-1], qp.guessing.bound, od_mg[-1], mg.planner_bound])
    fig, ax = new_axes(figsize=(19.0, 4.0))
    ax.remove()
    a1 = fig.add_subplot(1, 4, 1)
    a2 = fig.add_subplot(1, 4, 2)
    a3 = fig.add_subplot(1, 4, 3)
    a4 = fig.add_subplot(1, 4, 4)
    a4.semilogy(se_n, se_k, "k:", label="subset elim.: knowledge states labelled")
    a4.semilogy(se_n, se_g, "s-", label="subset elim.: guaranteed worst case")
    a4.semilogy(od_d, od_g, "D-", label="odometer: guaranteed worst case")
    a4.semilogy(od_d, od_mg, "x-", label="odometer: multi-guess E[T] worst")
    a4.semilogy(od_d, od_k, "k--", label="odometer: knowledge states labelled")
    a4.set_xlabel("n (doors) / d (odometer digits)")
    a4.set_title("backchaining size and counting (ours)")
    a4.legend(fontsize=7)
    a3.semilogy(clock_m, ck_mg, "x-", label="multi-guess table, E[T] worst")
    a3.semilogy(clock_m, ck_g, "s-", label="guaranteed worst case")
    a3.semilogy(clock_m, ck_u, "o-", label="uniform random, E[T] worst")
    a3.semilogy(clock_m, ck_q, "^-", label="guess-and-commit, E[T] worst")
    a3.semilogy(clock_m, ck_mk, "v--", label="guessing bound M k")
    a3.set_xlabel("m (clocks of prime periods)")
    a3.set_title("prime clocks (ours): guessing is polynomial")
    a3.legend(fontsize=7)
    a1.semilogy(lock_n, lock_u, "o-", label="uniform random, E[T] worst")
    a1.semilogy(lock_n, lock_g, "s-", label="guaranteed (known plan)")
    a1.set_xlabel("n (digits)")
    a1.set_ylabel("robot steps")
    a1.set_title("combination lock (ours): randomization cannot help")
    a1.legend()
    a2.semilogy(ns_n, ns_g, "s-", label="guaranteed worst case")
    a2.semilogy(ns_n, ns_u, "o-", label="uniform random, E[T] worst")
    a2.semilogy(guess_n[:len(ns_q)], ns_q, "^-", label="guess-and-commit, E[T] worst")
    a2.semilogy(guess_n[:len(ns_mk)], ns_mk, "v--", label="guessing bound M k")
    a2.semilogy(guess_n[:len(ns_mg)], ns_mg, "x-", label="multi-guess table, E[T] worst")
    a2.semilogy(ns_n, ns_k, "k:", label="knowledge states explored")
    a2.set_xlabel("n (states)")
    a2.set_title("near-sensorless family (ours)")
    a2.legend(fontsize=7)
    path = ctx.figure_path("planning-families")
    save_figure(fig, path)
    table: list[list[Any]] = [["task", "guaranteed worst case", "knowledge states", "uniform E[T]",
              "guess E[T]", "M k", "multi-guess E[T]", "multi-guess bound"],
             *([r[0], r[1], "", r[2], "", "", "", ""] for r in lock_rows),
             *ns_rows, *clock_rows, *extra_rows]
    return Section(
        id="planning-families", title="Complexity families (§3.13; constructions ours)",
        claim="In some near-sensorless tasks randomizing turns exponential completion time into "
              "polynomial time (prime clocks: guaranteed p_1...p_m, guessing polynomial); in "
              "others it cannot help (the combination lock: random play 2^(n+1) - 2 against "
              "n); guaranteed planning explores up to 2^n knowledge states.",
        thesis="exponential -> polynomial in some tasks, no help in others (CMU-ALG abstract, "
               "thesis-notes.md §3.13); combination lock 2^(n+1) - 2 vs n (§3.10 (d), ours)",
        ours={"combination_lock": {"n": lock_n, "uniform": lock_u, "guaranteed": lock_g},
              "near_sensorless": {"n": ns_n, "guaranteed": ns_g, "knowledge_states": ns_k,
                                  "uniform": ns_u, "guess_n": guess_n[:len(ns_q)], "guess": ns_q,
                                  "guess_bound_Mk": ns_mk},
              "prime_clocks": {"m": clock_m, "guaranteed": ck_g, "uniform": ck_u, "guess": ck_q,
                               "guess_bound_Mk": ck_mk, "multiguess": ck_mg,
                               "multiguess_bound": ck_mgb},
              "subset_elimination": {"n": se_n, "knowledge_states": se_k, "guaranteed": se_g,
                                     "uniform": se_u},
              "odometer_base2": {"d": od_d, "guaranteed": od_g, "guess": od_q,
                                 "multiguess": od_mg, "knowledge_states": od_k}},
        model="jostle.planning.families.combination_lock(n), near_sensorless(n), "
              "prime_clocks(m), subset_elimination(n), odometer(d) (all ours); multi-guess: "
              "the augmented table of §3.11 as we reconstruct it (guarantee or guess, whichever "
              "has the smaller bound)",
        command="jostle plan combination-lock-8 --strategy uniform --json; "
                "jostle plan near-sensorless-8 --strategy guaranteed --json; "
                "jostle compare prime-clocks-4 --strategies guaranteed,guess,uniform",
        checks=checks, figures=[ctx.rel(path)], table=table, seconds=time.perf_counter() - t0,
        notes="The thesis's own constructions for §3.13.3-§3.13.6 were not found; all families "
              "are ours.  The multi-guess table starts from the best of four candidate tables "
              "(two chosen by bounds, all-guarantee, all-guess) by certified exact evaluation and "
              "flips guarantee/guess at single decision points while the exact figure improves "
              "(ours), so it is never worse than the guaranteed plan or plain guessing; its "
              "reported bound is the table's own max(L_g, M k).")


def _multi_checks(name: str, gp: Any, qp: Any, mg: Any) -> list[Check]:
    """Multi-guess vs guaranteed and guess: its bound holds and it is never worse than either."""
    g_val = gp.figures.worst_case_steps if gp.figures is not None else math.inf
    e = mg.figures.expected_steps_worst
    either = min(g_val, qp.figures.expected_steps_worst)
    sel = mg.guessing.selection if mg.guessing is not None else None
    return [
        Check(f"{name}: multi-guess E[T] <= its bound max(L_g, M k)", e, mg.planner_bound, 0.0,
              e <= mg.planner_bound + 1e-9, "plan_guessing (§3.11, ours, derived)"),
        Check(f"{name}: multi-guess E[T] <= min(guaranteed, guess E[T])", e, either, 0.0,
              e <= either + 1e-9, "issue 3 (§3.11); table chosen by exact evaluation (ours)",
              "" if sel is None else f"{sel['n_evaluations']} exact evaluations, "
              f"{len(sel['flipped'])} flip(s), stopped at {sel['stopped']}"),
    ]


def _select(ctx: ReportContext) -> Section:
    from jostle.planning.select import select_cover

    t0 = time.perf_counter()
    tasks = [three_state(), *(prime_clocks(m) for m in range(2, 5 if ctx.quick else 6)),
             *(near_sensorless(n) for n in (4, 6)),
             keys_in_the_dark(4, 2, variant="arrangements")]
    checks: list[Check] = []
    rows: list[list[Any]] = []
    ours: dict[str, Any] = {}
    for t in tasks:
        sc = select_cover(t)
        q = make_plan(t, "guess")
        assert q.figures is not None
        u, mu, ml, bb = (sc.uniform_singletons, sc.maximal_uniform, sc.maximal_lp,
                         sc.best_budget)
        checks.append(Check(f"{t.name}: SELECT LP coverage >= uniform coverage (maximal sets)",
                            ml.coverage, mu.coverage, 0.0, ml.coverage >= mu.coverage - 1e-9,
                            "thesis-notes.md §4.2.1 (LP optimality)"))
        checks.append(Check(f"{t.name}: uniform singleton cover bound = the guessing planner's "
                            "M k at K0 or below", u.bound, q.planner_bound, 0.0,
                            u.bound <= q.planner_bound + 1e-9, "thesis-notes.md §3.9"))
        for kind, ex in sc.executed.items():
            checks.append(Check(f"{t.name}: cover {kind!r} run as a strategy: exact E[T] <= its "
                                "bound k tau", ex.expected_steps_worst, ex.bound, 0.0,
                                ex.expected_steps_worst <= ex.bound + 1e-9,
                                "plan_cover_guessing (ours, derived)"))
        lb = sc.executed.get("lp-budget")
        rows.append([t.name, sc.n_guaranteed_sets, u.bound, len(ml.sets), 1.0 / ml.coverage,
                     ml.bound, sc.budget, 1.0 / bb.coverage, bb.bound,
                     q.figures.expected_steps_worst,
                     "" if lb is None else lb.expected_steps_worst,
                     "" if lb is None else lb.bound])
        ours[t.name] = {**sc.to_dict(), "guess_exact_worst": q.figures.expected_steps_worst}
    fig = select_cover(three_state())
    checks.insert(0, CLAIMS["guess"].check(fig.maximal_lp.bound,
                                           name="figure 1.17: SELECT cover {s1},{s2}: k tau* "
                                                "(LP value 1/2)"))
    table: list[list[Any]] = [["task", "guaranteed subsets", "M k (uniform singletons)",
                               "maximal sets", "tau*", "k tau* (maximal, LP)", "budget h",
                               "tau*_h", "h tau*_h (best budget)", "guess E[T] exact",
                               "budget cover run: E[T] exact", "its bound k tau"], *rows]
    return Section(
        id="planning-select", title="Guessing covers by maximal guaranteed sets: the SELECT LP "
                                    "(§4.2.1; construction ours)",
        claim="SELECT guesses among sets with guaranteed plans with probabilities maximising the "
              "least chance of a right guess; the LP value is 1/tau*, the fractional covering "
              "number, and the expected time is at most k tau*.",
        thesis="figure 1.17: cover {s1}, {s2}, M = 2, k = 1, bound 2 (thesis-notes.md §3.9)",
        ours=ours,
        model="jostle.planning.select.select_cover: every subset of K0 planned at once; the "
              "maximal guaranteed sets with scipy.optimize.linprog weights; the plan-length "
              "budget sweep (maximal sets with label <= h, bound h tau*_h) is ours.",
        command="python -c \"import jostle.planning.families as F; from "
                "jostle.planning.select import select_cover; "
                "print(select_cover(F.prime_clocks(4)).to_dict())\"",
        checks=checks, table=table, seconds=time.perf_counter() - t0,
        notes="Where K0 itself has a guaranteed plan it is the only maximal set (tau* = 1) and "
              "SELECT degenerates to the guaranteed plan (prime clocks: the exponential one); "
              "the budget sweep recovers covers that beat uniform singletons (prime clocks m=4: "
              "21 against 28).  The bounds are for one guessing round at K0 under repeated "
              "reachability.  Run as strategies (ours: covers of every reachable non-goal state, "
              "since a failed trial can leave K0, e.g. the whole clock set), each cover's exact "
              "figure is the analysis engine's and its bound is k tau over the decision points; "
              "covers are run where at most 20 states are reachable (prime clocks m = 5 runs "
              "singletons only).")


def _belief(ctx: ReportContext) -> Section:
    from jostle.analysis.distribution import time_to_success
    from jostle.planning.belief import plan_belief
    from jostle.tasks import noisy_three_state

    t0 = time.perf_counter()
    n, k = 10, 3
    keys = plan_belief(keys_in_the_dark(n, k, variant="arrangements"))
    noisy = plan_belief(noisy_three_state())
    nt = noisy_three_state()
    u_noisy = float(expected_steps(induce(nt, uniform(nt))).values[nt.start].max())
    assert keys.figures is not None and noisy.figures is not None and noisy.induced is not None
    checks = [
        CLAIMS["belief_keys"].check(keys.value, name=f"keys n={n}, k={k}: belief-MDP optimum "
                                    "(uniform prior)", role="derivation",
                                    note="the planner finds trying without replacement on its "
                                    "own, from the placements: the derivation of (n+1)/(k+1)"),
        Check("keys: prior-weighted expectation of the strategy (analysis engine) = belief value",
              keys.prior_expected, keys.value, 1e-9, abs(keys.prior_expected - keys.value) <= 1e-9,
              "consistency"),
        Check(f"keys: worst start of the Bayes plan = n - k + 1 = {n - k + 1} (thesis: fixed order)",
              keys.figures.expected_steps_worst, n - k + 1, 1e-9,
              abs(keys.figures.expected_steps_worst - (n - k + 1)) <= 1e-9,
              "thesis-ch1.txt (keys in the dark)"),
        CLAIMS["belief_noisy"].check(noisy.value, name="noisy-sensor figure 1.17: belief-MDP optimum"),
        Check("noisy-sensor figure 1.17: the same task without using the sensor (uniform) takes 2",
              u_noisy, 2.0, 1e-9, abs(u_noisy - 2.0) <= 1e-9, "figure 1.17 (analysis engine)"),
    ]
    # Monte Carlo of the Bayes plan on its product model, start drawn from the prior; the
    # tolerance is 4.5 standard errors from the analysis engine's own variance per start
    ind = noisy.induced
    n_ep = 20_000 if ctx.quick else 100_000
    rng = np.random.default_rng(ctx.seed)
    st = np.flatnonzero(ind.start)
    w = noisy.graph.prior[ind.product_state[st]]
    counts = rng.multinomial(n_ep, w / w.sum())
    total, var = 0.0, 0.0
    for s_idx, c in zip(st, counts, strict=True):
        if c == 0:
            continue
        name = ind.state_names[s_idx]
        r = simulate(ind, n_episodes=int(c), horizon=10_000, start=name, rng=rng)
        total += float(r.steps.sum())
        var += c * time_to_success(ind, start=name).variance
    mean = total / n_ep
    tol = 4.5 * float(np.sqrt(var)) / n_ep
    checks.append(Check("noisy-sensor figure 1.17: Monte Carlo mean of the Bayes plan (start ~ prior)",
                        mean, noisy.value, tol, abs(mean - noisy.value) <= tol, "simulation",
                        f"{n_ep} episodes, seed {ctx.seed}, 4.5 s.e. from the exact variances"))
    kt = keys_in_the_dark(n, k, variant="arrangements")
    u_keys = float(expected_steps(induce(kt, uniform(kt))).values[kt.start].max())
    table: list[list[Any]] = [
        ["task", "beliefs", "Bayes optimum (prior)", "prior-weighted E (engine)",
         "E worst start", "worst case", "uniform E worst"],
        [f"keys n={n} k={k}", keys.n_beliefs, keys.value, keys.prior_expected,
         keys.figures.expected_steps_worst, keys.figures.worst_case_steps, u_keys],
        ["figure 1.17, noisy sensor", noisy.n_beliefs, noisy.value, noisy.prior_expected,
         noisy.figures.expected_steps_worst, noisy.figures.worst_case_steps, u_noisy]]
    return Section(
        id="planning-belief", title="Bayes-optimal plans over beliefs (probabilistic knowledge states)",
        claim="With probabilistic actions and sensing, the least expected time from a prior is a "
              "dynamic programme over beliefs (a POMDP); on keys in the dark under the uniform "
              "prior it tries keys without replacement, (n+1)/(k+1) tries, while its worst start "
              "needs n-k+1.",
        thesis="keys: (n+1)/(k+1) without replacement (derived in the notes), n-k+1 in the worst "
               "case; the noisy-sensor task is ours",
        ours={"keys": keys.to_dict(limit=50), "noisy_three_state": noisy.to_dict(),
              "noisy_uniform_worst": u_noisy, "noisy_monte_carlo_mean": mean},
        model="jostle.planning.belief.plan_belief: the beliefs reachable from the uniform prior on "
              "K0, the belief MDP solved by the SSP planner, the optimal policy run as a "
              "finite-memory strategy over beliefs and evaluated by the analysis engine (ours).",
        command="jostle plan keys-10-3 --strategy belief --json; "
                "jostle plan three-state-noisy-sensor --strategy belief",
        checks=checks, table=table, seconds=time.perf_counter() - t0,
        notes="Uniform random action on keys (arrangements) is with replacement among the untried "
              "and tried keys alike.  The prior is ours (the thesis's start is a set); the "
              "engine's worst-start figure is reported beside the prior-weighted one.  Belief "
              "sets are infinite for many tasks (repeated noisy readings); plan_belief then "
              "raises StateLimitError.")


def build(ctx: ReportContext) -> list[Section]:
    """The planning sections of ``jostle reproduce``."""
    return [_fig117(ctx), _progress(ctx), _families(ctx), _select(ctx), _belief(ctx)]
