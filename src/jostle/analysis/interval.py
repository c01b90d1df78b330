"""Analyses of interval models: an induced model whose rows are sets of distributions (issue 17).

An :class:`IntervalModel` is an :class:`~jostle.induced.InducedModel` (its rows are the nominal
distributions) plus an ambiguity set per row (:mod:`jostle.model.ambiguity`).  The adversary
picks, at every visit, a sensor choice, a row of each executed pair, and any distribution inside
that row's set (interval MDP semantics: the choice may change from visit to visit; memoryless
choices suffice for every quantity here).  Every Bellman step solves the adversary's inner
problem exactly by sorting (:meth:`IntervalSet.extreme`), never by enumerating vertices.

* :func:`interval_qualitative`: Pmax > 0 by :func:`jostle.analysis.qualitative` on the support
  model (rows uniform over the successors with ``u_i > 0``); Pmin = 0, Pmin = 1 and Pmax = 1 by
  graph fixpoints that ask each row whether the set has a member on a given state set.
* :func:`interval_expected_steps`: certified worst or best expected robot steps by policy
  iteration over the adversary's greedy (sorted-vertex) choices, each evaluation a sparse linear
  solve of a plain Markov chain, closed by a certificate from the Bellman residual (Notes).
* :func:`interval_reach_probability`: Pmin by interval iteration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg
import scipy.sparse.linalg as spla

from jostle._validate import check_choice
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError, ModelValidationError
from jostle.induced import InducedModel
from jostle.model.ambiguity import IntervalSet, L1BallSet, row_expectation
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
    keep = (~blocked).astype(np.float64)
    # reverse graph, edges only out of non-blocked states (a blocked state is a dead end)
    rev = sp.csr_array((sp.diags_array(keep) @ adj).T)
    src = n
    tgt = np.flatnonzero(target)
    extra = sp.csr_array((np.ones(len(tgt)), (np.full(len(tgt), src), tgt)), shape=(n + 1, n + 1))
    big = sp.csr_array(sp.block_diag([rev, sp.csr_array((1, 1))], format="csr")) + extra
    order = csg.breadth_first_order(big, src, directed=True, return_predecessors=False)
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


def _avoidable(im: IntervalModel) -> np.ndarray:
    """Greatest fixpoint Z: states where the adversary can keep all mass on Z forever."""
    goal = im.goal
    Z = ~goal
    while True:
        row_ok = im.ambiguity.feasible_within(Z)
        pair_ok = _rows_to_pairs_any(im, row_ok)
        st_ok = _sc_to_states_any(im, _sc_all(im, pair_ok)) & Z
        if (st_ok == Z).all():
            return Z
        Z = st_ok


def _almost_sure_some(im: IntervalModel) -> np.ndarray:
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
    Pmax > 0 is :func:`jostle.analysis.qualitative` (``possible``) on the support model, whose
    rows are uniform over the successors that some member of the set gives positive mass.  The
    other sets depend on which *supports* the adversary can realise, so each fixpoint asks the
    sets directly: a row has a member on a state set ``S`` iff ``l_i = 0`` off ``S`` and
    ``sum_S u_i >= 1`` (intervals), or the centre's mass off ``S`` is at most ``r/2`` (L1 ball).
    Pmin = 1 is the complement of the states that reach the Pmin = 0 fixpoint with positive
    probability (before the goal), as in PRISM's Prob1A.
    """
    sup = _support_induced(im)
    possible = np.asarray(qualitative(sup).possible, dtype=bool) | im.goal
    Z = _avoidable(im)
    adj = _adjacency(im, im.ambiguity.possible_within(np.ones(im.n_states, dtype=bool)))
    bad = _reach_back(adj, Z, im.goal)
    almost = ~bad
    some = _almost_sure_some(im)
    return IntervalQualitative(possible=possible, trap=~possible, avoidable=Z, almost_sure=almost,
                               almost_sure_some=some)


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


def _bellman(im: IntervalModel, v: np.ndarray, *, maximize: bool, cost: float = 1.0,
             fixed: np.ndarray | None = None) -> tuple[np.ndarray, _Choice]:
    """One robot step: ``cost + ext_sc W ext_rows ext_{p in set} p . v``; goal states 0."""
    ind, m = im.induced, im.induced.model
    probs = im.ambiguity.extreme(v, maximize=maximize)
    q = row_expectation(im.ambiguity, probs, v)
    red = np.maximum if maximize else np.minimum
    pm = red.reduceat(q, m.pair_ptr[:-1])
    rows = _first_hit(q, pm, m.pair_ptr)
    z = np.asarray(ind.W @ np.where(np.isinf(pm), 0.0, pm))
    infs = np.asarray(sp.csr_array((np.ones_like(ind.W.data), ind.W.indices, ind.W.indptr),
                                   shape=ind.W.shape) @ np.isinf(pm).astype(np.float64)) > 0
    z = np.where(infs, np.inf, z)
    y = red.reduceat(z, ind.sc_ptr[:-1])
    sc = _first_hit(z, y, ind.sc_ptr)
    out = cost + y
    out[im.goal] = 0.0
    if fixed is not None:
        out[fixed] = v[fixed]
    return out, _Choice(sc=sc, rows=rows, probs=probs)


def _chain(im: IntervalModel, ch: _Choice) -> sp.csr_array:
    """The Markov chain of a fixed adversary choice (n_states x n_states)."""
    ind = im.induced
    R = _entries_matrix(im, ch.probs, ch.rows)
    return sp.csr_array(ind.W[ch.sc] @ R)


def _same(a: _Choice, b: _Choice) -> bool:
    return bool(np.array_equal(a.sc, b.sc) and np.array_equal(a.rows, b.rows)
                and np.array_equal(a.probs, b.probs))


def _evaluate(im: IntervalModel, ch: _Choice, F: np.ndarray, *, outside_ok: bool = True
              ) -> np.ndarray | None:
    """Expected steps of a fixed choice on ``F`` (None when some F state is not absorbed, or,
    with ``outside_ok=False``, when it leaves ``F`` and the goal)."""
    P = _chain(im, ch)
    n = im.n_states
    idx = np.flatnonzero(F)
    if not outside_ok:
        out = ~(F | im.goal)
        if (np.asarray(P[idx] @ out.astype(np.float64)) > 0).any():
            return None
    # properness: every F state reaches the goal in the chain's graph
    reach = _reach_back(P, im.goal, np.zeros(n, dtype=bool))
    if not reach[idx].all():
        return None
    PF = P[idx][:, idx]
    A = sp.csc_array(sp.eye_array(len(idx)) - PF)
    b = np.ones(len(idx))
    lu = spla.splu(A)
    x = lu.solve(b)
    # iterative refinement: long-horizon chains (values ~1e8 and more) need the residual of the
    # solve well below 1 for the certificate of interval_expected_steps
    for _ in range(4):
        r = b - A @ x
        if np.abs(r).max() <= 1e-13 * max(1.0, float(np.abs(x).max())):
            break
        x = x + lu.solve(r)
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
    Policy iteration: each step takes the adversary's greedy choice for the current values (the
    sorted vertex of every row's set, the best row per pair, the best sensor choice) and solves
    its chain ``(I - P_FF) v = 1`` sparsely.  The Bellman operator ``T`` is monotone and
    positively homogeneous apart from its unit cost, ``T(a v) = 1 + a (T v - 1)``, so with
    ``rho+ = max(Tv - v, 0)`` and ``rho- = max(v - Tv, 0)`` over the finite states,
    ``T(v / (1 - rho+)) <= v / (1 - rho+)`` and ``T(v / (1 + rho-)) >= v / (1 + rho-)``: as ``T``'s
    iterates converge to the value from any start (every worst-case choice is proper on Pmin = 1;
    improper best-case choices cost infinity), ``lower = v / (1 + rho-)`` and
    ``upper = v / (1 - rho+)`` bracket it.  The best case needs a proper first choice: the sets'
    centres (the nominal rows of a learned task) when their chain stays in the finite set and
    reaches the goal (its values ``v`` have ``T v <= v``, so the greedy choice for them is
    proper), else the greedy choice once value iteration from 0 has a residual below 1/2 (a greedy
    improper choice would need a residual of at least 1 on its closed set).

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
    if not maximize:
        # a proper first choice without value iteration: the first sensor choice and row with
        # each set's centre (the nominal point of a learned task); when its chain is proper, its
        # values v satisfy T v <= v, so the greedy choice for v is proper too
        m = im.induced.model
        ctr = _Choice(sc=im.induced.sc_ptr[:-1].copy(), rows=m.pair_ptr[:-1].copy(),
                      probs=np.asarray(im.ambiguity.center(), dtype=np.float64))
        vc = _evaluate(im, ctr, F, outside_ok=False)
        if vc is not None:
            v = vc
    if not maximize and vc is None:
        sweeps = 0
        while True:
            tv, _ = _bellman(im, v, maximize=False, fixed=fixed)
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
    for _ in range(max_iter):
        _, ch = _bellman(im, v, maximize=maximize, fixed=fixed)
        if prev is not None and _same(prev, ch):
            break  # the greedy choice is stable: another evaluation cannot tighten the gap
        prev = ch
        nv = _evaluate(im, ch, F)
        n_iter += 1
        if nv is None:  # cannot happen for a greedy choice of a proper one; be safe
            raise ConvergenceError("policy iteration met an improper choice", n_iter=n_iter,
                                   gap=float("inf"), tol=tol)
        v = nv
        tv, _ = _bellman(im, v, maximize=maximize, fixed=fixed)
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
    y, _ = _bellman(im, x, maximize=False, cost=0.0, fixed=fixed)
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
