"""Qualitative sets of interval models (entry module: :mod:`jostle.analysis.interval`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg

from jostle._segments import ranges
from jostle.analysis._interval_model import (
    IntervalModel,
    _adjacency,
    _kernels_module,
    _pair_of_row,
    _reach_back,
    _rows_to_pairs_any,
    _sc_all,
    _sc_to_states_any,
    _support_induced,
)
from jostle.analysis.qualitative import qualitative
from jostle.model.ambiguity import IntervalSet, L1BallSet

__all__ = ["IntervalQualitative", "interval_qualitative"]


# -- qualitative ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class IntervalQualitative:
    """Qualitative reachability sets of an interval model (masks over states).

    Attributes
    ----------
    possible : ndarray of bool
        Pmax > 0 (some adversary reaches the goal with positive probability).
    trap : ndarray of bool
        Pmax = 0.
    avoidable : ndarray of bool
        Pmin = 0: some adversary keeps the robot out of the goal with probability 1.
    almost_sure : ndarray of bool
        Pmin = 1: every adversary leads to the goal with probability 1 (worst case finite).
    almost_sure_some : ndarray of bool
        Pmax = 1: some adversary does (best case finite).
    """

    possible: np.ndarray
    trap: np.ndarray
    avoidable: np.ndarray
    almost_sure: np.ndarray
    almost_sure_some: np.ndarray

    def to_dict(self, names: tuple[str, ...]) -> dict[str, list[str]]:
        """State names in each set."""
        return {k: [names[i] for i in np.flatnonzero(getattr(self, k))]
                for k in ("possible", "trap", "avoidable", "almost_sure", "almost_sure_some")}


class _Graph:
    """Edge arrays of an interval model's state graph, one edge per set entry: the state of the
    entry's row -> its successor."""

    def __init__(self, im: IntervalModel) -> None:
        ind, m, a = im.induced, im.induced.model, im.ambiguity
        self.n = im.n_states
        self.row_of = a.row_of
        self.row_pair = m.row_pair
        self.row_state = m.pair_state[m.row_pair]
        self.src = self.row_state[a.row_of]
        self.dst = a.succ
        self._W = W = ind.W
        # entries of rows of pairs that some sensor choice executes (the strategy's support)
        executed = self.pairs_executed(np.ones(W.shape[0], dtype=bool))
        self.live = executed[self.row_pair][self.row_of]

    @cached_property
    def wpos(self) -> sp.csr_array:
        """Sensor choice -> executed pair (weight 1 on every stored entry)."""
        W = self._W
        return sp.csr_array((np.ones_like(W.data), W.indices, W.indptr), shape=W.shape)

    @cached_property
    def wposT(self) -> sp.csr_array:
        """Pair -> sensor choices executing it."""
        return sp.csr_array(self.wpos.T)

    def pairs_executed(self, sc_ok: np.ndarray) -> np.ndarray:
        """Pairs executed with positive weight by some allowed sensor choice."""
        W = self._W
        out = np.zeros(W.shape[1], dtype=bool)
        out[W.indices[np.repeat(np.asarray(sc_ok, dtype=bool), np.diff(W.indptr))]] = True
        return out

    def reach(self, edge_ok: np.ndarray, target: np.ndarray, blocked: np.ndarray) -> np.ndarray:
        """States with a path of allowed edges to ``target`` whose states before the end avoid
        ``blocked`` (a blocked state has no outgoing edge); targets included."""
        return np.isfinite(self._bfs(edge_ok & ~blocked[self.src], target))

    def distance(self, edge_ok: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Breadth-first distance to ``target`` along allowed edges out of non-target states."""
        return self._bfs(edge_ok & ~target[self.src], target)

    def _bfs(self, edge_ok: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Breadth-first distance to ``target`` along the allowed live edges (``inf`` where no
        path): compiled (:func:`jostle.analysis._kernels_interval.reverse_bfs`), or by
        ``scipy.sparse.csgraph`` from a super-source joined to the targets."""
        n = self.n
        keep = edge_ok & self.live
        ki = _kernels_module(len(self.src))
        if ki is not None:
            return ki.reverse_bfs(n, self.src, self.dst, keep, target)
        ts = np.flatnonzero(target)
        G = sp.csr_array((np.ones(int(keep.sum()) + len(ts)),
                          (np.concatenate([self.dst[keep], np.full(len(ts), n)]),
                           np.concatenate([self.src[keep], ts]))), shape=(n + 1, n + 1))
        d: np.ndarray = csg.shortest_path(G, method="D", directed=True, unweighted=True,
                                          indices=n)[:n] - 1.0
        d[target] = 0.0
        return d


def _avoidable_fixpoint(im: IntervalModel) -> np.ndarray:
    """Greatest fixpoint Z: states where the adversary can keep all mass on Z forever (the
    reference iteration, one full pass per round)."""
    goal = im.goal
    Z = ~goal
    while True:
        row_ok = im.ambiguity.feasible_within(Z)
        pair_ok = _rows_to_pairs_any(im, row_ok)
        st_ok = _sc_to_states_any(im, _sc_all(im, pair_ok)) & Z
        if (st_ok == Z).all():
            return Z
        Z = st_ok


def _rows_forced(aset: IntervalSet | L1BallSet, in_x: np.ndarray, ptr: np.ndarray,
                 sel: np.ndarray | None = None, rows: np.ndarray | None = None) -> np.ndarray:
    """Per row: no member of the set puts all its mass off ``in_x`` (entries marked in X).

    The negation of ``feasible_within`` with the same arithmetic, on the entries ``sel`` of the
    rows ``rows`` (default all) grouped by ``ptr`` (segments of ``sel``).
    """
    e = slice(None) if sel is None else sel
    if isinstance(aset, IntervalSet):
        out_l = np.add.reduceat(np.where(in_x, aset.lower[e], 0.0), ptr[:-1])
        in_u = np.add.reduceat(np.where(in_x, 0.0, aset.upper[e]), ptr[:-1])
        return ~((out_l <= 0.0) & (in_u >= 1.0 - aset.atol))
    out_c = np.add.reduceat(np.where(in_x, aset.center_prob[e], 0.0), ptr[:-1])
    n_in = np.add.reduceat((~in_x).astype(np.float64), ptr[:-1])
    rad = aset.radius if rows is None else aset.radius[rows]
    return ~((out_c <= rad / 2.0 + aset.atol) & (n_in > 0))


def _forced_layered(im: IntervalModel, g: _Graph) -> np.ndarray:
    """Least fixpoint X (the complement of Pmin = 0), one vectorised frontier per layer."""
    ind, m, a = im.induced, im.induced.model, im.ambiguity
    n = im.n_states
    order = np.argsort(a.succ, kind="stable")
    tptr = np.concatenate([[0], np.cumsum(np.bincount(a.succ, minlength=n))])
    row_of = a.row_of
    pair_of = _pair_of_row(m)
    pair_need = np.diff(m.pair_ptr)
    pair_cnt = np.zeros(m.n_pairs, dtype=np.int64)
    row_done = np.zeros(m.n_rows, dtype=bool)
    wT = g.wposT
    sc_done = np.zeros(len(ind.sc_state), dtype=bool)
    st_need = np.diff(ind.sc_ptr)
    st_cnt = np.zeros(n, dtype=np.int64)
    X = im.goal.copy()
    frontier = np.flatnonzero(X)
    while len(frontier):
        _, ent = ranges(tptr[frontier], tptr[frontier + 1])
        rows = np.unique(row_of[order[ent]])
        rows = rows[~row_done[rows]]
        if len(rows) == 0:
            break
        _, sel = ranges(a.row_ptr[rows], a.row_ptr[rows + 1])
        seg = np.concatenate([[0], np.cumsum(np.diff(a.row_ptr)[rows])])
        hold = rows[_rows_forced(a, X[a.succ[sel]], seg, sel, rows)]
        row_done[hold] = True
        pp, c = np.unique(pair_of[hold], return_counts=True)
        before = pair_cnt[pp]
        pair_cnt[pp] += c
        new_pairs = pp[(before < pair_need[pp]) & (before + c >= pair_need[pp])]
        _, scpos = ranges(wT.indptr[new_pairs], wT.indptr[new_pairs + 1])
        scs = np.unique(wT.indices[scpos])
        scs = scs[~sc_done[scs]]
        sc_done[scs] = True
        st, c = np.unique(ind.sc_state[scs], return_counts=True)
        before = st_cnt[st]
        st_cnt[st] += c
        new = st[(before < st_need[st]) & (before + c >= st_need[st]) & ~X[st]]
        X[new] = True
        frontier = new
    return X


def _avoidable(im: IntervalModel, g: _Graph, may: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pmin = 0: the complement of the least fixpoint X of "every adversary reaches X with
    positive probability" (X grows from the goal); and the breadth-first distance to the goal
    through possible entries (``inf`` off Pmax > 0).

    Guess and verify first (as :mod:`jostle.analysis.qualitative` does): the states reaching
    the goal through possible entries, ranked by breadth-first distance, are a superset of X;
    when each of them meets the conditions through successors of strictly smaller rank, the
    guess is X (induction on the rank).  Otherwise the layered attractor.
    """
    ind, m, a = im.induced, im.induced.model, im.ambiguity
    goal = im.goal
    d = g.distance(may, goal)
    guess = np.isfinite(d)
    in_x = d[a.succ] < d[g.row_state][a.row_of]
    hold = _rows_forced(a, in_x, a.row_ptr)
    pair_hold = np.logical_and.reduceat(hold, m.pair_ptr[:-1])
    sc_hold = np.asarray(g.wpos @ pair_hold.astype(np.float64)) > 0
    st_hold = np.logical_and.reduceat(sc_hold, ind.sc_ptr[:-1])
    need = guess & ~goal
    if st_hold[need].all():
        return ~guess, d
    return ~_forced_layered(im, g), d


def _almost_sure_some(im: IntervalModel, g: _Graph) -> np.ndarray:
    """Pmax = 1: the nested fixpoint of Prob1E with rows kept inside the current set."""
    goal = im.goal
    U = np.ones(im.n_states, dtype=bool)
    while True:
        row_ok = im.ambiguity.feasible_within(U)
        pair_ok = _rows_to_pairs_any(im, row_ok)
        sc_ok = _sc_all(im, pair_ok)
        pair_allowed = g.pairs_executed(sc_ok)
        ok = im.ambiguity.possible_within(U) & (row_ok & pair_allowed[g.row_pair])[g.row_of]
        R = (g.reach(ok, goal, goal) & U) | goal
        if (R == U).all():
            return U
        U = R


def _almost_sure_some_reference(im: IntervalModel) -> np.ndarray:
    """Pmax = 1: the nested fixpoint of Prob1E with rows kept inside the current set."""
    goal = im.goal
    U = np.ones(im.n_states, dtype=bool)
    while True:
        row_ok = im.ambiguity.feasible_within(U)
        pair_ok = _rows_to_pairs_any(im, row_ok)
        sc_ok = _sc_all(im, pair_ok)
        adj = _adjacency(im, im.ambiguity.possible_within(U), sc_ok=sc_ok, row_ok=row_ok)
        R = _reach_back(adj, goal, goal) & U
        R |= goal
        if (R == U).all():
            return U
        U = R


def interval_qualitative(im: IntervalModel) -> IntervalQualitative:
    """Qualitative reachability sets of an interval model.

    Parameters
    ----------
    im : IntervalModel

    Returns
    -------
    IntervalQualitative

    Notes
    -----
    The sets depend on which *supports* the adversary can realise, so each fixpoint asks the
    sets directly: a row has a member on a state set ``S`` iff ``l_i = 0`` off ``S`` and
    ``sum_S u_i >= 1`` (intervals), or the centre's mass off ``S`` is at most ``r/2`` (L1 ball);
    an entry is *possible* when some member gives it positive mass.  Pmax > 0: a path to the
    goal through possible entries.  Pmin = 0: the complement of the least fixpoint of "every
    adversary reaches it with positive probability" (guess and verify, else layered).  Pmin = 1:
    the complement of the states reaching the Pmin = 0 set with positive probability before
    the goal, as in PRISM's Prob1A.  Pmax = 1: de Alfaro's Prob1E nested fixpoint, rows kept
    inside the current set.  Every search is a compiled breadth-first search
    (``scipy.sparse.csgraph``) on edge arrays, never a Python loop over states.
    """
    g = _Graph(im)
    goal = im.goal
    may = im.ambiguity.possible_within(np.ones(im.n_states, dtype=bool))
    possible = g.reach(may, goal, goal) | goal
    Z, _ = _avoidable(im, g, may)
    almost = ~g.reach(may, Z, goal)
    some = _almost_sure_some(im, g)
    return IntervalQualitative(possible=possible, trap=~possible, avoidable=Z, almost_sure=almost,
                               almost_sure_some=some)


def _finite_set(im: IntervalModel, *, worst: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """The one set an expected-steps query needs, as :func:`interval_qualitative` computes it:
    Pmin = 1 for the worst case (with the breadth-first distance to the goal), Pmax = 1 for
    the best case (no distance: None)."""
    g = _Graph(im)
    if not worst:
        return _almost_sure_some(im, g), None
    may = im.ambiguity.possible_within(np.ones(im.n_states, dtype=bool))
    Z, d = _avoidable(im, g, may)
    return ~g.reach(may, Z, im.goal), d


def _qualitative_reference(im: IntervalModel) -> IntervalQualitative:
    """The sets by plain fixpoint iteration (one full pass per round): the tests' reference."""
    sup = _support_induced(im)
    possible = np.asarray(qualitative(sup).possible, dtype=bool) | im.goal
    Z = _avoidable_fixpoint(im)
    adj = _adjacency(im, im.ambiguity.possible_within(np.ones(im.n_states, dtype=bool)))
    bad = _reach_back(adj, Z, im.goal)
    almost = ~bad
    some = _almost_sure_some_reference(im)
    return IntervalQualitative(possible=possible, trap=~possible, avoidable=Z, almost_sure=almost,
                               almost_sure_some=some)
