"""Shared pytest configuration: make ``tests/catalogue.py`` importable as ``catalogue``."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
