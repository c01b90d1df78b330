"""The design layer's optimisers against known optima, CRN pairing, resume and backends."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from jostle.design import (
    Categorical,
    Continuous,
    DesignProblem,
    Integer,
    Space,
    design_problem,
    optimise,
    parse_param,
)
from jostle.errors import ParameterError

# -- objectives (module level: they must pickle) ------------------------------------------------


def bowl(point):
    """(x - 0.3)^2 + (y + 0.2)^2 + 1: minimum 1 at (0.3, -0.2)."""
    return (point["x"] - 0.3) ** 2 + (point.get("y", -0.2) + 0.2) ** 2 + 1.0


def noisy_bowl(point, *, rng, n=200):
    """Mean of n draws of (x - 0.3)^2 + N(0, 1): the noise dominates the design differences."""
    g = np.random.default_rng(rng)
    return float(((point["x"] - 0.3) ** 2 + g.normal(0.0, 1.0, n)).mean())


def discrete(point):
    return abs(point["k"] - 7) + (0.0 if point["c"] == "b" else 0.5)


_CALLS = {"n": 0, "limit": 10**9}


def fragile(point):
    _CALLS["n"] += 1
    if _CALLS["n"] > _CALLS["limit"]:
        raise KeyboardInterrupt  # a killed sweep
    return (point["x"] - 0.3) ** 2


# -- exact optimisers ---------------------------------------------------------------------------


def test_scalar_finds_the_known_minimum():
    prob = design_problem("bowl1", Space((Continuous("x", -1.0, 2.0),)), bowl)
    res = optimise(prob, budget=21)
    assert res.method == "scalar"
    assert res.best_params["x"] == pytest.approx(0.3, abs=1e-4)
    assert res.best_value == pytest.approx(1.0, abs=1e-8)
    assert res.evaluations <= 21 + 3


@pytest.mark.parametrize("method", ["lbfgsb", "de"])
def test_two_dimensional_methods(method):
    prob = design_problem("bowl2", Space((Continuous("x", -1.0, 2.0), Continuous("y", -1.0, 1.0))),
                          bowl)
    res = optimise(prob, budget=400, method=method, seed=3)
    tol = 1e-4 if method == "lbfgsb" else 2e-2
    assert res.best_params["x"] == pytest.approx(0.3, abs=tol)
    assert res.best_params["y"] == pytest.approx(-0.2, abs=tol)


def test_maximisation_sign():
    prob = DesignProblem("neg", Space((Continuous("x", -1.0, 2.0),)), bowl, sense="max")
    res = optimise(prob, budget=11)
    assert res.best_params["x"] == 2.0  # the far corner of a bowl centred at 0.3
    assert res.best_value == pytest.approx(bowl({"x": 2.0}))


def test_exhaustive_discrete_and_pruning_bound():
    space = Space((Integer("k", 0, 20), Categorical("c", ("a", "b"))))
    res = optimise(DesignProblem("d", space, discrete), budget=100)
    assert res.method == "exhaustive" and res.details["complete"]
    assert res.best_params == {"k": 7, "c": "b"} and res.best_value == 0.0
    assert len(res.landscape) == 42
    pruned = optimise(DesignProblem("d", space, discrete, lower_bound=0.0), budget=100)
    assert pruned.best_params == {"k": 7, "c": "b"}
    assert pruned.details["pruned_by_bound"] > 0
    assert len(pruned.landscape) + pruned.details["pruned_by_bound"] == 42


# -- Monte Carlo: CRN and successive halving ----------------------------------------------------


def test_halving_with_common_random_numbers():
    prob = DesignProblem("noisy", Space((Continuous("x", -1.0, 1.5),)), noisy_bowl, stochastic=True,
                         options={"n": 50})
    res = optimise(prob, budget=120, seed=11)
    assert res.method == "halving"
    ru = res.runner_up
    assert ru is not None and ru["replicates"] >= 4
    # common random numbers: the noise cancels in the paired difference, which is then the exact
    # difference of the deterministic parts (the same draws enter both designs)
    exact_diff = (res.best_params["x"] - 0.3) ** 2 - (ru["params"]["x"] - 0.3) ** 2
    assert ru["difference"] == pytest.approx(exact_diff, abs=1e-9)
    lo, hi = ru["difference_ci95"]
    ulo, uhi = ru["unpaired_difference_ci95"]
    assert hi - lo < 1e-6 < uhi - ulo
    # the true optimum among the grid designs is the one nearest 0.3
    xs = sorted({p.params["x"] for p in res.landscape}, key=lambda x: abs(x - 0.3))
    assert res.best_params["x"] == xs[0]
    assert res.ci95 is not None and res.ci95[0] < res.best_value < res.ci95[1]


def test_method_mismatch_errors():
    exact = design_problem("bowl1", Space((Continuous("x", -1.0, 2.0),)), bowl)
    with pytest.raises(ParameterError, match=re.escape("method='halving'")):
        optimise(exact, method="halving")
    noisy = DesignProblem("n", Space((Continuous("x", 0.0, 1.0),)), noisy_bowl, stochastic=True)
    with pytest.raises(ParameterError, match="Monte-Carlo objective needs"):
        optimise(noisy, method="scalar")
    with pytest.raises(ParameterError, match=re.escape("budget=0")):
        optimise(exact, budget=0)


# -- resume -------------------------------------------------------------------------------------


def test_killed_sweep_resumes_where_it_stopped(tmp_path):
    prob = design_problem("fragile", Space((Continuous("x", -1.0, 2.0),)), fragile)
    _CALLS.update(n=0, limit=10**9)
    whole = optimise(prob, budget=20, method="grid")
    _CALLS.update(n=0, limit=7)
    with pytest.raises(KeyboardInterrupt):
        optimise(prob, budget=20, method="grid", resume=tmp_path)
    assert len(list(tmp_path.glob("*.json"))) == 7
    _CALLS.update(n=0, limit=10**9)
    again = optimise(prob, budget=20, method="grid", resume=tmp_path)
    assert _CALLS["n"] == 20 - 7  # only the missing evaluations ran
    assert json.dumps(again.to_dict()) == json.dumps(whole.to_dict())


# -- space ---------------------------------------------------------------------------------------


def test_space_overrides_and_parsing():
    s = Space((Continuous("x", 0.0, 1.0), Integer("k", 1, 5), Categorical("c", ("a", "b"))))
    t = s.with_overrides([parse_param("x=0.2:0.4"), parse_param("k=3"), parse_param("c=b")])
    assert t["x"].low == 0.2 and t["x"].high == 0.4
    assert t["k"].fixed and t["k"].low == 3 and t["c"].choices == ("b",)
    for text, msg in [("x", "expected NAME=LO:HI"), ("x=1:0", "expected LO <= HI"),
                      ("k=1.5", "expected integers"), ("zz=1", "unknown parameter"),
                      ("c=q", "'q'"), ("x=a:b", "is not a number")]:
        with pytest.raises(ParameterError, match=re.escape(msg)):
            s.with_overrides([parse_param(text)])
    assert len(s.grid(20)) == 2 * 5 * 2
    assert math.isinf(s.size) and Space((Integer("k", 1, 5),)).size == 5


# -- backends -----------------------------------------------------------------------------------


@pytest.mark.parametrize("workers", [1, 2])
def test_serial_and_dask_give_identical_json(workers):
    pytest.importorskip("distributed")
    from jostle.mc.backends import DaskBackend

    noisy = DesignProblem("noisy", Space((Continuous("x", -1.0, 1.5),)), noisy_bowl, stochastic=True,
                          options={"n": 20})
    exact = design_problem("bowl2", Space((Continuous("x", -1.0, 2.0), Continuous("y", -1.0, 1.0))),
                           bowl)
    for prob, budget in ((noisy, 40), (exact, 30)):
        serial = optimise(prob, budget=budget, seed=5)
        dask = optimise(prob, budget=budget, seed=5,
                        backend=DaskBackend(n_workers=workers, processes=False))
        assert json.dumps(serial.to_dict()) == json.dumps(dask.to_dict())
