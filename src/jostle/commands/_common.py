"""Shared helpers for CLI handlers: exit codes, JSON and table output."""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

from jostle._atomic import json_safe

__all__ = ["CHECK_FAILED", "ERROR", "OK", "USAGE", "emit_json", "format_table", "info"]

OK = 0
ERROR = 1
USAGE = 2
CHECK_FAILED = 3


def emit_json(obj: Any) -> None:
    """Print ``obj`` as JSON on stdout (infinity as "inf", numpy values converted)."""
    sys.stdout.write(json.dumps(json_safe(obj), indent=2) + "\n")


def info(msg: str) -> None:
    """A progress or informational line on stderr."""
    sys.stderr.write(msg + "\n")


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        if x != x:
            return "nan"
        if x in (float("inf"), float("-inf")):
            return "inf" if x > 0 else "-inf"
        return f"{x:.6g}"
    return str(x)


def format_table(rows: Sequence[Sequence[Any]], *, header: Sequence[str] | None = None) -> str:
    """Render rows as an aligned plain-text table."""
    cells = [[_fmt(c) for c in r] for r in rows]
    if header is not None:
        cells.insert(0, [str(h) for h in header])
    if not cells:
        return ""
    widths = [max(len(r[i]) for r in cells if i < len(r)) for i in range(max(map(len, cells)))]
    lines = []
    for k, r in enumerate(cells):
        lines.append("  ".join(c.rjust(widths[i]) if i else c.ljust(widths[i])
                               for i, c in enumerate(r)).rstrip())
        if k == 0 and header is not None:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
