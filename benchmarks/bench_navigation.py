"""Navigation wing speed: simulated robot steps per second and the discretised task's analysis.

Prints (1) robot steps/s of each strategy on a 512x512 world, vectorised over runs, against the
rate at which numpy's generator alone draws the same random numbers (the bound no simulator of
these laws can beat), and the issue's target of 10^6 steps/s/core; (2) the time to build and
analyse the 512x512 discretised task (certified expected steps) against the 30 s target.

    python benchmarks/bench_navigation.py [--size 512] [--runs 20000] [--steps 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from jostle.analysis import expected_steps
from jostle.continuous.navigation import builtin_world, nav_init, nav_step, navigation_params, navigation_task
from jostle.induced import induce
from jostle.strategy import uniform

_DRAWS = {"gradient": 0, "navfn": 0, "noise": 2, "rpp": 1, "feedback": 5}


def steps_per_second(params: object, runs: int, steps: int) -> float:
    rng = np.random.default_rng(0)
    state = nav_init(params, runs, rng)  # type: ignore[arg-type]
    t = time.perf_counter()
    for _ in range(steps):
        state, _done = nav_step(params, state, rng)  # type: ignore[arg-type]
    return runs * steps / (time.perf_counter() - t)


def rng_bound(draws: int, runs: int, steps: int) -> float:
    if draws == 0:
        return float("inf")
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    for _ in range(steps):
        rng.standard_normal((draws, runs))
    return runs * steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--runs", type=int, default=20_000)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args()
    world = builtin_world(f"u-trap-{args.size}")
    print(f"world u-trap-{args.size}: {int(world.free.sum())} free cells; {args.runs} runs x "
          f"{args.steps} steps")
    print(f"{'strategy':10s} {'steps/s':>12s} {'RNG bound':>12s} {'ratio':>7s} {'vs 1e6':>7s}")
    for name, kw in [("gradient", {}), ("navfn", {}), ("noise", {"eta": 8.0}), ("rpp", {"walk": 30}),
                     ("feedback", {})]:
        p = navigation_params(world, strategy=name, **kw)  # type: ignore[arg-type]
        sps = steps_per_second(p, args.runs, args.steps)
        bound = rng_bound(_DRAWS[name], args.runs, args.steps)
        ratio = sps / bound if np.isfinite(bound) else float("nan")
        print(f"{name:10s} {sps:12.3g} {bound:12.3g} {ratio:7.2f} {sps / 1e6:7.2f}")
    p = navigation_params(world, strategy="noise", eta=8.0)
    t = time.perf_counter()
    nt = navigation_task(p, sub=1)
    t_build = time.perf_counter() - t
    t = time.perf_counter()
    e = expected_steps(induce(nt.task, uniform(nt.task)), adversary="worst")
    t_solve = time.perf_counter() - t
    print(f"discretised noise task: {nt.task.n_states} states, {nt.task.model.nnz} transitions; build "
          f"{t_build:.2f} s, certified solve {t_solve:.2f} s (E = {e.start:.6g}); total "
          f"{t_build + t_solve:.2f} s against the 30 s target (ratio {(t_build + t_solve) / 30:.2f})")


if __name__ == "__main__":
    main()
