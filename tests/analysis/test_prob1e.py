"""The Pmax = 1 set by end components (jostle.analysis._prob1e) against the Prob1E fixpoint.

Golden values: the fixpoint rounds of ``Qualitative._prob1e`` from ``possible`` (de Alfaro's
Prob1E, Baier & Katoen alg. 45) are the reference; on hand shapes the set is known in closed
form (a ruin: only the goal; a corridor that reflects: every state).
"""

from __future__ import annotations

import importlib
import time

import numpy as np
import pytest
from _shapes import corridor
from test_maxreach import _random_ind, _ruin

from jostle.analysis import _prob1e
from jostle.analysis._prob1e import prob1e_by_components
from jostle.induced import induce
from jostle.strategy import uniform

qualitative_mod = importlib.import_module("jostle.analysis.qualitative")


def _fixpoint_only(ind, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:  # type: ignore[no-untyped-def]
    with monkeypatch.context() as m:
        m.setattr(qualitative_mod, "_PROB1E_ROUNDS", 10**12)
        return qualitative_mod.qualitative(ind).almost_sure_some.copy()


@pytest.mark.parametrize("seed", range(150))
def test_components_equal_the_fixpoint_on_random_models(seed: int,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    ind = _random_ind(seed)
    ref = _fixpoint_only(ind, monkeypatch)
    np.testing.assert_array_equal(prob1e_by_components(ind), ref)
    with monkeypatch.context() as m:  # the work list from the first layer on
        m.setattr(_prob1e, "_LAYERS", 0)
        np.testing.assert_array_equal(prob1e_by_components(ind), ref)


@pytest.mark.parametrize("stay", [False, True])
def test_ruin_has_pmax_one_only_at_the_goal(stay: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    ind = _ruin(300, (0.4, 0.7), stay)
    want = np.zeros(302, dtype=bool)
    want[0] = True
    np.testing.assert_array_equal(prob1e_by_components(ind), want)
    np.testing.assert_array_equal(_fixpoint_only(ind, monkeypatch), want)


def test_lazy_corridor_has_pmax_one_everywhere() -> None:
    task = corridor(3000)
    ind = induce(task, uniform(task))
    assert prob1e_by_components(ind).all()
    assert qualitative_mod.qualitative(ind).almost_sure_some.all()


def test_ruin_that_may_stay_is_linear() -> None:
    # the fixpoint rounds alone peel one state each here: 5.4 s at 1 400 states, 32 s at 5 000
    # (NumPy), 38 s at 20 000 (compiled); by end components 0.16 s at 20 000 (measured)
    ind = _ruin(20_000, (0.4, 0.7), True)
    t0 = time.perf_counter()
    u = qualitative_mod.qualitative(ind).almost_sure_some
    seconds = time.perf_counter() - t0
    assert u.sum() == 1 and u[0]
    assert seconds < 10, f"Pmax = 1 on a 20 000-state ruin took {seconds:.1f} s"


@pytest.mark.parametrize("seed", range(0, 150, 3))
def test_rounds_from_the_components_give_the_same_set_and_a_proper_witness(
        seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    ind = _random_ind(seed)
    ref = _fixpoint_only(ind, monkeypatch)
    with monkeypatch.context() as m:  # the components at once, then the verifying rounds
        m.setattr(qualitative_mod, "_PROB1E_ROUNDS", 1)
        q = qualitative_mod.qualitative(ind)
        np.testing.assert_array_equal(q.almost_sure_some, ref)
        sc, _rows = q.prob1e_witness
    inner = ref & ~ind.goal
    assert (sc[inner] >= 0).all()


@pytest.mark.parametrize("rounds", [4, 1, 10**12])
def test_compiled_rounds_equal_numpy_rounds_set_and_witness(
        rounds: int, monkeypatch: pytest.MonkeyPatch) -> None:
    # the compiled Prob1E (jostle.analysis._kernels_prob1e.prob1e: rounds and witness in one
    # call) against the NumPy rounds it replaces, on 150 random models and the hand shapes
    # (the proper adversary's rows too: compiled with the witness, else first_safe_rows);
    # rounds = 1 takes the end components first, 10**12 the rounds alone
    pytest.importorskip("numba")
    models = [_random_ind(seed) for seed in range(150)]
    models += [_ruin(40, (0.4, 0.7), True), induce(corridor(50), uniform(corridor(50)))]
    monkeypatch.setattr(qualitative_mod, "_PROB1E_ROUNDS", rounds)
    for i, ind in enumerate(models):
        got = {}
        for kernels in (True, False):
            with monkeypatch.context() as m:
                m.setattr(qualitative_mod, "_use_kernels", lambda ind, k=kernels: k)
                q = qualitative_mod.qualitative(ind)
                got[kernels] = (q.almost_sure_some.copy(), *q.prob1e_witness, *q.prob1e_safe,
                                q.prob1e_rows)
        for a, b in zip(got[True], got[False]):
            np.testing.assert_array_equal(a, b, err_msg=str(i))


@pytest.mark.parametrize("seed", range(40))
def test_safe_choices_follow_the_states_leaving(seed: int) -> None:
    # _kernels_prob1e._leave keeps the safe rows and sensor choices of Prob1E's set current as
    # states leave it, by their reverse edges alone: the arrays equal a new pass over every
    # row (_safe_choices) of the smaller set, on simple and mixed models alike
    pytest.importorskip("numba")
    from jostle.analysis import _kernels_prob1e as kp
    from jostle.analysis import _kernels_qual as kq
    from jostle.analysis._kernels import _cached_arrays

    ind = _random_ind(seed)
    arr = _cached_arrays(ind)
    rt_ptr, rt_idx, row_pair, wt_ptr, wt_idx, _, pair_st = kq._reverse(ind)
    rng = np.random.default_rng(seed)
    n, n_rows, n_sc = ind.n_states, len(arr[5]) - 1, len(arr[1]) - 1
    u = rng.random(n) < 0.8
    safe_row, sc_safe = np.zeros(n_rows, np.bool_), np.zeros(n_sc, np.bool_)
    kp._safe_choices(u, arr[5], arr[6], arr[4], arr[1], arr[2], safe_row, sc_safe)
    for _ in range(3):
        out = rng.random(n) < 0.2
        kp._leave(u, out, rt_ptr, rt_idx, row_pair, wt_ptr, wt_idx, pair_st, arr[4], safe_row,
                  sc_safe)
        want_row, want_sc = np.zeros(n_rows, np.bool_), np.zeros(n_sc, np.bool_)
        kp._safe_choices(u, arr[5], arr[6], arr[4], arr[1], arr[2], want_row, want_sc)
        np.testing.assert_array_equal(safe_row, want_row)
        np.testing.assert_array_equal(sc_safe, want_sc)
