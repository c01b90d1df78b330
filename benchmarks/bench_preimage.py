"""Benchmark: the vectorised generalised-damper simulation against one call per motion.

Prints motions per second for ``simulate_motion`` on a batch of sieve starts and for the same
motions simulated one at a time (the per-episode Python loop the design rules out), both measured
in this run, and their ratio.  Also times the exact strong-preimage polygon of the sieve, and the
gears' collision test: the vectorised swept-region test (envelopes and an outer minimum) against a
step-by-step shapely sweep of the same orientation pairs, with their agreement.

    python benchmarks/bench_preimage.py [--n 20000] [--gear-pairs 40]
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
    ap.add_argument("--gear-pairs", type=int, default=40,
                    help="orientation pairs swept step by step with shapely (gears)")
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
    _bench_gears(args.gear_pairs)


def _bench_gears(k: int) -> None:
    """Swept-region test on the default 128x128 cell against a shapely step sweep (0.02 m)."""
    import shapely

    from jostle.continuous.preimage.gear_geometry import GearModel, clearance
    from jostle.continuous.preimage.gears import analyse_gears

    g = GearModel((20, 30), backlash=0.5)
    t0 = time.perf_counter()
    res = analyse_gears(g, rng=0)
    t_grid = time.perf_counter() - t0
    print(f"gears 20x30: analyse_gears on {res.grid}x{res.grid} cells, dy={res.dy:g}: "
          f"{t_grid:.2f} s ({res.grid ** 2 / t_grid:.0f} orientation pairs/s), p = {res.p:.5f}")
    gen = np.random.default_rng(1)
    al = gen.uniform(0, 2 * math.pi / 20, k)
    be = (math.pi + gen.uniform(-0.5, 0.5, k) - 20 * al) / 30
    a = g.centre_distance
    steps = np.arange(a, g.tip_radius(0) + g.tip_radius(1) + 0.02, 0.02)
    t0 = time.perf_counter()
    hit = []
    for x, y in zip(al, be):
        g1, g2 = g.outline(0, float(x)), g.outline(1, float(y))
        shapely.prepare(g1)
        hit.append(any(shapely.relate_pattern(g1, shapely.affinity.translate(g2, float(d), 0.0),
                                              "T********") for d in steps))
    t_step = time.perf_counter() - t0
    t0 = time.perf_counter()
    gap = np.array([clearance(g, [x], [y])[0, 0] for x, y in zip(al, be)])
    t_one = time.perf_counter() - t0
    near = np.abs(gap) < 0.02
    agree = int(np.sum((np.array(hit) == (gap < 0)) | near))
    print(f"shapely step sweep ({steps.size} steps): {k / t_step:10.1f} pairs/s; swept-region "
          f"test one pair a call: {k / t_one:8.1f} pairs/s; agree on {agree}/{k} "
          f"({int(near.sum())} within one step of contact)")


if __name__ == "__main__":
    main()
