"""Throughput of the vectorised planar feedback-loop simulator (issue 4), and its Dask scaling.

Prints, measured in the same run:

* numpy's Gaussian sampling throughput (``Generator.standard_normal`` into a preallocated
  buffer), and the loop-iteration bound it implies at 4 Gaussians per iteration;
* the raw step function's throughput (one chunk of episodes stepped in place, no bookkeeping);
* the engine's throughput on whole chunks (compaction, censoring, first-success records);
* the ratio of each to the Gaussian bound and to the 10 M iterations/s/core target;
* with ``--dask``: wall-clock throughput of a sweep on a LocalCluster of 1, 2, ... workers.

Run: ``/work/venv/bin/python benchmarks/bench_plane.py [--dask] [--workers 1,2]``.
Iterations are episode-steps actually simulated (finished episodes are not counted).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from jostle.continuous.plane import FeedbackLoop, PlaneEpisodes, feedback_init, feedback_step
from jostle.mc.engine import WorkUnit, run_chunk, sweep

TARGET = 10e6  # loop iterations per second per core (issue 4)


def gaussian_rate(n: int, reps: int, rng: np.random.Generator) -> float:
    buf = np.empty((4, n))
    rng.standard_normal(out=buf)
    t = time.perf_counter()
    for _ in range(reps):
        rng.standard_normal(out=buf)
    return 4 * n * reps / (time.perf_counter() - t)


def raw_step_rate(params: PlaneEpisodes, n: int, reps: int, rng: np.random.Generator) -> float:
    state = feedback_init(params, n, rng)
    state, _ = feedback_step(params, state, rng)
    t = time.perf_counter()
    for _ in range(reps):
        state, _ = feedback_step(params, state, rng)
    return n * reps / (time.perf_counter() - t)


def chunk_rate(params: PlaneEpisodes, n: int, seed: int) -> tuple[float, float]:
    unit = WorkUnit(point=0, chunk=0, n_episodes=n, seed=np.random.SeedSequence(seed),
                    step=feedback_step, init=feedback_init, params=params, horizon=10**6)
    t = time.perf_counter()
    res = run_chunk(unit)
    dt = time.perf_counter() - t
    return res.episode_steps / dt, float(res.steps.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=32768, help="episodes per chunk")
    ap.add_argument("--reps", type=int, default=300, help="steps timed for the raw rate")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many timings")
    ap.add_argument("--dask", action="store_true", help="also time Dask LocalClusters")
    ap.add_argument("--workers", default="1,2", help="worker counts for --dask")
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    # A loop far from trivial: goal 0.5, start 10, step 1, thesis errors (mixed directed/random).
    params = PlaneEpisodes(FeedbackLoop(goal_radius=0.5, step=1.0), 10.0)
    g = max(gaussian_rate(args.batch, args.reps, rng) for _ in range(args.repeat))
    raw = max(raw_step_rate(params, args.batch, args.reps, rng) for _ in range(args.repeat))
    chunk = max(chunk_rate(params, args.batch, s)[0] for s in range(args.repeat))
    bound = g / 4
    print(f"numpy Gaussian sampling:   {g / 1e6:8.2f} M samples/s -> bound {bound / 1e6:6.2f} M "
          "iterations/s at 4 Gaussians per iteration")
    print(f"raw step function:         {raw / 1e6:8.2f} M iterations/s   "
          f"ratio to bound {raw / bound:5.3f}   to target {raw / TARGET:5.3f}")
    print(f"engine (whole chunks):     {chunk / 1e6:8.2f} M iterations/s   "
          f"ratio to bound {chunk / bound:5.3f}   to target {chunk / TARGET:5.3f}")
    if args.dask:
        import distributed

        points = [PlaneEpisodes(FeedbackLoop(goal_radius=gr, step=1.0), 10.0)
                  for gr in (0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)]
        kw = {"n_episodes": 2 * args.batch, "horizon": 10**6, "rng": 7,
              "chunk_size": args.batch}
        t = time.perf_counter()
        ref = sweep(feedback_step, feedback_init, points, **kw)
        total = sum(r.episode_steps for r in ref.results)
        serial = total / (time.perf_counter() - t)
        print(f"serial sweep ({len(points) * 2} chunks): {serial / 1e6:6.2f} M iterations/s (wall)")
        import dask

        env = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
        # as jostle's own LocalCluster does (mc/backends.py): keep numpy temporaries off mmap
        env["MALLOC_TRIM_THRESHOLD_"] = 2**28
        env["MALLOC_MMAP_THRESHOLD_"] = 2**25
        for w in (int(x) for x in args.workers.split(",")):
            t = time.perf_counter()
            with dask.config.set({"distributed.nanny.pre-spawn-environ": env}), \
                    distributed.LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                                             dashboard_address=None) as cluster:
                start = time.perf_counter() - t
                t = time.perf_counter()
                res = sweep(feedback_step, feedback_init, points, backend="dask",
                            scheduler=cluster.scheduler_address, **kw)
                dt = time.perf_counter() - t
            rate = total / dt
            same = all(np.array_equal(a.steps, b.steps) for a, b in zip(ref.results,
                                                                          res.results))
            print(f"dask LocalCluster {w} worker(s): {rate / 1e6:6.2f} M iterations/s (wall, "
                  f"cluster start {start:.1f} s excluded)   speedup vs serial "
                  f"{rate / serial:5.2f}   identical to serial: {same}")

if __name__ == "__main__":
    main()
