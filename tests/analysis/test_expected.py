"""Golden values of expected steps and reach probabilities, with citations, and invariants.

Golden values come from the thesis (chapter 1, verbatim in /work/shared/spec/thesis-ch1.txt) or
from closed forms derived in /work/shared/spec/thesis-notes.md; each test says which.  Exact
values are compared as :class:`fractions.Fraction` (``exact=True``), float ones to 1e-9 relative.
"""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jostle.tasks
from catalogue import induced, task_dicts
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError, ParameterError
from jostle.induced import InducedModel, induce
from jostle.io.convert import task_from_dict
from jostle.io.files import load_strategy
from jostle.strategy import uniform


def _uniform(task: Any) -> InducedModel:
    return induce(task, uniform(task))


# -- thesis figure 1.17 ----------------------------------------------------------------------------
def test_three_state_uniform_is_exactly_two() -> None:
    # Thesis fig. 1.17, thesis-ch1.txt L1355-1362: choosing A1 or A2 with probability 1/2 each
    # "the expected time until the goal is attained is no greater than two", and (waiting-time
    # argument) exactly two against the adversary of L1334-1338; it holds "for every possible
    # interpretation of the underlying non-deterministic model", so the best case is also 2.
    ind = _uniform(jostle.tasks.three_state())
    for adv in ("worst", "best"):
        es = expected_steps(ind, adversary=adv, exact=True)
        assert es.exact == (Fraction(2), Fraction(2), Fraction(0))
        assert es.start_exact == 2
        fl = expected_steps(ind, adversary=adv)
        np.testing.assert_allclose(fl.values, [2.0, 2.0, 0.0], rtol=1e-12, atol=1e-12)
        assert fl.lower[0] <= 2.0 <= fl.upper[0]
    rp = reach_probability(ind, exact=True)
    assert rp.exact == (1, 1, 1)
    # no guaranteed strategy (L1315-1321): under uniform no state is reached *surely*
    q = qualitative(ind)
    assert list(q.category) == ["almost-sure", "almost-sure", "sure"]


def test_three_state_probabilistic_always_a1() -> None:
    # thesis-ch1.txt L1381-1388: with the branches probabilistic (1/2 each), always executing A1
    # "would succeed in a single step" from s1 and "in the expected time of three steps" from s2.
    task = jostle.tasks.three_state(probabilistic=True)
    ind = induce(task, load_strategy(task, "always-A1"))
    es = expected_steps(ind, exact=True)
    assert es.exact == (Fraction(1), Fraction(3), Fraction(0))
    assert es.start_exact == 3 and es.start_state == "s2"
    np.testing.assert_allclose(expected_steps(ind).values, [1.0, 3.0, 0.0], rtol=1e-12)


def test_three_state_always_a1_fails_against_the_adversary() -> None:
    # L1315-1321: no deterministic strategy is guaranteed; against the adversary "always A1" from
    # s2 can be kept in s2 forever: Pmin = 0 there, worst-case steps infinite (never a large
    # finite number), while from s1 it takes one step.
    ind = induced("three-state", "always-A1")
    es = expected_steps(ind, exact=True)
    assert es.exact == (Fraction(1), None, Fraction(0))
    assert es.values[0] == 1.0 and np.isinf(es.values[1])
    assert reach_probability(ind, exact=True).exact == (1, 0, 1)
    assert np.isinf(expected_steps(ind).start)


def test_worst_with_infinite_states_warns_nothing() -> None:
    # pytest runs with warnings as errors, so any RuntimeWarning fails this test (regression: the
    # residual once computed inf - inf on the infinite states)
    ind = induced("three-state", "always-A1")
    es = expected_steps(ind, adversary="worst")
    assert np.isinf(es.values[1])


# -- 1-D random walks (thesis-notes §3.4.2) --------------------------------------------------
def _walk_closed_form(n: int, p: Fraction, i: int) -> Fraction:
    # thesis-notes §3.4.2 (derived; D_i = E_i - E_{i-1}, p D_i = 1 + q D_{i+1}, D_n = 1/p):
    # unbiased E_i = i(2n - i + 1);
    # biased, r = q/p: E_i = [i - (r^(n-i+1) - r^(n+1))/(1 - r)]/(p - q)
    q = 1 - p
    if p == q:
        return Fraction(i * (2 * n - i + 1))
    r = q / p
    return (i - (r ** (n - i + 1) - r ** (n + 1)) / (1 - r)) / (p - q)


@pytest.mark.parametrize("n", [5, 10, 20])
@pytest.mark.parametrize("p", ["1/2", "3/5", "2/5"])
def test_random_walk_closed_forms(n: int, p: str) -> None:
    ind = _uniform(jostle.tasks.random_walk(n, p))
    tol = 1e-9
    es = expected_steps(ind, exact=True, tol=tol)
    want = [_walk_closed_form(n, Fraction(p), i) for i in range(n + 1)]
    assert es.exact == tuple(want)
    # the float engine, certified to tol relative
    fl = expected_steps(ind, tol=tol)
    np.testing.assert_allclose(fl.values, [float(w) for w in want], rtol=tol)
    assert ((fl.lower <= fl.values) & (fl.values <= fl.upper)).all()
    assert ((fl.lower <= [float(w) for w in want]) & ([float(w) for w in want] <= fl.upper)).all()
    # a single action and no adversary: best = worst
    assert expected_steps(ind, adversary="best", exact=True, tol=tol).exact == tuple(want)


def test_random_walk_exact_is_not_limited_by_the_float_certificate() -> None:
    # thesis-notes §3.4.2: p = 0.4, n = 30 gives E_30 = 2,876,101 (drift away from the goal);
    # exact=True verifies optimality in rationals, whatever the float certificate achieves
    ind = _uniform(jostle.tasks.random_walk(30, "2/5"))
    es = expected_steps(ind, exact=True)
    assert es.exact is not None and es.exact[30] == _walk_closed_form(30, Fraction(2, 5), 30)
    assert round(float(es.exact[30])) == 2_876_101


def test_random_walk_long_horizon_certifies_at_default_tol() -> None:
    ind = _uniform(jostle.tasks.random_walk(30, "2/5"))
    es = expected_steps(ind)
    assert es.values[30] == pytest.approx(float(_walk_closed_form(30, Fraction(2, 5), 30)),
                                          rel=1e-9)


def test_random_walk_closed_form_matches_notes_numbers() -> None:
    # the figures thesis-notes §3.4.2 quotes: n = 10: E_1 = 20, E_5 = 80, E_10 = 110 (unbiased);
    # p = 0.6: E_1 = 4.91, E_5 = 23.86, E_10 = 40.17; p = 0.4: E_10 = 800; n = 20: E_20 = 49,764.
    def e(n: int, p: str, i: int) -> float:
        ind = _uniform(jostle.tasks.random_walk(n, p))
        return float(expected_steps(ind).values[i])
    assert [round(e(10, "1/2", i)) for i in (1, 5, 10)] == [20, 80, 110]
    assert [round(e(10, "3/5", i), 2) for i in (1, 5, 10)] == [4.91, 23.86, 40.17]
    assert round(e(10, "2/5", 10)) == 800
    assert round(e(20, "2/5", 20)) == 49_764


# -- keys in the dark (thesis-ch1.txt L1189-1197, thesis-notes §2.4) ------------------------------
@pytest.mark.parametrize(("n", "k"), [(5, 2), (10, 3), (7, 1), (4, 4), (100, 50)])
def test_keys_fixed_order_worst_case(n: int, k: int) -> None:
    # L1191-1192: "if he tries the keys in order, in the worst case he may need to try n - k + 1
    # keys before success"; an adversary who helps gives success on the first try.
    ind = _uniform(jostle.tasks.keys_in_the_dark(n, k, variant="fixed-order"))
    assert expected_steps(ind, exact=True).start_exact == n - k + 1
    assert expected_steps(ind, adversary="best", exact=True).start_exact == 1
    q = qualitative(ind)
    assert q.sure[ind.start].all()  # a guaranteed strategy: bounded, hence surely


@pytest.mark.parametrize(("n", "k"), [(5, 2), (10, 3), (7, 1), (4, 4), (100, 50)])
def test_keys_with_replacement(n: int, k: int) -> None:
    # L1192-1194: "if he tries them randomly (with replacement) ... the expected number is n/k"
    ind = _uniform(jostle.tasks.keys_in_the_dark(n, k, variant="with-replacement"))
    assert expected_steps(ind, exact=True).start_exact == Fraction(n, k)


@pytest.mark.parametrize(("n", "k"), [(5, 2), (10, 3), (7, 1), (4, 4), (100, 50)])
def test_keys_without_replacement(n: int, k: int) -> None:
    # thesis-notes §2.4 (derived): a random permutation needs (n + 1)/(k + 1) tries on average;
    # n = 10, k = 3 gives 11/4 and n = 100, k = 50 gives 101/51.
    ind = _uniform(jostle.tasks.keys_in_the_dark(n, k, variant="without-replacement"))
    assert expected_steps(ind, exact=True).start_exact == Fraction(n + 1, k + 1)


@pytest.mark.parametrize(("n", "k"), [(4, 2), (5, 2), (6, 3), (5, 1), (3, 3)])
def test_keys_arrangements_uniform(n: int, k: int) -> None:
    # The placements of the good keys as states (the adversary picks one); uniform over the n
    # keys succeeds with probability k/n each try whatever the placement: n/k (L1192-1194).
    ind = _uniform(jostle.tasks.keys_in_the_dark(n, k, variant="arrangements"))
    es = expected_steps(ind, exact=True)
    assert es.start_exact == Fraction(n, k)
    assert all(v == Fraction(n, k) for v, st_ in zip(es.exact or (), ind.start) if st_)


# -- options and failure modes ---------------------------------------------------------------------
def test_adversary_option_lists_valid_values() -> None:
    ind = induced("one-state", "uniform")
    with pytest.raises(ParameterError, match=re.escape("adversary='typo': expected one of "
                                                       "'worst', 'best'")):
        expected_steps(ind, adversary="typo")


def test_max_iter_zero_raises_convergence_error() -> None:
    # design §2.5: a solver that cannot certify says so
    ind = induced("three-state", "uniform")
    with pytest.raises(ConvergenceError, match="did not converge within max_iter=0") as info:
        expected_steps(ind, max_iter=0)
    assert info.value.n_iter == 0


def test_one_state_geometric() -> None:
    # one non-goal state left for G with probability 1/3: geometric, E = 1/(1/3) = 3
    # (thesis-notes §3.4.1, E[T] = 1/p)
    es = expected_steps(induced("one-state", "uniform"), exact=True)
    assert es.exact == (Fraction(3), Fraction(0))


def test_deterministic_birth_death() -> None:
    # a -f-> b, b -{f, back}-> {c, a}, c -{f, back}-> {G, b}, uniform: E_c = 1 + E_b/2,
    # E_b = 1 + (E_a + E_c)/2, E_a = 1 + E_b, hence E = (9, 8, 5) (solved by hand)
    es = expected_steps(induced("deterministic", "uniform"), exact=True)
    assert es.exact == (Fraction(9), Fraction(8), Fraction(5), Fraction(0))


def test_start_in_goal_is_zero() -> None:
    es = expected_steps(induced("start-in-goal", "uniform"), exact=True)
    assert es.start == 0.0 and es.start_exact == 0


def test_to_dict_has_values_and_bounds() -> None:
    d = expected_steps(induced("three-state", "uniform")).to_dict()
    assert d["adversary"] == "worst" and d["converged"] is True
    assert d["values"]["s1"] == pytest.approx(2.0, rel=1e-12)
    assert d["lower"]["s1"] <= d["values"]["s1"] <= d["upper"]["s1"]


# -- invariants (hypothesis) -----------------------------------------------------------------------
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=4))
def test_worst_at_least_best_and_probabilities_in_unit_interval(doc: dict[str, Any]) -> None:
    task = task_from_dict(doc, source="hypothesis")
    for name in ["uniform", *sorted(task.strategies)]:
        ind = induce(task, load_strategy(task, name))
        q = qualitative(ind)
        w = expected_steps(ind, adversary="worst", qual=q)
        b = expected_steps(ind, adversary="best", qual=q)
        assert (w.values >= b.values * (1 - 1e-9)).all()  # inf >= anything
        assert (b.values >= 0).all() and (w.values[ind.goal] == 0).all()
        rp = reach_probability(ind, qual=q)
        assert ((rp.values >= 0) & (rp.values <= 1)).all()
        assert ((rp.lower >= 0) & (rp.upper <= 1) & (rp.lower <= rp.upper)).all()
        assert (rp.values[q.almost_sure] == 1).all() and (rp.values[~q.positive] == 0).all()
        # finite worst-case steps exactly where Pmin = 1
        assert np.array_equal(np.isfinite(w.values), q.almost_sure)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts(max_non_goal=4), st.data())
def test_adding_goal_states_never_increases_worst_steps(doc: dict[str, Any],
                                                        data: st.DataObject) -> None:
    # Under a fixed state-indexed strategy, absorbing more states can only shorten every run, so
    # the worst case (a supremum over adversaries) cannot increase (Task.with_goal).
    task = task_from_dict(doc, source="hypothesis")
    extra = np.array(data.draw(st.lists(st.booleans(), min_size=task.n_states,
                                        max_size=task.n_states)))
    bigger = task.with_goal(task.goal | extra)
    strat = uniform(task)
    assert (strat.table != uniform(bigger).table).nnz == 0  # same strategy on both
    w1 = expected_steps(induce(task, strat)).values
    w2 = expected_steps(induce(bigger, strat)).values
    assert (w2 <= w1 * (1 + 1e-9) + 1e-12).all(), (w1, w2)
    assert (w2[bigger.goal] == 0).all()
    p1 = reach_probability(induce(task, strat)).values
    p2 = reach_probability(induce(bigger, strat)).values
    assert (p2 >= p1 - 1e-9).all()


@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_qualitative_relative_reach_is_the_rounds_result(adversary: str,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    # a relative Pmin/Pmax whose every state the qualitative sets decide is returned at once
    # (expected._qualitative_reach): values, bracket, policy, method and tolerance must be
    # what the absolute rounds returned before, on every catalogue model and the traps
    from catalogue import cases
    from jostle.analysis import expected as expected_mod

    seen = 0
    for entry, strat in cases():
        ind = induced(entry, strat)
        got = reach_probability(ind, adversary=adversary, tol=1e-6, relative=True)
        with monkeypatch.context() as m:
            m.setattr(expected_mod, "_qualitative_reach", lambda *a, **k: None)
            want = reach_probability(ind, adversary=adversary, tol=1e-6, relative=True)
        assert got.method == want.method and got.tol == want.tol
        for a, b in ((got.values, want.values), (got.lower, want.lower),
                     (got.upper, want.upper), (got.policy.sc_choice, want.policy.sc_choice),
                     (got.policy.row_choice, want.policy.row_choice)):
            np.testing.assert_array_equal(a, b)
        seen += got.method.startswith("qualitative")
    assert seen > 0
