"""Progress reporting on stderr (tqdm when installed and stderr is a terminal)."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

__all__ = ["progress"]

T = TypeVar("T")


def progress(it: Iterable[T], *, total: int | None = None, desc: str = "",
             enabled: bool | None = None) -> Iterator[T]:
    """Wrap ``it`` in a progress bar on stderr when stderr is a terminal (or ``enabled``).

    Falls back to plain iteration when tqdm is absent or output is not a terminal, so logs and
    captured output stay clean.
    """
    show = sys.stderr.isatty() if enabled is None else enabled
    if show:
        try:
            from tqdm import tqdm
        except ImportError:
            show = False
        else:
            yield from tqdm(it, total=total, desc=desc, file=sys.stderr, leave=False)
            return
    yield from it
