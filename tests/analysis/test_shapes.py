"""jostle.analysis.shapes: the builders' closed forms against the exact engine, and their
parameters checked at the boundary."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from jostle.analysis import expected_steps, reach_probability
from jostle.analysis.shapes import corridor, corridor_closed_form, gamblers_ruin, ruin_closed_form
from jostle.errors import ParameterError
from jostle.induced import induce
from jostle.strategy import uniform


def test_ruin_closed_form_is_the_exact_pmin() -> None:
    n = 9
    task = gamblers_ruin(n)
    rp = reach_probability(induce(task, uniform(task)), exact=True)
    assert rp.exact is not None
    want = [Fraction(n + 1 - i, n + 1) for i in range(n + 2)]
    assert list(rp.exact) == want
    np.testing.assert_array_equal(ruin_closed_form(n), [float(x) for x in want])


@pytest.mark.parametrize("p", [0.6, 0.75])
def test_corridor_closed_form_is_the_best_case(p: float) -> None:
    n = 30
    task = corridor(n, p=p)
    es = expected_steps(induce(task, uniform(task)), adversary="best", tol=1e-12)
    np.testing.assert_allclose(es.values[1:], corridor_closed_form(n, p)[1:], rtol=1e-11)


@pytest.mark.parametrize(("fn", "args", "kw", "msg"), [
    (gamblers_ruin, (0,), {}, "n=0: expected an integer >= 1"),
    (gamblers_ruin, (2.5,), {}, "n=2.5: expected an integer"),
    (gamblers_ruin, (10**13,), {}, "of memory"),
    (corridor, (5,), {"p": 1.0}, "p=1.0: expected a number < 1"),
    (corridor, (5,), {"p": float("nan")}, "p=nan"),
    (corridor, (True,), {}, "n=True: expected an integer"),
    (corridor_closed_form, (5,), {"p": 0.5}, "p=0.5: expected a number > 0.5"),
    (ruin_closed_form, (-1,), {}, "n=-1: expected an integer >= 1"),
])
def test_parameters_are_checked(fn: Any, args: tuple[Any, ...], kw: dict[str, Any],
                                msg: str) -> None:
    with pytest.raises(ParameterError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        fn(*args, **kw)
