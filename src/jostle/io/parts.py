"""Part files (``format = "jostle-part/1"``, TOML or JSON) and the part resolver of the CLI.

A part file::

    format = "jostle-part/1"
    name = "bracket"
    vertices = [[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]]   # either winding
    com = [1.1, 0.8]                                               # optional; default centroid
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from jostle._atomic import atomic_write_text
from jostle.continuous.parts.polygon import Part, builtin_part
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io.files import read_document

__all__ = ["PART_FORMAT", "load_part", "part_from_dict", "part_to_dict", "resolve_part",
           "save_part"]

PART_FORMAT = "jostle-part/1"
_KEYS = ("format", "name", "vertices", "com")


def part_from_dict(doc: dict[str, Any], *, source: str = "<part>") -> Part:
    """Validate a part document and build the :class:`Part`.

    Raises
    ------
    TaskFileError
        One line naming the source and the offending entry.

    Examples
    --------
    >>> part_from_dict({"format": "jostle-part/1", "name": "t",
    ...                 "vertices": [[0, 0], [1, 0], [0, 1]]}).area
    0.5
    """
    fmt = doc.get("format")
    if fmt != PART_FORMAT:
        raise TaskFileError(f"{source}: format={fmt!r}; expected {PART_FORMAT!r}")
    extra = sorted(set(doc) - set(_KEYS))
    if extra:
        raise TaskFileError(f"{source}: unknown key {extra[0]!r}; expected one of {list(_KEYS)}")
    name = doc.get("name")
    if not isinstance(name, str) or not name:
        raise TaskFileError(f"{source}: name={name!r}; expected a non-empty string")
    verts = doc.get("vertices")
    if not isinstance(verts, list) or not all(
            isinstance(v, list) and len(v) == 2 and all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in v) for v in verts):
        raise TaskFileError(f"{source}: vertices must be a list of [x, y] number pairs")
    com = doc.get("com")
    if com is not None and not (isinstance(com, list) and len(com) == 2 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in com)):
        raise TaskFileError(f"{source}: com={com!r}; expected [x, y] numbers")
    try:
        return Part(name, np.array(verts, dtype=np.float64),
                    None if com is None else np.array(com, dtype=np.float64))
    except ModelValidationError as exc:
        raise TaskFileError(f"{source}: {exc}") from None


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
    """A part from a file path (when it exists or ends in .toml/.json) or a built-in name."""
    p = Path(spec)
    if p.suffix.lower() in (".toml", ".json") or p.exists():
        return load_part(p)
    return builtin_part(spec)
