"""Benchmark: learning from logged steps, and interval-model analysis against point analysis.

1. Writes a CSV log of ``--steps`` steps (a biased random walk on ``--ring`` states with the
   goal at 0, two actions), then times ``count_transitions`` (vectorised block parser and
   ``np.unique`` counting) and ``learn_task``; checks the counts against the number of rows.
2. On the learned task, times ``interval_expected_steps`` (worst and best, certified) against
   ``jostle.analysis.expected_steps`` (worst and best) on the same induced model with the point
   distributions, and prints the ratios (target: within 2x).
3. ``--compare``: the same comparison on larger models (the grid family G(N) and a biased walk),
   each with point intervals ``[p, p]`` and with intervals ``[p - w, p + w]`` (w = 0.02, 0.05;
   clipped), timing
   the whole analysis on both sides (qualitative sets included; a fresh model each run, so no
   cache is reused; best of ``--repeat`` interleaved runs, as the machine may be shared).

    python benchmarks/bench_learn.py [--steps 10000000] [--ring 200] [--compare] [--repeat 5]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from jostle.analysis import expected_steps
from jostle.analysis.interval import IntervalModel, interval_expected_steps, interval_qualitative
from jostle.errors import ConvergenceError
from jostle.learn import count_transitions, learn_task
from jostle.model.ambiguity import IntervalSet


def _write_log(path: Path, n_steps: int, ring: int, rng: np.random.Generator) -> None:
    """Episodes on a line 0..ring-1 (reflecting at the end): 'fast' steps towards the goal s0 w.p.
    0.7 (else away), 'slow' w.p. 0.55."""
    block = min(n_steps, 1_000_000)
    # one block of transitions, written repeatedly with fresh episode ids
    s = rng.integers(1, ring, block)
    a = rng.integers(0, 2, block)
    down = rng.random(block) < np.where(a == 0, 0.7, 0.55)
    t = np.minimum(s + np.where(down, -1, 1), ring - 1)
    ep = np.arange(block) // 20
    stp = np.arange(block) % 20
    acts = np.array(["fast", "slow"])
    with path.open("w") as fh:
        fh.write("episode,step,state,action,next_state\n")
        written = 0
        r = 0
        while written < n_steps:
            k = min(block, n_steps - written)
            lines = [f"r{r}e{ep[i]},{stp[i]},s{s[i]},{acts[a[i]]},s{t[i]}" for i in range(k)]
            fh.write("\n".join(lines) + "\n")
            written += k
            r += 1


def _rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    fin = np.isfinite(b)
    if not (np.isfinite(a) == fin).all():
        return float("inf")
    return float(np.max(np.abs(a[fin] - b[fin]) / np.maximum(1.0, b[fin]), initial=0.0))


def _best_of(fns: list, repeat: int) -> list[float]:
    """Best wall time of each function over ``repeat`` interleaved rounds."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, f in enumerate(fns):
            t0 = time.perf_counter()
            f()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def _compare(repeat: int) -> None:
    """Interval analysis against the point engine on the same induced models (section 3): the
    worst case against the point engine's worst case, the best against its best."""
    import jostle.tasks
    from jostle.induced import induce
    from jostle.strategy import uniform

    print("interval analysis vs point engine, same induced model (qualitative sets included; "
          f"best of {repeat})")
    print(f"  {'model':<32}{'states':>8}{'point':>9}{'interval':>10}{'worst':>7}"
          f"{'point':>9}{'interval':>10}{'best':>7}  agree")
    for label, task in (("grid G(30)", jostle.tasks.grid(30)), ("grid G(100)", jostle.tasks.grid(100)),
                        ("grid G(150)", jostle.tasks.grid(150)),
                        ("walk n=2000, p=3/5", jostle.tasks.random_walk(2000, "3/5")),
                        ("walk n=20000, p=3/5", jostle.tasks.random_walk(20000, "3/5"))):
        ind = induce(task, uniform(task))
        m = ind.model
        for wlabel, w in (("[p,p]", 0.0), ("[p-.02,p+.02]", 0.02), ("[p-.05,p+.05]", 0.05)):
            lo, hi = np.maximum(m.prob - w, 0.0), np.minimum(m.prob + w, 1.0)
            fns = []
            for adv in ("worst", "best"):
                def interval(lo: np.ndarray = lo, hi: np.ndarray = hi, ind: object = ind,
                             adv: str = adv) -> object:
                    m = ind.model  # type: ignore[attr-defined]
                    im = IntervalModel(ind, IntervalSet(m.n_states, m.row_ptr, m.succ, lo, hi))  # type: ignore[arg-type]
                    return interval_expected_steps(im, adversary=adv, tol=1e-6)

                def point(ind: object = ind, adv: str = adv) -> object:
                    return expected_steps(ind, adversary=adv, tol=1e-6)  # type: ignore[arg-type]

                fns += [point, interval]
            t_pw, t_iw, t_pb, t_ib = _best_of(fns, repeat)
            agree = ""
            if w == 0.0:
                agree = ", ".join(f"{_rel_diff(fns[i + 1]().values, fns[i]().values):.1e}"  # type: ignore[attr-defined]
                                  for i in (0, 2))
            print(f"  {label + ' ' + wlabel:<32}{m.n_states:>8}{t_pw:>8.3f}s{t_iw:>9.3f}s"
                  f"{t_iw / t_pw:>6.2f}x{t_pb:>8.3f}s{t_ib:>9.3f}s{t_ib / t_pb:>6.2f}x  {agree}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=10_000_000)
    ap.add_argument("--ring", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compare", action="store_true",
                    help="also compare on larger models (grid, walk), point and wide intervals")
    ap.add_argument("--repeat", type=int, default=5, help="timing rounds (best kept)")
    args = ap.parse_args()
    # numba's compiled kernels loaded before timing, for both sides (as bench_models does):
    # otherwise whether a small model takes the compiled or the NumPy paths depends on whether
    # a larger model loaded them earlier in the process (jostle.analysis._topo.use_kernels_for)
    from jostle.analysis import _kernels

    _kernels.warm()
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "log.csv"
        t0 = time.perf_counter()
        _write_log(path, args.steps, args.ring, rng)
        t_write = time.perf_counter() - t0
        size = path.stat().st_size
        t0 = time.perf_counter()
        counts = count_transitions(path)
        t_count = time.perf_counter() - t0
    assert int(counts.count.sum()) == args.steps == counts.n_steps
    print(f"log: {args.steps:,} steps, {size / 1e6:.0f} MB (written in {t_write:.1f} s)")
    print(f"count_transitions: {t_count:.2f} s  ({args.steps / t_count / 1e6:.2f} M steps/s; "
          f"target 1e7 steps < 30 s)")
    for bound in ("weissman", "clopper-pearson"):
        t0 = time.perf_counter()
        try:  # sets over all states: the adversary may send mass to the far end of the line
            full = learn_task(counts, ["s0"], bound=bound)
            wf = interval_expected_steps(full.interval_model, adversary="worst", tol=1e-6)
            print(f"[{bound}, support=states] worst case from the start {wf.start:.4g}")
        except ConvergenceError as e:
            print(f"[{bound}, support=states] worst case not computable in float64: {e}")
        lt = learn_task(counts, ["s0"], bound=bound, support="observed")
        t_learn = time.perf_counter() - t0
        im = lt.interval_model
        t0 = time.perf_counter()
        qual = interval_qualitative(im)
        t_q = time.perf_counter() - t0
        w = interval_expected_steps(im, adversary="worst", qual=qual, tol=1e-6)
        b = interval_expected_steps(im, adversary="best", qual=qual, tol=1e-6)
        pw = expected_steps(lt.induced, adversary="worst", tol=1e-6)

        def fresh(lt: object = lt) -> IntervalModel:
            return IntervalModel(lt.induced, lt.ambiguity)  # type: ignore[attr-defined]

        t_w, t_b, t_p, t_pb = _best_of(
            [lambda: interval_expected_steps(fresh(), adversary="worst", tol=1e-6),
             lambda: interval_expected_steps(fresh(), adversary="best", tol=1e-6),
             lambda lt=lt: expected_steps(lt.induced, adversary="worst", tol=1e-6),
             lambda lt=lt: expected_steps(lt.induced, adversary="best", tol=1e-6)], args.repeat)
        print(f"[{bound}, support=observed] learn_task {t_learn:.2f} s; {lt.task.n_states} states, "
              f"{im.ambiguity.nnz:,} set entries")
        print(f"  interval qualitative {t_q:.3f} s; worst {t_w:.4f} s ({w.n_iter} evaluations), "
              f"best {t_b:.4f} s ({b.n_iter} iterations), both with their qualitative sets; point "
              f"expected_steps worst {t_p:.4f} s, best {t_pb:.4f} s; worst/point = "
              f"{t_w / t_p:.2f}x, best/point = {t_b / t_pb:.2f}x (target <= 2x)")
        print(f"  max over starts: point {pw.start:.4g}, band [{b.start:.4g}, {w.start:.4g}]")
    # the same sparsity: point intervals l = u = p on the nominal rows
    m = lt.induced.model
    pim = IntervalModel(lt.induced, IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob))
    pv = interval_expected_steps(pim, adversary="worst", tol=1e-6)
    ev = expected_steps(lt.induced, adversary="worst", tol=1e-6)
    t_i, t_e = _best_of(
        [lambda: interval_expected_steps(
            IntervalModel(lt.induced, IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob)),
            adversary="worst", tol=1e-6),
         lambda: expected_steps(lt.induced, adversary="worst", tol=1e-6)], args.repeat)
    print(f"point intervals (same rows): interval analysis {t_i:.4f} s (incl. qualitative), "
          f"engine {t_e:.4f} s, ratio {t_i / t_e:.2f}x; values agree to "
          f"{_rel_diff(pv.values, ev.values):.1e}")
    if args.compare:
        _compare(args.repeat)

if __name__ == "__main__":
    main()
