"""Maximal end components of an induced model, on its flat one-level form (issue 11, Pmax).

An induced model's adversary acts at two levels (a sensor choice per state, mixed over pairs by
the robot's coins; then a row per pair).  The *flat* MDP makes both levels ordinary nodes: one
node per state and one per pair; a state node's choices are its sensor choices (distributions
``W[c]`` over pair nodes), a pair node's choices are its rows (distributions over state nodes).
A memoryless adversary of the flat MDP is exactly an :class:`~jostle.analysis._policy.AdversaryPolicy`
(a sensor choice per state, a row per pair), and its reach probabilities at the state nodes are
the induced model's.  On the flat MDP end components are the textbook ones: a state node keeps a
sensor choice iff every pair it mixes with positive weight stays in the component, a pair node a
row iff every successor of the row does.

:func:`maximal_end_components` is the standard fixpoint (de Alfaro 1997; Baier & Katoen,
*Principles of Model Checking*, alg. 47): strongly connected components of the graph of the
still-allowed choices (``scipy.sparse.csgraph``, compiled), removal of every choice with a
successor outside its owner's component, of every node left without a choice; repeat until
nothing changes.  Each round is a handful of vectorised passes over the choice matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from jostle.induced import InducedModel

__all__ = ["FlatMDP", "flatten", "maximal_end_components"]


@dataclass(frozen=True, eq=False)
class FlatMDP:
    """The flat one-level MDP of an induced model (module docstring).

    Attributes
    ----------
    n_states, n_pairs, n_sc : int
        Nodes ``0..n_states-1`` are states, ``n_states + p`` is pair ``p``; choices
        ``0..n_sc-1`` are sensor choices, ``n_sc + r`` is row ``r``.
    C : scipy.sparse.csr_array, shape (n_sc + n_rows, n_states + n_pairs)
        Distribution of each choice over nodes (positive entries only).
    choice_ptr : ndarray of int64, shape (n_nodes + 1,)
        Choices of node ``x`` are ``choice_ptr[x]:choice_ptr[x+1]`` (at least one each).
    owner : ndarray of int64, shape (n_choices,)
        Node owning each choice.
    pair_state : ndarray of int64, shape (n_pairs,)
        State of each pair (the group of its node).
    """

    n_states: int
    n_pairs: int
    n_sc: int
    C: sp.csr_array
    choice_ptr: np.ndarray
    owner: np.ndarray
    pair_state: np.ndarray

    @property
    def n_nodes(self) -> int:
        """Number of nodes (states and pairs)."""
        return self.n_states + self.n_pairs

    @property
    def n_choices(self) -> int:
        """Number of choices (sensor choices and rows)."""
        return int(self.C.shape[0])


def flatten(ind: InducedModel) -> FlatMDP:
    """The flat MDP of ``ind`` (no copy of the probabilities beyond one CSR stack; built once
    per induced model: the Pmax = 1 set and Pmax itself both use it)."""
    got = ind.__dict__.get("_flat_cache")
    if got is None:
        got = _flatten(ind)
        object.__setattr__(ind, "_flat_cache", got)
    return got


def _flatten(ind: InducedModel) -> FlatMDP:
    m = ind.model
    n, npairs, nsc = ind.n_states, m.n_pairs, len(ind.sc_state)
    W = sp.csr_array(ind.W)
    W.eliminate_zeros()
    Wc = sp.csr_array((W.data.astype(np.float64), W.indices.astype(np.int64) + n,
                       W.indptr.astype(np.int64)), shape=(nsc, n + npairs))
    R = m.rows
    Rc = sp.csr_array((np.asarray(R.data, np.float64), R.indices.astype(np.int64),
                       R.indptr.astype(np.int64)), shape=(m.n_rows, n + npairs))
    C = sp.csr_array(sp.vstack([Wc, Rc], format="csr"))
    C.eliminate_zeros()
    choice_ptr = np.concatenate([np.asarray(ind.sc_ptr, np.int64),
                                 nsc + np.asarray(m.pair_ptr[1:], np.int64)])
    owner = np.concatenate([np.asarray(ind.sc_state, np.int64),
                            n + np.asarray(m.row_pair, np.int64)])
    return FlatMDP(n, npairs, nsc, C, choice_ptr, owner,
                   np.asarray(m.pair_state, dtype=np.int64))


def maximal_end_components(flat: FlatMDP, region: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, int]:
    """Maximal end components of ``flat`` inside the node set ``region``.

    Parameters
    ----------
    flat : FlatMDP
    region : ndarray of bool, shape (n_nodes,)
        Nodes the components may use; a choice with a successor outside is never allowed.

    Returns
    -------
    label : ndarray of int64, shape (n_nodes,)
        Component of each node, ``0..k-1``, or -1 outside every maximal end component.
    internal : ndarray of bool, shape (n_choices,)
        Choices whose every successor lies in their owner's component (the choices that let
        the adversary stay there).
    k : int
        Number of maximal end components.
    """
    C = flat.C
    N, nc = flat.n_nodes, flat.n_choices
    region = np.asarray(region, dtype=bool)
    ent_choice = np.repeat(np.arange(nc, dtype=np.int64), np.diff(C.indptr))
    ent_succ = C.indices.astype(np.int64)
    ent_owner = flat.owner[ent_choice]
    out_ent = ~region[ent_succ]
    allowed = region[flat.owner] & ~(np.bincount(ent_choice[out_ent], minlength=nc) > 0)
    # groups: a state node with the nodes of its pairs
    group = np.concatenate([np.arange(flat.n_states, dtype=np.int64), flat.pair_state])
    local = ~(np.bincount(ent_choice[group[ent_succ] != group[ent_owner]], minlength=nc) > 0)
    gnodes = np.argsort(group, kind="stable").astype(np.int64)
    gptr = np.concatenate([[0], np.cumsum(np.bincount(group, minlength=flat.n_states))])
    CT = sp.csr_array((np.ones(len(ent_succ), dtype=np.int8), (ent_succ, ent_choice)),
                      shape=(N, nc))
    rounds = 0
    while True:
        if rounds:  # (the first pass alone is often the fixpoint: no cascade then)
            allowed = _cascade(flat, allowed, local, group, gptr, gnodes, CT)
        rounds += 1
        cand = np.bincount(flat.owner[allowed], minlength=N) > 0
        live = allowed[ent_choice] & cand[ent_succ]
        G = sp.csr_array((np.ones(int(live.sum())), (ent_owner[live], ent_succ[live])),
                         shape=(N, N))
        from scipy.sparse.csgraph import connected_components

        _, lab = connected_components(G, directed=True, connection="strong")
        bad = ~cand[ent_succ] | (lab[ent_succ] != lab[ent_owner])
        new = allowed & ~(np.bincount(ent_choice[bad], minlength=nc) > 0)
        if np.array_equal(new, allowed):
            break
        allowed = new
    label = np.full(N, -1, dtype=np.int64)
    if cand.any():
        _, inv = np.unique(lab[cand], return_inverse=True)
        label[cand] = inv
    k = int(label.max()) + 1 if cand.any() else 0
    return label, allowed, k




def _cascade(flat: FlatMDP, allowed: np.ndarray, local: np.ndarray, group: np.ndarray,
             gptr: np.ndarray, gnodes: np.ndarray, CT: sp.csr_array) -> np.ndarray:
    """Remove, frontier by frontier, the choices into *settled* nodes (ours, against peeling).

    Nodes are grouped by state (a state node with its pairs' nodes; group ``g`` is
    ``gnodes[gptr[g]:gptr[g+1]]``).  A node is settled when it has no allowed choice (it lies in
    no end component) or when every allowed choice of its group stays in the group (its maximal
    end component lies inside the group).  A choice from another group (or, into a node of the
    first kind, from any other node) into a settled node can never be internal, so it goes, and
    its owner may become settled in turn.  Without this the component fixpoint peels a chain of
    the maybe set one state per strongly connected component pass from each end (n/2 passes over
    the whole model); here each frontier costs only its own in-edges: vectorised while it is
    large, a plain work list once it is small (numpy's per-call overhead dominates there).
    Returns the new allowed mask.
    """
    N = flat.n_nodes
    G = len(gptr) - 1
    allowed = allowed.copy()
    owner = flat.owner
    n_all = np.bincount(owner[allowed], minlength=N)
    n_far = np.bincount(group[owner[allowed & ~local]], minlength=G)
    dead = n_all == 0
    settled = dead | (n_far == 0)[group]
    frontier = np.flatnonzero(settled)
    while len(frontier) > 256:
        lo, hi = CT.indptr[frontier], CT.indptr[frontier + 1]
        lens = hi - lo
        total = int(lens.sum())
        if not total:
            return allowed
        offs = np.concatenate([[0], np.cumsum(lens)[:-1]])
        ch = CT.indices[np.arange(total) + np.repeat(lo - offs, lens)].astype(np.int64)
        tgt = np.repeat(frontier, lens)
        own = owner[ch]
        hit = allowed[ch] & ((group[own] != group[tgt]) | (dead[tgt] & (own != tgt)))
        ch = np.unique(ch[hit])
        if not len(ch):
            return allowed
        allowed[ch] = False
        own = owner[ch]
        np.subtract.at(n_all, own, 1)
        np.subtract.at(n_far, group[own[~local[ch]]], 1)
        own = np.unique(own)
        newly_dead = own[(n_all[own] == 0) & ~dead[own]]
        dead[newly_dead] = True
        grp = np.unique(group[own])
        grp = grp[n_far[grp] == 0]
        lens_g = gptr[grp + 1] - gptr[grp]
        offs_g = np.concatenate([[0], np.cumsum(lens_g)[:-1]])
        mem = gnodes[np.arange(int(lens_g.sum())) + np.repeat(gptr[grp] - offs_g, lens_g)]
        cand = np.unique(mem)
        new = np.union1d(cand[~settled[cand]], newly_dead)
        settled[new] = True
        frontier = new
    if not len(frontier):
        return allowed
    # the small-frontier tail as a work list on Python lists
    ip, ix = CT.indptr.tolist(), CT.indices.tolist()
    own_l, grp_l, loc_l = owner.tolist(), group.tolist(), local.tolist()
    al, na, nf = allowed.tolist(), n_all.tolist(), n_far.tolist()
    dd, st = dead.tolist(), settled.tolist()
    gp, gn = gptr.tolist(), gnodes.tolist()
    work = frontier.tolist()
    while work:
        y = work.pop()
        gy, dy = grp_l[y], dd[y]
        for j in range(ip[y], ip[y + 1]):
            a = ix[j]
            if not al[a]:
                continue
            x = own_l[a]
            if grp_l[x] == gy and not (dy and x != y):
                continue
            al[a] = False
            na[x] -= 1
            if na[x] == 0 and not dd[x]:
                dd[x] = True
                work.append(x)  # re-examined as a dead node even if settled by its group
                st[x] = True
            if not loc_l[a]:
                g = grp_l[x]
                nf[g] -= 1
                if nf[g] == 0:
                    for z in gn[gp[g]:gp[g + 1]]:
                        if not st[z]:
                            st[z] = True
                            work.append(z)
    return np.array(al, dtype=bool)
