"""The ``jostle`` command line: argument parsing and nothing else.

``main(argv)`` returns an exit status: ``OK=0``, ``ERROR=1`` (a jostle error, one line on stderr),
``USAGE=2`` (bad arguments), ``CHECK_FAILED=3`` (a reproduced value misses its claim).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from jostle.commands import TOPICS
from jostle.commands._common import CHECK_FAILED, ERROR, OK, USAGE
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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI on ``argv`` (default: ``sys.argv[1:]``) and return the exit status."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(args_list)
        except SystemExit as exc:  # --help / --version
            return int(exc.code or 0)
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return USAGE
        status = args.func(args)
        return OK if status is None else int(status)
    except _UsageError as exc:
        sys.stderr.write(f"{exc}\n")
        return USAGE
    except JostleError as exc:
        msg = " ".join(str(exc).split("\n"))
        sys.stderr.write(f"jostle: error: {msg}\n")
        return ERROR
    except BrokenPipeError:
        return OK
    except KeyboardInterrupt:
        sys.stderr.write("jostle: interrupted\n")
        return 130


__all__ += ["build_parser"]

_ = CHECK_FAILED
