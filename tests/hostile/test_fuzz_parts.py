"""Hypothesis fuzzing of part files (issue 12): ``jostle.io.parts``, the parts wing's reader.

Property: whatever the bytes, the document or the values (random and mutated TOML/JSON, huge
numbers, NaN, wrong types, deep nesting, huge vertex counts), :func:`load_part` and
:func:`part_from_dict` either return a valid :class:`Part` or raise :class:`TaskFileError` with
one short line, quickly; and ``jostle parts rest FILE`` exits with a code, never a traceback.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jostle.cli import main
from jostle.continuous.parts.polygon import Part
from jostle.errors import TaskFileError
from jostle.io.parts import MAX_PART_VERTICES, load_part, part_from_dict, save_part

FAST = settings(max_examples=150, deadline=2000,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

_NUMS = st.one_of(
    st.integers(min_value=-10**30, max_value=10**30), st.integers(),
    st.floats(allow_nan=True, allow_infinity=True), st.just(1e308), st.just(-1e308),
    st.just(5e-324), st.just(10**400), st.just(float("nan")), st.booleans())
_SCALARS = st.one_of(_NUMS, st.none(), st.text(max_size=12), st.just("x" * 5000),
                     st.just("\x1b]0;pwned\x07"))
_VALUES = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=5), inner, max_size=3)),
    max_leaves=15)
_GOOD = {"format": "jostle-part/1", "name": "bracket",
         "vertices": [[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]], "com": [1.1, 0.8]}


def _check_error(exc: TaskFileError) -> None:
    msg = str(exc)
    assert "\n" not in msg and len(msg) < 1000, msg[:300]
    assert "\x1b" not in msg and "\x07" not in msg


def _check_part(part: Part) -> None:
    assert np.isfinite(part.vertices).all() and np.isfinite(part.com).all()
    assert part.area > 0 and len(part.vertices) <= MAX_PART_VERTICES


def _load_dict(doc: Any) -> None:
    t0 = time.perf_counter()
    try:
        part = part_from_dict(doc, source="fuzz")
    except TaskFileError as exc:
        _check_error(exc)
    else:
        _check_part(part)
    assert time.perf_counter() - t0 < 5.0


@FAST
@given(st.sampled_from(["format", "name", "vertices", "com", "extra"]), _VALUES)
def test_part_dict_mutations(key: str, value: object) -> None:
    doc = json.loads(json.dumps(_GOOD))
    doc[key] = value
    _load_dict(doc)


@FAST
@given(st.lists(st.lists(_NUMS, min_size=0, max_size=3), max_size=8), st.one_of(st.none(), _VALUES))
def test_part_vertex_values(verts: list[list[Any]], com: Any) -> None:
    doc: dict[str, Any] = {"format": "jostle-part/1", "name": "v", "vertices": verts}
    if com is not None:
        doc["com"] = com
    _load_dict(doc)


@FAST
@given(st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)), min_size=3, max_size=40),
       st.floats(1e-300, 1e300))
def test_part_random_polygons(points: list[tuple[float, float]], scale: float) -> None:
    # random outlines (mostly self-intersecting) at every scale: refused or valid, never a crash
    doc = {"format": "jostle-part/1", "name": "r",
           "vertices": [[x * scale / 1e6, y * scale / 1e6] for x, y in points]}
    _load_dict(doc)


@FAST
@given(st.floats(1e-16, 1e-6), st.sampled_from([0.0, 1.0, 1e3, 1e6, -1e8]),
       st.floats(-2.0, 2.0), st.sampled_from([None, [0.5, 0.0], [0.5, 1e-300]]))
def test_part_slivers(height: float, offset: float, apex: float, com: list[float] | None) -> None:
    # thin triangles far from the origin: below Qhull's resolution its error must not escape
    doc: dict[str, Any] = {"format": "jostle-part/1", "name": "sliver",
                           "vertices": [[offset, offset], [offset + 1.0, offset],
                                        [offset + apex, offset + height]]}
    if com is not None:
        doc["com"] = [offset + com[0], offset + com[1]]
    _load_dict(doc)


@pytest.mark.parametrize("verts", [
    [[0, 0], [10**400, 0], [0, 1]],  # OverflowError converting the int
    [[0, 0], [1e308, 0], [0, 1]],  # overflow in the geometry
    [[-1e308, 0], [1e308, 0], [0, 1]],
    [[1e9, 1e9], [1e9 + 1e-6, 1e9], [1e9, 1e9 + 1e-6]],  # Qhull: initial simplex is flat
    [[1e3, 1e3], [1e3 + 1, 1e3], [1e3 + 0.5, 1e3 + 1e-12]],
    [[1e6, 1e6], [1e6 + 1, 1e6], [1e6 + 0.5, 1e6 + 1e-10]],
])
def test_part_values_that_crashed_the_reader(verts: list[list[float]]) -> None:
    with pytest.raises(TaskFileError) as info:
        part_from_dict({"format": "jostle-part/1", "name": "x", "vertices": verts})
    _check_error(info.value)


@pytest.mark.parametrize("doc", [[1, 2], "text", None, {"format": "x" * 5000},
                                 {"format": "jostle-part/1", "name": "n" * 5000,
                                  "vertices": [[0, 0], [1, 0], [0, 1]]},
                                 {"format": "jostle-part/1", "name": "c",
                                  "vertices": [[0, 0], [1, 0], [0, 1]], "com": [0.1] * 5000}])
def test_part_documents_that_crashed_or_flooded(doc: object) -> None:
    with pytest.raises(TaskFileError) as info:
        part_from_dict(doc)  # type: ignore[arg-type]
    _check_error(info.value)


@FAST
@given(_VALUES)
def test_part_document_of_any_shape(doc: object) -> None:
    _load_dict(doc)


@FAST
@given(st.binary(max_size=400), st.sampled_from([".toml", ".json"]))
def test_part_file_bytes(tmp_path: Path, data: bytes, suffix: str) -> None:
    f = tmp_path / f"p{suffix}"
    f.write_bytes(data)
    try:
        _check_part(load_part(f))
    except TaskFileError as exc:
        _check_error(exc)


def _mutate(text: str, data: st.DataObject) -> str:
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        kind = data.draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = data.draw(st.sampled_from(
            ["[", "]", "{", "}", ",", "\"", "=", "nan", "inf", "-", "1e999", "9" * 40, "0x10",
             "true", "[[[[[[[[", "\n", "#", "'", ".", "e"]))
        if kind == "insert":
            text = text[:i] + piece + text[i:]
        elif kind == "delete":
            text = text[:i] + text[i + len(piece):]
        else:
            text = text[:i] + piece + text[i + len(piece):]
    return text


@FAST
@given(st.data(), st.sampled_from([".toml", ".json"]))
def test_part_file_mutated_text(tmp_path: Path, data: st.DataObject, suffix: str) -> None:
    f = tmp_path / f"good{suffix}"
    save_part(part_from_dict(_GOOD), f)
    f.write_text(_mutate(f.read_text(encoding="utf-8"), data), encoding="utf-8")
    try:
        _check_part(load_part(f))
    except TaskFileError as exc:
        _check_error(exc)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_part_file_round_trip(tmp_path: Path, suffix: str) -> None:
    part = part_from_dict(_GOOD)
    save_part(part, tmp_path / f"b{suffix}")
    back = load_part(tmp_path / f"b{suffix}")
    np.testing.assert_array_equal(back.vertices, part.vertices)
    np.testing.assert_array_equal(back.com, part.com)


@pytest.mark.parametrize("depth", [50, 5000, 200_000])
@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_part_deep_nesting(tmp_path: Path, depth: int, suffix: str) -> None:
    f = tmp_path / f"deep{suffix}"
    nest = "[" * depth + "]" * depth
    if suffix == ".json":
        f.write_text('{"format": "jostle-part/1", "name": "d", "vertices": ' + nest + "}")
    else:
        f.write_text(f'format = "jostle-part/1"\nname = "d"\nvertices = {nest}\n')
    with pytest.raises(TaskFileError) as info:
        load_part(f)
    _check_error(info.value)


@pytest.mark.parametrize("n", [MAX_PART_VERTICES + 1, 3 * MAX_PART_VERTICES])
def test_part_too_many_vertices(n: int) -> None:
    t = 2 * np.pi * np.arange(n) / n
    doc = {"format": "jostle-part/1", "name": "many",
           "vertices": np.column_stack([np.cos(t), np.sin(t)]).tolist()}
    with pytest.raises(TaskFileError, match=f"{n} vertices; expected at most {MAX_PART_VERTICES}"):
        part_from_dict(doc)


def test_part_large_nonconvex_outline_is_quick() -> None:
    # a star with many spikes: the self-intersection test is quadratic, so the reader refuses
    # beyond its cap at once instead of allocating n^2/2 edge pairs
    from jostle.io.parts import MAX_NONCONVEX_VERTICES

    def star(k: int) -> list[list[float]]:
        t = 2 * np.pi * np.arange(2 * k) / (2 * k)
        r = np.where(np.arange(2 * k) % 2 == 0, 1.0, 0.5)
        return np.column_stack([r * np.cos(t), r * np.sin(t)]).tolist()

    ok = part_from_dict({"format": "jostle-part/1", "name": "star",
                         "vertices": star(MAX_NONCONVEX_VERTICES // 2)})
    assert not ok.convex
    t0 = time.perf_counter()
    with pytest.raises(TaskFileError, match="not convex"):
        part_from_dict({"format": "jostle-part/1", "name": "star",
                        "vertices": star(MAX_NONCONVEX_VERTICES)})
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("value", ["1e308", "-1e308", "1e300", "nan", "inf", "-inf",
                                   str(10**400), "9223372036854775807"])
def test_part_huge_or_nonfinite_coordinates(tmp_path: Path, value: str) -> None:
    f = tmp_path / "h.toml"
    f.write_text(f'format = "jostle-part/1"\nname = "h"\n'
                 f"vertices = [[0, 0], [{value}, 0], [0, 1]]\n")
    with pytest.raises(TaskFileError) as info:
        load_part(f)
    _check_error(info.value)


@settings(max_examples=25, deadline=10_000,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_parts_rest_cli_on_mutated_files(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         data: st.DataObject) -> None:
    f = tmp_path / "p.toml"
    save_part(part_from_dict(_GOOD), f)
    f.write_text(_mutate(f.read_text(encoding="utf-8"), data), encoding="utf-8")
    rc = main(["parts", "rest", str(f)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert rc == 0 or (rc != 0 and err.strip() and len(err.strip().splitlines()) == 1), err
    assert math.isfinite(rc)


@pytest.mark.parametrize("spec", ["x" * 5000, "a/" * 3000, "x" * 300 + ".toml", "", "a\0b",
                                  "rectangle-" + "9" * 5000 + "x1", "\x1b[2J.toml"])
def test_resolve_part_hostile_specs(spec: str) -> None:
    from jostle.errors import ModelValidationError
    from jostle.io.parts import resolve_part

    with pytest.raises(ModelValidationError) as info:
        resolve_part(spec)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400 and "\x1b" not in msg


def test_builtin_part_sizes_keep_their_exponent() -> None:
    # the size pattern's exponent used to fall outside its group: rectangle-2e3x1 was 2 x 1
    from jostle.errors import ModelValidationError
    from jostle.io.parts import resolve_part

    assert resolve_part("rectangle-2e3x1").hull_vertices[:, 0].max() == 1000.0
    assert resolve_part("triangle-3e0-4-5").area == pytest.approx(6.0, rel=1e-12)
    with pytest.raises(ModelValidationError, match="'1e999' must be a positive number"):
        resolve_part("rectangle-1e999x1")
