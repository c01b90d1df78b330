"""The AND-OR graph of knowledge states and beliefs, shared by the planners over them (thesis §3.8).

A robot step alternates two kinds of node.  A *prior* (before the step's reading: K0, a forward
projection, a strategy mode) has one edge per possible reading, chosen by the sensor (the
adversary, or chance): an AND node.  A *posterior* (after the reading) has one edge per action
applicable at it, chosen by the robot: an OR node; the action leads to the next prior.  The
guaranteed planner (:mod:`jostle.planning.guaranteed`) explores this graph over knowledge states
(sets of states), the Bayesian planner (:mod:`jostle.planning.belief_graph`) over beliefs
(distributions); both store it in the grouped-CSR layout of :class:`AndOrGraph` and share here its
construction (:func:`group_edges`), edge look-ups, reachability under a policy, the unit-cost
AND-OR labelling and the finite-memory strategy whose modes are the priors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from jostle._segments import ranges
from jostle.errors import ParameterError
from jostle.strategy.knowledge import KeyInterner

__all__ = ["UNLABELLED", "AndOrGraph", "EdgeBuffer", "concat", "group_edges", "intern_batch",
           "labels_as_float", "lookup", "worst_case_labels"]

#: The label of a node with no guaranteed plan (int64 sentinel; ``inf`` in float results).
UNLABELLED = np.iinfo(np.int64).max


def concat(parts: list[np.ndarray], dtype: type | np.dtype = np.int64) -> np.ndarray:
    """The concatenation of per-layer arrays as ``dtype`` (empty when there are none)."""
    return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)


def group_edges(n: int, src: np.ndarray, label: np.ndarray, *payload: np.ndarray
                ) -> tuple[np.ndarray, ...]:
    """Edges grouped by source node, increasing label within a node (the CSR of a graph side).

    Parameters
    ----------
    n : int
        Number of source nodes.
    src, label : ndarray of int64, shape (n_edges,)
        Source node and label (reading or action id) of each edge; (src, label) pairs are distinct.
    *payload : ndarray, shape (n_edges,)
        Per-edge values carried along (target node, probability, ...).

    Returns
    -------
    tuple of ndarray
        ``ptr`` (int64, n + 1: the edges of node ``i`` are ``ptr[i]:ptr[i+1]``), the sorted labels,
        then each payload in the same order.
    """
    order = np.lexsort((label, src))
    ptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n))]).astype(np.int64)
    return (ptr, label[order], *(p[order] for p in payload))


class EdgeBuffer:
    """Edges of one side of the graph collected layer by layer, grouped once at the end.

    Parameters
    ----------
    *payload_dtypes : dtype
        The dtype of each per-edge value carried besides (source, label).
    """

    def __init__(self, *payload_dtypes: type | np.dtype) -> None:
        self._dtypes = payload_dtypes
        self._parts: list[list[np.ndarray]] = [[] for _ in range(2 + len(payload_dtypes))]

    def add(self, src: np.ndarray, label: np.ndarray, *payload: np.ndarray) -> None:
        """Append a batch of edges (equal lengths)."""
        if len(payload) != len(self._dtypes):
            raise ParameterError(f"EdgeBuffer.add: {len(payload)} payload arrays; expected "
                             f"{len(self._dtypes)}")
        for parts, arr in zip(self._parts, (src, label, *payload)):
            parts.append(arr)

    def grouped(self, n: int) -> tuple[np.ndarray, ...]:
        """:func:`group_edges` over the edges added: ``ptr``, labels, then each payload."""
        src, lab, *pay = self._parts
        return group_edges(n, concat(src), concat(lab),
                           *(concat(p, dt) for p, dt in zip(pay, self._dtypes)))


def intern_batch(interner: KeyInterner, keys: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intern a batch of keys; also the ids it added and where each first occurs in the batch.

    Returns
    -------
    ids : ndarray of int64, shape (len(keys),)
    new_ids : ndarray of int64
        The ids first given to this batch, increasing (consecutive).
    first : ndarray of int64
        For each new id, the position of its first occurrence in ``keys``.
    """
    before = len(interner)
    ids = interner.intern(keys)
    fresh = np.flatnonzero(ids >= before)
    new_ids, first = np.unique(ids[fresh], return_index=True)
    return ids, new_ids, fresh[first]


def lookup(keys: np.ndarray, q: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """``vals`` at the positions of ``q`` in the sorted ``keys`` (-1 where absent)."""
    if not len(keys):
        return np.full(len(q), -1, dtype=np.int64)
    pos = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
    return np.where(keys[pos] == q, vals[pos], -1)


def labels_as_float(x: np.ndarray) -> np.ndarray:
    """Integer labels as float64, :data:`UNLABELLED` as ``inf``."""
    return np.where(x == UNLABELLED, np.inf, x.astype(np.float64))


def _edge_keys(ptr: np.ndarray, label: np.ndarray) -> tuple[np.ndarray, int]:
    width = int(label.max()) + 1 if len(label) else 1
    return np.repeat(np.arange(len(ptr) - 1), np.diff(ptr)) * width + label, width


def _edge_positions(keys: np.ndarray, width: int, nodes: np.ndarray, labels: np.ndarray
                    ) -> np.ndarray:
    nodes = np.asarray(nodes, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    ok = (labels >= 0) & (labels < width) & (nodes >= 0)
    pos = lookup(keys, np.where(ok, nodes * width + labels, -1), np.arange(len(keys)))
    return np.where(ok, pos, -1)


@dataclass(frozen=True, eq=False, kw_only=True)
class AndOrGraph:
    """Priors and posteriors with their reading and action edges (module notes).

    Attributes
    ----------
    priors, posts : ndarray, shape (n_priors, ...), (n_posts, ...)
        The nodes (packed bitsets for knowledge states, dense rows for beliefs); ``priors[0]``
        is the start.
    sense_ptr, sense_reading, sense_post : ndarray of int64
        Readings of prior ``p`` are ``sense_ptr[p]:sense_ptr[p+1]`` (increasing reading ids):
        reading id and posterior.
    act_ptr, act_action, act_prior : ndarray of int64
        Applicable actions of posterior ``k`` are ``act_ptr[k]:act_ptr[k+1]`` (increasing action
        ids): action id and the next prior (-1 when the action leaves the graph, e.g. into G).
    """

    priors: np.ndarray = field(repr=False)
    posts: np.ndarray = field(repr=False)
    sense_ptr: np.ndarray = field(repr=False)
    sense_reading: np.ndarray = field(repr=False)
    sense_post: np.ndarray = field(repr=False)
    act_ptr: np.ndarray = field(repr=False)
    act_action: np.ndarray = field(repr=False)
    act_prior: np.ndarray = field(repr=False)

    @property
    def n_priors(self) -> int:
        """Number of prior nodes."""
        return len(self.priors)

    @property
    def n_posts(self) -> int:
        """Number of posterior nodes."""
        return len(self.posts)

    @cached_property
    def sense_source(self) -> np.ndarray:
        """The prior of each reading edge (int64, shape (n_sense_edges,))."""
        return np.repeat(np.arange(self.n_priors), np.diff(self.sense_ptr))

    @cached_property
    def act_source(self) -> np.ndarray:
        """The posterior of each action edge (int64, shape (n_act_edges,))."""
        return np.repeat(np.arange(self.n_posts), np.diff(self.act_ptr))

    @cached_property
    def _sense_keys(self) -> tuple[np.ndarray, int]:
        return _edge_keys(self.sense_ptr, self.sense_reading)

    @cached_property
    def _act_keys(self) -> tuple[np.ndarray, int]:
        return _edge_keys(self.act_ptr, self.act_action)

    def sense_edge(self, priors: np.ndarray, readings: np.ndarray) -> np.ndarray:
        """Index of the reading edge (prior, reading) of each pair, -1 where the reading is not
        possible at the prior (or the prior is negative)."""
        return _edge_positions(*self._sense_keys, priors, readings)

    def act_edge(self, posts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Index of the action edge (posterior, action) of each pair, -1 where the action is not
        applicable at the posterior (or the posterior is negative)."""
        return _edge_positions(*self._act_keys, posts, actions)

    def sense_target(self, priors: np.ndarray, readings: np.ndarray) -> np.ndarray:
        """The posterior after each (prior, reading), -1 where there is no such edge."""
        pos = self.sense_edge(priors, readings)
        return np.where(pos >= 0, self.sense_post[np.maximum(pos, 0)], -1)

    def act_target(self, posts: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The prior after each (posterior, action), -1 where there is no such edge (or the edge
        leaves the graph)."""
        pos = self.act_edge(posts, actions)
        return np.where(pos >= 0, self.act_prior[np.maximum(pos, 0)], -1)

    def reachable(self, *, post_ok: np.ndarray | None = None, act_ok: np.ndarray | None = None,
                  prior_ok: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Posteriors and priors reachable from prior 0, breadth first (boolean masks).

        Every reading edge is followed; a posterior is entered only where ``post_ok``, an action
        edge followed only where ``act_ok`` (per action edge: the policy's actions), and a prior
        entered only where ``prior_ok`` (all by default).  Prior 0 is always reached.
        """
        seen_pr = np.zeros(self.n_priors, dtype=bool)
        seen_po = np.zeros(self.n_posts, dtype=bool)
        if not self.n_priors:
            return seen_po, seen_pr
        seen_pr[0] = True
        frontier = np.array([0], dtype=np.int64)
        while len(frontier):
            _, e = ranges(self.sense_ptr[frontier], self.sense_ptr[frontier + 1])
            po = np.unique(self.sense_post[e])
            keep = ~seen_po[po]
            if post_ok is not None:
                keep &= post_ok[po]
            po = po[keep]
            seen_po[po] = True
            _, e = ranges(self.act_ptr[po], self.act_ptr[po + 1])
            if act_ok is not None:
                e = e[act_ok[e]]
            pr = np.unique(self.act_prior[e])
            pr = pr[pr >= 0]
            keep = ~seen_pr[pr]
            if prior_ok is not None:
                keep &= prior_ok[pr]
            pr = pr[keep]
            seen_pr[pr] = True
            frontier = pr
        return seen_po, seen_pr

    def policy_edges(self, policy: sp.csr_array) -> np.ndarray:
        """Mask over the action edges of the (posterior, action) entries stored in ``policy``
        (shape (n_posts, n_actions); entries that are no edge are ignored)."""
        own = np.repeat(np.arange(policy.shape[0]), np.diff(policy.indptr))
        pos = self.act_edge(own, policy.indices)
        mask = np.zeros(len(self.act_action), dtype=bool)
        mask[pos[pos >= 0]] = True
        return mask

    def mode_table(self, policy: sp.csr_array, *, n_readings: int, n_actions: int,
                   n_modes: int | None = None, goal_mode: int | None = None
                   ) -> tuple[sp.csr_array, tuple[int, int] | None]:
        """The finite-memory strategy table whose modes are the priors (design §1.4).

        Row ``(prior p, reading r)`` draws the action from ``policy`` at the posterior of edge
        (p, r) and moves to the mode of the action's next prior (``goal_mode`` where the action
        leaves the graph).

        Parameters
        ----------
        policy : scipy.sparse.csr_array, shape (n_posts, n_actions)
            Action weights per posterior.
        n_readings, n_actions : int
        n_modes : int, optional
            Number of modes (default ``n_priors``; one more when a goal mode is used).
        goal_mode : int, optional
            The mode standing for "left the graph" (the next prior -1).

        Returns
        -------
        table : scipy.sparse.csr_array, shape (n_modes * n_readings, n_actions * n_modes)
        missing : (action, posterior) or None
            The first policy entry that is no action edge of its posterior (the table is then
            not usable).
        """
        nm = self.n_priors if n_modes is None else n_modes
        own, e = ranges(policy.indptr[self.sense_post], policy.indptr[self.sense_post + 1])
        post = self.sense_post[own]
        a = policy.indices[e].astype(np.int64)
        w = policy.data[e]
        pos = self.act_edge(post, a)
        if not (pos >= 0).all():
            k = int(np.flatnonzero(pos < 0)[0])
            return sp.csr_array((nm * n_readings, n_actions * nm)), (int(a[k]), int(post[k]))
        nxt = self.act_prior[pos]
        if goal_mode is not None:
            nxt = np.where(nxt < 0, goal_mode, nxt)
        rows = self.sense_source[own] * n_readings + self.sense_reading[own]
        table = sp.csr_array((w, (rows, a * nm + nxt)), shape=(nm * n_readings, n_actions * nm))
        return table, None


def worst_case_labels(g: AndOrGraph, goal_posts: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-cost AND-OR labelling in increasing label order (linear in the graph; thesis §3.8).

    ``ℓ⁺(K) = 0`` on the goal posteriors, ``ℓ(P) = max`` over P's reading edges of ``ℓ⁺``,
    ``ℓ⁺(K) = 1 + min`` over K's action edges of ``ℓ`` (Knuth's generalisation of Dijkstra's
    algorithm: per-prior counters of the readings still unresolved, each edge touched once).

    Returns
    -------
    prior_label, post_label : ndarray of int64
        :data:`UNLABELLED` where no guaranteed plan exists.
    post_action : ndarray of int64
        The action of each labelled non-goal posterior (the smallest action id among those
        attaining the label), -1 elsewhere.
    """
    n_pr, n_po = g.n_priors, g.n_posts
    prior_label = np.full(n_pr, UNLABELLED, dtype=np.int64)
    post_label = np.full(n_po, UNLABELLED, dtype=np.int64)
    post_action = np.full(n_po, -1, dtype=np.int64)
    cnt = np.diff(g.sense_ptr).astype(np.int64)  # readings still unresolved per prior
    # reverse edges: posterior -> priors sensing into it; prior -> (posterior, action) acting into it
    rs_order = np.argsort(g.sense_post, kind="stable")
    rs_ptr = np.concatenate([[0], np.cumsum(np.bincount(g.sense_post, minlength=n_po))])
    rs_src = g.sense_source[rs_order]
    ra_order = np.argsort(g.act_prior, kind="stable")
    ra_ptr = np.concatenate([[0], np.cumsum(np.bincount(g.act_prior, minlength=n_pr))])
    ra_src = g.act_source[ra_order]
    ra_act = g.act_action[ra_order]
    level_posts = np.flatnonzero(goal_posts)
    post_label[level_posts] = 0
    t = 0
    while len(level_posts):
        _, e = ranges(rs_ptr[level_posts], rs_ptr[level_posts + 1])
        hit = rs_src[e]
        u, c = np.unique(hit, return_counts=True)
        cnt[u] -= c
        done = u[(cnt[u] == 0) & (prior_label[u] == UNLABELLED)]
        prior_label[done] = t
        _, e = ranges(ra_ptr[done], ra_ptr[done + 1])
        src, act = ra_src[e], ra_act[e]
        fresh = post_label[src] == UNLABELLED
        src, act = src[fresh], act[fresh]
        # one action per newly labelled posterior: the smallest action id among those completing
        order = np.lexsort((act, src))
        src, act = src[order], act[order]
        first = np.ones(len(src), dtype=bool)
        first[1:] = src[1:] != src[:-1]
        src, act = src[first], act[first]
        post_label[src] = t + 1
        post_action[src] = act
        level_posts = src
        t += 1
    return prior_label, post_label, post_action
