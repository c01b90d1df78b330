"""Corridor task files for the scale tests (issue 12 item 7): random walks on a line.

States ``s0 .. s{n-1}``; the goal is ``s0``, the start ``s{n-1}``; the one action ``step`` moves
from ``s{i}`` to ``s{i-1}`` with probability ``p`` and to ``s{i+1}`` with ``q = 1 - p`` (at the far
end ``s{n-1}`` it stays instead).  ``p = 1/2`` is the drift-free walk, whose expected time from
the far end is about ``2 n^2`` steps (``10^10`` for ``n = 10^5``); ``p > 1/2`` drifts to the goal.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

__all__ = ["corridor_expected_steps", "corridor_toml", "write_corridor"]


def corridor_toml(n: int, p: str = "3/5") -> str:
    """The task file text of the ``n``-state corridor (``p`` an exact fraction as text)."""
    if n < 3:
        raise ValueError(f"n={n}: expected at least 3 states")
    q = str(1 - Fraction(p))
    p = str(Fraction(p))
    lines = ['format = "jostle-task/1"', f'name = "corridor-{n}-p{p.replace("/", "_")}"',
             "states = [" + ", ".join(f'"s{i}"' for i in range(n)) + "]",
             'goal = ["s0"]', f'start = ["s{n - 1}"]', "", "[actions.step]"]
    lines += [f's{i} = {{ s{i - 1} = "{p}", s{i + 1} = "{q}" }}' for i in range(1, n - 1)]
    lines.append(f's{n - 1} = {{ s{n - 2} = "{p}", s{n - 1} = "{q}" }}')
    return "\n".join(lines) + "\n"


def write_corridor(path: Path, n: int, p: str = "3/5") -> Path:
    """Write :func:`corridor_toml` to ``path`` and return it."""
    path.write_text(corridor_toml(n, p), encoding="utf-8")
    return path


def corridor_expected_steps(n: int, p: str = "3/5") -> Fraction:
    """Exact expected steps from the far end ``s{n-1}`` (first-step analysis, closed form).

    With ``m = n - 1``: ``m (m + 1)`` for ``p = 1/2``; otherwise, ``r = q/p``,
    ``[m - (r - r^(m+1)) / (1 - r)] / (p - q)`` (the biased walk reflecting at m with a hold,
    thesis-notes §3.4.2, as ``tests/analysis/_shapes.corridor_closed_form``).
    """
    m = n - 1
    pf = Fraction(p)
    qf = 1 - pf
    if pf == qf:
        return Fraction(m * (m + 1))
    r = qf / pf
    return (m - (r - r ** (m + 1)) / (1 - r)) / (pf - qf)
