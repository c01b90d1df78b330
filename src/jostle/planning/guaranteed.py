"""Guaranteed strategies: backchaining over knowledge states (thesis §3.2.4, §3.8, §3.13.1).

The worst-case label of a knowledge state (thesis-notes.md §3.8, reconstructed) is

    ℓ⁺(K) = 0                                   if K ⊆ G,
    ℓ⁺(K) = 1 + min_{a applicable at K} ℓ(FP_a(K))   otherwise,
    ℓ(P)  = max_{σ possible from P} ℓ⁺(P ∩ Ξ⁻¹(σ)),

where ``P`` is a *prior* knowledge state (before the step's reading: K0, or a forward projection)
and ``K`` a *posterior* one (after it).  A guaranteed strategy from K0 exists exactly when
``ℓ(K0)`` is finite, and then ``ℓ(K0)`` is the least worst-case number of robot steps of any
strategy (the adversary picks the start in K0, the outcomes and the readings).

The planner explores the AND-OR graph of knowledge states reachable from K0 (breadth first,
vectorised over each layer with bitset forward projections and a log-structured interner), then
labels it in increasing order of label with per-node counters (a unit-cost AND-OR attractor, as
Knuth's generalisation of Dijkstra's algorithm): every edge is touched once, so the cost is linear
in the size of the explored graph.  When ``ℓ(K0) = ∞`` the result carries a *certificate*: the
blocking knowledge states reachable from K0 with infinite label.  That set is closed (every action
at a blocking posterior leads to a blocking prior, and some reading of a blocking prior gives a
blocking posterior), so the adversary can keep the robot in it forever;
:meth:`GuaranteedPlan.verify_certificate` checks this closure independently.

The fully observable case (perfect sensing) needs no knowledge states: :func:`attractor_plan`
computes the labels ``V(x) = 1 + min_a max_{x' ∈ F(x, a)} V(x')`` on the states themselves, in time
linear in the model, and returns a deterministic state-indexed strategy.

A plan's figures are the analysis engine's: the planner's bound is tested against the induced
model (:func:`jostle.induced_product.induce_product`), never reported in its place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._segments import ranges as _ranges
from jostle.errors import InfeasibleError, ParameterError, StateLimitError
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner, KnowledgeSpace, keys_of
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["AttractorPlan", "GuaranteedPlan", "KnowledgeGraph", "attractor_plan",
           "explore_knowledge", "plan_guaranteed"]

_INF = np.iinfo(np.int64).max
#: Layers of at most this many states are labelled entry by entry (see :func:`attractor_plan`).
_SMALL_LEVEL = 16




@dataclass(frozen=True, eq=False)
class KnowledgeGraph:
    """The AND-OR graph of knowledge states reachable from K0 (thesis §3.8).

    Attributes
    ----------
    space : KnowledgeSpace
    priors : ndarray of uint64, shape (n_priors, n_words)
        Prior knowledge states (before a reading); ``priors[0]`` is K0.
    posts : ndarray of uint64, shape (n_posts, n_words)
        Posterior knowledge states (after a reading).
    post_goal : ndarray of bool, shape (n_posts,)
        ``K ⊆ G``.
    sense_ptr, sense_reading, sense_post : ndarray of int64
        Readings of prior ``p`` are ``sense_ptr[p]:sense_ptr[p+1]``: reading id and posterior.
    act_ptr, act_action, act_prior : ndarray of int64
        Applicable actions of a non-goal posterior ``k`` are ``act_ptr[k]:act_ptr[k+1]``: action
        id and prior ``FP_a(K)``.
    """

    space: KnowledgeSpace
    priors: np.ndarray = field(repr=False)
    posts: np.ndarray = field(repr=False)
    post_goal: np.ndarray = field(repr=False)
    sense_ptr: np.ndarray = field(repr=False)
    sense_reading: np.ndarray = field(repr=False)
    sense_post: np.ndarray = field(repr=False)
    act_ptr: np.ndarray = field(repr=False)
    act_action: np.ndarray = field(repr=False)
    act_prior: np.ndarray = field(repr=False)

    @property
    def n_priors(self) -> int:
        """Number of prior knowledge states."""
        return len(self.priors)

    @property
    def n_posts(self) -> int:
        """Number of posterior knowledge states."""
        return len(self.posts)

    @property
    def n_knowledge_states(self) -> int:
        """Distinct knowledge states explored (priors and posteriors may coincide)."""
        both = np.concatenate([keys_of(self.priors), keys_of(self.posts)])
        return len(np.unique(both))


def explore_knowledge(task: Task, *, max_states: int | None = None,
                      space: KnowledgeSpace | None = None,
                      starts: np.ndarray | None = None) -> KnowledgeGraph:
    """Explore the knowledge states reachable from K0, breadth first (thesis §3.2.5, §3.8).

    Parameters
    ----------
    task : Task
    max_states : int, optional
        Limit on priors + posteriors; exceeding it raises :class:`StateLimitError`.
    space : KnowledgeSpace, optional
        A prebuilt knowledge space of ``task``.
    starts : ndarray of uint64, shape (k, n_words), optional
        Initial prior knowledge states (distinct); by default K0 alone.  They get prior ids
        ``0..k-1``.

    Returns
    -------
    KnowledgeGraph

    Raises
    ------
    StateLimitError
        With the number of knowledge states reached.
    """
    if max_states is not None and (not isinstance(max_states, int) or max_states < 1):
        raise ParameterError(f"max_states={max_states!r}; expected an integer >= 1 or None")
    ks = space if space is not None else KnowledgeSpace(task)
    nr, na = ks.n_readings, ks.n_actions
    prior_in, post_in = KeyInterner(), KeyInterner()
    prior_rows: list[np.ndarray] = []
    post_rows: list[np.ndarray] = []
    s_src: list[np.ndarray] = []
    s_read: list[np.ndarray] = []
    s_dst: list[np.ndarray] = []
    a_src: list[np.ndarray] = []
    a_act: list[np.ndarray] = []
    a_dst: list[np.ndarray] = []
    k0 = ks.start_bits[None, :].copy() if starts is None else np.ascontiguousarray(starts, ks.goal_bits.dtype)
    ids0 = prior_in.intern(keys_of(k0))
    if len(prior_in) != len(k0):
        raise ParameterError("explore_knowledge: the start knowledge states must be distinct")
    prior_rows.append(k0)
    frontier_ids = ids0
    frontier = k0
    while len(frontier):
        # sensing: prior -> posteriors
        poss = ks.possible_readings(frontier)
        fi, r = np.nonzero(poss)
        K = frontier[fi] & ks.reading_bits[r]
        before = len(post_in)
        pid = post_in.intern(keys_of(K))
        s_src.append(frontier_ids[fi])
        s_read.append(r.astype(np.int64))
        s_dst.append(pid)
        fresh = pid >= before
        new_ids, first = np.unique(pid[fresh], return_index=True)
        newK = K[fresh][first]
        post_rows.append(newK)
        if max_states is not None and len(prior_in) + len(post_in) > max_states:
            raise StateLimitError(
                f"knowledge-state exploration of task {task.name!r} exceeded "
                f"max_states={max_states} ({len(prior_in) + len(post_in)} reached)",
                n_states=len(prior_in) + len(post_in))
        # actions: non-goal posteriors -> priors
        live = ~ks.in_goal(newK)
        newK, new_ids = newK[live], new_ids[live]
        nxt_keys: list[np.ndarray] = []
        nxt_rows: list[np.ndarray] = []
        src_l: list[np.ndarray] = []
        act_l: list[np.ndarray] = []
        for a in range(na):  # loop over actions, vectorised over the layer
            ok = ks.applicable(newK, a)
            if not ok.any():
                continue
            P = ks.forward(newK[ok], a)
            nxt_rows.append(P)
            nxt_keys.append(keys_of(P))
            src_l.append(new_ids[ok])
            act_l.append(np.full(int(ok.sum()), a, dtype=np.int64))
        if not nxt_rows:
            break
        P = np.concatenate(nxt_rows)
        before = len(prior_in)
        qid = prior_in.intern(np.concatenate(nxt_keys))
        a_src.append(np.concatenate(src_l))
        a_act.append(np.concatenate(act_l))
        a_dst.append(qid)
        fresh = qid >= before
        frontier_ids, first = np.unique(qid[fresh], return_index=True)
        frontier = P[fresh][first]
        prior_rows.append(frontier)
        if max_states is not None and len(prior_in) + len(post_in) > max_states:
            raise StateLimitError(
                f"knowledge-state exploration of task {task.name!r} exceeded "
                f"max_states={max_states} ({len(prior_in) + len(post_in)} reached)",
                n_states=len(prior_in) + len(post_in))
    priors = np.concatenate(prior_rows)
    posts = np.concatenate(post_rows) if post_rows else np.zeros((0, ks.n_words), ks.goal_bits.dtype)
    n_pr, n_po = len(priors), len(posts)

    def csr(src: list[np.ndarray], lab: list[np.ndarray], dst: list[np.ndarray], n: int,
            key2: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.concatenate(src) if src else np.zeros(0, np.int64)
        la = np.concatenate(lab) if lab else np.zeros(0, np.int64)
        d = np.concatenate(dst) if dst else np.zeros(0, np.int64)
        order = np.lexsort((la, s))
        ptr = np.concatenate([[0], np.cumsum(np.bincount(s, minlength=n))]).astype(np.int64)
        _ = key2
        return ptr, la[order], d[order]

    sp_, sr, sd = csr(s_src, s_read, s_dst, n_pr, nr)
    ap, aa, ad = csr(a_src, a_act, a_dst, n_po, na)
    return KnowledgeGraph(ks, priors, posts, ks.in_goal(posts), sp_, sr, sd, ap, aa, ad)


@dataclass(frozen=True, eq=False)
class GuaranteedPlan:
    """The result of guaranteed planning over knowledge states (thesis §3.8).

    Attributes
    ----------
    task : Task
    graph : KnowledgeGraph
    exists : bool
        Whether a guaranteed strategy from K0 exists.
    bound : float
        ``ℓ(K0)``: the planner's worst-case step bound (``inf`` when none exists).  It is an
        estimate to be checked against the analysis of the induced model, not a reported figure.
    prior_label, post_label : ndarray of float64
        Labels of every explored knowledge state (``inf`` where no guarantee exists).
    post_action : ndarray of int64
        Chosen action at each non-goal posterior with finite label (-1 elsewhere).
    blocking : tuple of tuple of str
        The certificate when ``exists`` is False: names of the blocking posterior knowledge states
        reachable from K0 (empty otherwise).
    strategy : FiniteMemoryStrategy or None
        Modes are the prior knowledge states; ``None`` when no strategy exists.
    """

    task: Task
    graph: KnowledgeGraph = field(repr=False)
    exists: bool
    bound: float
    prior_label: np.ndarray = field(repr=False)
    post_label: np.ndarray = field(repr=False)
    post_action: np.ndarray = field(repr=False)
    blocking: tuple[tuple[str, ...], ...] = field(repr=False)
    blocking_posts: np.ndarray = field(repr=False)
    blocking_priors: np.ndarray = field(repr=False)
    strategy: FiniteMemoryStrategy | None = field(repr=False)

    def plan_posts(self) -> np.ndarray:
        """Posterior knowledge states the plan can visit from K0 (ids, exploration order)."""
        g = self.graph
        if not self.exists:
            return np.zeros(0, dtype=np.int64)
        seen_pr = np.zeros(g.n_priors, dtype=bool)
        seen_po = np.zeros(g.n_posts, dtype=bool)
        seen_pr[0] = True
        frontier = np.array([0], dtype=np.int64)
        while len(frontier):
            _, e = _ranges(g.sense_ptr[frontier], g.sense_ptr[frontier + 1])
            po = np.unique(g.sense_post[e])
            po = po[~seen_po[po] & (self.post_action[po] >= 0)]
            seen_po[po] = True
            own, e = _ranges(g.act_ptr[po], g.act_ptr[po + 1])
            pick = g.act_action[e] == self.post_action[po][own]
            pr = np.unique(g.act_prior[e[pick]])
            pr = pr[~seen_pr[pr]]
            seen_pr[pr] = True
            frontier = pr
        return np.flatnonzero(seen_po)

    def table(self, *, limit: int | None = None, reachable_only: bool = True
              ) -> list[dict[str, Any]]:
        """The strategy as rows ``{"knowledge": [states], "action": name, "label": n}``.

        One row per non-goal posterior knowledge state with a finite label, in exploration
        order (``limit`` rows at most): by default only those the plan can visit from K0
        (:meth:`plan_posts`), else every explored one.
        """
        g = self.graph
        idx = self.plan_posts() if reachable_only else np.flatnonzero(self.post_action >= 0)
        if limit is not None:
            idx = idx[:limit]
        names = g.space.names(g.posts[idx]) if len(idx) else []
        acts = self.task.action_names
        return [{"knowledge": list(nm), "action": acts[int(self.post_action[k])],
                 "label": float(self.post_label[k])} for nm, k in zip(names, idx)]

    def verify_certificate(self) -> bool:
        """Check the blocking set independently: closed, non-goal, containing a K0 reading.

        True when every action applicable at a blocking posterior leads to a blocking prior,
        every blocking prior has a reading giving a blocking posterior, no blocking posterior
        lies in the goal, and K0 is a blocking prior.
        """
        if self.exists:
            return False
        g = self.graph
        bpo = np.zeros(g.n_posts, dtype=bool)
        bpo[self.blocking_posts] = True
        bpr = np.zeros(g.n_priors, dtype=bool)
        bpr[self.blocking_priors] = True
        if not bpr[0] or (bpo & g.post_goal).any():
            return False
        own, e = _ranges(g.act_ptr[:-1][bpo], g.act_ptr[1:][bpo])
        if len(e) and not bpr[g.act_prior[e]].all():
            return False
        pri = np.flatnonzero(bpr)
        own, e = _ranges(g.sense_ptr[pri], g.sense_ptr[pri + 1])
        some = np.zeros(len(pri), dtype=bool)
        np.logical_or.at(some, own, bpo[g.sense_post[e]])
        return bool(some.all())

    def to_dict(self, *, limit: int | None = 1000) -> dict[str, Any]:
        """JSON-ready summary (the planner's own estimate, labelled as such)."""
        return {"task": self.task.name, "exists": self.exists, "planner_bound": self.bound,
                "n_priors": self.graph.n_priors, "n_posts": self.graph.n_posts,
                "blocking": [list(b) for b in self.blocking], "table": self.table(limit=limit)}


def _label(g: KnowledgeGraph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-cost AND-OR labelling in increasing label order (linear in the graph)."""
    n_pr, n_po = g.n_priors, g.n_posts
    prior_label = np.full(n_pr, _INF, dtype=np.int64)
    post_label = np.full(n_po, _INF, dtype=np.int64)
    post_action = np.full(n_po, -1, dtype=np.int64)
    cnt = np.diff(g.sense_ptr).astype(np.int64)  # readings still unresolved per prior
    # reverse edges: posterior -> priors sensing into it; prior -> (posterior, action) acting into it
    rs_order = np.argsort(g.sense_post, kind="stable")
    rs_ptr = np.concatenate([[0], np.cumsum(np.bincount(g.sense_post, minlength=n_po))])
    rs_src = np.repeat(np.arange(n_pr), np.diff(g.sense_ptr))[rs_order]
    ra_order = np.argsort(g.act_prior, kind="stable")
    ra_ptr = np.concatenate([[0], np.cumsum(np.bincount(g.act_prior, minlength=n_pr))])
    ra_src = np.repeat(np.arange(n_po), np.diff(g.act_ptr))[ra_order]
    ra_act = g.act_action[ra_order]
    level_posts = np.flatnonzero(g.post_goal)
    post_label[level_posts] = 0
    t = 0
    while len(level_posts):
        _, e = _ranges(rs_ptr[level_posts], rs_ptr[level_posts + 1])
        hit = rs_src[e]
        u, c = np.unique(hit, return_counts=True)
        cnt[u] -= c
        done = u[(cnt[u] == 0) & (prior_label[u] == _INF)]
        prior_label[done] = t
        _, e = _ranges(ra_ptr[done], ra_ptr[done + 1])
        src, act = ra_src[e], ra_act[e]
        fresh = post_label[src] == _INF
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


def _reachable_blocking(g: KnowledgeGraph, prior_label: np.ndarray,
                        post_label: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-label priors and posteriors reachable from K0 through infinite-label nodes."""
    bpr = np.zeros(g.n_priors, dtype=bool)
    bpo = np.zeros(g.n_posts, dtype=bool)
    if prior_label[0] != _INF:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    bpr[0] = True
    frontier = np.array([0], dtype=np.int64)
    while len(frontier):
        _, e = _ranges(g.sense_ptr[frontier], g.sense_ptr[frontier + 1])
        po = np.unique(g.sense_post[e])
        po = po[(post_label[po] == _INF) & ~bpo[po]]
        bpo[po] = True
        _, e = _ranges(g.act_ptr[po], g.act_ptr[po + 1])
        pr = np.unique(g.act_prior[e])
        pr = pr[(prior_label[pr] == _INF) & ~bpr[pr]]
        bpr[pr] = True
        frontier = pr
    return np.flatnonzero(bpo), np.flatnonzero(bpr)


def _to_float(x: np.ndarray) -> np.ndarray:
    return np.where(x == _INF, np.inf, x.astype(np.float64))


def _knowledge_strategy(g: KnowledgeGraph, post_action: np.ndarray, name: str) -> FiniteMemoryStrategy:
    """Modes = priors; row (prior p, reading r) -> (action, FP_a(p ∩ Ξ⁻¹(r))) deterministically."""
    ks = g.space
    nr, na, nm = ks.n_readings, ks.n_actions, g.n_priors
    src = np.repeat(np.arange(nm), np.diff(g.sense_ptr))
    post = g.sense_post
    act = post_action[post]
    has = act >= 0
    src, rd, post, act = src[has], g.sense_reading[has], post[has], act[has]
    # the prior reached from `post` by `act`
    own, e = _ranges(g.act_ptr[post], g.act_ptr[post + 1])
    match = g.act_action[e] == act[own]
    nxt = np.full(len(post), -1, dtype=np.int64)
    nxt[own[match]] = g.act_prior[e[match]]
    rows = src * nr + rd
    cols = act * nm + nxt
    table = sp.csr_array((np.ones(len(rows)), (rows, cols)), shape=(nm * nr, na * nm))
    labels = ["{" + ",".join(n) + "}" for n in ks.names(g.priors)] if nm <= 100_000 else None
    return FiniteMemoryStrategy(name, "reading", nm, nr, na, table, 0,
                                tuple(labels) if labels is not None else None)


def plan_guaranteed(task: Task, *, max_states: int | None = None, require: bool = False
                    ) -> GuaranteedPlan:
    """Guaranteed planning by backchaining over knowledge states (thesis §3.8, §3.13.1).

    Parameters
    ----------
    task : Task
    max_states : int, optional
        Limit on explored knowledge states (priors + posteriors).
    require : bool
        Raise :class:`InfeasibleError` (naming the blocking knowledge states) when no guaranteed
        strategy from K0 exists, instead of returning a plan with ``exists=False``.

    Returns
    -------
    GuaranteedPlan

    Raises
    ------
    InfeasibleError
        Only with ``require=True``, when ``ℓ(K0) = ∞``.
    StateLimitError
        When exploration exceeds ``max_states``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §3.2.4, §3.8,
       §3.13.1 (reconstructed in thesis-notes.md).

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_guaranteed(jostle.tasks.three_state())
    >>> p.exists, p.bound, p.blocking
    (False, inf, (('s1', 's2'),))
    """
    g = explore_knowledge(task, max_states=max_states)
    pl, po, pa = _label(g)
    exists = bool(pl[0] != _INF)
    bpo, bpr = _reachable_blocking(g, pl, po)
    blocking = tuple(g.space.names(g.posts[bpo])) if len(bpo) else ()
    if require and not exists:
        shown = ", ".join("{" + ",".join(b) + "}" for b in blocking[:5])
        more = f" and {len(blocking) - 5} more" if len(blocking) > 5 else ""
        raise InfeasibleError(
            f"task {task.name!r}: no guaranteed strategy from K0; blocking knowledge states "
            f"{shown}{more} (the adversary can keep the robot in them forever)")
    strategy = _knowledge_strategy(g, pa, "guaranteed") if exists else None
    return GuaranteedPlan(task, g, exists, float(_to_float(pl[:1])[0]), _to_float(pl), _to_float(po), pa,
                          blocking, bpo, bpr, strategy)


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class AttractorPlan:
    """Worst-case labels under perfect sensing and the strategy attaining them (thesis §3.2.3).

    Attributes
    ----------
    labels : ndarray of float64, shape (n_states,)
        ``V(x)``, ``inf`` where no guaranteed strategy exists from ``x``.
    action : ndarray of int64, shape (n_states,)
        Chosen action (-1 at the goal and where ``V = inf``).
    bound : float
        ``max_{x ∈ K0} V(x)`` (the adversary picks the start).
    strategy : StationaryStrategy
        Indexed by state: deterministic on the attractor; uniform over the applicable actions
        where no action guarantees (ours); empty rows at the goal and dead ends.
    """

    task: Task
    labels: np.ndarray = field(repr=False)
    action: np.ndarray = field(repr=False)
    bound: float
    strategy: StationaryStrategy = field(repr=False)

    @property
    def exists(self) -> bool:
        """Whether every start state has a finite label."""
        return bool(np.isfinite(self.bound))


def attractor_plan(task: Task) -> AttractorPlan:
    """Fully observable guaranteed planning: the attractor of the goal (thesis §3.2.3).

    ``V(x) = 0`` on G and ``V(x) = 1 + min_a max_{x' ∈ F(x, a)} V(x')`` elsewhere, where
    ``F(x, a)`` is the support of every row of ``(x, a)``.  Computed layer by layer with counters
    per pair (how many of its possible successors are still unlabelled), so each entry of the model
    is touched once: linear time, vectorised per layer (10^6 states in seconds).

    Parameters
    ----------
    task : Task
        Its sensor is ignored: the strategy reads the true state.

    Returns
    -------
    AttractorPlan

    Examples
    --------
    >>> import jostle.tasks
    >>> p = attractor_plan(jostle.tasks.three_state())
    >>> p.labels.tolist(), p.bound
    ([1.0, 1.0, 0.0], 1.0)
    """
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
    # distinct (pair, successor) over all rows of the pair
    ent_row = np.repeat(np.arange(m.n_rows), np.diff(m.row_ptr).astype(np.int64))
    ent_pair = m.row_pair[ent_row]
    key = np.unique(ent_pair * n + m.succ.astype(np.int64))
    pe, ye = np.divmod(key, n)
    keep = real[pe]
    pe, ye = pe[keep], ye[keep]
    cnt = np.bincount(pe, minlength=m.n_pairs).astype(np.int64)
    order = np.argsort(ye, kind="stable")
    r_ptr = np.concatenate([[0], np.cumsum(np.bincount(ye, minlength=n))])
    r_pair = pe[order]
    label = np.full(n, _INF, dtype=np.int64)
    action = np.full(n, -1, dtype=np.int64)
    level = np.flatnonzero(goal)
    label[level] = 0
    t = 0
    lists: tuple[list[int], list[int], list[int], list[int]] | None = None
    while len(level):
        if len(level) <= _SMALL_LEVEL:
            # deep, narrow graphs (a corridor: one state per layer) pay numpy's per-call overhead
            # once per layer; small layers are processed entry by entry on Python lists, the same
            # algorithm and the same tie-break (smallest pair id, i.e. smallest action)
            if lists is None:
                lists = (r_ptr.tolist(), r_pair.tolist(), m.pair_state.tolist(),
                         m.pair_action.tolist())
            rp, rq, pst, pac = lists
            cand: list[int] = []
            for y in level.tolist():
                for j in range(rp[y], rp[y + 1]):
                    q = rq[j]
                    cnt[q] -= 1
                    if cnt[q] == 0:
                        cand.append(q)
            cand.sort()
            new: list[int] = []
            for q in cand:
                x = pst[q]
                if label[x] == _INF:
                    label[x] = t + 1
                    action[x] = pac[q]
                    new.append(x)
            level = np.array(new, dtype=np.int64)
            t += 1
            continue
        _, e = _ranges(r_ptr[level], r_ptr[level + 1])
        u, c = np.unique(r_pair[e], return_counts=True)
        cnt[u] -= c
        done = u[cnt[u] == 0]
        st = m.pair_state[done]
        fresh = label[st] == _INF
        done, st = done[fresh], st[fresh]
        first = np.ones(len(st), dtype=bool)  # `done` is sorted by pair, so by state then action
        first[1:] = st[1:] != st[:-1]
        done, st = done[first], st[first]
        label[st] = t + 1
        action[st] = m.pair_action[done]
        level = st
        t += 1
    lab = np.where(label == _INF, np.inf, label.astype(np.float64))
    has = action >= 0
    # outside the attractor nothing is guaranteed; there the strategy picks uniformly among the
    # applicable actions (ours), so that it is total and `induce` accepts it
    rest = real & (action[m.pair_state] < 0)
    ps, pa = m.pair_state[rest], m.pair_action[rest].astype(np.int64)
    cnt_r = np.bincount(ps, minlength=n)
    rows = np.concatenate([np.flatnonzero(has), ps])
    cols = np.concatenate([action[has], pa])
    w = np.concatenate([np.ones(int(has.sum())), 1.0 / np.maximum(cnt_r[ps], 1)])
    table = sp.csr_array((w, (rows, cols)), shape=(n, m.n_actions))
    strat = StationaryStrategy("attractor", "state", table)
    bound = float(lab[np.asarray(task.start, bool)].max())
    return AttractorPlan(task, lab, action, bound, strat)
