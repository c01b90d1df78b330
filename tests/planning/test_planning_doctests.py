"""The examples in the planning modules' docstrings hold (they are part of the documentation)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["jostle.strategy.knowledge", "jostle.strategy.finite", "jostle.induced_product",
           "jostle.planning.andor", "jostle.planning.plan", "jostle.planning.guaranteed",
           "jostle.planning.guesser", "jostle.planning.guessing", "jostle.planning.dispatch",
           "jostle.planning.progress", "jostle.planning.optimal", "jostle.planning.connectivity",
           "jostle.planning.families", "jostle.planning.select", "jostle.planning.belief_graph",
           "jostle.planning.belief"]


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name: str) -> None:
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.failed == 0
