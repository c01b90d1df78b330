"""The examples in the parts wing's docstrings hold (they are part of the documentation)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["jostle.continuous.parts.polygon", "jostle.continuous.parts.resting",
           "jostle.continuous.parts.squeeze", "jostle.continuous.parts.model",
           "jostle.continuous.parts.analysis", "jostle.continuous.parts.physics",
           "jostle.continuous.parts.support", "jostle.io.parts"]


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name: str) -> None:
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.failed == 0
