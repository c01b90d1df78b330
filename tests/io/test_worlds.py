"""World files: Moving AI maps, NPY and PNG rasters, jostle-world/1 polygons, hostile files."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jostle.errors import JostleError, ModelValidationError
from jostle.io.worlds import load_world, parse_moving_ai

MAP = "type octile\nheight 4\nwidth 5\nmap\n.....\n.@@T.\n..W..\nG...S\n"


def test_moving_ai_map(tmp_path: Path) -> None:
    f = tmp_path / "small.map"
    f.write_text(MAP)
    w = load_world(f, start=(3, 4), goal=(0, 0), goal_radius=0.5)
    assert w.shape == (4, 5)
    assert w.free.sum() == 16  # @, @, T and W blocked; G and S free
    assert w.start_cell == (3, 4) and w.goal[0, 0]


@pytest.mark.parametrize("text,match", [
    ("type octile\nheight 2\nwidth 2\n..\n..\n", "before 'map'"),
    ("type octile\nheight 2\nwidth 2\n", "no 'map' line"),
    ("type octile\nheight 2\nwidth 3\nmap\n..\n..\n", "expected 3 characters"),
    ("type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "expected 3 rows"),
    ("type octile\nheight 1\nwidth 2\nmap\n.x\n", "unknown terrain"),
    ("type octile\nheight x\nwidth 2\nmap\n..\n", "integer 'height'"),
])
def test_moving_ai_errors(text: str, match: str) -> None:
    with pytest.raises(ModelValidationError, match=match):
        parse_moving_ai(text, start=(0, 0), goal=(0, 1))


def test_map_needs_start_and_goal(tmp_path: Path) -> None:
    f = tmp_path / "m.map"
    f.write_text(MAP)
    with pytest.raises(ModelValidationError, match="--start"):
        load_world(f)


def test_npy_and_png(tmp_path: Path) -> None:
    grid = np.zeros((6, 7), dtype=np.uint8)
    grid[2, 1:6] = 1
    np.save(tmp_path / "g.npy", grid)
    w = load_world(tmp_path / "g.npy", start=(5, 3), goal=(0, 3))
    assert w.free.sum() == 42 - 5
    pytest.importorskip("matplotlib")
    import matplotlib.image as mpimg

    img = np.ones((6, 7, 3))
    img[2, 1:6] = 0.0
    mpimg.imsave(tmp_path / "g.png", img)
    w2 = load_world(tmp_path / "g.png", start=(5, 3), goal=(0, 3))
    np.testing.assert_array_equal(w2.free, w.free)


def test_jostle_world_toml(tmp_path: Path) -> None:
    f = tmp_path / "w.toml"
    f.write_text('format = "jostle-world/1"\nname = "box"\nbounds = [0, 0, 10, 10]\nresolution = 0.5\n'
                 'obstacles = [[[2, 2], [8, 2], [8, 4], [2, 4]]]\nstart = [5, 1]\n'
                 'goal = {center = [5, 9], radius = 1}\n')
    w = load_world(f)
    assert w.shape == (20, 20) and w.name == "box"
    assert (~w.free).sum() == 12 * 4  # 6 x 2 world units at 0.5 per cell
    assert w.start_cell == (18, 10) and w.goal.any()


def test_fifo_and_huge_values_rejected(tmp_path: Path) -> None:
    fifo = tmp_path / "f.map"
    os.mkfifo(fifo)
    with pytest.raises(ModelValidationError, match="not a regular file"):
        load_world(fifo)
    f = tmp_path / "w.json"
    f.write_text('{"format": "jostle-world/1", "bounds": [0, 0, 1e308, 1], "start": [0, 0], '
                 '"goal": {"center": [0, 0]}}')
    with pytest.raises(ModelValidationError):
        load_world(f)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=200))
def test_map_parser_never_crashes(text: str) -> None:
    try:
        parse_moving_ai(text, start=(0, 0), goal=(0, 0))
    except JostleError:
        pass
