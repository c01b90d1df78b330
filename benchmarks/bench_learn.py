"""Benchmark: learning from logged steps, and interval-model analysis against point analysis.

1. Writes a CSV log of ``--steps`` steps (a biased random walk on ``--ring`` states with the
   goal at 0, two actions), then times ``count_transitions`` (vectorised block parser and
   ``np.unique`` counting) and ``learn_task``; checks the counts against the number of rows.
2. On the learned task, times ``interval_expected_steps`` (worst and best, certified) against
   ``jostle.analysis.expected_steps`` on the same induced model with the point distributions,
   and prints the ratio (target: within 2x).

    python benchmarks/bench_learn.py [--steps 10000000] [--ring 200]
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=10_000_000)
    ap.add_argument("--ring", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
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
        t0 = time.perf_counter()
        w = interval_expected_steps(im, adversary="worst", qual=qual, tol=1e-6)
        t_w = time.perf_counter() - t0
        t0 = time.perf_counter()
        b = interval_expected_steps(im, adversary="best", qual=qual, tol=1e-6)
        t_b = time.perf_counter() - t0
        t0 = time.perf_counter()
        pw = expected_steps(lt.induced, adversary="worst", tol=1e-6)
        t_p = time.perf_counter() - t0
        ratio = t_w / t_p
        print(f"[{bound}, support=observed] learn_task {t_learn:.2f} s; {lt.task.n_states} states, "
              f"{im.ambiguity.nnz:,} set entries")
        print(f"  interval qualitative {t_q:.3f} s; worst {t_w:.3f} s ({w.n_iter} evaluations), "
              f"best {t_b:.3f} s ({b.n_iter} iterations); point expected_steps {t_p:.3f} s; "
              f"worst/point = {ratio:.1f}x (target <= 2x)")
        print(f"  max over starts: point {pw.start:.4g}, band [{b.start:.4g}, {w.start:.4g}]")
    # the same sparsity: point intervals l = u = p on the nominal rows
    m = lt.induced.model
    pim = IntervalModel(lt.induced, IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob))
    t0 = time.perf_counter()
    pv = interval_expected_steps(pim, adversary="worst", tol=1e-6)
    t_i = time.perf_counter() - t0
    t0 = time.perf_counter()
    ev = expected_steps(lt.induced, adversary="worst", tol=1e-6)
    t_e = time.perf_counter() - t0
    print(f"point intervals (same rows): interval analysis {t_i:.3f} s (incl. qualitative), "
          f"engine {t_e:.3f} s, ratio {t_i / t_e:.1f}x; values agree to "
          f"{_rel_diff(pv.values, ev.values):.1e}")


if __name__ == "__main__":
    main()
