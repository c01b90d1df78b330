"""Section providers for ``jostle reproduce``, one module per topic, in report order.

Each module listed in ``PROVIDERS`` defines ``build(ctx: ReportContext) -> list[Section]``.
"""

from __future__ import annotations

__all__ = ["PROVIDERS"]

#: Module names (under jostle.report.sections) in report order.  A module that is absent is
#: skipped (a topic not built yet); one that fails is reported as a failed section.
PROVIDERS: tuple[str, ...] = (
    "foundation",
    "planning",
    "plane",
    "preimage",
    "peg",
    "loops",
    "parts",
    "navigation",
    "learning",
    "design",
    "engine",
)
