"""The interval engine's fast paths against plain reference implementations.

* the cached, bucketed inner problem (:class:`jostle.analysis.interval._Inner`) against
  :meth:`IntervalSet.extreme` / :meth:`L1BallSet.extreme` (one sort of all entries per call),
  over sequences of value vectors so that kept orders are reused and partly invalidated;
* the qualitative sets (guess-and-verify, layered attractor, compiled searches) against the
  one-pass-per-round fixpoints, under uniform and under deterministic strategies (pairs the
  strategy never executes must not count).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from tests._interval_tasks import random_interval_task

from jostle.analysis.interval import (
    IntervalModel,
    _forced_layered,
    _Graph,
    _Inner,
    _qualitative_reference,
    interval_qualitative,
)
from jostle.induced import induce
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.model.sparse import STAY_ACTION
from jostle.strategy import uniform
from jostle.strategy.tabular import StationaryStrategy

SETS = ("possible", "trap", "avoidable", "almost_sure", "almost_sure_some")


def _random_sets(rng: np.random.Generator) -> tuple[IntervalSet, L1BallSet]:
    nr = int(rng.integers(1, 30))
    sizes = rng.integers(1, 12, nr)
    n = 15
    ptr = np.concatenate([[0], np.cumsum(sizes)])
    succ = np.concatenate([np.sort(rng.choice(n, k, replace=False)) for k in sizes])
    lo: list[float] = []
    hi: list[float] = []
    c: list[float] = []
    for k in sizes:
        while True:
            mid = rng.dirichlet(np.ones(k))
            w = rng.uniform(0, 0.3, k) * rng.integers(0, 2, k)
            low = np.clip(mid - w, 0, 1) * rng.integers(0, 2, k)
            up = np.clip(mid + w, 0, 1)
            if rng.random() < 0.2:
                low = up = mid
            if low.sum() <= 1 <= up.sum():
                break
        lo += low.tolist()
        hi += up.tolist()
        c += (mid / mid.sum()).tolist()
    radius = rng.uniform(0, 1, nr) * rng.integers(0, 2, nr)
    return IntervalSet(n, ptr, succ, lo, hi), L1BallSet(n, ptr, succ, c, radius)


@pytest.mark.parametrize("seed", range(60))
def test_inner_equals_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for aset in _random_sets(rng):
        inner = _Inner(aset)
        v = rng.random(aset.n_states)
        for step in range(6):
            if step % 2:  # small changes: most kept orders stay valid
                v = v + rng.normal(0, 0.05, aset.n_states) * (rng.random(aset.n_states) < 0.2)
            else:
                v = rng.integers(0, 4, aset.n_states).astype(float)  # ties
            if step == 4:
                v[rng.integers(aset.n_states)] = np.inf
            for maximize in (True, False):
                got = inner.extreme(v, maximize=maximize)
                want = aset.extreme(v, maximize=maximize)
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
                sums = np.add.reduceat(got, aset.row_ptr[:-1])
                np.testing.assert_allclose(sums, 1.0, atol=1e-12)


def _deterministic(task: object, rng: np.random.Generator) -> StationaryStrategy:
    m = task.model  # type: ignore[attr-defined]
    rr, cc = [], []
    for s in range(m.n_states):
        acts = [int(a) for a in m.pair_action[m.state_ptr[s]:m.state_ptr[s + 1]] if a != STAY_ACTION]
        if acts and not task.goal[s]:  # type: ignore[attr-defined]
            rr.append(s)
            cc.append(acts[int(rng.integers(len(acts)))])
    return StationaryStrategy("det", "state", sp.csr_array((np.ones(len(rr)), (rr, cc)),
                                                           shape=(m.n_states, m.n_actions)))


@pytest.mark.parametrize("seed", range(80))
def test_qualitative_equals_fixpoint_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    task, iset, _ = random_interval_task(seed, max_choices=3)
    ball = L1BallSet(iset.n_states, iset.row_ptr, iset.succ, iset.center(),
                     rng.uniform(0, 1.2, iset.n_rows) * rng.integers(0, 2, iset.n_rows))
    for strat in (uniform(task), _deterministic(task, rng)):
        ind = induce(task, strat)
        for aset in (iset, ball):
            im = IntervalModel(ind, aset)
            got, want = interval_qualitative(im), _qualitative_reference(im)
            for k in SETS:
                np.testing.assert_array_equal(getattr(got, k), getattr(want, k), err_msg=k)
            np.testing.assert_array_equal(~_forced_layered(im, _Graph(im)), want.avoidable)
