"""``jostle plan TASK --strategy ...`` and ``jostle compare TASK`` (issue 3).

TASK is a task file (``.toml``/``.json``) or a built-in name: ``three-state``,
``three-state-probabilistic``, ``near-sensorless-N``, ``combination-lock-N``, ``prime-clocks-M``,
``subset-elimination-N``, ``odometer-D`` (base 2).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from jostle.commands._common import OK, emit_json, format_table, info
from jostle.errors import ParameterError

if TYPE_CHECKING:
    from jostle.planning.plan import PlanRow

__all__ = ["BUILTIN_TASKS", "compare_plans", "register", "resolve_task", "strategy_dot"]

#: Built-in task names accepted in place of a task file (N: the family size).
BUILTIN_TASKS = ("three-state", "three-state-probabilistic", "three-state-noisy-sensor",
                 "keys-N-K", "near-sensorless-N",
                 "combination-lock-N", "prime-clocks-M", "subset-elimination-N", "odometer-D")


def resolve_task(spec: str, args: argparse.Namespace | None = None) -> Any:
    """Load a task file, or build a built-in task by name (see :data:`BUILTIN_TASKS`).

    A model file (``.drn``, ``.tra``) is read with ``args.goal`` and ``args.choices``.
    """
    import jostle.tasks
    from jostle.commands._model_files import is_model_file, load_model_task
    from jostle.planning import families

    if is_model_file(spec):
        return load_model_task(spec, args if args is not None else argparse.Namespace())[0]

    if spec == "three-state":
        return jostle.tasks.three_state()
    if spec == "three-state-probabilistic":
        return jostle.tasks.three_state(probabilistic=True)
    if spec == "three-state-noisy-sensor":
        return jostle.tasks.noisy_three_state()
    mk = re.fullmatch(r"keys-(\d+)-(\d+)", spec)
    if mk:  # keys in the dark, every arrangement of the k good keys possible (K0 = all of them)
        return jostle.tasks.keys_in_the_dark(int(mk.group(1)), int(mk.group(2)), variant="arrangements")
    m = re.fullmatch(
        r"(near-sensorless|combination-lock|prime-clocks|subset-elimination|odometer)-(\d+)", spec)
    if m:
        n = int(m.group(2))
        build = {"near-sensorless": families.near_sensorless,
                 "combination-lock": families.combination_lock,
                 "prime-clocks": families.prime_clocks,
                 "subset-elimination": families.subset_elimination,
                 "odometer": families.odometer}[m.group(1)]
        return build(n)
    p = Path(spec)
    if p.suffix.lower() in (".toml", ".json"):
        from jostle.io.files import load_task

        return load_task(p)
    raise ParameterError(
        f"TASK={spec!r}: expected a .toml/.json task file, a .drn/.tra model file, or one of "
        f"{list(BUILTIN_TASKS)}")


def register(sub: Any) -> None:
    """Add the ``plan`` and ``compare`` subcommands to ``sub``."""
    from jostle.commands._model_files import add_model_arguments
    from jostle.planning.dispatch import PLAN_KINDS

    p = sub.add_parser("plan", help="find a strategy for a task (guaranteed or randomized)",
                       description="Plan in the space of knowledge states (thesis ch. 2-3): the "
                       "guaranteed strategy with its worst-case bound (or a certificate that none "
                       "exists), the optimal perfect-information strategy (least worst-case "
                       "expected steps), guess-and-commit (§3.9), multi-guess (§3.11), the "
                       "sense-and-progress feedback "
                       "loop (§3.12.3), SELECT covers (§4.2.1), the Bayes-optimal plan over "
                       "beliefs, or random action (uniform or --weights).  Every figure "
                       "printed is the analysis engine's, computed on the induced model.")
    p.add_argument("task", metavar="TASK",
                   help="task file (.toml/.json), model file (.drn/.tra, with --goal) or "
                   + ", ".join(BUILTIN_TASKS))
    add_model_arguments(p)
    p.add_argument("--strategy", choices=PLAN_KINDS, default="guaranteed")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.add_argument("--max-states", type=int, default=2_000_000,
                   help="limit on knowledge / product states (default 2e6)")
    p.add_argument("--limit", type=int, default=50, help="table rows printed (text output)")
    p.add_argument("--weights", metavar="A=W,...", default=None,
                   help="--strategy uniform: weighted random action selection, e.g. A1=3,A2=1 "
                        "(weights may be fractions such as 1/3)")
    p.add_argument("--dot", metavar="FILE", default=None,
                   help="draw the strategy as a Graphviz DOT graph (FILE.svg too when graphviz's "
                        "dot is installed)")
    p.set_defaults(func=_plan)

    c = sub.add_parser("compare", help="guaranteed vs randomized strategies side by side",
                       description="Plan TASK with every strategy kind and print the analysis "
                       "engine's figures side by side: worst-case bound, expected steps against "
                       "the worst and best adversary, 95th percentile of the time to success.")
    c.add_argument("task", metavar="TASK",
                   help="task file (.toml/.json), model file (.drn/.tra, with --goal) or "
                   + ", ".join(BUILTIN_TASKS))
    add_model_arguments(c)
    c.add_argument("--strategies", default=",".join(PLAN_KINDS),
                   help="comma-separated kinds (default all)")
    c.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    c.add_argument("--figure", metavar="FILE", default=None, help="bar chart (PNG)")
    c.add_argument("--max-states", type=int, default=2_000_000)
    c.set_defaults(func=_compare)


def strategy_dot(plan: Any, *, max_nodes: int = 400) -> str:
    """DOT text of a plan's strategy: modes (knowledge states) or states, and what is done.

    A finite-memory strategy is drawn as its mode graph (edge ``reading / action [weight]`` from a
    mode to the next mode); a stationary one as the task states with the actions taken there and
    their possible successors.
    """
    from jostle.strategy.finite import FiniteMemoryStrategy

    task = plan.task
    acts = task.action_names

    def q(x: str) -> str:
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'

    lines = [f"digraph {q(task.name + ' ' + plan.kind)} {{", "  rankdir=LR;",
             "  node [shape=box, fontsize=10]; edge [fontsize=9];"]
    st = plan.strategy
    if st is None:
        lines.append(f"  none [label={q('no ' + plan.kind + ' strategy')}];")
        for b in plan.blocking[:max_nodes]:
            lines.append(f"  {q('{' + ','.join(b) + '}')} [color=red];")
        lines.append("}")
        return "\n".join(lines) + "\n"
    if isinstance(st, FiniteMemoryStrategy):
        if st.n_modes > max_nodes:
            raise ParameterError(f"--dot: the strategy has {st.n_modes} modes; at most "
                                 f"{max_nodes} are drawn")
        infos = (task.sensor.readings if st.information == "reading" else task.state_names)
        coo = st.table.tocoo()
        for m in range(st.n_modes):
            lines.append(f"  m{m} [label={q(st.mode_label(m))}"
                         + (", style=bold" if m == st.initial_mode else "") + "];")
        for r, c, w in zip(coo.row, coo.col, coo.data):
            m, i = divmod(int(r), st.n_info)
            a, m2 = divmod(int(c), st.n_modes)
            lab = f"{infos[i]} / {acts[a]}" + ("" if w == 1.0 else f" [{w:.3g}]")
            lines.append(f"  m{m} -> m{m2} [label={q(lab)}];")
    else:
        m = task.model
        names = task.state_names
        if task.n_states > max_nodes:
            raise ParameterError(f"--dot: the task has {task.n_states} states; at most "
                                 f"{max_nodes} are drawn")
        for x in range(task.n_states):
            shape = ", shape=doublecircle" if task.goal[x] else ""
            lines.append(f"  s{x} [label={q(names[x])}{shape}];")
        coo = st.table.tocoo()
        for i, a, w in zip(coo.row, coo.col, coo.data):
            xs = [int(i)] if st.information == "state" else [
                int(x) for x in range(task.n_states) if task.sensor.support[[x], :].toarray()[0, i]
                and not task.goal[x]]
            for x in xs:
                try:
                    p = m.pair_index(x, int(a))
                except KeyError:
                    continue
                succ = sorted({int(y) for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1]))
                               for y in m.row_entries(r)[0]})
                lab = acts[int(a)] + ("" if w == 1.0 else f" [{w:.3g}]")
                for y in succ:
                    lines.append(f"  s{x} -> s{y} [label={q(lab)}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _write_dot(plan: Any, path: str) -> None:
    import shutil
    import subprocess

    from jostle._atomic import atomic_write_text

    text = strategy_dot(plan)
    atomic_write_text(Path(path), text)
    info(f"wrote {path}")
    dot = shutil.which("dot")
    if dot is not None:
        svg = str(Path(path).with_suffix(".svg"))
        subprocess.run([dot, "-Tsvg", path, "-o", svg], check=True, capture_output=True)
        info(f"wrote {svg}")


def compare_plans(task: Any, kinds: Any, *, max_states: int | None = None) -> list[dict[str, Any]]:
    """One row of figures per strategy kind (a kind that cannot be built gets its reason)."""
    from jostle.errors import JostleError
    from jostle.planning.dispatch import make_plan

    rows: list[dict[str, Any]] = []
    inf = float("inf")
    for k in kinds:
        try:
            p = make_plan(task, k, max_states=max_states)
        except JostleError as e:
            rows.append({"strategy": k, "exists": False, "reason": str(e),
                         "worst_case_bound": inf, "expected_steps_worst": inf,
                         "expected_steps_best": inf, "p95_worst": inf, "p_reach_worst": 0.0})
            continue
        f = p.figures
        rows.append({"strategy": k, "exists": p.exists,
                     "worst_case_bound": f.worst_case_steps if f else inf,
                     "expected_steps_worst": f.expected_steps_worst if f else inf,
                     "expected_steps_best": f.expected_steps_best if f else inf,
                     "p95_worst": f.p95_worst if f else inf,
                     "p_reach_worst": f.p_reach_worst if f else 0.0,
                     "planner_bound": p.planner_bound,
                     "perfect_information_relaxation": bool(
                         k == "optimal" and task.sensor.kind != "perfect")})
    return rows


def _compare(args: argparse.Namespace) -> int:
    from jostle.planning.dispatch import PLAN_KINDS

    task = resolve_task(args.task, args)
    kinds = [k.strip() for k in args.strategies.split(",") if k.strip()]
    for k in kinds:
        if k not in PLAN_KINDS:
            raise ParameterError(f"--strategies: {k!r}; expected a subset of {list(PLAN_KINDS)}")
    rows = compare_plans(task, kinds, max_states=args.max_states)
    if args.figure:
        _compare_figure(task.name, rows, args.figure)
    if args.json:
        emit_json({"task": task.name, "strategies": rows})
        return OK
    print(f"task {task.name!r}: {task.n_states} states (figures from the analysis engine; the "
          "adversary picks the start)")
    print(format_table([[r["strategy"] + (" (perfect information)" if r.get(
                            "perfect_information_relaxation") else ""),
                         "yes" if r["exists"] else "no", r["worst_case_bound"],
                         r["expected_steps_worst"], r["expected_steps_best"], r["p95_worst"]]
                        for r in rows],
                       header=["strategy", "exists", "worst-case bound", "E[steps] worst",
                               "E[steps] best", "95th pct"]))
    for r in rows:
        if "reason" in r:
            info(f"{r['strategy']}: {r['reason']}")
        if r.get("perfect_information_relaxation"):
            info("optimal: reads the true state, a relaxation of this task's sensing (a lower "
                 "bound for every strategy, not a strategy the robot can run)")
    g = next((r for r in rows if r["strategy"] == "guaranteed"), None)
    finite = [r for r in rows if r["strategy"] in ("guess", "multiguess", "cover", "feedback",
                                                   "uniform")
              and r["expected_steps_worst"] < float("inf")]
    if g is not None and finite:
        best = min(finite, key=lambda r: r["expected_steps_worst"])
        ratio = (g["worst_case_bound"] / best["expected_steps_worst"]
                 if best["expected_steps_worst"] > 0 else float("inf"))
        print(f"\nguaranteed bound / best randomized worst-case expectation ({best['strategy']}): "
              f"{_num(ratio)}")
    return OK


def _compare_figure(name: str, rows: list[dict[str, Any]], path: str) -> None:
    import numpy as np

    from jostle.plotting import new_axes, save_figure

    fig, ax = new_axes(figsize=(7.0, 4.0))
    x = np.arange(len(rows))
    cap = max([v for r in rows for v in (r["worst_case_bound"], r["expected_steps_worst"],
                                          r["p95_worst"]) if v < float("inf")] + [1.0]) * 1.3
    for j, (key, lab) in enumerate((("worst_case_bound", "worst-case bound"),
                                    ("expected_steps_worst", "E[steps] worst"),
                                    ("expected_steps_best", "E[steps] best"),
                                    ("p95_worst", "95th percentile"))):
        vals = [min(r[key], cap) for r in rows]
        bars = ax.bar(x + (j - 1.5) * 0.2, vals, 0.2, label=lab)
        for b, r in zip(bars, rows):
            if r[key] == float("inf"):
                ax.annotate("inf", (b.get_x() + b.get_width() / 2, cap), ha="center",
                            va="bottom", fontsize=7)
    ax.set_xticks(x, [r["strategy"] for r in rows])
    ax.set_ylabel("robot steps (inf drawn at the top)")
    ax.set_title(f"{name}: guaranteed vs randomized")
    ax.legend(fontsize=8)
    save_figure(fig, path)
    info(f"wrote {path}")


def _parse_weights(text: str | None) -> dict[str, object] | None:
    """``"A1=3,A2=1/2"`` -> {"A1": "3", "A2": "1/2"} (values checked by the strategy)."""
    if text is None:
        return None
    out: dict[str, object] = {}
    for part in text.split(","):
        name, eq, val = part.partition("=")
        if not eq or not name.strip() or not val.strip():
            raise ParameterError(f"--weights: {part!r}; expected ACTION=WEIGHT pairs separated by "
                                 "commas, e.g. A1=3,A2=1")
        out[name.strip()] = val.strip()
    return out


def _num(x: float) -> str:
    return "inf" if x == float("inf") else f"{x:.10g}"


def _row_cells(r: PlanRow) -> list[Any]:
    """The text-table cells of one :attr:`Plan.table` row (by the row's type)."""
    from jostle.planning.plan import BeliefRow, CoverGuessRow, GuessRow, KnowledgeRow

    if isinstance(r, KnowledgeRow):
        return ["{" + ",".join(r.knowledge) + "}", r.action, _num(r.label)]
    if isinstance(r, BeliefRow):
        return [", ".join(f"{x}:{p:.4g}" for x, p in r.belief.items()), r.action,
                _num(r.expected_steps)]
    if isinstance(r, CoverGuessRow):
        return ["{" + ",".join(r.guess) + "}", f"{r.weight:.4g}", _num(r.plan_steps)]
    if isinstance(r, GuessRow):
        return [r.guess, r.first_action, _num(r.plan_steps)]
    return [r.value, ", ".join(f"{a}:{w:.4g}" for a, w in r.actions.items())]


def _robust(spec: str, task: Any) -> Any:
    """The robust optimal plan over a task file's ambiguity sets (None without sets)."""
    from jostle.commands._model_files import is_model_file

    if is_model_file(spec) or not Path(spec).is_file():
        return None
    from jostle.io.files import load_task_with_sets
    from jostle.planning.robust import plan_robust_min_expected

    sets = load_task_with_sets(spec)[1]
    return None if sets is None else plan_robust_min_expected(task, sets)


def _plan(args: argparse.Namespace) -> int:
    from jostle.planning.dispatch import make_plan

    task = resolve_task(args.task, args)
    plan = make_plan(task, args.strategy, max_states=args.max_states,
                     weights=_parse_weights(args.weights))
    if args.dot:
        _write_dot(plan, args.dot)
    d = plan.to_dict()
    robust = _robust(args.task, task) if args.strategy == "optimal" else None  # interval files
    if robust is not None:
        d["robust"] = robust.to_dict()
    if args.json:
        emit_json(d)
        return OK
    print(f"task {task.name!r}: {task.n_states} states, strategy {args.strategy!r}")
    if not plan.exists:
        print("no guaranteed strategy exists from the initial knowledge state "
              "{" + ",".join(task.state_names[i] for i in range(task.n_states) if task.start[i])
              + "}")
        print("certificate: blocking knowledge states (the adversary can keep the robot in "
              "them forever):")
        for b in plan.blocking[: args.limit]:
            print("  {" + ",".join(b) + "}")
        return OK
    f = plan.figures
    assert f is not None
    rows = [_row_cells(r) for r in plan.table[: args.limit]]
    header = {"guaranteed": ["knowledge state", "action", "label"],
              "guess": ["guess", "first action", "plan steps"],
              "multiguess": ["guess", "first action", "plan steps"],
              "cover": ["cover set", "weight", "plan steps"],
              "belief": ["belief (posterior)", "action", "expected steps (belief MDP)"],
              "feedback": ["reading", "action distribution"]}.get(
                  args.strategy, ["state", "action distribution"])
    print(format_table(rows, header=header))
    if len(plan.table) > args.limit:
        info(f"({len(plan.table) - args.limit} more rows; use --limit or --json)")
    print(f"\nfigures (analysis engine, {f.n_induced_states} induced states; the adversary picks "
          "the start):")
    print(f"  worst-case steps (every adversary and coin): {_num(f.worst_case_steps)}")
    print(f"  P(reach) worst: {f.p_reach_worst:.6g}")
    print(f"  expected steps worst / best: {_num(f.expected_steps_worst)} / "
          f"{_num(f.expected_steps_best)}")
    print(f"  95th percentile of the time to success (worst adversary): {_num(f.p95_worst)}")
    if plan.guessing is not None and args.strategy == "multiguess":
        g = plan.guessing
        print("\naugmented table (thesis §3.11, ours) at the decision points:")
        drows = [["{" + ",".join(d["knowledge"]) + "}", d["entry"], _num(d["guaranteed_label"]),
                  _num(d["guess_bound"])] for d in g.decisions[: args.limit]]
        print(format_table(drows, header=["true knowledge state", "entry", "guaranteed label",
                                          "guess bound"]))
        print(f"  multi-guess bound max(L_g, M*k) = max({g.guaranteed_label}, {g.M}*{g.k}) = "
              f"{_num(g.bound)}, against the exact worst-case expectation "
              f"{_num(f.expected_steps_worst)}")
        sel = g.selection
        if sel is not None:
            cands = ", ".join(f"{c['table']} {_num(c['expected_steps_worst'])}"
                              for c in sel["candidates"])
            print(f"  chosen by {sel['chosen_by']} (ours): candidates {cands}; "
                  f"{len(sel['flipped'])} flip(s) in {sel['n_evaluations']} evaluations, "
                  f"stopped at {sel['stopped']}")
    elif plan.guessing is not None and args.strategy == "cover":
        g = plan.guessing
        print(f"  SELECT cover {g.cover!r} of the reachable states (ours): bound k*tau = "
              f"{g.k}*{g.tau:.6g} = {_num(g.bound)}, against the exact worst-case expectation "
              f"{_num(f.expected_steps_worst)}")
    elif plan.belief is not None:
        bel = plan.belief
        print(f"  Bayes optimum over {bel['n_beliefs']} beliefs from the prior ({bel['prior']}): "
              f"{_num(bel['value'])}; prior-weighted expectation (analysis engine) "
              f"{_num(bel['prior_expected'])}; the worst start is the figure above")
    elif plan.guessing is not None:
        g = plan.guessing
        if g.M:
            print(f"  guessing bound M*k = {g.M}*{g.k} = {_num(g.bound)} (thesis §3.9, §3.11), "
                  f"against the exact worst-case expectation {_num(f.expected_steps_worst)}")
        else:
            print(f"  no guess needed: the table is a guaranteed plan of {g.k} steps, against the "
                  f"exact worst-case expectation {_num(f.expected_steps_worst)}")
    elif args.strategy == "guaranteed":
        print(f"  planner's label l(K0) = {_num(plan.planner_bound)} (checked against the "
              "worst-case steps above)")
    elif args.strategy == "feedback":
        print(f"  progress bound max label / min velocity = {_num(plan.planner_bound)} "
              "(thesis §3.5)")
    elif args.strategy == "optimal" and task.sensor.kind != "perfect":
        print("  (optimal under perfect information: the strategy reads the true state, a "
              "relaxation of this task's sensing)")
    if robust is not None:  # the task file's ambiguity sets: min over actions, max over the sets
        acts = robust.to_dict()["actions"]
        print("\nrobust optimum over the ambiguity sets (the adversary also picks each row's "
              "distribution inside its set; jostle.planning.robust):")
        print(format_table([[s, ", ".join(map(str, acts[s])), _num(float(robust.values[i]))]
                            for i, s in enumerate(task.state_names[: args.limit])],
                           header=["state", "action", "worst-case expected steps"]))
        lo, hi = robust.start_bracket
        print(f"  from the start (the adversary picks): {_num(robust.start)}, the optimum "
              f"certified in [{_num(lo)}, {_num(hi)}] ({robust.n_iter} improvement steps)")
    return OK
