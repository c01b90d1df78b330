"""Part files (format jostle-part/1): round trips and one-line errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from jostle.continuous.parts import builtin_part
from jostle.errors import TaskFileError
from jostle.io.parts import load_part, part_from_dict, resolve_part, save_part


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    p = builtin_part("L-shape")
    path = tmp_path / f"l{suffix}"
    save_part(p, path)
    q = load_part(path)
    assert q.name == p.name and np.array_equal(q.vertices, p.vertices)
    np.testing.assert_allclose(q.com, p.com, atol=0)
    assert resolve_part(str(path)).name == "L-shape"


def test_com_round_trip(tmp_path: Path) -> None:
    doc = {"format": "jostle-part/1", "name": "w", "vertices": [[0, 0], [0, 2], [2, 2], [2, 0]],
           "com": [0.5, 1]}
    path = tmp_path / "w.json"
    path.write_text(json.dumps(doc))
    p = load_part(path)
    assert p.com.tolist() == [0.5, 1.0]
    save_part(p, tmp_path / "w.toml")
    assert load_part(tmp_path / "w.toml").com.tolist() == [0.5, 1.0]


@pytest.mark.parametrize(("doc", "message"), [
    ({"format": "jostle-task/1", "name": "x", "vertices": []}, "format='jostle-task/1'; expected"),
    ({"format": "jostle-part/1", "name": "x", "vertices": [[0, 0], [1, 0], [0, 1]], "mass": 1},
     "unknown key 'mass'"),
    ({"format": "jostle-part/1", "name": "", "vertices": []}, "name=''; expected a non-empty"),
    ({"format": "jostle-part/1", "name": "x", "vertices": [[0, 0], [1, "a"], [0, 1]]},
     "vertices must be a list of [x, y] number pairs"),
    ({"format": "jostle-part/1", "name": "x", "vertices": [[0, 0], [1, 0]]},
     "src: part 'x': 2 vertices; expected at least 3"),
    ({"format": "jostle-part/1", "name": "x", "vertices": [[0, 0], [1, 0], [0, 1]], "com": [5, 5]},
     "src: part 'x': centre of mass [5.0, 5.0] is not strictly inside"),
])
def test_errors(doc: dict, message: str) -> None:
    with pytest.raises(TaskFileError, match=re.escape(message)):
        part_from_dict(doc, source="src")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TaskFileError, match="no such file"):
        resolve_part(str(tmp_path / "nope.toml"))
