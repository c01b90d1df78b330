"""Knowledge states: sets of states as packed bitsets, and belief vectors (thesis §3.2.5, §3.2.6).

A *non-deterministic knowledge state* K is the set of states the robot may be in given everything
it has sensed and done.  It is stored as a packed bitset: ``n_words = ceil(n_states / 64)``
little-endian ``uint64`` words, state ``x`` being bit ``x % 64`` of word ``x // 64``.  Batches of
knowledge states are arrays of shape ``(batch, n_words)`` and every operation here is vectorised
over the batch, so that 2^20 knowledge states cost a few numpy passes.

Operations (thesis §3.2.5, reconstructed in thesis-notes.md §3.2.5):

* forward projection ``FP_a(K) = ∪_{x ∈ K} F(x, a)``, where ``F(x, a)`` is the support of every
  adversary row of the pair ``(x, a)`` (non-deterministic outcomes and probabilistic branches
  alike: a set-valued knowledge state cannot tell them apart);
* the sensing update ``K⁺ = K ∩ Ξ⁻¹(σ)`` with ``Ξ⁻¹(σ) = {x : σ can be read at x}``;
* an *inconsistent* knowledge state is the empty set (a modelling error, or a wrong guess, §3.9).

Forward projection uses byte lookup tables: for each byte position ``j`` of the bitset and each
byte value ``v``, ``table[a, j, v]`` is the union of ``F(x, a)`` over the (up to eight) states of
``v``; ``FP_a(K)`` is the OR of ``n_states / 8`` table gathers.

Conventions (ours, where the thesis is silent): goal states are absorbing (``F(g, a) = {g}`` for
every action, as every analysis treats them) and every action counts as applicable there (the robot
has stopped); an action is applicable at K only if it applies at every state of K (the robot cannot
execute an action that may not exist in its actual state); a dead end (a non-goal state without
actions) makes every action inapplicable at any K containing it.

*Probabilistic knowledge states* (beliefs, §3.2.6) are probability vectors of shape
``(batch, n_states)``; :meth:`KnowledgeSpace.belief_forward` and
:meth:`KnowledgeSpace.belief_update` implement the Bayes filter
``b⁺(x') ∝ p(σ | x') Σ_x P(x' | x, a) b(x)``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from jostle.errors import ModelValidationError, ParameterError
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task

__all__ = ["WORD", "KeyInterner", "KnowledgeSpace", "keys_of", "n_words_for"]

#: dtype of one bitset word (explicitly little-endian, so byte j holds states 8j..8j+7).
WORD = np.dtype("<u8")

#: Largest task the bitset tables are built for (the lookup tables grow as n^2 / 8 words).
MAX_STATES = 4096


def n_words_for(n_states: int) -> int:
    """Number of 64-bit words of a knowledge-state bitset over ``n_states`` states."""
    return max(1, (int(n_states) + 63) // 64)


def keys_of(K: np.ndarray) -> np.ndarray:
    """One sortable key per knowledge state of a batch (for ``np.unique`` and ``searchsorted``).

    A single-word bitset is its own ``uint64`` key; longer ones are viewed as fixed-size byte
    strings (``np.void``), which sort consistently (byte order, not numeric order).
    """
    K = np.ascontiguousarray(K, dtype=WORD)
    if K.ndim != 2:
        raise ParameterError(f"knowledge batch has shape {K.shape}; expected (batch, n_words)")
    if K.shape[1] == 1:
        return K[:, 0]
    return K.view(np.dtype((np.void, 8 * K.shape[1])))[:, 0]


@dataclass(frozen=True, eq=False)
class KnowledgeSpace:
    """Bitset knowledge states of a task, with forward projection and sensing (thesis §3.2.5).

    Parameters
    ----------
    task : Task
        The task; its sensor defines the readings.

    Attributes
    ----------
    n_states, n_actions, n_readings, n_words : int
    goal_bits, start_bits : ndarray of uint64, shape (n_words,)
        The goal set and the initial knowledge state K0.
    applicable_bits : ndarray of uint64, shape (n_actions, n_words)
        States where each action may be executed (goal states included, see module notes).
    reading_bits : ndarray of uint64, shape (n_readings, n_words)
        ``Ξ⁻¹(σ)`` for each reading σ.

    Raises
    ------
    ParameterError
        When the task has more than ``MAX_STATES`` states.

    Examples
    --------
    >>> import jostle.tasks
    >>> ks = KnowledgeSpace(jostle.tasks.three_state())
    >>> K = ks.from_names(["s1", "s2"])
    >>> ks.names(ks.forward(K, 0))  # A1 takes s1 to G and s2 to {s1, s2}
    [('s1', 's2', 'G')]
    """

    task: Task
    n_states: int = field(init=False)
    n_actions: int = field(init=False)
    n_readings: int = field(init=False)
    n_words: int = field(init=False)
    goal_bits: np.ndarray = field(init=False, repr=False)
    start_bits: np.ndarray = field(init=False, repr=False)
    applicable_bits: np.ndarray = field(init=False, repr=False)
    reading_bits: np.ndarray = field(init=False, repr=False)
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        task = self.task
        m = task.model
        n = m.n_states
        if n > MAX_STATES:
            raise ParameterError(
                f"task {task.name!r} has {n} states; bitset knowledge states are built for at "
                f"most {MAX_STATES}")
        set_ = object.__setattr__
        nw = n_words_for(n)
        set_(self, "n_states", n)
        set_(self, "n_actions", m.n_actions)
        sensor = task.sensor
        if sensor is None:  # pragma: no cover - Task always sets a sensor
            raise ModelValidationError(f"task {task.name!r} has no sensor")
        set_(self, "n_readings", len(sensor.readings))
        set_(self, "n_words", nw)
        goal = np.asarray(task.goal, dtype=bool)
        # successor relation F(x, a): support of every row of (x, a); goal states absorbing
        real = (m.pair_action != STAY_ACTION) & ~goal[m.pair_state]
        row_real = real[m.row_pair]
        ent_row = np.repeat(np.arange(m.n_rows), np.diff(m.row_ptr).astype(np.int64))
        keep = row_real[ent_row]
        pe = m.row_pair[ent_row[keep]]
        xs = m.pair_state[pe]
        acts = m.pair_action[pe].astype(np.int64)
        ys = m.succ[keep].astype(np.int64)
        g_idx = np.flatnonzero(goal)
        na = m.n_actions
        xs = np.concatenate([xs, np.repeat(g_idx, na)])
        acts = np.concatenate([acts, np.tile(np.arange(na), len(g_idx))])
        ys = np.concatenate([ys, np.repeat(g_idx, na)])
        succ_bits = np.zeros((na, n, nw), dtype=WORD)
        np.bitwise_or.at(succ_bits, (acts, xs, ys // 64),
                         np.left_shift(np.uint64(1), (ys % 64).astype(np.uint64)))
        # byte lookup tables: table[a, j, v] = OR of succ_bits[a, 8j + b] over bits b of v
        n_bytes = (n + 7) // 8
        table = np.zeros((na, n_bytes, 256, nw), dtype=WORD)
        v = np.arange(256)
        for b in range(8):  # loop over the 8 bit positions of a byte, not over states
            x = np.arange(n_bytes) * 8 + b
            ok = x < n
            has = ((v >> b) & 1).astype(bool)
            contrib = np.zeros((na, n_bytes, nw), dtype=WORD)
            contrib[:, ok] = succ_bits[:, x[ok]]
            table[:, :, has] |= contrib[:, :, None, :]
        set_(self, "_table", table)
        # applicability: a applies at x (goal states: every action)
        app = np.zeros((na, n), dtype=bool)
        app[m.pair_action[real].astype(np.int64), m.pair_state[real]] = True
        app[:, goal] = True
        set_(self, "applicable_bits", self.pack(app))
        sup = sp.csr_array(sensor.support)
        rb = np.zeros((len(sensor.readings), n), dtype=bool)
        coo = sup.tocoo()
        rb[coo.col, coo.row] = True
        set_(self, "reading_bits", self.pack(rb))
        set_(self, "goal_bits", self.pack(goal[None, :])[0])
        set_(self, "start_bits", self.pack(np.asarray(task.start, bool)[None, :])[0])
        for k in ("goal_bits", "start_bits", "applicable_bits", "reading_bits", "_table"):
            getattr(self, k).setflags(write=False)

    # -- packing ---------------------------------------------------------------------------------
    def pack(self, masks: np.ndarray) -> np.ndarray:
        """Boolean masks of shape (batch, n_states) -> bitsets of shape (batch, n_words)."""
        masks = np.asarray(masks, dtype=bool)
        if masks.ndim != 2 or masks.shape[1] != self.n_states:
            raise ParameterError(
                f"masks have shape {masks.shape}; expected (batch, {self.n_states})")
        pad = self.n_words * 64 - self.n_states
        full = np.pad(masks, ((0, 0), (0, pad)))
        by = np.packbits(full, axis=1, bitorder="little")
        return np.ascontiguousarray(by).view(WORD).reshape(len(masks), self.n_words)

    def unpack(self, K: np.ndarray) -> np.ndarray:
        """Bitsets of shape (batch, n_words) -> boolean masks of shape (batch, n_states)."""
        K = self._check(K)
        by = K.view(np.uint8).reshape(len(K), self.n_words * 8)
        return np.unpackbits(by, axis=1, bitorder="little")[:, :self.n_states].astype(bool)

    def from_names(self, names: Iterable[str]) -> np.ndarray:
        """The knowledge state holding the named states, as a batch of one."""
        mask = np.zeros((1, self.n_states), dtype=bool)
        for s in names:
            mask[0, self.task.state_index(s)] = True
        return self.pack(mask)

    def names(self, K: np.ndarray) -> list[tuple[str, ...]]:
        """State names of each knowledge state of a batch."""
        labels = self.task.state_names
        return [tuple(labels[i] for i in np.flatnonzero(row)) for row in self.unpack(K)]

    def _check(self, K: np.ndarray) -> np.ndarray:
        K = np.ascontiguousarray(K, dtype=WORD)
        if K.ndim != 2 or K.shape[1] != self.n_words:
            raise ParameterError(
                f"knowledge batch has shape {K.shape}; expected (batch, {self.n_words})")
        return K

    # -- set operations --------------------------------------------------------------------------
    def forward(self, K: np.ndarray, action: int) -> np.ndarray:
        """Forward projection ``FP_a(K) = ∪_{x ∈ K} F(x, a)`` of a batch (thesis §3.2.5).

        Parameters
        ----------
        K : ndarray of uint64, shape (batch, n_words)
        action : int
            Action id.

        Returns
        -------
        ndarray of uint64, shape (batch, n_words)
            Meaningful where the action is applicable (see :meth:`applicable`); states of K where
            it does not apply contribute nothing.
        """
        K = self._check(K)
        if not 0 <= int(action) < self.n_actions:
            raise ParameterError(f"action={action!r}; expected an id in 0..{self.n_actions - 1}")
        tab = self._table[int(action)]
        by = K.view(np.uint8).reshape(len(K), self.n_words * 8)
        out = np.zeros_like(K)
        for j in range(tab.shape[0]):  # loop over byte positions (n_states / 8), not the batch
            out |= tab[j, by[:, j]]
        return out

    def applicable(self, K: np.ndarray, action: int) -> np.ndarray:
        """Whether ``action`` applies at every state of each K (bool, shape (batch,))."""
        K = self._check(K)
        return ~((K & ~self.applicable_bits[int(action)]).any(axis=1))

    def sense(self, K: np.ndarray, reading: int) -> np.ndarray:
        """The sensing update ``K ∩ Ξ⁻¹(σ)`` of a batch (thesis §3.2.5)."""
        K = self._check(K)
        if not 0 <= int(reading) < self.n_readings:
            raise ParameterError(f"reading={reading!r}; expected an id in 0..{self.n_readings - 1}")
        return K & self.reading_bits[int(reading)]

    def possible_readings(self, K: np.ndarray) -> np.ndarray:
        """Which readings some state of K can give (bool, shape (batch, n_readings))."""
        K = self._check(K)
        return (K[:, None, :] & self.reading_bits[None, :, :]).any(axis=2)

    def is_empty(self, K: np.ndarray) -> np.ndarray:
        """Inconsistent (empty) knowledge states of a batch (bool, shape (batch,))."""
        return np.asarray(~self._check(K).any(axis=1))

    def in_goal(self, K: np.ndarray) -> np.ndarray:
        """Whether K ⊆ G: the robot knows it is in the goal (bool, shape (batch,))."""
        K = self._check(K)
        return ~((K & ~self.goal_bits).any(axis=1))

    def count(self, K: np.ndarray) -> np.ndarray:
        """Number of states in each knowledge state (int64, shape (batch,))."""
        K = self._check(K)
        return np.bitwise_count(K).sum(axis=1).astype(np.int64)

    def subset(self, K: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Whether K ⊆ L, elementwise over two batches (or one broadcast)."""
        return ~((self._check(K) & ~self._check(L)).any(axis=1))

    # -- beliefs ---------------------------------------------------------------------------------
    @cached_property
    def _transition(self) -> list[sp.csr_array]:
        m = self.task.model
        goal = np.asarray(self.task.goal, bool)
        rows_per_pair = np.diff(m.pair_ptr)
        out: list[sp.csr_array] = []
        for a in range(self.n_actions):  # loop over actions, not states
            sel = (m.pair_action == a) & ~goal[m.pair_state]
            if (rows_per_pair[sel] > 1).any():
                p = int(np.flatnonzero(sel & (rows_per_pair > 1))[0])
                raise ParameterError(
                    f"action {m.action_label(a)!r} has adversary choices at state "
                    f"{m.state_label(int(m.pair_state[p]))!r}: a belief (probabilistic knowledge "
                    "state) needs one distribution per (state, action)")
            pairs = np.flatnonzero(sel)
            r = m.pair_ptr[pairs]
            lo, hi = m.row_ptr[r].astype(np.int64), m.row_ptr[r + 1].astype(np.int64)
            cnt = hi - lo
            ent = np.repeat(lo - np.concatenate([[0], np.cumsum(cnt)[:-1]]), cnt) + np.arange(
                int(cnt.sum()))
            rows = np.repeat(m.pair_state[pairs], cnt)
            g = np.flatnonzero(goal)
            T = sp.csr_array((np.concatenate([m.prob[ent], np.ones(len(g))]),
                              (np.concatenate([rows, g]),
                               np.concatenate([m.succ[ent].astype(np.int64), g]))),
                             shape=(self.n_states, self.n_states))
            out.append(T)
        return out

    def belief_forward(self, b: np.ndarray, action: int) -> np.ndarray:
        """Forward projection of beliefs: ``b'(x') = Σ_x P(x' | x, a) b(x)`` (thesis §3.2.6).

        Parameters
        ----------
        b : ndarray of float64, shape (batch, n_states)
            Probability vectors.
        action : int

        Raises
        ------
        ParameterError
            When the action has adversary choices (a belief is then not defined), or when some
            belief puts mass on a state where the action does not apply.
        """
        b = np.asarray(b, dtype=np.float64)
        if b.ndim != 2 or b.shape[1] != self.n_states:
            raise ParameterError(f"beliefs have shape {b.shape}; expected (batch, {self.n_states})")
        T = self._transition[int(action)]
        out = np.asarray((sp.csr_array(T.T) @ b.T).T)
        lost = np.abs(out.sum(axis=1) - b.sum(axis=1)) > 1e-9
        if lost.any():
            k = int(np.flatnonzero(lost)[0])
            raise ParameterError(
                f"belief {k} puts mass on states where action "
                f"{self.task.model.action_label(int(action))!r} does not apply")
        return out

    @cached_property
    def _likelihood(self) -> np.ndarray:
        sensor = self.task.sensor
        assert sensor is not None
        per_state = np.diff(sensor.state_ptr)
        if (per_state > 1).any():
            s = int(np.flatnonzero(per_state > 1)[0])
            raise ParameterError(
                f"the sensor has adversary choices at state {self.task.state_names[s]!r}: a "
                "belief update needs one reading distribution per state")
        lik = np.asarray(sensor.matrix.toarray())  # (n_states, n_readings)
        return lik

    def belief_update(self, b: np.ndarray, reading: int) -> tuple[np.ndarray, np.ndarray]:
        """The Bayes update ``b⁺(x) ∝ p(σ | x) b(x)`` (thesis §3.2.6).

        Returns
        -------
        posterior : ndarray, shape (batch, n_states)
            NaN rows where the reading is impossible (an inconsistent belief).
        p_reading : ndarray, shape (batch,)
            Probability of the reading under each prior belief.
        """
        b = np.asarray(b, dtype=np.float64)
        if b.ndim != 2 or b.shape[1] != self.n_states:
            raise ParameterError(f"beliefs have shape {b.shape}; expected (batch, {self.n_states})")
        w = b * self._likelihood[:, int(reading)][None, :]
        z = w.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            post = np.where(z[:, None] > 0, w / z[:, None], np.nan)
        return post, z

    def __repr__(self) -> str:
        try:
            return (f"KnowledgeSpace(task={self.task.name!r}, n_states={self.n_states}, "
                    f"n_words={self.n_words})")
        except Exception:
            return "KnowledgeSpace(<invalid>)"


class KeyInterner:
    """Assigns consecutive ids to keys (``uint64``, ``int64`` or ``np.void``), vectorised.

    Keys are kept in sorted *levels* of geometrically growing size (a log-structured merge): a
    lookup is one ``searchsorted`` per level (O(log N) levels), an insertion merges levels only
    when the newest is at least as large as the one below, so interning N keys in any number of
    batches costs O(N log^2 N) and never a Python loop per key.

    Examples
    --------
    >>> it = KeyInterner()
    >>> it.intern(np.array([5, 3, 5], dtype=np.uint64)).tolist(), len(it)
    ([0, 1, 0], 2)
    >>> it.intern(np.array([3, 9], dtype=np.uint64)).tolist(), len(it)
    ([1, 2], 3)
    """

    def __init__(self) -> None:
        self._levels: list[tuple[np.ndarray, np.ndarray]] = []  # (sorted keys, their ids)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Ids of ``keys`` (-1 where unknown)."""
        out = np.full(len(keys), -1, dtype=np.int64)
        for lk, li in self._levels:
            pos = np.searchsorted(lk, keys)
            pos = np.minimum(pos, len(lk) - 1)
            hit = lk[pos] == keys
            out = np.where(hit, li[pos], out)
        return out

    def intern(self, keys: np.ndarray) -> np.ndarray:
        """Ids of ``keys``, giving new keys the next ids in order of first occurrence."""
        keys = np.asarray(keys)
        if len(keys) == 0:
            return np.zeros(0, dtype=np.int64)
        ids = self.lookup(keys)
        new = ids < 0
        if new.any():
            nk = keys[new]
            uk, first, inv = np.unique(nk, return_index=True, return_inverse=True)
            # ids in order of first occurrence
            order = np.argsort(first, kind="stable")
            rank = np.empty(len(uk), dtype=np.int64)
            rank[order] = np.arange(len(uk))
            uid = self._n + rank
            ids[new] = uid[inv.ravel()]
            self._n += len(uk)
            self._levels.append((uk, uid))
            while len(self._levels) > 1 and len(self._levels[-1][0]) >= len(self._levels[-2][0]):
                (k2, i2), (k1, i1) = self._levels.pop(), self._levels.pop()
                k = np.concatenate([k1, k2])
                i = np.concatenate([i1, i2])
                srt = np.argsort(k, kind="stable")
                self._levels.append((k[srt], i[srt]))
        return ids
