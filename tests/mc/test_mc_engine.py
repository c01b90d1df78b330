"""The batched Monte-Carlo engine: calibration, censoring, child seeds, resumable stores."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from jostle.continuous.plane import FeedbackLoop, PlaneEpisodes, feedback_init, feedback_step
from jostle.errors import ParameterError
from jostle.mc.engine import (
    GeometricParams,
    WorkUnit,
    geometric_init,
    geometric_step,
    run_chunk,
    simulate,
    sweep,
)


def test_geometric_mean_calibrated() -> None:
    # T ~ geometric(1/2): E[T] = 2, Var[T] = 2.  10^5 episodes, SE = sqrt(2/1e5) = 0.00447; a
    # 4.5-SE band fails falsely about 7e-6 of the time (design §2.11).
    res = simulate(geometric_step, geometric_init, GeometricParams(0.5), n_episodes=100_000,
                   horizon=10_000, rng=12345, chunk_size=8192)
    assert res.n_censored == 0 and not res.mean_is_lower_bound
    assert abs(res.mean - 2.0) <= 4.5 * math.sqrt(2.0 / 100_000)
    lo, hi = res.ci95
    assert lo < res.mean < hi and hi - lo == pytest.approx(2 * 1.96 * math.sqrt(2e-5), rel=0.02)
    # quantiles of geometric(1/2): median 1, 90% quantile 4 (P[T<=3] = 0.875 < 0.9 <= 0.9375)
    assert res.quantiles([0.5, 0.9]).tolist() == [1.0, 4.0]
    k, F = res.cdf()
    assert k[0] == 1 and abs(F[0] - 0.5) < 4.5 * math.sqrt(0.25 / 100_000)
    assert res.n_chunks == math.ceil(100_000 / 8192) and res.episode_steps == res.steps.sum()


def test_censoring_recorded_apart_from_success() -> None:
    # p = 0.01, horizon 50: P[censored] = 0.99^50 = 0.605; 4000 episodes, SE 0.0077 (4.5 SE band)
    res = simulate(geometric_step, geometric_init, GeometricParams(0.01), n_episodes=4000,
                   horizon=50, rng=1)
    frac = res.n_censored / res.n_episodes
    assert abs(frac - 0.99**50) < 4.5 * math.sqrt(0.605 * 0.395 / 4000)
    assert np.all(res.steps[~res.success] == 50)
    assert res.mean_is_lower_bound and res.mean < 1 / 0.01
    assert res.quantiles([0.9])[0] == math.inf
    s = res.summary()
    assert s["mean_is_lower_bound"] is True and s["n_censored"] == res.n_censored


def test_chunk_seeds_are_spawned_children() -> None:
    params = GeometricParams(0.3)
    res = simulate(geometric_step, geometric_init, params, n_episodes=250, horizon=1000, rng=99,
                   chunk_size=100)
    children = np.random.SeedSequence(99).spawn(3)
    parts = [run_chunk(WorkUnit(point=0, chunk=i, n_episodes=n, seed=children[i],
                                step=geometric_step, init=geometric_init, params=params,
                                horizon=1000))
             for i, n in enumerate((100, 100, 50))]
    assert np.array_equal(res.steps, np.concatenate([p.steps for p in parts]))
    # a sweep's point p uses child p of the root, then that child's children
    sw = sweep(geometric_step, geometric_init, [GeometricParams(0.5), params], n_episodes=250,
               horizon=1000, rng=99, chunk_size=100)
    alone = simulate(geometric_step, geometric_init, params, n_episodes=250, horizon=1000,
                     rng=np.random.SeedSequence(99).spawn(2)[1], chunk_size=100)
    assert np.array_equal(sw[1].steps, alone.steps)


def test_compaction_keeps_first_success() -> None:
    # The plane loop with compaction: every episode's recorded step is its first goal entry.
    params = PlaneEpisodes(FeedbackLoop(goal_radius=3.0, step=1.0), 6.0)
    unit = WorkUnit(point=0, chunk=0, n_episodes=3000, seed=np.random.SeedSequence(4),
                    step=feedback_step, init=feedback_init, params=params, horizon=5000)
    a = run_chunk(unit)
    b = run_chunk(WorkUnit(**{**unit.__dict__, "compact_fraction": 1.0}))  # never compacts
    # Compaction changes the batch shape and so the random stream: the two runs agree in
    # distribution only (difference of means within 4.5 standard errors).
    assert a.success.all() and b.success.all()
    assert a.episode_steps == a.steps.sum()
    assert abs(a.steps.mean() - b.steps.mean()) < 4.5 * math.sqrt(
        a.steps.var() / 3000 + b.steps.var() / 3000)


def test_same_seed_same_numbers_and_different_seed_differs() -> None:
    loop = FeedbackLoop(goal_radius=2.0, step=1.0)
    p = PlaneEpisodes(loop, 8.0)
    a = simulate(feedback_step, feedback_init, p, n_episodes=500, horizon=10**5, rng=5,
                 chunk_size=128)
    b = simulate(feedback_step, feedback_init, p, n_episodes=500, horizon=10**5, rng=5,
                 chunk_size=128)
    c = simulate(feedback_step, feedback_init, p, n_episodes=500, horizon=10**5, rng=6,
                 chunk_size=128)
    assert np.array_equal(a.steps, b.steps)
    assert not np.array_equal(a.steps, c.steps)


class _Interrupting:
    """A backend that stops after ``k`` results (simulating a killed sweep)."""

    name = "interrupting"

    def __init__(self, k: int) -> None:
        self.k = k
        self.calls = 0

    def map(self, func: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[Any]:
        for u in units:
            if self.calls >= self.k:
                raise KeyboardInterrupt
            self.calls += 1
            yield func(u)


class _Counting:
    name = "counting"

    def __init__(self) -> None:
        self.calls = 0

    def map(self, func: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[Any]:
        for u in units:
            self.calls += 1
            yield func(u)


def test_resumable_store(tmp_path: Path) -> None:
    points = [GeometricParams(0.2), GeometricParams(0.5)]
    kw: dict[str, Any] = {"n_episodes": 300, "horizon": 1000, "rng": 8, "chunk_size": 100}
    full = sweep(geometric_step, geometric_init, points, **kw)
    store = tmp_path / "store"
    with pytest.raises(KeyboardInterrupt):
        sweep(geometric_step, geometric_init, points, store=store,
              backend=_Interrupting(4), **kw)
    assert len(list(store.glob("*.npz"))) == 4
    counting = _Counting()
    resumed = sweep(geometric_step, geometric_init, points, store=store, backend=counting, **kw)
    assert counting.calls == 2 and resumed.n_loaded == 4 and resumed.n_computed == 2
    for x, y in zip(full.results, resumed.results):
        assert np.array_equal(x.steps, y.steps) and np.array_equal(x.success, y.success)
    again = _Counting()
    sweep(geometric_step, geometric_init, points, store=store, backend=again, **kw)
    assert again.calls == 0
    # no temporary files are left behind by the atomic writes
    assert not list(store.glob(".*tmp"))
    with pytest.raises(ParameterError, match="holds chunks of a different sweep"):
        sweep(geometric_step, geometric_init, points, store=store, **{**kw, "rng": 9})


def test_bad_arguments() -> None:
    with pytest.raises(ParameterError, match=re.escape("n_episodes=0")):
        simulate(geometric_step, geometric_init, GeometricParams(), n_episodes=0, horizon=5)
    with pytest.raises(ParameterError, match=re.escape("horizon=-1")):
        simulate(geometric_step, geometric_init, GeometricParams(), n_episodes=5, horizon=-1)
    with pytest.raises(ParameterError, match="expected one of serial, dask"):
        simulate(geometric_step, geometric_init, GeometricParams(), n_episodes=5, horizon=5,
                 backend="mpi")
    with pytest.raises(ParameterError, match="use backend='dask'"):
        simulate(geometric_step, geometric_init, GeometricParams(), n_episodes=5, horizon=5,
                 scheduler="tcp://x:1")
    with pytest.raises(ParameterError, match="points=\\[\\]"):
        sweep(geometric_step, geometric_init, [], n_episodes=5, horizon=5)
    with pytest.raises(ParameterError, match="success probability"):
        GeometricParams(0.0)


def _count_init(params: GeometricParams, n: int, rng: np.random.Generator, *,
                inputs: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, ...]:
    """Reference-model state with an integer label per episode (given, or 0)."""
    label = np.zeros(n, dtype=np.int64) if inputs is None else np.asarray(inputs[0])
    return (np.zeros(n), label)


def _count_step(params: GeometricParams, state: tuple[np.ndarray, ...], rng: np.random.Generator
                ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    count, label = state
    return (count + 1.0, label), np.asarray(rng.random(count.shape[0]) < params.p)


def test_keep_final_records_the_state_at_the_first_success() -> None:
    # The step counter in the state equals the recorded step for every finished episode, also
    # for those finished between compactions (their later steps are ignored), and equals the
    # horizon for censored ones; integer state components keep their dtype.
    labels = np.arange(1000, dtype=np.int64) * 7
    res = simulate(_count_step, _count_init, GeometricParams(0.05), n_episodes=1000, horizon=40,
                   rng=3, chunk_size=300, keep_final=True, inputs=(labels,))
    assert res.final is not None
    count, label = res.final
    assert 0 < res.n_censored < 1000
    np.testing.assert_array_equal(count, res.steps.astype(float))
    assert label.dtype == np.int64 and np.array_equal(label, labels)  # sliced per chunk, in order
    plain = simulate(_count_step, _count_init, GeometricParams(0.05), n_episodes=1000,
                     horizon=40, rng=3, chunk_size=300)
    assert plain.final is None and np.array_equal(plain.steps, res.steps)  # same stream


def test_keep_final_through_the_store(tmp_path: Path) -> None:
    kw: dict[str, Any] = {"n_episodes": 250, "horizon": 30, "rng": 8, "chunk_size": 100,
                          "keep_final": True}
    first = sweep(_count_step, _count_init, [GeometricParams(0.1)], store=tmp_path / "s", **kw)
    counting = _Counting()
    again = sweep(_count_step, _count_init, [GeometricParams(0.1)], store=tmp_path / "s",
                  backend=counting, **kw)
    assert counting.calls == 0 and again.n_loaded == 3
    assert again[0].final is not None and first[0].final is not None
    for a, b in zip(first[0].final, again[0].final):
        assert np.array_equal(a, b) and a.dtype == b.dtype
    # a store written without final states is another sweep, not silently reused
    with pytest.raises(ParameterError, match="holds chunks of a different sweep"):
        sweep(_count_step, _count_init, [GeometricParams(0.1)], store=tmp_path / "s",
              **{**kw, "keep_final": False})


def test_inputs_must_cover_every_episode() -> None:
    with pytest.raises(ParameterError, match=re.escape("expected a leading axis of n_episodes=5")):
        simulate(_count_step, _count_init, GeometricParams(), n_episodes=5, horizon=5,
                 inputs=(np.zeros(4),))
