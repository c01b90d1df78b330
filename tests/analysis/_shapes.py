"""Model shapes for the engine's regression tests: chains, corridors, ties (built with from_coo)."""

from __future__ import annotations

import numpy as np

from jostle.model import Task, from_coo

__all__ = ["corridor", "corridor_closed_form", "gamblers_ruin", "random_dag", "task_of"]


def task_of(name: str, n: int, coo: tuple[np.ndarray, ...], goal: np.ndarray,
            start: np.ndarray, n_actions: int = 1) -> Task:
    """A task from COO arrays (state, action, choice, next, prob) on ``n`` states."""
    s, a, c, t, p = coo
    model = from_coo(n, n_actions, s, a, c, t, p, state_names=[f"s{i}" for i in range(n)],
                     action_names=[f"a{j}" for j in range(n_actions)])
    return Task(name, model, goal, start)


def gamblers_ruin(n: int) -> Task:
    """The fair gambler's ruin: goal 0, absorbing ruin n + 1, inner states 1..n step ±1 w.p. 1/2.

    Closed forms: P_i = (n + 1 - i)/(n + 1) of reaching 0; every inner state has Pmax < 1, so the
    best-case (and worst-case) expected steps are infinite.
    """
    i = np.arange(1, n + 1)
    s = np.repeat(i, 2)
    t = np.stack([i - 1, i + 1], axis=1).ravel()
    z = np.zeros(2 * n, dtype=np.int64)
    goal = np.zeros(n + 2, dtype=bool)
    goal[0] = True
    start = np.zeros(n + 2, dtype=bool)
    start[1:n + 1] = True
    return task_of(f"gamblers-ruin-{n}", n + 2, (s, z, z, t, np.full(2 * n, 0.5)), goal, start)


def corridor(n: int, *, p: float = 0.6, lazy: bool = True) -> Task:
    """A corridor 0..n (goal 0, start n): i steps to i-1 w.p. p, else to min(i+1, n).

    With ``lazy`` the adversary may instead (second choice) hold the robot in place w.p. 1/2 and
    otherwise make the same move.  Closed forms: the best case is the biased random walk of
    thesis-notes §3.4.2 (reflecting at n), E_i = [i - (r^(n-i+1) - r^(n+1))/(1 - r)]/(p - q)
    with q = 1 - p, r = q/p; the worst case holds everywhere and takes exactly 2 E_i (2 E is a
    fixed point of the maximising Bellman operator: the other choice gives 2 E_i - 1).
    """
    i = np.arange(1, n + 1)
    up = np.minimum(i + 1, n)
    q = 1.0 - p
    s = [np.repeat(i, 2)]
    c = [np.zeros(2 * n, dtype=np.int64)]
    t = [np.stack([i - 1, up], axis=1).ravel()]
    pr = [np.tile([p, q], n)]
    if lazy:
        s.append(np.repeat(i, 3))
        c.append(np.ones(3 * n, dtype=np.int64))
        t.append(np.stack([i - 1, up, i], axis=1).ravel())
        pr.append(np.tile([p / 2, q / 2, 0.5], n))
    S, C, T, P = (np.concatenate(x) for x in (s, c, t, pr))
    goal = np.zeros(n + 1, dtype=bool)
    goal[0] = True
    start = np.zeros(n + 1, dtype=bool)
    start[n] = True
    model_args = (S, np.zeros(len(S), dtype=np.int64), C, T, P)
    return _task_summed(f"corridor-{n}", n + 1, model_args, goal, start)


def corridor_closed_form(n: int, p: float = 0.6) -> np.ndarray:
    """Best-case expected steps of :func:`corridor` (thesis-notes §3.4.2), float64."""
    q = 1.0 - p
    r = q / p
    i = np.arange(n + 1, dtype=np.float64)
    return (i - (r ** (n - i + 1) - r ** (n + 1)) / (1 - r)) / (p - q)


def _task_summed(name: str, n: int, coo: tuple[np.ndarray, ...], goal: np.ndarray,
                 start: np.ndarray) -> Task:
    s, a, c, t, p = coo
    model = from_coo(n, 1, s, a, c, t, p, state_names=[f"s{i}" for i in range(n)],
                     action_names=["a0"], sum_duplicates=True)
    return Task(name, model, goal, start)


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
