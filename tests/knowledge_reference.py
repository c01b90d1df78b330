"""Independent reference for knowledge-state labels: value iteration over every subset (tests only).

Shared by tests/planning/test_guaranteed.py and tests/planning/test_cover_guessing.py.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task


def brute_labels(task: Task) -> tuple[dict[frozenset[int], float], dict[frozenset[int], float]]:
    """ℓ (prior) and ℓ⁺ (posterior) of *every* non-empty subset, by value iteration on frozensets.

    Independent of the vectorised planner: the definitions of thesis-notes.md §3.8 with the
    package's modelling rules (goal states absorbing and accepting every action; an action applies
    at K when it applies at every state of K; a dead end blocks every action).
    """
    m = task.model
    n = task.n_states
    goal = {i for i in range(n) if task.goal[i]}
    F: dict[tuple[int, int], set[int]] = {}
    for p in range(m.n_pairs):
        a, s = int(m.pair_action[p]), int(m.pair_state[p])
        if a == STAY_ACTION or s in goal:
            continue
        for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
            F.setdefault((s, a), set()).update(int(x) for x in m.row_entries(r)[0])
    assert task.sensor is not None
    sup = task.sensor.support.toarray() > 0
    xi = [frozenset(np.flatnonzero(sup[:, r]).tolist()) for r in range(sup.shape[1])]
    subsets = [frozenset(c) for k in range(1, n + 1) for c in itertools.combinations(range(n), k)]

    def fp(K: frozenset[int], a: int) -> frozenset[int] | None:
        out: set[int] = set()
        for x in K:
            if x in goal:
                out.add(x)
            elif (x, a) in F:
                out |= F[(x, a)]
            else:
                return None
        return frozenset(out)

    post = {K: (0.0 if K <= goal else math.inf) for K in subsets}
    prior: dict[frozenset[int], float] = {}
    for _ in range(len(subsets) + 2):  # labels are < number of subsets where finite
        prior = {P: max(post[P & x] for x in xi if P & x) for P in subsets}
        new = {}
        for K in subsets:
            if K <= goal:
                new[K] = 0.0
                continue
            succ = [fp(K, a) for a in range(m.n_actions)]
            new[K] = 1.0 + min((prior[P] for P in succ if P is not None), default=math.inf)
        if new == post:
            break
        post = new
    return prior, post
