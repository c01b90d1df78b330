"""The ``jostle`` command line: argument parsing and nothing else.

``main(argv)`` returns an exit status: ``OK=0``, ``ERROR=1`` (a jostle error, an OS error or an
internal error, one line on stderr), ``USAGE=2`` (bad arguments), ``CHECK_FAILED=3`` (a
reproduced value misses its claim).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from jostle.commands import TOPICS
from jostle.commands._common import CHECK_FAILED, ERROR, OK, USAGE, harden_parser, validate_args
from jostle.errors import JostleError

__all__ = ["CHECK_FAILED", "ERROR", "OK", "USAGE", "main"]


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose ``error`` raises instead of exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every subcommand registered."""
    from jostle import __version__

    parser = _Parser(
        prog="jostle",
        description="Plan, analyse and simulate randomized strategies for robot tasks "
        "under uncertainty (Erdmann 1989).",
    )
    parser.add_argument("--version", action="version", version=f"jostle {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    from jostle.commands import core

    core.register(sub)
    for topic in TOPICS:
        try:
            mod = importlib.import_module(f"jostle.commands.{topic}")
        except ModuleNotFoundError as exc:
            if exc.name == f"jostle.commands.{topic}":
                continue  # topic not built yet
            raise
        mod.register(sub)
    return parser


def _one_line(text: str, limit: int = 2000) -> str:
    """``text`` on one line, cut to ``limit`` characters, control characters escaped."""
    from jostle._terminal import escape

    line = escape(" ".join(str(text).split("\n")))
    if len(line) > limit:
        line = f"{line[:limit - 1]}… ({len(line)} chars)"
    return line


def _os_error(exc: OSError) -> str:
    from jostle._validate import shorten

    what = exc.strerror or type(exc).__name__
    if exc.filename is not None:
        return f"{shorten(str(exc.filename), 200)[1:-1]}: {what}"
    return f"{what}" if exc.strerror else f"{type(exc).__name__}: {exc}"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI on ``argv`` (default: ``sys.argv[1:]``) and return the exit status.

    Every failure is one line on stderr and a non-zero status: a jostle error or an OS error
    (a file that cannot be written) gives ``ERROR``, bad arguments ``USAGE``; anything
    unexpected is reported as ``internal error: ...`` with ``ERROR`` (set ``JOSTLE_DEBUG=1`` to
    see its traceback).  Text on stdout has its control characters escaped
    (:mod:`jostle._terminal`), so a name in a task file cannot drive the terminal.
    """
    import os

    from jostle._terminal import EscapingWriter

    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = os.environ.get("JOSTLE_DEBUG", "") not in ("", "0")
    saved_stdout = sys.stdout
    sys.stdout = EscapingWriter(saved_stdout)
    try:
        parser = harden_parser(build_parser())
        try:
            args = parser.parse_args(args_list)
        except SystemExit as exc:  # --help / --version
            return int(exc.code or 0) if isinstance(exc.code, int | None) else USAGE
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return USAGE
        validate_args(parser, args)
        status = args.func(args)
        return OK if status is None else int(status)
    except _UsageError as exc:
        sys.stderr.write(f"{_one_line(str(exc))}\n")
        return USAGE
    except JostleError as exc:
        sys.stderr.write(f"jostle: error: {_one_line(str(exc))}\n")
        return ERROR
    except BrokenPipeError:
        return OK
    except KeyboardInterrupt:
        sys.stderr.write("jostle: interrupted\n")
        return 130
    except MemoryError:
        sys.stderr.write("jostle: error: out of memory (try smaller sizes: --trials, --points, "
                         "--grid, --max-states)\n")
        return ERROR
    except OSError as exc:
        if debug:
            raise
        sys.stderr.write(f"jostle: error: {_one_line(_os_error(exc))}\n")
        return ERROR
    except RecursionError:
        if debug:
            raise
        sys.stderr.write("jostle: error: input nested too deeply\n")
        return ERROR
    except OverflowError as exc:
        if debug:
            raise
        sys.stderr.write(f"jostle: error: numerical overflow ({_one_line(str(exc), 200)}); "
                         "a parameter is too large\n")
        return ERROR
    except Exception as exc:
        if debug:
            raise
        if isinstance(exc, RuntimeError) and "MALLOC fails" in str(exc):  # SuperLU's MemoryError
            sys.stderr.write("jostle: error: out of memory in the sparse LU factorisation (SuperLU)"
                             "; the model is too large for the memory available\n")
            return ERROR
        sys.stderr.write(f"jostle: internal error: {type(exc).__name__}: "
                         f"{_one_line(str(exc), 500)} (set JOSTLE_DEBUG=1 for the traceback)\n")
        return ERROR
    finally:
        sys.stdout = saved_stdout


__all__ += ["build_parser"]

_ = CHECK_FAILED
