"""Benchmark: the compiled topological engine (extra ``jit``) against the NumPy/SciPy engine.

The measurement behind making numba an optional extra (design: "numba if measurement says so"):
the same queries on the same DRN models, solved in two child processes, one with the kernels
and one with ``JOSTLE_NO_JIT=1`` (the policy-iteration engine of :mod:`jostle.analysis.expected`
alone).  Each child loads the model, warms its libraries, then times ``--repeat`` solves on
freshly built induced models (CPU time, best of the repeats).  Printed per model and query: both
times, the ratio numpy/compiled (> 1: the kernels are faster) and the largest relative difference
between the two engines' values (both certified to ``--tol``); then the geometric mean.

    python benchmarks/bench_jit.py [--dir DIR] [--only NAME ...] [--repeat 5] [--tol 1e-9]

Models come from ``benchmarks/prep_models.py`` (DRN files in ``~/.cache/jostle-models``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_DIR = Path("~/.cache/jostle-models").expanduser()
DEFAULT_MODELS = ("consensus.2-16", "csma.2-4", "wlan.1-0", "firewire.false-3-200", "beb.3-4-3",
                  "tireworld.17", "zeroconf.20-8-true", "rabin.3", "eajs.2-100-5")
QUERIES = ("Pmin", "Rmax", "Rmin", "plan")

_CHILD = r"""
import json, sys, time
import numpy as np
path, repeat, tol = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
from jostle.analysis import _kernels
_kernels.warm()
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.induced import induce
from jostle.io.explicit import read_drn
from jostle.planning.optimal import plan_min_expected
from jostle.strategy import uniform
adv = read_drn(path, goal="goal").task
act = read_drn(path, goal="goal", choices="actions").task
out = {}
for q in ("Pmin", "Rmax", "Rmin", "plan"):
    best, vals = float("inf"), None
    for _ in range(repeat):
        ind = induce(adv, uniform(adv))
        t0 = time.process_time()
        if q == "Pmin":
            vals = reach_probability(ind, tol=tol).values
        elif q == "plan":
            vals = plan_min_expected(act, tol=tol).values
        else:
            vals = expected_steps(ind, adversary="worst" if q == "Rmax" else "best",
                                  tol=tol).values
        best = min(best, time.process_time() - t0)
    out[q] = {"time": best, "values": [None if not np.isfinite(x) else float(x) for x in vals]}
print(json.dumps(out))
"""


def _child(path: Path, repeat: int, tol: float, jit: bool) -> dict[str, Any]:
    env = dict(os.environ)
    env.pop("JOSTLE_NO_JIT", None)
    if not jit:
        env["JOSTLE_NO_JIT"] = "1"
    res = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(repeat), str(tol)],
                         capture_output=True, text=True, env=env, check=True)
    return dict(json.loads(res.stdout.strip().splitlines()[-1]))


def _max_rel(a: list[float | None], b: list[float | None]) -> float:
    x = np.array([np.inf if v is None else v for v in a])
    y = np.array([np.inf if v is None else v for v in b])
    if not (np.isfinite(x) == np.isfinite(y)).all():
        return math.inf
    f = np.isfinite(x)
    if not f.any():
        return 0.0
    return float((np.abs(x[f] - y[f]) / np.maximum(1.0, np.abs(y[f]))).max())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", type=Path, default=DEFAULT_DIR)
    ap.add_argument("--only", nargs="+", default=list(DEFAULT_MODELS))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--tol", type=float, default=1e-9)
    args = ap.parse_args(argv)
    ratios: list[float] = []
    print(f"compiled kernels vs the NumPy/SciPy engine; CPU time, best of {args.repeat}; "
          f"tol {args.tol:g}")
    for name in args.only:
        path = args.dir / f"{name}.drn"
        if not path.is_file():
            print(f"{name}: no {path} (run benchmarks/prep_models.py)")
            continue
        fast = _child(path, args.repeat, args.tol, True)
        slow = _child(path, args.repeat, args.tol, False)
        for q in QUERIES:
            tf, ts = fast[q]["time"], slow[q]["time"]
            r = ts / tf if tf > 0 else math.inf
            ratios.append(r)
            print(f"  {name:<22} {q:<5} numpy {ts * 1e3:9.2f} ms | compiled {tf * 1e3:9.2f} ms | "
                  f"numpy/compiled {r:7.2f} | max rel diff "
                  f"{_max_rel(fast[q]['values'], slow[q]['values']):.1e}", flush=True)
    if ratios:
        gm = math.exp(sum(math.log(r) for r in ratios) / len(ratios))
        print(f"geometric mean numpy/compiled over {len(ratios)} (model, query) pairs: {gm:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
