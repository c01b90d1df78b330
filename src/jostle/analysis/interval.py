"""Analyses of interval models: an induced model whose rows are sets of distributions (issue 17).

An :class:`IntervalModel` is an :class:`~jostle.induced.InducedModel` (its rows are the nominal
distributions) plus an ambiguity set per row (:mod:`jostle.model.ambiguity`).  The adversary
picks, at every visit, a sensor choice, a row of each executed pair, and any distribution inside
that row's set (interval MDP semantics: the choice may change from visit to visit; memoryless
choices suffice for every quantity here).  Every Bellman step solves the adversary's inner
problem exactly by sorting (the vertex of :meth:`IntervalSet.extreme`, each row's order kept
between steps and re-sorted only where the values change it), never by enumerating vertices.

* :func:`interval_qualitative`: graph fixpoints that ask each row whether its set has a member on
  a given state set, by compiled breadth-first searches on edge arrays (Pmin = 0 guessed from the
  search's ranks and verified, else a layered attractor).
* :func:`interval_expected_steps`: certified worst or best expected robot steps by (modified)
  policy iteration over the adversary's greedy (sorted-vertex) choices, each evaluation a sparse
  linear solve of a plain Markov chain, closed by a certificate from the Bellman residual (Notes).
* :func:`interval_reach_probability`: Pmin by interval iteration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg
import scipy.sparse.linalg as spla

from jostle._segments import ranges
from jostle._validate import check_choice
from jostle.analysis._linalg import factorize
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError, ModelValidationError
from jostle.induced import InducedModel
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.model.sparse import SparseModel

__all__ = [
    "IntervalModel",
    "IntervalQualitative",
    "IntervalReach",
    "IntervalSteps",
    "interval_expected_steps",
    "interval_qualitative",
    "interval_reach_probability",
]


@dataclass(frozen=True, eq=False)
class IntervalModel:
    """An induced model with an ambiguity set per row.

    Parameters
    ----------
    induced : InducedModel
        The layout (states, sensor choices, pairs, rows) and the nominal distributions.
    ambiguity : IntervalSet or L1BallSet
        Rows parallel to ``induced.model``'s rows, over the same states.

    Raises
    ------
    ModelValidationError
        When the ambiguity set has another number of rows or states.
    """

    induced: InducedModel
    ambiguity: IntervalSet | L1BallSet

    def __post_init__(self) -> None:
        m = self.induced.model
        if self.ambiguity.n_rows != m.n_rows:
            raise ModelValidationError(
                f"ambiguity set has {self.ambiguity.n_rows} rows; the induced model has {m.n_rows}")
        if self.ambiguity.n_states != m.n_states:
            raise ModelValidationError(
                f"ambiguity set ranges over {self.ambiguity.n_states} states; the model has "
                f"{m.n_states}")

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.induced.n_states

    @property
    def goal(self) -> np.ndarray:
        """Goal mask."""
        return self.induced.goal

    def __repr__(self) -> str:
        return f"IntervalModel(n_states={self.n_states}, ambiguity={self.ambiguity!r})"


# -- layout helpers ------------------------------------------------------------------------------
def _pair_of_row(m: SparseModel) -> np.ndarray:
    return np.repeat(np.arange(m.n_pairs), np.diff(m.pair_ptr))


def _entries_matrix(im: IntervalModel, probs: np.ndarray, rows: np.ndarray | None = None
                    ) -> sp.csr_array:
    a = im.ambiguity
    A = sp.csr_array((probs, a.succ, a.row_ptr), shape=(a.n_rows, a.n_states))
    return A if rows is None else A[rows]


def _adjacency(im: IntervalModel, entry_ok: np.ndarray, sc_ok: np.ndarray | None = None,
               row_ok: np.ndarray | None = None) -> sp.csr_array:
    """State graph s -> t: some allowed sensor choice of s, executed pair, allowed row, entry."""
    ind, m = im.induced, im.induced.model
    R = _entries_matrix(im, entry_ok.astype(np.float64))
    if row_ok is not None:
        R = sp.diags_array(row_ok.astype(np.float64)) @ R
    P2R = sp.csr_array((np.ones(m.n_rows), (_pair_of_row(m), np.arange(m.n_rows))),
                       shape=(m.n_pairs, m.n_rows))
    Wb = sp.csr_array((np.ones_like(ind.W.data), ind.W.indices, ind.W.indptr), shape=ind.W.shape)
    n_sc = len(ind.sc_state)
    keep = np.ones(n_sc) if sc_ok is None else sc_ok.astype(np.float64)
    S2SC = sp.csr_array((keep, (ind.sc_state, np.arange(n_sc))), shape=(im.n_states, n_sc))
    adj = S2SC @ (Wb @ (P2R @ R))
    adj.eliminate_zeros()
    return sp.csr_array(adj)


def _reach_back(adj: sp.csr_array, target: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """States with a path to ``target`` in ``adj`` whose inner states avoid ``blocked``."""
    n = adj.shape[0]
    A = sp.csr_array(adj)
    src = np.repeat(np.arange(n), np.diff(A.indptr))
    keep = ~blocked[src] & (A.data != 0)
    ts = np.flatnonzero(target)
    G = sp.csr_array((np.ones(int(keep.sum()) + len(ts)),
                      (np.concatenate([A.indices[keep], np.full(len(ts), n)]),
                       np.concatenate([src[keep], ts]))), shape=(n + 1, n + 1))
    order = csg.breadth_first_order(G, n, directed=True, return_predecessors=False)
    out = np.zeros(n + 1, dtype=bool)
    out[order] = True
    return out[:n]


def _support_induced(im: IntervalModel) -> InducedModel:
    """The induced model with each row uniform over its possible successors (``u_i > 0``)."""
    ind, m, a = im.induced, im.induced.model, im.ambiguity
    ok = a.possible_within(np.ones(a.n_states, dtype=bool))
    cnt = np.add.reduceat(ok.astype(np.int64), a.row_ptr[:-1])
    row_ptr = np.concatenate([[0], np.cumsum(cnt)])
    prob = np.repeat(1.0 / cnt, cnt)
    sm = SparseModel(n_states=m.n_states, n_actions=m.n_actions, state_ptr=m.state_ptr,
                     pair_action=m.pair_action, pair_ptr=m.pair_ptr, row_ptr=row_ptr,
                     succ=a.succ[ok], prob=prob, atol=1e-9, state_names=m.state_names,
                     action_names=m.action_names)
    return InducedModel(ind.task, ind.strategy_name + "+support", sm, ind.W, ind.sc_ptr, ind.goal,
                        ind.start)


def _sc_all(im: IntervalModel, pair_ok: np.ndarray) -> np.ndarray:
    """Sensor choices all of whose executed pairs are ``pair_ok``."""
    W = im.induced.W
    bad = sp.csr_array((np.ones_like(W.data), W.indices, W.indptr), shape=W.shape) @ (
        ~pair_ok).astype(np.float64)
    return np.asarray(bad) == 0


def _rows_to_pairs_any(im: IntervalModel, row_ok: np.ndarray) -> np.ndarray:
    return np.logical_or.reduceat(row_ok, im.induced.model.pair_ptr[:-1])


def _sc_to_states_any(im: IntervalModel, sc_ok: np.ndarray) -> np.ndarray:
    return np.logical_or.reduceat(sc_ok, im.induced.sc_ptr[:-1])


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
        W = ind.W
        self.wpos = sp.csr_array((np.ones_like(W.data), W.indices, W.indptr), shape=W.shape)
        self.wposT = sp.csr_array(self.wpos.T)
        # entries of rows of pairs that some sensor choice executes (the strategy's support)
        executed = self.pairs_executed(np.ones(W.shape[0], dtype=bool))
        self.live = executed[self.row_pair][self.row_of]

    def pairs_executed(self, sc_ok: np.ndarray) -> np.ndarray:
        """Pairs executed with positive weight by some allowed sensor choice."""
        return np.asarray(self.wposT @ sc_ok.astype(np.float64)) > 0

    def reach(self, edge_ok: np.ndarray, target: np.ndarray, blocked: np.ndarray) -> np.ndarray:
        """States with a path of allowed edges to ``target`` whose states before the end avoid
        ``blocked`` (a blocked state has no outgoing edge); targets included."""
        n = self.n
        keep = edge_ok & self.live & ~blocked[self.src]
        ts = np.flatnonzero(target)
        G = sp.csr_array((np.ones(int(keep.sum()) + len(ts)),
                          (np.concatenate([self.dst[keep], np.full(len(ts), n)]),
                           np.concatenate([self.src[keep], ts]))), shape=(n + 1, n + 1))
        order = csg.breadth_first_order(G, n, directed=True, return_predecessors=False)
        out = np.zeros(n + 1, dtype=bool)
        out[order] = True
        return out[:n]

    def distance(self, edge_ok: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Breadth-first distance to ``target`` along allowed edges out of non-target states."""
        n = self.n
        keep = edge_ok & self.live & ~target[self.src]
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


def _avoidable(im: IntervalModel, g: _Graph, may: np.ndarray) -> np.ndarray:
    """Pmin = 0: the complement of the least fixpoint X of "every adversary reaches X with
    positive probability" (X grows from the goal).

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
        return ~guess
    return ~_forced_layered(im, g)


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
    Z = _avoidable(im, g, may)
    almost = ~g.reach(may, Z, goal)
    some = _almost_sure_some(im, g)
    return IntervalQualitative(possible=possible, trap=~possible, avoidable=Z, almost_sure=almost,
                               almost_sure_some=some)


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


#: Rows a chain may differ in from the last factorised one for a preconditioned GMRES solve
_STALE_ROWS = 8


def _n_sweeps(n_transient: int) -> int:
    """Bellman sweeps before each policy improvement (modified policy iteration).

    Sweeps trade against sparse LU evaluations, whose cost grows faster than the model: a
    deterministic rule of thumb (measured on the grid family and walks with point and wide
    intervals, benchmarks/bench_learn.py --compare), ``sqrt(n) / 5`` clipped to [2, 40].
    """
    return int(min(40, max(2, round(np.sqrt(n_transient) / 5))))


# -- the inner problem, fast --------------------------------------------------------------------
class _Inner:
    """The adversary's exact inner problem for every row at once, cached per ambiguity set.

    Same optimum as :meth:`IntervalSet.extreme` / :meth:`L1BallSet.extreme` (ties broken by
    successor, so the same vertex), computed faster and more accurately:

    * rows without freedom (interval rows whose slack or free budget is zero, e.g. point
      intervals; L1 balls of radius 0) are never sorted: their member is ``l`` (or the centre);
    * the other rows are grouped by size (power-of-two buckets, padded), each bucket a 2-D array
      sorted along its rows by a stable ``argsort``, and the per-row cumulative sums are taken
      along the rows (exact per row, where one global cumulative sum loses ~1e-16 x nnz);
    * the member depends on the values only through the row's order, so the last order and
      member of every row are kept: a call checks the orders (one gather and one comparison per
      entry) and sorts and recomputes only the rows whose order the new values break (value and
      policy iteration change few orders per step).
    """

    def __init__(self, aset: IntervalSet | L1BallSet) -> None:
        self.aset = aset
        self.interval = isinstance(aset, IntervalSet)
        ptr = aset.row_ptr
        size = np.diff(ptr)
        if isinstance(aset, IntervalSet):
            self.base = np.append(np.asarray(aset.lower, dtype=np.float64), 0.0)
            self.slack = np.append(aset.upper - aset.lower, 0.0)
            budget = 1.0 - np.add.reduceat(aset.lower, ptr[:-1])
            free = (budget > 0) & (np.add.reduceat(self.slack[:-1], ptr[:-1]) > 0)
        else:
            self.base = np.append(np.asarray(aset.center_prob, dtype=np.float64), 0.0)
            self.slack = self.base
            budget = np.minimum(aset.radius / 2.0, 1.0)
            free = (aset.radius > 0) & (size > 1)
        self.buckets: list[dict[str, Any]] = []
        self.out: dict[bool, np.ndarray] = {}
        # the sets' sparsity pattern as a matrix whose data each product replaces
        self.pattern = sp.csr_array((np.zeros(aset.nnz), aset.succ, ptr),
                                    shape=(aset.n_rows, aset.n_states))
        rows = np.flatnonzero(free)
        if len(rows) == 0:
            return
        bk = np.ceil(np.log2(size[rows])).astype(np.int64)
        for b in np.unique(bk):
            rb = rows[bk == b]
            width = int(size[rb].max())
            offs = np.arange(width)
            valid = offs[None, :] < size[rb][:, None]
            ent = np.where(valid, ptr[rb][:, None] + offs[None, :], aset.nnz)  # nnz: padding
            boundary = np.zeros(ent.size - 1, dtype=bool)
            boundary[width - 1::width] = True
            self.buckets.append({"ent": ent, "budget": budget[rb], "state": {}, "width": width,
                                 "boundary": boundary})

    def extreme(self, values: np.ndarray, *, maximize: bool) -> np.ndarray:
        """Per-entry probabilities of the adversary's optimal member of every row's set."""
        aset = self.aset
        v = np.asarray(values, dtype=np.float64)
        big = np.finfo(np.float64).max
        # sort key: intervals best first (padding last), L1 balls worst first (padding first)
        sign = -1.0 if maximize == self.interval else 1.0
        if self.interval:
            key = np.append(sign * v[aset.succ], np.inf)
        else:
            key = np.append(np.clip(sign * v[aset.succ], -big, big), -np.inf)
        out = self.out.get(maximize)
        if out is None:
            out = self.base.copy()
            self.out[maximize] = out
        for bk in self.buckets:
            st = bk["state"].get(maximize)
            if st is None:
                perm = np.argsort(key[bk["ent"]], axis=1, kind="stable")
                rr = np.arange(len(perm))[:, None]
                inc = np.zeros(perm.size - 1, dtype=bool)
                st = {"gidx": bk["ent"][rr, perm], "inc": inc}
                self._set_inc(bk, inc, np.arange(len(perm)), perm)
                bk["state"][maximize] = st
                self._member(bk, st, None, out)
                continue
            # flat comparisons of neighbours; pairs across a row boundary count as in order
            ks = key[st["gidx"].ravel()]
            ok = (ks[1:] > ks[:-1]) | ((ks[1:] == ks[:-1]) & st["inc"]) | bk["boundary"]
            bad = np.flatnonzero(~ok)
            if len(bad):
                bad = np.unique(bad // bk["width"])
                ent = bk["ent"][bad]
                perm = np.argsort(key[ent], axis=1, kind="stable")
                rr = np.arange(len(bad))[:, None]
                st["gidx"][bad] = ent[rr, perm]
                inc = st["inc"].reshape(-1)
                self._set_inc(bk, inc, bad, perm)
                self._member(bk, st, bad, out)
        res: np.ndarray = out[:-1].copy()
        return res

    @staticmethod
    def _set_inc(bk: dict[str, Any], inc: np.ndarray, rows: np.ndarray, perm: np.ndarray) -> None:
        """Flat flags "entry k+1 follows entry k in the row's original order" for ``rows``."""
        w = bk["width"]
        if w < 2:
            return
        pos = (rows[:, None] * w + np.arange(w - 1)[None, :]).ravel()
        inc[pos] = (perm[:, 1:] > perm[:, :-1]).ravel()

    def _member(self, bk: dict[str, Any], st: dict[str, Any], sel: np.ndarray | None,
                out: np.ndarray) -> None:
        """Write the greedy member of the bucket's rows ``sel`` (all: None) into ``out``."""
        g = st["gidx"] if sel is None else st["gidx"][sel]
        budget = bk["budget"] if sel is None else bk["budget"][sel]
        if self.interval:
            lo, sl = self.base[g], self.slack[g]
            before = np.cumsum(sl, axis=1) - sl
            p = lo + np.clip(budget[:, None] - before, 0.0, sl)
        else:
            c = self.base[g]
            eps = np.maximum(np.minimum(budget, 1.0 - c[:, -1]), 0.0)
            before = np.cumsum(c, axis=1) - c
            take = np.clip(eps[:, None] - before, 0.0, c)
            take[:, -1] = 0.0
            p = c - take
            p[:, -1] += eps
        out[g] = p
        out[-1] = 0.0


def _inner(im: IntervalModel) -> _Inner:
    inner = im.__dict__.get("_inner_cache")
    if inner is None:
        inner = _Inner(im.ambiguity)
        object.__setattr__(im, "_inner_cache", inner)
    return inner


# -- Bellman operator ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Choice:
    sc: np.ndarray     # chosen sensor choice per state (global index)
    rows: np.ndarray   # chosen row per pair
    probs: np.ndarray  # per-entry distribution of every row


def _first_hit(vals: np.ndarray, best: np.ndarray, ptr: np.ndarray) -> np.ndarray:
    grp = np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))
    hit = np.flatnonzero((vals == best[grp]) | (np.isnan(vals)))
    g, first = np.unique(grp[hit], return_index=True)
    out = ptr[:-1].copy()
    out[g] = hit[first]
    return out


def _row_values(aset: IntervalSet | L1BallSet, probs: np.ndarray, v: np.ndarray,
                inner: _Inner | None = None) -> np.ndarray:
    """``row_expectation`` (``0 * inf = 0``): a sparse product on the set's fixed pattern when
    ``v`` is finite, else one product and one segment sum."""
    if inner is not None and np.isfinite(v).all():
        A = inner.pattern
        A.data = probs
        return np.asarray(A @ v)
    vs = v[aset.succ]
    if np.isfinite(vs).all():
        terms = probs * vs
    else:
        with np.errstate(invalid="ignore"):
            terms = probs * vs
        terms[probs == 0] = 0.0
    return np.add.reduceat(terms, aset.row_ptr[:-1])


def _pair_values(im: IntervalModel, v: np.ndarray, *, maximize: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(member probabilities, row values, pair values) of the adversary's extremal choices."""
    m = im.induced.model
    inner = _inner(im)
    probs = inner.extreme(v, maximize=maximize)
    q = _row_values(im.ambiguity, probs, v, inner)
    if m.n_rows == m.n_pairs:
        return probs, q, q
    red = np.maximum if maximize else np.minimum
    return probs, q, red.reduceat(q, m.pair_ptr[:-1])


def _state_values(im: IntervalModel, pm: np.ndarray, *, maximize: bool
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(per sensor choice, per state) values from pair values: ``W`` mixes, then the extremum."""
    ind = im.induced
    W = ind.W
    if ind.deterministic_w:
        z = pm[W.indices]
    else:
        inf = np.isinf(pm)
        z = np.asarray(W @ np.where(inf, 0.0, pm))
        if inf.any():
            hit = np.asarray(sp.csr_array((np.ones_like(W.data), W.indices, W.indptr),
                                          shape=W.shape) @ inf.astype(np.float64)) > 0
            z = np.where(hit, np.inf, z)
    if len(z) == ind.n_states:
        return z, z
    red = np.maximum if maximize else np.minimum
    return z, red.reduceat(z, ind.sc_ptr[:-1])


def _sweep(im: IntervalModel, v: np.ndarray, *, maximize: bool, cost: float = 1.0,
           fixed: np.ndarray | None = None) -> np.ndarray:
    """The Bellman step of :func:`_bellman` without the choice bookkeeping."""
    _, _, pm = _pair_values(im, v, maximize=maximize)
    _, y = _state_values(im, pm, maximize=maximize)
    out = cost + y
    out[im.goal] = 0.0
    if fixed is not None:
        out[fixed] = v[fixed]
    return out


def _bellman(im: IntervalModel, v: np.ndarray, *, maximize: bool, cost: float = 1.0,
             fixed: np.ndarray | None = None) -> tuple[np.ndarray, _Choice]:
    """One robot step: ``cost + ext_sc W ext_rows ext_{p in set} p . v``; goal states 0."""
    ind, m = im.induced, im.induced.model
    probs, q, pm = _pair_values(im, v, maximize=maximize)
    rows = m.pair_ptr[:-1].copy() if m.n_rows == m.n_pairs else _first_hit(q, pm, m.pair_ptr)
    z, y = _state_values(im, pm, maximize=maximize)
    sc = ind.sc_ptr[:-1].copy() if len(z) == ind.n_states else _first_hit(z, y, ind.sc_ptr)
    out = cost + y
    out[im.goal] = 0.0
    if fixed is not None:
        out[fixed] = v[fixed]
    return out, _Choice(sc=sc, rows=rows, probs=probs)


def _csr_rows(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, sel: np.ndarray,
              n_cols: int) -> sp.csr_array:
    """Rows ``sel`` of a CSR matrix given by its arrays (a gather, no scipy fancy indexing)."""
    lo, hi = indptr[sel], indptr[sel + 1]
    _, pos = ranges(lo, hi)
    ptr = np.concatenate([[0], np.cumsum(hi - lo)])
    return sp.csr_array((data[pos], indices[pos], ptr), shape=(len(sel), n_cols))


def _chain(im: IntervalModel, ch: _Choice) -> sp.csr_array:
    """The Markov chain of a fixed adversary choice (n_states x n_states)."""
    ind, a = im.induced, im.ambiguity
    R = _csr_rows(a.row_ptr, a.succ, ch.probs, ch.rows, a.n_states)  # pairs x states
    W = ind.W
    if ind.deterministic_w:
        pairs = W.indices[W.indptr[ch.sc]]
        return _csr_rows(R.indptr, R.indices, R.data, pairs, a.n_states)
    Ws = _csr_rows(W.indptr, W.indices, W.data, ch.sc, W.shape[1])
    return sp.csr_array(Ws @ R)


def _same(a: _Choice, b: _Choice) -> bool:
    return bool(np.array_equal(a.sc, b.sc) and np.array_equal(a.rows, b.rows)
                and np.array_equal(a.probs, b.probs))


def _mixture_chain(im: IntervalModel) -> sp.csr_array:
    """The chain of the adversary mixing uniformly over sensor choices and rows, each row's
    member the set's centre (a member of every set)."""
    ind, m = im.induced, im.induced.model
    n_sc = len(ind.sc_state)
    sc_w = 1.0 / np.diff(ind.sc_ptr)[ind.sc_state]
    S2SC = sp.csr_array((sc_w, (ind.sc_state, np.arange(n_sc))), shape=(im.n_states, n_sc))
    row_w = 1.0 / np.diff(m.pair_ptr)[_pair_of_row(m)]
    P2R = sp.csr_array((row_w, (_pair_of_row(m), np.arange(m.n_rows))), shape=(m.n_pairs, m.n_rows))
    R = _entries_matrix(im, np.asarray(im.ambiguity.center(), dtype=np.float64))
    return sp.csr_array(S2SC @ (ind.W @ (P2R @ R)))


def _solve_reusing(A: sp.csc_array, b: np.ndarray, cache: dict[str, Any] | None) -> np.ndarray:
    """Solve ``A x = b`` to a residual below ``1e-13 max(1, |x|)``.

    With a ``cache`` from an earlier call whose matrix differs in at most ``_STALE_ROWS`` rows or
    1 % of them (policy iteration changes few choices per step), GMRES preconditioned by the
    earlier factorisation converges in about as many steps as rows changed (restarts of at most
    40 steps, two of them); otherwise (or when it misses the residual) a fresh factorisation by
    :func:`jostle.analysis._linalg.factorize`
    (banded, triangular or SuperLU by structure), iteratively refined.
    """
    tol = 1e-13
    if cache is not None and "lu" in cache and cache["A"].shape == A.shape:
        D = sp.csr_array(A - cache["A"])
        D.eliminate_zeros()
        changed = int((np.diff(D.indptr) > 0).sum())
        if changed <= max(_STALE_ROWS, A.shape[0] // 100):
            lu = cache["lu"]
            M = spla.LinearOperator(A.shape, matvec=lu.solve, dtype=np.float64)
            x0 = cache.get("x")
            y, _ = spla.gmres(A, b, x0=x0, M=M, rtol=1e-15, atol=0.0,
                              restart=min(changed + 2, 40), maxiter=2)
            if np.abs(b - A @ y).max() <= tol * max(1.0, float(np.abs(y).max())):
                cache["x"] = y
                return np.asarray(y)
    lu = factorize(A)
    x = lu.solve(b)
    # iterative refinement: long-horizon chains (values ~1e8 and more) need the residual of the
    # solve well below 1 for the certificate of interval_expected_steps
    for _ in range(4):
        r = b - A @ x
        if np.abs(r).max() <= tol * max(1.0, float(np.abs(x).max())):
            break
        x = x + lu.solve(r)
    if cache is not None:
        cache.update(A=A, lu=lu, x=x)
    return np.asarray(x)


def _evaluate(im: IntervalModel, ch: _Choice | sp.csr_array, F: np.ndarray, *,
              outside_ok: bool = True, check_proper: bool = True,
              cache: dict[str, Any] | None = None) -> np.ndarray | None:
    """Expected steps of a fixed choice (or chain) on ``F`` (None when some F state is not
    absorbed, or, with ``outside_ok=False``, when it leaves ``F`` and the goal).  With
    ``check_proper=False`` the caller guarantees that every F state is absorbed; ``cache``
    carries a factorisation between calls (see :func:`_solve_reusing`)."""
    P = _chain(im, ch) if isinstance(ch, _Choice) else ch
    n = im.n_states
    idx = np.flatnonzero(F)
    if not outside_ok:
        out = ~(F | im.goal)
        if (np.asarray(P[idx] @ out.astype(np.float64)) > 0).any():
            return None
    if check_proper:
        # properness: every F state reaches the goal in the chain's graph
        reach = _reach_back(P, im.goal, np.zeros(n, dtype=bool))
        if not reach[idx].all():
            return None
    P = sp.csr_array(P)
    pos = np.full(n, -1, dtype=np.int64)
    pos[idx] = np.arange(len(idx))
    row = np.repeat(np.arange(n), np.diff(P.indptr))
    keep = (pos[row] >= 0) & (pos[P.indices] >= 0)
    k = len(idx)
    A = sp.csc_array(sp.coo_array(
        (np.concatenate([-P.data[keep], np.ones(k)]),
         (np.concatenate([pos[row[keep]], np.arange(k)]),
          np.concatenate([pos[P.indices[keep]], np.arange(k)]))), shape=(k, k)))
    b = np.ones(len(idx))
    x = _solve_reusing(A, b, cache)
    if not np.isfinite(x).all() or (x < 1.0 - 1e-6).any():
        raise ConvergenceError(
            f"policy evaluation on {len(idx)} states is numerically singular (values "
            f"{float(np.min(x)):.3g} .. {float(np.max(x)):.3g}; expected finite values >= 1): the "
            "adversary's expected times exceed what float64 solves resolve", n_iter=0,
            gap=float("inf"), tol=0.0)
    v = np.full(n, np.inf)
    v[im.goal] = 0.0
    v[idx] = np.atleast_1d(x)
    return v


@dataclass(frozen=True, eq=False)
class IntervalSteps:
    """Certified worst or best expected robot steps on an interval model.

    Attributes
    ----------
    values, lower, upper : ndarray, shape (n_states,)
        The value and its certified bracket (``inf`` where the goal is not reached with
        probability 1 under this quantifier).
    adversary : {"worst", "best"}
    method : str
    n_iter : int
        Policy evaluations (plus value-iteration sweeps for the best case's first proper choice).
    converged : bool
    tol : float
    start_mask : ndarray of bool
    state_names : tuple of str
    """

    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    adversary: str
    method: str
    n_iter: int
    converged: bool
    tol: float
    start_mask: np.ndarray
    state_names: tuple[str, ...]

    @property
    def start(self) -> float:
        """Largest value over the start knowledge state (the adversary picks the start)."""
        return float(self.values[self.start_mask].max())

    def value_of(self, state: str) -> float:
        """Value at the state named ``state``."""
        return float(self.values[self.state_names.index(state)])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"adversary": self.adversary, "method": self.method, "n_iter": self.n_iter,
                "converged": self.converged, "tol": self.tol, "start": self.start,
                "values": dict(zip(self.state_names, self.values.tolist(), strict=True)),
                "lower": dict(zip(self.state_names, self.lower.tolist(), strict=True)),
                "upper": dict(zip(self.state_names, self.upper.tolist(), strict=True))}


def interval_expected_steps(im: IntervalModel, *, adversary: str = "worst", tol: float = 1e-9,
                            max_iter: int = 1000, qual: IntervalQualitative | None = None
                            ) -> IntervalSteps:
    """Expected robot steps to the goal against the worst or best member of the ambiguity sets.

    Parameters
    ----------
    im : IntervalModel
    adversary : {"worst", "best"}
        The adversary maximises ("worst") or minimises ("best") the expected steps.
    tol : float
        Stop when ``upper - lower <= tol * max(1, lower)`` on every state where the value is
        finite.
    max_iter : int
        Limit on policy evaluations (and, for ``"best"``, on the value-iteration sweeps that find
        the first proper choice).
    qual : IntervalQualitative, optional
        Precomputed qualitative sets.

    Returns
    -------
    IntervalSteps

    Raises
    ------
    ConvergenceError
        When the certified gap is still above ``tol`` after ``max_iter`` evaluations.

    Notes
    -----
    Finite exactly on Pmin = 1 (worst) or Pmax = 1 (best), ``inf`` elsewhere; for the best case
    the rows are restricted to members on that set (mass elsewhere would make the time infinite).
    Modified policy iteration: each step takes the adversary's greedy choice (the sorted vertex of
    every row's set, the best row per pair, the best sensor choice) for the values swept
    ``k = clip(sqrt(|F|) / 5, 2, 40)`` more times by ``T`` (monotone: the greedy choice for
    ``T^k v`` is at least as good as the one for ``v``), and solves its chain
    ``(I - P_FF) v = 1`` sparsely (a structure-aware LU, or GMRES preconditioned by the last LU
    when the chain changed in few rows; the residual is checked either way).  The worst case
    starts from the chain mixing uniformly over sensor choices and rows with the sets' centres
    (proper: every adversary is, on Pmin = 1).  The Bellman operator ``T`` is monotone and
    positively homogeneous apart from its unit cost, ``T(a v) = 1 + a (T v - 1)``, so with
    ``rho+ = max(Tv - v, 0)`` and ``rho- = max(v - Tv, 0)`` over the finite states,
    ``T(v / (1 - rho+)) <= v / (1 - rho+)`` and ``T(v / (1 + rho-)) >= v / (1 + rho-)``: as ``T``'s
    iterates converge to the value from any start (every worst-case choice is proper on Pmin = 1;
    improper best-case choices cost infinity), ``lower = v / (1 + rho-)`` and
    ``upper = v / (1 - rho+)`` bracket it.  The best case needs a proper first choice: the sets'
    centres (the nominal rows of a learned task), mixed uniformly over rows and sensor choices or
    else on the first ones, when their chain stays in the finite set and reaches the goal (its
    values ``v`` have ``T v <= v``, so the greedy choice for them is proper), else the greedy
    choice once value iteration from 0 has a residual below 1/2 (a greedy improper choice would
    need a residual of at least 1 on its closed set).

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> from jostle.model.ambiguity import IntervalSet
    >>> task = jostle.tasks.three_state()
    >>> ind = induce(task, uniform(task))
    >>> m = ind.model
    >>> iset = IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob)
    >>> round(interval_expected_steps(IntervalModel(ind, iset)).start, 9)
    2.0
    """
    adversary = check_choice("adversary", adversary, ("worst", "best"))
    maximize = adversary == "worst"
    q = qual if qual is not None else interval_qualitative(im)
    fin = q.almost_sure if maximize else q.almost_sure_some
    F = fin & ~im.goal
    n = im.n_states
    v = np.full(n, np.inf)
    v[im.goal] = 0.0
    v[F] = 0.0
    fixed = ~F  # inf outside F, 0 on goal
    n_iter = 0
    names = im.induced.state_names
    if not F.any():
        return IntervalSteps(v, v.copy(), v.copy(), adversary, "qualitative", 0, True, tol,
                             np.asarray(im.induced.start), names)
    vc: np.ndarray | None = None
    if maximize:
        # warm start: every adversary is proper on Pmin = 1, the uniform mixture of centres too
        vc = _evaluate(im, _mixture_chain(im), F, check_proper=False)
        n_iter += 1
        assert vc is not None
        v = vc
    else:
        # a proper first choice without value iteration: the uniform mixture of sensor choices
        # and rows with each set's centre (the nominal point of a learned task), else the first
        # sensor choice and row with the centres; when the chain stays in F and is proper, its
        # values v satisfy T v <= v (the min is below the average), so the greedy choice for v
        # is proper too
        m = im.induced.model
        vc = _evaluate(im, _mixture_chain(im), F, outside_ok=False)
        if vc is None:
            ctr = _Choice(sc=im.induced.sc_ptr[:-1].copy(), rows=m.pair_ptr[:-1].copy(),
                          probs=np.asarray(im.ambiguity.center(), dtype=np.float64))
            vc = _evaluate(im, ctr, F, outside_ok=False)
        if vc is not None:
            v = vc
            n_iter += 1
    if not maximize and vc is None:
        sweeps = 0
        while True:
            tv = _sweep(im, v, maximize=False, fixed=fixed)
            sweeps += 1
            res = np.abs(tv[F] - v[F]).max()
            if res < 0.5:
                break  # keep v: its greedy choice is proper (see Notes)
            v = tv
            if sweeps >= max_iter * 100:
                raise ConvergenceError(
                    f"best-case value iteration: residual {res:g} after {sweeps} sweeps; expected "
                    "below 0.5 to start policy iteration", n_iter=sweeps, gap=float(res), tol=tol)
        n_iter += sweeps
    lower = upper = v
    gap = np.inf
    prev: _Choice | None = None
    n_sweeps = _n_sweeps(int(F.sum()))
    lu_cache: dict[str, Any] = {}
    tv = _sweep(im, v, maximize=maximize, fixed=fixed)
    for _ in range(max_iter):
        d = tv[F] - v[F]
        rp, rm = max(float(d.max()), 0.0), max(float(-d.min()), 0.0)
        if rp < 1.0:
            lower = v.copy()
            upper = v.copy()
            lower[F] = v[F] / (1.0 + rm)
            upper[F] = v[F] / (1.0 - rp)
            gap = float(((upper[F] - lower[F]) / np.maximum(1.0, lower[F])).max())
            if gap <= tol:
                return IntervalSteps(v, lower, upper, adversary, "policy-iteration", n_iter, True,
                                     tol, np.asarray(im.induced.start), names)
        # modified policy iteration: greedy on a few more sweeps (monotone, see Notes)
        w = tv
        for _ in range(n_sweeps):
            w = _sweep(im, w, maximize=maximize, fixed=fixed)
        _, ch = _bellman(im, w, maximize=maximize, fixed=fixed)
        if prev is not None and _same(prev, ch):
            break  # the greedy choice is stable: another evaluation cannot tighten the gap
        prev = ch
        nv = _evaluate(im, ch, F, check_proper=not maximize, cache=lu_cache)
        n_iter += 1
        if nv is None:  # cannot happen for a greedy choice of a proper one; be safe
            raise ConvergenceError("policy iteration met an improper choice", n_iter=n_iter,
                                   gap=float("inf"), tol=tol)
        v = nv
        tv = _sweep(im, v, maximize=maximize, fixed=fixed)
    raise ConvergenceError(
        f"interval expected steps ({adversary}): certified gap {gap:g} after {n_iter} "
        f"iterations (largest finite value {float(np.max(v[F])):.3g}); expected at most "
        f"tol={tol:g}", n_iter=n_iter, gap=gap, tol=tol)


@dataclass(frozen=True, eq=False)
class IntervalReach:
    """Pmin: probability of reaching the goal against the worst member of the sets.

    Attributes
    ----------
    values, lower, upper : ndarray, shape (n_states,)
    n_iter : int
    tol : float
    start_mask : ndarray of bool
    state_names : tuple of str
    """

    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    n_iter: int
    tol: float
    start_mask: np.ndarray
    state_names: tuple[str, ...]

    @property
    def start(self) -> float:
        """Smallest value over the start knowledge state."""
        return float(self.values[self.start_mask].min())


def _reach_op(im: IntervalModel, x: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    y = _sweep(im, x, maximize=False, cost=0.0, fixed=fixed)
    y[im.goal] = 1.0
    return y


def interval_reach_probability(im: IntervalModel, *, tol: float = 1e-9, max_iter: int = 100_000,
                               qual: IntervalQualitative | None = None) -> IntervalReach:
    """Pmin of reaching the goal, by interval iteration.

    Parameters
    ----------
    im : IntervalModel
    tol : float
        Stop when ``upper - lower <= tol`` on every state.
    max_iter : int
        Sweep limit.
    qual : IntervalQualitative, optional

    Returns
    -------
    IntervalReach

    Raises
    ------
    ConvergenceError
        When the gap exceeds ``tol`` after ``max_iter`` sweeps.

    Notes
    -----
    Lower iterates start at 0 and upper ones at 1, with the Pmin = 0 states fixed at 0 (which
    makes the fixpoint unique for minimum reachability, Haddad and Monmege 2018) and the Pmin = 1
    states at 1; both are iterated by the same sorted inner optimisation.
    """
    q = qual if qual is not None else interval_qualitative(im)
    n = im.n_states
    fixed = q.avoidable | q.almost_sure | im.goal
    base = np.where(q.almost_sure | im.goal, 1.0, 0.0)
    lo = base.copy()
    hi = np.where(q.avoidable, 0.0, 1.0)
    hi[im.goal] = 1.0
    it = 0
    gap = float((hi - lo).max()) if n else 0.0
    while gap > tol:
        if it >= max_iter:
            raise ConvergenceError(f"interval Pmin: gap {gap:g} after {it} sweeps; expected at most "
                                   f"tol={tol:g}", n_iter=it, gap=gap, tol=tol)
        lo = _reach_op(im, lo, fixed)
        hi = _reach_op(im, hi, fixed)
        it += 1
        gap = float((hi - lo).max())
    return IntervalReach((lo + hi) / 2, lo, hi, it, tol, np.asarray(im.induced.start),
                         im.induced.state_names)
