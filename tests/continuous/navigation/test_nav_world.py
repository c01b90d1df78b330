"""Worlds: built-ins, rasterisation and validation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from jostle.continuous.navigation import BUILTIN_WORLDS, GridWorld, builtin_world, rasterize_polygons
from jostle.errors import ModelValidationError, ParameterError


@pytest.mark.parametrize("name", ["u-trap", "box-canyon", "comb", "narrow-passage", "random-polygons-3",
                                  "maze-6x5-1", "u-trap-32"])
def test_builtins_are_connected(name: str) -> None:
    w = builtin_world(name)
    lab, _ = ndimage.label(w.free, structure=np.ones((3, 3), dtype=bool))
    assert lab[w.start_cell] == lab[np.argwhere(w.goal)[0][0], np.argwhere(w.goal)[0][1]]
    assert w.free[w.start_cell] and w.goal.any()


def test_builtin_names_listed_and_bad_names_rejected() -> None:
    assert "u-trap" in BUILTIN_WORLDS
    with pytest.raises(ParameterError, match="expected one of"):
        builtin_world("nowhere")
    with pytest.raises(ParameterError, match=r"16\.\.4096"):
        builtin_world("u-trap-8")


def test_u_trap_geometry() -> None:
    w = builtin_world("u-trap")
    r, c = w.start_cell
    goal_rows = np.nonzero(w.goal.any(axis=1))[0]
    assert goal_rows.max() < r  # the goal is above the start...
    assert not w.free[r - 3:r, c].all()  # ...behind the U's closed side


def test_rasterize_square() -> None:
    inside = rasterize_polygons((10, 10), [[(2, 2), (6, 2), (6, 6), (2, 6)]])
    assert inside.sum() == 16 and inside[2:6, 2:6].all()


@pytest.mark.parametrize("kw,match", [
    ({"free": np.ones((1, 5), bool)}, "at least 2x2"),
    ({"goal": np.zeros((8, 8), bool)}, "goal region"),
    ({"start": (0.5, 0.5)}, "not in a free cell"),
    ({"start": (float("nan"), 1.0)}, "start row"),
])
def test_world_validation(kw: dict[str, object], match: str) -> None:
    free = np.ones((8, 8), bool)
    free[0, 0] = False
    goal = np.zeros((8, 8), bool)
    goal[7, 7] = True
    args = {"name": "t", "free": free, "goal": goal, "start": (4.5, 4.5)}
    args.update(kw)
    with pytest.raises((ModelValidationError, ParameterError), match=match):
        GridWorld(**args)  # type: ignore[arg-type]
