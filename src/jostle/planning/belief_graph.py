"""The beliefs reachable from a prior, explored as an AND-OR graph (thesis §3.2.6; construction ours).

The exploration behind :func:`jostle.planning.belief.plan_belief`: with probabilistic actions and
a probabilistic sensor (no adversary anywhere) the robot's knowledge is a *belief*, the posterior
``b`` over the states, updated by the Bayes filter ``b⁺(x') ∝ p(σ | x') Σ_x P(x' | x, a) b(x)``
(thesis-notes.md §3.2.6).  :func:`explore_beliefs` lists the beliefs reachable from a prior in the
layout the knowledge-state planner uses (:class:`~jostle.planning.andor.AndOrGraph`), with the
reading and goal-entry probabilities on the edges.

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

Beliefs are stored as dense float64 rows: memory is 8 · n_states bytes per belief.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from jostle._segments import ranges
from jostle._validate import check_int
from jostle.errors import JostleError, ParameterError, StateLimitError
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.planning.andor import AndOrGraph, EdgeBuffer, intern_batch
from jostle.strategy.knowledge import KeyInterner

__all__ = ["BeliefGraph", "check_admissible", "explore_beliefs", "prior_vector"]

#: Belief entries are rounded to this many significant bits for deduplication (module notes).
_QUANT_BITS = 41
_SCALE = float(2 ** _QUANT_BITS)
#: Largest number of stored probabilities (beliefs x states) before exploration stops.
_MAX_ENTRIES = 500_000_000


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


def prior_vector(task: Task, prior: object) -> np.ndarray:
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
        ids, uid, first = intern_batch(self._interner, self.keys(q))
        if len(uid):
            new = B[first]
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
@dataclass(frozen=True, eq=False, kw_only=True)
class BeliefGraph(AndOrGraph):
    """The beliefs reachable from a prior, conditioned on the true state being outside G.

    The layout of :class:`~jostle.planning.andor.AndOrGraph`, with the probabilities on the edges.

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
    start_prior: int
    sense_prob: np.ndarray = field(repr=False)
    act_goal: np.ndarray = field(repr=False)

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
    own, e = ranges(m.row_ptr[r], m.row_ptr[r + 1])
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
    check_int("max_beliefs", max_beliefs, minimum=1)
    check_admissible(task)
    b0 = prior_vector(task, prior)
    n, na = task.n_states, task.model.n_actions
    goal = np.asarray(task.goal, bool)
    TT, app, L = _matrices(task)
    LT = sp.csr_array(L.T)
    # structural (0/1) copies: the exact supports the float computation must reproduce
    LT_pos = sp.csr_array((np.ones(LT.nnz), LT.indices, LT.indptr), shape=LT.shape)
    TT_pos = [sp.csr_array((np.ones(T.nnz), T.indices, T.indptr), shape=T.shape) for T in TT]
    pri = _BeliefStore(n, 1)
    pst = _BeliefStore(n, 2)
    sense = EdgeBuffer(np.int64, np.float64)  # (prior, reading, posterior, its probability)
    act = EdgeBuffer(np.int64, np.float64)  # (posterior, action, prior or -1, P(enter G))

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
        sense.add(frontier[p_i], r_i.astype(np.int64), post_ids, Z[p_i, r_i] / Z[p_i].sum(axis=1))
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
            act.add(k, np.full(len(k), a, dtype=np.int64), pid, g / tot)
        check_limit()
        frontier = np.arange(before_pr, len(pri), dtype=np.int64)

    sense_ptr, sr, sq, sp_ = sense.grouped(len(pri))
    act_ptr, aact, apri, agoal = act.grouped(len(pst))
    return BeliefGraph(task=task, prior=b0, priors=pri.rows().copy(), posts=pst.rows().copy(),
                       start_prior=start_prior, sense_ptr=sense_ptr, sense_reading=sr,
                       sense_post=sq, sense_prob=sp_, act_ptr=act_ptr, act_action=aact,
                       act_prior=apri, act_goal=agoal)

