"""Library-level NaN/inf audit (issue 12): every public float parameter of the continuous wings,
design and learn refuses NaN, the infinities and (where meaningless) negative or zero values with
a typed one-line error naming the parameter and the value.

The cases live in ``_api_cases.py``: one per (function or parameter class, float parameter),
each with the base call that succeeds and the values that must be refused.  Validation raised
by a model class's own checks (a :class:`ModelValidationError` such as a scene's friction) counts
when it names the parameter.
"""

from __future__ import annotations

import math
import warnings

import pytest
from _api_cases import CASES

from jostle.errors import ModelValidationError, ParameterError

_PARAMS = [pytest.param(call, name, value, id=f"{cid}={value!r}")
           for cid, call, name, values in CASES for value in values]
_BASES = {cid.split(":")[0]: call for cid, call, _, _ in CASES}


@pytest.mark.parametrize(("call", "name", "value"), _PARAMS)
def test_hostile_float_is_refused(call, name: str, value: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning on the way is a failure too
        with pytest.raises((ParameterError, ModelValidationError)) as info:
            call(**{name: value})
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 500
    assert name in msg, f"the error does not name {name!r}: {msg}"
    shown = repr(value) if not math.isnan(value) else "nan"
    assert shown in msg or str(value) in msg, f"the error does not show {value!r}: {msg}"


@pytest.mark.parametrize("base", sorted(_BASES))
def test_base_calls_succeed(base: str) -> None:
    # the cases are meaningful only if the unmodified call is accepted
    _BASES[base]()


def test_the_audit_covers_every_wing() -> None:
    wings = {"Slot", "Needle", "fields", "navigation_params", "GaussianSensing", "DropParams",
             "squeeze_actions", "PegParams", "uniform_pose", "FeedbackLoop", "passage_time",
             "backchain", "GearModel", "flat_sieve_scene", "Continuous", "random_walk_time",
             "clopper_pearson", "weissman_radius"}
    assert wings <= set(_BASES)
    assert len(_PARAMS) > 600
