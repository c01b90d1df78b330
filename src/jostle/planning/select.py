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
  maximal sets with ``ℓ <= h``, LP weights, bound ``h τ*_h``; the best budget is reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle.errors import ParameterError
from jostle.model.task import Task
from jostle.planning.guaranteed import _INF, _label, explore_knowledge
from jostle.strategy.knowledge import KnowledgeSpace

__all__ = ["CoverLP", "SelectCover", "select_cover", "select_lp"]

#: Largest number of non-goal states of K whose subsets are enumerated.
MAX_COVER_STATES = 16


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
    """

    knowledge: tuple[str, ...]
    n_guaranteed_sets: int
    uniform_singletons: CoverLP
    maximal_uniform: CoverLP
    maximal_lp: CoverLP
    best_budget: CoverLP
    budget: float = field(default=float("inf"))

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
                "best_budget": self.best_budget.to_dict(), "budget": self.budget}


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
                   cov, k, k / cov)


def _maximal(fin: np.ndarray, m: int) -> np.ndarray:
    """Subsets (as int masks, indexed by mask) of ``fin`` with no strict superset in ``fin``."""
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


def select_cover(task: Task, knowledge: list[str] | tuple[str, ...] | None = None) -> SelectCover:
    """Guessing covers of a knowledge state by guaranteed sets, with SELECT-LP weights (§4.2.1).

    Parameters
    ----------
    task : Task
    knowledge : sequence of str, optional
        The (prior) knowledge state to cover; by default K0.  Its goal states are left out.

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
    """
    ks = KnowledgeSpace(task)
    if knowledge is None:
        K = ks.start_bits[None, :]
    else:
        K = ks.from_names(knowledge)
    mask = ks.unpack(K)[0] & ~np.asarray(task.goal, bool)
    elems = np.flatnonzero(mask)
    m = len(elems)
    if m == 0:
        raise ParameterError("select_cover: the knowledge state has no non-goal state to cover")
    if m > MAX_COVER_STATES:
        raise ParameterError(
            f"select_cover: the knowledge state has {m} non-goal states; expected at most "
            f"{MAX_COVER_STATES} (every subset is planned)")
    ints = np.arange(1, 1 << m, dtype=np.int64)
    bits = ((ints[:, None] >> np.arange(m)[None, :]) & 1).astype(bool)  # (2^m - 1, m)
    sub = np.zeros((len(ints), ks.n_states), dtype=bool)
    sub[:, elems] = bits
    g = explore_knowledge(task, space=ks, starts=ks.pack(sub))
    pl, _, _ = _label(g)
    lab_all = np.full(1 << m, _INF, dtype=np.int64)
    lab_all[ints] = pl[:len(ints)]
    fin = lab_all != _INF
    state_names = task.state_names
    kn = tuple(state_names[int(x)] for x in elems)
    if not (bits[fin[ints]].any(axis=0)).all():
        bad = kn[int(np.flatnonzero(~bits[fin[ints]].any(axis=0))[0])]
        raise ParameterError(
            f"task {task.name!r}: state {bad!r} of the knowledge state lies in no set with a "
            "guaranteed plan, so no guess covers it (thesis §3.2.7)")

    def named(sel: np.ndarray) -> tuple[list[tuple[str, ...]], np.ndarray, np.ndarray]:
        S = np.flatnonzero(sel)
        A = ((S[:, None] >> np.arange(m)[None, :]) & 1).astype(bool)
        nm = [tuple(kn[j] for j in np.flatnonzero(row)) for row in A]
        return nm, A, lab_all[S].astype(np.float64)

    single = np.zeros(1 << m, dtype=bool)
    single[1 << np.arange(m)] = True
    nm, A, lab = named(single & fin)
    uni = _cover(nm, A, lab, np.full(len(nm), 1.0 / len(nm)))
    mx = _maximal(fin, m)
    nm, A, lab = named(mx)
    mx_uni = _cover(nm, A, lab, np.full(len(nm), 1.0 / len(nm)))
    q, _ = select_lp(A)
    mx_lp = _cover(nm, A, lab, q)
    best: CoverLP | None = None
    best_h = float("inf")
    for h in np.unique(lab_all[fin]):  # loop over distinct plan lengths (budgets)
        fh = fin & (lab_all <= h)
        if not bits[fh[ints]].any(axis=0).all():
            continue
        nm, A, lab = named(_maximal(fh, m))
        q, _ = select_lp(A)
        c = _cover(nm, A, lab, q)
        if best is None or c.bound < best.bound - 1e-12:
            best, best_h = c, float(h)
    if best is None:  # pragma: no cover - the full budget always covers (checked above)
        raise ParameterError(f"task {task.name!r}: no budgeted cover found")
    return SelectCover(kn, int(fin.sum()), uni, mx_uni, mx_lp, best, best_h)
