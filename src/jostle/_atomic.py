"""Atomic file writes: a temporary file beside the target, then os.replace.

The file is created with the permissions the umask gives (``0o666 & ~umask``), as ``open`` would,
not the ``0o600`` of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from jostle._validate import umask

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_json", "atomic_write_text"]


@contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` atomically."""
    target = Path(path)
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory; expected a file path", str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, mode) as fh:
            os.fchmod(fh.fileno(), 0o666 & ~umask())  # mkstemp gives 0600; follow the umask
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def atomic_write_json(path: str | os.PathLike[str], obj: Any, *, indent: int = 2) -> None:
    """Write ``obj`` as JSON (infinity as the string "inf") to ``path`` atomically."""
    atomic_write_text(path, json.dumps(json_safe(obj), indent=indent, sort_keys=False) + "\n")


def json_safe(obj: Any) -> Any:
    """Recursively convert numpy scalars/arrays and non-finite floats to JSON-ready values.

    ``inf`` becomes the string ``"inf"`` (and ``-inf`` ``"-inf"``, NaN ``"nan"``), as the CLI's
    machine-readable outputs promise.
    """
    import math

    import numpy as np

    t = type(obj)  # exact-type fast paths first: a 10^5-state analysis has 4·10^5 values
    if t is float:
        return obj if math.isfinite(obj) else ("nan" if obj != obj else ("inf" if obj > 0 else "-inf"))
    if t is str or t is int or t is bool or obj is None:
        return obj
    if t is dict:  # leaves inline: finite floats (x - x == 0), strings and ints pass as they are
        return {(k if type(k) is str else str(k)):
                (v if (type(v) is float and v - v == 0.0) or type(v) is str or type(v) is int
                 else json_safe(v)) for k, v in obj.items()}
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    return obj
