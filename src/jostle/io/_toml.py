"""TOML text to a document: rtoml on large documents, tomllib's semantics and messages always.

Shared by every TOML reader (task, strategy and world files).
"""

from __future__ import annotations

import re
import tomllib
from typing import Any

from jostle.errors import TaskFileError

__all__ = ["MAX_KEY_PARTS", "loads_toml"]


#: TOML documents from this size are parsed by rtoml (extra ``io``) when it is installed
_RTOML_MIN_CHARS = 1 << 16


#: at most this many dot-separated parts in one TOML key: tomllib's time grows with the square
#: of a dotted key's length (measured: 8 000 parts 1.2 s, 50 000 parts about 45 s)
MAX_KEY_PARTS = 1000

# a line's text before its first "=" with more than MAX_KEY_PARTS dots (the parts contain no dot,
# so the match is linear: no backtracking)
_LONG_KEY = re.compile(r"^[^=\n.]*(?:\.[^=\n.]*){" + str(MAX_KEY_PARTS) + "}", re.MULTILINE)


def loads_toml(text: str, shown: str = "<text>") -> Any:
    """``tomllib.loads``, through the compiled rtoml parser first on large documents.

    rtoml (Rust, TOML 1.0) gives the same document on what it accepts, about 7x faster (a
    10^5-state task file: 0.5 s against 3.6 s, measured); it refuses some valid documents that
    tomllib reads (integers beyond 64 bits, floats that overflow) and stops at a recursion limit.
    On any refusal the document goes to tomllib, so every error message (and every edge case)
    is tomllib's.  Before either, a key of more than :data:`MAX_KEY_PARTS` dotted parts is
    refused (a ``TaskFileError`` naming ``shown`` and the line): tomllib's time grows with its
    square.
    """
    if text.count(".") > MAX_KEY_PARTS:
        hit = _LONG_KEY.search(text)
        if hit is not None:
            line = text.count("\n", 0, hit.start()) + 1
            where = f"{shown}: " if shown else ""
            raise TaskFileError(f"{where}line {line}: a key of more than {MAX_KEY_PARTS} "
                                "dotted parts; TOML keys are nested too deeply")
    if len(text) >= _RTOML_MIN_CHARS:
        try:
            import rtoml
        except ImportError:
            pass
        else:
            try:
                return rtoml.loads(text)
            except Exception:  # any refusal: tomllib decides, with its own message
                pass
    return tomllib.loads(text)
