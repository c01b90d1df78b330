"""Guessing covers by maximal guaranteed sets, weighted by the SELECT linear program (thesis §4.2.1).

The thesis's SELECT operator (§4.2.1, definition not found; thesis-notes.md §4.2.1 reconstructs
it) replaces a knowledge state ``K`` that has no guaranteed plan by one of several sets
``K_1, ..., K_m`` covering it, each with a guaranteed plan, drawing ``K_i`` with probability
``q_i``.  Every true state ``x`` is then guessed correctly with probability at least
``c(q) = min_x Σ_{i: x ∈ K_i} q_i``; the best weights solve the linear program

    maximise  t   subject to  t <= Σ_{i: x ∈ K_i} q_i  (every x ∈ K),  Σ_i q_i = 1,  q >= 0,

whose value is ``1/τ*(K)``, the reciprocal of the fractional covering number (LP duality).  A
trial lasts at most ``k = max_i ℓ(K_i)`` steps and succeeds with probability >= ``c``, so the
round bound is ``k / c = k τ*`` (when every re-guess state admits the same cover: repeated
reachability, §3.9.5).

Our additions (the thesis text gives none of this; all named "ours" in the report):

* the candidate sets are the subsets of ``K`` (without its goal states) that have a guaranteed
  plan, found by guaranteed planning from every subset at once (so ``|K \\ G| <= 16``), labelled
  as *prior* knowledge states (a guess is made before the step's reading);
* the cover of SELECT proper uses the inclusion-maximal such sets;
* since maximal sets can have long plans (on the prime clocks the maximal set is ``K`` itself, with
  the exponential plan), :func:`select_cover` also sweeps a plan-length budget ``h``: covers by the
  maximal sets with ``ℓ <= h``, LP weights, bound ``h τ*_h``; the best budget is reported;
* the covers are executable (:func:`plan_cover_guessing`): at the true knowledge state ``T`` (after
  the step's reading) a set ``S`` of the cover with ``S ∩ T ≠ ∅`` is drawn, its weight renormalised
  over those sets, and the guaranteed plan of ``S ∩ T`` is run while ``T`` is tracked, with a new
  guess on inconsistency or a false goal claim, exactly as the singleton guessing of
  :func:`jostle.planning.guessing.plan_guessing` (which is the special case of the uniform
  singleton cover, with identical strategy and figures).  ``S ∩ T ⊆ S`` has a plan no longer than
  ``S``'s: applicability ("applies at every state"), forward projection and sensing are monotone
  under inclusion, so ``ℓ⁺(S ∩ T) <= ℓ(S)`` (checked exhaustively in the tests; where it failed,
  ``S``'s own posterior ``S ∩ Ξ⁻¹(σ) ⊇ S ∩ T`` would be guessed instead).  The cover is one of the
  *universe* ``U``: the non-goal states reachable from the start (every true knowledge state lies
  in ``U ∪ G``).  A trial lasts at most ``k`` steps and contains the true state with probability
  ``>= c(T) >= c_U(q)`` (renormalising over the sets meeting T only raises the chance), so
  ``E[T] <= k / min_T c(T) <= k τ*(U)``: the executed bound, which holds whatever the re-guess states
  are.  The one-round bound at K (``k τ*(K)``) holds too when ``U = K`` (every re-guess state is
  then a subset of K: repeated reachability, §3.9.5), not in general (prime clocks: after a failed
  finish the re-guess state is the whole clock set).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_choice
from jostle.errors import ParameterError
from jostle.induced_product import induce_product
from jostle.model.task import Task
from jostle.planning.andor import UNLABELLED, worst_case_labels
from jostle.planning.guaranteed import KnowledgeGraph, explore_knowledge
from jostle.planning.guesser import GuessCover, Guesser
from jostle.planning.plan import Plan, evaluate
from jostle.strategy.knowledge import KnowledgeSpace

__all__ = ["COVER_KINDS", "CoverLP", "ExecutedCover", "SelectCover",
           "plan_cover_guessing", "select_cover", "select_lp"]

#: Largest number of non-goal states of K whose subsets are enumerated.
MAX_COVER_STATES = 16
#: Largest universe (non-goal states reachable from the start) of an executed non-singleton cover.
MAX_UNIVERSE_STATES = 20
#: The covers :func:`plan_cover_guessing` runs.
COVER_KINDS = ("singletons", "uniform-maximal", "lp-maximal", "lp-budget")


@dataclass(frozen=True)
class CoverLP:
    """A weighted cover of a knowledge state and its figures.

    Attributes
    ----------
    sets : tuple of tuple of str
        The cover's sets (state names).
    weights : tuple of float
        Guess probabilities ``q_i`` (sum 1).
    labels : tuple of float
        Guaranteed-plan length ``ℓ(K_i)`` of each set.
    coverage : float
        ``c(q) = min_x Σ_{i ∋ x} q_i``: the least probability of a right guess.
    k : float
        Longest plan among the sets with positive weight.
    bound : float
        ``k / coverage``: the bound on the expected steps (under repeated reachability).
    """

    sets: tuple[tuple[str, ...], ...]
    weights: tuple[float, ...]
    labels: tuple[float, ...]
    coverage: float
    k: float
    bound: float

    def __post_init__(self) -> None:
        if not len(self.sets) == len(self.weights) == len(self.labels):
            raise ParameterError(
                f"CoverLP: {len(self.sets)} sets, {len(self.weights)} weights and "
                f"{len(self.labels)} labels; expected equal lengths")
        if not 0.0 <= self.coverage <= 1.0 + 1e-9:
            raise ParameterError(f"CoverLP: coverage={self.coverage!r}; expected in [0, 1]")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"sets": [list(s) for s in self.sets], "weights": list(self.weights),
                "labels": list(self.labels), "coverage": self.coverage,
                "tau_star": 1.0 / self.coverage if self.coverage > 0 else float("inf"),
                "k": self.k, "bound": self.bound}


@dataclass(frozen=True)
class ExecutedCover:
    """A cover run as a guessing strategy (ours), with the analysis engine's figures.

    Attributes
    ----------
    cover : str
        One of :data:`COVER_KINDS`.
    universe : tuple of str
        ``U``: the non-goal states reachable from the start; the cover is a cover of ``U``.
    same_cover : bool
        ``U`` is the covered knowledge state K, so the cover run is the one reported for K.
    cover_lp : CoverLP
        The cover of ``U`` that is run, with its one-round bound ``k τ*(U)``.
    bound : float
        ``k * tau`` (:class:`~jostle.planning.plan.GuessingInfo`): the executed bound over
        the true knowledge states where the strategy guesses; at most ``cover_lp.bound``.
    expected_steps_worst, worst_case_steps, p_reach_worst : float
        The analysis engine's figures on the induced product (worst adversary).
    n_modes, n_fallback : int
    """

    cover: str
    universe: tuple[str, ...]
    same_cover: bool
    cover_lp: CoverLP
    bound: float
    expected_steps_worst: float
    worst_case_steps: float
    p_reach_worst: float
    n_modes: int
    n_fallback: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"cover": self.cover, "universe": list(self.universe),
                "same_cover": self.same_cover, "cover_lp": self.cover_lp.to_dict(),
                "bound": self.bound, "expected_steps_worst": self.expected_steps_worst,
                "worst_case_steps": self.worst_case_steps, "p_reach_worst": self.p_reach_worst,
                "n_modes": self.n_modes, "n_fallback": self.n_fallback}


@dataclass(frozen=True)
class SelectCover:
    """Guessing covers of one knowledge state (thesis §4.2.1, §3.9; details ours).

    Attributes
    ----------
    knowledge : tuple of str
        The covered knowledge state (non-goal states).
    n_guaranteed_sets : int
        Subsets of it with a guaranteed plan.
    uniform_singletons : CoverLP
        The §3.9 cover: singletons with a plan, uniform weights (bound ``M k``).
    maximal_uniform, maximal_lp : CoverLP
        Inclusion-maximal guaranteed sets, uniform and SELECT-LP weights.
    best_budget : CoverLP
        The best of the budgeted covers (maximal sets with ``ℓ <= h``, LP weights; ours).
    budget : float
        Its plan-length budget ``h``.
    executed : dict of str to ExecutedCover
        Each cover kind (:data:`COVER_KINDS`) run as a guessing strategy from K, with the
        analysis engine's exact figures and the executed bound (ours); empty with
        ``execute=False``.  A kind missing here is explained in :attr:`executed_note`.
    executed_note : str
    """

    knowledge: tuple[str, ...]
    n_guaranteed_sets: int
    uniform_singletons: CoverLP
    maximal_uniform: CoverLP
    maximal_lp: CoverLP
    best_budget: CoverLP
    budget: float = field(default=float("inf"))
    executed: dict[str, ExecutedCover] = field(default_factory=dict, repr=False)
    executed_note: str = ""

    def __post_init__(self) -> None:
        if self.n_guaranteed_sets < 1:
            raise ParameterError(
                f"SelectCover: n_guaranteed_sets={self.n_guaranteed_sets}; expected >= 1")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"knowledge": list(self.knowledge), "n_guaranteed_sets": self.n_guaranteed_sets,
                "uniform_singletons": self.uniform_singletons.to_dict(),
                "maximal_uniform": self.maximal_uniform.to_dict(),
                "maximal_lp": self.maximal_lp.to_dict(),
                "best_budget": self.best_budget.to_dict(), "budget": self.budget,
                "executed": {k: v.to_dict() for k, v in self.executed.items()},
                "executed_note": self.executed_note}


def select_lp(membership: np.ndarray) -> tuple[np.ndarray, float]:
    """Solve the SELECT linear program ``max_q min_x Σ_{i ∋ x} q_i`` (thesis §4.2.1).

    Parameters
    ----------
    membership : ndarray of bool, shape (n_sets, n_elements)
        ``membership[i, x]``: set i contains element x; every element must be covered.

    Returns
    -------
    q : ndarray of float64, shape (n_sets,)
        Optimal guess probabilities.
    value : float
        The optimal coverage ``1 / τ*``.

    Raises
    ------
    ParameterError
        When some element lies in no set (no weights can give it a positive chance).

    Examples
    --------
    >>> q, v = select_lp(np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1]], bool))
    >>> round(v, 9)   # the triangle: fractional cover number 3/2
    0.666666667
    """
    from scipy.optimize import linprog

    A = np.asarray(membership, dtype=bool)
    if A.ndim != 2 or A.shape[0] < 1:
        raise ParameterError(f"membership has shape {A.shape}; expected (n_sets >= 1, n_elements)")
    if not A.any(axis=0).all():
        x = int(np.flatnonzero(~A.any(axis=0))[0])
        raise ParameterError(f"element {x} lies in no set of the cover; expected a cover")
    m, n = A.shape
    # variables (q_1..q_m, t): minimise -t;  t - Σ_{i∋x} q_i <= 0;  Σ q = 1
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-A.T.astype(np.float64), np.ones((n, 1))])
    A_eq = np.concatenate([np.ones(m), [0.0]])[None, :]
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=[1.0],
                  bounds=[(0.0, None)] * m + [(0.0, 1.0)], method="highs")
    if res.status != 0:  # pragma: no cover - the LP is always feasible and bounded
        raise ParameterError(f"SELECT linear program failed: {res.message}")
    q = np.clip(res.x[:m], 0.0, None)
    q = q / q.sum()
    return q, float((A.T.astype(np.float64) @ q).min())


def _cover(names: list[tuple[str, ...]], A: np.ndarray, lab: np.ndarray,
           q: np.ndarray) -> CoverLP:
    cov = float((A.T.astype(np.float64) @ q).min())
    used = q > 1e-12
    k = float(lab[used].max())
    return CoverLP(tuple(names), tuple(float(v) for v in q), tuple(float(v) for v in lab),
                   cov, k, k / cov if cov > 0 else float("inf"))


def _maximal(fin: np.ndarray, m: int) -> np.ndarray:
    """Subsets (as int masks, indexed by mask) of ``fin`` with no strict superset in ``fin``."""
    S = np.flatnonzero(fin)
    if len(S) <= 2048:  # few sets: compare them pairwise (vectorised)
        sup = ((S[None, :] & S[:, None]) == S[:, None]) & (S[None, :] != S[:, None])
        out = np.zeros(1 << m, dtype=bool)
        out[S[~sup.any(axis=1)]] = True
        return out
    sup = fin.copy()  # sup[S]: some T ⊇ S in fin (superset-sum transform, one pass per bit)
    idx = np.arange(1 << m)
    for b in range(m):  # loop over the m bits, vectorised over all 2^m subsets
        has = (idx >> b) & 1 == 1
        sup[idx[~has]] |= sup[idx[~has] | (1 << b)]
    strict = np.zeros(1 << m, dtype=bool)
    for b in range(m):
        no = (idx >> b) & 1 == 0
        strict[idx[no]] |= sup[idx[no] | (1 << b)]
    return fin & ~strict


@dataclass(frozen=True, eq=False)
class _Subsets:
    """Every non-empty subset of ``elems`` planned as a prior knowledge state."""

    ks: KnowledgeSpace
    elems: np.ndarray
    graph: KnowledgeGraph
    lab_all: np.ndarray  # (2^m,) int64 label by mask (index 0 unused)
    fin: np.ndarray  # (2^m,) bool
    covers: dict[str, tuple[np.ndarray, np.ndarray, float]] = field(default_factory=dict)

    @property
    def m(self) -> int:
        return len(self.elems)

    def bits(self, masks: np.ndarray) -> np.ndarray:
        """Bitsets of the subsets with the given int masks."""
        A = ((masks[:, None] >> np.arange(self.m)[None, :]) & 1).astype(bool)
        sub = np.zeros((len(masks), self.ks.n_states), dtype=bool)
        sub[:, self.elems] = A
        return self.ks.pack(sub)


def _plan_subsets(task: Task, ks: KnowledgeSpace, elems: np.ndarray) -> _Subsets:
    m = len(elems)
    ints = np.arange(1, 1 << m, dtype=np.int64)
    bits = ((ints[:, None] >> np.arange(m)[None, :]) & 1).astype(bool)  # (2^m - 1, m)
    sub = np.zeros((len(ints), ks.n_states), dtype=bool)
    sub[:, elems] = bits
    g = explore_knowledge(task, space=ks, starts=ks.pack(sub))
    pl, _, _ = worst_case_labels(g, g.post_goal)
    lab_all = np.full(1 << m, UNLABELLED, dtype=np.int64)
    lab_all[ints] = pl[:len(ints)]
    fin = lab_all != UNLABELLED
    if not (bits[fin[ints]].any(axis=0)).all():
        bad = task.state_names[int(elems[int(np.flatnonzero(~bits[fin[ints]].any(axis=0))[0])])]
        raise ParameterError(
            f"task {task.name!r}: state {bad!r} of the knowledge state lies in no set with a "
            "guaranteed plan, so no guess covers it (thesis §3.2.7)")
    return _Subsets(ks, elems, g, lab_all, fin)


def _choose_covers(sb: _Subsets) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """The four covers of the subsets' ground set: name -> (int masks, weights q, budget h)."""
    if sb.covers:
        return sb.covers
    m, lab_all, fin = sb.m, sb.lab_all, sb.fin
    ints = np.arange(1, 1 << m, dtype=np.int64)
    bits = ((ints[:, None] >> np.arange(m)[None, :]) & 1).astype(bool)

    def member(S: np.ndarray) -> np.ndarray:
        return ((S[:, None] >> np.arange(m)[None, :]) & 1).astype(bool)

    out: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
    single = np.zeros(1 << m, dtype=bool)
    single[1 << np.arange(m)] = True
    S = np.flatnonzero(single & fin)
    out["singletons"] = (S, np.full(len(S), 1.0 / len(S)), float("inf"))
    S = np.flatnonzero(_maximal(fin, m))
    out["uniform-maximal"] = (S, np.full(len(S), 1.0 / len(S)), float("inf"))
    q, _ = select_lp(member(S))
    out["lp-maximal"] = (S, q, float("inf"))
    best: tuple[np.ndarray, np.ndarray, float] | None = None
    best_bound = float("inf")
    for h in np.unique(lab_all[fin]):  # loop over distinct plan lengths (budgets)
        fh = fin & (lab_all <= h)
        if not bits[fh[ints]].any(axis=0).all():
            continue
        S = np.flatnonzero(_maximal(fh, m))
        A = member(S)
        q, _ = select_lp(A)
        c = _cover([()] * len(S), A, lab_all[S].astype(np.float64), q)
        if best is None or c.bound < best_bound - 1e-12:
            best, best_bound = (S, q, float(h)), c.bound
    if best is None:  # pragma: no cover - the full budget always covers (checked by the caller)
        raise ParameterError("no budgeted cover found")
    out["lp-budget"] = best
    sb.covers.update(out)  # computed once per set of subsets
    return out


def _cover_lp(sb: _Subsets, S: np.ndarray, q: np.ndarray) -> CoverLP:
    names = sb.ks.task.state_names
    A = ((S[:, None] >> np.arange(sb.m)[None, :]) & 1).astype(bool)
    nm = [tuple(names[int(sb.elems[j])] for j in np.flatnonzero(row)) for row in A]
    return _cover(nm, A, sb.lab_all[S].astype(np.float64), q)


def select_cover(task: Task, knowledge: list[str] | tuple[str, ...] | None = None, *,
                 execute: bool = True, tol: float = 1e-9,
                 max_states: int | None = None) -> SelectCover:
    """Guessing covers of a knowledge state by guaranteed sets, with SELECT-LP weights (§4.2.1).

    Parameters
    ----------
    task : Task
    knowledge : sequence of str, optional
        The (prior) knowledge state to cover; by default K0.  Its goal states are left out.
    execute : bool
        Also run every cover kind as a guessing strategy from K (:func:`plan_cover_guessing`,
        on a copy of the task starting at K) and report the analysis engine's exact figures
        next to the bounds (:attr:`SelectCover.executed`).
    tol : float
        Certified tolerance of the executed strategies' analysis.
    max_states : int, optional
        Limit on the executed strategies' modes and product states.

    Returns
    -------
    SelectCover

    Raises
    ------
    ParameterError
        When K has more than 16 non-goal states, or some state of it lies in no set with a
        guaranteed plan (no guess can ever be right there: thesis §3.2.7).

    Examples
    --------
    >>> import jostle.tasks
    >>> s = select_cover(jostle.tasks.three_state())
    >>> s.maximal_lp.sets, s.maximal_lp.coverage, s.maximal_lp.bound
    ((('s1',), ('s2',)), 0.5, 2.0)
    >>> e = s.executed["lp-maximal"]
    >>> e.same_cover, e.bound, round(e.expected_steps_worst, 9)
    (True, 2.0, 2.0)
    """
    ks = KnowledgeSpace(task)
    if knowledge is None:
        K = ks.start_bits[None, :]
    else:
        K = ks.from_names(knowledge)
    kmask = ks.unpack(K)[0]
    mask = kmask & ~np.asarray(task.goal, bool)
    elems = np.flatnonzero(mask)
    m = len(elems)
    if m == 0:
        raise ParameterError("select_cover: the knowledge state has no non-goal state to cover")
    if m > MAX_COVER_STATES:
        raise ParameterError(
            f"select_cover: the knowledge state has {m} non-goal states; expected at most "
            f"{MAX_COVER_STATES} (every subset is planned)")
    sb = _plan_subsets(task, ks, elems)
    kn = tuple(task.state_names[int(x)] for x in elems)
    ch = _choose_covers(sb)
    uni = _cover_lp(sb, *ch["singletons"][:2])
    mx_uni = _cover_lp(sb, *ch["uniform-maximal"][:2])
    mx_lp = _cover_lp(sb, *ch["lp-maximal"][:2])
    best = _cover_lp(sb, *ch["lp-budget"][:2])
    executed: dict[str, ExecutedCover] = {}
    note = ""
    if execute:
        tk = task if knowledge is None else Task(task.name, task.model, task.goal, kmask,
                                                 task.sensor, task.prob_exact)
        universe = _universe(tk)
        pre = sb if np.array_equal(universe, elems) else None
        executed, note = _execute_all(tk, universe, pre, tol=tol, max_states=max_states)
    return SelectCover(kn, int(sb.fin.sum()), uni, mx_uni, mx_lp, best, ch["lp-budget"][2],
                       executed, note)


def _universe(task: Task) -> np.ndarray:
    """Non-goal states reachable from K0 along any action and outcome (sorted ids)."""
    m = task.model
    n = m.n_states
    goal = np.asarray(task.goal, bool)
    ent_row = np.repeat(np.arange(m.n_rows), np.diff(m.row_ptr).astype(np.int64))
    src = m.pair_state[m.row_pair[ent_row]]
    A = sp.csr_array((np.ones(len(src)), (src, m.succ.astype(np.int64))), shape=(n, n))
    seen = np.asarray(task.start, bool).copy()
    frontier = seen & ~goal
    while frontier.any():  # breadth-first layers, each one sparse product
        nxt = (A.T @ frontier.astype(np.float64)) > 0
        new = nxt & ~seen
        seen |= new
        frontier = new & ~goal
    return np.flatnonzero(seen & ~goal)


def _execute_all(task: Task, universe: np.ndarray, pre: _Subsets | None, *, tol: float,
                 max_states: int | None) -> tuple[dict[str, ExecutedCover], str]:
    out: dict[str, ExecutedCover] = {}
    notes: list[str] = []
    sb = pre
    for kind in COVER_KINDS:
        try:
            if kind != "singletons" and sb is None and len(universe):
                sb = _universe_subsets(task, universe)
            p, lp = _run_cover(task, kind, universe, sb, tol=tol, max_states=max_states)
        except ParameterError as e:
            notes.append(f"{kind}: {e}")
            if kind != "singletons" and sb is None:
                notes.append("the other non-singleton covers need the same subsets")
                break
            continue
        f, info = p.figures, p.guessing
        assert f is not None and info is not None
        out[kind] = ExecutedCover(kind, tuple(task.state_names[int(x)] for x in universe),
                                  pre is not None, lp, info.bound, f.expected_steps_worst,
                                  f.worst_case_steps, f.p_reach_worst, info.n_modes,
                                  info.n_fallback)
    return out, "; ".join(notes)


def _universe_subsets(task: Task, universe: np.ndarray) -> _Subsets:
    if len(universe) > MAX_UNIVERSE_STATES:
        raise ParameterError(
            f"task {task.name!r}: {len(universe)} non-goal states are reachable from the start; "
            f"a non-singleton cover plans every subset of them, expected at most "
            f"{MAX_UNIVERSE_STATES}")
    return _plan_subsets(task, KnowledgeSpace(task), universe)


def _run_cover(task: Task, kind: str | GuessCover, universe: np.ndarray, sb: _Subsets | None, *,
               tol: float, max_states: int | None) -> tuple[Plan, CoverLP]:
    """The cover's strategy, its induced product and figures; and the cover of U that is run."""
    if isinstance(kind, GuessCover):
        gs = Guesser(task, max_states, multi=False, cover=kind)
        lab = kind.labels.astype(np.float64)
        w = kind.weights / kind.weights.sum()
        A = gs.ks.unpack(kind.bits)[:, universe]
        nm = [tuple(task.state_names[int(universe[j])] for j in np.flatnonzero(row)) for row in A]
        lp = _cover(nm, A, lab, w)
    elif kind == "singletons" or len(universe) == 0:  # (no non-goal state: nothing to guess)
        gs = Guesser(task, max_states, multi=False)
        ok = gs.x_ok[universe]
        xs = universe[ok]
        nm = [(task.state_names[int(x)],) for x in xs]
        A = np.eye(len(universe), dtype=bool)[ok]
        lab = gs.x_label[xs].astype(np.float64)
        lp = (_cover(nm, A, lab, np.full(len(xs), 1.0 / len(xs))) if len(xs) else
              CoverLP((), (), (), 0.0, 0.0, float("inf")))
    else:
        assert sb is not None
        S, q, _ = _choose_covers(sb)[kind]
        lp = _cover_lp(sb, S, q)
        # sets of zero LP weight are never drawn; uniform weights as ones (renormalised exactly)
        use = q > 1e-12
        w = np.ones(int(use.sum())) if kind == "uniform-maximal" else q[use]
        cover = GuessCover(kind, sb.bits(S[use]), w, sb.lab_all[S[use]].copy(), sb.graph)
        gs = Guesser(task, max_states, multi=False, cover=cover)
    built = gs.build()
    info = built.info
    # the executed bound k * tau (for uniform singletons tau = M, so this is M k)
    info = replace(info, bound=float(info.k) * info.tau if info.M else float(info.k),
                   cover=kind.name if isinstance(kind, GuessCover) else kind)
    ind = induce_product(task, built.strategy, max_states=max_states)
    plan = Plan(task, "guess", True, built.strategy, info.bound, evaluate(ind, tol=tol),
                built.table, guessing=info, induced=ind)
    return plan, lp


def plan_cover_guessing(task: Task, cover: str | GuessCover = "lp-budget", *,
                        max_states: int | None = None, tol: float = 1e-9) -> Plan:
    """Run a guessing cover as a strategy (thesis §3.9, §4.2.1; the construction is ours).

    At the true knowledge state ``T`` (after the step's reading; at K0 and whenever the pending
    guess is refuted: inconsistent, or claiming the goal while T does not), draw a set ``S`` of
    the cover among those meeting ``T``, with probability ``q_S / Σ_{S' ∩ T ≠ ∅} q_{S'}``, and run
    the guaranteed plan of ``S ∩ T`` while tracking ``T``; a guessed action that does not apply at
    every state of ``T`` is not used (its guess is dropped and the others renormalised).  The
    code is that of :func:`jostle.planning.guessing.plan_guessing`, generalised: ``"singletons"``
    gives the same strategy and figures.

    Parameters
    ----------
    task : Task
    cover : {"singletons", "uniform-maximal", "lp-maximal", "lp-budget"} or GuessCover
        The cover of the universe ``U`` (the non-goal states reachable from K0), chosen as in
        :func:`select_cover`: singletons with a plan (uniform), inclusion-maximal guaranteed sets
        (uniform or SELECT-LP weights), or the best plan-length budget (LP weights); or a custom
        :class:`~jostle.planning.guesser.GuessCover`.
    max_states : int, optional
        Limit on modes and product states.
    tol : float
        Certified tolerance of the analysis.

    Returns
    -------
    Plan
        ``kind="guess"``; ``guessing.cover`` names the cover; ``planner_bound`` is the executed
        bound ``k * tau`` (``k`` the longest guessed plan, ``1 / tau`` the least chance of a right
        guess over the true knowledge states where a guess is made), at most ``k τ*(U)``.

    Raises
    ------
    ParameterError
        Unknown cover; more than 20 states in ``U`` for a non-singleton cover (every subset is
        planned); a state of ``U`` in no guaranteed set; a reachable knowledge state no set of
        the cover meets.

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_cover_guessing(jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements"))
    >>> p.planner_bound, round(p.figures.expected_steps_worst, 9)   # 5/3: keys without replacement
    (2.0, 1.666666667)
    """
    if not isinstance(cover, GuessCover):
        check_choice("cover", cover, COVER_KINDS)
    universe = _universe(task)
    sb = None
    if not isinstance(cover, GuessCover) and cover != "singletons" and len(universe):
        sb = _universe_subsets(task, universe)
    plan, _ = _run_cover(task, cover, universe, sb, tol=tol, max_states=max_states)
    return plan
