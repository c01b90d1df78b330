"""Guess-and-commit (thesis §3.9) and the multi-guess table (§3.11); construction details ours.

* :func:`plan_guessing`: at the true knowledge state ``T``, guess one state ``x ∈ T`` uniformly
  among those with a guaranteed plan (a singleton cover), execute the guaranteed knowledge-state
  plan from ``{x}`` while tracking ``T``, and guess again as soon as the guessed knowledge state
  becomes inconsistent (empty after a reading) or claims the goal while the true one does not
  (reconstructed in thesis-notes.md §3.9).  No explicit time-out is needed: the guessed plan's
  labels decrease by at least one per step, so a trial ends within ``ℓ({x})`` steps.  A guessed
  action that does not apply at every state of ``T`` is not used (a guess needing it is dropped;
  ours).  The thesis's bound is ``E[T] ≤ M·k`` with ``M`` the largest cover and ``k`` the longest
  guessed plan; the plan carries ``M``, ``k`` and the analysis engine's exact worst-case expected
  time side by side.
* ``plan_guessing(multi=True, improve=True)``: the multi-guess table with its entries chosen by
  exact evaluation (a local search over the decision points; the rule is ours).
* :class:`~jostle.planning.guesser.Guesser` builds these strategies, generalised to guesses from
  any weighted cover by guaranteed sets (:class:`~jostle.planning.guesser.GuessCover`, run by
  :func:`jostle.planning.select.plan_cover_guessing`); the singleton cover is the special case.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from jostle._validate import check_int
from jostle.analysis.expected import expected_steps
from jostle.errors import ConvergenceError, ParameterError, StateLimitError
from jostle.induced import InducedModel
from jostle.induced_product import induce_product
from jostle.model.task import Task
from jostle.planning.guesser import Guesser, GuessTable
from jostle.planning.plan import Plan, evaluate

__all__ = ["plan_guessing"]


def plan_guessing(task: Task, *, max_states: int | None = None, tol: float = 1e-9,
                  multi: bool = False, improve: bool = False,
                  max_evaluations: int = 200) -> Plan:
    """Guess-and-commit with singleton covers (thesis §3.9, §3.11; construction details ours).

    Parameters
    ----------
    task : Task
    max_states : int, optional
        Limit on explored knowledge states and on modes.
    tol : float
        Certified tolerance of the analysis.
    multi : bool
        Multi-guess randomization with the augmented dynamic-programming table (§3.11; the
        construction is ours).  Every true knowledge state T has two candidate entries, each with
        an expected-time bound: T's guaranteed action, bound ℓ⁺(T) (when finite), and a guess
        from the singleton cover of T, bound ``M(T) k(T)`` (M(T) candidates in T, k(T) their
        longest plan).  At a decision point (no pending guess, or the guess was refuted) the
        table takes the entry with the smaller bound (ties: the guarantee); a pending guess is
        abandoned for T's certain plan when ℓ⁺(T) is at most the guessed plan's remaining
        label.  So every trial lasts at most k steps and succeeds with probability >= 1/M, and
        a guaranteed entry taken at a decision point ends within L_g steps: by the recursion
        ``W <= max(L_g, k + (1 - 1/M) W)`` the expected time is at most ``max(L_g, M k)``
        (M, k over the guess entries, L_g the largest guaranteed decision label), the
        ``planner_bound``.  Since per-state bounds ignore the states a failed trial leads to,
        the table is also built with one global threshold (a guarantee wherever ℓ⁺(T) is at
        most the plain guessing bound M k), and the table with the smaller bound is kept.
        Knowledge states reachable from K0 are explored too.
    improve : bool
        With ``multi``: choose the table by *exact* expected times instead of bounds (the rule is
        ours).  The candidates are the two tables above, the all-guarantee table (a guarantee at
        every decision point that has one: the guaranteed plan when K0 has one) and the all-guess
        table (no guarantee entry, no abandoned guess: plain guessing).  Each is evaluated by the
        analysis engine (certified worst-case expected steps at the start, on its induced
        product); from the best, a local search flips the entry (guarantee <-> guess) at one
        decision point at a time, in the order the decision points are met, and accepts a flip
        only when the certified upper end of the new figure lies below the certified lower end
        of the current one (a strict improvement beyond the certified tolerance).  It stops at
        a local optimum (no flip of a decision point of the current table improves) or after
        ``max_evaluations`` evaluations.  The table found is never worse than the best
        candidate, so never worse than plain guessing nor than the guaranteed plan when they
        exist; its bound ``max(L_g, M k)`` still holds (the derivation above does not depend on
        how the entries were chosen) and is reported next to the exact figure.  How it was
        chosen is recorded in ``GuessingInfo.selection``.
    max_evaluations : int
        Budget of exact evaluations of the improvement stage (candidates included).

    Returns
    -------
    Plan
        ``kind="guess"`` (``"multiguess"`` with ``multi=True``); ``planner_bound`` is ``M·k``
        (see :class:`GuessingInfo`; with ``multi``, ``max(L_g, M k)`` where M and k count only
        the entries where a guess is made).

    Raises
    ------
    ParameterError
        When some reachable true knowledge state has no state with a guaranteed plan (the task is
        not non-deterministically connected there, thesis §3.2.7); ``improve`` without
        ``multi``; ``max_evaluations`` not a positive integer.

    Examples
    --------
    >>> import jostle.tasks
    >>> p = plan_guessing(jostle.tasks.three_state())
    >>> p.guessing.M, p.guessing.k, round(p.figures.expected_steps_worst, 9)
    (2, 1, 2.0)
    """
    kind = "multiguess" if multi else "guess"
    if improve and not multi:
        raise ParameterError("plan_guessing: improve=True applies to the multi-guess table; "
                             "expected multi=True")
    check_int("max_evaluations", max_evaluations, minimum=1)
    ind: InducedModel | None = None
    if not multi:
        built = Guesser(task, max_states, multi=False).build()
    else:
        # the table with per-state bounds, and the table with one global threshold (the plain
        # guessing bound M k): the one with the smaller proven bound is kept (ours)
        gs = Guesser(task, max_states, multi=True)
        cands = [("bounds", gs.build(rule="bounds"))]
        try:
            plain: GuessTable | None = Guesser(task, max_states, multi=False).build()
        except ParameterError:
            plain = None
        if plain is not None:
            cands.append(("threshold", gs.build(rule="threshold", threshold=plain.info.bound)))
        if improve:
            built, ind = _improve_table(task, gs, cands, plain, max_states=max_states, tol=tol,
                                        budget=max_evaluations)
        else:
            built = min(cands, key=lambda c: c[1].info.bound)[1]
    if ind is None:
        ind = induce_product(task, built.strategy, max_states=max_states)
    return Plan(task, kind, True, built.strategy, built.info.bound, evaluate(ind, tol=tol),
                built.table, guessing=built.info, induced=ind)


@dataclass(frozen=True)
class _Score:
    value: float
    lower: float
    upper: float


def _improve_table(task: Task, gs: Guesser, cands: list[tuple[str, GuessTable]],
                   plain: GuessTable | None, *, max_states: int | None, tol: float,
                   budget: int) -> tuple[GuessTable, InducedModel]:
    """The exact improvement stage of the multi-guess table (ours; see :func:`plan_guessing`)."""
    memo: dict[tuple[str, float | None, frozenset[bytes]],
               tuple[GuessTable, InducedModel, _Score] | None] = {}
    n_eval = 0

    def run(rule: str, thr: float | None, flips: frozenset[bytes],
            built: GuessTable | None = None) -> tuple[GuessTable, InducedModel, _Score] | None:
        nonlocal n_eval
        key = (rule, thr, flips)
        if key in memo:
            return memo[key]
        n_eval += 1
        try:
            b = built if built is not None else gs.build(rule=rule, threshold=thr, flips=flips)
            ind = induce_product(task, b.strategy, max_states=max_states)
            es = expected_steps(ind, adversary="worst", tol=tol)
        except (ParameterError, ConvergenceError, StateLimitError):
            memo[key] = None
            return None
        start = np.asarray(ind.start, bool)
        out = (b, ind, _Score(float(es.start), float(es.lower[start].max()),
                              float(es.upper[start].max())))
        memo[key] = out
        return out

    specs: list[tuple[str, str, float | None, GuessTable | None]] = []
    for name, cb in cands:
        specs.append((name, "bounds" if name == "bounds" else "threshold",
                      None if name == "bounds" else (plain.info.bound if plain else None), cb))
    specs.append(("all-guarantee", "threshold", float("inf"), None))
    if plain is not None:
        specs.append(("all-guess", "guess", None, None))
    scored: list[tuple[str, str, float | None, tuple[GuessTable, InducedModel, _Score]]] = []
    cand_rec: list[dict[str, Any]] = []
    for name, rule, thr, sb in specs:
        res = run(rule, thr, frozenset(), sb)
        if res is None:
            continue
        scored.append((name, rule, thr, res))
        cand_rec.append({"table": name, "bound": res[0].info.bound,
                         "expected_steps_worst": res[2].value})
    if not scored:  # pragma: no cover - the bounds table always builds when multi succeeded
        raise ParameterError(f"task {task.name!r}: no multi-guess table could be evaluated")
    name0, rule, thr, cur = min(scored, key=lambda s: (s[3][2].value, s[3][0].info.bound))
    flips: frozenset[bytes] = frozenset()
    stopped = "local optimum"
    while True:
        improved = False
        for row in cur[0].flippable:
            trial = flips ^ {row.tobytes()}
            if (rule, thr, trial) in memo:
                continue
            if n_eval >= budget:
                stopped = "evaluation budget"
                break
            res = run(rule, thr, trial)
            if res is None:
                continue
            s_new, s_cur = res[2], cur[2]
            if s_new.upper < s_cur.lower or (not np.isfinite(s_cur.value)
                                             and np.isfinite(s_new.value)):
                cur, flips, improved = res, trial, True
                break
        if not improved:
            break
    built, ind, sc = cur
    ks = gs.ks
    flipped = [list(nm) for nm in ks.names(np.frombuffer(b"".join(sorted(flips)),
                                                         dtype=ks.goal_bits.dtype)
                                           .reshape(len(flips), ks.n_words))] if flips else []
    selection = {
        "chosen_by": "exact evaluation",
        "rule": "ours: from the best candidate table by exact worst-case expected steps, flip "
                "guarantee <-> guess at one decision point at a time; accept a flip only when "
                "the certified upper end of the new figure is below the certified lower end of "
                "the current one",
        "start_table": name0, "start_rule": rule, "threshold": thr,
        "candidates": cand_rec, "n_evaluations": n_eval,
        "max_evaluations": budget, "flipped": flipped, "stopped": stopped,
        "expected_steps_worst": sc.value, "certified": [sc.lower, sc.upper],
    }
    return GuessTable(built.strategy, replace(built.info, selection=selection), built.table,
                  built.flippable), ind
