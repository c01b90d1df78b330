"""Bayes-optimal planning over beliefs: a POMDP on the beliefs reachable from a prior (§3.2.3, §3.2.6).

With probabilistic actions and a probabilistic sensor (no adversary anywhere) the robot's knowledge
is a *belief*, the posterior ``b`` over the states given everything it has read and done, updated by
the Bayes filter ``b⁺(x') ∝ p(σ | x') Σ_x P(x' | x, a) b(x)`` (thesis-notes.md §3.2.6).  The least
expected number of steps is a dynamic programme over beliefs (thesis-notes.md §3.2.3: "probabilistic
sensors give a POMDP").  Belief space is a continuum, but from one prior only countably many beliefs
are reachable, and for many tasks only finitely many (keys in the dark, figure 1.17 with
probabilistic branches, perfect sensing).  :func:`plan_belief` explores them, solves the belief MDP
with the stochastic-shortest-path planner :func:`jostle.planning.optimal.plan_min_expected`, and
turns its optimal policy into a :class:`~jostle.strategy.finite.FiniteMemoryStrategy` whose modes are
the beliefs, which the analysis engine then evaluates on the task itself.

The construction (the prior, the cost conditioned on ¬G, the timing of readings and actions,
applicability, the deduplication of beliefs) is set out in :mod:`jostle.planning.belief_graph`,
which explores the beliefs; this module solves the belief MDP and turns its policy into a strategy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._atomic import json_safe
from jostle._segments import ranges
from jostle.analysis.expected import expected_steps
from jostle.errors import ModelValidationError, ParameterError
from jostle.induced_product import ProductModel, induce_product
from jostle.model.builders import from_coo
from jostle.model.task import Sensor, Task
from jostle.planning.belief_graph import BeliefGraph, explore_beliefs
from jostle.planning.optimal import plan_min_expected
from jostle.planning.plan import BeliefRow, PlanFigures, evaluate
from jostle.strategy.finite import FiniteMemoryStrategy

__all__ = ["BeliefPlan", "belief_mdp", "belief_strategy", "plan_belief"]

#: Modes get readable belief labels up to this many modes and this many listed probabilities.
_MAX_LABELS = 20_000
_MAX_LABEL_ENTRIES = 200_000


def belief_mdp(graph: BeliefGraph) -> Task:
    """The belief MDP as a fully observable jostle Task.

    States ``b0 .. b{n_posts-1}`` are the posterior beliefs and ``goal`` the terminal one; the pair
    (posterior, action) has one row: the goal with the probability of entering G, and each
    posterior of the next prior with (1 - that) times the reading's probability.  The start is the
    set of posteriors after the first reading (or the goal when the prior lies in G).  Perfect
    sensing: the belief is known.
    """
    task = graph.task
    P = graph.n_posts
    na = task.model.n_actions
    src = graph.act_source
    act = graph.act_action
    pr = graph.act_prior
    g = graph.act_goal
    live = pr >= 0
    own, e = ranges(graph.sense_ptr[pr[live]], graph.sense_ptr[pr[live] + 1])
    li = np.flatnonzero(live)[own]
    put_goal = g > 0
    s_ = np.concatenate([src[put_goal], src[li]])
    a_ = np.concatenate([act[put_goal], act[li]])
    t_ = np.concatenate([np.full(int(put_goal.sum()), P), graph.sense_post[e]])
    p_ = np.concatenate([g[put_goal], (1.0 - g[li]) * graph.sense_prob[e]])
    names = [f"b{i}" for i in range(P)] + ["goal"]
    model = from_coo(P + 1, na, s_, a_, np.zeros(len(s_), dtype=np.int64), t_, p_, atol=1e-9,
                     state_names=names, action_names=task.action_names, sum_duplicates=True)
    goal = np.zeros(P + 1, dtype=bool)
    goal[P] = True
    start = np.zeros(P + 1, dtype=bool)
    sp0, _ = graph.start_posts()
    start[sp0] = True
    if not start.any():
        start[P] = True
    return Task(f"{task.name}-beliefs", model, goal, start, Sensor.perfect(tuple(names)))


def _belief_label(names: tuple[str, ...], row: np.ndarray) -> str:
    nz = np.flatnonzero(row)
    return "{" + ",".join(f"{names[i]}:{row[i]:.6g}" for i in nz) + "}"


def belief_strategy(graph: BeliefGraph, policy: np.ndarray | sp.csr_array, *,
                    name: str = "belief") -> FiniteMemoryStrategy:
    """A policy on the posterior beliefs as a finite-memory strategy whose modes are beliefs.

    The convention of :mod:`jostle.planning.guaranteed`: the mode is the prior belief; on reading
    σ the robot is at the posterior, draws the action from ``policy`` there, and the next mode is
    the forward projection conditioned on ¬G (one extra mode ``⊆G`` stands for a projection lying
    in G; it needs no rows, since the true state is then a goal state).

    Parameters
    ----------
    graph : BeliefGraph
    policy : ndarray of int, shape (n_posts,), or CSR of shape (n_posts or more, n_actions)
        An action id per posterior (-1: none), or action weights per posterior (rows beyond
        ``n_posts``, such as the belief MDP's goal state, are ignored).

    Raises
    ------
    ModelValidationError
        When the policy uses an action that does not apply at the posterior.
    """
    task = graph.task
    nr = len(task.sensor.readings)  # type: ignore[union-attr]
    na = task.model.n_actions
    P = graph.n_posts
    if isinstance(policy, np.ndarray) and policy.ndim == 1:
        pol = np.asarray(policy, dtype=np.int64)
        if pol.shape != (P,):
            raise ParameterError(f"policy has shape {pol.shape}; expected ({P},)")
        has = pol >= 0
        tab = sp.csr_array((np.ones(int(has.sum())), (np.flatnonzero(has), pol[has])),
                           shape=(P, na))
    else:
        tab = sp.csr_array(policy)
        if tab.shape[0] < P or tab.shape[1] != na:
            raise ParameterError(f"policy table has shape {tab.shape}; expected ({P}, {na})")
        tab = sp.csr_array(tab[:P])
    has_goal_mode = graph.start_prior < 0 or bool((graph.act_prior < 0).any())
    nm = graph.n_priors + (1 if has_goal_mode else 0)
    goal_mode = graph.n_priors
    table, missing = graph.mode_table(tab, n_readings=nr, n_actions=na, n_modes=nm,
                                      goal_mode=goal_mode)
    if missing is not None:
        raise ModelValidationError(
            f"policy takes action {task.action_names[missing[0]]!r} at posterior belief "
            f"{missing[1]}, where it does not apply at every state of the support")
    labels = None
    if nm <= _MAX_LABELS and int((graph.priors > 0).sum()) <= _MAX_LABEL_ENTRIES:
        sn = task.state_names
        labels = tuple([_belief_label(sn, r) for r in graph.priors] + (["⊆G"] if has_goal_mode else []))
    init = graph.start_prior if graph.start_prior >= 0 else goal_mode
    return FiniteMemoryStrategy(name, "reading", nm, nr, na, table, init, labels)


# -- the plan --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BeliefPlan:
    """A Bayes-optimal strategy over beliefs, with the analysis engine's figures.

    Attributes
    ----------
    task : Task
    exists : bool
        Whether the goal is reached with probability 1 from the prior (the optimum is finite).
    strategy : FiniteMemoryStrategy or None
        Modes = prior beliefs (see :func:`belief_strategy`); ``None`` when ``exists`` is False.
    n_beliefs : int
        Distinct posterior beliefs reachable from the prior (states of the belief MDP, goal
        excluded); ``n_prior_beliefs`` more are held as modes.
    n_prior_beliefs : int
    value : float
        The belief-MDP optimum at the prior: ``b0(¬G) · Σ_σ p(σ) V(b0^σ)`` from the values of
        :func:`jostle.planning.optimal.plan_min_expected` on :attr:`mdp`.
    prior_expected : float
        The analysis engine's prior-weighted expected steps, ``Σ_x b0(x) E_x`` with ``E_x`` the
        expected steps of the strategy from ``x`` on the product model (``inf`` when no plan).
    figures : PlanFigures or None
        The analysis engine's figures, worst case over the start states of the prior's support.
    graph : BeliefGraph
    mdp : Task
        The belief MDP (:func:`belief_mdp`).
    values : ndarray of float64, shape (n_beliefs,)
        Belief-MDP optimal expected steps at each posterior belief.
    policy : scipy.sparse.csr_array, shape (n_beliefs, n_actions)
        The optimal policy as 0/1 action weights: deterministic, ties broken by the smallest
        action id (empty rows where no action applies).
    solver_residual : float
        The Bellman residual certificate of the belief-MDP solution.
    induced : ProductModel or None
    """

    task: Task
    exists: bool
    strategy: FiniteMemoryStrategy | None = field(repr=False)
    n_beliefs: int
    n_prior_beliefs: int
    value: float
    prior_expected: float
    figures: PlanFigures | None
    graph: BeliefGraph = field(repr=False)
    mdp: Task = field(repr=False)
    values: np.ndarray = field(repr=False)
    policy: sp.csr_array = field(repr=False)
    solver_residual: float = 0.0
    induced: ProductModel | None = field(default=None, repr=False)

    def plan_posts(self) -> np.ndarray:
        """Posterior beliefs the plan can visit from the prior (ids, increasing)."""
        g = self.graph
        if g.start_prior < 0:
            return np.zeros(0, dtype=np.int64)
        seen_po, _ = g.reachable(act_ok=g.policy_edges(self.policy))
        return np.flatnonzero(seen_po)

    def table(self, *, limit: int | None = None, reachable_only: bool = True
              ) -> tuple[BeliefRow, ...]:
        """The strategy as rows (belief, action, action weights, belief-MDP value), one per
        posterior belief (those the plan can visit from the prior by default, else every explored
        one), in exploration order, ``limit`` rows at most.

        ``action`` is the policy's action (``actions`` its weights, one action with weight 1);
        ``None`` where no action applies.
        """
        idx = self.plan_posts() if reachable_only else np.arange(self.graph.n_posts)
        if limit is not None:
            idx = idx[:limit]
        sn, an = self.task.state_names, self.task.action_names
        out: list[BeliefRow] = []
        for k in idx.tolist():
            row = self.graph.posts[k]
            lo, hi = int(self.policy.indptr[k]), int(self.policy.indptr[k + 1])
            acts = {an[int(a)]: float(w) for a, w in zip(self.policy.indices[lo:hi],
                                                         self.policy.data[lo:hi])}
            best = max(acts, key=lambda x: acts[x]) if acts else None
            out.append(BeliefRow({sn[i]: float(row[i]) for i in np.flatnonzero(row)}, best, acts,
                                 float(self.values[k])))
        return tuple(out)

    def to_dict(self, *, limit: int | None = 1000) -> dict[str, Any]:
        """JSON-safe summary (infinities as ``"inf"``); ``value`` is the planner's, ``figures``
        and ``prior_expected`` the analysis engine's."""
        sn = self.task.state_names
        return json_safe({
            "task": self.task.name, "strategy": "belief", "exists": self.exists,
            "prior": {sn[i]: float(self.graph.prior[i]) for i in np.flatnonzero(self.graph.prior)},
            "n_beliefs": self.n_beliefs, "n_prior_beliefs": self.n_prior_beliefs,
            "n_modes": self.strategy.n_modes if self.strategy is not None else 0,
            "value": self.value, "prior_expected": self.prior_expected,
            "figures": self.figures.to_dict() if self.figures is not None else None,
            "solver_residual": self.solver_residual,
            "table": [r.to_dict() for r in self.table(limit=limit)]})


def _deterministic(table: sp.csr_array) -> sp.csr_array:
    """The smallest action id of each row's support, with weight 1 (the solver's tie-break).

    :func:`~jostle.planning.optimal.plan_min_expected` keeps uniform choice where no action gains
    strictly, so a row with several actions holds actions whose values agree within the solver's
    tolerance; where the value is finite any of them is optimal.  A deterministic stationary
    optimal policy of the belief MDP exists (an SSP with unit costs), and the plan uses one.
    """
    t = sp.csr_array(table)
    t.sort_indices()
    rows = np.flatnonzero(np.diff(t.indptr) > 0)
    cols = t.indices[t.indptr[rows]].astype(np.int64)
    return sp.csr_array((np.ones(len(rows)), (rows, cols)), shape=t.shape)


def plan_belief(task: Task, *, prior: object = None, max_beliefs: int = 100_000,
                tol: float = 1e-9) -> BeliefPlan:
    """The Bayes-optimal strategy over the beliefs reachable from a prior.

    The construction is set out in the notes of :mod:`jostle.planning.belief_graph`.

    1. :func:`~jostle.planning.belief_graph.check_admissible`: no adversary choice in the actions
       or the sensor.
    2. :func:`~jostle.planning.belief_graph.explore_beliefs` from ``prior`` (uniform on K0 by
       default; ours: the thesis's start is a set).
    3. :func:`belief_mdp` solved by :func:`jostle.planning.optimal.plan_min_expected`: ``value``.
    4. :func:`belief_strategy` of the optimal policy, evaluated by
       :func:`jostle.induced_product.induce_product` and :func:`jostle.planning.plan.evaluate`
       (worst case over the prior's support) and by the prior-weighted per-state expected steps.

    Parameters
    ----------
    task : Task
    prior : array_like of shape (n_states,) or mapping state name -> probability, optional
        A distribution supported in K0.
    max_beliefs : int
        Limit on the distinct beliefs held (priors + posteriors).
    tol : float
        Relative tolerance of the belief-MDP solver and of the analysis.

    Returns
    -------
    BeliefPlan

    Raises
    ------
    ParameterError
        On an inadmissible task (naming the first state and action, or state, with adversary
        choices) or a bad prior.
    StateLimitError
        When more than ``max_beliefs`` beliefs are reachable (belief sets are infinite for many
        tasks).

    Examples
    --------
    >>> import jostle.tasks
    >>> t = jostle.tasks.three_state(probabilistic=True)   # V(b) = 1 + 2 min(b, 1 - b)
    >>> p = plan_belief(t, prior={"s1": 0.9, "s2": 0.1})
    >>> round(p.value, 9), round(p.prior_expected, 9), p.n_beliefs
    (1.2, 1.2, 2)
    """
    graph = explore_beliefs(task, prior=prior, max_beliefs=max_beliefs)
    mdp = belief_mdp(graph)
    sol = plan_min_expected(mdp, tol=tol, max_iter=10_000)
    P = graph.n_posts
    V = np.asarray(sol.values[:P], dtype=np.float64)
    policy = _deterministic(sp.csr_array(sol.strategy.table)[:P])
    goal = np.asarray(task.goal, bool)
    sp0, pr0 = graph.start_posts()
    out_mass = float(graph.prior[~goal].sum())
    if len(sp0):
        vs = V[sp0]
        value = float(out_mass * (pr0 @ vs)) if np.isfinite(vs).all() else float("inf")
    else:
        value = 0.0
    exists = bool(np.isfinite(value))
    if not exists:
        return BeliefPlan(task, False, None, P, graph.n_priors, value, float("inf"), None, graph,
                          mdp, V, policy, float(sol.residual))
    strategy = belief_strategy(graph, policy, name="belief")
    support = graph.prior > 0
    ev_task = task if (support == np.asarray(task.start, bool)).all() else \
        dataclasses.replace(task, start=support)
    ind = induce_product(ev_task, strategy)
    figures = evaluate(ind, tol=tol)
    es = expected_steps(ind, tol=tol)
    st = np.flatnonzero(ind.start)
    w = graph.prior[ind.product_state[st]]
    ev = es.values[st]
    prior_expected = float(w @ ev) if np.isfinite(ev[w > 0]).all() else float("inf")
    return BeliefPlan(task, True, strategy, P, graph.n_priors, value, prior_expected, figures,
                      graph, mdp, V, policy, float(sol.residual), ind)
