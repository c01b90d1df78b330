"""Worst/best-case time to success on interval models, against closed forms and point models."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from tests import catalogue
from tests._interval_tasks import point_set, random_interval_task

from jostle.analysis.distribution import time_to_success
from jostle.analysis.interval import (
    IntervalModel,
    interval_expected_steps,
    interval_reach_probability,
)
from jostle.analysis.interval_time import interval_time_to_success
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.model import Task, from_coo
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.strategy import uniform


def _geometric(lo: float, hi: float) -> IntervalModel:
    """x -> G with probability in [lo, hi], else x stays."""
    m = from_coo(2, 1, [0, 0], [0, 0], [0, 0], [0, 1], [1 - (lo + hi) / 2, (lo + hi) / 2],
                 state_names=["x", "G"], action_names=["go"])
    task = Task("geo", m, np.array([False, True]), np.array([True, False]))
    ind = induce(task, uniform(task))
    return IntervalModel(ind, IntervalSet(2, [0, 2, 3], [0, 1, 1], [1 - hi, lo, 1.0],
                                          [1 - lo, hi, 1.0]))


def test_geometric_closed_form() -> None:
    """Worst P[T <= t] = 1 - (1 - l)^t, best 1 - (1 - u)^t; quantiles from the closed form."""
    lo, hi = 0.2, 0.45
    im = _geometric(lo, hi)
    t = np.arange(41)
    w = interval_time_to_success(im, horizon=40)
    b = interval_time_to_success(im, adversary="best", horizon=40)
    np.testing.assert_allclose(w.cdf, 1 - (1 - lo) ** t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(b.cdf, 1 - (1 - hi) ** t, rtol=0, atol=1e-14)
    assert w.kind == "envelope" and w.adversary == "worst" and w.start_state == "x"
    assert w.expected_steps == pytest.approx(1 / lo, rel=1e-12)
    assert b.expected_steps == pytest.approx(1 / hi, rel=1e-12)
    for q in (0.5, 0.9, 0.99):
        assert w.quantile(q) == math.ceil(math.log(1 - q) / math.log(1 - lo) - 1e-12)
        assert b.quantile(q) == math.ceil(math.log(1 - q) / math.log(1 - hi) - 1e-12)
    assert w.horizon_for(0.01) == w.quantile(0.99)
    # default horizon: until the mass beyond is below tail_tol
    d = interval_time_to_success(im, tail_tol=1e-6)
    assert d.horizon == math.ceil(math.log(1e-6) / math.log(1 - lo) - 1e-12)
    assert d.tail <= 1e-6 < float(1 - d.cdf[-2])
    doc = json.loads(json.dumps(d.to_dict()))
    assert doc["median"] == w.quantile(0.5) and doc["p99"] == w.quantile(0.99)
    assert doc["kind"] == "envelope" and len(doc["cdf"]) == d.horizon + 1


def test_geometric_l1_ball() -> None:
    """An L1 ball of radius r around success probability c: worst c - r/2, best c + r/2."""
    m = from_coo(2, 1, [0, 0], [0, 0], [0, 0], [0, 1], [0.7, 0.3], state_names=["x", "G"],
                 action_names=["go"])
    task = Task("geo", m, np.array([False, True]), np.array([True, False]))
    im = IntervalModel(induce(task, uniform(task)),
                       L1BallSet(2, [0, 2, 3], [0, 1, 1], [0.7, 0.3, 1.0], [0.2, 0.0]))
    t = np.arange(31)
    np.testing.assert_allclose(interval_time_to_success(im, horizon=30).cdf, 1 - 0.8 ** t,
                               atol=1e-14)
    np.testing.assert_allclose(interval_time_to_success(im, adversary="best", horizon=30).cdf,
                               1 - 0.6 ** t, atol=1e-14)


@pytest.mark.parametrize(("entry", "strategy"), catalogue.cases())
def test_point_intervals_reproduce_point_model(entry: str, strategy: str) -> None:
    ind = catalogue.induced(entry, strategy)
    im = IntervalModel(ind, point_set(ind.model))
    env = time_to_success(ind, adversary="envelope", horizon=60)
    got = interval_time_to_success(im, horizon=60, start=env.start_state)
    assert got.horizon == env.horizon
    np.testing.assert_allclose(got.cdf, env.cdf, rtol=0, atol=1e-12)
    if ind.model.n_rows == ind.model.n_pairs and len(ind.sc_state) == ind.n_states:
        # no adversary choice left: the envelope is the chain's distribution
        dist = time_to_success(ind, horizon=60, start=env.start_state)
        np.testing.assert_allclose(got.cdf, dist.cdf, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(25))
def test_envelopes_equal_vertex_model(seed: int) -> None:
    """The interval recursion equals the point envelope of the vertex model (every vertex an
    adversary row); the worst envelope lies below the nominal chain's curve, the best above."""
    task, iset, vert = random_interval_task(seed)
    im = IntervalModel(induce(task, uniform(task)), iset)
    vind = induce(vert, uniform(vert))
    for s in np.flatnonzero(task.start):
        name = task.state_names[s]
        w = interval_time_to_success(im, horizon=30, start=name)
        want = time_to_success(vind, adversary="envelope", horizon=30, start=name)
        np.testing.assert_allclose(w.cdf, want.cdf, rtol=0, atol=1e-12)
        nominal = time_to_success(im.induced, adversary="envelope", horizon=30, start=name)
        assert (w.cdf <= nominal.cdf + 1e-12).all()
        b = interval_time_to_success(im, adversary="best", horizon=30, start=name)
        assert (b.cdf >= nominal.cdf - 1e-12).all()
        assert (np.diff(w.cdf) >= -1e-15).all() and (np.diff(b.cdf) >= -1e-15).all()
        assert w.cdf[-1] <= interval_reach_probability(im).upper[s] + 1e-12


def test_default_horizon_stops_at_pmin() -> None:
    """A start with Pmin < 1: the curve stops within tail_tol of Pmin, not at max_horizon."""
    # x -> G w.p. [0.3, 0.5], -> trap w.p. [0.1, 0.2], else stays
    m = from_coo(3, 1, [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 1, 2], [0.4, 0.45, 0.15],
                 state_names=["x", "G", "trap"], action_names=["go"])
    task = Task("pmin", m, np.array([False, True, False]), np.array([True, False, False]))
    ind = induce(task, uniform(task))
    iset = IntervalSet(3, [0, 3, 4, 5], [0, 1, 2, 1, 2], [0.3, 0.3, 0.1, 1.0, 1.0],
                       [0.6, 0.5, 0.2, 1.0, 1.0])
    im = IntervalModel(ind, iset)
    r = interval_time_to_success(im, tail_tol=1e-8)
    # worst: goal 0.3, trap 0.2 (stay 0.5) -> Pmin = 0.3 / (0.3 + 0.2)
    assert r.limit == pytest.approx(0.6, abs=1e-8)
    assert r.cdf[-1] == pytest.approx(0.6, abs=2e-8)
    assert r.horizon < 200
    assert r.expected_steps == np.inf == interval_expected_steps(im).start
    assert r.quantile(0.9) == np.inf
    with pytest.raises(ParameterError, match=re.escape("expected an explicit horizon")):
        interval_time_to_success(im, adversary="best")
    assert interval_time_to_success(im, adversary="best", horizon=5).cdf[1] == pytest.approx(0.5)


def test_bad_arguments() -> None:
    im = _geometric(0.2, 0.4)
    with pytest.raises(ParameterError, match=re.escape("start='nowhere'")):
        interval_time_to_success(im, start="nowhere")
    with pytest.raises(ParameterError, match="adversary"):
        interval_time_to_success(im, adversary="envelope")
    with pytest.raises(ParameterError, match=re.escape("q=1.5")):
        interval_time_to_success(im, horizon=3).quantile(1.5)


def _to_drn(im: IntervalModel, path: Path) -> None:
    """The interval model (one executed pair per state) as Storm DRN, ``double-interval``."""
    m, a = im.induced.model, im.ambiguity
    lines = ["@type: MDP", "@value_type: double-interval", "@parameters", "", "@reward_models",
             "", "@nr_states", str(m.n_states), "@nr_choices", str(m.n_rows), "@model"]
    for s in range(m.n_states):
        lines.append(f"state {s}" + (" goal" if im.goal[s] else ""))
        rows = range(int(m.pair_ptr[m.state_ptr[s]]), int(m.pair_ptr[m.state_ptr[s + 1]]))
        for k, r in enumerate(rows):
            lines.append(f"\taction {k}")
            for e in range(int(a.row_ptr[r]), int(a.row_ptr[r + 1])):
                if a.upper[e] > 0:
                    lines.append(f"\t\t{int(a.succ[e])} : [{float(a.lower[e])!r}, "
                                 f"{float(a.upper[e])!r}]")
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.storm
@pytest.mark.parametrize("seed", range(8))
def test_against_storm_bounded_reachability(seed: int, tmp_path: Path) -> None:
    """Storm's ``Pmin=? [F<=k "goal"]`` / ``Pmax=?`` on the exported interval MDP (robust
    resolution of the intervals) equal the envelopes at t = k, from every state."""
    stormpy = pytest.importorskip("stormpy")
    task, iset, _ = random_interval_task(seed, n_actions=1, max_choices=2)
    im = IntervalModel(induce(task, uniform(task)), iset)
    assert im.induced.deterministic_w
    path = tmp_path / "m.drn"
    _to_drn(im, path)
    model = stormpy.build_model_from_drn[stormpy.Interval](str(path))
    mode = stormpy.UncertaintyResolutionMode
    for k in (1, 4, 9):
        for adversary, formula, res_mode in (("worst", f'Pmin=? [F<={k} "goal"]', mode.MINIMIZE),
                                             ("best", f'Pmax=? [F<={k} "goal"]', mode.MAXIMIZE)):
            res = stormpy.model_checking(model, stormpy.parse_properties(formula)[0],
                                         uncertainty_resolution_mode=res_mode)
            theirs = np.array([res.get_value(s) for s in range(im.n_states)], dtype=float)
            ours = np.array([interval_time_to_success(im, adversary=adversary, horizon=k,
                                                      start=name).cdf[-1]
                             for name in im.induced.state_names])
            np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12, err_msg=formula)
