"""induce_product: a task under a finite-memory strategy (design §1.5)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings

import jostle.tasks
from catalogue import cases, get, task_dicts
from jostle.analysis import expected_steps, reach_probability
from jostle.analysis.distribution import time_to_success
from jostle.errors import ModelValidationError, StateLimitError
from jostle.induced import induce
from jostle.induced_product import induce_product
from jostle.io.convert import task_from_dict
from jostle.io.files import load_strategy
from jostle.strategy import uniform
from jostle.strategy.finite import FiniteMemoryStrategy, from_stationary


def _same_figures(task, strategy) -> None:  # type: ignore[no-untyped-def]
    a = induce(task, strategy)
    b = induce_product(task, from_stationary(task, strategy))
    # one mode: product state k is task state product_state[k]
    s = b.product_state
    for adv in ("worst", "best"):
        ea, eb = expected_steps(a, adversary=adv), expected_steps(b, adversary=adv)
        np.testing.assert_allclose(eb.values, ea.values[s], rtol=1e-9, atol=1e-12)
        assert eb.start == pytest.approx(ea.start, rel=1e-9) or ea.start == eb.start
    ra, rb = reach_probability(a), reach_probability(b)
    np.testing.assert_allclose(rb.values, ra.values[s], rtol=0, atol=1e-9)


@pytest.mark.parametrize(("entry", "strategy"), cases())
def test_one_mode_product_equals_induce(entry: str, strategy: str) -> None:
    task = get(entry).task()
    _same_figures(task, load_strategy(task, strategy))


@settings(max_examples=40, deadline=None)
@given(task_dicts(max_non_goal=3, max_actions=2))
def test_one_mode_product_equals_induce_random(doc: dict) -> None:
    task = task_from_dict(doc)
    for name in ("random-state", "random-reading"):
        st = task.strategies.get(name)
        if st is not None:
            _same_figures(task, st)


def _always(task, action: int, n_modes: int = 1) -> FiniteMemoryStrategy:  # type: ignore[no-untyped-def]
    nr = len(task.sensor.readings)
    rows = np.arange(n_modes * nr)
    cols = action * n_modes + rows // nr
    return FiniteMemoryStrategy("always", "reading", n_modes, nr, task.model.n_actions,
                                sp.csr_array((np.ones(len(rows)), (rows, cols)),
                                             shape=(n_modes * nr, task.model.n_actions * n_modes)))


def test_counting_modes_three_state() -> None:
    # a strategy that alternates A1, A2, A1, ... (mode = parity); against the worst adversary on
    # fig. 1.17 it never succeeds from s2 (the adversary answers A1 at s2 with s2 and A2 at s2
    # ... is never played there), so P(reach) < 1 and the product must say so.
    task = jostle.tasks.three_state()
    nr = len(task.sensor.readings)  # type: ignore[union-attr]
    rows, cols = [], []
    for m in range(2):
        for r in range(nr):
            rows.append(m * nr + r)
            cols.append(m * 2 + (1 - m))  # mode 0: A1 -> mode 1; mode 1: A2 -> mode 0
    strat = FiniteMemoryStrategy("alternate", "reading", 2, nr, 2,
                                 sp.csr_array((np.ones(4), (rows, cols)), shape=(4, 4)), 0,
                                 ("odd", "even"))
    ind = induce_product(task, strat)
    assert set(ind.state_names) >= {"s1|odd", "s2|odd"}
    # from s1 in mode odd A1 reaches G at once; from s2, A1 may keep s2 or go to s1, then mode
    # even plays A2: from s1 the adversary picks s1 or s2 ... the worst adversary keeps it out
    rp = reach_probability(ind)
    assert rp.start == 0.0
    # always-A1 (one mode) from s2: the adversary keeps s2 forever
    assert reach_probability(induce_product(task, _always(task, 0))).start == 0.0


def test_errors() -> None:
    task = jostle.tasks.keys_in_the_dark(3, 1, variant="fixed-order")
    with pytest.raises(ModelValidationError, match="needs 2 reading values and 1 actions"):
        induce_product(task, _always(jostle.tasks.three_state(), 0))
    nr = len(task.sensor.readings)  # type: ignore[union-attr]
    empty = FiniteMemoryStrategy("none", "reading", 1, nr, 1, sp.csr_array((nr, 1)))
    with pytest.raises(ModelValidationError,
                       match=re.escape("gives no action in mode '0' for reading 'not-goal'")):
        induce_product(task, empty)
    walk = jostle.tasks.random_walk(30)
    with pytest.raises(StateLimitError, match="max_states=5"):
        induce_product(walk, from_stationary(walk, uniform(walk)), max_states=5)


def test_time_to_success_on_product() -> None:
    task = jostle.tasks.three_state()
    ind = induce_product(task, from_stationary(task, uniform(task)))
    r = time_to_success(ind, horizon=3)
    # the doctest of jostle.analysis.distribution on the plain induced model
    assert r.cdf.tolist() == [0.0, 0.5, 0.75, 0.875]
