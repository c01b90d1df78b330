"""Run Python code in a fresh interpreter (importable from every test: see ``tests/conftest.py``)."""

from __future__ import annotations

import os
import subprocess
import sys

__all__ = ["python_stdout"]


def python_stdout(code: str, *, hash_seed: str, timeout: float = 120.0) -> str:
    """Standard output of ``python -c code`` with ``PYTHONHASHSEED=hash_seed`` (fails on error).

    For checking that seeded numbers do not depend on the process: string hashing, set order.
    """
    env = {**os.environ, "PYTHONHASHSEED": hash_seed}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True, timeout=timeout).stdout
