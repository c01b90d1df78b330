"""Benchmark: the parts wing against the targets of issue 13 and against brute force.

Prints, measured in this run:

* the exact resting distribution of a random 100-vertex polygon (target < 10 ms), with and
  without building the part (validation, hull), against a brute-force descent on a 2^16 grid of
  directions, and the ratio;
* Goldberg's shortest squeeze plan of a random 50-gon (target < 1 s), and, on a 12-gon, against
  jostle's guaranteed planner over knowledge states on the same discretised problem, and the ratio;
* pymunk drops per second on one core (target >= 1,000/s), default drop parameters.

Run: ``python benchmarks/bench_parts.py [--drops N]``.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import time

import numpy as np

from jostle.continuous.parts import Part, resting_distribution, squeeze_function, squeeze_plan
from jostle.continuous.parts.support import radius_function


def _star(n: int, seed: int, jitter: float = 0.4) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = 1 + jitter * rng.random(n)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def _best(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def _grid_rest(part: Part, n: int = 1 << 16) -> np.ndarray:
    th = (np.arange(n) + 0.5) * 2 * np.pi / n
    r = radius_function(part.hull_vertices, part.com, th)
    idx = np.arange(n)
    nb = np.stack([(idx - 1) % n, idx, (idx + 1) % n])
    nxt = nb[np.argmin(r[nb], axis=0), idx]
    for _ in range(18):
        nxt = nxt[nxt]
    return np.bincount(np.unique(nxt, return_inverse=True)[1]) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drops", type=int, default=2000)
    args = ap.parse_args()

    v100 = _star(100, 0)
    part = Part("star-100", v100)
    t_rest = _best(lambda: resting_distribution(part), 50)
    t_both = _best(lambda: resting_distribution(Part("star-100", v100)), 50)
    t_grid = _best(lambda: _grid_rest(part), 3)
    print(f"resting distribution, 100-vertex polygon: {t_rest * 1e3:.2f} ms (part built), "
          f"{t_both * 1e3:.2f} ms with validation and hull; target < 10 ms")
    print(f"  brute-force descent on 2^16 directions: {t_grid * 1e3:.1f} ms; ratio "
          f"{t_grid / t_rest:.0f}x")

    p50 = Part("star-50", _star(50, 1, 0.6))
    t_plan = _best(lambda: squeeze_plan(p50), 10)
    plan = squeeze_plan(p50)
    print(f"squeeze plan, 50-gon: {t_plan * 1e3:.2f} ms for {plan.length} squeezes over "
          f"{plan.squeeze.n_steps} stable orientations per period; target < 1 s")
    try:
        from jostle.continuous.parts import squeeze_task
        from jostle.planning import plan_guaranteed

        p12 = Part("star-12", _star(12, 4, 0.6))
        s12 = squeeze_function(p12)
        t_g = _best(lambda: squeeze_plan(s12), 10)
        t_p = _best(lambda: plan_guaranteed(squeeze_task(s12)), 3)
        print(f"  12-gon: Goldberg {t_g * 1e3:.2f} ms, guaranteed planner {t_p * 1e3:.1f} ms "
              f"(same length {squeeze_plan(s12).length} == "
              f"{plan_guaranteed(squeeze_task(s12)).bound:g}); ratio {t_p / t_g:.0f}x")
    except ImportError:  # pragma: no cover
        pass

    try:
        from jostle.continuous.parts import builtin_part
        from jostle.continuous.parts.physics import physical_distribution

        rect = builtin_part("rectangle-2x1")
        t_phys = _best(lambda: physical_distribution(rect, n_drops=args.drops, rng=0), 1)
        rate = args.drops / t_phys
        print(f"pymunk drops: {rate:.0f} per second on one core ({args.drops} drops, default "
              f"parameters); target >= 1,000/s; ratio {rate / 1000:.2f}")
    except ImportError:
        print("pymunk drops: skipped (pymunk not installed; extra 'physics')")


if __name__ == "__main__":
    main()
