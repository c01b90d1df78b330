"""The Pmax = 1 set in near-linear time: maximal end components, then one attractor (issue 11).

de Alfaro's Prob1E fixpoint (:attr:`jostle.analysis.qualitative.Qualitative.almost_sure_some`)
shrinks its candidate set by one layer per round.  It is quadratic on shapes where that layer
is one state: a gambler's ruin whose states may also stay put took 7.5 s at 1 400 states and
did not finish in 300 s at 20 000.  This module computes the same set differently.

1. On the flat MDP of :mod:`jostle.analysis._mec` (state nodes choose sensor choices, pair
   nodes choose rows), Z = the nodes with no path to the goal (Pmax = 0).
2. The maximal end components of the rest (goal excluded) are collapsed: each becomes one node
   whose choices are its members' exits (the choices with a successor outside it). The quotient
   has no end components outside the goal (de Alfaro 1997).
3. B = the quotient nodes that cannot avoid a positive probability of reaching Z: the least
   set containing Z that holds every node all of whose kept choices have a successor in B.
   It is one attractor, computed layer by layer with a counter per node.  Outside B, every node
   has a choice avoiding B.  Such choices never enter B and, with no end component left, leave
   the rest for the goal with probability 1.  Inside B, every adversary reaches Z with positive
   probability or stays in an end component forever.

So Pmax = 1 exactly on the state nodes outside B.  The caller checks the result: it runs one
round of the Prob1E fixpoint from it, which must leave it unchanged, and compares it with the
fixpoint on random models in the tests.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from jostle._segments import ranges
from jostle.analysis._mec import flatten, maximal_end_components
from jostle.induced import InducedModel

__all__ = ["prob1e_by_components"]

#: vectorised layers before the attractor finishes by a work list: each layer costs ~40 us of
#: NumPy overhead, a work-list step ~1 us per entry in Python (a ruin of 10^5 states that may
#: stay put has 2·10^5 layers: 6.8 s layered)
_LAYERS = 64


def _worklist(frontier: np.ndarray, ct_ptr: np.ndarray, ct_idx: np.ndarray, kept: np.ndarray,
              hit: np.ndarray, owner: np.ndarray, qid: np.ndarray, cnt: np.ndarray,
              need: np.ndarray, in_b: np.ndarray, order: np.ndarray, mptr: np.ndarray) -> None:
    """The rest of the attractor of :func:`prob1e_by_components` from ``frontier``, one node at
    a time (FIFO), updating ``hit``, ``cnt`` and ``in_b`` in place."""
    from collections import deque

    ptr, idx = ct_ptr.tolist(), ct_idx.tolist()
    kp, ht, ow, qd = kept.tolist(), hit.tolist(), owner.tolist(), qid.tolist()
    ct, nd, inb = cnt.tolist(), need.tolist(), in_b.tolist()
    od, mp = order.tolist(), mptr.tolist()
    queue = deque(frontier.tolist())
    while queue:
        y = queue.popleft()
        for e in range(ptr[y], ptr[y + 1]):
            c = idx[e]
            if not kp[c] or ht[c]:
                continue
            ht[c] = True
            q = qd[ow[c]]
            ct[q] += 1
            if ct[q] >= nd[q] and not inb[q]:
                inb[q] = True
                queue.extend(od[mp[q]:mp[q + 1]])
    hit[:] = ht
    cnt[:] = ct
    in_b[:] = inb


def prob1e_by_components(ind: InducedModel) -> np.ndarray:
    """Boolean per state: Pmax = 1 (some adversary reaches the goal with probability 1)."""
    flat = flatten(ind)
    n, N, nc = flat.n_states, flat.n_nodes, flat.n_choices
    C = flat.C
    ent_choice = np.repeat(np.arange(nc, dtype=np.int64), np.diff(C.indptr))
    ent_succ = C.indices.astype(np.int64)
    ent_owner = flat.owner[ent_choice]
    goal = np.zeros(N, dtype=bool)
    goal[:n] = np.asarray(ind.goal, dtype=bool)
    # 1. nodes with a path to the goal: breadth-first search on the reversed graph, from a
    # super-source N linked to every goal node
    live = ~goal[ent_owner]
    gs = np.flatnonzero(goal)
    G = sp.csr_array((np.ones(int(live.sum()) + len(gs)),
                      (np.concatenate([ent_succ[live], np.full(len(gs), N)]),
                       np.concatenate([ent_owner[live], gs]))), shape=(N + 1, N + 1))
    seen = np.zeros(N + 1, dtype=bool)
    seen[breadth_first_order(G, N, directed=True, return_predecessors=False)] = True
    can = seen[:N]
    zero = ~can
    region = can & ~goal
    # 2. maximal end components of the region, collapsed
    label, internal, k = maximal_end_components(flat, region)
    qid = np.where(label >= 0, N + label, np.arange(N, dtype=np.int64))
    kept = region[flat.owner] & ~internal
    need = np.bincount(qid[flat.owner[kept]], minlength=N + k)
    # members of each quotient node (a MEC's nodes; every other node alone)
    order = np.argsort(qid, kind="stable")
    mptr = np.concatenate([[0], np.cumsum(np.bincount(qid, minlength=N + k))])
    # 3. the attractor B of Z: counters per quotient node over its kept choices
    CT = sp.csr_array((np.ones(len(ent_succ), dtype=np.int8), (ent_succ, ent_choice)),
                      shape=(N, nc))
    in_b = np.zeros(N + k, dtype=bool)
    in_b[qid[zero]] = True
    stuck = np.zeros(N + k, dtype=bool)  # a region node without a kept choice cannot move on:
    stuck[qid[region]] = True            # it cannot exist (it would have no path to the goal);
    stuck[qid[flat.owner[kept]]] = False  # kept in B to be safe
    in_b |= stuck
    hit = np.zeros(nc, dtype=bool)
    cnt = np.zeros(N + k, dtype=np.int64)
    frontier = np.flatnonzero(in_b[qid])  # Z (and, to be safe, any stuck node's members)
    layers = 0
    while len(frontier):
        layers += 1
        if layers > _LAYERS:  # a long chain of layers: finish by a work list (linear)
            _worklist(frontier, CT.indptr, CT.indices, kept, hit, flat.owner, qid, cnt, need,
                      in_b, order, mptr)
            break
        _, pos = ranges(CT.indptr[frontier], CT.indptr[frontier + 1])
        if not len(pos):
            break
        ch = np.unique(CT.indices[pos])
        ch = ch[kept[ch] & ~hit[ch]]
        hit[ch] = True
        q = qid[flat.owner[ch]]
        np.add.at(cnt, q, 1)
        uq = np.unique(q)
        new = uq[(cnt[uq] >= need[uq]) & ~in_b[uq]]
        in_b[new] = True
        if not len(new):
            break
        if k:
            _, pos = ranges(mptr[new], mptr[new + 1])
            frontier = order[pos]
        else:
            frontier = new
    ok = ~in_b[qid[:n]] & can[:n]
    ok |= goal[:n]
    return ok
