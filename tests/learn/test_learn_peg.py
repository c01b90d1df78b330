"""The peg study: the learned point estimate is the thesis-style Markov estimate; bands bracket it."""

from __future__ import annotations

import numpy as np
import pytest

from jostle.continuous.peg import PegParams, run_trials
from jostle.continuous.peg.analysis import _solve_chain_linear, markov_estimate
from jostle.learn.peg import peg_counts, peg_learning_study


def test_point_equals_markov_estimate_and_band_brackets_it() -> None:
    trials = run_trials(PegParams(), n_episodes=300, rng=11, progress=False)
    c = peg_counts(trials)
    assert int(c.count.sum()) == int(np.asarray(trials.transitions).sum())
    tr = np.asarray(trials.transitions, dtype=float)
    prob = tr / tr.sum(axis=1, keepdims=True)
    mk = markov_estimate(trials, lambda task: _solve_chain_linear(prob), solver_name="linear")
    study = peg_learning_study((300,), reference_runs=200, rng=np.random.SeedSequence(5))
    assert study.bands["weissman"][0].n_runs == 300
    from jostle.learn.peg import _band

    for bound in ("weissman", "clopper-pearson"):
        b = _band(trials, confidence=0.95, bound=bound)
        assert b.point == pytest.approx(mk.overall, rel=1e-9)
        assert b.lower < b.point < b.upper
    cp = _band(trials, confidence=0.95, bound="clopper-pearson")
    cp_wide = _band(trials, confidence=0.999, bound="clopper-pearson")
    assert cp_wide.lower < cp.lower and cp_wide.upper > cp.upper
