"""jostle: randomized strategies for robot tasks under uncertainty (after Erdmann, 1989)."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
