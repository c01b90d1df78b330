"""Interval-model analyses against the engine on point intervals and on explicit vertex models."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from tests import catalogue

from jostle.analysis import expected_steps, qualitative, reach_probability
from jostle.analysis.interval import (
    IntervalModel,
    interval_expected_steps,
    interval_qualitative,
    interval_reach_probability,
)
from jostle.induced import induce
from jostle.model import Task, from_coo
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.strategy import uniform


def _point(ind):
    m = ind.model
    return IntervalModel(ind, IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob))


@pytest.mark.parametrize(("entry", "strategy"), catalogue.cases())
@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_point_intervals_equal_engine(entry: str, strategy: str, adversary: str) -> None:
    ind = catalogue.induced(entry, strategy)
    got = interval_expected_steps(_point(ind), adversary=adversary)
    want = expected_steps(ind, adversary=adversary)
    np.testing.assert_allclose(got.values, want.values, rtol=1e-9, atol=1e-9)
    fin = np.isfinite(got.values)
    assert (got.lower[fin] <= want.upper[fin] + 1e-9).all()
    assert (got.upper[fin] >= want.lower[fin] - 1e-9).all()
    np.testing.assert_allclose(interval_reach_probability(_point(ind)).values,
                               reach_probability(ind).values, atol=1e-8)


def _vertices(lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    k = len(lo)
    out: list[np.ndarray] = []
    for free in range(k):
        others = [i for i in range(k) if i != free]
        for bits in itertools.product((0, 1), repeat=k - 1):
            p = np.empty(k)
            for i, b in zip(others, bits, strict=True):
                p[i] = hi[i] if b else lo[i]
            p[free] = 1.0 - p[others].sum()
            if lo[free] - 1e-12 <= p[free] <= hi[free] + 1e-12:
                p[free] = min(max(p[free], lo[free]), hi[free])
                if not any(np.allclose(p, q, atol=1e-13) for q in out):
                    out.append(p)
    return out


def _random_imdp(seed: int, *, max_actions: int = 2, max_choices: int = 2
                 ) -> tuple[IntervalModel, object]:
    """A random interval task (uniform strategy) and the explicit model of its rows' vertices
    (``max_choices=1``: one row per pair, so the members are the adversary's only choice)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 6))
    goal = n - 1
    S, A, C, T, P = [], [], [], [], []
    VS, VA, VC, VT, VP = [], [], [], [], []
    rows = []  # (state, action, choice) -> (succ, lo, hi), in model order
    for s in range(n - 1):
        for a in range(int(rng.integers(1, max_actions + 1))):
            vc = 0
            for c in range(int(rng.integers(1, max_choices + 1))):
                k = int(rng.integers(1, min(n, 4) + 1))
                succ = np.sort(rng.choice(n, k, replace=False))
                while True:
                    mid = rng.dirichlet(np.ones(k))
                    w = rng.uniform(0, 0.3, k) * rng.integers(0, 2, k)
                    lo = np.clip(mid - w, 0, 1) * rng.integers(0, 2, k)
                    hi = np.clip(mid + w, 0, 1)
                    if rng.random() < 0.3:
                        hi[rng.integers(k)] = 0.0
                        lo = np.minimum(lo, hi)
                    if lo.sum() <= 1 <= hi.sum():
                        break
                iset = IntervalSet(n, [0, k], succ, lo, hi)
                ctr = iset.center()
                keep = ctr > 0
                S += [s] * int(keep.sum())
                A += [a] * int(keep.sum())
                C += [c] * int(keep.sum())
                T += succ[keep].tolist()
                P += (ctr[keep] / ctr[keep].sum()).tolist()
                rows.append((succ, lo, hi))
                for vert in _vertices(lo, hi):
                    pos = vert > 0
                    VS += [s] * int(pos.sum())
                    VA += [a] * int(pos.sum())
                    VC += [vc] * int(pos.sum())
                    VT += succ[pos].tolist()
                    VP += vert[pos].tolist()
                    vc += 1
    names = [f"s{i}" for i in range(n)]
    gmask = np.zeros(n, bool)
    gmask[goal] = True
    start = ~gmask
    nominal = Task("rand", from_coo(n, 2, S, A, C, T, P, state_names=names,
                                    action_names=["a", "b"], atol=1e-9), gmask, start)
    explicit = Task("vert", from_coo(n, 2, VS, VA, VC, VT, VP, state_names=names,
                                     action_names=["a", "b"], atol=1e-9), gmask, start)
    ind = induce(nominal, uniform(nominal))
    m = ind.model
    # ambiguity rows in the nominal model's row order (COO order: state, action, choice)
    stay = np.flatnonzero(m.implicit_stay)
    ptr, su, lo_, hi_ = [0], [], [], []
    it = iter(rows)
    for r in range(m.n_rows):
        p = int(np.searchsorted(m.pair_ptr, r, side="right") - 1)
        st = int(np.searchsorted(m.state_ptr, p, side="right") - 1)
        if st in stay:
            su.append(st)
            lo_.append(1.0)
            hi_.append(1.0)
        else:
            succ, lo, hi = next(it)
            su += succ.tolist()
            lo_ += lo.tolist()
            hi_ += hi.tolist()
        ptr.append(len(su))
    im = IntervalModel(ind, IntervalSet(n, ptr, su, lo_, hi_))
    return im, induce(explicit, uniform(explicit))


def _paths(monkeypatch: pytest.MonkeyPatch, path: str) -> None:
    """Select the engine's path: compiled steps on small models (the default), the NumPy steps
    with the compiled system assembly and searches, or no compiled kernel at all."""
    from jostle.analysis import _interval_bellman, _kernels_interval

    # the compiled paths serve small models only once the kernels are loaded (as here, by the
    # import above: jostle.analysis._topo.use_kernels_for)
    if path == "numpy-steps":
        monkeypatch.setattr(_interval_bellman, "KERNEL_NNZ", -1)
    elif path == "no-numba":
        monkeypatch.setattr(_kernels_interval, "available", lambda: False)


@pytest.mark.parametrize("path", ["compiled", "numpy-steps", "no-numba"])
@pytest.mark.parametrize("max_choices", [1, 2])
@pytest.mark.parametrize("seed", range(40))
def test_interval_model_equals_vertex_model(seed: int, max_choices: int, path: str,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    # max_choices=1: the members are the only choice (the worst case starts from the
    # breadth-first distance, no sweeps); 2: rows too (the mixture start, fixed-member sweeps)
    _paths(monkeypatch, path)
    im, vind = _random_imdp(seed, max_choices=max_choices)
    q, vq = interval_qualitative(im), qualitative(vind)
    np.testing.assert_array_equal(q.almost_sure, vq.almost_sure)
    np.testing.assert_array_equal(q.almost_sure_some, vq.almost_sure_some)
    np.testing.assert_array_equal(q.possible, vq.possible)
    for adv in ("worst", "best"):
        got = interval_expected_steps(im, adversary=adv, tol=1e-10)
        want = expected_steps(vind, adversary=adv, tol=1e-10)
        np.testing.assert_allclose(got.values, want.values, rtol=1e-8)
        fin = np.isfinite(want.values)
        assert (got.lower[fin] <= want.values[fin] * (1 + 1e-9)).all()
        assert (got.upper[fin] >= want.values[fin] * (1 - 1e-9)).all()
    np.testing.assert_allclose(interval_reach_probability(im).values,
                               reach_probability(vind).values, atol=1e-7)


def test_worst_at_least_best_and_brackets_nominal() -> None:
    for seed in range(10):
        im, _ = _random_imdp(seed)
        w = interval_expected_steps(im, adversary="worst").values
        b = interval_expected_steps(im, adversary="best").values
        nom = expected_steps(im.induced, adversary="worst").values
        assert (w >= b - 1e-9).all()
        assert (nom <= w * (1 + 1e-9)).all() and (nom >= b * (1 - 1e-9)).all()


def test_geometric_closed_form_with_l1_ball() -> None:
    """One state, success probability p in a ball of radius r: worst 1/(p - r/2), best 1/(p + r/2)."""
    task = Task("geo", from_coo(2, 1, [0, 0], [0, 0], [0, 0], [0, 1], [0.7, 0.3],
                                state_names=["x", "G"], action_names=["go"]),
                np.array([False, True]), np.array([True, False]))
    ind = induce(task, uniform(task))
    ball = L1BallSet(2, [0, 2, 3], [0, 1, 1], [0.7, 0.3, 1.0], [0.2, 0.0])
    im = IntervalModel(ind, ball)
    assert interval_expected_steps(im, adversary="worst").start == pytest.approx(1 / 0.2, rel=1e-12)
    assert interval_expected_steps(im, adversary="best").values[0] == pytest.approx(1 / 0.4,
                                                                                     rel=1e-12)
    ball0 = L1BallSet(2, [0, 2, 3], [0, 1, 1], [0.7, 0.3, 1.0], [0.6, 0.0])
    im0 = IntervalModel(ind, ball0)
    assert interval_expected_steps(im0, adversary="worst").start == np.inf
    assert interval_reach_probability(im0).start == pytest.approx(0.0)
    q = interval_qualitative(im0)
    assert q.avoidable.tolist() == [True, False] and q.possible.tolist() == [True, True]


def _to_drn(im: IntervalModel, path: Path) -> None:
    """The interval model as a Storm DRN file (``@value_type: double-interval``); one action per
    state (so the adversary's rows are the MDP's choices)."""
    m, a = im.induced.model, im.ambiguity
    lines = ["@type: MDP", "@value_type: double-interval", "@parameters", "", "@reward_models",
             "steps", "@nr_states", str(m.n_states), "@nr_choices", str(m.n_rows), "@model"]
    for s in range(m.n_states):
        lab = " goal" if im.goal[s] else ""
        lines.append(f"state {s} [{0 if im.goal[s] else 1}]{lab}")
        for k, r in enumerate(range(int(m.pair_ptr[m.state_ptr[s]]),
                                    int(m.pair_ptr[m.state_ptr[s + 1]]))):
            lines.append(f"\taction {k}")
            if im.goal[s]:
                lines.append(f"\t\t{s} : [1, 1]")
                continue
            for e in range(int(a.row_ptr[r]), int(a.row_ptr[r + 1])):
                if a.upper[e] > 0:
                    lines.append(f"\t\t{int(a.succ[e])} : [{float(a.lower[e])!r}, {float(a.upper[e])!r}]")
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.storm
@pytest.mark.parametrize("seed", range(12))
def test_against_storm_interval_mdp(seed: int, tmp_path: Path) -> None:
    stormpy = pytest.importorskip("stormpy")
    im0, _ = _random_imdp(seed, max_actions=1)
    assert im0.induced.deterministic_w
    # Storm computes rewards on interval models only when the graph is preserved (every listed
    # successor has a positive lower bound): raise zero lower bounds to 2 % of the upper one
    a0 = im0.ambiguity
    lo = np.where(a0.upper > 0, np.maximum(a0.lower, 0.02 * a0.upper), 0.0)
    if (np.add.reduceat(lo, a0.row_ptr[:-1]) > 1).any():
        pytest.skip("raised lower bounds exceed 1")
    im = IntervalModel(im0.induced, IntervalSet(a0.n_states, a0.row_ptr, a0.succ, lo, a0.upper))
    path = tmp_path / "m.drn"
    _to_drn(im, path)
    model = stormpy.build_model_from_drn[stormpy.Interval](str(path))
    mode = stormpy.UncertaintyResolutionMode
    for formula, res_mode, ours in (
            ('R{"steps"}max=? [F "goal"]', mode.MAXIMIZE,
             interval_expected_steps(im, adversary="worst").values),
            ('R{"steps"}min=? [F "goal"]', mode.MINIMIZE,
             interval_expected_steps(im, adversary="best").values),
            ('Pmin=? [F "goal"]', mode.MINIMIZE, interval_reach_probability(im).values)):
        prop = stormpy.parse_properties(formula)[0]
        res = stormpy.model_checking(model, prop, uncertainty_resolution_mode=res_mode,
                                     environment=stormpy.environments.sound())
        theirs = np.array([res.get_value(s) for s in range(im.n_states)], dtype=float)
        # Storm switches interval models to robust value iteration, whose stopping rule (relative
        # change 1e-6 per sweep) certifies nothing: on a 334-step chain it stops 1.7e-4 short of
        # our certified value (gap 1e-9), so the tolerance is 1e-3, not the solvers' precision
        np.testing.assert_allclose(ours, theirs, rtol=1e-3, atol=1e-6, err_msg=formula)
