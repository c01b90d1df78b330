"""SparseModel: the one canonical representation of a task's dynamics.

Rows are grouped twice, as a CSR matrix (design §1.2): the pairs (state, action) of state ``s`` are
``state_ptr[s]:state_ptr[s+1]``; the rows (adversary choices) of pair ``p`` are
``pair_ptr[p]:pair_ptr[p+1]``; the entries of row ``r`` are ``row_ptr[r]:row_ptr[r+1]``, with next
states ``succ`` and probabilities ``prob``.  A row is a distribution over next states.  This holds
every action kind of thesis §2.2.2: deterministic (one row, one entry), probabilistic (one row),
non-deterministic outcome sets (one point-mass row per outcome; the adversary picks), and partial
adversaries (one row per candidate distribution).

States without any applicable action (goal states, dead ends) get one implicit "stay" row, flagged
in ``implicit_stay`` and carrying action id -1, so that every group is non-empty (which keeps
``np.maximum.reduceat`` correct) and a dead end means "never reaches the goal".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle.errors import ModelValidationError

__all__ = ["STAY_ACTION", "SparseModel"]

#: Action id of the implicit stay pair of a state without applicable actions.
STAY_ACTION = -1


def _ro(a: np.ndarray, dtype: Any) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=dtype)
    if out is a:
        out = out.copy()
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class SparseModel:
    """Grouped CSR arrays of a finite model with robot actions and adversary choices.

    Parameters
    ----------
    n_states : int
        Number of states.
    n_actions : int
        Number of (named) actions; ids ``0..n_actions-1``; the implicit stay pair has id -1.
    state_ptr : ndarray of int64, shape (n_states + 1,)
    pair_action : ndarray of int32, shape (n_pairs,)
        Increasing within a state.
    pair_ptr : ndarray of int64, shape (n_pairs + 1,)
    row_ptr : ndarray, shape (n_rows + 1,)
    succ : ndarray of int32 or int64, shape (nnz,)
        Increasing within a row.
    prob : ndarray of float64, shape (nnz,)
        Each in (0, 1]; rows sum to 1 within ``atol`` (then renormalised).
    atol : float
        Tolerance of the row-sum check.

    Raises
    ------
    ModelValidationError
        On any violated invariant, naming the state, action and choice.
    """

    n_states: int
    n_actions: int
    state_ptr: np.ndarray
    pair_action: np.ndarray
    pair_ptr: np.ndarray
    row_ptr: np.ndarray
    succ: np.ndarray
    prob: np.ndarray
    atol: float = 1e-12
    state_names: tuple[str, ...] | None = field(default=None, repr=False)
    action_names: tuple[str, ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        n = int(self.n_states)
        if n < 1:
            raise ModelValidationError(f"n_states={self.n_states}: a model needs at least one state")
        idx = np.int64 if n >= 2**31 or len(self.succ) >= 2**31 else np.int32
        set_ = object.__setattr__
        set_(self, "n_states", n)
        set_(self, "n_actions", int(self.n_actions))
        set_(self, "state_ptr", _ro(self.state_ptr, np.int64))
        set_(self, "pair_action", _ro(self.pair_action, np.int32))
        set_(self, "pair_ptr", _ro(self.pair_ptr, np.int64))
        set_(self, "row_ptr", _ro(self.row_ptr, idx))
        set_(self, "succ", _ro(self.succ, idx))
        prob = np.ascontiguousarray(self.prob, dtype=np.float64)
        self._validate_structure()
        prob = self._validate_rows(prob)
        prob.setflags(write=False)
        set_(self, "prob", prob)

    # -- naming ------------------------------------------------------------------------------
    def state_label(self, s: int) -> str:
        """Name of state ``s`` (its index when the model carries no names)."""
        return self.state_names[s] if self.state_names else str(s)

    def action_label(self, a: int) -> str:
        """Name of action ``a`` ("(stay)" for the implicit stay pair)."""
        if a == STAY_ACTION:
            return "(stay)"
        return self.action_names[a] if self.action_names else str(a)

    def _where(self, row: int) -> str:
        p = int(np.searchsorted(self.pair_ptr, row, side="right") - 1)
        s = int(np.searchsorted(self.state_ptr, p, side="right") - 1)
        c = row - int(self.pair_ptr[p])
        return (f"row (state={self.state_label(s)!r}, "
                f"action={self.action_label(int(self.pair_action[p]))!r}, choice={c})")

    # -- validation --------------------------------------------------------------------------
    def _validate_structure(self) -> None:
        n = self.n_states
        sp_, pa, pp, rp = self.state_ptr, self.pair_action, self.pair_ptr, self.row_ptr
        if sp_.shape != (n + 1,) or sp_[0] != 0:
            raise ModelValidationError(f"state_ptr has shape {sp_.shape}; expected ({n + 1},) from 0")
        n_pairs = int(sp_[-1])
        if pa.shape != (n_pairs,) or pp.shape != (n_pairs + 1,) or pp[0] != 0:
            raise ModelValidationError(
                f"pair arrays inconsistent: {n_pairs} pairs, pair_action {pa.shape}, pair_ptr {pp.shape}")
        n_rows = int(pp[-1])
        if rp.shape != (n_rows + 1,) or rp[0] != 0 or int(rp[-1]) != len(self.succ):
            raise ModelValidationError(
                f"row_ptr has shape {rp.shape} ending at {rp[-1] if len(rp) else None}; "
                f"expected ({n_rows + 1},) ending at nnz={len(self.succ)}")
        if len(self.prob) != len(self.succ):
            raise ModelValidationError(f"prob has {len(self.prob)} entries; succ has {len(self.succ)}")
        for name, ptr in (("state", sp_), ("pair", pp), ("row", rp)):
            sizes = np.diff(ptr)
            if (sizes < 1).any():
                k = int(np.flatnonzero(sizes < 1)[0])
                what = {"state": f"state {self.state_label(k)!r} has no pair",
                        "pair": f"pair {k} has no row",
                        "row": f"{self._where(k)} has no entry"}[name]
                raise ModelValidationError(what + "; every group must be non-empty")
        if len(self.succ) and (self.succ.min() < 0 or self.succ.max() >= n):
            bad = int(np.flatnonzero((self.succ < 0) | (self.succ >= n))[0])
            row = int(np.searchsorted(rp, bad, side="right") - 1)
            raise ModelValidationError(
                f"{self._where(row)} has next state {int(self.succ[bad])}; expected 0..{n - 1}")
        if ((pa < STAY_ACTION) | (pa >= self.n_actions)).any():
            raise ModelValidationError(f"pair_action out of range 0..{self.n_actions - 1}")
        # actions strictly increasing within a state
        if n_pairs > 1:
            same_state = np.repeat(np.arange(n), np.diff(sp_))
            d = np.diff(pa.astype(np.int64))
            bad = (same_state[1:] == same_state[:-1]) & (d <= 0)
            if bad.any():
                k = int(np.flatnonzero(bad)[0]) + 1
                raise ModelValidationError(
                    f"state {self.state_label(int(same_state[k]))!r}: action "
                    f"{self.action_label(int(pa[k]))!r} repeated or out of order")
        # successors strictly increasing within a row (so unique)
        if len(self.succ) > 1:
            row_of = np.repeat(np.arange(n_rows), np.diff(rp))
            d = np.diff(self.succ.astype(np.int64))
            bad = (row_of[1:] == row_of[:-1]) & (d <= 0)
            if bad.any():
                k = int(np.flatnonzero(bad)[0]) + 1
                raise ModelValidationError(
                    f"{self._where(int(row_of[k]))}: next state "
                    f"{self.state_label(int(self.succ[k]))!r} repeated or out of order")

    def _validate_rows(self, prob: np.ndarray) -> np.ndarray:
        if not np.isfinite(prob).all() or (prob <= 0).any() or (prob > 1 + self.atol).any():
            bad = int(np.flatnonzero(~np.isfinite(prob) | (prob <= 0) | (prob > 1 + self.atol))[0])
            row = int(np.searchsorted(self.row_ptr, bad, side="right") - 1)
            raise ModelValidationError(
                f"{self._where(row)} gives next state {self.state_label(int(self.succ[bad]))!r} "
                f"probability {float(prob[bad])!r}; expected a number in (0, 1]")
        sums = np.add.reduceat(prob, self.row_ptr[:-1].astype(np.int64))
        off = np.abs(sums - 1.0) > self.atol
        if off.any():
            r = int(np.flatnonzero(off)[0])
            raise ModelValidationError(
                f"{self._where(r)} sums to {float(sums[r])!r}; expected 1 within atol={self.atol:g}")
        return prob / np.repeat(sums, np.diff(self.row_ptr))

    # -- derived -----------------------------------------------------------------------------
    @property
    def n_pairs(self) -> int:
        """Number of (state, action) pairs, implicit stays included."""
        return int(self.state_ptr[-1])

    @property
    def n_rows(self) -> int:
        """Number of rows (state, action, adversary choice)."""
        return int(self.pair_ptr[-1])

    @property
    def nnz(self) -> int:
        """Number of stored (row, next state) entries."""
        return len(self.succ)

    @cached_property
    def pair_state(self) -> np.ndarray:
        """State of each pair, shape (n_pairs,)."""
        out = np.repeat(np.arange(self.n_states, dtype=np.int64), np.diff(self.state_ptr))
        out.setflags(write=False)
        return out

    @cached_property
    def row_pair(self) -> np.ndarray:
        """Pair of each row, shape (n_rows,)."""
        out = np.repeat(np.arange(self.n_pairs, dtype=np.int64), np.diff(self.pair_ptr))
        out.setflags(write=False)
        return out

    @cached_property
    def implicit_stay(self) -> np.ndarray:
        """Boolean mask of states whose only pair is the implicit stay (no applicable action)."""
        first = self.pair_action[self.state_ptr[:-1]]
        out = first == STAY_ACTION
        out.setflags(write=False)
        return out

    @cached_property
    def rows(self) -> sp.csr_array:
        """The rows as a scipy CSR array of shape (n_rows, n_states) (a zero-copy view)."""
        return sp.csr_array((self.prob, self.succ, self.row_ptr), shape=(self.n_rows, self.n_states))

    def applicable(self, s: int) -> np.ndarray:
        """Action ids applicable in state ``s`` (empty for an implicit stay)."""
        acts = self.pair_action[self.state_ptr[s]:self.state_ptr[s + 1]]
        return acts[acts != STAY_ACTION]

    def pair_index(self, s: int, a: int) -> int:
        """Index of pair (s, a); raises KeyError when ``a`` does not apply in ``s``."""
        lo, hi = int(self.state_ptr[s]), int(self.state_ptr[s + 1])
        k = int(np.searchsorted(self.pair_action[lo:hi], a))
        if k < hi - lo and int(self.pair_action[lo + k]) == a:
            return lo + k
        raise KeyError((s, a))

    def pair_indices(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Pair index of each (s, a), vectorised; -1 where ``a`` does not apply in ``s``.

        Pairs are sorted by state and, within a state, by action (``STAY_ACTION`` = -1 first),
        so the key ``state * (n_actions + 1) + action + 1`` increases along the pairs and one
        ``searchsorted`` finds them all.
        """
        width = self.n_actions + 1
        keys = self.pair_state * width + (self.pair_action.astype(np.int64) + 1)
        q = np.asarray(s).astype(np.int64) * width + (np.asarray(a).astype(np.int64) + 1)
        pos = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
        return np.where(keys[pos] == q, pos, -1)

    def row_entries(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """(next states, probabilities) of row ``r``."""
        lo, hi = int(self.row_ptr[r]), int(self.row_ptr[r + 1])
        return self.succ[lo:hi], self.prob[lo:hi]

    def rows_pooled(self) -> SparseModel:
        """This model with each state's pairs pooled into one: every row of every action becomes
        a row (an adversary choice) of the state's single pair.

        A minimum over the pooled rows is the minimum over actions and rows together: the
        robot's best case, and with one row per action the robot's optimum as a best case
        (:func:`jostle.planning.optimal.plan_min_expected`).  Row ``r`` keeps its index, its
        entries and their bits; the pair of state ``s`` takes the state's first action (the
        implicit stay at a dead end).  Not re-validated: every invariant carries over (each
        state one non-empty pair, rows unchanged).
        """
        out = object.__new__(SparseModel)
        set_ = object.__setattr__
        for name, val in (("n_states", self.n_states), ("n_actions", self.n_actions),
                          ("state_ptr", _ro(np.arange(self.n_states + 1), np.int64)),
                          ("pair_action", _ro(self.pair_action[self.state_ptr[:-1]], np.int32)),
                          ("pair_ptr", _ro(self.pair_ptr[self.state_ptr], np.int64)),
                          ("row_ptr", self.row_ptr), ("succ", self.succ), ("prob", self.prob),
                          ("atol", self.atol), ("state_names", self.state_names),
                          ("action_names", self.action_names)):
            set_(out, name, val)
        if "rows" in self.__dict__:  # the same rows: the same CSR view
            out.__dict__["rows"] = self.__dict__["rows"]
        return out

    def equals(self, other: object) -> bool:
        """Structural equality of two models (same arrays, same sizes)."""
        if not isinstance(other, SparseModel):
            return False
        return (self.n_states == other.n_states and self.n_actions == other.n_actions
                and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in
                        ("state_ptr", "pair_action", "pair_ptr", "row_ptr", "succ"))
                and np.allclose(self.prob, other.prob, rtol=0, atol=1e-15))

    def __repr__(self) -> str:
        try:
            return (f"SparseModel(n_states={self.n_states}, n_actions={self.n_actions}, "
                    f"n_pairs={self.n_pairs}, n_rows={self.n_rows}, nnz={self.nnz})")
        except Exception:  # a repr must never raise
            return "SparseModel(<invalid>)"
