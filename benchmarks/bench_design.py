"""Design layer: what common random numbers buy, and serial against Dask on one sweep.

Prints (1) for the sieve's Monte-Carlo pass probability, the width of the 95% interval of the
difference between the two best hole widths, paired over common random numbers against unpaired
(the same replicates, pairing ignored), and their ratio; (2) the wall time of one exact sweep
(part-shape, 49 designs) on the serial backend and on a 2-worker Dask LocalCluster, with a check
that the two JSON outputs are identical.

    python benchmarks/bench_design.py
"""

from __future__ import annotations

import json
import time

from jostle.design import run
from jostle.mc.backends import DaskBackend


def main() -> None:
    mc = run("sieve-hole", objective="pass-probability", budget=64, episodes=1000,
             params=[("hole", ("1.5", "2.5"))], seed=1)
    ru = mc.runner_up or {}
    lo, hi = ru["difference_ci95"]
    ulo, uhi = ru["unpaired_difference_ci95"]
    print(f"sieve pass probability: best hole {mc.best_params['hole']:.4g} "
          f"p={mc.best_value:.4f}, runner-up hole {ru['params']['hole']:.4g}")
    print(f"  95% interval of the difference, paired (CRN): {hi - lo:.4g}; unpaired: {uhi - ulo:.4g}; "
          f"ratio unpaired/paired {(uhi - ulo) / (hi - lo):.2f}")
    t0 = time.perf_counter()
    serial = run("part-shape", budget=49, method="grid", seed=0)
    ts = time.perf_counter() - t0
    t0 = time.perf_counter()
    dask = run("part-shape", budget=49, method="grid", seed=0,
               backend=DaskBackend(n_workers=2, processes=True))
    td = time.perf_counter() - t0
    same = json.dumps(serial.to_dict()) == json.dumps(dask.to_dict())
    print(f"part-shape grid of 49: serial {ts:.2f} s, dask (2 workers, incl. cluster start) {td:.2f} s, "
          f"ratio {td / ts:.2f}; identical JSON: {same}")


if __name__ == "__main__":
    main()
