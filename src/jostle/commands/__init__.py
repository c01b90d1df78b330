"""CLI topic groups.  Each module defines ``register(subparsers) -> None``.

A registered subparser sets ``func`` via ``set_defaults(func=handler)`` where
``handler(args: argparse.Namespace) -> int`` returns an exit status (see ``jostle.commands._common``).
"""

from __future__ import annotations

__all__ = ["TOPICS"]

#: Topic modules (under jostle.commands) whose ``register`` the CLI calls, in help order.
TOPICS: tuple[str, ...] = ("plan", "plane", "peg", "preimage", "loops", "parts", "navigate", "design",
                           "learn")
