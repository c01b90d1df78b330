"""Memory estimates for sparse factorisations, checked before factorising.

MKL PARDISO does not fail cleanly when memory runs out: under an address-space limit
(``ulimit -v``, ``RLIMIT_AS``) it kills the process with a segmentation fault (measured: the
10^6-state grid under 1.5 GB, 4 runs of 4), where SuperLU raises ``MemoryError``.  So the size
of the factors is estimated first and compared with what the process may still allocate
(:func:`jostle._validate.available_memory`: ``MemAvailable`` and the ``RLIMIT_AS`` headroom); a
factorisation that would not fit raises :class:`~jostle.errors.StateLimitError`, on which the
caller falls back to SuperLU.

The estimate is deliberately generous.  With a fill-reducing (nested-dissection) ordering the
factors of a sparse matrix from a 2-D neighbourhood structure hold O(nnz log n) entries; we take
``2 * nnz * log2(n)`` entries at 12 bytes each (value and index), plus a fixed 320 MB for MKL's
own workspace and thread pool (measured as the growth of the virtual size on the first
factorisation).  Against PARDISO's own report (``iparm(17)``, plus the growth of ``VmSize``) on
the grid family this is 1.7x (10^5 unknowns) and 2.2x (4·10^5) the memory actually used.
"""

from __future__ import annotations

import math

from jostle._validate import available_memory, format_bytes
from jostle.errors import StateLimitError

__all__ = ["MKL_WORKSPACE_BYTES", "check_factor_memory", "factor_memory_estimate"]

#: Fixed allowance for MKL's workspace and thread pool (bytes), on top of the factors.
MKL_WORKSPACE_BYTES = 320 * 2**20


def factor_memory_estimate(n: int, nnz: int, *, workspace: int = MKL_WORKSPACE_BYTES) -> int:
    """Bytes a sparse LU factorisation of an ``n`` x ``n`` matrix with ``nnz`` entries may need.

    Parameters
    ----------
    n : int
        Unknowns.
    nnz : int
        Stored entries of the matrix.
    workspace : int
        Fixed allowance added (the solver's own workspace).

    Returns
    -------
    int
        ``workspace + 12 * 2 * nnz * max(1, log2 n)``, and at least the matrix itself.

    Examples
    --------
    >>> factor_memory_estimate(1024, 5000, workspace=0)
    1200000
    """
    n = max(int(n), 1)
    nnz = max(int(nnz), n)
    fill = 2.0 * nnz * max(1.0, math.log2(n))
    return int(workspace + 12 * fill)


def check_factor_memory(n: int, nnz: int, *, solver: str = "PARDISO",
                        fraction: float = 0.8) -> int:
    """Raise :class:`StateLimitError` when the factorisation would not fit in memory.

    Returns the estimate (bytes) when it fits within ``fraction`` of
    :func:`~jostle._validate.available_memory` (or when that is unknown).
    """
    need = factor_memory_estimate(n, nnz)
    avail = available_memory()
    if avail is not None and need > fraction * avail:
        raise StateLimitError(
            f"{solver} factorisation of {n} unknowns ({nnz} entries) would need about "
            f"{format_bytes(need)} of memory; {format_bytes(avail)} available", n_states=int(n))
    return need
