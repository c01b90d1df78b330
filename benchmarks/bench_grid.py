"""Benchmark: jostle against Storm on the grid family G(N) (issue 2, "Performance").

For each N (default 300 and 1000): build ``jostle.tasks.grid(N)``, then

* jostle: time ``expected_steps(induce(task, uniform(task)), adversary="worst")`` (the pipeline
  from a built task) and take the value at (N-1, N-1), the start state;
* Storm: export the induced model as DRN (``jostle.io.export.write_drn``), load it with
  ``stormpy.build_model_from_drn`` and/or build G(N) from a PRISM encoding (``GRID_PRISM``,
  ``--storm-input prism``), and time ``R{"steps"}max=? [F "goal"]`` with every min-max
  method Storm offers for MDPs on each input, each in a forked child process with a timeout so
  that the script cannot hang; the best (input, method) pair is Storm's figure.

Model building, exporting and loading are printed but counted in neither side's solve time.  The
script prints both values, their relative difference (must be <= 1e-6), whether jostle's value lies
in Storm's certified bracket, every method's time, the fastest *sound* Storm method whose value
agrees, and the ratio storm_best / jostle (> 1 means jostle is faster).

Storm and stormpy are GPL: this script (outside ``src/jostle``) imports stormpy; jostle does not.

Usage::

    python benchmarks/bench_grid.py [--sizes 300 1000] [--timeout 900] [--methods ...]
                                    [--repeat R] [--rounds K]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

# Storm's min-max methods for MDPs, with the environment each runs in and whether Storm
# certifies the result (sound=True: the result carries lower and upper bounds).  "plain" is
# Storm's default (non-sound) environment, "sound" stormpy.environments.sound().
METHODS: list[tuple[str, str]] = [
    ("VALUE_ITERATION", "plain"),
    ("POLICY_ITERATION", "sound"),
    ("LINEAR_PROGRAMMING", "sound"),
    ("TOPOLOGICAL", "sound"),
    ("INTERVAL_ITERATION", "sound"),
    ("SOUND_VALUE_ITERATION", "sound"),
    ("OPTIMISTIC_VALUE_ITERATION", "sound"),
    ("RATIONAL_SEARCH", "sound"),
]
REL_TOL = 1e-6
PROPERTY = 'R{"steps"}max=? [ F "goal" ]'
#: G(N) in PRISM's language, as a Storm user would write it (``--storm-input prism``): the same
#: N*N states and rows as ``jostle.tasks.grid(N)`` (Storm numbers the states in its own order).
GRID_PRISM = """mdp
const int N;
module grid
  x : [0..N-1] init N-1;
  y : [0..N-1] init N-1;
  [] x>0 -> 0.6:(x'=x-1) + 0.1:(x'=max(x-1,0)) + 0.1:(x'=min(x+1,N-1))
            + 0.1:(y'=max(y-1,0)) + 0.1:(y'=min(y+1,N-1));
  [] y>0 -> 0.6:(y'=y-1) + 0.1:(x'=max(x-1,0)) + 0.1:(x'=min(x+1,N-1))
            + 0.1:(y'=max(y-1,0)) + 0.1:(y'=min(y+1,N-1));
  [] x=0 & y=0 -> true;
endmodule
label "goal" = x=0 & y=0;
rewards "steps" x+y>0 : 1; endrewards
"""


def _run_child(fn: Callable[[], dict[str, Any]], timeout: float) -> dict[str, Any]:
    """Run ``fn`` in a forked child; return its dict, or {"error": ...} on failure or timeout."""
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def target() -> None:
        try:
            out = fn()
        except BaseException as exc:  # report anything to the parent
            out = {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"}
        send.send(out)
        send.close()

    proc = ctx.Process(target=target, daemon=True)
    proc.start()
    send.close()
    out: dict[str, Any] | None = None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if recv.poll(min(1.0, max(0.0, deadline - time.monotonic()))):
            try:
                out = recv.recv()
            except EOFError:
                out = {"error": f"child exited with code {proc.exitcode}"}
            break
        if not proc.is_alive() and not recv.poll(0):
            out = {"error": f"child exited with code {proc.exitcode}"}
            break
    if out is None:
        out = {"error": f"timeout after {timeout:g} s", "timeout": True}
    if proc.is_alive():
        proc.terminate()  # our own child, by its handle
        proc.join(5)
        if proc.is_alive():
            proc.kill()
    proc.join()
    return out


def _jostle(task: Any, repeat: int = 1, tol: float = 1e-9) -> dict[str, Any]:
    from jostle.analysis import _pardiso
    from jostle.analysis.expected import expected_steps
    from jostle.induced import induce
    from jostle.strategy import uniform

    # Load the optional MKL PARDISO library before timing, as stormpy's library is loaded before
    # Storm is timed: a one-off per-process cost, not part of solving (pypardiso locates the MKL
    # runtime by a recursive glob of site-packages, about 0.2 s; jostle pools the solver object).
    backend = "pardiso (MKL)" if _pardiso.available() else "superlu"
    if _pardiso.available():
        _pardiso._release(_pardiso._acquire())
    # and numba's compiled kernels from their on-disk cache (as bench_models does): about 0.5 s
    # once per process, which a single timed run otherwise counts as solving
    from jostle.analysis import _kernels

    _kernels.warm()
    times = []
    for _ in range(repeat):  # best of `repeat` runs in one process, as for each Storm method
        # the induced model is the model (built before timing, as Storm builds its model from
        # the file before it is timed; bench_models does the same); fresh each run
        ind = induce(task, uniform(task))
        t0 = time.perf_counter()
        res = expected_steps(ind, adversary="worst", tol=tol)
        times.append(time.perf_counter() - t0)
    dt = min(times)
    s = task.n_states - 1  # (N-1, N-1) is index x*N + y = N*N - 1
    return {"value": float(res.values[s]), "lower": float(res.lower[s]),
            "upper": float(res.upper[s]), "time": dt, "n_iter": res.n_iter,
            "method": f"{res.method}, linear solver {backend}"}


def _storm(model: Any, method: str, env_kind: str, precision: float,
           repeat: int = 1) -> dict[str, Any]:
    import stormpy
    import stormpy.environments as E

    env = E.sound() if env_kind == "sound" else E.Environment()
    mm = env.solver().min_max()
    mm.method = getattr(E.MinMaxMethod, method)
    mm.precision = stormpy.Rational(precision)
    prop = stormpy.parse_properties(PROPERTY)[0]
    init = model.initial_states[0]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = stormpy.model_checking(model, prop, only_initial_states=True, environment=env)
        times.append(time.perf_counter() - t0)
    dt = min(times)
    out: dict[str, Any] = {"value": float(res.get_value(init)), "time": dt}
    if res.has_lower_bounds() and res.has_upper_bounds():
        out["lower"] = float(res.get_lower_bound(init))
        out["upper"] = float(res.get_upper_bound(init))
    return out


def _fmt(x: float) -> str:
    return f"{x:.12g}"


def bench(N: int, *, timeout: float, precision: float, tol: float,
          methods: Sequence[tuple[str, str]],
          workdir: Path, repeat: int = 1, rounds: int = 1,
          storm_inputs: Sequence[str] = ("drn", "prism")) -> dict[str, Any]:
    """Run the benchmark for one N; print and return the figures."""
    import stormpy

    import jostle.tasks
    from jostle.induced import induce
    from jostle.io.export import write_drn
    from jostle.strategy import uniform

    print(f"== grid G({N}): {N * N} states ==", flush=True)
    t0 = time.perf_counter()
    task = jostle.tasks.grid(N)
    t_build = time.perf_counter() - t0
    print(f"build grid({N}) (not timed on either side): {t_build:.2f} s", flush=True)

    print(f"timing: best of {repeat} run(s) per side and round, each side in its own child "
          f"process; {rounds} round(s)", flush=True)
    jo = _run_child(lambda: _jostle(task, repeat, tol), timeout * repeat)
    if "error" in jo:
        print(f"jostle expected_steps: {jo['error']}", flush=True)
    else:
        print(f"jostle expected_steps(induce(task, uniform(task)), adversary='worst', tol={tol:g}): "
              f"{_fmt(jo['value'])} [certified {_fmt(jo['lower'])}, {_fmt(jo['upper'])}] "
              f"in {jo['time']:.3f} s ({jo['n_iter']} iterations, {jo['method']})", flush=True)

    storm_models: dict[str, Any] = {}
    t_export = t_load = 0.0
    drn = workdir / f"grid-{N}.drn"
    if "drn" in storm_inputs:
        t0 = time.perf_counter()
        ind = induce(task, uniform(task))
        ex = write_drn(ind, drn)
        t_export = time.perf_counter() - t0
        t0 = time.perf_counter()
        storm_models["drn"] = stormpy.build_model_from_drn(str(drn))
        t_load = time.perf_counter() - t0
        print(f"export DRN ({drn.stat().st_size / 1e6:.1f} MB, {ex.sidecar['n_nodes']} nodes, "
              f"{ex.sidecar['n_choices']} choices, p={ex.steps_per_robot_step}): {t_export:.2f} s; "
              f"stormpy load: {t_load:.2f} s (neither timed)", flush=True)
        del ind
    if "prism" in storm_inputs or "prism-drn" in storm_inputs:
        src = workdir / "grid.prism"
        src.write_text(GRID_PRISM)
        t0 = time.perf_counter()
        prog, _ = stormpy.instantiate_constants(stormpy.parse_prism_program(str(src)), f"N={N}")
        pm = stormpy.build_model(prog)
        if "prism" in storm_inputs:
            storm_models["prism"] = pm
        print(f"Storm builds the PRISM encoding: {pm.nr_states} states, {pm.nr_choices} choices, "
              f"{pm.nr_transitions} transitions in {time.perf_counter() - t0:.2f} s (not timed)",
              flush=True)
        if "prism-drn" in storm_inputs:  # the same model in Storm's state order, through DRN
            import stormpy.io
            from stormpy.developer import DirectEncodingExporterOptions

            opts = DirectEncodingExporterOptions()
            opts.output_precision = 17
            sdrn = workdir / f"grid-{N}-storm.drn"
            stormpy.io.export_to_drn(pm, str(sdrn), options=opts)
            storm_models["prism-drn"] = stormpy.build_model_from_drn(str(sdrn))
            sdrn.unlink()

    rows: list[dict[str, Any]] = []
    for (inp, model), (method, env_kind) in [(im, me) for im in storm_models.items()
                                             for me in methods]:
        r = _run_child(lambda m=method, e=env_kind, mo=model: _storm(mo, m, e, precision, repeat),
                       timeout * repeat)
        r.update(method=method, env=env_kind, input=inp)
        method = f"{method} [{inp}]"
        rows.append(r)
        if "error" in r:
            print(f"  storm {method:<27} ({env_kind}): {r['error']}", flush=True)
            continue
        sound = "lower" in r
        rel = (abs(r["value"] - jo["value"]) / abs(jo["value"]) if "value" in jo
               else float("nan"))
        r["sound"] = sound
        r["rel_diff"] = rel
        r["agrees"] = rel <= REL_TOL
        inside = ""
        if sound and "value" in jo:
            r["contains_jostle"] = r["lower"] <= jo["value"] <= r["upper"]
            # two certified brackets of one value must intersect (jostle's point value may lie
            # outside Storm's bracket by up to jostle's own tolerance)
            r["brackets_intersect"] = r["lower"] <= jo["upper"] and jo["lower"] <= r["upper"]
            inside = (f" bracket [{_fmt(r['lower'])}, {_fmt(r['upper'])}] "
                      f"{'contains' if r['contains_jostle'] else 'excludes'} jostle's value"
                      f"{'' if r['brackets_intersect'] else ' AND MISSES jostle BRACKET!'}")
        print(f"  storm {method:<27} ({env_kind}): {_fmt(r['value'])} in {r['time']:.3f} s; "
              f"{'sound' if sound else 'not certified'}; rel. diff {rel:.2e}"
              f"{'' if r['agrees'] else ' (> 1e-6!)'}{inside}", flush=True)

    ok = [r for r in rows if "error" not in r and r.get("sound") and r.get("agrees")]
    summary: dict[str, Any] = {"N": N, "jostle": jo, "storm": rows, "build_s": t_build,
                               "export_s": t_export, "load_s": t_load}
    round_ratios: list[float] = []
    if ok and "value" in jo and rounds > 1:
        # Later rounds alternate jostle with each Storm contender (a sound, agreeing method within
        # 3x of the fastest one), so that a drift in the machine's speed (a shared VM) hits both
        # sides alike.  Each side keeps its best time over all rounds; each round's own ratio is
        # printed too.
        fastest = min(r["time"] for r in ok)
        contenders = [r for r in ok if r["time"] <= 3.0 * fastest]
        round_ratios.append(min(r["time"] for r in ok) / jo["time"])
        for k in range(2, rounds + 1):
            jr = _run_child(lambda: _jostle(task, repeat, tol), timeout * repeat)
            if "error" in jr:
                print(f"round {k}: jostle {jr['error']}", flush=True)
                continue
            jo["time"] = min(jo["time"], jr["time"])
            line = [f"jostle {jr['time']:.3f} s"]
            best_k = float("inf")
            for r in contenders:
                rr = _run_child(lambda m=r["method"], e=r["env"], mo=storm_models[r["input"]]:
                                _storm(mo, m, e, precision, repeat),
                                timeout * repeat)
                if "error" in rr:
                    line.append(f"{r['method']} {rr['error']}")
                    continue
                r["time"] = min(r["time"], rr["time"])
                best_k = min(best_k, rr["time"])
                line.append(f"{r['method']} {rr['time']:.3f} s")
            if best_k < float("inf"):
                round_ratios.append(best_k / jr["time"])
            print(f"round {k}: " + ", ".join(line)
                  + (f"; ratio {round_ratios[-1]:.3f}" if best_k < float("inf") else ""),
                  flush=True)
        summary["round_ratios"] = round_ratios
    if ok and "value" in jo:
        best = min(ok, key=lambda r: r["time"])
        ratio = best["time"] / jo["time"]
        summary.update(best=best["method"], best_input=best["input"], ratio=ratio)
        print(f"jostle value {_fmt(jo['value'])}, Storm ({best['method']}, {best['input']} input) "
              f"{_fmt(best['value'])}, "
              f"relative difference {best['rel_diff']:.2e} (<= 1e-6: {best['rel_diff'] <= REL_TOL})",
              flush=True)
        print(f"jostle {jo['time']:.3f} s; best sound Storm method {best['method']} on its "
              f"{best['input']} input {best['time']:.3f} s; ratio storm_best/jostle = {ratio:.3f} "
              f"({'jostle faster' if ratio > 1 else 'Storm faster'})"
              + (f"; per-round ratios {', '.join(f'{x:.2f}' for x in round_ratios)} (median "
                 f"{sorted(round_ratios)[len(round_ratios) // 2]:.2f})" if round_ratios else ""),
              flush=True)
    else:
        print("no sound Storm method agreeing with jostle finished; no ratio", flush=True)
    try:
        drn.unlink()
        drn.with_suffix(".json").unlink()
    except OSError:
        pass
    return summary


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors (a missing or malformed value) are one line on stderr, exit 2,
    without the usage block (the benchmarks' other checks print one line too)."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns an exit status."""
    ap = OneLineParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--sizes", type=int, nargs="+", default=[300, 1000], metavar="N")
    ap.add_argument("--repeat", type=int, default=None,
                    help="best of R runs for jostle and for each Storm method (default 3 for "
                    "N <= 300, 1 above)")
    ap.add_argument("--rounds", type=int, default=None,
                    help="rounds alternating jostle and the fastest Storm methods (default 3 for "
                    "N <= 300, 1 above); each side keeps its best time")
    ap.add_argument("--timeout", type=float, default=900.0,
                    help="seconds per method (and for jostle) before the child is stopped")
    ap.add_argument("--precision", type=float, default=1e-6,
                    help="Storm's min-max precision (relative; Storm's default 1e-6)")
    ap.add_argument("--tol", type=float, default=None,
                    help="jostle's certified relative gap (default: --precision, the relative "
                    "precision Storm's sound methods guarantee; as bench_models.py)")
    ap.add_argument("--methods", nargs="+", default=None,
                    help="subset of Storm methods, e.g. INTERVAL_ITERATION TOPOLOGICAL")
    ap.add_argument("--storm-input", nargs="+", choices=("drn", "prism", "prism-drn"),
                    default=["drn", "prism"],
                    help="Storm's input: jostle's DRN export of the induced model, G(N) written "
                    "in PRISM and built by Storm, and/or Storm's own DRN export of that build "
                    "(same model, Storm's state order); default drn prism; the best counts")
    ap.add_argument("--workdir", type=Path, default=None,
                    help="where to write the DRN files (default: a temporary directory)")
    args = ap.parse_args(argv)
    import math

    for name in ("tol", "precision", "timeout"):
        x = getattr(args, name)
        if x is not None and not (math.isfinite(x) and x > 0):
            print(f"--{name} {x}: expected a finite number > 0", file=sys.stderr)
            return 2
    if any(N < 2 for N in args.sizes):
        print(f"--sizes {args.sizes}: expected grid sizes >= 2", file=sys.stderr)
        return 2
    try:
        import stormpy  # noqa: F401
    except ImportError:
        print("stormpy is not installed (pip install stormpy): the Storm comparison is skipped.")
        return 0
    methods = METHODS
    if args.methods:
        known = {m for m, _ in METHODS}
        bad = [m for m in args.methods if m not in known]
        if bad:
            print(f"unknown method(s) {bad}; expected some of {sorted(known)}", file=sys.stderr)
            return 2
        methods = [(m, e) for m, e in METHODS if m in args.methods]
    with tempfile.TemporaryDirectory(prefix="jostle-bench-") as tmp:
        work = args.workdir or Path(tmp)
        try:  # the DRN and PRISM files go there: checked before any work
            work.mkdir(parents=True, exist_ok=True)
            probe = work / ".jostle-bench-probe"
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            print(f"--workdir {work}: not a writable directory ({exc.strerror})",
                  file=sys.stderr)
            return 2
        print(f"python {sys.version.split()[0]}, pid {os.getpid()}, Storm methods: "
              f"{', '.join(m for m, _ in methods)}; per-method timeout {args.timeout:g} s; "
              f"Storm precision {args.precision:g} (relative), jostle tol "
              f"{args.tol if args.tol is not None else args.precision:g} (certified)",
              flush=True)
        for N in args.sizes:
            bench(N, timeout=args.timeout, precision=args.precision,
                  tol=args.tol if args.tol is not None else args.precision, methods=methods,
                  repeat=args.repeat if args.repeat is not None else (3 if N <= 300 else 1),
                  rounds=args.rounds if args.rounds is not None else (3 if N <= 300 else 1),
                  workdir=work, storm_inputs=args.storm_input)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
