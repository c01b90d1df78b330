"""Shared helpers for CLI handlers: exit codes, JSON and table output, the input boundary.

The boundary (issue 12): :func:`harden_parser` makes every ``type=float`` / ``type=int`` option
of every subcommand parse with the strict grammar (ASCII digits, no underscores, finite, bounded);
:func:`validate_args` then checks ranges, sizes against a memory estimate, and output paths,
all before a command starts computing.  ``cli.main`` calls both, so a command added later gets
them without code of its own.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from jostle._atomic import json_safe
from jostle._terminal import escape
from jostle._validate import check_memory, shorten
from jostle.errors import ParameterError

__all__ = ["CHECK_FAILED", "ERROR", "OK", "USAGE", "check_output_path", "command_path",
           "emit_json", "format_table", "harden_parser", "info", "print_usage", "save_plot",
           "strict_float", "strict_int", "strict_path", "validate_args"]

OK = 0
ERROR = 1
USAGE = 2
CHECK_FAILED = 3


#: outputs whose compact text is longer than this are printed without indentation (the C
#: encoder: the indenting one is pure Python, 4 s for a 10^5-state analysis)
COMPACT_JSON_AT = 4_000_000


def emit_json(obj: Any) -> None:
    """Print ``obj`` as JSON on stdout (infinity as "inf", numpy values converted).

    Indented by two spaces, except for very large outputs (compact text of more than
    :data:`COMPACT_JSON_AT` characters, about 2·10^5 values), which are printed on one line
    (encoded once: the compact text is the one printed).
    """
    safe = json_safe(obj)
    text = json.dumps(safe)
    if len(text) <= COMPACT_JSON_AT:
        text = json.dumps(safe, indent=2)
    sys.stdout.write(text + "\n")


def info(msg: str) -> None:
    """A progress or informational line on stderr."""
    sys.stderr.write(escape(msg) + "\n")


def print_usage(parser: argparse.ArgumentParser) -> int:
    """A topic group called without a subcommand: its help on stdout, exit code :data:`USAGE`."""
    parser.print_help()
    return USAGE


def save_plot(handles: Any, path: str | os.PathLike[str]) -> None:
    """Save a plotting function's figure (``handles.figure``) to ``path`` and say so on stderr."""
    from jostle.plotting import save_figure

    save_figure(handles.figure, path)
    info(f"wrote {path}")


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



# --- strict option types ---------------------------------------------------------------------

_FLOAT_RE = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_INT_RE = re.compile(r"[+-]?[0-9]+", re.ASCII)
_MAX_OPTION_CHARS = 100
#: Largest magnitude of a float option: its square, and products of two, stay finite.
MAX_FLOAT_MAGNITUDE = 1e100
#: Integers given on the command line fit a signed 64-bit integer.
INT64_MAX = 2**63 - 1


def strict_float(text: str) -> float:
    """An argparse type: a finite float in ASCII decimal notation (no ``nan``, ``inf``, ``1_0``)."""
    t = text.strip()
    if len(t) > _MAX_OPTION_CHARS or not _FLOAT_RE.fullmatch(t):
        raise argparse.ArgumentTypeError(
            f"{shorten(text, 60)}: expected a finite decimal number such as 0.5, 3 or 1e-6")
    x = float(t)
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{shorten(text, 60)}: out of range for a float")
    return x


def strict_int(text: str) -> int:
    """An argparse type: an integer in ASCII digits with ``|n| <= 2**63 - 1``."""
    t = text.strip()
    if len(t) > _MAX_OPTION_CHARS or not _INT_RE.fullmatch(t):
        raise argparse.ArgumentTypeError(f"{shorten(text, 60)}: expected an integer in ASCII "
                                         "digits")
    if len(t.lstrip("+-").lstrip("0")) > 19 or abs(int(t)) > INT64_MAX:
        raise argparse.ArgumentTypeError(f"{shorten(text, 60)}: out of range (at most 2^63-1 "
                                         "in magnitude)")
    return int(t)


strict_float.__name__ = "float"  # argparse names the type in "invalid float value" messages
strict_int.__name__ = "int"


def strict_path(text: str) -> Path:
    """An argparse type: a non-empty path without NUL characters."""
    if text == "" or "\x00" in text:
        raise argparse.ArgumentTypeError(f"{shorten(text, 60)}: expected a path")
    return Path(text)


strict_path.__name__ = "path"


def harden_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Swap ``float``/``int``/``Path`` option types for the strict ones, recursively."""
    for action in parser._actions:
        if action.type is float:
            action.type = strict_float
        elif action.type is int:
            action.type = strict_int
        elif action.type is Path:
            action.type = strict_path
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                harden_parser(sub)
    return parser


# --- output paths ----------------------------------------------------------------------------

def check_output_path(path: str | os.PathLike[str], option: str, *, kind: str = "file") -> None:
    """Raise :class:`ParameterError` now if ``path`` cannot be written later.

    ``kind="file"``: ``path`` must not be a directory; ``kind="dir"``: it must be a directory if
    it exists.  The deepest existing ancestor must be a directory in which a file can be
    created: this is probed by creating and removing an empty temporary file, which catches
    read-only mounts, immutable directories and missing permissions alike (also for root).
    """
    p = Path(path)
    shown = shorten(str(path), 200)
    try:
        if str(path) == "" or "\x00" in str(path):
            raise ParameterError(f"{option}={shown}: expected a path")
        if kind == "file":
            if p.is_dir():
                raise ParameterError(f"{option}={shown}: is a directory; expected a file path")
            start = p.parent
        else:
            if p.exists() and not p.is_dir():
                raise ParameterError(f"{option}={shown}: is a file; expected a directory")
            start = p if p.exists() else p.parent
        anc = start
        while not anc.exists() and not anc.is_symlink() and anc != anc.parent:
            anc = anc.parent
        if not anc.is_dir():
            raise ParameterError(f"{option}={shown}: {shorten(str(anc), 200)} is not a directory")
        fd, probe = tempfile.mkstemp(prefix=".jostle-probe-", dir=anc)
        os.close(fd)
        os.unlink(probe)
    except ParameterError:
        raise
    except OSError as exc:
        where = shorten(exc.filename, 200) if exc.filename else shown
        raise ParameterError(f"{option}={shown}: cannot write there ({where}: "
                             f"{exc.strerror or exc})") from None


#: Output options, by destination, and whether each names a file or a directory.
OUTPUT_OPTIONS = {"output": "file", "out": "dir", "store": "dir", "figures": "dir",
                  "plot": "file", "figure": "file", "field_plot": "file", "dot": "file"}


# --- option rules ----------------------------------------------------------------------------

#: Integer ranges by destination (inclusive; None: unbounded); ``(command, dest)`` overrides.
INT_RULES: dict[Any, tuple[int | None, int | None]] = {
    "seed": (0, 2**64 - 1), "horizon": (1, None), "max_states": (1, None), "limit": (0, None),
    "steps": (0, 2**31 - 2), "trials": (0, None), "workers": (1, 1024), "points": (2, None),
    "mc_samples": (0, None), "dim": (2, 3), "trajectories": (0, 10_000),
    "teeth": (1, None), "n_each": (1, 10_000), "grid": (8, None), "loop": (0, None),
    "directions": (1, 3600),
    ("preimage backchain", "depth"): (1, None),
}

#: Float ranges by destination: (low, high, low inclusive, high inclusive).
FLOAT_RULES: dict[Any, tuple[float | None, float | None, bool, bool]] = {
    "tol": (0.0, 1.0, False, False),
    "outer": (0.0, None, False, False),
    ("plane times", "start"): (0.0, None, True, False),
    ("plane simulate", "start"): (0.0, None, True, False),
}

#: Bytes per unit of a size option (a coarse, generous estimate of what the command allocates).
MEMORY_PER_UNIT: dict[Any, float] = {
    "trials": 64.0, "points": 1024.0, "mc_samples": 21 * 64.0, "loop": 64.0,
    "max_states": 0.0, "trajectories": 5000 * 3 * 8.0,
    ("analyze", "horizon"): 64.0, ("peg run", "horizon"): 256.0,
}


def command_path(parser: argparse.ArgumentParser, args: argparse.Namespace
                 ) -> tuple[str, argparse.ArgumentParser]:
    """The subcommand chosen (``"plane times"``) and its parser."""
    names: list[str] = []
    current = parser
    while True:
        subs = [a for a in current._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = None
        for a in subs:
            name = getattr(args, a.dest, None) if a.dest != argparse.SUPPRESS else None
            if isinstance(name, str) and name in a.choices:
                chosen = a.choices[name]
                names.append(name)
                break
        if chosen is None:
            return " ".join(names), current
        current = chosen


def _option_name(action: argparse.Action) -> str:
    longs = [o for o in action.option_strings if o.startswith("--")]
    if longs:
        return longs[0]
    if action.option_strings:
        return action.option_strings[0]
    return str(action.metavar or action.dest).upper()


def _rule(table: dict[Any, Any], cmd: str, dest: str) -> Any:
    return table.get((cmd, dest), table.get(dest))


def _values(v: Any) -> list[Any]:
    return list(v) if isinstance(v, list | tuple) else [v]


def _check_float(name: str, x: float, rule: Any) -> None:
    if not math.isfinite(x):
        raise ParameterError(f"{name}={shorten(x)}: expected a finite number")
    if abs(x) > MAX_FLOAT_MAGNITUDE:  # squares and products of options must stay finite
        raise ParameterError(f"{name}={x!r}: out of range; expected |x| <= "
                             f"{MAX_FLOAT_MAGNITUDE:g}")
    if rule is None:
        return
    lo, hi, lo_in, hi_in = rule
    bad = (lo is not None and (x < lo or (x == lo and not lo_in))) or (
        hi is not None and (x > hi or (x == hi and not hi_in)))
    if bad:
        lo_t = "" if lo is None else f"{'>=' if lo_in else '>'} {lo:g}"
        hi_t = "" if hi is None else f"{'<=' if hi_in else '<'} {hi:g}"
        raise ParameterError(f"{name}={x!r}: expected a number {' and '.join(t for t in (lo_t, hi_t) if t)}")


def _check_int(name: str, x: int, rule: Any) -> None:
    lo, hi = rule if rule is not None else (None, None)
    lo = -INT64_MAX if lo is None else lo
    hi = INT64_MAX if hi is None else hi
    if not lo <= x <= hi:
        want = (f"an integer >= {lo}" if hi == INT64_MAX else
                f"an integer in [{lo}, {hi}]")
        raise ParameterError(f"{name}={shorten(x, 40)}: expected {want}")


#: Cross-option checks by subcommand (run after the per-option rules).
CROSS_CHECKS: dict[str, Callable[[argparse.Namespace], None]] = {}


def validate_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Check every option of the chosen subcommand before it runs.

    Floats must be finite; integers and some floats must lie in the ranges of
    :data:`INT_RULES` / :data:`FLOAT_RULES`; size options are checked against a memory estimate
    (:data:`MEMORY_PER_UNIT`); output paths (:data:`OUTPUT_OPTIONS`) must be writable.

    Raises
    ------
    ParameterError
        One line naming the option and the value.
    """
    cmd, leaf = command_path(parser, args)
    for action in leaf._actions:
        dest = action.dest
        if dest in (argparse.SUPPRESS, "help") or not hasattr(args, dest):
            continue
        value = getattr(args, dest)
        if value is None or isinstance(value, bool):
            continue
        name = _option_name(action)
        for x in _values(value):
            if isinstance(x, bool):
                continue
            if isinstance(x, float):
                _check_float(name, x, _rule(FLOAT_RULES, cmd, dest))
            elif isinstance(x, int):
                _check_int(name, x, _rule(INT_RULES, cmd, dest))
                per = _rule(MEMORY_PER_UNIT, cmd, dest)
                if per:
                    check_memory(f"{name}={x}", x * per)
        kind = OUTPUT_OPTIONS.get(dest)
        if kind is not None and isinstance(value, str | os.PathLike):
            check_output_path(value, name, kind=kind)
    check = CROSS_CHECKS.get(cmd)
    if check is not None:
        check(args)


def _plane_times(args: argparse.Namespace) -> None:
    if args.outer <= args.goal_radius:
        raise ParameterError(f"--outer={args.outer!r}: expected a reflecting radius beyond "
                             f"--goal-radius={args.goal_radius!r}")
    if args.start > args.outer:
        raise ParameterError(f"--start={args.start!r}: expected a start inside --outer="
                             f"{args.outer!r} (the diffusion's reflecting radius)")


def _plane_sweep(args: argparse.Namespace) -> None:
    for opt, vals, lo in (("--goal-radii", args.goal_radii, 0.0), ("--starts", args.starts, 0.0),
                          ("--biases", args.biases, None)):
        for v in vals:
            if not math.isfinite(v) or (lo is not None and v <= lo and opt == "--goal-radii") or (
                    lo is not None and v < lo):
                raise ParameterError(f"{opt}: {v!r}; expected finite "
                                     + ("positive " if opt == "--goal-radii" else
                                        "non-negative " if lo is not None else "") + "numbers")
    if args.outer <= max(args.goal_radii):
        raise ParameterError(f"--outer={args.outer!r}: expected a reflecting radius beyond the "
                             f"largest goal radius {max(args.goal_radii)!r}")


def _backchain(args: argparse.Namespace) -> None:
    chains = sum(args.directions ** d for d in range(1, min(args.depth, 64) + 1))
    if chains > 100_000:
        raise ParameterError(f"--directions={args.directions} --depth={args.depth}: up to "
                             f"{shorten(chains, 30)} chains to explore; at most 100000 are "
                             "allowed (lower --depth or --directions)")


#: Most sieve periods a C-space scene may hold (each is a polygon of the scene).
MAX_SIEVE_PERIODS = 10_000


def _sieve(args: argparse.Namespace) -> None:
    height = args.period if args.height is None else args.height
    if 0 <= args.cone_deg < 90 and args.period > 0 and height > 0:
        periods = height * math.tan(math.radians(args.cone_deg)) / args.period + 2
        if periods > MAX_SIEVE_PERIODS:
            raise ParameterError(
                f"--height={height!r} --cone-deg={args.cone_deg!r} --period={args.period!r}: the "
                f"cone spreads over {periods:.3g} periods; at most {MAX_SIEVE_PERIODS} are "
                "modelled (lower --height or --cone-deg)")


def _reproduce(args: argparse.Namespace) -> None:
    if args.only is not None and not [t for t in args.only.split(",") if t.strip()]:
        raise ParameterError(f"--only={shorten(args.only, 60)}: expected comma-separated topics")


CROSS_CHECKS.update({"reproduce": _reproduce, "preimage sieve": _sieve,
                     "plane times": _plane_times, "plane sweep": _plane_sweep,
                     "preimage backchain": _backchain})
