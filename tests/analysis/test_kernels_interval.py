"""The interval engine's compiled kernels and stacked steps against its NumPy paths.

* :mod:`jostle.analysis._kernels_interval`: the Bellman step (with and without its choices,
  with members fixed) equal bit for bit to the NumPy operator of ``_interval_bellman`` on the
  states it computes, ties and infinities included, for both set kinds and quantifiers, over
  sequences of values (so the kept row orders are reused and partly broken); the chain's system
  equal to the SciPy assembly; the breadth-first distances equal to ``scipy.sparse.csgraph``'s;
* :class:`jostle.analysis._interval_bellman._FixedMembers` (stacked rows) equal to the NumPy
  step with members fixed, on grids (one pair per state) and on models whose sensor choices mix
  pairs;
* the compiled pattern embedding of :mod:`jostle.analysis._pardiso` equal to its NumPy path;
* warm-up compiles every signature an interval analysis uses.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.csgraph as csg
from tests._interval_tasks import random_interval_task

import jostle.tasks
from jostle.analysis import _interval_bellman as B
from jostle.analysis import _kernels_interval as K
from jostle.analysis import _kernels_layout
from jostle.analysis._interval_steps import _system_numpy
from jostle.analysis._linalg import csr_rows
from jostle.analysis.interval import IntervalModel, interval_expected_steps
from jostle.induced import induce
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.strategy import uniform

pytestmark = pytest.mark.skipif(not K.available(), reason="numba (extra jit) not installed")


def _models(seed: int) -> list[IntervalModel]:
    """An interval and an L1-ball model on a random task (several rows and sensor choices)."""
    rng = np.random.default_rng(seed)
    task, iset, _ = random_interval_task(seed, max_choices=3)
    ind = induce(task, uniform(task))
    ball = L1BallSet(iset.n_states, iset.row_ptr, iset.succ, iset.center(),
                     rng.uniform(0, 1.2, iset.n_rows) * rng.integers(0, 2, iset.n_rows))
    return [IntervalModel(ind, iset), IntervalModel(ind, ball)]


def _numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(B, "KERNEL_NNZ", -1)


def _rows_of_active(im: IntervalModel, act: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = im.induced.model
    pact = act[m.pair_state]
    ract = np.repeat(pact, np.diff(m.pair_ptr))
    return pact, np.repeat(ract, np.diff(im.ambiguity.row_ptr))


@pytest.mark.parametrize("seed", range(30))
def test_compiled_step_equals_numpy(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    for im in _models(seed):
        n = im.n_states
        fixed = rng.random(n) < 0.2
        act = ~im.goal & ~fixed
        pact, eact = _rows_of_active(im, act)
        fast, slow = IntervalModel(im.induced, im.ambiguity), IntervalModel(im.induced, im.ambiguity)
        assert B._compiled(fast) is not None
        v = rng.random(n) * 10
        for step in range(5):
            if step % 2:
                v = v + rng.normal(0, 0.3, n) * (rng.random(n) < 0.3)
            else:
                v = rng.integers(0, 4, n).astype(float)  # ties
            if step == 4:
                v[rng.integers(n)] = np.inf
            v[im.goal] = 0.0
            for maximize in (True, False):
                got_sweep = B._sweep(fast, v, maximize=maximize, fixed=fixed)
                got, gch = B._bellman(fast, v, maximize=maximize, fixed=fixed)
                got_fixed = B._sweep(fast, v, maximize=maximize, fixed=fixed, probs=gch.probs)
                with monkeypatch.context() as mp:
                    _numpy(mp)
                    want_sweep = B._sweep(slow, v, maximize=maximize, fixed=fixed)
                    want, wch = B._bellman(slow, v, maximize=maximize, fixed=fixed)
                    want_fixed = B._sweep(slow, v, maximize=maximize, fixed=fixed,
                                          probs=wch.probs)
                # bit for bit; with an infinite value NumPy sums each row by reduceat rather than
                # SciPy's product, which may round the last place differently
                same = (np.testing.assert_array_equal if np.isfinite(v).all() else
                        lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-15, atol=0))
                same(got_sweep, want_sweep)
                same(got, want)
                same(got_fixed, want_fixed)
                np.testing.assert_array_equal(gch.sc[act], wch.sc[act])
                np.testing.assert_array_equal(gch.rows[pact], wch.rows[pact])
                np.testing.assert_array_equal(gch.probs[eact], wch.probs[eact])
                # cost 0 without fixed states (the reachability iterations' call)
                got0 = B._sweep(fast, v, maximize=maximize, cost=0.0)
                with monkeypatch.context() as mp:
                    _numpy(mp)
                    want0 = B._sweep(slow, v, maximize=maximize, cost=0.0)
                same(got0, want0)


@pytest.mark.parametrize("seed", range(30))
def test_compiled_system_equals_scipy_assembly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for im in _models(seed):
        n = im.n_states
        v = rng.random(n) * 10
        v[im.goal] = 0.0
        _, ch = B._bellman(im, v, maximize=bool(seed % 2))
        F = ~im.goal & (rng.random(n) < 0.8)
        arr = B._kernel_arrays(im)
        indptr, indices, data, to_goal, leaves = K.system(arr, F, im.goal, ch.sc, ch.rows,
                                                          ch.probs)
        k = int(F.sum())
        A = sp.csr_array((data, indices, indptr), shape=(k, k))
        want = _system_numpy(im, ch, F, np.flatnonzero(F), outside_ok=True,
                             check_proper=False)
        assert want is not None
        np.testing.assert_allclose(A.toarray(), want.toarray(), rtol=0, atol=1e-15)
        # the masses: into the goal, and out of F and the goal
        P = csr_rows(im.ambiguity.row_ptr, im.ambiguity.succ, ch.probs, ch.rows, n)
        full = (im.induced.W[ch.sc] @ P).toarray()[F]
        out = full[:, ~F & ~im.goal].sum(axis=1) > 0
        np.testing.assert_allclose(to_goal[~out], full[~out][:, im.goal].sum(axis=1),
                                   atol=1e-15)
        assert (to_goal[out] > 2.0).all()
        assert leaves == bool(out.any())
        assert len(indices) == len(set(zip(np.repeat(np.arange(k), np.diff(indptr)).tolist(),
                                           indices.tolist(), strict=True)))  # no duplicates


@pytest.mark.parametrize("seed", range(20))
def test_reverse_bfs_equals_csgraph(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    e = int(rng.integers(0, 4 * n))
    src, dst = rng.integers(0, n, e), rng.integers(0, n, e)
    keep = rng.random(e) < 0.8
    target = rng.random(n) < 0.1
    got = K.reverse_bfs(n, src, dst, keep, target)
    G = sp.csr_array((np.ones(int(keep.sum()) + int(target.sum())),
                      (np.concatenate([dst[keep], np.full(int(target.sum()), n)]),
                       np.concatenate([src[keep], np.flatnonzero(target)]))),
                     shape=(n + 1, n + 1))
    want = csg.shortest_path(G, method="D", directed=True, unweighted=True, indices=n)[:n] - 1
    want[target] = 0.0
    np.testing.assert_array_equal(got, want)


def _ring_model(n: int, w: float) -> IntervalModel:
    """A model whose sensor choices mix two pairs (a learned-ring shape: no deterministic W)."""
    task = jostle.tasks.random_walk(n, "3/5")
    ind = induce(task, uniform(task))
    m = ind.model
    return IntervalModel(ind, IntervalSet(m.n_states, m.row_ptr, m.succ,
                                          np.maximum(m.prob - w, 0), np.minimum(m.prob + w, 1)))


@pytest.mark.parametrize("shape", ["grid", "grid-point", "walk"])
def test_fixed_member_step_equals_numpy(shape: str, monkeypatch: pytest.MonkeyPatch) -> None:
    _numpy(monkeypatch)
    rng = np.random.default_rng(3)
    if shape == "walk":
        im = _ring_model(300, 0.05)
    else:
        task = jostle.tasks.grid(12)
        ind = induce(task, uniform(task))
        m = ind.model
        w = 0.0 if shape == "grid-point" else 0.05
        im = IntervalModel(ind, IntervalSet(m.n_states, m.row_ptr, m.succ,
                                            np.maximum(m.prob - w, 0), np.minimum(m.prob + w, 1)))
    n = im.n_states
    F = ~im.goal & (rng.random(n) < 0.9)
    for maximize in (True, False):
        v = np.where(F, rng.random(n) * 50, np.inf)
        v[im.goal] = 0.0
        _, ch = B._bellman(im, v, maximize=maximize, fixed=~F)
        step = B._FixedMembers(im, ch.probs, F, maximize=maximize)
        assert step.rows is not None
        got = step(v)
        want = B._sweep(im, v, maximize=maximize, fixed=~F, probs=ch.probs)
        # infinite values off F: NumPy's rows are reduceat sums (last-place rounding may differ)
        np.testing.assert_allclose(got[F], want[F], rtol=1e-15, atol=0)
        np.testing.assert_array_equal(np.isinf(got[F]), np.isinf(want[F]))
        np.testing.assert_array_equal(got[~F], np.where(im.goal, 0.0, v)[~F])


def test_pattern_embedding_compiled_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pypardiso")
    from jostle.analysis import _kernels, _pardiso

    rng = np.random.default_rng(0)
    n = 40
    P = sp.random_array((n, n), density=0.2, rng=rng, format="csr") + sp.eye_array(n)
    ps = _pardiso.PatternSolver(P)
    try:
        for density in (0.05, 0.2):
            A = sp.csr_array(P.multiply(sp.random_array((n, n), density=density * 3, rng=rng)
                                        > 0) + sp.eye_array(n))
            A.data[:] = rng.random(A.nnz)
            got = ps.embed(A)
            with monkeypatch.context() as mp:
                mp.setattr(_kernels, "available", lambda: False)
                want = ps.embed(A)
            assert got is not None and want is not None
            np.testing.assert_array_equal(got.data, want.data)
            np.testing.assert_array_equal(got.toarray(), A.toarray())
        outside = sp.csr_array(([1.0], ([0], [int(np.flatnonzero(P.toarray()[0] == 0)[0])])),
                               shape=(n, n))
        assert ps.embed(outside) is None
        # unsorted columns with a duplicate (summed), as the compiled assembly may give
        data, ok = _kernels_layout._embed(P.indptr.astype(np.int64), P.indices.astype(np.int64),
                                          np.array([0, 2] + [2] * n), np.array([0, 0]),
                                          np.array([0.25, 0.5]), np.zeros(n, dtype=np.int64))
        assert ok and data[P.indptr[0]] == 0.75
    finally:
        ps.close()


def test_warm_up_compiles_every_signature_an_interval_analysis_uses() -> None:
    from jostle.analysis import _kernels

    def signatures() -> set[tuple[str, str]]:
        return {(f"{mod.__name__}.{k}", str(sig)) for mod in (K, _kernels_layout)
                for k, f in vars(mod).items() if hasattr(f, "signatures")
                for sig in f.signatures}

    _kernels.warm()
    before = signatures()
    for seed in range(3):
        for im in _models(seed):
            for adv in ("worst", "best"):
                interval_expected_steps(im, adversary=adv, tol=1e-8)
    for w in (0.0, 0.05):
        interval_expected_steps(_ring_model(50, w), adversary="worst", tol=1e-8)
    assert signatures() - before == set()
