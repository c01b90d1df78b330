"""The determinism contract across backends, worker counts and processes (design §2.3)."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap
from typing import Any

import numpy as np
import pytest

from jostle.continuous.plane import FeedbackLoop, PlaneEpisodes, feedback_init, feedback_step
from jostle.mc.backends import DaskBackend, SerialBackend, get_backend
from jostle.mc.engine import sweep

pytest.importorskip("distributed")

POINTS = [PlaneEpisodes(FeedbackLoop(goal_radius=g, step=1.0), 8.0) for g in (1.0, 3.0)]
KW: dict[str, Any] = {"n_episodes": 700, "horizon": 20_000, "rng": 2024, "chunk_size": 256}


def _digest(results: tuple) -> str:
    h = hashlib.sha256()
    for r in results:
        h.update(r.steps.tobytes())
        h.update(r.success.tobytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def serial_digest() -> str:
    return _digest(sweep(feedback_step, feedback_init, POINTS, **KW).results)


@pytest.mark.parametrize("workers", [1, 2])
def test_dask_threads_match_serial(serial_digest: str, workers: int) -> None:
    be = DaskBackend(n_workers=workers, processes=False)
    res = sweep(feedback_step, feedback_init, POINTS, backend=be, **KW)
    assert res.backend == "dask"
    assert _digest(res.results) == serial_digest


def test_dask_processes_match_serial(serial_digest: str) -> None:
    res = sweep(feedback_step, feedback_init, POINTS, backend="dask", n_workers=2, **KW)
    assert _digest(res.results) == serial_digest


def test_attach_to_existing_scheduler(serial_digest: str) -> None:
    import distributed

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        res = sweep(feedback_step, feedback_init, POINTS, backend="dask",
                    scheduler=cluster.scheduler_address, **KW)
        assert _digest(res.results) == serial_digest
        # jostle attached a client and left the cluster running
        with distributed.Client(cluster) as c:
            assert len(c.scheduler_info()["workers"]) == 1


def test_other_process_and_hash_seed(serial_digest: str) -> None:
    code = textwrap.dedent(f"""
        import hashlib
        from jostle.continuous.plane import (FeedbackLoop, PlaneEpisodes, feedback_init,
                                                  feedback_step)
        from jostle.mc.engine import sweep
        pts = [PlaneEpisodes(FeedbackLoop(goal_radius=g, step=1.0), 8.0) for g in (1.0, 3.0)]
        res = sweep(feedback_step, feedback_init, pts, **{KW!r})
        h = hashlib.sha256()
        for r in res.results:
            h.update(r.steps.tobytes()); h.update(r.success.tobytes())
        print(h.hexdigest())
    """)
    env = dict(os.environ, PYTHONHASHSEED="4321")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == serial_digest


def test_get_backend() -> None:
    assert isinstance(get_backend("serial"), SerialBackend)
    be = get_backend("dask", scheduler="tcp://127.0.0.1:1", n_workers=None)
    assert isinstance(be, DaskBackend) and be.scheduler == "tcp://127.0.0.1:1"
    custom = SerialBackend()
    assert get_backend(custom) is custom
    with pytest.raises(ValueError, match="n_workers=0"):
        DaskBackend(n_workers=0)
    assert list(DaskBackend().map(np.sqrt, [])) == []
