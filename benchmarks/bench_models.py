"""Benchmark: jostle against Storm on public models (the QVBS MDPs, issue 11).

Prepare the models once with ``benchmarks/prep_models.py`` (DRN files with a ``goal`` label and a
``unit`` state reward, in ``~/.cache/jostle-models`` by default), then::

    python benchmarks/bench_models.py [--dir DIR] [--quick] [--only NAME ...] [--max-states N]
                                      [--queries Pmin Pmax Rmin Rmax plan] [--json]

For every model and query both sides solve the same DRN file, loaded beforehand (loading is timed
on neither side):

========  =========================================  ============================================
query     Storm                                      jostle
========  =========================================  ============================================
Pmin      ``Pmin=? [F "goal"]``                      ``reach_probability`` (choices = adversary)
Pmax      ``Pmax=? [F "goal"]``                      ``reach_probability(adversary="best")`` when
                                                     the engine has it, else "n/a"
Rmin      ``R{"unit"}min=? [F "goal"]``              ``expected_steps(adversary="best")``
Rmax      ``R{"unit"}max=? [F "goal"]``              ``expected_steps(adversary="worst")``
plan      ``R{"unit"}min=? [F "goal"]``              ``plan_min_expected`` (choices = actions)
========  =========================================  ============================================

Each side runs in a forked child (a timeout per query and side): first ``--warmup`` untimed
runs (default 1), then timed runs until there are ``--repeat`` (default 3) and they add up to
``--min-time`` seconds (default 0.1; at most 200 runs), as ``timeit``'s autorange; the figure is
their best, the median is recorded too.  Best of 3 alone was noise on queries under a
millisecond: the same jostle code measured 0.61 and 1.0 ms in two children (beb.3-4-3's Pmin),
and Storm's side moved as much.  The warm-up pays, on both sides, the
first touches of the memory pages the child copies from the parent and the allocator's growth: a
single cold run had measured jostle's Pmax on elevators.a-11-9 at 35 ms where the steady state
is 9-13 ms.  jostle's timed runs also have the garbage collector off (as ``timeit`` does).

jostle's time runs from the built model (the task under its strategy, ``induce``, built fresh and
untimed for every repetition, as Storm's model is built before its timed call) to the values
(the qualitative sets and the certificate included); for ``plan`` from the task (the planner
builds its own models).  Storm's is the ``model_checking`` call, values for all states.  Both
sides load their libraries before timing (jostle: numba's compiled kernels and MKL PARDISO).
Storm is run with each
sound method (topological, sound value iteration, optimistic value iteration, interval iteration,
policy iteration in the sound environment, and its exact engine on models up to
``--exact-max-states``), each in a forked child with a timeout; its *best* method is the fastest
sound one whose values agree with jostle's (relative difference <= 1e-6 at every state, or
absolute <= 1e-9, infinities matching).  Printed per model and query: both times, the best Storm
method, the ratio Storm/jostle (> 1: jostle faster), the largest relative difference over all
states; then the geometric mean of the ratios per query and overall.

Storm and stormpy are GPL: this script imports stormpy; jostle never does.
"""

from __future__ import annotations

import gc
import inspect
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_grid import OneLineParser, _run_child  # one-line errors; a forked child, timed out

DEFAULT_DIR = Path("~/.cache/jostle-models").expanduser()
QUERIES = ("Pmin", "Pmax", "Rmin", "Rmax", "plan")
PROPERTIES = {"Pmin": 'Pmin=? [F "goal"]', "Pmax": 'Pmax=? [F "goal"]',
              "Rmin": 'R{"unit"}min=? [F "goal"]', "Rmax": 'R{"unit"}max=? [F "goal"]',
              "plan": 'R{"unit"}min=? [F "goal"]'}
#: Storm's sound methods: (label, min-max method, environment).
STORM_METHODS: list[tuple[str, str, str]] = [
    ("topological", "TOPOLOGICAL", "sound"),
    ("sound-vi", "SOUND_VALUE_ITERATION", "sound"),
    ("optimistic-vi", "OPTIMISTIC_VALUE_ITERATION", "sound"),
    ("interval-iteration", "INTERVAL_ITERATION", "sound"),
    ("policy-iteration", "POLICY_ITERATION", "sound"),
    ("exact", "exact", "exact"),
]
#: A quick set: small models of several families (each under 3000 states).
QUICK = ("consensus.2-2", "consensus.2-4", "csma.2-2", "firewire_abst.3", "ij.10", "pacman.5",
         "philosophers-mdp.3", "pnueli-zuck.3", "rabin.3", "zeroconf.20-2-true", "wlan.0-0",
         "cdrive.6", "beb.3-4-3")
REL_TOL = 1e-6
ABS_TOL = 1e-9
#: jostle's tolerance (main() sets it from --tol / --precision)
JOSTLE_TOL = 1e-9


def _agreement(a: np.ndarray, b: np.ndarray, precision: float) -> dict[str, Any]:
    """Largest relative and absolute differences over all states; do infinities match?

    Agreement: infinities match and every finite state differs by at most ``REL_TOL`` relative
    (plus Storm's own relative ``precision``, which its sound methods guarantee), or by at most
    ``ABS_TOL`` absolute.
    """
    inf_a, inf_b = ~np.isfinite(a), ~np.isfinite(b)
    fin = ~inf_a & ~inf_b
    d = np.abs(a[fin] - b[fin])
    rel = d / np.maximum(np.abs(b[fin]), 1e-300)
    both = np.where(d <= ABS_TOL, 0.0, rel)
    return {"max_rel": float(rel.max()) if len(rel) else 0.0,
            "max_abs": float(d.max()) if len(d) else 0.0,
            "inf_match": bool(np.array_equal(inf_a, inf_b)),
            "agrees": bool(np.array_equal(inf_a, inf_b)
                           and (float(both.max()) if len(both) else 0.0)
                           <= REL_TOL + precision)}


# ------------------------------------------------------------------------------------------------
def _jostle_fn(query: str, adv_task: Any, act_task: Any
               ) -> tuple[Callable[[], Any], Callable[[Any], np.ndarray]] | None:
    """(prepare, solve): ``prepare()`` builds the model to analyse (untimed, as Storm's model
    building), ``solve(model)`` answers the query (timed) on a fresh model each repetition."""
    from jostle.analysis.expected import expected_steps, reach_probability
    from jostle.induced import induce
    from jostle.planning.optimal import plan_min_expected
    from jostle.strategy import uniform

    def prepare() -> Any:
        return induce(adv_task, uniform(adv_task))

    if query == "Pmin":
        return prepare, lambda ind: reach_probability(ind, tol=JOSTLE_TOL, relative=True).values
    if query == "Pmax":
        if "adversary" not in inspect.signature(reach_probability).parameters:
            return None  # the engine has no Pmax (yet)
        return prepare, lambda ind: reach_probability(
            ind, adversary="best", tol=JOSTLE_TOL, relative=True).values
    if query in ("Rmin", "Rmax"):
        adv = "best" if query == "Rmin" else "worst"
        return prepare, lambda ind: expected_steps(ind, adversary=adv, tol=JOSTLE_TOL).values
    return (lambda: act_task), lambda task: plan_min_expected(task, tol=JOSTLE_TOL).values


MAX_RUNS = 200


def _runs(once: Callable[[], float], repeat: int, warmup: int, min_time: float
          ) -> dict[str, Any]:
    """``warmup`` untimed calls of ``once`` (which returns its own timed seconds), then timed
    ones until there are ``repeat`` of them and they add up to ``min_time`` (at most
    :data:`MAX_RUNS`): as ``timeit``'s autorange, so a query of 0.1 ms is timed over many runs
    and one of seconds over ``repeat``.  The same rule on both sides."""
    for _ in range(warmup):
        once()
    times: list[float] = []
    while len(times) < repeat or (sum(times) < min_time and len(times) < MAX_RUNS):
        times.append(once())
    return {"time": min(times), "median": float(np.median(times)), "runs": len(times)}


def _time_jostle(fns: tuple[Callable[[], Any], Callable[[Any], np.ndarray]],
                 repeat: int, warmup: int = 0, min_time: float = 0.0) -> dict[str, Any]:
    from jostle.analysis import _kernels, _pardiso

    if _pardiso.available():  # a one-off per-process library load, as stormpy's (bench_grid)
        _pardiso._release(_pardiso._acquire())
    _kernels.warm()  # numba's import and cache load: one-off per process, as Storm's library
    prepare, solve = fns
    vals: list[np.ndarray] = []

    def once() -> float:
        model = prepare()  # fresh each time: nothing cached from the previous repetition
        # the garbage collector off while timing, as timeit does: a collection of this
        # process's heap (stormpy's models and results included) is not the solver's cost,
        # and Storm's side (C++, in a forked child) pays none.  No gc.collect() before: it
        # made the next run twice as slow (rabin.3's Pmin 0.5 -> 1.2 ms; measured)
        gc.disable()
        try:
            t0 = time.perf_counter()
            vals[:] = [solve(model)]
            return time.perf_counter() - t0
        finally:
            gc.enable()

    out = _runs(once, repeat, warmup, min_time)
    out["values"] = np.asarray(vals[0], dtype=np.float64)
    return out


def _time_storm(model: Any, query: str, method: str, env_kind: str, precision: float,
                repeat: int, warmup: int = 0, min_time: float = 0.0) -> dict[str, Any]:
    import stormpy
    import stormpy.environments as E

    if env_kind == "exact":
        env = E.exact()
    else:
        env = E.sound()
        mm = env.solver().min_max()
        mm.method = getattr(E.MinMaxMethod, method)
        mm.precision = stormpy.Rational(precision)
    prop = stormpy.parse_properties(PROPERTIES[query])[0]
    res: list[Any] = []

    def once() -> float:
        t0 = time.perf_counter()
        res[:] = [stormpy.model_checking(model, prop, only_initial_states=False,
                                         environment=env)]
        return time.perf_counter() - t0

    out = _runs(once, repeat, warmup, min_time)
    out["values"] = np.array([float(x) for x in res[0].get_value_vector()], dtype=np.float64)
    return out


# ------------------------------------------------------------------------------------------------
def bench_model(entry: dict[str, Any], *, queries: Sequence[str], timeout: float,
                precision: float, exact_max_states: int, repeat: int,
                methods: Sequence[tuple[str, str, str]], warmup: int = 1,
                min_time: float = 0.0) -> dict[str, Any]:
    """All queries on one model; prints one line per query and returns the figures."""
    import stormpy

    from jostle.io.explicit import read_drn

    path = entry["drn"]
    t0 = time.perf_counter()
    adv = read_drn(path, goal="goal")
    t_jl = time.perf_counter() - t0  # one read (the actions mapping reads the file again)
    act = read_drn(path, goal="goal", choices="actions") if "plan" in queries else None
    t0 = time.perf_counter()
    smodel = stormpy.build_model_from_drn(path)
    t_sl = time.perf_counter() - t0
    n = adv.n_states
    xmodel = None
    if n <= exact_max_states and any(m[2] == "exact" for m in methods):
        xmodel = stormpy.build_model_from_drn[stormpy.Rational](path)
    # at least 3 runs on every model (--repeat): one run per side on models of 10^4+ states
    # (the default until session 11) understated Storm 2x on firewire_dl.3-200 (Pmax 1.96 ms
    # once, 0.7-0.8 ms best of 7), where the speed target is judged
    out: dict[str, Any] = {"model": entry["name"], "states": n, "choices": adv.n_choices,
                           "transitions": adv.n_transitions, "load_jostle_s": t_jl,
                           "load_storm_s": t_sl, "queries": {}}
    print(f"== {entry['name']}: {n} states, {adv.n_choices} choices, {adv.n_transitions} "
          f"transitions (load: jostle {t_jl:.2f} s, Storm {t_sl:.2f} s; not timed)", flush=True)
    for q in queries:
        fn = _jostle_fn(q, adv.task, act.task if act is not None else None)
        row: dict[str, Any] = {"query": q}
        storm_rows: list[dict[str, Any]] = []
        if fn is None:
            row["jostle"] = {"error": "n/a: jostle's engine has no Pmax"}
            row["storm"] = storm_rows
            out["queries"][q] = row
            print(f"  {q:<5} n/a (jostle's engine has no Pmax query)", flush=True)
            continue
        row["jostle"] = _run_child(lambda f=fn: _time_jostle(f, repeat, warmup, min_time),
                                   timeout * (repeat + warmup) + 2 * min_time)
        for label, method, env_kind in methods:
            model = xmodel if env_kind == "exact" else smodel
            if model is None:
                continue
            r = _run_child(lambda m=model, me=method, e=env_kind, qq=q:
                           _time_storm(m, qq, me, e, precision, repeat, warmup, min_time),
                           timeout * (repeat + warmup) + 2 * min_time)
            r["method"] = label
            if "values" in r and "values" in row["jostle"]:
                r.update(_agreement(row["jostle"]["values"], r["values"],
                                    0.0 if env_kind == "exact" else precision))
            storm_rows.append(r)
        row["storm"] = storm_rows
        ok = [r for r in storm_rows if "time" in r and r.get("agrees")]
        jt = row["jostle"].get("time")
        ex = next((r for r in storm_rows if r["method"] == "exact" and "max_rel" in r), None)
        if ex is not None:
            row["max_rel_vs_exact"] = ex["max_rel"]
        if ok and jt:
            best = min(ok, key=lambda r: r["time"])
            row.update(best=best["method"], storm_s=best["time"], jostle_s=jt,
                       ratio=best["time"] / jt, max_rel=best["max_rel"])
            print(f"  {q:<5} jostle {jt:9.4f} s | Storm {best['method']:<18} "
                  f"{best['time']:9.4f} s | Storm/jostle {best['time'] / jt:8.3f} | "
                  f"max rel diff {best['max_rel']:.1e}"
                  + (f" (vs exact {ex['max_rel']:.1e})" if ex is not None else ""), flush=True)
        else:
            why = row["jostle"].get("error") or "no agreeing sound Storm method"
            detail = "; ".join(
                f"{r['method']}: " + (r.get("error") or f"max rel {r.get('max_rel', math.nan):.1e}")
                for r in storm_rows)
            jtxt = f"{jt:.4f} s" if jt else "-"
            print(f"  {q:<5} jostle {jtxt} | no ratio ({why}) | {detail}", flush=True)
        for r in storm_rows:
            r.pop("values", None)
        row["jostle"].pop("values", None)
        out["queries"][q] = row
    ratios = [r["ratio"] for r in out["queries"].values() if "ratio" in r]
    out["ratio_geomean"] = _geomean(ratios)
    print(f"  {entry['name']}: Storm/jostle, geometric mean over {len(ratios)} queries: "
          f"{out['ratio_geomean']:.3g}", flush=True)
    return out


def _geomean(xs: Sequence[float]) -> float:
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else float("nan")


def summary(results: Sequence[dict[str, Any]], queries: Sequence[str]) -> dict[str, Any]:
    """Geometric means of Storm/jostle per query, overall, and over models with >= 1e3 states."""
    out: dict[str, Any] = {}
    allr = [r["queries"][q]["ratio"] for r in results for q in queries if "ratio" in r["queries"][q]]
    big = [r["queries"][q]["ratio"] for r in results if r["states"] >= 1000 for q in queries
           if "ratio" in r["queries"][q]]
    for q in queries:
        xs = [r["queries"][q]["ratio"] for r in results if "ratio" in r["queries"][q]]
        out[q] = {"geomean": _geomean(xs), "n": len(xs)}
    out["all"] = {"geomean": _geomean(allr), "n": len(allr)}
    out["states>=1e3"] = {"geomean": _geomean(big), "n": len(big)}
    agree = [r["queries"][q].get("max_rel", 0.0) for r in results for q in queries
             if "ratio" in r["queries"][q]]
    out["max_rel_diff"] = max(agree) if agree else float("nan")
    vs_exact = [r["queries"][q]["max_rel_vs_exact"] for r in results for q in queries
                if "max_rel_vs_exact" in r["queries"][q]]
    out["max_rel_vs_exact"] = max(vs_exact) if vs_exact else float("nan")
    out["n_vs_exact"] = len(vs_exact)
    return out


def markdown(results: Sequence[dict[str, Any]], summ: dict[str, Any],
             queries: Sequence[str]) -> str:
    """The figures as a Markdown table (times in ms; Storm's best sound method named)."""
    head = ("| model | states | " + " | ".join(f"{q}: jostle / Storm ms (method), ratio"
                                             for q in queries) + " | ratio, geo. mean |")
    lines = [head, "|" + "---|" * (3 + len(queries))]
    for r in results:
        cells = []
        for q in queries:
            row = r["queries"].get(q, {})
            if "ratio" in row:
                cells.append(f"{1e3 * row['jostle_s']:.1f} / {1e3 * row['storm_s']:.2f} "
                             f"({row['best']}), {row['ratio']:.3g}")
            elif q == "Pmax":
                cells.append("n/a")
            else:
                err = row.get("jostle", {}).get("error", "no agreeing Storm method")
                cells.append(f"- ({err[:40]})")
        mg = _geomean([r["queries"][q]["ratio"] for q in queries if "ratio" in r["queries"].get(q, {})])
        lines.append(f"| {r['model']} | {r['states']} | " + " | ".join(cells) + f" | {mg:.3g} |")
    gm = ", ".join(f"{k} {v['geomean']:.3g} (n={v['n']})" for k, v in summ.items()
                   if isinstance(v, dict) and v["n"])
    lines.append("")
    lines.append(f"Geometric mean of Storm/jostle: {gm}; largest relative difference over all "
                 f"states: {summ['max_rel_diff']:.1e} to Storm's best method, "
                 f"{summ.get('max_rel_vs_exact', math.nan):.1e} to Storm's exact engine.")
    return "\n".join(lines)


def write_synthetic_drn(path: Path, n: int, k: int = 5) -> int:
    """A synthetic MDP in DRN, ``n`` states with one choice of ``k`` transitions each.

    Returns the number of transitions written (the reader's load test, ``--load-test``).
    """
    nnz = 0
    with path.open("w") as f:
        f.write(f"@type: MDP\n@value_type: double\n@parameters\n\n@reward_models\nunit\n"
                f"@nr_states\n{n}\n@nr_choices\n{n}\n@model\n")
        step = (np.arange(k, dtype=np.int64) * 7919)[None, :]
        for b0 in range(0, n, 50_000):
            s = np.arange(b0, min(n, b0 + 50_000), dtype=np.int64)
            tg = np.sort((s[:, None] + 1 + step) % n, axis=1)
            p = repr(1.0 / k)
            parts = []
            for si, row in zip(s.tolist(), tg.tolist()):
                lab = " init" if si == 0 else (" goal" if si == n - 1 else "")
                if si == n - 1:
                    row = [si]
                parts.append(f"state {si} [1]{lab}\n\taction 0 [0]\n"
                             + "".join(f"\t\t{t} : {p if len(row) > 1 else '1'}\n" for t in row))
                nnz += len(row)
            f.write("".join(parts))
    return nnz


def load_test(n: int) -> dict[str, Any]:
    """Time ``read_drn`` on a synthetic model: wall and CPU seconds, peak memory."""
    import resource
    import tempfile

    from jostle.io.explicit import read_drn

    with tempfile.TemporaryDirectory(prefix="jostle-load-") as tmp:
        path = Path(tmp) / "synthetic.drn"
        nnz = write_synthetic_drn(path, n)
        size = path.stat().st_size
        w0, c0 = time.perf_counter(), time.process_time()
        m = read_drn(path, goal="goal")
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out = {"states": m.n_states, "transitions": nnz, "file_mb": size / 1e6, "wall_s": wall,
           "cpu_s": cpu, "peak_rss_mb": peak}
    print(f"read_drn: {m.n_states} states, {nnz} transitions, {size / 1e6:.0f} MB: "
          f"{wall:.1f} s wall, {cpu:.1f} s CPU, peak RSS {peak:.0f} MB", flush=True)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns an exit status."""
    ap = OneLineParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--dir", type=Path, default=DEFAULT_DIR,
                    help="folder written by prep_models.py (default %(default)s)")
    ap.add_argument("--quick", action="store_true", help="the small models of QUICK only")
    ap.add_argument("--only", nargs="+", default=None, metavar="NAME", help="these models")
    ap.add_argument("--max-states", type=int, default=200_000)
    ap.add_argument("--queries", nargs="+", default=list(QUERIES), choices=QUERIES)
    ap.add_argument("--methods", nargs="+", default=None,
                    help="subset of Storm methods: " + ", ".join(m[0] for m in STORM_METHODS))
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per query and side")
    ap.add_argument("--precision", type=float, default=1e-6,
                    help="Storm's relative precision (its default 1e-6)")
    ap.add_argument("--tol", type=float, default=None,
                    help="jostle's certified relative gap (default: Storm's --precision, so both "
                    "sides are asked for the same accuracy; jostle's own default is 1e-9)")
    ap.add_argument("--exact-max-states", type=int, default=20_000,
                    help="run Storm's exact engine on models up to this size")
    ap.add_argument("--repeat", type=int, default=3,
                    help=f"at least R timed runs per side (default 3, at most {MAX_RUNS})")
    ap.add_argument("--warmup", type=int, default=1,
                    help="untimed runs per side before the timed ones, in the same forked child "
                    "(default 1: first touches of the pages copied at fork and allocator "
                    "warm-up are paid there, on both sides)")
    ap.add_argument("--min-time", type=float, default=0.1,
                    help="timed runs per side go on until they add up to this many seconds "
                    f"(at least --repeat runs, at most {MAX_RUNS}; default 0.1; 0: exactly "
                    "--repeat runs)")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON at the end")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table at the end")
    ap.add_argument("--render", type=Path, default=None, metavar="JSON",
                    help="only print the Markdown table of a saved --json output")
    ap.add_argument("--load-test", type=int, default=None, metavar="N_STATES",
                    help="only time the DRN reader on a synthetic model (5 transitions a state)")
    args = ap.parse_args(argv)
    # (name, value, zero allowed): finite and positive (or >= 0)
    for name, val, zero in (("--timeout", args.timeout, False),
                            ("--precision", args.precision, False), ("--tol", args.tol, False),
                            ("--min-time", args.min_time, True)):
        if val is not None and not (math.isfinite(val) and (val >= 0 if zero else val > 0)):
            print(f"{name} {val!r}: expected a finite number {'>= 0' if zero else '> 0'}",
                  file=sys.stderr)
            return 2
    # (name, value, least, most): the run counts are capped, or a huge one never ends
    for name, ival, ilow, ihigh in (("--repeat", args.repeat, 1, MAX_RUNS),
                                    ("--warmup", args.warmup, 0, MAX_RUNS),
                                    ("--exact-max-states", args.exact_max_states, 0, None)):
        if ival < ilow or (ihigh is not None and ival > ihigh):
            print(f"{name} {ival}: expected an integer >= {ilow}"
                  + (f" and <= {ihigh}" if ihigh is not None else ""), file=sys.stderr)
            return 2
    if args.load_test is not None:
        load_test(args.load_test)
        return 0
    if args.render is not None:
        text = args.render.read_text()
        doc = json.loads(text[text.index('{\n "results"'):])
        qs = list(doc["results"][0]["queries"]) if doc["results"] else list(QUERIES)
        print(markdown(doc["results"], summary(doc["results"], qs), qs))
        return 0
    try:
        import stormpy  # noqa: F401
    except ImportError:
        print("stormpy is not installed (pip install stormpy): nothing to compare against.")
        return 0
    man = args.dir.expanduser() / "manifest.json"
    if not man.exists():
        print(f"{man} not found: run benchmarks/prep_models.py first", file=sys.stderr)
        return 2
    manifest = json.loads(man.read_text())
    names = (args.only if args.only else list(QUICK) if args.quick
             else sorted(manifest, key=lambda k: (manifest[k]["states"], k)))
    missing = [x for x in names if x not in manifest]
    if missing:
        print(f"not in {man}: {missing}", file=sys.stderr)
    entries = [manifest[x] for x in names if x in manifest
               and manifest[x]["states"] <= args.max_states]
    methods = STORM_METHODS if not args.methods else [m for m in STORM_METHODS
                                                        if m[0] in args.methods]
    print(f"python {sys.version.split()[0]}; {len(entries)} models; queries {args.queries}; "
          f"Storm precision {args.precision:g} (relative), jostle tol "
          f"{args.tol if args.tol is not None else args.precision:g} (certified), methods "
          f"{', '.join(m[0] for m in methods)}; timeout {args.timeout:g} s; {args.warmup} "
          f"untimed warm-up run(s) per side, then the best of at least "
          f"{args.repeat} timed runs adding up to "
          f"{args.min_time:g} s (at most {MAX_RUNS})", flush=True)
    global JOSTLE_TOL
    JOSTLE_TOL = args.tol if args.tol is not None else args.precision
    results = [bench_model(e, queries=args.queries, timeout=args.timeout,
                           precision=args.precision, exact_max_states=args.exact_max_states,
                           repeat=args.repeat, methods=methods, warmup=args.warmup,
                           min_time=args.min_time)
               for e in entries]
    summ = summary(results, args.queries)
    print("\ngeometric mean of Storm/jostle (> 1: jostle faster):")
    for k, v in summ.items():
        if isinstance(v, dict):
            print(f"  {k:<12} {v['geomean']:8.4f}  over {v['n']} (model, query) pairs")
    print(f"  largest relative difference over all states and agreeing queries: "
          f"{summ['max_rel_diff']:.2e} (to Storm's best method), {summ['max_rel_vs_exact']:.2e} "
          f"(to Storm's exact engine, {summ['n_vs_exact']} (model, query) pairs)")
    if args.markdown:
        print(markdown(results, summ, args.queries))
    if args.json:
        print(json.dumps({"results": results, "summary": summ}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
