"""Learned tasks: bounds against closed forms, the band's coverage, unvisited pairs reported."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binom
from tests.learn import _logs

from jostle.errors import ModelValidationError, ParameterError
from jostle.learn import (
    TransitionCounts,
    clopper_pearson,
    count_transitions,
    learn_task,
    weissman_radius,
)


def test_weissman_radius_closed_form() -> None:
    n = np.array([10, 100, 1000])
    for k in (2, 3, 5):
        want = np.sqrt(2 / n * math.log((2**k - 2) / 0.01))
        np.testing.assert_allclose(weissman_radius(n, k, 0.01), want, rtol=1e-14)
    assert weissman_radius(n, 1, 0.01).tolist() == [0.0, 0.0, 0.0]


def test_clopper_pearson_closed_forms_and_coverage() -> None:
    n = np.array([10, 37, 200])
    lo, hi = clopper_pearson(np.zeros(3), n, 0.05)
    np.testing.assert_allclose(hi, 1 - 0.025 ** (1 / n), rtol=1e-12)  # x = 0: 1 - (a/2)^(1/n)
    assert lo.tolist() == [0.0, 0.0, 0.0]
    lo, hi = clopper_pearson(n.astype(float), n, 0.05)
    np.testing.assert_allclose(lo, 0.025 ** (1 / n), rtol=1e-12)
    # exact coverage >= 95 % for p on a grid (binomial sums, no simulation)
    for p in np.linspace(0.01, 0.99, 25):
        x = np.arange(41)
        lo, hi = clopper_pearson(x, np.full(41, 40), 0.05)
        cover = binom.pmf(x, 40, p)[(lo <= p) & (p <= hi)].sum()
        assert cover >= 0.95 - 1e-12


def _chain_counts(n_episodes: int, seed: int) -> TransitionCounts:
    rng = np.random.default_rng(seed)
    _ep, st, s, t = _logs.simulate(n_episodes, rng=rng)
    key = s * 3 + t
    u, c = np.unique(key, return_counts=True)
    first = np.bincount(s[st == 0], minlength=3)
    return TransitionCounts(_logs.NAMES, ("move",), u // 3, np.zeros_like(u), u % 3, c, first,
                            len(s), n_episodes)


@pytest.mark.parametrize("bound", ["weissman", "clopper-pearson"])
def test_band_covers_truth_and_shrinks(bound: str) -> None:
    truth = _logs.true_steps()
    w = np.array([0.7, 0.3])
    true_mix = float(w @ truth)
    widths = []
    misses = 0
    for n_ep in (30, 300, 3000):
        for seed in range(8):
            lt = learn_task(_chain_counts(n_ep, seed), ["G"], confidence=0.9, bound=bound)
            band = lt.expected_steps()
            for st, tv in zip(("a", "b"), truth, strict=True):
                pt, lo, hi = band.by_state[st]
                misses += not (lo <= tv <= hi)
                assert lo <= pt <= hi
            if seed == 0:
                widths.append(band.upper - band.lower)
                assert band.lower <= band.point <= band.upper
    # 48 independent datasets at 90 %: the chance of >= 10 misses is < 1e-4 if the bound holds
    assert misses < 10
    assert widths[0] > widths[1] > widths[2] and np.isfinite(widths[2])
    assert widths[2] < 0.5 * true_mix


def test_point_estimate_is_the_empirical_chain() -> None:
    c = TransitionCounts(("a", "G"), ("go",), np.array([0, 0]), np.array([0, 0]),
                         np.array([0, 1]), np.array([30, 10]), np.array([5, 0]), 40, 5)
    band = learn_task(c, ["G"]).expected_steps()
    assert band.point == pytest.approx(4.0, rel=1e-12)  # geometric(1/4)
    # Weissman radius r with k = 2: success probability in [1/4 - r/2, 1/4 + r/2]
    r = float(weissman_radius(np.array([40]), 2, 0.05)[0])
    assert band.upper == pytest.approx(1 / (0.25 - r / 2), rel=1e-8) if r < 0.5 else np.isinf(band.upper)
    assert band.lower == pytest.approx(1 / (0.25 + r / 2), rel=1e-8)


def test_unvisited_pairs_and_dead_ends_reported(tmp_path: Path) -> None:
    p = tmp_path / "l.csv"
    p.write_text("episode,step,state,action,next_state\n"
                 "0,0,a,push,b\n0,1,b,pull,G\n1,0,a,pull,G\n2,0,a,push,c\n")
    lt = learn_task(count_transitions(p), ["G"])
    assert set(lt.unvisited) == {("b", "push"), ("c", "push"), ("c", "pull")}
    assert lt.dead_ends == ("c",)
    band = lt.expected_steps()
    assert band.upper == np.inf  # the unvisited state c is a dead end, never given a distribution
    assert lt.task.model.state_names == ("a", "b", "G", "c")
    assert "with probability >= 95% over the data" in lt.statement


@pytest.mark.parametrize(("kw", "msg"), [
    ({"confidence": 1.0}, "confidence 1.0; expected a number in (0, 1)"),
    ({"bound": "hoeffding"}, "hoeffding"),
])
def test_bad_options(kw: dict[str, object], msg: str) -> None:
    c = _chain_counts(10, 0)
    with pytest.raises(ParameterError, match=re.escape(msg)):
        learn_task(c, ["G"], **kw)  # type: ignore[arg-type]
    with pytest.raises(ModelValidationError, match=re.escape("goal label(s) 'H' not in the log")):
        learn_task(c, ["H"])


@pytest.mark.parametrize("bound", ["weissman", "clopper-pearson"])
def test_observed_support_sets_are_nested_in_all_states(bound: str) -> None:
    c = _chain_counts(400, 9)
    full = learn_task(c, ["G"], bound=bound).expected_steps()
    obs = learn_task(c, ["G"], bound=bound, support="observed")
    band = obs.expected_steps()
    assert full.lower <= band.lower <= band.point <= band.upper <= full.upper
    assert band.upper < full.upper and band.lower > full.lower
    assert "assuming successors never observed" in obs.statement
    # b -> b is never observed (probability 0): no entry for it in the observed sets
    a = obs.ambiguity
    names = obs.task.state_names
    rows = [(names[int(a.succ[k])]) for k in range(a.nnz)]
    assert len(rows) == 5 + 1  # a: {a, b, G}, b: {a, G}, G: stay
