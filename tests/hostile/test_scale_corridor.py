"""Scale (issue 12 item 7): corridor task files through ``jostle analyze FILE --json``.

The drift-free corridor of n states takes about 2 n^2 expected steps (10^10 at n = 10^5); its
time to success used to propagate 10^5 steps (80 s).  Now the exact curve stops at a work budget
and a certified geometric tail carries the rest.  Golden values: the closed forms of
:func:`_corridor.corridor_expected_steps`, and for the tail the drift-free walk's Perron root
``1 - lambda_1 ~ pi^2 / (8 n^2)`` with the coefficient ``4 / pi`` of a start at the reflecting
end (the heat equation's first mode, Feller vol. I §XIV.5).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest
from _corridor import corridor_expected_steps, write_corridor

from jostle.analysis import analyze
from jostle.cli import main
from jostle.induced import induce
from jostle.io.files import load_task
from jostle.strategy import uniform


def _analyze_json(path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[dict, float]:
    t0 = time.perf_counter()
    rc = main(["analyze", str(path), "--json", *extra])
    seconds = time.perf_counter() - t0
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out), seconds


@pytest.mark.parametrize(("p", "tol"), [("3/5", "1e-9"), ("1/2", "1e-7")])
def test_corridor_10k_analyze(tmp_path: Path, capsys: pytest.CaptureFixture[str], p: str,
                              tol: str) -> None:
    n = 10_000
    path = write_corridor(tmp_path / "c.toml", n, p)
    doc, seconds = _analyze_json(path, capsys, "--tol", tol)
    want = float(corridor_expected_steps(n, p))
    assert doc["start"]["expected_steps_worst"] == pytest.approx(want, rel=float(tol))
    assert doc["start"]["expected_steps_best"] == pytest.approx(want, rel=float(tol))
    assert doc["start"]["p_reach_worst"] == 1.0
    assert seconds < 60, f"jostle analyze on {n} states took {seconds:.1f} s"


def test_corridor_10k_drift_free_tail(tmp_path: Path) -> None:
    n = 10_000
    task = load_task(write_corridor(tmp_path / "c.toml", n, "1/2"))
    a = analyze(induce(task, uniform(task)), tol=1e-7)
    t0 = time.perf_counter()
    d = a.time_to_success()
    seconds = time.perf_counter() - t0
    tm = d.tail_model
    assert tm is not None and tm.consistent and d.horizon < 10**5
    m = n - 1
    assert d.mean == pytest.approx(m * (m + 1), rel=1e-7)
    # Perron root of the walk absorbed at 0, reflecting with a hold at m: cos(theta) with
    # theta (m + 1/2) = pi/2 (first-step analysis of sin(theta i)), so 1 - lambda = 1 - cos theta
    theta = math.pi / (2 * m + 1)
    lo, hi = tm.decay_bounds
    assert lo <= 1 - math.cos(theta) <= hi
    assert math.exp(tm.log_coef) == pytest.approx(4 / math.pi, rel=1e-3)
    # the median of S(t) ~ (4/pi) lambda^t (higher modes: 1e-4 relative there)
    median = math.log(8 / math.pi) / -math.log(math.cos(theta))
    assert d.quantile(0.5) == pytest.approx(median, rel=1e-3)
    lo_q, hi_q = d.quantile_bounds(0.5)
    assert lo_q <= d.quantile(0.5) <= hi_q
    assert seconds < 20, f"time to success took {seconds:.1f} s"


@pytest.mark.slow
@pytest.mark.parametrize(("p", "tol"), [("3/5", "1e-9"), ("1/2", "1e-7")])
def test_corridor_100k_analyze(tmp_path: Path, capsys: pytest.CaptureFixture[str], p: str,
                               tol: str) -> None:
    n = 100_000
    path = write_corridor(tmp_path / "c.toml", n, p)
    doc, seconds = _analyze_json(path, capsys, "--tol", tol)
    want = float(corridor_expected_steps(n, p))
    assert doc["start"]["expected_steps_worst"] == pytest.approx(want, rel=float(tol))
    assert doc["start"]["expected_steps_best"] == pytest.approx(want, rel=float(tol))
    print(f"jostle analyze, {n}-state corridor p={p}: {seconds:.1f} s")
    # 4.4 s from a fresh process on a shared 2-core machine (docs/taskfile.md); was > 120 s
    assert seconds < 30, f"jostle analyze on {n} states took {seconds:.1f} s"
