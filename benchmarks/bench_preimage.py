"""Benchmark: the vectorised generalised-damper simulation against one call per motion.

Prints motions per second for ``simulate_motion`` on a batch of sieve starts and for the same
motions simulated one at a time (the per-episode Python loop the design rules out), both measured
in this run, and their ratio.  Also times the exact strong-preimage polygon of the sieve.

    python benchmarks/bench_preimage.py [--n 20000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from jostle.continuous.preimage import VelocityCone, simulate_motion, strong_preimage
from jostle.continuous.preimage.sieve import flat_sieve_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=20000, help="motions in the batch")
    ap.add_argument("--n-loop", type=int, default=500, help="motions simulated one at a time")
    args = ap.parse_args()
    cone = VelocityCone.from_degrees(-90, 30)
    scene = flat_sieve_scene(hole=1.0, period=4.0, height=2.0, half_angle=cone.half_angle,
                             friction=1.0)
    gen = np.random.default_rng(0)
    starts = np.stack([gen.uniform(0, 4, args.n), gen.uniform(0, 2, args.n)], axis=1)
    vel = cone.sample(args.n, rng=gen)

    t0 = time.perf_counter()
    batch = simulate_motion(scene, starts, vel)
    t_batch = time.perf_counter() - t0
    k = min(args.n_loop, args.n)
    t0 = time.perf_counter()
    single = np.array([simulate_motion(scene, starts[i:i + 1], vel[i]).success[0]
                       for i in range(k)])
    t_loop = time.perf_counter() - t0
    if not np.array_equal(single, batch.success[:k]):
        raise SystemExit("batched and one-at-a-time simulations disagree")
    rate_b, rate_l = args.n / t_batch, k / t_loop
    print(f"vectorised batch : {rate_b:12.0f} motions/s ({args.n} motions, {t_batch:.3f} s)")
    print(f"one call a motion: {rate_l:12.0f} motions/s ({k} motions, {t_loop:.3f} s)")
    print(f"speed-up          {rate_b / rate_l:12.1f} x")
    t0 = time.perf_counter()
    sp = strong_preimage(scene, cone)
    t_sp = time.perf_counter() - t0
    print(f"strong preimage polygon: {t_sp * 1e3:.1f} ms (area {sp.area:.6g}; triangle "
          f"a^2/(4 tan 30deg) = {1 / (4 * math.tan(math.radians(30))):.6g} per hole)")


if __name__ == "__main__":
    main()
