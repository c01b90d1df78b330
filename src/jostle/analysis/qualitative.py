"""Qualitative reachability on an induced model: graph fixpoints, no numbers (design §1.6).

The Prob0/Prob1 precomputations of PRISM and Storm, adapted to jostle's levels (sensor choice
[adversary] -> pairs [robot's coins] -> rows [adversary] -> next states [chance]):

* ``sure``: every run reaches the goal (all choices, all coin outcomes, all successors), i.e.
  reached within a bounded number of steps whatever happens;
* ``almost_sure``: probability 1 against every adversary (Pmin = 1);
* ``positive``: positive probability against every adversary (Pmin > 0);
* ``possible``: positive probability for some adversary (Pmax > 0);
* ``almost_sure_some``: probability 1 for some adversary (Pmax = 1), where the best-case
  expected time is finite;
* ``trap``: never (Pmax = 0).

All sets are computed by one vectorised layered attractor (counters per level, frontier by
frontier), linear in the model size.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from jostle.induced import InducedModel

__all__ = ["Qualitative", "qualitative"]


def _gather(indptr: np.ndarray, indices: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate CSR rows ``sel``: (column indices, owning position in ``sel``)."""
    starts = indptr[sel]
    lens = indptr[sel + 1] - starts
    total = int(lens.sum())
    if total == 0:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    owner = np.repeat(np.arange(len(sel)), lens)
    offs = np.arange(total) - np.repeat(np.cumsum(lens) - lens, lens)
    return indices[np.repeat(starts, lens) + offs].astype(np.int64), owner


def _bump(cnt: np.ndarray, need: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Add 1 to ``cnt`` at each of ``idx``; return the indices whose count just reached ``need``."""
    if len(idx) == 0:
        return idx
    u, c = np.unique(idx, return_counts=True)
    before = cnt[u]
    cnt[u] = before + c
    return u[(before < need[u]) & (before + c >= need[u])]


@dataclass
class _Attractor:
    inside: np.ndarray
    rank: np.ndarray
    sc_witness: np.ndarray | None
    pair_witness: np.ndarray | None


def attractor(
    ind: InducedModel,
    target: np.ndarray,
    *,
    row: str,
    pair: str,
    sc: str,
    state: str,
    within: np.ndarray | None = None,
    allowed_rows: np.ndarray | None = None,
    allowed_sc: np.ndarray | None = None,
    witness: bool = False,
) -> _Attractor:
    """Least fixpoint X ⊇ target of the level conditions ("any"/"all" at each level).

    A row holds when any/all of its successors are in X (and it is allowed); a pair when any/all
    of its rows hold; a sensor choice when any/all of the pairs it executes with positive weight
    hold (and it is allowed); a state joins X (if ``within``) when any/all of its sensor choices
    hold.  ``rank`` is the layer at which a state joined (0 for the target, -1 outside).
    """
    m = ind.model
    n = m.n_states
    row_size = np.diff(m.row_ptr).astype(np.int64)
    pair_size = np.diff(m.pair_ptr).astype(np.int64)
    sc_size = np.diff(ind.W.indptr).astype(np.int64)
    st_size = np.diff(ind.sc_ptr).astype(np.int64)
    big = np.iinfo(np.int64).max
    row_need = row_size if row == "all" else np.ones_like(row_size)
    if allowed_rows is not None:
        row_need = np.where(allowed_rows, row_need, big)
    pair_need = pair_size if pair == "all" else np.ones_like(pair_size)
    sc_need = sc_size if sc == "all" else np.ones_like(sc_size)
    if allowed_sc is not None:
        sc_need = np.where(allowed_sc, sc_need, big)
    st_need = st_size if state == "all" else np.ones_like(st_size)
    row_cnt = np.zeros(m.n_rows, dtype=np.int64)
    pair_cnt = np.zeros(m.n_pairs, dtype=np.int64)
    sc_cnt = np.zeros(len(sc_size), dtype=np.int64)
    st_cnt = np.zeros(n, dtype=np.int64)
    inside = np.asarray(target, dtype=bool).copy()
    ok = np.ones(n, dtype=bool) if within is None else np.asarray(within, dtype=bool)
    rank = np.where(inside, 0, -1).astype(np.int64)
    sc_w = np.full(n, -1, dtype=np.int64) if witness else None
    pair_w = np.full(m.n_pairs, -1, dtype=np.int64) if witness else None
    rT = ind.rowsT
    wT = ind.WT
    row_pair = m.row_pair
    sc_state = ind.sc_state
    frontier = np.flatnonzero(inside)
    layer = 0
    while len(frontier):
        layer += 1
        rows_hit, _ = _gather(rT.indptr, rT.indices, frontier)
        new_rows = _bump(row_cnt, row_need, rows_hit)
        if pair_w is not None and len(new_rows):
            pp = row_pair[new_rows]
            first = pair_w[pp] < 0
            pair_w[pp[first][::-1]] = new_rows[first][::-1]  # earliest row wins
        new_pairs = _bump(pair_cnt, pair_need, row_pair[new_rows])
        scs, _ = _gather(wT.indptr, wT.indices, new_pairs)
        new_sc = _bump(sc_cnt, sc_need, scs)
        cand = sc_state[new_sc]
        new_states = _bump(st_cnt, st_need, cand)
        new_states = new_states[ok[new_states] & ~inside[new_states]]
        if sc_w is not None and len(new_states):
            # witness: a sensor choice of the state that holds now
            holds = new_sc[np.isin(cand, new_states)]
            st = sc_state[holds]
            sc_w[st[::-1]] = holds[::-1]
        inside[new_states] = True
        rank[new_states] = layer
        frontier = new_states
    return _Attractor(inside, rank, sc_w, pair_w)


class Qualitative:
    """Qualitative reachability sets of an induced model (boolean masks over states).

    Each set is computed on first access (and cached), so an analysis that needs only the
    probability-1 set against every adversary does not pay for the others.
    """

    def __init__(self, ind: InducedModel) -> None:
        self._ind = ind

    @cached_property
    def sure(self) -> np.ndarray:
        """Every run reaches the goal (bounded time whatever happens)."""
        return attractor(self._ind, self._ind.goal, row="all", pair="all", sc="all",
                         state="all").inside

    @cached_property
    def positive(self) -> np.ndarray:
        """Pmin > 0: positive probability against every adversary."""
        return attractor(self._ind, self._ind.goal, row="any", pair="all", sc="any",
                         state="all").inside

    @cached_property
    def possible(self) -> np.ndarray:
        """Pmax > 0: positive probability for some adversary."""
        return attractor(self._ind, self._ind.goal, row="any", pair="any", sc="any",
                         state="any").inside

    @cached_property
    def almost_sure(self) -> np.ndarray:
        """Pmin = 1: no adversary reaches a Pmin = 0 state with positive probability."""
        bad = attractor(self._ind, ~self.positive, row="any", pair="any", sc="any",
                        state="any", within=~self._ind.goal).inside
        return ~bad

    @cached_property
    def _prob1e(self) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        # Pmax = 1: greatest fixpoint of "reach the goal while staying safe inside U".
        ind = self._ind
        u = self.possible.copy()
        wpos = ind.W.copy()
        wpos.data[:] = 1.0
        while True:
            safe_row = ~_rows_touching(ind, ~u)
            pair_safe = np.maximum.reduceat(safe_row.astype(np.int8),
                                            ind.model.pair_ptr[:-1]).astype(bool)
            sc_safe = (wpos @ (~pair_safe).astype(np.float64)) == 0
            att = attractor(ind, ind.goal, row="any", pair="any", sc="any", state="any",
                            within=u, allowed_rows=safe_row, allowed_sc=sc_safe, witness=True)
            if np.array_equal(att.inside, u):
                break
            u = att.inside
        assert att.sc_witness is not None and att.pair_witness is not None
        return u, (att.sc_witness, att.pair_witness)

    @property
    def almost_sure_some(self) -> np.ndarray:
        """Pmax = 1: probability 1 for some adversary (best-case expected steps finite)."""
        return self._prob1e[0]

    @property
    def prob1e_witness(self) -> tuple[np.ndarray, np.ndarray]:
        """(sensor choice per state, row per pair) of a proper adversary on the Pmax = 1 set."""
        return self._prob1e[1]

    @property
    def trap(self) -> np.ndarray:
        """States from which the goal is never reached (Pmax = 0)."""
        return ~self.possible

    @cached_property
    def category(self) -> np.ndarray:
        """Per state: "sure", "almost-sure", "positive", "possible" or "never"."""
        out = np.full(len(self.sure), "never", dtype=object)
        out[self.possible] = "possible"
        out[self.positive] = "positive"
        out[self.almost_sure] = "almost-sure"
        out[self.sure] = "sure"
        return out


def _rows_touching(ind: InducedModel, mask: np.ndarray) -> np.ndarray:
    """Boolean per row: some successor lies in ``mask``."""
    return (ind.model.rows @ mask.astype(np.float64)) > 0


def qualitative(ind: InducedModel) -> Qualitative:
    """Compute the qualitative reachability sets of ``ind``.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> t = jostle.tasks.three_state()
    >>> q = qualitative(induce(t, uniform(t)))
    >>> list(q.category)
    ['almost-sure', 'almost-sure', 'sure']
    """
    return Qualitative(ind)
