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
frontier), linear in the model size.  Where rows need only *some* successor in the set, a fast
path (ours) first guesses the answer: the states that reach the target in the support graph, ranked
by breadth-first distance (``scipy.sparse.csgraph``, compiled), and then verifies in one vectorised
pass that every guessed state meets the level conditions through successors of strictly smaller
rank.  Verification makes the guess a subset of the least fixpoint (induction on the rank) and the
guess is a superset of it (support-graph reachability is necessary), so a verified guess *is* the
fixpoint; an unverified one falls back to the layered attractor.  Models with long distances to
the goal (the grid family: 2N layers) thus avoid one Python round per layer.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from jostle._segments import ranges
from jostle.analysis import _topo
from jostle.induced import InducedModel

__all__ = ["Qualitative", "first_safe_rows", "qualitative"]


def _gather(indptr: np.ndarray, indices: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate CSR rows ``sel``: (column indices, owning position in ``sel``)."""
    owner, pos = ranges(indptr[sel], indptr[sel + 1])
    return indices[pos].astype(np.int64), owner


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
    ranks: bool = True,
) -> _Attractor:
    """Least fixpoint X ⊇ target of the level conditions ("any"/"all" at each level).

    A row holds when any/all of its successors are in X (and it is allowed); a pair when any/all
    of its rows hold; a sensor choice when any/all of the pairs it executes with positive weight
    hold (and it is allowed); a state joins X (if ``within``) when any/all of its sensor choices
    hold.  ``rank`` ranks X (0 for the target, -1 outside): every state of X meets the conditions
    through states of smaller rank (the layer at which it joined, or, on the fast path, its
    support-graph distance).  With ``ranks`` False the caller reads only the set, and the
    compiled path may compute it from the states that may join rather than from the target
    (:func:`jostle.analysis._kernels_qual._simple_attractor`); the ranks are then not these.
    """
    if _use_kernels(ind):
        return _attractor_compiled(ind, target, row=row, pair=pair, sc=sc, state=state,
                                   within=within, allowed_rows=allowed_rows,
                                   allowed_sc=allowed_sc, ranks=ranks)
    if row == "any" and not witness:
        fast = _attractor_guess(ind, target, pair=pair, sc=sc, state=state, within=within,
                                allowed_rows=allowed_rows, allowed_sc=allowed_sc)
        if fast is not None:
            return fast
    return _attractor_layered(ind, target, row=row, pair=pair, sc=sc, state=state, within=within,
                              allowed_rows=allowed_rows, allowed_sc=allowed_sc, witness=witness)


def first_safe_rows(ind: InducedModel, inside: np.ndarray) -> np.ndarray:
    """Per pair its first row whose successors all lie in ``inside`` (its first row when none
    does): compiled where the kernels run
    (:func:`jostle.analysis._kernels_qual.first_safe_rows`), else a product and
    ``segment_argbest``."""
    if _use_kernels(ind):
        from jostle.analysis import _kernels_qual

        return _kernels_qual.first_safe_rows(ind, inside)
    from jostle.analysis._linalg import segment_argbest

    m = ind.model
    safe = ~((m.rows @ (~np.asarray(inside, dtype=bool)).astype(np.float64)) > 0)
    return segment_argbest(safe.astype(np.float64), m.pair_ptr, maximize=True)[1]


def _use_kernels(ind: InducedModel) -> bool:
    # the module's attribute (imported once, not per call), so that a test's monkeypatched
    # use_kernels holds here too
    return _topo.use_kernels(ind)


def _needs(ind: InducedModel, *, row: str, pair: str, sc: str, state: str,
           allowed_rows: np.ndarray | None, allowed_sc: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Counts each level needs to hold ("all": its size; "any": 1; disallowed: never)."""
    m = ind.model
    big = np.iinfo(np.int64).max
    row_size = np.diff(m.row_ptr).astype(np.int64)
    pair_size = np.diff(m.pair_ptr).astype(np.int64)
    sc_size = np.diff(ind.W.indptr).astype(np.int64)
    st_size = np.diff(ind.sc_ptr).astype(np.int64)
    row_need = row_size if row == "all" else np.ones_like(row_size)
    if allowed_rows is not None:
        row_need = np.where(allowed_rows, row_need, big)
    pair_need = pair_size if pair == "all" else np.ones_like(pair_size)
    sc_need = sc_size if sc == "all" else np.ones_like(sc_size)
    if allowed_sc is not None:
        sc_need = np.where(allowed_sc, sc_need, big)
    st_need = st_size if state == "all" else np.ones_like(st_size)
    return row_need, pair_need, sc_need, st_need


def _attractor_compiled(ind: InducedModel, target: np.ndarray, *, row: str, pair: str, sc: str,
                        state: str, within: np.ndarray | None, allowed_rows: np.ndarray | None,
                        allowed_sc: np.ndarray | None, ranks: bool = True) -> _Attractor:
    """The attractor by the compiled work-list kernel (linear time; breadth-first ranks)."""
    from jostle.analysis import _kernels_qual

    ok = np.ones(ind.n_states, dtype=bool) if within is None else np.asarray(within, dtype=bool)
    tgt = np.asarray(target, dtype=bool)
    if allowed_rows is None and allowed_sc is None:  # the counts made inside the kernel
        inside, rank, sc_w, pair_w = _kernels_qual.attractor_levels(
            ind, tgt, ok, row_all=row == "all", pair_all=pair == "all", sc_all=sc == "all",
            st_all=state == "all", ranks=ranks)
    else:
        needs = _needs(ind, row=row, pair=pair, sc=sc, state=state, allowed_rows=allowed_rows,
                       allowed_sc=allowed_sc)
        inside, rank, sc_w, pair_w = _kernels_qual.attractor(ind, tgt, ok, *needs)
    return _Attractor(inside, rank, sc_w, pair_w)


def _attractor_guess(ind: InducedModel, target: np.ndarray, *, pair: str, sc: str, state: str,
                     within: np.ndarray | None, allowed_rows: np.ndarray | None,
                     allowed_sc: np.ndarray | None) -> _Attractor | None:
    """Guess-and-verify attractor for ``row="any"`` (module docstring); None when unverified."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import shortest_path

    m = ind.model
    n = m.n_states
    tgt = np.asarray(target, dtype=bool)
    ok = np.ones(n, dtype=bool) if within is None else np.asarray(within, dtype=bool)
    W = ind.W
    wpos = sp.csr_array(((W.data > 0).astype(np.float64), W.indices, W.indptr), shape=W.shape)
    sc_allowed = np.ones(W.shape[0], dtype=bool) if allowed_sc is None else np.asarray(allowed_sc, bool)
    pair_used = (wpos.T @ sc_allowed.astype(np.float64)) > 0
    R = m.rows
    row_live = pair_used[m.row_pair]
    if allowed_rows is not None:
        row_live &= np.asarray(allowed_rows, dtype=bool)
    row_state = m.pair_state[m.row_pair]
    live_state = ok & ~tgt
    row_live &= live_state[row_state]
    # reversed support graph y -> x (x may join through a live row with successor y), plus a
    # super-source n -> every target state
    lens = np.diff(R.indptr)
    src = np.repeat(row_state, lens)
    keep = np.repeat(row_live, lens) & (R.data > 0)
    dst = R.indices.astype(np.int64)
    ts = np.flatnonzero(tgt)
    G = sp.csr_array((np.ones(int(keep.sum()) + len(ts)),
                      (np.concatenate([dst[keep], np.full(len(ts), n)]),
                       np.concatenate([src[keep], ts]))), shape=(n + 1, n + 1))
    d = shortest_path(G, method="D", directed=True, unweighted=True, indices=n)[:n] - 1.0
    d[tgt] = 0.0
    guess = np.isfinite(d)
    # verify: each guessed non-target state meets the conditions with lower-ranked successors
    succ_rank = np.append(d, np.inf)[dst]
    has = np.flatnonzero(lens)
    row_min = np.full(m.n_rows, np.inf)
    if len(has):
        row_min[has] = np.minimum.reduceat(succ_rank, R.indptr[has])
    row_ok = (row_min < d[row_state]) & (np.ones(m.n_rows, bool) if allowed_rows is None
                                         else np.asarray(allowed_rows, bool))
    red = np.logical_and if pair == "all" else np.logical_or
    pair_ok = red.reduceat(row_ok, m.pair_ptr[:-1]) if m.n_pairs else np.zeros(0, bool)
    bad_pair = (~pair_ok).astype(np.float64)
    if sc == "all":
        sc_ok = (wpos @ bad_pair) == 0
    else:
        sc_ok = (wpos @ pair_ok.astype(np.float64)) > 0
    sc_ok &= sc_allowed
    st_red = np.logical_and if state == "all" else np.logical_or
    st_ok = st_red.reduceat(sc_ok, ind.sc_ptr[:-1]) if len(sc_ok) else np.zeros(n, bool)
    st_ok &= np.diff(ind.sc_ptr) > 0
    need = guess & ~tgt
    if not (st_ok[need] & ok[need]).all():
        return None
    rank = np.where(guess, d, -1).astype(np.int64)
    return _Attractor(guess, rank, None, None)


def _attractor_layered(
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
    """The layered attractor (counters per level, one frontier per layer)."""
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


#: fixpoint rounds of the Pmax = 1 set before it is computed by :mod:`jostle.analysis._prob1e`
#: (most models need one to three rounds, and there the rounds are cheaper: 0.1 s against
#: 0.5 s for the end components of a 10^5-state corridor, measured)
_PROB1E_ROUNDS = 4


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
    def _positive(self) -> _Attractor:
        return attractor(self._ind, self._ind.goal, row="any", pair="all", sc="any",
                         state="all")

    @property
    def positive(self) -> np.ndarray:
        """Pmin > 0: positive probability against every adversary."""
        return self._positive.inside

    @property
    def forced_distance(self) -> np.ndarray:
        """Per state, the fewest steps in which every adversary leaves the goal a positive
        probability (0 on the goal, -1 where some adversary avoids it): the ranks of the
        Pmin > 0 attractor."""
        return self._positive.rank

    @cached_property
    def _possible(self) -> _Attractor:
        return attractor(self._ind, self._ind.goal, row="any", pair="any", sc="any",
                         state="any")

    @property
    def possible(self) -> np.ndarray:
        """Pmax > 0: positive probability for some adversary."""
        return self._possible.inside

    @property
    def possible_distance(self) -> np.ndarray:
        """Per state, the fewest steps to the goal in the support graph (0 on the goal, -1
        where the goal cannot be reached): the ranks of the Pmax > 0 attractor, breadth-first
        on every path (the layered attractor, the guess-and-verify support-graph distance and
        the compiled work list all rank this way)."""
        return self._possible.rank

    @cached_property
    def almost_sure(self) -> np.ndarray:
        """Pmin = 1: no adversary reaches a Pmin = 0 state with positive probability."""
        bad = attractor(self._ind, ~self.positive, row="any", pair="any", sc="any",
                        state="any", within=~self._ind.goal, ranks=False).inside
        return ~bad

    @cached_property
    def _prob1e(self) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray],
                               tuple[np.ndarray, np.ndarray], np.ndarray | None]:
        # Pmax = 1: the greatest fixpoint of "reach the goal while staying safe inside U"
        # (de Alfaro's Prob1E; Baier & Katoen, Principles of Model Checking, alg. 45), each
        # round accelerated by a cascade (ours): the states that cannot avoid leaving U with
        # positive probability (an attractor of the complement, row "any", pair "all", sensor
        # choice "any", state "all") have Pmax < 1 and leave U at once, so a chain whose far end
        # is a trap loses all its states in one round instead of one state per round (issue 11:
        # 1.3/5/20/80 s for 175/350/700/1400 states before).  Both attractors take the
        # guess-and-verify fast path; the witness comes from the final ranks.
        # The rounds also give the safe rows and sensor choices of the final set (every
        # successor in it; every pair executed has such a row): the best case's allowed
        # choices, returned too so that the analysis does not recompute them.
        ind = self._ind
        if _use_kernels(ind):  # the same rounds and witness in one compiled call
            from jostle.analysis import _kernels_prob1e

            poss = self._possible
            stable, u, wit, safe = _kernels_prob1e.prob1e(ind, poss.inside,
                                                        max_rounds=_PROB1E_ROUNDS - 1,
                                                        rank=poss.rank)
            if not stable:
                from jostle.analysis._prob1e import prob1e_by_components

                stable, u, wit, safe = _kernels_prob1e.prob1e(
                    ind, u & prob1e_by_components(ind), max_rounds=-1)
            assert wit is not None
            return u, (wit[0], wit[1]), safe, wit[2]
        goal = ind.goal
        u = self.possible.copy()
        wpos = ind.W.copy()
        wpos.data[:] = 1.0
        rounds = 0
        while True:
            rounds += 1
            if rounds == _PROB1E_ROUNDS:
                # still shrinking: the set itself by end components and one attractor
                # (near-linear where the rounds peel one state each: a ruin whose states may
                # stay put took 5.4 s at 1 400 states, 38 s at 20 000); the rounds go on from
                # it, verify it (a round leaves the set unchanged) and give the witness
                from jostle.analysis._prob1e import prob1e_by_components

                u &= prob1e_by_components(ind)
            out = attractor(ind, ~u, row="any", pair="all", sc="any", state="all",
                            within=~goal).inside
            u &= ~out
            safe_row = ~_rows_touching(ind, ~u)
            pair_safe = np.maximum.reduceat(safe_row.astype(np.int8),
                                            ind.model.pair_ptr[:-1]).astype(bool)
            sc_safe = (wpos @ (~pair_safe).astype(np.float64)) == 0
            att = attractor(ind, goal, row="any", pair="any", sc="any", state="any",
                            within=u, allowed_rows=safe_row, allowed_sc=sc_safe)
            if np.array_equal(att.inside, u):
                break
            u = att.inside
        return (u, _witness(ind, att.rank, safe_row, sc_safe, wpos), (safe_row, sc_safe),
                None)

    @property
    def almost_sure_some(self) -> np.ndarray:
        """Pmax = 1: probability 1 for some adversary (best-case expected steps finite)."""
        return self._prob1e[0]

    @property
    def prob1e_witness(self) -> tuple[np.ndarray, np.ndarray]:
        """(sensor choice per state, row per pair) of a proper adversary on the Pmax = 1 set."""
        return self._prob1e[1]

    @property
    def prob1e_rows(self) -> np.ndarray:
        """Per pair the witness's row where it has one, else its first row staying in the
        Pmax = 1 set (its first row when none does): the rows of the proper adversary of
        :attr:`prob1e_witness` everywhere (compiled with the witness where the kernels run)."""
        got = self._prob1e[3]
        if got is None:
            pw = self.prob1e_witness[1]
            got = np.where(pw >= 0, pw, first_safe_rows(self._ind, self.almost_sure_some))
        return got

    @property
    def prob1e_safe(self) -> tuple[np.ndarray, np.ndarray]:
        """(safe rows, safe sensor choices) of the Pmax = 1 set: the rows whose successors all
        lie in it, and the sensor choices every pair of which (with positive weight) has a
        safe row."""
        return self._prob1e[2]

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


def _witness(ind: InducedModel, rank: np.ndarray, allowed_rows: np.ndarray,
             allowed_sc: np.ndarray, wpos: object) -> tuple[np.ndarray, np.ndarray]:
    """(sensor choice per state, row per pair) moving to a lower rank; -1 where none.

    ``rank`` ranks an attractor of the goal (0 on the goal, -1 outside) so that every ranked
    state meets the conditions through lower-ranked successors.  Per pair: the first allowed row
    with a successor of lower rank than its state; per state: the first allowed sensor choice
    executing such a pair with positive weight.  Under these choices (completed by safe rows
    elsewhere) every state moves to a lower rank with positive probability and never leaves the
    ranked set: a proper adversary.
    """
    from jostle.analysis._linalg import segment_argbest

    m = ind.model
    r = np.where(rank >= 0, rank, np.iinfo(np.int64).max).astype(np.float64)
    R = m.rows
    lens = np.diff(R.indptr)
    row_min = np.full(m.n_rows, np.inf)
    has = np.flatnonzero(lens)
    if len(has):
        row_min[has] = np.minimum.reduceat(r[R.indices], R.indptr[has])
    row_state = m.pair_state[m.row_pair]
    row_ok = allowed_rows & (row_min < r[row_state]) & (rank[row_state] > 0)
    best, first = segment_argbest(row_ok.astype(np.float64), m.pair_ptr, maximize=True)
    pair_w = np.where(best > 0, first, -1)
    sc_ok = allowed_sc & ((wpos @ (best > 0).astype(np.float64)) > 0)  # type: ignore[operator]
    best_sc, first_sc = segment_argbest(sc_ok.astype(np.float64), ind.sc_ptr, maximize=True)
    sc_w = np.where((best_sc > 0) & (rank > 0), first_sc, -1)
    return sc_w, pair_w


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
