"""Qualitative reachability sets, hand-derived on catalogue tasks (design §1.6).

The fast attractor computation is cross-checked against the brute-force reference on the whole
catalogue and on random tasks in tests/analysis/test_reference.py; here each set is derived by
hand from the task's picture.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from catalogue import cases, induced, task_dicts
from jostle.analysis.qualitative import (
    Qualitative,
    _attractor_guess,
    _attractor_layered,
    qualitative,
)
from jostle.induced import induce
from jostle.io.convert import task_from_dict
from jostle.io.files import load_strategy
from jostle.strategy import uniform
from jostle.tasks import grid


def sets(entry: str, strategy: str = "uniform") -> tuple[Qualitative, tuple[str, ...]]:
    ind = induced(entry, strategy)
    return qualitative(ind), ind.state_names


def by_name(q: Qualitative, names: tuple[str, ...]) -> dict[str, str]:
    return dict(zip(names, q.category.tolist()))


def test_three_state_uniform_is_almost_sure_not_sure() -> None:
    # fig. 1.17: no guaranteed strategy (an adversary can foil any finite horizon, L1315-1338),
    # yet uniform reaches G with probability 1 (L1355-1362)
    q, names = sets("three-state")
    assert by_name(q, names) == {"s1": "almost-sure", "s2": "almost-sure", "G": "sure"}
    assert not q.trap.any()


def test_three_state_always_a1() -> None:
    # from s2 the adversary answers A1 with s2 forever; s1 -A1-> G surely
    q, names = sets("three-state", "always-A1")
    assert by_name(q, names) == {"s1": "sure", "s2": "possible", "G": "sure"}
    assert q.almost_sure_some.tolist() == [True, True, True]  # a kind adversary helps


def test_trap_cycle_and_self_loop() -> None:
    # a -> {b, G} (adversary), b -> a, c -> c: a and b only "possible"; c never
    q, names = sets("trap-cycle")
    assert by_name(q, names) == {"a": "possible", "b": "possible", "c": "never", "G": "sure"}
    assert q.trap.tolist() == [False, False, True, False]


def test_dead_end_and_positive() -> None:
    # a -> {G: 1/2, d: 1/2}, d has no action: Pmin(a) = 1/2 > 0 but < 1
    q, names = sets("dead-end")
    assert by_name(q, names) == {"a": "positive", "d": "never", "b": "sure", "G": "sure"}
    assert not q.almost_sure_some[names.index("a")]


def test_unreachable_goal_is_all_trap() -> None:
    q, names = sets("unreachable-goal")
    assert q.trap.tolist() == [True, True, False]
    assert by_name(q, names)["G"] == "sure"


@pytest.mark.parametrize("entry", ["keys-fixed-order", "deterministic", "perfect-sensor"])
def test_bounded_strategies_are_sure(entry: str) -> None:
    # fixed-order keys finish within n - k + 1 tries whatever the adversary does; the other two
    # have no adversary and a positive chance each step, so they are almost-sure, not sure
    strategy = "right-action" if entry == "perfect-sensor" else "uniform"
    q, _ = sets(entry, strategy)
    if entry == "deterministic":
        assert q.almost_sure.all() and not q.sure[0]
    else:
        assert q.sure.all()


def test_sets_sensor_by_reading_is_sure() -> None:
    # b reads x (-> P -> {a, c}) or y (-> Q -> G); from a, x -> P -> G; from c, y -> Q -> G:
    # every run ends within two steps
    q, _ = sets("sets-sensor", "by-reading")
    assert q.sure.all()


def test_sets_are_nested() -> None:
    for entry, strategy in [("adversarial", "uniform"), ("partial-adversary", "uniform"),
                            ("probabilistic-sensor", "hedge"), ("trap-cycle", "uniform")]:
        q, _ = sets(entry, strategy)
        assert not (q.sure & ~q.almost_sure).any()
        assert not (q.almost_sure & ~q.positive).any()
        assert not (q.positive & ~q.possible).any()
        assert not (q.almost_sure & ~q.almost_sure_some).any()
        assert not (q.almost_sure_some & ~q.possible).any()
        assert np.array_equal(q.trap, ~q.possible)


# -- the guess-and-verify fast path against the layered attractor ----------------------------------
_CONDITIONS = [(p, c, s) for p in ("any", "all") for c in ("any", "all") for s in ("any", "all")]


def _check_fast_path(ind: Any) -> int:
    """Every verified guess equals the layered fixpoint; returns how many guesses verified."""
    n = ind.n_states
    rng = np.random.default_rng(0)
    verified = 0
    for pair, sc, state in _CONDITIONS:
        for within in (None, rng.random(n) < 0.8):
            kw = {"pair": pair, "sc": sc, "state": state, "within": within}
            ref = _attractor_layered(ind, ind.goal, row="any", **kw)
            fast = _attractor_guess(ind, ind.goal, allowed_rows=None, allowed_sc=None, **kw)
            if fast is not None:
                verified += 1
                assert np.array_equal(fast.inside, ref.inside), (pair, sc, state)
                assert (fast.rank[ref.inside] >= 0).all() and (fast.rank[~ref.inside] == -1).all()
    return verified


@pytest.mark.parametrize(("entry", "strategy"), cases())
def test_fast_attractor_matches_layered_on_catalogue(entry: str, strategy: str) -> None:
    _check_fast_path(induced(entry, strategy))


def test_fast_attractor_verifies_on_the_grid() -> None:
    # G(8): the positive attractor has 2(N-1) layers; the fast path must verify and agree.
    task = grid(8)
    assert _check_fast_path(induce(task, uniform(task))) > 0


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=4))
def test_fast_attractor_matches_layered_on_random_tasks(doc: dict[str, Any]) -> None:
    task = task_from_dict(doc, source="hypothesis")
    for name in ["uniform", *sorted(task.strategies)]:
        _check_fast_path(induce(task, load_strategy(task, name)))
