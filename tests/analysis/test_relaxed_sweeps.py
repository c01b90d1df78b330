"""Over-relaxed sweeps of the compiled engine (issue 11): their factors, their values, their
hand-off to policy iteration, and the stable counting sort that orders them."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from _shapes import corridor, corridor_closed_form

from jostle.analysis import _kernels, _topo
from jostle.analysis.expected import expected_steps
from jostle.induced import induce
from jostle.strategy import uniform
from jostle.tasks import grid

pytestmark = pytest.mark.skipif(not _kernels.available(), reason="numba not installed")


def test_relaxation_factors_on_a_biased_corridor() -> None:
    # corridor 0..n (goal 0): i -> i-1 w.p. p, -> min(i+1, n) w.p. q = 1-p, swept 1, 2, ..., n.
    # A row's masses on the states swept before (l) and after (u), off its own state: inner
    # states l = p, u = q, factor min(0.98 / max(p, q), 1 / (1 - q)) = 0.98 / p; state 1 (its
    # move to 0 leaves the component) l = 0, u = q: min(0.98 / q, 1 / p) = 1 / p; state n (its
    # move up stays put) l = p, u = 0: min(0.98, 1) -> at least 1, so 1.
    n, p = 12, 0.6
    ind = induce(corridor(n, p=p, lazy=False), uniform(corridor(n, p=p, lazy=False)))
    arr = _kernels._cached_arrays(ind)
    states = np.arange(1, n + 1, dtype=np.int64)
    om = _kernels._relaxation(states, ind.n_states, arr[0], arr[1], arr[2], arr[4], arr[5],
                              arr[6], arr[7])
    want = np.full(n, (1 - _kernels.RELAX_MARGIN) / p)
    want[0] = 1 / p
    want[-1] = 1.0
    np.testing.assert_allclose(om, want, rtol=1e-12)
    # swept from the far end instead, inner states have l = q, u = p: min(0.98 / p, 1 / q) =
    # 0.98 / p again; state n (first) puts its whole move after it (u = 1: 0.98, so 1), and
    # state 1 (last) its whole in-component mass before it (l = q, u = 0: min(0.98 / q, 1))
    om_rev = _kernels._relaxation(states[::-1].copy(), ind.n_states, arr[0], arr[1], arr[2],
                                  arr[4], arr[5], arr[6], arr[7])
    np.testing.assert_allclose(om_rev[1:-1], (1 - _kernels.RELAX_MARGIN) / p, rtol=1e-12)
    assert om_rev[0] == om_rev[-1] == 1.0


@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_relaxed_sweeps_reach_policy_iterations_value_on_a_grid(
        monkeypatch: pytest.MonkeyPatch, adversary: str) -> None:
    # G(80): one component of 6 399 states (>= BIG_MIN, all of F), which the whole-set engine
    # took before; the over-relaxed sweeps now answer it alone, certified to the same values
    task = grid(80)
    got = expected_steps(induce(task, uniform(task)), adversary=adversary, tol=1e-9)
    assert got.method.startswith("topological (1 components, largest 6399, 1 by over-relaxed "
                                 "sweeps)")
    assert "policy iteration" not in got.method
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: False)  # the NumPy policy iteration
        ref = expected_steps(induce(task, uniform(task)), adversary=adversary, tol=1e-9)
    assert "policy-iteration" in ref.method
    np.testing.assert_allclose(got.values, ref.values, rtol=2e-9)
    # two certified brackets of one value: they intersect at every state
    assert (got.lower <= ref.upper).all() and (ref.lower <= got.upper).all()


def test_slow_relaxed_sweeps_hand_the_component_to_policy_iteration() -> None:
    # a nearly fair corridor of 6 000 states: over-relaxed sweeps would need tens of
    # thousands of sweeps (their rate is steady near 1), so they give up after their patience
    # and policy iteration answers; the value is the closed form (thesis-notes §3.4.2)
    n, p = 6000, 0.52
    task = corridor(n, p=p, lazy=False)
    got = expected_steps(induce(task, uniform(task)), adversary="worst", tol=1e-9)
    assert "1 by policy iteration" in got.method and "over-relaxed" not in got.method
    np.testing.assert_allclose(got.values[1:], corridor_closed_form(n, p)[1:], rtol=1e-8)


def test_sort_within_components_is_stable_by_counting_or_merging() -> None:
    # both paths (keys spanning a few times the component, as attractor ranks; or widely)
    # give NumPy's stable sort of each component
    from jostle.analysis._kernels_graph import _sort_within

    rng = np.random.default_rng(7)
    for trial in range(300):
        n = int(rng.integers(1, 200))
        order = rng.permutation(n).astype(np.int64)
        k = min(n - 1, int(rng.integers(0, 6)))
        cuts = np.sort(rng.choice(np.arange(1, n), size=k, replace=False)) if k else []
        comp_ptr = np.concatenate([[0], cuts, [n]]).astype(np.int64)
        span = 3 if trial % 2 else 50 * n + 7
        key = rng.integers(-1, span, size=n).astype(np.int64)
        want = order.copy()
        for a, b in itertools.pairwise(comp_ptr):
            seg = want[a:b].copy()
            want[a:b] = seg[np.argsort(key[seg], kind="stable")]
        np.testing.assert_array_equal(_sort_within(order, comp_ptr, key), want)
