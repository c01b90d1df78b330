"""The analysis API's solver parameters (issue 12): ``tol`` finite and > 0, ``max_iter`` an
integer >= 0, refused with a typed one-line error naming the parameter and the value, for every
entry point (they used to run: ``tol=nan`` was accepted and ``tol=-1`` gave a ConvergenceError)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import jostle.tasks
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.analysis.interval import (
    IntervalModel,
    interval_expected_steps,
    interval_reach_probability,
)
from jostle.analysis.maxreach import max_reach_probability
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.model.ambiguity import IntervalSet
from jostle.planning.optimal import plan_min_expected
from jostle.strategy import uniform

_TASK = jostle.tasks.grid(4)
_IND = induce(_TASK, uniform(_TASK))
_M = _IND.model
_IM = IntervalModel(_IND, IntervalSet(_M.n_states, _M.row_ptr, _M.succ, _M.prob, _M.prob))

_CALLS = {
    "expected_steps": lambda **k: expected_steps(_IND, **k),
    "expected_steps(best)": lambda **k: expected_steps(_IND, adversary="best", **k),
    "reach_probability": lambda **k: reach_probability(_IND, **k),
    "reach_probability(best)": lambda **k: reach_probability(_IND, adversary="best", **k),
    "plan_min_expected": lambda **k: plan_min_expected(_TASK, **k),
    "max_reach_probability": lambda **k: max_reach_probability(_IND, **k),
    "interval_expected_steps": lambda **k: interval_expected_steps(_IM, **k),
    "interval_reach_probability": lambda **k: interval_reach_probability(_IM, **k),
}
_BAD = [("tol", math.nan), ("tol", math.inf), ("tol", -1.0), ("tol", 0.0), ("max_iter", -1),
        ("max_iter", 2.5), ("max_iter", True)]


@pytest.mark.parametrize("name", sorted(_CALLS))
@pytest.mark.parametrize(("param", "value"), _BAD)
def test_bad_solver_parameters_are_refused(name: str, param: str, value: object) -> None:
    with pytest.raises(ParameterError) as info:
        _CALLS[name](**{param: value})
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{param}=")


@pytest.mark.parametrize("name", sorted(_CALLS))
def test_good_calls_answer(name: str) -> None:
    r = _CALLS[name](tol=1e-8)
    assert np.isfinite(np.asarray(r.values, dtype=float)[~_IND.goal]).any()
