"""One :class:`~jostle.planning.plan.Plan` record per planner kind, and the dispatcher (``jostle plan``).

:func:`make_plan` builds the plan of a kind named in :data:`PLAN_KINDS` and its figures: the
guaranteed plan over knowledge states (:mod:`jostle.planning.guaranteed`), the optimal
perfect-information strategy (:mod:`jostle.planning.optimal`), guess-and-commit and the
multi-guess table (:mod:`jostle.planning.guessing`), the best SELECT cover
(:mod:`jostle.planning.select`), the Bayes-optimal plan over beliefs
(:mod:`jostle.planning.belief`), the sense-and-progress feedback loop
(:mod:`jostle.planning.progress`), and random action selection (:func:`plan_uniform`, thesis
§1.3).  Every record's figures are the analysis engine's (:func:`jostle.planning.plan.evaluate`).
"""

from __future__ import annotations

import dataclasses

from jostle._validate import check_choice
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.induced_product import induce_product
from jostle.model.task import Task
from jostle.planning.belief import plan_belief
from jostle.planning.guaranteed import plan_guaranteed
from jostle.planning.guessing import plan_guessing
from jostle.planning.optimal import plan_min_expected
from jostle.planning.plan import Plan, distribution_rows, evaluate
from jostle.planning.progress import plan_feedback, progress_check
from jostle.planning.select import plan_cover_guessing
from jostle.strategy.tabular import uniform, weighted

__all__ = ["PLAN_KINDS", "make_plan", "plan_feedback_loop", "plan_optimal", "plan_uniform"]

#: Strategy kinds :func:`make_plan` builds.
PLAN_KINDS = ("guaranteed", "optimal", "guess", "multiguess", "cover", "belief", "feedback",
              "uniform")


def plan_uniform(task: Task, *, tol: float = 1e-9, weights: dict[str, object] | None = None
                 ) -> Plan:
    """Random action selection among the applicable actions, uniform or weighted (thesis §1.3).

    ``weights`` (action name -> weight) draws each applicable action with probability
    proportional to its weight (:func:`jostle.strategy.weighted`); default uniform.

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_uniform(jostle.tasks.three_state())
    >>> round(p.figures.expected_steps_worst, 9), p.figures.worst_case_steps
    (2.0, inf)
    """
    strat = uniform(task) if weights is None else weighted(task, weights)
    ind = induce(task, strat)
    return Plan(task, "uniform", True, strat, float("inf"), evaluate(ind, tol=tol),
                distribution_rows(task, strat), induced=ind)


def _guaranteed_plan_record(task: Task, *, max_states: int | None, tol: float) -> Plan:
    gp = plan_guaranteed(task, max_states=max_states)
    if not gp.exists or gp.strategy is None:
        return Plan(task, "guaranteed", False, None, float("inf"), None, (),
                    blocking=gp.blocking)
    ind = induce_product(task, gp.strategy, max_states=max_states)
    return Plan(task, "guaranteed", True, gp.strategy, gp.bound, evaluate(ind, tol=tol),
                gp.table(limit=1000), induced=ind)


def plan_optimal(task: Task, *, tol: float = 1e-9) -> Plan:
    """Minimal worst-case expected steps under perfect information (thesis §3.2.3).

    See :func:`jostle.planning.optimal.plan_min_expected`; on a task with imperfect sensing this
    is the perfect-information relaxation (its value bounds every strategy's from below).
    """
    r = plan_min_expected(task, tol=tol)
    ind = induce(task, r.strategy)
    return Plan(task, "optimal", True, r.strategy, float(r.values[task.start].max()),
                evaluate(ind, tol=tol), distribution_rows(task, r.strategy), induced=ind)


def plan_feedback_loop(task: Task, *, tol: float = 1e-9) -> Plan:
    """The memoryless sense-and-progress loop of §3.12.3 (:func:`jostle.planning.progress.plan_feedback`).

    ``planner_bound`` is the progress theorem's bound max λ / δ (``inf`` when δ <= 0).
    """
    strat = plan_feedback(task)
    chk = progress_check(task, strat)
    ind = induce(task, strat)
    return Plan(task, "feedback", True, strat, chk.bound, evaluate(ind, tol=tol),
                distribution_rows(task, strat), induced=ind)


def _belief_plan_record(task: Task, *, max_states: int | None, tol: float) -> Plan:
    """:func:`jostle.planning.belief.plan_belief` as a :class:`Plan` (planner bound: its value)."""
    # dense belief rows: the exploration is capped at 10^5 beliefs whatever the product limit
    bp = plan_belief(task, max_beliefs=min(max_states or 100_000, 100_000), tol=tol)
    if not bp.exists or bp.strategy is None:
        return Plan(task, "belief", False, None, float("inf"), None, ())
    return Plan(task, "belief", True, bp.strategy, bp.value, bp.figures, bp.table(limit=1000),
                induced=bp.induced, belief={"value": bp.value, "prior_expected": bp.prior_expected,
                                            "n_beliefs": bp.n_beliefs, "prior": "uniform on K0"})


def make_plan(task: Task, kind: str, *, max_states: int | None = None, tol: float = 1e-9,
              weights: dict[str, object] | None = None) -> Plan:
    """Build the plan of the given kind and its figures (the ``jostle plan`` entry point).

    Parameters
    ----------
    task : Task
    kind : one of :data:`PLAN_KINDS`
        ``multiguess`` is the augmented table improved by exact evaluation
        (``plan_guessing(multi=True, improve=True)``); ``cover`` runs the best budgeted SELECT
        cover (:func:`jostle.planning.select.plan_cover_guessing`, ``"lp-budget"``); ``belief``
        is the Bayes-optimal plan over beliefs from the uniform prior on K0
        (:func:`jostle.planning.belief.plan_belief`; tasks without adversary choices only).
    max_states : int, optional
        Limit on knowledge states / product states.
    tol : float
        Certified relative tolerance of the expected steps.
    weights : dict, optional
        ``kind="uniform"`` only: action weights for weighted random action selection.

    Returns
    -------
    Plan
        For ``"guaranteed"`` without a strategy: ``exists=False``, no figures, and the blocking
        knowledge states.
    """
    check_choice("strategy", kind, PLAN_KINDS)
    if weights is not None and kind != "uniform":
        raise ParameterError(f"weights apply to strategy 'uniform' (random action selection), "
                             f"not to {kind!r}")
    if kind == "uniform":
        return plan_uniform(task, tol=tol, weights=weights)
    if kind == "guess":
        return plan_guessing(task, max_states=max_states, tol=tol)
    if kind == "multiguess":
        return plan_guessing(task, max_states=max_states, tol=tol, multi=True, improve=True)
    if kind == "cover":
        p = plan_cover_guessing(task, "lp-budget", max_states=max_states, tol=tol)
        return dataclasses.replace(p, kind="cover")
    if kind == "belief":
        return _belief_plan_record(task, max_states=max_states, tol=tol)
    if kind == "optimal":
        return plan_optimal(task, tol=tol)
    if kind == "feedback":
        return plan_feedback_loop(task, tol=tol)
    return _guaranteed_plan_record(task, max_states=max_states, tol=tol)
