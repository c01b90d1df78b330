"""Benchmark: simulated peg insertions per minute on one core, and the camera model's cost.

Prints, measured in this run:

* insertions per minute of the default randomized loop (``run_trials``), against the target of
  10,000 per minute (issue 5), and the ratio;
* the per-motion cost of the vectorised camera model (``camera_reading`` on a batch), against
  the Shapely reference (``visible_region_shapely`` one pose at a time, which computes only the
  visible region, no edge matching), and the ratio.

Run: ``python benchmarks/bench_peg.py [--trials N]``.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numpy as np

from jostle.continuous.peg import PegParams, run_trials
from jostle.continuous.peg.geometry import visible_region_shapely
from jostle.continuous.peg.model import camera_reading

TARGET_PER_MINUTE = 10_000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    params = PegParams()

    run_trials(params, n_episodes=500, rng=args.seed)  # warm-up
    t0 = time.process_time()
    tr = run_trials(params, n_episodes=args.trials, rng=args.seed)
    cpu = time.process_time() - t0
    per_min = tr.n_trials / cpu * 60.0
    motions = int(tr.motions.sum())
    print(f"insertion runs: {tr.n_trials} in {cpu:.2f} s CPU ({motions} motions, "
          f"{motions / tr.n_trials:.2f} per run, {int(tr.inserted.sum())} inserted)")
    print(f"  {per_min:,.0f} runs per minute vs target {TARGET_PER_MINUTE:,}: "
          f"ratio {per_min / TARGET_PER_MINUTE:.1f}x; {cpu / motions * 1e6:.1f} us per motion "
          "(whole loop)")

    rng = np.random.default_rng(args.seed)
    n = 20_000
    poses = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(-10, 10, n),
                             rng.uniform(-0.05, 0.05, n)])
    camera_reading(params, poses[:100], rng=rng)
    t0 = time.process_time()
    camera_reading(params, poses, rng=rng)
    vec = (time.process_time() - t0) / n
    m = 1000
    t0 = time.process_time()
    for i in range(m):
        visible_region_shapely(params.rect, poses[i], params.camera, params.peg_height)
    ref = (time.process_time() - t0) / m
    print(f"camera model per motion: vectorised numpy {vec * 1e6:.2f} us (batch of {n}) vs "
          f"Shapely reference {ref * 1e6:.1f} us per pose (visible region only): "
          f"ratio {ref / vec:.1f}x")


if __name__ == "__main__":
    main()
