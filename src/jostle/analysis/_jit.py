"""The numba switch of the compiled kernels (extra ``jit``): ``_njit`` is ``numba.njit``, or
a stand-in that leaves a kernel plain Python without numba or with ``JOSTLE_NO_JIT`` set (read
once, at import).  Split from :mod:`jostle.analysis._kernels` so that every kernel module
imports it without importing the others."""

from __future__ import annotations

import os
from typing import Any

__all__ = ["available"]


def _plain(*args: Any, **kwargs: Any) -> Any:
    """Stand-in for ``numba.njit`` without numba: the kernels run as (slow) Python."""
    def wrap(f: Any) -> Any:
        return f
    return wrap


_njit: Any = _plain
_HAVE = False
if not os.environ.get("JOSTLE_NO_JIT"):
    try:  # pragma: no cover - exercised with and without the extra
        from numba import njit as _numba_njit

        _njit, _HAVE = _numba_njit, True
    except ImportError:  # pragma: no cover
        pass


def available() -> bool:
    """True when numba is installed (and ``JOSTLE_NO_JIT`` is not set)."""
    return _HAVE
