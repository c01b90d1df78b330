"""The multi-guess table chosen by exact expected times (thesis §3.11; the improvement rule is ours).

The table's figures are the analysis engine's; the checks compare them with plain guessing and the
guaranteed plan (which the search must never lose to), re-evaluate every single-flip neighbour of
the result (local optimality), and use exact rational values where derived.
"""

from __future__ import annotations

import time
from fractions import Fraction

import numpy as np
import pytest

import jostle.tasks
from jostle.analysis import expected_steps
from jostle.errors import ParameterError
from jostle.induced_product import induce_product
from jostle.model.task import Task
from jostle.planning import Guesser, make_plan, plan_guessing
from jostle.planning.families import near_sensorless, odometer, prime_clocks, subset_elimination

KEYS4 = jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements")
TASKS = [jostle.tasks.three_state(), prime_clocks(2), prime_clocks(3), prime_clocks(4),
         near_sensorless(4), near_sensorless(6), KEYS4, odometer(3), subset_elimination(4)]


def _tol(x: float) -> float:
    return 1e-9 * max(1.0, abs(x))


@pytest.mark.parametrize("task", TASKS, ids=lambda t: t.name)
def test_never_worse_than_plain_guessing_nor_the_guarantee(task: Task) -> None:
    p = plan_guessing(task, multi=True, improve=True)
    q = make_plan(task, "guess")
    g = make_plan(task, "guaranteed")
    assert p.figures is not None and p.guessing is not None and q.figures is not None
    sel = p.guessing.selection
    assert sel is not None and sel["chosen_by"] == "exact evaluation"
    e = p.figures.expected_steps_worst
    assert p.figures.p_reach_worst == 1.0
    assert e <= q.figures.expected_steps_worst + _tol(e)
    if g.figures is not None:
        assert e <= g.figures.expected_steps_worst + _tol(e)
    # the table's bound max(L_g, M k) holds whatever chose the entries (plan_guessing)
    assert e <= p.planner_bound + _tol(e)
    assert sel["expected_steps_worst"] == pytest.approx(e, rel=1e-9)
    cands = {c["table"]: c["expected_steps_worst"] for c in sel["candidates"]}
    # the all-guess candidate is plain guessing; the all-guarantee one is the guaranteed plan
    assert cands["all-guess"] == pytest.approx(q.figures.expected_steps_worst, rel=1e-12)
    if g.figures is not None:
        assert cands["all-guarantee"] == pytest.approx(g.figures.expected_steps_worst, rel=1e-12)
    assert e <= min(cands.values()) + _tol(e)
    assert len(cands) <= sel["n_evaluations"] <= max(sel["max_evaluations"], len(cands))
    assert sel["stopped"] == "local optimum"


def _rebuild(task: Task, sel: dict, extra: bytes | None = None) -> float:
    gs = Guesser(task, None, multi=True)
    ks = gs.ks
    flips = frozenset(ks.from_names(nm).tobytes() for nm in sel["flipped"])
    if extra is not None:
        flips = flips ^ {extra}
    b = gs.build(rule=sel["start_rule"], threshold=sel["threshold"], flips=flips)
    return expected_steps(induce_product(task, b.strategy)).start


@pytest.mark.parametrize("task", [odometer(3), near_sensorless(4), prime_clocks(3), KEYS4],
                         ids=lambda t: t.name)
def test_result_is_a_local_optimum(task: Task) -> None:
    p = plan_guessing(task, multi=True, improve=True)
    assert p.figures is not None and p.guessing is not None
    sel = p.guessing.selection
    assert sel is not None
    e = p.figures.expected_steps_worst
    # the recorded rule and flips reproduce the figure
    assert _rebuild(task, sel) == pytest.approx(e, rel=1e-9)
    # no single flip at a decision point of the final table improves it
    gs = Guesser(task, None, multi=True)
    ks = gs.ks
    flips = frozenset(ks.from_names(nm).tobytes() for nm in sel["flipped"])
    final = gs.build(rule=sel["start_rule"], threshold=sel["threshold"], flips=flips)
    for row in final.flippable:
        try:
            e2 = _rebuild(task, sel, row.tobytes())
        except ParameterError:
            continue
        assert e2 >= e - 1e-9 * max(1.0, e)


def test_prime_clocks_3_keeps_the_guess() -> None:
    # by bounds the table takes the guarantee at K0 (30 <= 50, the global threshold), exact 30;
    # plain guessing's exact figure is 58/3, so the exact choice keeps guessing (bound 50)
    t = prime_clocks(3)
    by_bounds = plan_guessing(t, multi=True)
    assert by_bounds.figures is not None and by_bounds.guessing is not None
    assert by_bounds.figures.expected_steps_worst == 30.0 and by_bounds.guessing.selection is None
    p = plan_guessing(t, multi=True, improve=True)
    assert p.figures is not None and p.induced is not None
    assert expected_steps(p.induced, exact=True).start_exact == Fraction(58, 3)
    assert p.planner_bound == 50.0
    d = p.to_dict()
    assert d["guessing"]["selection"]["expected_steps_worst"] == pytest.approx(58 / 3)


def test_odometer_mixed_table_beats_both_plans() -> None:
    # odometer d = 3: guaranteed 11, plain guessing 12.5; guessing at the two readings of K0 and
    # following the guarantee once the lowest digit is even and 0 is excluded ({2, 4, 6}) gives
    # 19/2, found by two accepted flips from the bounds table
    t = odometer(3)
    p = plan_guessing(t, multi=True, improve=True)
    assert p.figures is not None and p.guessing is not None and p.induced is not None
    sel = p.guessing.selection
    assert sel is not None
    assert expected_steps(p.induced, exact=True).start_exact == Fraction(19, 2)
    assert sorted(map(tuple, sel["flipped"])) == [("0", "2", "4", "6"), ("1", "3", "5", "7")]
    entries = {tuple(d["knowledge"]): d["entry"] for d in p.guessing.decisions}
    assert entries[("0", "2", "4", "6")] == entries[("1", "3", "5", "7")] == "guess"
    assert entries[("2", "4", "6")] == "guarantee"
    assert p.figures.expected_steps_worst < 11.0 < 12.5
    assert p.figures.expected_steps_worst <= p.planner_bound == 32.0


def test_budget_and_errors() -> None:
    t = odometer(3)
    p = plan_guessing(t, multi=True, improve=True, max_evaluations=4)
    assert p.figures is not None and p.guessing is not None and p.guessing.selection is not None
    sel = p.guessing.selection
    # four candidates, no flip tried: the best candidate (guarantee, 11) is kept
    assert sel["n_evaluations"] == 4 and sel["stopped"] == "evaluation budget"
    assert p.figures.expected_steps_worst == 11.0 and sel["flipped"] == []
    with pytest.raises(ParameterError, match="expected multi=True"):
        plan_guessing(t, improve=True)
    with pytest.raises(ParameterError, match="max_evaluations=0"):
        plan_guessing(t, multi=True, improve=True, max_evaluations=0)


def test_prime_clocks_4_is_fast() -> None:
    t0 = time.perf_counter()
    p = plan_guessing(prime_clocks(4), multi=True, improve=True)
    dt = time.perf_counter() - t0
    assert p.figures is not None and p.guessing is not None and p.guessing.selection is not None
    assert p.figures.expected_steps_worst == pytest.approx(43.25, rel=1e-9)
    assert p.guessing.selection["n_evaluations"] <= 10
    assert dt < 10.0  # measured about 0.3 s; generous for a shared machine
    assert np.isfinite(p.planner_bound) and p.planner_bound == 119.0
