"""The test tree's layout: unique test-module basenames (pytest's default import mode needs them)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path


def test_test_module_basenames_are_unique() -> None:
    root = Path(__file__).parent
    names = Counter(p.name for p in root.rglob("test_*.py"))
    dupes = sorted(n for n, k in names.items() if k > 1)
    assert not dupes, f"test modules sharing a basename (rename one): {dupes}"
