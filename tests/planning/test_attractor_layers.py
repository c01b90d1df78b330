"""The attractor's small-layer path gives exactly the vectorised layer path's labels and actions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import jostle.planning.guaranteed as guaranteed
from catalogue import task_dicts
from jostle.io.convert import task_from_dict
from jostle.model.builders import from_coo
from jostle.model.task import Task
from jostle.planning import attractor_plan


def _both(task: Task, monkeypatch: pytest.MonkeyPatch) -> None:
    a = attractor_plan(task)  # default: layers <= 16 states entry by entry
    with monkeypatch.context() as mp:
        mp.setattr(guaranteed, "_SMALL_LEVEL", 0)  # every layer vectorised
        b = attractor_plan(task)
    assert np.array_equal(a.labels, b.labels)
    assert np.array_equal(a.action, b.action)
    assert a.bound == b.bound


@settings(max_examples=60, deadline=None)
@given(task_dicts(max_non_goal=5, max_actions=3))
def test_small_layers_match_vectorised(doc: dict) -> None:
    mp = pytest.MonkeyPatch()
    try:
        _both(task_from_dict(doc), mp)
    finally:
        mp.undo()


def test_corridor(monkeypatch: pytest.MonkeyPatch) -> None:
    n = 2000
    i = np.arange(n - 1)
    # go: i -> i + 1; jump: i -> i + 1 or 0 (adversary), so `go` is the guaranteed action
    s = np.concatenate([i, i, i])
    a = np.concatenate([np.zeros_like(i), np.ones_like(i), np.ones_like(i)])
    c = np.concatenate([np.zeros_like(i), np.zeros_like(i), np.ones_like(i)])
    t = np.concatenate([i + 1, i + 1, np.zeros_like(i)])
    model = from_coo(n, 2, s, a, c, t, np.ones(len(s)), state_names=[str(k) for k in range(n)],
                     action_names=["go", "jump"])
    goal = np.zeros(n, bool)
    goal[-1] = True
    task = Task("corridor", model, goal, ~goal)
    p = attractor_plan(task)
    assert p.bound == n - 1  # derived: one step per cell
    assert (p.action[:-1] == 0).all()
    _both(task, monkeypatch)
