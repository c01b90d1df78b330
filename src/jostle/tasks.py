"""The thesis's discrete examples and families that scale (thesis ch. 1, §2.4, §3.4).

Each generator returns a :class:`~jostle.model.task.Task`; the small ones are built through the
task-file dictionary (the same path as ``examples/tasks/*.toml``), the large ones vectorised from
COO arrays.  Closed forms for the tests and the report are given in the docstrings; they are never
used to produce a result.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from jostle._validate import check_choice
from jostle.errors import ParameterError
from jostle.io.convert import task_from_dict
from jostle.model.builders import from_coo
from jostle.model.task import Task

__all__ = ["grid", "keys_in_the_dark", "noisy_three_state", "random_walk", "three_state"]


def three_state(*, probabilistic: bool = False) -> Task:
    """The three-state task of thesis figure 1.17 (thesis-ch1.txt L1302-1388).

    A1 takes s1 to G and s2 to {s1, s2}; A2 takes s2 to G and s1 to {s1, s2}; goal recognition
    only.  No guaranteed strategy exists from {s1, s2}; uniform random choice takes exactly 2
    expected steps against every adversary.  With ``probabilistic=True`` the non-deterministic
    branches get probability 1/2 each, and "always A1" takes 1 step from s1 and 3 from s2.
    The task carries the strategy ``always-A1``.
    """
    if probabilistic:
        branch_a1: Any = {"s1": "1/2", "s2": "1/2"}
        branch_a2: Any = {"s1": "1/2", "s2": "1/2"}
    else:
        branch_a1 = ["s1", "s2"]
        branch_a2 = ["s1", "s2"]
    return task_from_dict({
        "format": "jostle-task/1",
        "name": "three-state-probabilistic" if probabilistic else "three-state",
        "states": ["s1", "s2", "G"],
        "goal": ["G"],
        "start": ["s1", "s2"],
        "actions": {"A1": {"s1": "G", "s2": branch_a1}, "A2": {"s1": branch_a2, "s2": "G"}},
        "sensor": {"type": "goal"},
        "strategies": {"always-A1": {"information": "state", "s1": "A1", "s2": "A1"}},
    }, source="jostle.tasks.three_state")


def noisy_three_state() -> Task:
    """Figure 1.17 with probabilistic branches and a noisy position sensor (ours, not the thesis's).

    As ``three_state(probabilistic=True)``, but the sensor reads ``x`` with probability 2/3 at s1
    and 1/3 at s2 (``y`` otherwise), and ``g`` at the goal: a partially observable task with
    finitely many reachable beliefs, where Bayes-optimal planning over beliefs
    (:func:`jostle.planning.belief.plan_belief`) can be compared with goal recognition alone.
    From the uniform prior, acting on the likelier state takes 3/2 expected steps (V = 1 + V/3:
    the first action succeeds with probability 2/3, and a failure leaves the posterior at 1/2
    again), against 2 for the same task without the sensor.
    """
    return task_from_dict({
        "format": "jostle-task/1",
        "name": "three-state-noisy-sensor",
        "states": ["s1", "s2", "G"],
        "goal": ["G"],
        "start": ["s1", "s2"],
        "actions": {"A1": {"s1": "G", "s2": {"s1": "1/2", "s2": "1/2"}},
                    "A2": {"s1": {"s1": "1/2", "s2": "1/2"}, "s2": "G"}},
        "sensor": {"type": "probabilistic",
                   "readings": {"s1": {"x": "2/3", "y": "1/3"}, "s2": {"x": "1/3", "y": "2/3"},
                                "G": {"g": 1}}},
    }, source="jostle.tasks.noisy_three_state")


def random_walk(n: int, p: float | str | Fraction = "1/2") -> Task:
    """The 1-D random walk of thesis §3.4.2 on states 0..n, goal 0, reflecting at n.

    An interior state i steps to i-1 with probability p and to i+1 with q = 1 - p; state n steps
    to n-1 with probability p and otherwise stays.  Closed forms (derivation in
    thesis-notes.md §3.4.2): unbiased, E_i = i(2n - i + 1); biased with r = q/p,
    E_i = [i - (r^(n-i+1) - r^(n+1))/(1 - r)] / (p - q).
    """
    if not isinstance(n, int) or n < 1:
        raise ParameterError(f"n={n!r}: expected an integer >= 1")
    pf = Fraction(p) if not isinstance(p, float) else Fraction(repr(p))
    if not (0 < pf <= 1):
        raise ParameterError(f"p={p!r}: expected a probability in (0, 1]")
    qf = 1 - pf
    states = [str(i) for i in range(n + 1)]
    step: dict[str, Any] = {}
    for i in range(1, n + 1):
        nxt = {str(i - 1): str(pf)}
        if qf:
            nxt[str(min(i + 1, n))] = str(qf)
        step[str(i)] = nxt
    return task_from_dict({
        "format": "jostle-task/1", "name": f"random-walk-n{n}-p{pf}", "states": states,
        "goal": ["0"], "start": states[1:], "actions": {"step": step},
    }, source="jostle.tasks.random_walk")


def keys_in_the_dark(n: int, k: int, *, variant: str = "with-replacement") -> Task:
    """n keys in the dark, k of which open the door (thesis-ch1.txt L1189-1201).

    Variants (each a task whose only action is one try):

    * ``"fixed-order"``: keys tried in a fixed order against an adversary who placed the good keys;
      state i = i keys tried; until only good keys remain a try may fail (non-deterministic).
      Worst case n - k + 1 tries.
    * ``"with-replacement"``: a key drawn uniformly at random each try: success k/n; n/k expected.
    * ``"without-replacement"``: a random permutation; after i failures success is k/(n - i);
      (n + 1)/(k + 1) expected (derived in thesis-notes.md §2.4).
    * ``"arrangements"``: the states are the C(n, k) placements of the good keys (the adversary
      picks one at the start), the actions try key j; under the uniform strategy every placement
      gives n/k expected tries (n <= 12).
    """
    check_choice("variant", variant,
                 ("fixed-order", "with-replacement", "without-replacement", "arrangements"))
    if not (isinstance(n, int) and isinstance(k, int) and 1 <= k <= n):
        raise ParameterError(f"(n, k)=({n!r}, {k!r}): expected integers with 1 <= k <= n")
    name = f"keys-n{n}-k{k}-{variant}"
    if variant == "with-replacement":
        acts: dict[str, Any] = {"try": {"locked": {"open": f"{k}/{n}", "locked": f"{n - k}/{n}"}
                                        if k < n else "open"}}
        states = ["locked", "open"]
    elif variant == "fixed-order":
        states = [f"tried{i}" for i in range(n - k + 1)] + ["open"]
        acts = {"try": {f"tried{i}": ["open", f"tried{i + 1}"] for i in range(n - k)}}
        acts["try"][f"tried{n - k}"] = "open"
    elif variant == "without-replacement":
        states = [f"tried{i}" for i in range(n - k + 1)] + ["open"]
        acts = {"try": {}}
        for i in range(n - k + 1):
            pr = Fraction(k, n - i)
            acts["try"][f"tried{i}"] = ({"open": str(pr), f"tried{i + 1}": str(1 - pr)}
                                        if pr < 1 else "open")
    else:
        if n > 12:
            raise ParameterError(f"n={n}: the arrangements variant is limited to n <= 12")
        from itertools import combinations

        arr = list(combinations(range(n), k))
        states = ["good-" + "-".join(str(j + 1) for j in c) for c in arr] + ["open"]
        acts = {f"key{j + 1}": {states[i]: ("open" if j in c else states[i])
                                for i, c in enumerate(arr)} for j in range(n)}
        # a failed try leaves the placement unchanged: a self-loop, written as a deterministic
        # outcome
    return task_from_dict({
        "format": "jostle-task/1", "name": name, "states": states, "goal": ["open"],
        "start": states[:1] if variant != "arrangements" else states[:-1], "actions": acts,
    }, source="jostle.tasks.keys_in_the_dark")


def grid(N: int, *, p_toward: float = 0.6, p_each: float = 0.1) -> Task:
    """The benchmark grid family G(N) (issue 2): states (x, y) in {0..N-1}^2, goal (0, 0).

    In each non-goal cell the single action ``loop`` moves one step toward the goal with probability
    ``p_toward`` along an axis whose coordinate is positive (where both are, the adversary chooses
    the axis: a partial adversary with two candidate distributions), and with probability
    ``p_each`` each one step in each of the four directions; a move into a wall stays put.
    State index x * N + y, label "x,y" (labels are generated for N <= 2000).
    """
    if not isinstance(N, int) or N < 2:
        raise ParameterError(f"N={N!r}: expected an integer >= 2")
    if abs(p_toward + 4 * p_each - 1) > 1e-12 or p_toward < 0 or p_each < 0:
        raise ParameterError(
            f"p_toward={p_toward}, p_each={p_each}: expected p_toward + 4*p_each = 1")
    x, y = np.divmod(np.arange(N * N, dtype=np.int64), N)
    nongoal = (x + y) > 0
    parts_s, parts_c, parts_t, parts_p = [], [], [], []
    moves = ((-1, 0), (1, 0), (0, -1), (0, 1))
    for choice, (axis_ok, dx, dy) in enumerate(((x > 0, -1, 0), (y > 0, 0, -1))):
        # choice 0: toward along x (where x > 0); choice 1: along y (where y > 0).  A cell with
        # only one positive coordinate has only the choice along it.
        sel = nongoal & axis_ok
        s = np.flatnonzero(sel)
        xs, ys = x[s], y[s]
        parts_s.append(s)
        parts_c.append(np.full(len(s), choice))
        parts_t.append((xs + dx) * N + (ys + dy))
        parts_p.append(np.full(len(s), p_toward))
        for mx, my in moves:
            nx = np.clip(xs + mx, 0, N - 1)
            ny = np.clip(ys + my, 0, N - 1)
            parts_s.append(s)
            parts_c.append(np.full(len(s), choice))
            parts_t.append(nx * N + ny)
            parts_p.append(np.full(len(s), p_each))
    s = np.concatenate(parts_s)
    c = np.concatenate(parts_c)
    t = np.concatenate(parts_t)
    p = np.concatenate(parts_p)
    names = [f"{i},{j}" for i in range(N) for j in range(N)] if N <= 2000 else None
    model = from_coo(N * N, 1, s, np.zeros_like(s), c, t, p, state_names=names,
                     action_names=["loop"], sum_duplicates=True)
    goal = np.zeros(N * N, dtype=bool)
    goal[0] = True
    start = np.zeros(N * N, dtype=bool)
    start[-1] = True
    return Task(f"grid-{N}", model, goal, start)
