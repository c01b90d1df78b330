"""The plan record every planner returns, its typed table rows, and the figures it is reported with.

* :class:`Plan`: a strategy found for a task, the planner's own estimate (``planner_bound``) and
  the analysis engine's figures (:class:`PlanFigures`), its readable table as typed rows
  (:data:`PlanRow`), and the §3.9 ingredients of a guessing strategy (:class:`GuessingInfo`).
* :func:`evaluate`: the analysis engine's figures for any strategy (reach probability and expected
  steps against the worst and best adversary, the 95th percentile of the time to success, and
  the worst case over every adversary and every coin, :func:`worst_case_steps`).  A planner's own
  estimate is tested against these, never reported in their place (design §1.7).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp

from jostle._segments import ranges
from jostle.analysis.distribution import time_to_success
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel
from jostle.model.task import Task
from jostle.planning.andor import UNLABELLED
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["BeliefRow", "CoverGuessRow", "DistributionRow", "GuessRow", "GuessingInfo",
           "KnowledgeRow", "Plan", "PlanFigures", "PlanRow", "distribution_rows", "evaluate",
           "support_graph", "worst_case_steps"]


def support_graph(ind: InducedModel) -> sp.csr_array:
    """The one-step support of an induced model: ``G[x, y] = 1`` when ``y`` can follow ``x``.

    State -> pair (strategy weight > 0) -> every adversary row -> every successor; shape
    (n_states, n_states), 0/1 entries.
    """
    m = ind.model
    n = ind.n_states
    Wb = sp.csr_array((np.ones(ind.W.nnz), ind.W.indices, ind.W.indptr), shape=ind.W.shape)
    S = sp.csr_array((np.ones(len(ind.sc_state)), (ind.sc_state, np.arange(len(ind.sc_state)))),
                     shape=(n, len(ind.sc_state)))
    R = sp.csr_array((np.ones(m.n_rows), (m.row_pair, np.arange(m.n_rows))),
                     shape=(m.n_pairs, m.n_rows))
    E = sp.csr_array((np.ones(m.nnz), m.succ, m.row_ptr), shape=(m.n_rows, n))
    G = sp.csr_array(S @ Wb @ R @ E)
    return sp.csr_array((np.ones(G.nnz), G.indices, G.indptr), shape=G.shape)


def worst_case_steps(ind: InducedModel) -> np.ndarray:
    """Worst case over every adversary *and every coin* of the robot steps to the goal.

    Every positive-probability outcome (sensor choice and reading, the strategy's draw, the
    adversary's row, chance's successor) is treated as adversarial: ``L(x) = 0`` on the goal and
    ``L(x) = 1 + max`` over the possible successors, finite exactly where no cycle of non-goal
    states is reachable.  Computed by peeling (Kahn's algorithm on the reversed support graph),
    linear in the model.  A guaranteed strategy with bound ``k`` must give ``L ≤ k`` on the start.

    Returns
    -------
    ndarray of float64, shape (n_states,)
    """
    n = ind.n_states
    G = support_graph(ind)
    goal = np.asarray(ind.goal, bool)
    # goal states are absorbing: drop their out-edges
    out_deg = np.where(goal, 0, np.diff(G.indptr)).astype(np.int64)
    GT = sp.csr_array(G.T)
    label = np.full(n, UNLABELLED, dtype=np.int64)
    label[goal] = 0
    level = np.flatnonzero(goal)
    t = 0
    while len(level):
        _, e = ranges(GT.indptr[level], GT.indptr[level + 1])
        src = GT.indices[e].astype(np.int64)
        src = src[~goal[src]]
        u, c = np.unique(src, return_counts=True)
        out_deg[u] -= c
        done = u[(out_deg[u] == 0) & (label[u] == UNLABELLED)]
        label[done] = t + 1
        level = done
        t += 1
    return np.where(label == UNLABELLED, np.inf, label.astype(np.float64))


@dataclass(frozen=True)
class PlanFigures:
    """The analysis engine's figures for a strategy, from the start (the adversary picks it).

    Attributes
    ----------
    p_reach_worst : float
        Probability of reaching the goal against the worst adversary.
    expected_steps_worst, expected_steps_best : float
        Expected robot steps against the worst / best adversary (worst over the start states).
    p95_worst : float
        95th percentile of the time to success under the worst adversary (``inf`` when the goal
        may be missed or the horizon is too short).
    worst_case_steps : float
        Worst case over every adversary and coin (:func:`worst_case_steps`): the guaranteed bound.
    n_induced_states : int
    """

    p_reach_worst: float
    expected_steps_worst: float
    expected_steps_best: float
    p95_worst: float
    worst_case_steps: float
    n_induced_states: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {"p_reach_worst": self.p_reach_worst,
                "expected_steps_worst": self.expected_steps_worst,
                "expected_steps_best": self.expected_steps_best, "p95_worst": self.p95_worst,
                "worst_case_steps": self.worst_case_steps,
                "n_induced_states": self.n_induced_states}


def evaluate(ind: InducedModel, *, tol: float = 1e-9, p95: bool = True) -> PlanFigures:
    """Compute a strategy's figures on its induced model (design §1.6).

    Parameters
    ----------
    ind : InducedModel
        From :func:`jostle.induced.induce` or :func:`jostle.induced_product.induce_product`.
    tol : float
        Certified relative tolerance of the expected steps.
    p95 : bool
        Also compute the 95th percentile of the time to success (worst adversary).

    Returns
    -------
    PlanFigures
    """
    q = qualitative(ind)
    worst = expected_steps(ind, adversary="worst", tol=tol, qual=q)
    best = expected_steps(ind, adversary="best", tol=tol, qual=q)
    reach = reach_probability(ind, tol=tol, qual=q)
    start = np.asarray(ind.start, bool)
    best_start = float(best.values[start].max())
    p = float("inf")
    if p95 and np.isfinite(worst.start):
        try:
            p = time_to_success(ind, qual=q).quantile(0.95)
        except ConvergenceError:  # pragma: no cover - reported as unknown
            p = float("inf")
    wc = float(worst_case_steps(ind)[start].max())
    return PlanFigures(reach.start, worst.start, best_start, p, wc, ind.n_states)


# -- the table rows --------------------------------------------------------------------------------
@dataclass(frozen=True, eq=True)
class KnowledgeRow:
    """A guaranteed strategy's entry: at posterior knowledge state ``knowledge`` take ``action``;
    ``label`` is ``ℓ⁺`` there (steps left in the worst case)."""

    knowledge: tuple[str, ...]
    action: str
    label: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form ``{"knowledge": [states], "action", "label"}``."""
        return {"knowledge": list(self.knowledge), "action": self.action, "label": self.label}


@dataclass(frozen=True, eq=True)
class BeliefRow:
    """A belief plan's entry: at posterior ``belief`` (state -> probability) the policy's action
    weights ``actions`` (``action`` the heaviest, ``None`` where none applies) and the belief-MDP
    value ``expected_steps``."""

    belief: Mapping[str, float]
    action: str | None
    actions: Mapping[str, float]
    expected_steps: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form ``{"belief", "action", "actions", "expected_steps"}``."""
        return {"belief": dict(self.belief), "action": self.action, "actions": dict(self.actions),
                "expected_steps": self.expected_steps}


@dataclass(frozen=True, eq=True)
class GuessRow:
    """A singleton guess ``{guess}``: its guaranteed plan's length and first action."""

    guess: str
    plan_steps: float
    first_action: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form ``{"guess", "plan_steps", "first_action"}``."""
        return {"guess": self.guess, "plan_steps": self.plan_steps,
                "first_action": self.first_action}


@dataclass(frozen=True, eq=True)
class CoverGuessRow:
    """A set ``guess`` of a guessing cover: its normalised weight and guaranteed plan's length."""

    guess: tuple[str, ...]
    weight: float
    plan_steps: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form ``{"guess": [states], "weight", "plan_steps"}``."""
        return {"guess": list(self.guess), "weight": self.weight, "plan_steps": self.plan_steps}


@dataclass(frozen=True, eq=True)
class DistributionRow:
    """A stationary strategy's entry: at ``value`` (a state, or a reading) the action
    distribution ``actions`` (action name -> probability)."""

    information: Literal["state", "reading"]
    value: str
    actions: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form ``{"state" | "reading": value, "actions"}``."""
        return {self.information: self.value, "actions": dict(self.actions)}


#: One row of :attr:`Plan.table`.
PlanRow = KnowledgeRow | BeliefRow | GuessRow | CoverGuessRow | DistributionRow


def distribution_rows(task: Task, strat: StationaryStrategy) -> tuple[DistributionRow, ...]:
    """A stationary strategy as rows, one per state (or reading) with a non-empty distribution."""
    labels = task.state_names if strat.information == "state" else task.sensor.readings  # type: ignore[union-attr]
    info: Literal["state", "reading"] = "state" if strat.information == "state" else "reading"
    acts = task.action_names
    coo = strat.table.tocoo()
    out: list[DistributionRow] = []
    for i in range(strat.n_info):
        sel = coo.row == i
        if sel.any():
            out.append(DistributionRow(info, labels[i], {
                acts[int(a)]: float(w) for a, w in zip(coo.col[sel], coo.data[sel])}))
    return tuple(out)


# -- the record ------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class GuessingInfo:
    """The §3.9 bound ingredients of a guessing strategy.

    Attributes
    ----------
    M : int
        Largest number of guess candidates at a reachable true knowledge state.
    k : int
        Longest guaranteed plan among the guesses (largest ``ℓ({x})``).
    bound : float
        ``M * k``, the thesis's bound on the expected steps; for the multi-guess table
        ``max(L_g, M * k)`` (see :func:`jostle.planning.guessing.plan_guessing`).
    n_modes : int
    guaranteed_label : int
        Multi-guess only: ``L_g``, the largest label of a guaranteed entry the table takes at a
        decision point (0 when none, and for plain guessing).
    decisions : tuple of dict
        Multi-guess only: the augmented table at the decision points met (first 1000 distinct
        true knowledge states): ``{"knowledge", "entry": "guarantee"|"guess",
        "guaranteed_label", "guess_bound"}`` (the guess bound is ``M(T) k(T)``, or the global
        threshold when that table was kept).
    cover : str
        The cover the guesses are drawn from (``"singletons"`` unless built by
        :func:`jostle.planning.select.plan_cover_guessing`).
    tau : float
        Largest ``1 / c(T)`` over the true knowledge states where a guess is made, ``c(T)`` the
        least probability, over the non-goal states of T, that the guess contains the true state
        (after any inapplicable guess is dropped; ``inf`` when some state can never be guessed).
        Uniform singletons: ``tau = M``.  The bound of a cover strategy is ``k * tau``.
    n_fallback : int
        Guesses ``S ∩ T`` whose plan would be longer than ``ℓ(S)`` (none when applicability is
        monotone, as in this package), replaced by ``S``'s own posterior (ours).
    selection : dict or None
        Multi-guess with ``improve=True``: how the table was chosen (by exact evaluation: the
        candidates and their figures, the number of evaluations, the flipped decision points,
        why the search stopped).
    """

    M: int
    k: int
    bound: float
    n_modes: int
    guaranteed_label: int = 0
    decisions: tuple[dict[str, Any], ...] = field(default=(), repr=False)
    cover: str = "singletons"
    tau: float = 0.0
    n_fallback: int = 0
    selection: dict[str, Any] | None = field(default=None, repr=False)


@dataclass(frozen=True, eq=False)
class Plan:
    """A strategy found for a task, with the analysis engine's figures.

    Attributes
    ----------
    task : Task
    kind : one of :data:`jostle.planning.dispatch.PLAN_KINDS`
    exists : bool
        Whether a strategy of this kind exists (always True for randomized kinds).
    strategy : StationaryStrategy or FiniteMemoryStrategy or None
    planner_bound : float
        The planner's own estimate (guaranteed: ``ℓ(K0)``; guess: ``M·k``; uniform: ``inf``),
        tested against :attr:`figures`, never reported in their place.
    figures : PlanFigures or None
        ``None`` only when no strategy exists.
    table : tuple of PlanRow
        The strategy, readable: :class:`KnowledgeRow` (guaranteed), :class:`GuessRow` or
        :class:`CoverGuessRow` (guessing), :class:`BeliefRow` (belief), :class:`DistributionRow`
        (uniform, optimal, feedback).
    guessing : GuessingInfo or None
    blocking : tuple of tuple of str
        Certificate of non-existence (guaranteed only).
    induced : InducedModel or None
        The induced model the figures were computed on.
    belief : dict or None
        ``kind="belief"``: the belief-MDP value at the prior, the analysis engine's prior-weighted
        expectation, the number of beliefs and the prior.
    """

    task: Task
    kind: str
    exists: bool
    strategy: StationaryStrategy | FiniteMemoryStrategy | None = field(repr=False)
    planner_bound: float
    figures: PlanFigures | None
    table: tuple[PlanRow, ...] = field(repr=False)
    guessing: GuessingInfo | None = None
    blocking: tuple[tuple[str, ...], ...] = ()
    induced: InducedModel | None = field(default=None, repr=False)
    belief: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable shape of ``jostle plan --json`` (issue 3)."""
        f = self.figures
        inf = float("inf")
        start = ({"p_reach_worst": f.p_reach_worst, "expected_steps_worst": f.expected_steps_worst,
                  "expected_steps_best": f.expected_steps_best} if f is not None else
                 {"p_reach_worst": 0.0, "expected_steps_worst": inf, "expected_steps_best": inf})
        out: dict[str, Any] = {
            "task": self.task.name, "strategy": self.kind, "exists": self.exists,
            "worst_case_bound": f.worst_case_steps if f is not None else inf,
            "start": start, "table": [r.to_dict() for r in self.table],
            "planner_bound": self.planner_bound,
        }
        if f is not None:
            out["figures"] = f.to_dict()
        if self.guessing is not None:
            out["guessing"] = {"M": self.guessing.M, "k": self.guessing.k,
                               "bound_Mk": self.guessing.bound, "n_modes": self.guessing.n_modes,
                               "guaranteed_label": self.guessing.guaranteed_label}
            if self.guessing.cover != "singletons":
                out["guessing"].update(cover=self.guessing.cover, tau=self.guessing.tau,
                                       n_fallback=self.guessing.n_fallback)
            if self.guessing.selection is not None:
                out["guessing"]["selection"] = self.guessing.selection
            if self.kind == "multiguess":
                out["augmented_table"] = list(self.guessing.decisions)
        if self.blocking:
            out["blocking"] = [list(b) for b in self.blocking]
        if self.belief is not None:
            out["belief"] = dict(self.belief)
        return out
