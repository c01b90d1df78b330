"""Exponential-sized backchaining and the odometer counting task (families ours, thesis §3.13)."""

from __future__ import annotations

import pytest

from jostle.errors import ParameterError
from jostle.planning import make_plan
from jostle.planning.families import odometer, subset_elimination
from jostle.planning.guaranteed import plan_guaranteed


@pytest.mark.parametrize("n", [1, 3, 6, 9])
def test_subset_elimination_explores_all_subsets(n: int) -> None:
    t = subset_elimination(n)
    gp = plan_guaranteed(t)
    # every non-empty subset of the n doors is a reachable non-goal posterior: 2^n - 1
    assert int((~gp.graph.post_goal).sum()) == 2 ** n - 1
    assert gp.bound == n and len(gp.plan_posts()) == n  # the plan itself is short
    p = make_plan(t, "guaranteed")
    assert p.figures is not None and p.figures.worst_case_steps == n
    u = make_plan(t, "uniform")
    assert u.figures is not None  # geometric with success 1/n per try: E = n
    assert u.figures.expected_steps_worst == pytest.approx(n, rel=1e-9)


@pytest.mark.parametrize(("d", "base"), [(1, 2), (2, 2), (3, 2), (4, 2), (2, 3)])
def test_odometer_counting_bound(d: int, base: int) -> None:
    t = odometer(d, base)
    p = make_plan(t, "guaranteed")
    assert p.figures is not None
    # closed form (families.odometer): base + (base^(d-1) - 1)(base + 1)
    closed = base + (base ** (d - 1) - 1) * (base + 1)
    assert p.planner_bound == p.figures.worst_case_steps == closed
    q = make_plan(t, "guess")
    assert q.figures is not None and q.guessing is not None
    assert q.figures.expected_steps_worst <= q.guessing.bound + 1e-9


def test_family_arguments_checked() -> None:
    with pytest.raises(ParameterError, match="n=0"):
        subset_elimination(0)
    with pytest.raises(ParameterError, match="4096"):
        odometer(7, 4)
