"""Small random interval tasks for the interval time-to-success and robust-planner tests.

:func:`random_interval_task` gives a task with robot choices (one or two actions per state), rows
with random interval sets parallel to ``task.model``'s rows, and the *vertex task*: the same
states and actions with one adversary row per vertex of every set (found by brute force over
which bounds are tight), an explicit finite model of the same robust game for independent
reference solvers.
"""

from __future__ import annotations

import itertools

import numpy as np

from jostle.model import Task, from_coo
from jostle.model.ambiguity import IntervalSet

__all__ = ["point_set", "random_interval_task", "vertices"]


def vertices(lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """Vertices of ``{p : lo <= p <= hi, sum p = 1}``: all coordinates but one at a bound."""
    k = len(lo)
    out: list[np.ndarray] = []
    for free in range(k):
        others = [i for i in range(k) if i != free]
        for bits in itertools.product((0, 1), repeat=k - 1):
            p = np.empty(k)
            for i, b in zip(others, bits, strict=True):
                p[i] = hi[i] if b else lo[i]
            p[free] = 1.0 - p[others].sum()
            if lo[free] - 1e-12 <= p[free] <= hi[free] + 1e-12:
                p[free] = min(max(p[free], lo[free]), hi[free])
                if not any(np.allclose(p, q, atol=1e-13) for q in out):
                    out.append(p)
    return out


def point_set(model: object) -> IntervalSet:
    """Point intervals ``[p, p]`` on a model's rows."""
    m = model
    return IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob)  # type: ignore[attr-defined]


def random_interval_task(seed: int, *, n_actions: int = 2, max_choices: int = 2
                         ) -> tuple[Task, IntervalSet, Task]:
    """(nominal task, interval sets parallel to its rows, vertex task)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 6))
    goal = n - 1
    S, A, C, T, P = [], [], [], [], []
    VS, VA, VC, VT, VP = [], [], [], [], []
    rows: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for s in range(n - 1):
        acts = sorted(rng.choice(n_actions, int(rng.integers(1, n_actions + 1)), replace=False))
        for a in acts:
            vc = 0
            for c in range(int(rng.integers(1, max_choices + 1))):
                k = int(rng.integers(1, min(n, 4) + 1))
                succ = np.sort(rng.choice(n, k, replace=False))
                while True:
                    mid = rng.dirichlet(np.ones(k))
                    w = rng.uniform(0, 0.3, k) * rng.integers(0, 2, k)
                    lo = np.clip(mid - w, 0, 1) * rng.integers(0, 2, k)
                    hi = np.clip(mid + w, 0, 1)
                    if rng.random() < 0.3:
                        hi[rng.integers(k)] = 0.0
                        lo = np.minimum(lo, hi)
                    if lo.sum() <= 1 <= hi.sum():
                        break
                ctr = IntervalSet(n, [0, k], succ, lo, hi).center()
                keep = ctr > 0
                S += [s] * int(keep.sum())
                A += [int(a)] * int(keep.sum())
                C += [c] * int(keep.sum())
                T += succ[keep].tolist()
                P += (ctr[keep] / ctr[keep].sum()).tolist()
                rows[(s, int(a), c)] = (succ, lo, hi)
                for vert in vertices(lo, hi):
                    pos = vert > 0
                    VS += [s] * int(pos.sum())
                    VA += [int(a)] * int(pos.sum())
                    VC += [vc] * int(pos.sum())
                    VT += succ[pos].tolist()
                    VP += vert[pos].tolist()
                    vc += 1
    names = [f"s{i}" for i in range(n)]
    anames = [f"a{j}" for j in range(n_actions)]
    gmask = np.zeros(n, bool)
    gmask[goal] = True
    start = ~gmask
    nominal = Task("rand", from_coo(n, n_actions, S, A, C, T, P, state_names=names,
                                    action_names=anames, atol=1e-9), gmask, start)
    vert = Task("vert", from_coo(n, n_actions, VS, VA, VC, VT, VP, state_names=names,
                                 action_names=anames, atol=1e-9), gmask, start)
    m = nominal.model
    ptr, su, lo_, hi_ = [0], [], [], []
    for r in range(m.n_rows):
        p = int(np.searchsorted(m.pair_ptr, r, side="right") - 1)
        s, a, c = int(m.pair_state[p]), int(m.pair_action[p]), r - int(m.pair_ptr[p])
        if (s, a, c) in rows:
            succ, lo, hi = rows[(s, a, c)]
            su += succ.tolist()
            lo_ += lo.tolist()
            hi_ += hi.tolist()
        else:  # the implicit stay row of the goal
            su.append(s)
            lo_.append(1.0)
            hi_.append(1.0)
        ptr.append(len(su))
    return nominal, IntervalSet(n, ptr, su, lo_, hi_), vert
