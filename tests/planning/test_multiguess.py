"""The multi-guess augmented table (thesis §3.11; construction ours), checked by the analysis engine."""

from __future__ import annotations

import pytest

import jostle.tasks
from jostle.planning import make_plan, plan_guessing
from jostle.planning.families import near_sensorless, odometer, prime_clocks, subset_elimination

TASKS = [jostle.tasks.three_state(), near_sensorless(4), near_sensorless(6), prime_clocks(2),
         prime_clocks(3), prime_clocks(4), subset_elimination(4), odometer(3)]


@pytest.mark.parametrize("task", TASKS, ids=lambda t: t.name)
def test_multiguess_bound_and_never_worse_than_both(task) -> None:  # type: ignore[no-untyped-def]
    mg = make_plan(task, "multiguess")
    q = make_plan(task, "guess")
    g = make_plan(task, "guaranteed")
    assert mg.figures is not None and mg.guessing is not None and q.figures is not None
    assert q.guessing is not None
    e = mg.figures.expected_steps_worst
    assert mg.figures.p_reach_worst == 1.0
    # the table's own bound max(L_g, M k) (derivation in plan_guessing) holds on the induced model
    assert e <= mg.planner_bound + 1e-9
    g_val = g.figures.worst_case_steps if g.figures is not None else float("inf")
    # make_plan's table is improved by exact evaluation from the best of the candidate tables
    # (all-guess = plain guessing, all-guarantee = the guaranteed plan among them): it is never
    # worse than either plan
    assert e <= min(g_val, q.figures.expected_steps_worst) + 1e-9
    # the table chosen by bounds alone: its bound is never above the better of the two plans'
    # bounds, and its exact expected time never exceeds both plans' exact figures
    by_bounds = plan_guessing(task, multi=True)
    assert by_bounds.figures is not None
    assert by_bounds.planner_bound <= min(g.planner_bound, q.planner_bound) + 1e-9
    assert by_bounds.figures.expected_steps_worst <= max(g_val, q.figures.expected_steps_worst) + 1e-9


def test_prime_clocks_multiguess_takes_the_guess_where_it_pays() -> None:
    # m = 4: guaranteed 210 = 2*3*5*7; at K0 the guess bound M k = 4 * 7 = 28 < 210, so the
    # table guesses, exactly as plain guessing does (derivation: families.prime_clocks)
    mg = make_plan(prime_clocks(4), "multiguess")
    q = make_plan(prime_clocks(4), "guess")
    assert mg.figures is not None and q.figures is not None
    assert mg.figures.expected_steps_worst == pytest.approx(q.figures.expected_steps_worst,
                                                            rel=1e-9)
    assert mg.figures.expected_steps_worst < 210 / 4
    # m = 2: ℓ(K0) = 6 <= M k = 2 * 3, so the table follows the guarantee (worst case 6)
    mg2 = make_plan(prime_clocks(2), "multiguess")
    assert mg2.figures is not None and mg2.guessing is not None
    assert mg2.figures.worst_case_steps == 6.0 and mg2.guessing.M == 0
    assert mg2.to_dict()["guessing"]["guaranteed_label"] == 6
