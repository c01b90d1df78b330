"""Core subcommands: analyze, export, reproduce (the foundation)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the core subcommands to ``sub``."""
    _ = (sub, argparse)
