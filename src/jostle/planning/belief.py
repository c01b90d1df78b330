"""Bayes-optimal planning over beliefs: a POMDP on the beliefs reachable from a prior (§3.2.3, §3.2.6).

With probabilistic actions and a probabilistic sensor (no adversary anywhere) the robot's knowledge
is a *belief*, the posterior ``b`` over the states given everything it has read and done, updated by
the Bayes filter ``b⁺(x') ∝ p(σ | x') Σ_x P(x' | x, a) b(x)`` (thesis-notes.md §3.2.6).  The least
expected number of steps is a dynamic programme over beliefs (thesis-notes.md §3.2.3: "probabilistic
sensors give a POMDP").  Belief space is a continuum, but from one prior only countably many beliefs
are reachable, and for many tasks only finitely many (keys in the dark, figure 1.17 with
probabilistic branches, perfect sensing).  :func:`plan_belief` explores them, solves the belief MDP
with the stochastic-shortest-path planner :func:`jostle.planning.optimal.plan_min_expected`, and
turns its optimal policy into a :class:`~jostle.strategy.finite.FiniteMemoryStrategy` whose modes are
the beliefs, which the analysis engine then evaluates on the task itself.

The construction is ours where the thesis is silent:

* **A prior.**  The thesis's start is a set K0 (the adversary picks the start state); a Bayesian plan
  needs a distribution on it.  The default is uniform on K0.  The plan optimises the
  prior-weighted expectation; the analysis engine still reports its figures against the worst
  start state of the prior's support (``figures``), beside the prior-weighted expectation
  computed from the per-state expected steps on the product model (``prior_expected``).
* **Cost and goal.**  The cost is the analysis engine's: the steps taken while the true state is
  outside G (the robot need not know it has arrived; goal states are absorbing and every action
  applies there).  Because a run in G costs nothing more whatever the robot does, the expected
  remaining cost from a belief ``b`` is ``b(¬G)`` times the cost from ``b`` conditioned on ¬G, under
  every strategy, so the optimal strategies agree.  Beliefs are therefore kept *conditioned on the
  true state being outside G*; a belief whose support lies in G is terminal (as in the
  knowledge-state planners) and is the single goal state of the belief MDP.
* **Timing** follows :mod:`jostle.planning.guaranteed`: a *prior* belief (before the step's reading;
  a strategy mode) receives reading σ with probability ``Σ_x b(x) p(σ | x)`` and becomes a
  *posterior*, where the action is chosen; action ``a`` then gives the next prior, the forward
  projection conditioned on ¬G, or the goal with probability equal to the mass it moves into G.
  The belief MDP's states are the posteriors; one transition is one robot step.
* **Applicability**: an action may be taken at a belief only if it applies at every state of the
  belief's support (the knowledge-state convention); a belief where no action applies is a dead
  end.
* **Deduplication.**  Two beliefs are the same when they have the same support *exactly* and every
  probability agrees after rounding to 41 significant bits (a relative tolerance of 2^-41 ≈
  4.5·10^-13 per entry, so floating-point noise from different paths to the same belief merges).
  This is safe: (1) the support, which alone decides which actions apply and which readings can
  occur, is never merged (and a probability underflowing to 0 raises), so the strategy is defined
  at every (state, mode) pair the product can reach; (2) the tolerance is relative *per entry*,
  so every transition probability of merged beliefs (a sum of positive terms) agrees to 2^-41
  relative, and a small mass is never merged with a different small mass: a belief drifting
  towards a boundary (a mass shrinking geometrically) never closes a spurious cycle, it gives an
  infinite belief set and the limit error (rounding to an *absolute* grid would merge such
  beliefs into a cycle with a tiny spurious leak into G); (3) the figures reported are the
  analysis engine's for the strategy as built, so a merge can cost optimality by the order of
  the tolerance, not correctness (``value`` and ``prior_expected`` are compared in the tests).
  Keys are two 64-bit mixing hashes of the rounded entries; every hit is verified against the
  stored belief, so a hash collision raises instead of merging.

Beliefs are stored as dense float64 rows: memory is 8 · n_states bytes per belief.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._atomic import json_safe
from jostle._segments import ranges as _ranges
from jostle.analysis.expected import expected_steps
from jostle.errors import JostleError, ModelValidationError, ParameterError, StateLimitError
from jostle.induced_product import ProductModel, induce_product
from jostle.model.builders import from_coo
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Sensor, Task
from jostle.planning.optimal import plan_min_expected
from jostle.planning.randomized import PlanFigures, evaluate
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner

__all__ = ["BeliefGraph", "BeliefPlan", "belief_mdp", "belief_strategy", "check_admissible",
           "explore_beliefs", "plan_belief"]

#: Belief entries are rounded to this many significant bits for deduplication (module notes).
_QUANT_BITS = 41
_SCALE = float(2 ** _QUANT_BITS)
#: Largest number of stored probabilities (beliefs x states) before exploration stops.
_MAX_ENTRIES = 500_000_000
#: Modes get readable belief labels up to this many modes and this many listed probabilities.
_MAX_LABELS = 20_000
_MAX_LABEL_ENTRIES = 200_000




# -- admissibility ---------------------------------------------------------------------------------
def check_admissible(task: Task) -> None:
    """Raise :class:`ParameterError` unless the task has no adversary choice outside the goal.

    A belief (probabilistic knowledge state) needs one distribution per (state, action) and one
    reading distribution per state.  Goal states are not checked: they are absorbing and take no
    reading in any analysis.  The first offending non-goal state (in state order; actions before
    the sensor) is named.
    """
    m = task.model
    goal = np.asarray(task.goal, bool)
    real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
    n_rows = np.diff(m.pair_ptr)
    bad = real & (n_rows > 1)
    if bad.any():
        p = int(np.flatnonzero(bad)[0])
        raise ParameterError(
            f"task {task.name!r}: action {m.action_label(int(m.pair_action[p]))!r} at state "
            f"{task.state_names[int(m.pair_state[p])]!r} has {int(n_rows[p])} adversary choices; "
            "a Bayesian (belief) plan needs one distribution per (state, action)")
    sensor = task.sensor
    assert sensor is not None
    per_state = np.diff(sensor.state_ptr)
    bad_s = (per_state > 1) & ~goal
    if bad_s.any():
        s = int(np.flatnonzero(bad_s)[0])
        raise ParameterError(
            f"task {task.name!r}: the sensor has {int(per_state[s])} adversary choices at state "
            f"{task.state_names[s]!r}; a Bayesian (belief) plan needs one reading distribution "
            "per state")


def _prior_vector(task: Task, prior: object) -> np.ndarray:
    """The prior as a probability vector on the task's states, supported in K0."""
    n = task.n_states
    start = np.asarray(task.start, bool)
    if prior is None:
        return start / start.sum()
    if isinstance(prior, Mapping):
        b = np.zeros(n)
        for name, p in prior.items():
            b[task.state_index(str(name))] = float(p)
    else:
        b = np.asarray(prior, dtype=np.float64)
        if b.shape != (n,):
            raise ParameterError(f"prior has shape {b.shape}; expected ({n},), one entry per state")
    if not np.isfinite(b).all() or (b < 0).any():
        k = int(np.flatnonzero(~np.isfinite(b) | (b < 0))[0])
        raise ParameterError(
            f"prior gives state {task.state_names[k]!r} probability {float(b[k])!r}; expected a "
            "finite number >= 0")
    tot = float(b.sum())
    if abs(tot - 1.0) > 1e-9:
        raise ParameterError(f"prior sums to {tot!r}; expected 1")
    off = (b > 0) & ~start
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise ParameterError(
            f"prior puts probability {float(b[k])!r} on state {task.state_names[k]!r}, which is not "
            "in the start knowledge state K0; expected a prior supported in K0")
    return b / tot


# -- hashing of rounded beliefs --------------------------------------------------------------------
def _quantize(B: np.ndarray) -> np.ndarray:
    """Each entry rounded to 41 significant bits, as one int64: equal iff the beliefs merge.

    ``B = m · 2^e`` with ``m`` in [1/2, 1); the code is ``(e + 1100) · 2^42 + rint(m · 2^41)``,
    so a zero (code ``1100 · 2^42``) never meets a positive entry (mantissa code >= 2^40): the
    support is part of the key exactly.
    """
    m, e = np.frexp(B)
    return (e.astype(np.int64) + 1100) * (1 << 42) + np.rint(m * _SCALE).astype(np.int64)


def _mix(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser, elementwise on uint64 (wrapping arithmetic)."""
    x = x ^ (x >> np.uint64(30))
    x = x * np.uint64(0xBF58476D1CE4E5B9)
    x = x ^ (x >> np.uint64(27))
    x = x * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


class _BeliefStore:
    """Distinct beliefs with consecutive ids: a hash interner plus the rows (verified on hits)."""

    def __init__(self, n: int, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self._salt = rng.integers(0, 2**63, size=(2, n), dtype=np.int64).astype(np.uint64)
        self._interner = KeyInterner()
        self._rows = np.zeros((16, n))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def keys(self, q: np.ndarray) -> np.ndarray:
        u = q.astype(np.uint64)
        h = np.stack([_mix(u ^ self._salt[j][None, :]).sum(axis=1, dtype=np.uint64)
                      for j in range(2)], axis=1)
        return np.ascontiguousarray(h).view(np.dtype((np.void, 16)))[:, 0]

    def rows(self) -> np.ndarray:
        return self._rows[:self._n]

    def intern(self, B: np.ndarray) -> np.ndarray:
        """Ids of the beliefs of batch ``B`` (new ones appended in order of first occurrence)."""
        if len(B) == 0:
            return np.zeros(0, dtype=np.int64)
        q = _quantize(B)
        before = self._n
        ids = self._interner.intern(self.keys(q))
        fresh = ids >= before
        if fresh.any():
            uid, first = np.unique(ids[fresh], return_index=True)
            new = B[fresh][first]
            need = before + len(uid)
            if need > len(self._rows):
                grown = np.zeros((max(need, 2 * len(self._rows)), self._rows.shape[1]))
                grown[:before] = self._rows[:before]
                self._rows = grown
            self._rows[uid] = new
            self._n = need
        if not (_quantize(self._rows[ids]) == q).all():  # pragma: no cover - ~2^-100 per pair
            raise JostleError("belief hash collision: two different beliefs share a 128-bit key")
        return ids


# -- the belief graph ------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BeliefGraph:
    """The beliefs reachable from a prior, conditioned on the true state being outside G.

    Attributes
    ----------
    task : Task
    prior : ndarray of float64, shape (n_states,)
        The prior on the start states (goal states included).
    priors : ndarray of float64, shape (n_priors, n_states)
        Prior beliefs (before a reading; the strategy's modes).  ``priors[0]`` is the prior
        conditioned on ¬G unless the prior lies in G (then ``start_prior = -1``).
    posts : ndarray of float64, shape (n_posts, n_states)
        Posterior beliefs (after a reading): the states of the belief MDP.
    start_prior : int
        0, or -1 when the prior lies in G.
    sense_ptr, sense_reading, sense_post, sense_prob : ndarray
        Readings of prior ``p`` are ``sense_ptr[p]:sense_ptr[p+1]``: reading id, posterior, and the
        reading's probability ``Σ_x b(x) p(σ | x)``.
    act_ptr, act_action, act_prior, act_goal : ndarray
        Applicable actions of posterior ``k`` are ``act_ptr[k]:act_ptr[k+1]`` (increasing action
        ids): action id, the next prior (-1 when all the mass moves into G), and the probability
        of entering G.
    """

    task: Task
    prior: np.ndarray = field(repr=False)
    priors: np.ndarray = field(repr=False)
    posts: np.ndarray = field(repr=False)
    start_prior: int
    sense_ptr: np.ndarray = field(repr=False)
    sense_reading: np.ndarray = field(repr=False)
    sense_post: np.ndarray = field(repr=False)
    sense_prob: np.ndarray = field(repr=False)
    act_ptr: np.ndarray = field(repr=False)
    act_action: np.ndarray = field(repr=False)
    act_prior: np.ndarray = field(repr=False)
    act_goal: np.ndarray = field(repr=False)

    @property
    def n_priors(self) -> int:
        """Number of distinct prior beliefs."""
        return len(self.priors)

    @property
    def n_posts(self) -> int:
        """Number of distinct posterior beliefs (belief-MDP states, the goal excluded)."""
        return len(self.posts)

    def start_posts(self) -> tuple[np.ndarray, np.ndarray]:
        """(posterior ids, probabilities) after the first reading, given the true state ∉ G."""
        if self.start_prior < 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        lo, hi = int(self.sense_ptr[0]), int(self.sense_ptr[1])
        return self.sense_post[lo:hi], self.sense_prob[lo:hi]


def _matrices(task: Task) -> tuple[list[sp.csr_array], np.ndarray, sp.csr_array]:
    """Per action the transposed transition matrix (non-goal rows where it applies), the
    applicability mask (n_actions, n_states) and the likelihoods ``p(σ | x)`` (n_states, n_readings)
    of the non-goal states."""
    m = task.model
    n, na = m.n_states, m.n_actions
    goal = np.asarray(task.goal, bool)
    real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
    r = m.pair_ptr[:-1][real]  # the one row of each real pair
    own, e = _ranges(m.row_ptr[r], m.row_ptr[r + 1])
    xs = m.pair_state[real][own]
    acts = m.pair_action[real].astype(np.int64)[own]
    TT = []
    for a in range(na):  # loop over actions, vectorised over the model
        sel = acts == a
        TT.append(sp.csr_array((m.prob[e[sel]], (m.succ[e[sel]].astype(np.int64), xs[sel])),
                               shape=(n, n)))
    app = np.zeros((na, n), dtype=bool)
    app[m.pair_action[real].astype(np.int64), m.pair_state[real]] = True
    sensor = task.sensor
    assert sensor is not None
    L = sp.csr_array(sensor.matrix[sensor.state_ptr[:-1]], dtype=np.float64)  # one row per state
    L = sp.csr_array(sp.diags_array(np.where(goal, 0.0, 1.0)) @ L)
    sums = np.asarray(L.sum(axis=1)).ravel()
    L = sp.csr_array(sp.diags_array(np.where(sums > 0, 1.0 / np.where(sums > 0, sums, 1.0), 0.0)) @ L)
    return TT, app, L


def _check_support(task: Task, got: np.ndarray, expected: np.ndarray, held: int) -> None:
    """The float belief has exactly the structural support (no probability underflowed to 0)."""
    if got.shape != expected.shape or not (got == expected).all():
        raise StateLimitError(
            f"task {task.name!r}: a belief probability underflowed to 0 (below about 1e-308) "
            f"after {held} beliefs, so the belief's support would be wrong; a mass shrinking "
            "without end means the reachable belief set is infinite", n_states=held)


def explore_beliefs(task: Task, *, prior: object = None, max_beliefs: int = 100_000) -> BeliefGraph:
    """Explore the beliefs reachable from ``prior`` breadth first (vectorised per layer).

    Parameters
    ----------
    task : Task
        Admissible (see :func:`check_admissible`).
    prior : array_like of shape (n_states,) or mapping state name -> probability, optional
        Supported in K0; uniform on K0 by default.
    max_beliefs : int
        Limit on the distinct beliefs held (priors + posteriors).

    Raises
    ------
    ParameterError
        On an inadmissible task or a bad prior.
    StateLimitError
        When more than ``max_beliefs`` beliefs are reachable, or a probability underflows to 0
        (a mass shrinking without end: the belief set is infinite).
    """
    if not isinstance(max_beliefs, int | np.integer) or int(max_beliefs) < 1:
        raise ParameterError(f"max_beliefs={max_beliefs!r}; expected an integer >= 1")
    check_admissible(task)
    b0 = _prior_vector(task, prior)
    n, na = task.n_states, task.model.n_actions
    goal = np.asarray(task.goal, bool)
    TT, app, L = _matrices(task)
    LT = sp.csr_array(L.T)
    # structural (0/1) copies: the exact supports the float computation must reproduce
    LT_pos = sp.csr_array((np.ones(LT.nnz), LT.indices, LT.indptr), shape=LT.shape)
    TT_pos = [sp.csr_array((np.ones(T.nnz), T.indices, T.indptr), shape=T.shape) for T in TT]
    pri = _BeliefStore(n, 1)
    pst = _BeliefStore(n, 2)
    s_src: list[np.ndarray] = []
    s_read: list[np.ndarray] = []
    s_post: list[np.ndarray] = []
    s_prob: list[np.ndarray] = []
    a_src: list[np.ndarray] = []
    a_act: list[np.ndarray] = []
    a_pri: list[np.ndarray] = []
    a_goal: list[np.ndarray] = []

    def check_limit() -> None:
        held = len(pri) + len(pst)
        if held > max_beliefs or held * n > _MAX_ENTRIES:
            raise StateLimitError(
                f"task {task.name!r}: the reachable belief set exceeds max_beliefs={max_beliefs} "
                f"({len(pri)} prior + {len(pst)} posterior beliefs reached, {n} states each); "
                "belief sets are infinite for many tasks (repeated noisy readings, drifting "
                "probabilistic outcomes), so a larger limit may not help", n_states=held)

    c0 = np.where(goal, 0.0, b0)
    start_prior = -1
    frontier = np.zeros(0, dtype=np.int64)
    if c0.sum() > 0:
        start_prior = 0
        frontier = pri.intern((c0 / c0.sum())[None, :])
    while len(frontier):
        # sensing: prior -> (reading, posterior)
        B = pri.rows()[frontier]
        Z = np.asarray((LT @ B.T).T)
        p_i, r_i = np.nonzero(Z > 0)
        W = np.asarray(LT[r_i].multiply(B[p_i]).toarray()) if len(p_i) else np.zeros((0, n))
        _check_support(task, W > 0, (B[p_i] > 0) & (LT_pos[r_i].toarray() > 0),
                       len(pri) + len(pst))
        z = W.sum(axis=1)
        before = len(pst)
        post_ids = pst.intern(W / z[:, None])
        check_limit()
        s_src.append(frontier[p_i])
        s_read.append(r_i.astype(np.int64))
        s_post.append(post_ids)
        s_prob.append(Z[p_i, r_i] / Z[p_i].sum(axis=1))
        new_posts = np.arange(before, len(pst), dtype=np.int64)
        if not len(new_posts):
            break
        # acting: posterior -> (action, next prior or the goal)
        P = pst.rows()[new_posts]
        supp = P > 0
        before_pr = len(pri)
        for a in range(na):  # loop over actions, vectorised over the layer
            ok = ~(supp & ~app[a][None, :]).any(axis=1)
            if not ok.any():
                continue
            k = new_posts[ok]
            F = np.asarray((TT[a] @ P[ok].T).T)
            _check_support(task, F > 0,
                           np.asarray((TT_pos[a] @ supp[ok].T.astype(np.float64)).T) > 0,
                           len(pri) + len(pst))
            g = F[:, goal].sum(axis=1)
            F[:, goal] = 0.0
            mass = F.sum(axis=1)
            live = mass > 0
            pid = np.full(len(k), -1, dtype=np.int64)
            if live.any():
                pid[live] = pri.intern(F[live] / mass[live][:, None])
            tot = g + mass
            a_src.append(k)
            a_act.append(np.full(len(k), a, dtype=np.int64))
            a_pri.append(pid)
            a_goal.append(g / tot)
        check_limit()
        frontier = np.arange(before_pr, len(pri), dtype=np.int64)

    def cat(parts: list[np.ndarray], dt: Any) -> np.ndarray:
        return np.concatenate(parts).astype(dt) if parts else np.zeros(0, dtype=dt)

    ss, sr, sq, sp_ = cat(s_src, np.int64), cat(s_read, np.int64), cat(s_post, np.int64), \
        cat(s_prob, np.float64)
    order = np.lexsort((sr, ss))
    ss, sr, sq, sp_ = ss[order], sr[order], sq[order], sp_[order]
    asrc, aact, apri, agoal = cat(a_src, np.int64), cat(a_act, np.int64), cat(a_pri, np.int64), \
        cat(a_goal, np.float64)
    order = np.lexsort((aact, asrc))
    asrc, aact, apri, agoal = asrc[order], aact[order], apri[order], agoal[order]
    n_pr, n_po = len(pri), len(pst)
    sense_ptr = np.concatenate([[0], np.cumsum(np.bincount(ss, minlength=n_pr))]).astype(np.int64)
    act_ptr = np.concatenate([[0], np.cumsum(np.bincount(asrc, minlength=n_po))]).astype(np.int64)
    return BeliefGraph(task, b0, pri.rows().copy(), pst.rows().copy(), start_prior, sense_ptr,
                       sr, sq, sp_, act_ptr, aact, apri, agoal)


def belief_mdp(graph: BeliefGraph) -> Task:
    """The belief MDP as a fully observable jostle Task.

    States ``b0 .. b{n_posts-1}`` are the posterior beliefs and ``goal`` the terminal one; the pair
    (posterior, action) has one row: the goal with the probability of entering G, and each
    posterior of the next prior with (1 - that) times the reading's probability.  The start is the
    set of posteriors after the first reading (or the goal when the prior lies in G).  Perfect
    sensing: the belief is known.
    """
    task = graph.task
    P = graph.n_posts
    na = task.model.n_actions
    src = np.repeat(np.arange(P), np.diff(graph.act_ptr))
    act = graph.act_action
    pr = graph.act_prior
    g = graph.act_goal
    live = pr >= 0
    own, e = _ranges(graph.sense_ptr[pr[live]], graph.sense_ptr[pr[live] + 1])
    li = np.flatnonzero(live)[own]
    put_goal = g > 0
    s_ = np.concatenate([src[put_goal], src[li]])
    a_ = np.concatenate([act[put_goal], act[li]])
    t_ = np.concatenate([np.full(int(put_goal.sum()), P), graph.sense_post[e]])
    p_ = np.concatenate([g[put_goal], (1.0 - g[li]) * graph.sense_prob[e]])
    names = [f"b{i}" for i in range(P)] + ["goal"]
    model = from_coo(P + 1, na, s_, a_, np.zeros(len(s_), dtype=np.int64), t_, p_, atol=1e-9,
                     state_names=names, action_names=task.action_names, sum_duplicates=True)
    goal = np.zeros(P + 1, dtype=bool)
    goal[P] = True
    start = np.zeros(P + 1, dtype=bool)
    sp0, _ = graph.start_posts()
    start[sp0] = True
    if not start.any():
        start[P] = True
    return Task(f"{task.name}-beliefs", model, goal, start, Sensor.perfect(tuple(names)))


def _belief_label(names: tuple[str, ...], row: np.ndarray) -> str:
    nz = np.flatnonzero(row)
    return "{" + ",".join(f"{names[i]}:{row[i]:.6g}" for i in nz) + "}"


def belief_strategy(graph: BeliefGraph, policy: np.ndarray | sp.csr_array, *,
                    name: str = "belief") -> FiniteMemoryStrategy:
    """A policy on the posterior beliefs as a finite-memory strategy whose modes are beliefs.

    The convention of :mod:`jostle.planning.guaranteed`: the mode is the prior belief; on reading
    σ the robot is at the posterior, draws the action from ``policy`` there, and the next mode is
    the forward projection conditioned on ¬G (one extra mode ``⊆G`` stands for a projection lying
    in G; it needs no rows, since the true state is then a goal state).

    Parameters
    ----------
    graph : BeliefGraph
    policy : ndarray of int, shape (n_posts,), or CSR of shape (n_posts or more, n_actions)
        An action id per posterior (-1: none), or action weights per posterior (rows beyond
        ``n_posts``, such as the belief MDP's goal state, are ignored).

    Raises
    ------
    ModelValidationError
        When the policy uses an action that does not apply at the posterior.
    """
    task = graph.task
    nr = len(task.sensor.readings)  # type: ignore[union-attr]
    na = task.model.n_actions
    P = graph.n_posts
    if isinstance(policy, np.ndarray) and policy.ndim == 1:
        pol = np.asarray(policy, dtype=np.int64)
        if pol.shape != (P,):
            raise ParameterError(f"policy has shape {pol.shape}; expected ({P},)")
        has = pol >= 0
        tab = sp.csr_array((np.ones(int(has.sum())), (np.flatnonzero(has), pol[has])),
                           shape=(P, na))
    else:
        tab = sp.csr_array(policy)
        if tab.shape[0] < P or tab.shape[1] != na:
            raise ParameterError(f"policy table has shape {tab.shape}; expected ({P}, {na})")
        tab = sp.csr_array(tab[:P])
    has_goal_mode = graph.start_prior < 0 or bool((graph.act_prior < 0).any())
    nm = graph.n_priors + (1 if has_goal_mode else 0)
    goal_mode = graph.n_priors
    # (sense edge, policy action) pairs
    e_src = np.repeat(np.arange(graph.n_priors), np.diff(graph.sense_ptr))
    own, e = _ranges(tab.indptr[graph.sense_post], tab.indptr[graph.sense_post + 1])
    post = graph.sense_post[own]
    a = tab.indices[e].astype(np.int64)
    w = tab.data[e]
    key = np.repeat(np.arange(P), np.diff(graph.act_ptr)) * na + graph.act_action
    q = post * na + a
    pos = np.minimum(np.searchsorted(key, q), max(len(key) - 1, 0))
    hit = (key[pos] == q) if len(key) else np.zeros(len(q), dtype=bool)
    if not hit.all():
        k = int(np.flatnonzero(~hit)[0])
        raise ModelValidationError(
            f"policy takes action {task.action_names[int(a[k])]!r} at posterior belief "
            f"{int(post[k])}, where it does not apply at every state of the support")
    nxt = graph.act_prior[pos]
    nxt = np.where(nxt < 0, goal_mode, nxt)
    rows = e_src[own] * nr + graph.sense_reading[own]
    table = sp.csr_array((w, (rows, a * nm + nxt)), shape=(nm * nr, na * nm))
    labels = None
    if nm <= _MAX_LABELS and int((graph.priors > 0).sum()) <= _MAX_LABEL_ENTRIES:
        sn = task.state_names
        labels = tuple([_belief_label(sn, r) for r in graph.priors] + (["⊆G"] if has_goal_mode else []))
    init = graph.start_prior if graph.start_prior >= 0 else goal_mode
    return FiniteMemoryStrategy(name, "reading", nm, nr, na, table, init, labels)


# -- the plan --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BeliefPlan:
    """A Bayes-optimal strategy over beliefs, with the analysis engine's figures.

    Attributes
    ----------
    task : Task
    exists : bool
        Whether the goal is reached with probability 1 from the prior (the optimum is finite).
    strategy : FiniteMemoryStrategy or None
        Modes = prior beliefs (see :func:`belief_strategy`); ``None`` when ``exists`` is False.
    n_beliefs : int
        Distinct posterior beliefs reachable from the prior (states of the belief MDP, goal
        excluded); ``n_prior_beliefs`` more are held as modes.
    n_prior_beliefs : int
    value : float
        The belief-MDP optimum at the prior: ``b0(¬G) · Σ_σ p(σ) V(b0^σ)`` from the values of
        :func:`jostle.planning.optimal.plan_min_expected` on :attr:`mdp`.
    prior_expected : float
        The analysis engine's prior-weighted expected steps, ``Σ_x b0(x) E_x`` with ``E_x`` the
        expected steps of the strategy from ``x`` on the product model (``inf`` when no plan).
    figures : PlanFigures or None
        The analysis engine's figures, worst case over the start states of the prior's support.
    graph : BeliefGraph
    mdp : Task
        The belief MDP (:func:`belief_mdp`).
    values : ndarray of float64, shape (n_beliefs,)
        Belief-MDP optimal expected steps at each posterior belief.
    policy : scipy.sparse.csr_array, shape (n_beliefs, n_actions)
        The optimal policy as 0/1 action weights: deterministic, ties broken by the smallest
        action id (empty rows where no action applies).
    solver_residual : float
        The Bellman residual certificate of the belief-MDP solution.
    induced : ProductModel or None
    """

    task: Task
    exists: bool
    strategy: FiniteMemoryStrategy | None = field(repr=False)
    n_beliefs: int
    n_prior_beliefs: int
    value: float
    prior_expected: float
    figures: PlanFigures | None
    graph: BeliefGraph = field(repr=False)
    mdp: Task = field(repr=False)
    values: np.ndarray = field(repr=False)
    policy: sp.csr_array = field(repr=False)
    solver_residual: float = 0.0
    induced: ProductModel | None = field(default=None, repr=False)

    def plan_posts(self) -> np.ndarray:
        """Posterior beliefs the plan can visit from the prior (ids, increasing)."""
        g = self.graph
        seen_po = np.zeros(g.n_posts, dtype=bool)
        seen_pr = np.zeros(g.n_priors, dtype=bool)
        if g.start_prior < 0:
            return np.zeros(0, dtype=np.int64)
        seen_pr[0] = True
        frontier = np.array([0], dtype=np.int64)
        key = np.repeat(np.arange(g.n_posts), np.diff(g.act_ptr)) * self.task.model.n_actions \
            + g.act_action
        while len(frontier):
            _, e = _ranges(g.sense_ptr[frontier], g.sense_ptr[frontier + 1])
            po = np.unique(g.sense_post[e])
            po = po[~seen_po[po]]
            seen_po[po] = True
            own, e = _ranges(self.policy.indptr[po], self.policy.indptr[po + 1])
            q = po[own] * self.task.model.n_actions + self.policy.indices[e].astype(np.int64)
            pos = np.minimum(np.searchsorted(key, q), max(len(key) - 1, 0))
            pr = g.act_prior[pos[key[pos] == q]] if len(key) else np.zeros(0, np.int64)
            pr = np.unique(pr[pr >= 0])
            pr = pr[~seen_pr[pr]]
            seen_pr[pr] = True
            frontier = pr
        return np.flatnonzero(seen_po)

    def table(self, *, limit: int | None = None, reachable_only: bool = True
              ) -> list[dict[str, Any]]:
        """The strategy as rows ``{"belief": {state: p}, "action": name, "actions": {name: w},
        "expected_steps": V}``, one per posterior belief (those the plan can visit from the prior
        by default, else every explored one), in exploration order, ``limit`` rows at most.

        ``action`` is the policy's action (``actions`` its weights, one action with weight 1);
        ``None`` where no action applies.
        """
        idx = self.plan_posts() if reachable_only else np.arange(self.graph.n_posts)
        if limit is not None:
            idx = idx[:limit]
        sn, an = self.task.state_names, self.task.action_names
        out: list[dict[str, Any]] = []
        for k in idx.tolist():
            row = self.graph.posts[k]
            lo, hi = int(self.policy.indptr[k]), int(self.policy.indptr[k + 1])
            acts = {an[int(a)]: float(w) for a, w in zip(self.policy.indices[lo:hi],
                                                         self.policy.data[lo:hi])}
            best = max(acts, key=lambda x: acts[x]) if acts else None
            out.append({"belief": {sn[i]: float(row[i]) for i in np.flatnonzero(row)},
                        "action": best, "actions": acts, "expected_steps": float(self.values[k])})
        return out

    def to_dict(self, *, limit: int | None = 1000) -> dict[str, Any]:
        """JSON-safe summary (infinities as ``"inf"``); ``value`` is the planner's, ``figures``
        and ``prior_expected`` the analysis engine's."""
        sn = self.task.state_names
        return json_safe({
            "task": self.task.name, "strategy": "belief", "exists": self.exists,
            "prior": {sn[i]: float(self.graph.prior[i]) for i in np.flatnonzero(self.graph.prior)},
            "n_beliefs": self.n_beliefs, "n_prior_beliefs": self.n_prior_beliefs,
            "n_modes": self.strategy.n_modes if self.strategy is not None else 0,
            "value": self.value, "prior_expected": self.prior_expected,
            "figures": self.figures.to_dict() if self.figures is not None else None,
            "solver_residual": self.solver_residual, "table": self.table(limit=limit)})


def _deterministic(table: sp.csr_array) -> sp.csr_array:
    """The smallest action id of each row's support, with weight 1 (the solver's tie-break).

    :func:`~jostle.planning.optimal.plan_min_expected` keeps uniform choice where no action gains
    strictly, so a row with several actions holds actions whose values agree within the solver's
    tolerance; where the value is finite any of them is optimal.  A deterministic stationary
    optimal policy of the belief MDP exists (an SSP with unit costs), and the plan uses one.
    """
    t = sp.csr_array(table)
    t.sort_indices()
    rows = np.flatnonzero(np.diff(t.indptr) > 0)
    cols = t.indices[t.indptr[rows]].astype(np.int64)
    return sp.csr_array((np.ones(len(rows)), (rows, cols)), shape=t.shape)


def plan_belief(task: Task, *, prior: object = None, max_beliefs: int = 100_000,
                tol: float = 1e-9) -> BeliefPlan:
    """The Bayes-optimal strategy over the beliefs reachable from a prior (see module notes).

    1. :func:`check_admissible`: no adversary choice in the actions or the sensor.
    2. :func:`explore_beliefs` from ``prior`` (uniform on K0 by default; ours: the thesis's start
       is a set).
    3. :func:`belief_mdp` solved by :func:`jostle.planning.optimal.plan_min_expected`: ``value``.
    4. :func:`belief_strategy` of the optimal policy, evaluated by
       :func:`jostle.induced_product.induce_product` and :func:`jostle.planning.randomized.evaluate`
       (worst case over the prior's support) and by the prior-weighted per-state expected steps.

    Parameters
    ----------
    task : Task
    prior : array_like of shape (n_states,) or mapping state name -> probability, optional
        A distribution supported in K0.
    max_beliefs : int
        Limit on the distinct beliefs held (priors + posteriors).
    tol : float
        Relative tolerance of the belief-MDP solver and of the analysis.

    Returns
    -------
    BeliefPlan

    Raises
    ------
    ParameterError
        On an inadmissible task (naming the first state and action, or state, with adversary
        choices) or a bad prior.
    StateLimitError
        When more than ``max_beliefs`` beliefs are reachable (belief sets are infinite for many
        tasks).

    Examples
    --------
    >>> import jostle.tasks
    >>> t = jostle.tasks.three_state(probabilistic=True)   # V(b) = 1 + 2 min(b, 1 - b)
    >>> p = plan_belief(t, prior={"s1": 0.9, "s2": 0.1})
    >>> round(p.value, 9), round(p.prior_expected, 9), p.n_beliefs
    (1.2, 1.2, 2)
    """
    graph = explore_beliefs(task, prior=prior, max_beliefs=max_beliefs)
    mdp = belief_mdp(graph)
    sol = plan_min_expected(mdp, tol=tol, max_iter=10_000)
    P = graph.n_posts
    V = np.asarray(sol.values[:P], dtype=np.float64)
    policy = _deterministic(sp.csr_array(sol.strategy.table)[:P])
    goal = np.asarray(task.goal, bool)
    sp0, pr0 = graph.start_posts()
    out_mass = float(graph.prior[~goal].sum())
    if len(sp0):
        vs = V[sp0]
        value = float(out_mass * (pr0 @ vs)) if np.isfinite(vs).all() else float("inf")
    else:
        value = 0.0
    exists = bool(np.isfinite(value))
    if not exists:
        return BeliefPlan(task, False, None, P, graph.n_priors, value, float("inf"), None, graph,
                          mdp, V, policy, float(sol.residual))
    strategy = belief_strategy(graph, policy, name="belief")
    support = graph.prior > 0
    ev_task = task if (support == np.asarray(task.start, bool)).all() else \
        dataclasses.replace(task, start=support)
    ind = induce_product(ev_task, strategy)
    figures = evaluate(ind, tol=tol)
    es = expected_steps(ind, tol=tol)
    st = np.flatnonzero(ind.start)
    w = graph.prior[ind.product_state[st]]
    ev = es.values[st]
    prior_expected = float(w @ ev) if np.isfinite(ev[w > 0]).all() else float("inf")
    return BeliefPlan(task, True, strategy, P, graph.n_priors, value, prior_expected, figures,
                      graph, mdp, V, policy, float(sol.residual), ind)
