"""Part files (``format = "jostle-part/1"``, TOML or JSON) and the part resolver of the CLI.

A part file::

    format = "jostle-part/1"
    name = "bracket"
    vertices = [[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]]   # either winding
    com = [1.1, 0.8]                                               # optional; default centroid
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from jostle._atomic import atomic_write_text
from jostle._validate import shorten
from jostle.continuous.parts.polygon import Part, builtin_part
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io.files import read_document

__all__ = ["MAX_COORDINATE", "MAX_NONCONVEX_VERTICES", "MAX_PART_VERTICES", "MIN_RELATIVE_EXTENT",
           "PART_FORMAT", "load_part", "part_from_dict", "part_to_dict", "resolve_part",
           "save_part"]

PART_FORMAT = "jostle-part/1"
_KEYS = ("format", "name", "vertices", "com")
#: Most outline vertices a part file may have (as the built-in ``ngon-N``).
MAX_PART_VERTICES = 100_000
#: Most vertices of a non-convex outline: its self-intersection test compares every pair of
#: edges (n^2/2 pairs; 2000 vertices take about 0.1 s and 100 MB).
MAX_NONCONVEX_VERTICES = 2_000
#: Largest coordinate magnitude; an outline's extent must also be at least
#: :data:`MIN_RELATIVE_EXTENT` of its largest coordinate (and positive), so that its geometry
#: is resolved in float64.
MAX_COORDINATE = 1e9
MIN_RELATIVE_EXTENT = 1e-9
_MAX_NAME = 200


def _plain(text: str, limit: int) -> str:
    """``text`` with control characters escaped, cut to ``limit`` characters when longer."""
    shown = text.encode("unicode_escape").decode("ascii") if not text.isprintable() else text
    if len(shown) <= limit:
        return shown
    return f"{shown[:limit - 1]}… ({len(shown)} chars)"


def _coordinate(x: object, where: str, source: str) -> float:
    """One coordinate as a finite float within :data:`MAX_COORDINATE`, else a one-line error."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        what = "com must be [x, y] numbers" if where.startswith("com") else (
            "vertices must be a list of [x, y] number pairs")
        raise TaskFileError(f"{source}: {what} ({where} is {shorten(x, 60)})")
    try:
        v = float(x)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v) or abs(v) > MAX_COORDINATE:
        raise TaskFileError(f"{source}: {where} is {shorten(x, 60)}; expected a finite number "
                            f"within ±{MAX_COORDINATE:g}")
    return v


def _pairs(value: object, key: str, source: str, *, limit: int) -> np.ndarray:
    """A list of [x, y] number pairs as an (n, 2) array, validated entry by entry."""
    if not isinstance(value, list):
        raise TaskFileError(f"{source}: {key} must be a list of [x, y] number pairs (not "
                            f"{shorten(value, 60)})")
    if len(value) > limit:
        raise TaskFileError(f"{source}: {key} has {len(value)} vertices; expected at most "
                            f"{limit}")
    out = np.empty((len(value), 2))
    for i, v in enumerate(value):
        if not (isinstance(v, list) and len(v) == 2):
            raise TaskFileError(f"{source}: {key} must be a list of [x, y] number pairs "
                                f"({key}[{i}] is {shorten(v, 60)})")
        out[i, 0] = _coordinate(v[0], f"{key}[{i}][0]", source)
        out[i, 1] = _coordinate(v[1], f"{key}[{i}][1]", source)
    return out


def _convex_outline(v: np.ndarray) -> bool:
    """True when the closed outline turns one way throughout (a cheap test, no pairs)."""
    e = np.roll(v, -1, axis=0) - v
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    return bool((turn > 0).all() or (turn < 0).all())


def part_from_dict(doc: dict[str, Any], *, source: str = "<part>") -> Part:
    """Validate a part document and build the :class:`Part`.

    Every coordinate must be a finite number within ±:data:`MAX_COORDINATE`; an outline has at
    most :data:`MAX_PART_VERTICES` vertices, and at most :data:`MAX_NONCONVEX_VERTICES` when it
    is not convex; its extent must be positive and at least :data:`MIN_RELATIVE_EXTENT` of its
    largest coordinate.

    Raises
    ------
    TaskFileError
        One line naming the source and the offending entry (values shortened).

    Examples
    --------
    >>> part_from_dict({"format": "jostle-part/1", "name": "t",
    ...                 "vertices": [[0, 0], [1, 0], [0, 1]]}).area
    0.5
    """
    source = _plain(str(source), 200)
    if not isinstance(doc, dict):
        raise TaskFileError(f"{source}: the document is {type(doc).__name__}; expected a "
                            "table/object")
    fmt = doc.get("format")
    if fmt != PART_FORMAT:
        raise TaskFileError(f"{source}: format={shorten(fmt, 60)}; expected {PART_FORMAT!r}")
    extra = sorted((k for k in doc if k not in _KEYS), key=str)
    if extra:
        raise TaskFileError(f"{source}: unknown key {shorten(extra[0], 60)}; expected one of "
                            f"{list(_KEYS)}")
    name = doc.get("name")
    if not isinstance(name, str) or not name or len(name) > _MAX_NAME:
        raise TaskFileError(f"{source}: name={shorten(name, 60)}; expected a non-empty string "
                            f"of at most {_MAX_NAME} characters")
    verts = _pairs(doc.get("vertices"), "vertices", source, limit=MAX_PART_VERTICES)
    com = doc.get("com")
    c = None
    if com is not None:
        if not (isinstance(com, list) and len(com) == 2):
            raise TaskFileError(f"{source}: com={shorten(com, 60)}; expected [x, y] numbers")
        c = np.array([_coordinate(com[0], "com[0]", source), _coordinate(com[1], "com[1]", source)])
    if len(verts) >= 3:
        extent = float(np.ptp(verts, axis=0).max())
        big = float(np.abs(verts).max())
        if extent <= 0 or extent < MIN_RELATIVE_EXTENT * big:
            raise TaskFileError(
                f"{source}: the outline's extent {extent:.3g} is too small for coordinates up to "
                f"{big:.3g}; expected at least {MIN_RELATIVE_EXTENT:g} of them")
        if len(verts) > MAX_NONCONVEX_VERTICES and not _convex_outline(verts):
            raise TaskFileError(
                f"{source}: {len(verts)} vertices, not convex; expected at most "
                f"{MAX_NONCONVEX_VERTICES} for a non-convex outline")
    from scipy.spatial import QhullError

    try:
        with np.errstate(all="ignore"):
            return Part(name, verts, c)
    except ModelValidationError as exc:
        raise TaskFileError(f"{source}: {_plain(str(exc), 300)}") from None
    except QhullError as exc:  # a sliver thinner than Qhull resolves at these coordinates
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "precision error"
        raise TaskFileError(f"{source}: the outline is too thin to resolve (convex hull: "
                            f"{_plain(first, 120)}); expected a polygon of "
                            "positive width") from None


def part_to_dict(part: Part) -> dict[str, Any]:
    """The part file's document (inverse of :func:`part_from_dict`)."""
    return part.to_dict()


def load_part(path: str | os.PathLike[str]) -> Part:
    """Load a part file (``.toml`` or ``.json``)."""
    return part_from_dict(read_document(path), source=str(path))


def save_part(part: Part, path: str | os.PathLike[str]) -> None:
    """Write a part file (JSON for ``.json``, else TOML), atomically."""
    p = Path(path)
    doc = part_to_dict(part)
    if p.suffix.lower() == ".json":
        text = json.dumps(doc, indent=2) + "\n"
    else:
        def arr(a: Any) -> str:
            return "[" + ", ".join(arr(x) if isinstance(x, list) else repr(float(x)) for x in a) + "]"

        lines = [f'format = "{PART_FORMAT}"', f"name = {json.dumps(part.name)}",
                 f"vertices = {arr(doc['vertices'])}"]
        if "com" in doc:
            lines.append(f"com = {arr(doc['com'])}")
        text = "\n".join(lines) + "\n"
    atomic_write_text(p, text)


def resolve_part(spec: str) -> Part:
    """A part from a file path (when it exists or ends in .toml/.json) or a built-in name.

    Raises
    ------
    TaskFileError
        An unreadable or invalid file, or a path the system refuses (too long, ...).
    ModelValidationError
        An unknown or invalid built-in name.
    """
    if not isinstance(spec, str) or not spec or len(spec) > 4096 or "\0" in spec:
        raise TaskFileError(f"part={shorten(spec, 80)}: expected a part file or a built-in "
                            "part name")
    p = Path(spec)
    try:
        exists = p.exists()
    except OSError as exc:  # e.g. a name component longer than the file system allows
        raise TaskFileError(f"{_plain(spec, 80)}: {exc.strerror or exc}") from None
    if p.suffix.lower() in (".toml", ".json") or exists:
        return load_part(p)
    return builtin_part(spec)
