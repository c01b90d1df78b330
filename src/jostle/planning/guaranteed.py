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
vectorised over each layer with bitset forward projections and a log-structured interner; the
graph layout and its algorithms are shared with the belief planner in :mod:`jostle.planning.andor`),
then labels it in increasing order of label with per-node counters (a unit-cost AND-OR attractor,
as Knuth's generalisation of Dijkstra's algorithm, :func:`~jostle.planning.andor.worst_case_labels`):
every edge is touched once, so the cost is linear in the size of the explored graph.  When
``ℓ(K0) = ∞`` the result carries a *certificate*: the blocking knowledge states reachable from K0
with infinite label.  That set is closed (every action at a blocking posterior leads to a blocking
prior, and some reading of a blocking prior gives a blocking posterior), so the adversary
can keep the robot in it forever; :meth:`GuaranteedPlan.verify_certificate` checks this closure
independently.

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

from jostle._segments import ranges
from jostle._validate import check_int
from jostle.errors import InfeasibleError, ParameterError, StateLimitError
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning.andor import (
    UNLABELLED,
    AndOrGraph,
    EdgeBuffer,
    intern_batch,
    labels_as_float,
    worst_case_labels,
)
from jostle.planning.plan import KnowledgeRow
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner, KnowledgeSpace, keys_of
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["AttractorPlan", "GuaranteedPlan", "KnowledgeGraph", "attractor_plan",
           "explore_knowledge", "knowledge_strategy", "plan_guaranteed"]

#: Layers of at most this many states are labelled entry by entry (see :func:`attractor_plan`).
_SMALL_LEVEL = 16


@dataclass(frozen=True, eq=False, kw_only=True)
class KnowledgeGraph(AndOrGraph):
    """The AND-OR graph of knowledge states reachable from K0 (thesis §3.8).

    The layout of :class:`~jostle.planning.andor.AndOrGraph`, with the knowledge space and the
    goal posteriors.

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
    post_goal: np.ndarray = field(repr=False)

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
    if max_states is not None:
        check_int("max_states", max_states, minimum=1)
    ks = space if space is not None else KnowledgeSpace(task)
    na = ks.n_actions
    prior_in, post_in = KeyInterner(), KeyInterner()
    prior_rows: list[np.ndarray] = []
    post_rows: list[np.ndarray] = []
    sense = EdgeBuffer(np.int64)  # (prior, reading, posterior)
    act = EdgeBuffer(np.int64)  # (posterior, action, prior)
    k0 = ks.start_bits[None, :].copy() if starts is None else np.ascontiguousarray(starts, ks.goal_bits.dtype)
    ids0 = prior_in.intern(keys_of(k0))
    if len(prior_in) != len(k0):
        raise ParameterError("explore_knowledge: the start knowledge states must be distinct")
    prior_rows.append(k0)
    frontier_ids = ids0
    frontier = k0

    def check_limit() -> None:
        held = len(prior_in) + len(post_in)
        if max_states is not None and held > max_states:
            raise StateLimitError(
                f"knowledge-state exploration of task {task.name!r} exceeded "
                f"max_states={max_states} ({held} reached)", n_states=held)

    while len(frontier):
        # sensing: prior -> posteriors
        poss = ks.possible_readings(frontier)
        fi, r = np.nonzero(poss)
        K = frontier[fi] & ks.reading_bits[r]
        pid, new_ids, first = intern_batch(post_in, keys_of(K))
        sense.add(frontier_ids[fi], r.astype(np.int64), pid)
        newK = K[first]
        post_rows.append(newK)
        check_limit()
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
        qid, frontier_ids, first = intern_batch(prior_in, np.concatenate(nxt_keys))
        act.add(np.concatenate(src_l), np.concatenate(act_l), qid)
        frontier = P[first]
        prior_rows.append(frontier)
        check_limit()
    priors = np.concatenate(prior_rows)
    posts = np.concatenate(post_rows) if post_rows else np.zeros((0, ks.n_words), ks.goal_bits.dtype)
    sp_, sr, sd = sense.grouped(len(priors))
    ap, aa, ad = act.grouped(len(posts))
    return KnowledgeGraph(space=ks, priors=priors, posts=posts, post_goal=ks.in_goal(posts),
                          sense_ptr=sp_, sense_reading=sr, sense_post=sd, act_ptr=ap,
                          act_action=aa, act_prior=ad)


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
        chosen = g.act_action == self.post_action[g.act_source]
        seen_po, _ = g.reachable(post_ok=self.post_action >= 0, act_ok=chosen)
        return np.flatnonzero(seen_po)

    def table(self, *, limit: int | None = None, reachable_only: bool = True
              ) -> tuple[KnowledgeRow, ...]:
        """The strategy as rows (knowledge state, action, label).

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
        return tuple(KnowledgeRow(tuple(nm), acts[int(self.post_action[k])],
                                  float(self.post_label[k])) for nm, k in zip(names, idx))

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
        _, e = ranges(g.act_ptr[:-1][bpo], g.act_ptr[1:][bpo])
        if len(e) and not bpr[g.act_prior[e]].all():
            return False
        pri = np.flatnonzero(bpr)
        own, e = ranges(g.sense_ptr[pri], g.sense_ptr[pri + 1])
        some = np.zeros(len(pri), dtype=bool)
        np.logical_or.at(some, own, bpo[g.sense_post[e]])
        return bool(some.all())

    def to_dict(self, *, limit: int | None = 1000) -> dict[str, Any]:
        """JSON-ready summary (the planner's own estimate, labelled as such)."""
        return {"task": self.task.name, "exists": self.exists, "planner_bound": self.bound,
                "n_priors": self.graph.n_priors, "n_posts": self.graph.n_posts,
                "blocking": [list(b) for b in self.blocking],
                "table": [r.to_dict() for r in self.table(limit=limit)]}


def _reachable_blocking(g: KnowledgeGraph, prior_label: np.ndarray,
                        post_label: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-label priors and posteriors reachable from K0 through infinite-label nodes."""
    if prior_label[0] != UNLABELLED:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    bpo, bpr = g.reachable(post_ok=post_label == UNLABELLED, prior_ok=prior_label == UNLABELLED)
    return np.flatnonzero(bpo), np.flatnonzero(bpr)


def knowledge_strategy(g: KnowledgeGraph, post_action: np.ndarray, name: str
                       ) -> FiniteMemoryStrategy:
    """Modes = priors; row (prior p, reading r) -> (action, FP_a(p ∩ Ξ⁻¹(r))) deterministically.

    ``post_action`` holds an applicable action per posterior (-1: none, the row stays empty).
    """
    ks = g.space
    has = post_action >= 0
    policy = sp.csr_array((np.ones(int(has.sum())), (np.flatnonzero(has), post_action[has])),
                          shape=(g.n_posts, ks.n_actions))
    table, missing = g.mode_table(policy, n_readings=ks.n_readings, n_actions=ks.n_actions)
    if missing is not None:
        raise ParameterError(f"knowledge strategy {name!r}: action {missing[0]} is not applicable "
                             f"at posterior {missing[1]}; expected an action of the graph")
    nm = g.n_priors
    labels = ["{" + ",".join(n) + "}" for n in ks.names(g.priors)] if nm <= 100_000 else None
    return FiniteMemoryStrategy(name, "reading", nm, ks.n_readings, ks.n_actions, table, 0,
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
    pl, po, pa = worst_case_labels(g, g.post_goal)
    exists = bool(pl[0] != UNLABELLED)
    bpo, bpr = _reachable_blocking(g, pl, po)
    blocking = tuple(g.space.names(g.posts[bpo])) if len(bpo) else ()
    if require and not exists:
        shown = ", ".join("{" + ",".join(b) + "}" for b in blocking[:5])
        more = f" and {len(blocking) - 5} more" if len(blocking) > 5 else ""
        raise InfeasibleError(
            f"task {task.name!r}: no guaranteed strategy from K0; blocking knowledge states "
            f"{shown}{more} (the adversary can keep the robot in them forever)")
    strategy = knowledge_strategy(g, pa, "guaranteed") if exists else None
    return GuaranteedPlan(task, g, exists, float(labels_as_float(pl[:1])[0]), labels_as_float(pl),
                          labels_as_float(po), pa, blocking, bpo, bpr, strategy)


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
    label = np.full(n, UNLABELLED, dtype=np.int64)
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
                if label[x] == UNLABELLED:
                    label[x] = t + 1
                    action[x] = pac[q]
                    new.append(x)
            level = np.array(new, dtype=np.int64)
            t += 1
            continue
        _, e = ranges(r_ptr[level], r_ptr[level + 1])
        u, c = np.unique(r_pair[e], return_counts=True)
        cnt[u] -= c
        done = u[cnt[u] == 0]
        st = m.pair_state[done]
        fresh = label[st] == UNLABELLED
        done, st = done[fresh], st[fresh]
        first = np.ones(len(st), dtype=bool)  # `done` is sorted by pair, so by state then action
        first[1:] = st[1:] != st[:-1]
        done, st = done[first], st[first]
        label[st] = t + 1
        action[st] = m.pair_action[done]
        level = st
        t += 1
    lab = np.where(label == UNLABELLED, np.inf, label.astype(np.float64))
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
