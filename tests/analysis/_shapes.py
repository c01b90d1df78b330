"""Model shapes for the engine's regression tests: chains, corridors, ties (built with from_coo).

The shapes the report uses too live in :mod:`jostle.analysis.shapes`; this module adds the
random acyclic model with its golden values.
"""

from __future__ import annotations

import numpy as np

from jostle.analysis.shapes import corridor, corridor_closed_form, gamblers_ruin, task_of
from jostle.model import Task

__all__ = ["corridor", "corridor_closed_form", "gamblers_ruin", "random_dag", "task_of"]


def random_dag(n: int, *, seed: int = 1) -> tuple[Task, np.ndarray, np.ndarray]:
    """An acyclic model: state i > 0 has two adversary rows, each to 1-2 uniformly random states
    below i (goal 0, start n - 1).

    Returns the task and golden worst/best expected steps by back-substitution in index order
    (successors have smaller indices), computed here in plain Python loops.
    """
    rng = np.random.default_rng(seed)
    i = np.arange(1, n)
    S, C, T, P = [], [], [], []
    for c in range(2):
        a = (i * rng.random(n - 1)).astype(np.int64)
        b = (i * rng.random(n - 1)).astype(np.int64)
        same = a == b
        pa = rng.uniform(0.2, 0.8, n - 1)
        S += [i, i[~same]]
        C += [np.full(n - 1, c), np.full(int((~same).sum()), c)]
        T += [a, b[~same]]
        P += [np.where(same, 1.0, pa), (1 - pa)[~same]]
    s, c_, t, p = (np.concatenate(x) for x in (S, C, T, P))
    goal = np.zeros(n, dtype=bool)
    goal[0] = True
    start = np.zeros(n, dtype=bool)
    start[n - 1] = True
    task = task_of(f"random-dag-{n}", n, (s, np.zeros(len(s), dtype=np.int64), c_, t, p),
                   goal, start)
    rows: list[list[list[tuple[int, float]]]] = [[[], []] for _ in range(n)]
    for si, ci, ti, pi in zip(s.tolist(), c_.tolist(), t.tolist(), p.tolist()):
        rows[si][ci].append((ti, pi))
    worst, best = np.zeros(n), np.zeros(n)
    for k in range(1, n):
        w = [1.0 + sum(pr * worst[tt] for tt, pr in r) for r in rows[k]]
        b_ = [1.0 + sum(pr * best[tt] for tt, pr in r) for r in rows[k]]
        worst[k], best[k] = max(w), min(b_)
    return task, worst, best
