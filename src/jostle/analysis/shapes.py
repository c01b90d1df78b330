"""Model shapes that once stalled the analysis engine (issue 11), with their closed forms.

The fair gambler's ruin (a horizon of about n^2/4 steps that a double-precision residual
certificate cannot bound to 1e-9) and the biased corridor with a lazy adversary (10^5 states;
the best case a chain, the worst case exactly twice it).  Built directly as sparse models
(:func:`jostle.model.from_coo`), since a validated task document of 10^5 states costs more than
the solve.  The engine's regression tests and the report's engine section
(:mod:`jostle.report.sections.engine`) use them.
"""

from __future__ import annotations

import numpy as np

from jostle._validate import check_int, check_memory, check_real
from jostle.errors import ParameterError
from jostle.model import Task, from_coo

__all__ = ["corridor", "corridor_closed_form", "gamblers_ruin", "ruin_closed_form", "task_of"]

#: bytes per transition the builders allocate at most (the COO arrays, the model's CSR arrays and
#: the sorting copies of :func:`jostle.model.from_coo`), for the memory check
_BYTES_PER_ENTRY = 200


def _size(name: str, n: int, entries_per_state: int) -> int:
    """``n`` checked: an integer >= 1 whose model fits the memory available."""
    n = check_int(name, n, minimum=1)
    check_memory(f"{name}={n}", float(n) * entries_per_state * _BYTES_PER_ENTRY)
    return n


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
    n = _size("n", n, 2)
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
    n = _size("n", n, 5 if lazy else 2)
    p = check_real("p", p, minimum=0.0, maximum=1.0, open_minimum=True)
    if p == 1.0:
        raise ParameterError(f"p={p!r}: expected a number < 1 (the corridor steps back with 1 - p)")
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
    """Best-case expected steps of :func:`corridor` (thesis-notes §3.4.2), float64; ``p`` in
    (1/2, 1) (the biased walk; at 1/2 the closed form is ``i (2 n - i + 1)``, not this)."""
    n = check_int("n", n, minimum=1)
    p = check_real("p", p, minimum=0.5, maximum=1.0, open_minimum=True)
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


def ruin_closed_form(n: int) -> np.ndarray:
    """Pmin = Pmax of :func:`gamblers_ruin`: 1 at the goal 0, ``(n + 1 - i)/(n + 1)`` inside,
    0 at the ruin ``n + 1`` (the fair walk's hitting probability, a linear function of ``i``)."""
    n = check_int("n", n, minimum=1)
    i = np.arange(n + 2, dtype=np.float64)
    return (n + 1 - i) / (n + 1)
