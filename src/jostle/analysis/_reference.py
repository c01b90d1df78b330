"""Slow, obviously-correct reference analyses, for cross-checks of the fast engine only.

Nothing here is meant for real use: every quantity is computed by brute force in Python loops and
exact rational arithmetic (:class:`fractions.Fraction`), so that the sparse, vectorised kernels of
:mod:`jostle.analysis.qualitative` and :mod:`jostle.analysis.expected` can be tested against a
version whose correctness can be checked by reading it (design §2.11, "fast against reference").

The method
----------
An induced model (design §1.5) leaves three kinds of choice to the adversary at a state ``s``: a
sensor choice ``j`` (which sensor row produces the reading), then, after the robot's coins have
picked an action ``a`` with probability ``w(j, a)``, a row of the pair ``(s, a)``; chance then picks
the next state from that row.  As a finite MDP whose decision points are the states (sensor choice)
and the pairs (row), a *memoryless deterministic* adversary is one sensor choice per state and one
row per pair.  For the objectives computed here memoryless deterministic adversaries suffice in
finite MDPs:

* minimal and maximal reachability probabilities (Pmin, Pmax) are attained by memoryless
  deterministic schedulers (C. Baier and J.-P. Katoen, *Principles of Model Checking*, MIT Press,
  2008, §10.6.1, reachability probabilities in MDPs);
* maximal and minimal expected total cost to the goal (stochastic shortest paths with cost 1 per
  step) are attained by stationary deterministic policies (D. P. Bertsekas and J. N. Tsitsiklis,
  "An analysis of stochastic shortest path problems", *Math. Oper. Res.* 16(3), 1991; M. L.
  Puterman, *Markov Decision Processes*, Wiley, 1994, ch. 7, the expected total-reward
  criterion); where some adversary misses the goal with positive probability the worst case is
  ``+inf``, and such an adversary can itself be taken memoryless deterministic (Pmin above);
* "surely" (every run reaches the goal, whatever the adversary and the coins) fails exactly when
  the graph of all possible moves contains a goal-avoiding lasso from the state, and a simple lasso
  is realised by one memoryless deterministic adversary (each state on it used once).

So :func:`reference` enumerates *all* such adversaries (the product over non-goal states of their
sensor choices times the product over executed pairs of their rows; pairs the strategy never
executes are left out, as their row cannot matter), builds each one's Markov chain as dense
dictionaries, and evaluates it exactly:

* the states that can reach the goal (a backward graph search); on them the reach probabilities
  solve ``x_s = sum_t P(s, t) x_t`` with ``x = 1`` on the goal, by exact Gauss-Jordan elimination;
  ``x = 0`` elsewhere;
* the states reaching the goal with probability 1 are those all of whose reachable states can
  reach the goal (a finite-chain fact, decided on the graph); there the expected robot steps solve
  ``E_s = 1 + sum_t P(s, t) E_t`` exactly; elsewhere they are infinite;
* the surely-reaching states are the least fixpoint "goal, or every successor surely reaching".

Worst case is the maximum over adversaries, best case the minimum (infinite policies count as
``+inf`` in both), and the qualitative sets follow from their definitions (``sure``; Pmin = 1;
Pmin > 0; Pmax > 0; Pmax = 1).  The cost is exponential: more than ``max_policies`` adversaries
(default 20000) raise :class:`~jostle.errors.ParameterError`.

Goal states are absorbing (cost 0, no choice); a state where no action applies (a dead end) stays
put forever, as in :func:`jostle.induced.induce`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from jostle.errors import ModelValidationError, ParameterError
from jostle.induced import InducedModel
from jostle.model.sparse import STAY_ACTION

__all__ = ["MAX_POLICIES", "AdversaryValues", "ReferenceResult", "count_policies",
           "evaluate_adversary", "reference"]

#: Default limit on the number of memoryless deterministic adversaries :func:`reference` enumerates.
MAX_POLICIES = 20_000

_Row = dict[int, Fraction]


@dataclass(frozen=True)
class _Dense:
    """Dense per-state structure of an induced model, built in Python loops.

    ``choices[s]`` lists the sensor choices of state ``s``, each a list ``[(pair, weight), ...]``
    of the pairs the robot's coins execute; ``rows[pair]`` the adversary's candidate rows of that
    pair, each ``{next_state: probability}``.  Goal states have no choices (absorbing).
    """

    n: int
    goal: tuple[bool, ...]
    choices: tuple[tuple[tuple[tuple[int, Fraction], ...], ...], ...]
    rows: Mapping[int, tuple[_Row, ...]]


def _frac(x: float) -> Fraction:
    """The exact value of a float64 (no rounding, no denominator limit)."""
    return Fraction(float(x))


def _normalised(d: dict[int, Fraction], what: str) -> dict[int, Fraction]:
    """``d`` scaled to sum to exactly 1 (float data may miss by rounding; exact data must not)."""
    tot = sum(d.values(), Fraction(0))
    if tot <= 0:
        raise ModelValidationError(f"{what}: weights sum to {float(tot)!r}; expected 1")
    if abs(float(tot) - 1.0) > 1e-9:
        raise ModelValidationError(f"{what}: weights sum to {float(tot)!r}; expected 1")
    return {k: v / tot for k, v in d.items()}


def _model_rows(ind: InducedModel, *, exact: bool) -> dict[int, tuple[_Row, ...]]:
    """Candidate rows of every pair, from the task's exact probabilities or the float ones."""
    m = ind.model
    px = ind.task.prob_exact if exact else None
    out: dict[int, tuple[_Row, ...]] = {}
    for p in range(m.n_pairs):
        rows: list[_Row] = []
        for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
            row: _Row = {}
            for k in range(int(m.row_ptr[r]), int(m.row_ptr[r + 1])):
                t = int(m.succ[k])
                row[t] = row.get(t, Fraction(0)) + (px[k] if px is not None else _frac(m.prob[k]))
            rows.append(_normalised(row, f"row {r}"))
        out[p] = tuple(rows)
    return out


def _choices_from_W(ind: InducedModel, s: int) -> list[list[tuple[int, Fraction]]]:
    """Sensor choices of ``s`` as read from the induced model's float W matrix."""
    W = ind.W
    out = []
    for j in range(int(ind.sc_ptr[s]), int(ind.sc_ptr[s + 1])):
        d = {int(W.indices[k]): _frac(W.data[k]) for k in range(int(W.indptr[j]),
                                                                 int(W.indptr[j + 1]))
             if W.data[k] != 0}
        out.append(sorted(_normalised(d, f"sensor choice {j} of state {s}").items()))
    return out


def _choices_from_strategy(ind: InducedModel, s: int) -> list[list[tuple[int, Fraction]]]:
    """Sensor choices of ``s`` rebuilt from the task, its sensor and the strategy (exact data)."""
    task = ind.task
    m = task.model
    strat = ind.strategy
    sensor = task.sensor
    if strat is None or sensor is None:
        raise ParameterError("exact reference needs the induced model's strategy and sensor")
    tab = strat.table

    def policy_row(i: int) -> dict[int, Fraction]:
        """The strategy's action distribution for information value ``i``."""
        if strat.table_exact is not None:
            return {a: w for (ii, a), w in strat.table_exact.items() if ii == i and w != 0}
        return {int(tab.indices[k]): _frac(tab.data[k])
                for k in range(int(tab.indptr[i]), int(tab.indptr[i + 1])) if tab.data[k] != 0}

    if strat.information == "state":
        info_dists: list[dict[int, Fraction]] = [{s: Fraction(1)}]  # the state is known
    else:
        info_dists = []
        for j in range(int(sensor.state_ptr[s]), int(sensor.state_ptr[s + 1])):
            d: dict[int, Fraction] = {}
            for e in range(int(sensor.row_ptr[j]), int(sensor.row_ptr[j + 1])):
                pe = (sensor.prob_exact[e] if sensor.prob_exact is not None
                      else _frac(sensor.prob[e]))
                r = int(sensor.reading[e])
                d[r] = d.get(r, Fraction(0)) + pe
            info_dists.append(d)
    out = []
    for d in info_dists:
        acts: dict[int, Fraction] = {}
        for info, pinfo in d.items():
            for a, w in policy_row(info).items():
                acts[a] = acts.get(a, Fraction(0)) + pinfo * w
        where = f"strategy {strat.name!r} in state {task.state_names[s]!r}"
        if not acts:
            raise ModelValidationError(f"{where} gives no action")
        pairs: dict[int, Fraction] = {}
        for a, w in acts.items():
            try:
                pairs[m.pair_index(s, a)] = w
            except KeyError:
                raise ModelValidationError(
                    f"{where} puts mass on action {task.action_names[a]!r}, which does not "
                    "apply there") from None
        if strat.table_exact is not None and (sensor.prob_exact is not None
                                              or strat.information == "state"):
            if sum(pairs.values(), Fraction(0)) != 1:
                raise ModelValidationError(f"{where}: action weights do not sum to 1")
        out.append(sorted(_normalised(pairs, where).items()))
    return out


def _dense(ind: InducedModel, *, exact: bool) -> _Dense:
    """The dense per-state structure (sensor choices -> executed pairs -> candidate rows)."""
    m = ind.model
    n = m.n_states
    goal = tuple(bool(g) for g in ind.goal)
    if exact and ind.model is not ind.task.model:
        raise ParameterError("exact reference needs an induced model over the task's own model")
    rows = _model_rows(ind, exact=exact)
    choices: list[tuple[tuple[tuple[int, Fraction], ...], ...]] = []
    for s in range(n):
        if goal[s]:
            choices.append(())
            continue
        if m.pair_action[m.state_ptr[s]] == STAY_ACTION:  # dead end: stays put forever
            stay = int(m.state_ptr[s])
            choices.append((((stay, Fraction(1)),),))
            continue
        sc = _choices_from_strategy(ind, s) if exact else _choices_from_W(ind, s)
        choices.append(tuple(tuple(c) for c in sc))
    return _Dense(n, goal, tuple(choices), rows)


def _decision_points(d: _Dense) -> tuple[list[int], list[int]]:
    """(non-goal states, executed pairs): the places where a deterministic adversary decides."""
    states = [s for s in range(d.n) if not d.goal[s]]
    pairs = sorted({p for s in states for c in d.choices[s] for p, w in c if w > 0})
    return states, pairs


def _n_policies(d: _Dense) -> int:
    states, pairs = _decision_points(d)
    count = 1
    for s in states:
        count *= len(d.choices[s])
    for p in pairs:
        count *= len(d.rows[p])
    return count


def count_policies(ind: InducedModel) -> int:
    """Number of memoryless deterministic adversaries :func:`reference` would enumerate.

    Parameters
    ----------
    ind : InducedModel

    Returns
    -------
    int
        The product over non-goal states of their sensor choices and over executed pairs of their
        candidate rows.
    """
    return _n_policies(_dense(ind, exact=False))


# -- one Markov chain, exactly ---------------------------------------------------------------------
def _solve(A: list[list[Fraction]], b: list[Fraction]) -> list[Fraction]:
    """Solve ``A x = b`` exactly by Gauss-Jordan elimination (A non-singular)."""
    n = len(b)
    M = [[*A[i], b[i]] for i in range(n)]
    for col in range(n):
        piv = next((r for r in range(col, n) if M[r][col] != 0), None)
        if piv is None:
            raise ArithmeticError("singular system in the reference solver")
        M[col], M[piv] = M[piv], M[col]
        inv = 1 / M[col][col]
        M[col] = [v * inv for v in M[col]]
        for r in range(n):
            f = M[r][col]
            if r != col and f != 0:
                M[r] = [a - f * c for a, c in zip(M[r], M[col])]
    return [M[i][n] for i in range(n)]


@dataclass(frozen=True)
class _ChainResult:
    reach: list[Fraction]
    steps: list[Fraction | None]  # None: infinite (reach probability < 1)
    sure: list[bool]
    can_reach: list[bool]
    almost_sure: list[bool]


def _evaluate_chain(P: list[dict[int, Fraction]], goal: Sequence[bool]) -> _ChainResult:
    """Reach probabilities, expected steps and surely-reaching states of one Markov chain.

    ``P[s]`` is the distribution of the next state from ``s`` (ignored for goal states, which
    absorb).
    """
    n = len(P)
    succ = [[t for t, p in P[s].items() if p > 0] if not goal[s] else [] for s in range(n)]
    pred: list[list[int]] = [[] for _ in range(n)]
    for s in range(n):
        for t in succ[s]:
            pred[t].append(s)
    # states that can reach the goal: backward search
    can = list(goal)
    stack = [s for s in range(n) if goal[s]]
    while stack:
        t = stack.pop()
        for s in pred[t]:
            if not can[s]:
                can[s] = True
                stack.append(s)
    # probability 1: every state reachable from s can reach the goal, i.e. s cannot reach a
    # state that cannot reach the goal (a finite-chain fact)
    bad = [not c for c in can]
    stack = [s for s in range(n) if bad[s]]
    while stack:
        t = stack.pop()
        for s in pred[t]:
            if not bad[s] and not goal[s]:
                bad[s] = True
                stack.append(s)
    a_s = [not b for b in bad]
    # surely: least fixpoint of "goal, or every successor surely"
    sure = list(goal)
    changed = True
    while changed:
        changed = False
        for s in range(n):
            if not sure[s] and succ[s] and all(sure[t] for t in succ[s]):
                sure[s] = changed = True
    # reach probabilities on the states that can reach the goal
    T = [s for s in range(n) if can[s] and not goal[s]]
    pos = {s: k for k, s in enumerate(T)}
    A = [[Fraction(0)] * len(T) for _ in T]
    b = [Fraction(0)] * len(T)
    for k, s in enumerate(T):
        A[k][k] += 1
        for t, p in P[s].items():
            if goal[t]:
                b[k] += p
            elif t in pos:
                A[k][pos[t]] -= p
    x = _solve(A, b)
    reach = [Fraction(1) if goal[s] else (x[pos[s]] if s in pos else Fraction(0))
             for s in range(n)]
    # expected steps on the probability-1 states (closed: their successors are such states too)
    F = [s for s in range(n) if a_s[s] and not goal[s]]
    posF = {s: k for k, s in enumerate(F)}
    A = [[Fraction(0)] * len(F) for _ in F]
    b = [Fraction(1)] * len(F)
    for k, s in enumerate(F):
        A[k][k] += 1
        for t, p in P[s].items():
            if t in posF:
                A[k][posF[t]] -= p
    e = _solve(A, b)
    steps: list[Fraction | None] = [
        Fraction(0) if goal[s] else (e[posF[s]] if s in posF else None) for s in range(n)]
    return _ChainResult(reach, steps, sure, can, a_s)


# -- the result ------------------------------------------------------------------------------------
def _inf_array(vals: Sequence[Fraction | None]) -> np.ndarray:
    return np.array([np.inf if v is None else float(v) for v in vals], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class ReferenceResult:
    """Brute-force analysis of an induced model over all memoryless deterministic adversaries.

    Attributes
    ----------
    state_names : tuple of str
    start : ndarray of bool, shape (n_states,)
        The start knowledge state (the adversary picks the start in it).
    exact : bool
        Whether the probabilities came from the task's and strategy's exact rationals (True) or
        from the float64 arrays of the induced model, each read exactly (False).
    n_policies : int
        The number of adversaries enumerated.
    p_min, p_max : tuple of Fraction
        Minimal / maximal probability of ever reaching the goal, per state.
    worst, best : tuple of (Fraction or None)
        Maximal / minimal expected robot steps to the goal, per state; ``None`` means infinite
        (some adversary, resp. every adversary, leaves the goal unreached with positive
        probability).
    sure, almost_sure, positive, possible, almost_sure_some : ndarray of bool
        Every run reaches the goal; Pmin = 1; Pmin > 0; Pmax > 0; Pmax = 1.
    """

    state_names: tuple[str, ...]
    start: np.ndarray
    exact: bool
    n_policies: int
    p_min: tuple[Fraction, ...]
    p_max: tuple[Fraction, ...]
    worst: tuple[Fraction | None, ...]
    best: tuple[Fraction | None, ...]
    sure: np.ndarray = field(repr=False)
    almost_sure: np.ndarray = field(repr=False)
    positive: np.ndarray = field(repr=False)
    possible: np.ndarray = field(repr=False)
    almost_sure_some: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        n = len(self.state_names)
        for name in ("p_min", "p_max", "worst", "best"):
            if len(getattr(self, name)) != n:
                raise ModelValidationError(f"ReferenceResult.{name} has {len(getattr(self, name))} "
                                           f"entries; expected {n}")
        for name in ("start", "sure", "almost_sure", "positive", "possible", "almost_sure_some"):
            arr = np.array(getattr(self, name), dtype=bool)
            if arr.shape != (n,):
                raise ModelValidationError(f"ReferenceResult.{name} has shape {arr.shape}; "
                                           f"expected ({n},)")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def worst_values(self) -> np.ndarray:
        """:attr:`worst` as float64 with ``inf``."""
        return _inf_array(self.worst)

    @property
    def best_values(self) -> np.ndarray:
        """:attr:`best` as float64 with ``inf``."""
        return _inf_array(self.best)

    @property
    def p_min_values(self) -> np.ndarray:
        """:attr:`p_min` as float64."""
        return _inf_array(self.p_min)

    @property
    def p_max_values(self) -> np.ndarray:
        """:attr:`p_max` as float64."""
        return _inf_array(self.p_max)

    @property
    def start_worst(self) -> Fraction | None:
        """Worst expected steps over the start knowledge state (None if infinite)."""
        vals = [self.worst[i] for i in np.flatnonzero(self.start)]
        if any(v is None for v in vals):
            return None
        return max(v for v in vals if v is not None)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (fractions as strings, infinity as ``"inf"``)."""
        def f(v: Fraction | None) -> str:
            return "inf" if v is None else str(v)
        return {
            "exact": self.exact, "n_policies": self.n_policies,
            "states": {name: {"p_min": f(self.p_min[i]), "p_max": f(self.p_max[i]),
                              "worst": f(self.worst[i]), "best": f(self.best[i]),
                              "sure": bool(self.sure[i]),
                              "almost_sure": bool(self.almost_sure[i]),
                              "positive": bool(self.positive[i]),
                              "possible": bool(self.possible[i]),
                              "almost_sure_some": bool(self.almost_sure_some[i])}
                       for i, name in enumerate(self.state_names)},
        }


@dataclass(frozen=True)
class AdversaryValues:
    """Exact values of one memoryless deterministic adversary's Markov chain.

    Attributes
    ----------
    reach : tuple of Fraction
        Probability of ever reaching the goal, per state.
    steps : tuple of (Fraction or None)
        Expected robot steps to the goal (``None``: infinite, the reach probability is below 1).
    sure : tuple of bool
        Every run of the chain from the state reaches the goal.
    """

    reach: tuple[Fraction, ...]
    steps: tuple[Fraction | None, ...]
    sure: tuple[bool, ...]

    def __post_init__(self) -> None:
        if not len(self.reach) == len(self.steps) == len(self.sure):
            raise ModelValidationError(
                f"AdversaryValues: lengths differ (reach {len(self.reach)}, steps "
                f"{len(self.steps)}, sure {len(self.sure)})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (fractions as strings, infinity as ``"inf"``)."""
        return {"reach": [str(x) for x in self.reach],
                "steps": ["inf" if x is None else str(x) for x in self.steps],
                "sure": list(self.sure)}


def evaluate_adversary(ind: InducedModel, sc_choice: Sequence[int] | np.ndarray,
                       row_choice: Sequence[int] | np.ndarray, *,
                       exact: bool = False) -> AdversaryValues:
    """Evaluate one memoryless deterministic adversary exactly (slow, for cross-checks).

    Parameters
    ----------
    ind : InducedModel
    sc_choice : array_like of int, shape (n_states,)
        Global sensor-choice index per state (``ind.sc_ptr[s] <= sc_choice[s] < ind.sc_ptr[s+1]``),
        as in :class:`jostle.analysis.expected.AdversaryPolicy`; ignored at goal states.
    row_choice : array_like of int, shape (n_pairs,)
        Global row index per pair (within ``ind.model.pair_ptr[p]:pair_ptr[p+1]``); ignored for
        pairs never executed.
    exact : bool
        As in :func:`reference`.

    Returns
    -------
    AdversaryValues

    Raises
    ------
    ParameterError
        When a choice lies outside its state's or pair's range.
    """
    d = _dense(ind, exact=exact)
    m = ind.model
    sc = [int(x) for x in np.asarray(sc_choice).ravel()]
    rows = [int(x) for x in np.asarray(row_choice).ravel()]
    if len(sc) != d.n or len(rows) != m.n_pairs:
        raise ParameterError(f"sc_choice has {len(sc)} entries and row_choice {len(rows)}; "
                             f"expected {d.n} and {m.n_pairs}")
    P: list[dict[int, Fraction]] = [{} for _ in range(d.n)]
    for s in range(d.n):
        if d.goal[s]:
            continue
        c = sc[s] - int(ind.sc_ptr[s])
        if not 0 <= c < len(d.choices[s]):
            raise ParameterError(f"sc_choice[{s}]={sc[s]}: expected {int(ind.sc_ptr[s])}.."
                                 f"{int(ind.sc_ptr[s + 1]) - 1}")
        for p, w in d.choices[s][c]:
            k = rows[p] - int(m.pair_ptr[p])
            if not 0 <= k < len(d.rows[p]):
                raise ParameterError(f"row_choice[{p}]={rows[p]}: expected "
                                     f"{int(m.pair_ptr[p])}..{int(m.pair_ptr[p + 1]) - 1}")
            for t, pt in d.rows[p][k].items():
                P[s][t] = P[s].get(t, Fraction(0)) + w * pt
    res = _evaluate_chain(P, d.goal)
    return AdversaryValues(tuple(res.reach), tuple(res.steps), tuple(res.sure))


def reference(ind: InducedModel, *, exact: bool = False,
              max_policies: int = MAX_POLICIES) -> ReferenceResult:
    """Analyse ``ind`` by enumerating every memoryless deterministic adversary (slow, exact).

    Parameters
    ----------
    ind : InducedModel
        A small induced model.
    exact : bool
        True: rebuild the action weights from the task, its sensor and the strategy, with their
        exact rationals (task ``prob_exact``, sensor ``prob_exact``, strategy ``table_exact``;
        float data where those are absent), independently of :func:`~jostle.induced.induce`'s
        float ``W``.  False: read the induced model's float64 arrays (``W`` and the rows), each
        value taken exactly and each distribution rescaled to sum to exactly 1.
    max_policies : int
        Refuse models with more adversaries than this.

    Returns
    -------
    ReferenceResult

    Raises
    ------
    ParameterError
        When the model has more than ``max_policies`` memoryless deterministic adversaries.
    ModelValidationError
        When (``exact=True``) the strategy gives no action, or an inapplicable one, at a state.

    Notes
    -----
    Worst and best expected steps are ``max`` and ``min`` over adversaries of the chain's expected
    hitting time, ``+inf`` for a chain whose reach probability from the state is below 1; the
    sufficiency of memoryless deterministic adversaries is discussed in the module docstring.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.3, §2.2.2, §3.6.
    .. [2] C. Baier and J.-P. Katoen, Principles of Model Checking, MIT Press, 2008, §10.6.
    .. [3] D. P. Bertsekas and J. N. Tsitsiklis, An analysis of stochastic shortest path problems,
       Math. Oper. Res. 16(3):580-595, 1991.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> t = jostle.tasks.three_state()
    >>> r = reference(induce(t, uniform(t)), exact=True)
    >>> [str(v) for v in r.worst], r.n_policies
    (['2', '2', '0'], 4)
    """
    if isinstance(max_policies, bool) or not isinstance(max_policies, int) or max_policies < 1:
        raise ParameterError(f"max_policies={max_policies!r}: expected a positive integer")
    d = _dense(ind, exact=exact)
    n_pol = _n_policies(d)
    if n_pol > max_policies:
        raise ParameterError(
            f"model has {n_pol} memoryless deterministic adversaries; the reference enumerates "
            f"at most max_policies={max_policies}")
    states, pairs = _decision_points(d)
    n = d.n
    p_min: list[Fraction] = [Fraction(1)] * n
    p_max: list[Fraction] = [Fraction(0)] * n
    worst: list[Fraction | None] = [Fraction(0)] * n
    best: list[Fraction | None] = [None] * n
    sure = [True] * n
    asure = [True] * n
    pos = [True] * n
    possible = [False] * n
    as_some = [False] * n
    for sc_pick in itertools.product(*(range(len(d.choices[s])) for s in states)):
        choice = dict(zip(states, sc_pick))
        for row_pick in itertools.product(*(range(len(d.rows[p])) for p in pairs)):
            row_of = dict(zip(pairs, row_pick))
            P: list[dict[int, Fraction]] = [{} for _ in range(n)]
            for s in states:
                for p, w in d.choices[s][choice[s]]:
                    for t, pt in d.rows[p][row_of[p]].items():
                        P[s][t] = P[s].get(t, Fraction(0)) + w * pt
            res = _evaluate_chain(P, d.goal)
            for s in range(n):
                p_min[s] = min(p_min[s], res.reach[s])
                p_max[s] = max(p_max[s], res.reach[s])
                e = res.steps[s]
                cur_w = worst[s]
                worst[s] = None if e is None or cur_w is None else max(cur_w, e)
                cur_b = best[s]
                if e is not None:
                    best[s] = e if cur_b is None else min(cur_b, e)
                sure[s] = sure[s] and res.sure[s]
                asure[s] = asure[s] and res.almost_sure[s]
                pos[s] = pos[s] and res.can_reach[s]
                possible[s] = possible[s] or res.can_reach[s]
                as_some[s] = as_some[s] or res.almost_sure[s]
            if exact:  # in exact arithmetic the graph criteria agree with the numbers
                for s in range(n):
                    if (res.reach[s] == 1) != res.almost_sure[s] or \
                            (res.reach[s] > 0) != res.can_reach[s]:
                        raise ArithmeticError(
                            f"reference: state {s} has reach {res.reach[s]} but graph says "
                            f"almost_sure={res.almost_sure[s]}, can_reach={res.can_reach[s]}")
    return ReferenceResult(ind.state_names, np.asarray(ind.start, dtype=bool), exact, n_pol,
                           tuple(p_min), tuple(p_max), tuple(worst), tuple(best),
                           np.array(sure), np.array(asure), np.array(pos), np.array(possible),
                           np.array(as_some))
