"""Certified maximal reach probability, Pmax (issue 11): ``reach_probability(adversary="best")``.

Golden values come from independent derivations: closed forms of hand models (one where the best
adversary must leave an end component, gambler's ruins with a choice, 0/1/intermediate mixes),
the exact brute-force reference (:func:`jostle.analysis._reference.reference`, every memoryless
deterministic adversary evaluated in rational arithmetic, the max taken per state) on random
models, and Storm's ``Pmax=? [F "goal"]`` (exact engine) on exported models and stormpy's
shipped examples.  The certificate is tested on its own: a deliberately wrong upper bound fails.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _shapes import task_of
from hypothesis import HealthCheck, assume, given, settings

from catalogue import cases, induced, task_dicts
from jostle.analysis import maxreach
from jostle.analysis._mec import flatten, maximal_end_components
from jostle.analysis._reference import count_policies, evaluate_adversary, reference
from jostle.analysis.expected import reach_probability
from jostle.analysis.maxreach import max_reach_probability, upper_violation
from jostle.analysis.qualitative import qualitative
from jostle.errors import ConvergenceError, ParameterError
from jostle.induced import InducedModel, induce
from jostle.io.convert import task_from_dict
from jostle.io.files import load_strategy
from jostle.strategy import uniform


def _ind(n: int, rows: list[tuple[int, int, int, int, float]], goal: list[int],
         n_actions: int = 1) -> InducedModel:
    """Induced model (uniform strategy) from (state, action, choice, next, prob) entries."""
    s, a, c, t, p = (np.array(x) for x in zip(*rows))
    g = np.zeros(n, dtype=bool)
    g[goal] = True
    task = task_of("hand", n, (s.astype(np.int64), a.astype(np.int64), c.astype(np.int64),
                               t.astype(np.int64), p.astype(np.float64)), g,
                   np.ones(n, dtype=bool), n_actions=n_actions)
    return induce(task, uniform(task))


def _check_certificate(r: Any, tol: float = 1e-9) -> None:
    assert (r.lower <= r.values).all() and (r.values <= r.upper).all()
    assert float((r.upper - r.lower).max()) <= tol
    assert (r.lower >= 0).all() and (r.upper <= 1).all()


# -- hand models with closed forms -------------------------------------------------------------------
def _leave_ec() -> InducedModel:
    # 0 goal, 1 trap; 2 <-> 3 form an end component (choice 0 at each); the exits are
    # 2: 1/2 goal, 1/2 trap and 3: 4/5 goal, 1/5 trap.  Pmax = 4/5 on {2, 3}: the best adversary
    # walks to 3 and leaves there.  (Staying forever has probability 0; value iteration from
    # above would keep 1, the greatest fixed point.)
    rows = [(2, 0, 0, 3, 1.0), (2, 0, 1, 0, 0.5), (2, 0, 1, 1, 0.5),
            (3, 0, 0, 2, 1.0), (3, 0, 1, 0, 0.8), (3, 0, 1, 1, 0.2)]
    return _ind(4, rows, [0])


def test_best_adversary_leaves_the_end_component() -> None:
    ind = _leave_ec()
    r = reach_probability(ind, adversary="best")
    np.testing.assert_allclose(r.values, [1.0, 0.0, 0.8, 0.8], rtol=0, atol=1e-12)
    _check_certificate(r)
    assert r.adversary == "best"
    # the returned adversary attains the value
    ref = reference(ind, exact=True)
    assert ref.p_max[2] == ref.p_max[3] == Fraction(4, 5)
    # the worst adversary loops forever: Pmin = 0 (the default path is unchanged)
    np.testing.assert_array_equal(reach_probability(ind).values, [1.0, 0.0, 0.0, 0.0])


def test_end_components_found_on_the_flat_model() -> None:
    ind = _leave_ec()
    flat = flatten(ind)
    q = qualitative(ind)
    M = q.possible & ~q.almost_sure_some
    wpos = ind.W.copy()
    used = (wpos.T @ M[ind.sc_state].astype(np.float64)) > 0
    label, internal, k = maximal_end_components(flat, np.concatenate([M, used]))
    assert k == 1
    assert label[2] == label[3] == 0 and label[0] == label[1] == -1
    # internal choices: the sensor choices of 2 and 3 and the rows 2 -> 3, 3 -> 2
    rows_internal = np.flatnonzero(internal[flat.n_sc:])
    assert sorted(int(ind.model.rows[[r]].indices[0]) for r in rows_internal) == [2, 3]


def _naive_mecs(flat: Any, region: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The textbook fixpoint without the frontier cascade: (partition key per node, internal)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    C = flat.C
    nc, N = C.shape
    ec = np.repeat(np.arange(nc), np.diff(C.indptr))
    es = C.indices
    eo = flat.owner[ec]
    allowed = region[flat.owner] & ~(np.bincount(ec[~region[es]], minlength=nc) > 0)
    while True:
        cand = np.bincount(flat.owner[allowed], minlength=N) > 0
        live = allowed[ec] & cand[es]
        G = sp.csr_array((np.ones(int(live.sum())), (eo[live], es[live])), shape=(N, N))
        _, lab = connected_components(G, directed=True, connection="strong")
        bad = ~cand[es] | (lab[es] != lab[eo])
        new = allowed & ~(np.bincount(ec[bad], minlength=nc) > 0)
        if np.array_equal(new, allowed):
            return np.where(cand, lab, -1), allowed
        allowed = new


@pytest.mark.parametrize("seed", range(4))
def test_mecs_equal_the_textbook_fixpoint_on_larger_models(seed: int) -> None:
    # 3000 states: chains with stay choices, random jumps, so that the cascade's vectorised
    # frontiers (> 256 nodes) and its work-list tail both run
    rng = np.random.default_rng(seed)
    n = 3000
    rows = []
    for s in range(2, n):
        rows += [(s, 0, 0, s - 1, 0.5), (s, 0, 0, min(s + 1, n - 1), 0.5)]
        if rng.random() < 0.5:
            rows.append((s, 0, 1, s, 1.0))
        t1, t2 = int(rng.integers(0, n)), int(rng.integers(2, n))
        if rng.random() < 0.3 and t1 != t2:
            rows += [(s, 0, 2, t1, 0.5), (s, 0, 2, t2, 0.5)]
        if rng.random() < 0.2:
            rows.append((s, 1, 0, 1, 1.0))
    ind = _ind(n, rows, [0], n_actions=2)
    flat = flatten(ind)
    region = np.zeros(flat.n_nodes, dtype=bool)
    region[2:n] = True
    region[n:] = (ind.W.T @ region[:n][ind.sc_state].astype(np.float64)) > 0
    label, internal, _ = maximal_end_components(flat, region)
    ref_lab, ref_internal = _naive_mecs(flat, region)
    np.testing.assert_array_equal(internal, ref_internal)
    assert np.array_equal(label < 0, ref_lab < 0)
    inside = label >= 0
    # the same partition: the pairs (ours, theirs) are in one-to-one correspondence
    pairs = np.unique(np.stack([label[inside], ref_lab[inside]]), axis=1)
    assert len(np.unique(pairs[0])) == len(np.unique(pairs[1])) == pairs.shape[1]
    r = reach_probability(ind, adversary="best")
    _check_certificate(r)


def _ruin(n: int, ps: tuple[float, ...], stay: bool) -> InducedModel:
    """Gambler's ruin: goal 0, ruin n + 1; inner i steps to i - 1 w.p. p (one choice per p),
    else to i + 1, or (``stay``) holds in place."""
    rows = []
    for i in range(1, n + 1):
        for c, p in enumerate(ps):
            rows += [(i, 0, c, i - 1, p), (i, 0, c, i + 1, 1.0 - p)]
        if stay:
            rows.append((i, 0, len(ps), i, 1.0))
    return _ind(n + 2, rows, [0])


def _ruin_closed_form(n: int, p: float) -> np.ndarray:
    # f(i) = P[hit 0 before N = n + 1], f(i) = p f(i-1) + (1-p) f(i+1): f = (r^i - r^N)/(1 - r^N)
    # with r = p/(1-p) (p != 1/2)
    N = n + 1
    r = p / (1.0 - p)
    i = np.arange(N + 1, dtype=np.float64)
    return (r ** i - r ** N) / (1.0 - r ** N)


@pytest.mark.parametrize("stay", [False, True])
def test_gamblers_ruin_with_a_choice(stay: bool) -> None:
    n = 30
    ind = _ruin(n, (0.4, 0.7), stay)
    r = reach_probability(ind, adversary="best")
    np.testing.assert_allclose(r.values, _ruin_closed_form(n, 0.7), rtol=0, atol=1e-10)
    _check_certificate(r)
    # Pmin: the worst adversary takes p = 0.4 (or stays forever)
    lo = reach_probability(ind).values
    np.testing.assert_allclose(lo, np.where(np.arange(n + 2) == 0, 1.0, 0.0) if stay
                               else _ruin_closed_form(n, 0.4), rtol=0, atol=1e-10)


def test_zero_one_and_intermediate_states() -> None:
    # 0 goal; 1 -> goal (Pmax 1); 2 -> trap 3 (Pmax 0); 4: 0.3 to 1, 0.7 to 2, or stays
    # (Pmax 0.3); 5: to 4 or to 1 with 1/2 and to 3 with 1/2 (Pmax 1/2); 6 loops only (0)
    rows = [(1, 0, 0, 0, 1.0), (2, 0, 0, 3, 1.0), (3, 0, 0, 3, 1.0),
            (4, 0, 0, 1, 0.3), (4, 0, 0, 2, 0.7), (4, 0, 1, 4, 1.0),
            (5, 0, 0, 4, 1.0), (5, 0, 1, 1, 0.5), (5, 0, 1, 3, 0.5), (6, 0, 0, 6, 1.0)]
    ind = _ind(7, rows, [0])
    r = reach_probability(ind, adversary="best")
    np.testing.assert_allclose(r.values, [1, 1, 0, 0, 0.3, 0.5, 0], rtol=0, atol=1e-12)
    _check_certificate(r)
    assert r.start == 0.0  # the start is still the minimum over K0 (the adversary picks it)


def test_mixed_pairs_inside_an_end_component() -> None:
    # two actions mixed 1/2-1/2 by the uniform strategy at state 2 (sensor choice = the state):
    # action 0 may loop (row 0) or fall into the trap 1 (row 1); action 1 reaches the goal.
    # The best adversary loops on action 0 and waits for action 1: Pmax(2) = 1 ... only with
    # the loop; with the loop removed at 3 (action 0 -> trap or 2) Pmax(3) = 1/2 + 1/2 Pmax(2).
    rows = [(2, 0, 0, 2, 1.0), (2, 0, 1, 1, 1.0), (2, 1, 0, 0, 1.0),
            (3, 0, 0, 1, 1.0), (3, 0, 1, 4, 1.0), (3, 1, 0, 0, 0.5), (3, 1, 0, 3, 0.5),
            (4, 0, 0, 1, 0.5), (4, 0, 0, 0, 0.5), (4, 1, 0, 4, 1.0)]
    ind = _ind(5, rows, [0], n_actions=2)
    r = reach_probability(ind, adversary="best")
    ref = reference(ind, exact=True)
    # within the certified gap (interval iteration's midpoint), and the bracket holds the value
    np.testing.assert_allclose(r.values, ref.p_max_values, rtol=0, atol=1e-9)
    assert all(Fraction(lo) <= x <= Fraction(up) for lo, x, up in zip(r.lower, ref.p_max, r.upper))
    assert ref.p_max[2] == 1
    _check_certificate(r)


# -- brute force: every memoryless deterministic adversary (the exact reference) --------------------
def _random_ind(seed: int) -> InducedModel:
    """A random model: goal 0, trap 1, self-loops and deterministic inner moves often (end
    components), 1-2 actions mixed by the uniform strategy, 1-3 adversary rows per pair, 1-3
    successors per row."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 8))
    na = int(rng.integers(1, 3))
    rows = []
    for s in range(2, n):
        for a in range(na):
            for c in range(int(rng.integers(1, 3))):
                succ = rng.choice(n, size=int(rng.integers(1, 4)), replace=False)
                if rng.random() < 0.5:
                    succ = np.unique(np.append(succ[:1], s))
                pr = rng.integers(1, 4, size=len(succ)).astype(np.float64)
                pr /= pr.sum()
                rows += [(s, a, c, int(t), float(p)) for t, p in zip(succ, pr)]
            if rng.random() < 0.4:  # a deterministic move among the inner states (cycles)
                rows.append((s, a, 2, int(rng.integers(2, n)), 1.0))
    return _ind(n, rows, [0], n_actions=na)


def _brute_forced(n: int) -> Iterator[tuple[int, InducedModel, Any]]:
    """``(seed, model, exact reference)`` for the first ``n`` random models small enough for
    the brute force over every deterministic adversary (at most 3000)."""
    for seed in range(n):
        ind = _random_ind(seed)
        if count_policies(ind) > 3000:
            continue
        yield seed, ind, reference(ind, exact=True)


def _assert_matches_reference(ind: InducedModel, r: Any, ref: Any) -> None:
    np.testing.assert_allclose(r.values, ref.p_max_values, rtol=0, atol=1e-9)
    # the certified bracket holds the exact value (up to the float model's own rounding)
    for s in range(ind.n_states):
        assert Fraction(r.lower[s]) <= ref.p_max[s] + Fraction(1, 10**13), s
        assert Fraction(r.upper[s]) >= ref.p_max[s] - Fraction(1, 10**13), s


def test_random_models_match_brute_force() -> None:
    solved = 0
    with_mec = 0
    for _seed, ind, ref in _brute_forced(120):
        r = reach_probability(ind, adversary="best")
        _assert_matches_reference(ind, r, ref)
        _check_certificate(r)
        if r.method != "qualitative":
            solved += 1
            q = qualitative(ind)
            M = q.possible & ~q.almost_sure_some
            used = (ind.W.T @ M[ind.sc_state].astype(np.float64)) > 0
            with_mec += maximal_end_components(flatten(ind), np.concatenate([M, used]))[2] > 0
    # the sample must exercise the numeric path and end components in the maybe set
    assert solved >= 50 and with_mec >= 10, (solved, with_mec)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task_dicts())
def test_random_tasks_with_sensors_match_brute_force(doc: dict[str, Any]) -> None:
    task = task_from_dict(doc, source="hypothesis")
    for name in ["uniform", *sorted(task.strategies)]:
        ind = induce(task, load_strategy(task, name))
        assume(count_policies(ind) <= 600)
        ref = reference(ind, exact=True)
        r = reach_probability(ind, adversary="best")
        _assert_matches_reference(ind, r, ref)


@pytest.mark.parametrize(("entry", "strategy"), cases())
def test_catalogue_matches_brute_force(entry: str, strategy: str) -> None:
    ind = induced(entry, strategy)
    if count_policies(ind) > 5000:
        pytest.skip("too many adversaries to enumerate")
    _assert_matches_reference(ind, reach_probability(ind, adversary="best"),
                              reference(ind, exact=True))


def test_lifted_adversary_attains_the_value() -> None:
    from jostle.analysis._reference import evaluate_adversary

    for seed in range(40):
        ind = _random_ind(seed)
        r = reach_probability(ind, adversary="best")
        va = evaluate_adversary(ind, r.policy.sc_choice, r.policy.row_choice, exact=True)
        np.testing.assert_allclose(np.array([float(x) for x in va.reach]), r.values,
                                   rtol=0, atol=1e-9)


# -- the certificate on its own ---------------------------------------------------------------------
def test_certificate_rejects_a_wrong_upper_bound() -> None:
    ind = _ruin(12, (0.4, 0.7), True)
    q = qualitative(ind)
    one, zero = q.almost_sure_some, ~q.possible
    r = reach_probability(ind, adversary="best", qual=q)
    # the certified super-fixed point (extended precision) passes; the float upper bound is it
    # rounded up
    sc, rows = maxreach._policy_on_targets(ind, q)
    *_, u = maxreach._solve(ind, ~one & ~zero, one, zero, sc, rows, tol=1e-9, max_iter=100)
    assert u is not None
    assert upper_violation(ind, u, target=one, zero=zero) <= 0
    assert (r.upper >= u).all() and (r.upper.astype(np.longdouble) - u).max() < 1e-15
    assert upper_violation(ind, np.where(zero, 0.0, 1.0), target=one, zero=zero) <= 0
    # below the value at one state: T u > u there
    bad = r.upper.copy()
    bad[6] -= 1e-6
    assert upper_violation(ind, bad, target=one, zero=zero) > 0
    # the exact value of the worse walk (p = 0.4) is a fixed point of that walk, not of T
    assert upper_violation(ind, _ruin_closed_form(12, 0.4), target=one, zero=zero) > 0
    # value below 1 on the target
    bad = r.upper.copy()
    bad[0] = 0.5
    assert upper_violation(ind, bad, target=one, zero=zero) > 0


def test_certificate_rejects_zero_on_an_end_component() -> None:
    # u = 0 on the end component {2, 3} is a fixed point of the staying choices only
    ind = _leave_ec()
    q = qualitative(ind)
    u = np.array([1.0, 0.0, 0.0, 0.0])
    assert upper_violation(ind, u, target=q.almost_sure_some, zero=~q.possible) > 0
    u = np.array([1.0, 0.0, 0.8, 0.8])
    assert upper_violation(ind, u, target=q.almost_sure_some, zero=~q.possible) <= 0


def test_gap_above_tol_raises() -> None:
    ind = _ruin(30, (0.4, 0.7), True)
    with pytest.raises(ConvergenceError, match=re.escape("exceeds tol=1e-18")):
        max_reach_probability(ind, tol=1e-18)


def test_options_are_validated() -> None:
    ind = _leave_ec()
    with pytest.raises(ParameterError, match=re.escape("adversary='good'")):
        reach_probability(ind, adversary="good")
    with pytest.raises(ParameterError, match=re.escape("exact Pmax is not implemented")):
        reach_probability(ind, adversary="best", exact=True)


def test_long_horizon_is_certified_in_extended_precision() -> None:
    # the best adversary's exit time is ~n^2 flat steps where it may take the fair walk: in
    # double precision the residual (~1e-16) times that horizon would miss 1e-9
    import time

    n = 1400
    ind = _ruin(n, (0.5, 0.6), False)
    t0 = time.perf_counter()
    r = reach_probability(ind, adversary="best")
    assert time.perf_counter() - t0 < 10.0
    np.testing.assert_allclose(r.values, _ruin_closed_form(n, 0.6), rtol=0, atol=1e-12)
    _check_certificate(r)
    fair = reach_probability(_ruin(700, (0.5,), False), adversary="best")
    np.testing.assert_allclose(fair.values, 1.0 - np.arange(702) / 701, rtol=0, atol=1e-12)
    _check_certificate(fair)


# -- Storm ------------------------------------------------------------------------------------------
def _storm_pmax(model: Any, stormpy: Any, label: str = "goal") -> np.ndarray:
    prop = stormpy.parse_properties(f'Pmax=? [F "{label}"]')[0]
    res = stormpy.model_checking(model, prop, environment=stormpy.environments.exact())
    return np.array([float(Fraction(str(res.get_value(s)))) for s in range(model.nr_states)])


@pytest.mark.storm
@pytest.mark.parametrize("seed", range(8))
def test_against_storm_on_exported_models(seed: int, tmp_path: Path) -> None:
    stormpy = pytest.importorskip("stormpy")
    from jostle.io.export import write_drn

    ind = _random_ind(seed) if seed < 6 else (_leave_ec() if seed == 6 else _ruin(20, (0.4, 0.7), True))
    ex = write_drn(ind, tmp_path / "m.drn")
    model = stormpy.build_model_from_drn[stormpy.Rational](str(ex.paths[0]))
    prop = stormpy.parse_properties('Pmax=? [F "goal"]')[0]
    res = stormpy.model_checking(model, prop, environment=stormpy.environments.exact())
    r = reach_probability(ind, adversary="best")
    names = ind.state_names
    for node, label in enumerate(ex.sidecar["state_nodes"]):
        s = names.index(label)
        assert abs(float(Fraction(str(res.get_value(node)))) - r.values[s]) <= 1e-9, label


@pytest.mark.storm
@pytest.mark.parametrize(("example", "goal", "numeric"),
                         [("prism_mdp_coin_2_2", "all_coins_equal_1", True),
                          ("prism_mdp_coin_2_2", "agree", True),
                          ("prism_mdp_coin_2_2", "init", True),
                          ("prism_mdp_maze", "goal", False),
                          ("prism_mdp_slipgrid", "target", False)])
def test_against_storm_on_shipped_examples(example: str, goal: str, numeric: bool,
                                           tmp_path: Path) -> None:
    stormpy = pytest.importorskip("stormpy")
    files = pytest.importorskip("stormpy.examples.files")
    sio = pytest.importorskip("stormpy.io")
    from stormpy.developer import DirectEncodingExporterOptions

    from jostle.io.explicit import read_drn

    model = stormpy.build_model(stormpy.parse_prism_program(getattr(files, example)))
    states = model.labeling.get_states(goal)
    model.labeling.add_label("target_set")
    model.labeling.set_states("target_set", states)
    path = tmp_path / "m.drn"
    opts = DirectEncodingExporterOptions()
    opts.output_precision = 17
    opts.allow_placeholders = False
    sio.export_to_drn(model, str(path), options=opts)
    theirs = _storm_pmax(stormpy.build_model_from_drn[stormpy.Rational](str(path)), stormpy,
                         "target_set")
    task = read_drn(path, goal="target_set").task
    r = reach_probability(induce(task, uniform(task)), adversary="best")
    # the coin examples have states with 0 < Pmax < 1 (the maze's are all 0 or 1)
    assert (int(((theirs > 0) & (theirs < 1)).sum()) > 0) == numeric
    np.testing.assert_allclose(r.values, theirs, rtol=0, atol=1e-9)
    _check_certificate(r)


# -- the fast path: maybe sets without end components (compiled, certified as Pmin) ----------------
def test_end_component_free_test_matches_the_decomposition() -> None:
    free = with_ec = 0
    for seed in range(120):
        ind = _random_ind(seed)
        q = qualitative(ind)
        M = q.possible & ~q.almost_sure_some
        used = (ind.W.T @ M[ind.sc_state].astype(np.float64)) > 0
        k = maximal_end_components(flatten(ind), np.concatenate([M, used]))[2]
        assert maxreach._end_component_free(ind, M) == (k == 0), seed
        free += k == 0 and bool(M.any())
        with_ec += k > 0
    assert free >= 20 and with_ec >= 10, (free, with_ec)


def test_fast_path_matches_brute_force_and_the_quotient_path(monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    pytest.importorskip("numba")
    from jostle.analysis import _topo

    fast = 0
    for _seed, ind, ref in _brute_forced(120):
        with monkeypatch.context() as m:
            m.setattr(_topo, "use_kernels", lambda ind: True)
            r = reach_probability(ind, adversary="best")
        with monkeypatch.context() as m:
            m.setattr(_topo, "use_kernels", lambda ind: False)
            slow = reach_probability(ind, adversary="best")
        _assert_matches_reference(ind, r, ref)
        _check_certificate(r)
        np.testing.assert_allclose(r.values, slow.values, rtol=0, atol=2e-9)
        if r.method.startswith("topological"):
            fast += 1
            assert not slow.method.startswith("topological")
            # the greedy adversary it returns attains the value (every adversary is proper on M)
            from jostle.analysis._reference import evaluate_adversary

            va = evaluate_adversary(ind, r.policy.sc_choice, r.policy.row_choice, exact=True)
            np.testing.assert_allclose(np.array([float(x) for x in va.reach]), r.values,
                                       rtol=0, atol=1e-9)
    assert fast >= 20, fast


def test_fast_path_on_a_ruin_agrees_with_the_closed_form(monkeypatch: pytest.MonkeyPatch) -> None:
    # coins 0.45 and 0.55, no state may stay put: the maybe set has no end component
    pytest.importorskip("numba")
    from jostle.analysis import _topo

    ind = _ruin(60, (0.45, 0.55), False)
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: True)
        r = reach_probability(ind, adversary="best", tol=1e-9)
    assert r.method.startswith("topological")
    np.testing.assert_allclose(r.values, _ruin_closed_form(60, 0.55), rtol=0, atol=1e-9)
    _check_certificate(r)


def _stalling_chain(n: int, eps: float) -> InducedModel:
    """Goal 0, trap 1, inner 2..n+1: choice 0 steps to the previous state (the goal from 2) or
    the trap, 1/2 each; choice 1 waits in place and leaks to the goal w.p. ``eps``."""
    rows = []
    for i in range(2, n + 2):
        rows += [(i, 0, 0, i - 1 if i > 2 else 0, 0.5), (i, 0, 0, 1, 0.5),
                 (i, 0, 1, i, 1.0 - eps), (i, 0, 1, 0, eps)]
    rows.append((1, 0, 0, 1, 1.0))
    return _ind(n + 2, rows, [0])


def test_pmin_certified_where_a_stalling_adversary_takes_very_long(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Pmin: the worst adversary steps on (Pmin(i) = 2^-(i-1)); waiting only adds the leak.  The
    # adversary that maximises the time waits ~1/eps = 10^9 steps, so the time bound over every
    # choice cannot certify 1e-9 in double precision (gap ~ 1e-16 * 10^9); the bound over the
    # near-optimal choices (waiting is worse by ~eps = 1e-9 >> 1000 d) is 1 step per state
    pytest.importorskip("numba")
    from jostle.analysis import _topo

    ind = _stalling_chain(50, 1e-9)
    q = qualitative(ind)
    F = q.positive & ~q.almost_sure
    full = _topo._full_time(ind, F, *maxreach.default_policy(ind))
    assert full is None or float(full[F].max()) > 1e8
    from jostle.analysis import _kernels_cert

    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: True)
        # the chain has no cycle but self-loops: the one-pass bounds answer it first ...
        one_pass = reach_probability(ind, tol=1e-9)
        assert "interval bounds (acyclic, one pass)" in one_pass.method, one_pass.method
        # ... and without them the residual certificate's near-optimal time bound does
        m.setattr(_kernels_cert, "acyclic_bracket", lambda *a, **k: None)
        # ... and without them interval iteration (each self-loop solved in place: one sweep
        # per state) ...
        two_sided = reach_probability(ind, tol=1e-9)
        assert "interval iteration (50 sweeps)" in two_sided.method, two_sided.method
        # ... and without that the residual certificate's near-optimal time bound
        m.setattr(_topo, "interval_reach", lambda *a, **k: None)
        r = reach_probability(ind, tol=1e-9)
    assert r.method.startswith("topological") and "near-optimal" in r.method, r.method
    # the NumPy engine takes the same near-optimal bound (policy iteration over those choices)
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: False)
        slow = reach_probability(ind, tol=1e-9)
    assert slow.method.startswith("policy-iteration")
    exact = np.zeros(52)
    exact[0] = 1.0
    exact[2:] = 0.5 ** np.arange(1, 51)
    for res in (one_pass, two_sided, r, slow):
        np.testing.assert_allclose(res.values, exact, rtol=1e-12, atol=0)
        assert (res.lower <= exact).all() and (exact <= res.upper).all()
        assert float((res.upper - res.lower).max()) <= 1e-9


@pytest.mark.parametrize("kernels", [False, True])
@pytest.mark.parametrize("adversary", ["worst", "best"])
def test_relative_gap_gives_small_probabilities_their_digits(
        monkeypatch: pytest.MonkeyPatch, adversary: str, kernels: bool) -> None:
    # Pmin(i) = 2^-(i-1) down to 2^-29 = 1.9e-9 (the stalling chain; Pmax waits for the leak):
    # an absolute gap of 1e-6 says nothing about the small ones, a relative one does.  The
    # compiled engine certifies relative gaps in one pass while the smallest value is well above
    # its absolute rounding slack (~2e-15 times the time bound; 2^-14 here); below that, and
    # without the kernels, rounds of absolute gaps with the extended-precision certificate
    if kernels:
        pytest.importorskip("numba")
    from jostle.analysis import _topo

    n = 15 if kernels else 30
    ind = _stalling_chain(n, 0.1)
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: kernels)
        r = reach_probability(ind, adversary=adversary, tol=1e-6, relative=True)
    if adversary == "worst":
        assert r.method.startswith("topological") == kernels, r.method
    else:  # waiting leaks to the goal almost surely: Pmax = 1, by the qualitative sets alone
        assert r.method.startswith("qualitative"), r.method
    pos = r.upper > 0
    assert ((r.upper - r.lower)[pos] <= 1e-6 * r.lower[pos]).all()
    assert "relative gap" in r.method and r.tol == 1e-6
    if adversary == "worst":
        exact = np.zeros(n + 2)
        exact[0] = 1.0
        exact[2:] = 0.5 ** np.arange(1, n + 1)
        assert (r.lower <= exact).all() and (exact <= r.upper).all()
        np.testing.assert_allclose(r.values, exact, rtol=1e-6, atol=0)
    else:
        np.testing.assert_allclose(r.values[2:], 1.0, rtol=1e-6)


def test_relative_gap_below_rounding_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    # 2^-59 = 1.7e-18 with a relative gap of 1e-9 needs an absolute one of 4e-28, far below
    # the scalar certificate's rounding slack (the NumPy engine's): a ConvergenceError, never a
    # wrong bracket
    from jostle.analysis import _topo

    ind = _stalling_chain(60, 0.1)
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: False)
    with pytest.raises(ConvergenceError, match="relative certified gap"):
        reach_probability(ind, tol=1e-9, relative=True)


def test_relative_gap_at_tiny_values_by_per_state_residuals(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # the compiled engine's per-state certificate (_topo._per_state_bracket): each state's
    # residual and rounding at its own scale, accumulated along the paths, so 2^-59 is certified
    # to 1e-9 relative; the exact values (2^-(i-1)) lie in every bracket.  A relative gap of
    # 1e-14, below the per-state rounding (about 60 states times K eps), is still refused
    pytest.importorskip("numba")
    from jostle.analysis import _kernels_cert, _topo

    ind = _stalling_chain(60, 0.1)
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: True)
    # the chain has no cycle: the one-pass bounds answer first (their gap is rounding alone);
    # without them, the per-state residuals
    one_pass = reach_probability(ind, tol=1e-9, relative=True)
    assert "interval bounds (acyclic, one pass)" in one_pass.method, one_pass.method
    with pytest.raises(ConvergenceError, match="relative certified gap"):
        reach_probability(ind, tol=1e-14, relative=True)
    monkeypatch.setattr(_kernels_cert, "acyclic_bracket", lambda *a, **k: None)
    # then interval iteration (rounding widened at each state's own scale, like the one pass)
    two_sided = reach_probability(ind, tol=1e-9, relative=True)
    assert "interval iteration" in two_sided.method, two_sided.method
    # and without it the per-state residuals
    monkeypatch.setattr(_topo, "interval_reach", lambda *a, **k: None)
    r = reach_probability(ind, tol=1e-9, relative=True)
    assert "per-state" in r.method, r.method
    exact = np.array([float(x) for x in reach_probability(ind, exact=True).exact])
    inner = np.arange(2, 62)
    np.testing.assert_array_equal(exact[inner], 2.0 ** -(inner - 1.0))
    for res in (one_pass, two_sided, r):
        assert ((res.lower <= exact) & (exact <= res.upper)).all()
        assert ((res.upper - res.lower)[inner] <= 1e-9 * res.lower[inner]).all()
    with pytest.raises(ConvergenceError, match="relative certified gap"):
        reach_probability(ind, tol=1e-14, relative=True)


@pytest.mark.parametrize("engine", ["interval iteration", "per-state"])
@pytest.mark.parametrize("relative", [True, False])
def test_compiled_brackets_hold_the_brute_force_on_random_models(
        monkeypatch: pytest.MonkeyPatch, engine: str, relative: bool) -> None:
    # interval iteration, and (with it switched off) the per-state or the scalar residual
    # certificate, on 120 random models (end components, self-loops, mixed pairs), both
    # adversaries: every bracket holds the exact value of the brute force over every
    # deterministic adversary and is within the gap asked for; interval iteration's recorded
    # adversary (its last tighter bound, on the side that bounds its value) has its exact value
    # in the bracket too
    pytest.importorskip("numba")
    from jostle.analysis import _topo

    monkeypatch.setattr(_topo, "use_kernels", lambda ind: True)
    if engine != "interval iteration":
        monkeypatch.setattr(_topo, "interval_reach", lambda *a, **k: None)
    label = engine if relative or engine == "interval iteration" else "residual-certificate"
    tol = 1e-8
    used = 0
    for seed, ind, ref in _brute_forced(120):
        for adversary, exact in (("worst", ref.p_min), ("best", ref.p_max)):
            r = reach_probability(ind, adversary=adversary, tol=tol, relative=relative)
            used += label in r.method
            pos = r.upper > 0
            gap = r.upper - r.lower
            assert ((gap[pos] <= tol * r.lower[pos]).all() if relative
                    else float(gap.max()) <= tol), (seed, adversary)
            slack = Fraction(1, 10**12)  # the float model's rounding of the task's fractions
            for s in range(ind.n_states):
                assert Fraction(r.lower[s]) <= exact[s] * (1 + slack), (seed, adversary, s)
                assert Fraction(r.upper[s]) >= exact[s] * (1 - slack), (seed, adversary, s)
            if "interval iteration" in r.method:  # the adversary that set the bounds
                own = evaluate_adversary(ind, r.policy.sc_choice, r.policy.row_choice,
                                         exact=True).reach
                for s in range(ind.n_states):
                    assert Fraction(r.lower[s]) <= own[s] * (1 + slack), (seed, adversary, s)
                    assert Fraction(r.upper[s]) >= own[s] * (1 - slack), (seed, adversary, s)
    assert used >= 40, used


def test_relative_gap_is_validated_and_refused_honestly() -> None:
    ind = _stalling_chain(5, 0.1)
    with pytest.raises(ParameterError, match="relative"):
        reach_probability(ind, relative="yes")  # type: ignore[arg-type]


def test_exact_pmax_without_end_components_equals_the_brute_force() -> None:
    # exact policy iteration in rationals, no float certificate.  The reference reads the float
    # model's probabilities as exact binary fractions, the exact engine the task's own (2/3,
    # not its float64 rounding), so the two agree to the float model's rounding, not as fractions
    done = 0
    for seed in range(120):
        ind = _random_ind(seed)
        q = qualitative(ind)
        M = q.possible & ~q.almost_sure_some
        if not M.any() or count_policies(ind) > 3000:
            continue
        if not maxreach._end_component_free(ind, M):
            with pytest.raises(ParameterError, match="end components"):
                reach_probability(ind, adversary="best", exact=True)
            continue
        ref = reference(ind, exact=True)
        r = reach_probability(ind, adversary="best", exact=True)
        assert r.exact is not None and all(isinstance(x, Fraction) for x in r.exact)
        assert max(abs(x - y) for x, y in zip(r.exact, ref.p_max)) < Fraction(1, 10**12), seed
        # and the certified float engine's bracket holds the exact value
        f = reach_probability(ind, adversary="best")
        assert all(Fraction(lo) <= x + Fraction(1, 10**13) and x <= Fraction(up) + Fraction(1, 10**13)
                   for lo, x, up in zip(f.lower, r.exact, f.upper))
        assert r.method == "exact policy iteration"
        done += 1
    assert done >= 15, done


def test_relative_gap_for_pmax_by_the_compiled_engine(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("numba")
    from jostle.analysis import _topo

    ind = _ruin(60, (0.45, 0.55), False)
    with monkeypatch.context() as m:
        m.setattr(_topo, "use_kernels", lambda ind: True)
        r = reach_probability(ind, adversary="best", tol=1e-9, relative=True)
    assert r.method.startswith("topological") and "relative gap" in r.method, r.method
    pos = r.upper > 0
    assert ((r.upper - r.lower)[pos] <= 1e-9 * r.lower[pos]).all()
    exact = _ruin_closed_form(60, 0.55)
    np.testing.assert_allclose(r.values[pos], exact[pos], rtol=1e-9, atol=0)


@pytest.mark.parametrize("kernels", [False, True])
def test_pmin_adversary_keeps_the_run_where_pmin_is_zero(
        monkeypatch: pytest.MonkeyPatch, kernels: bool) -> None:
    # the reported worst adversary is extremal at every state: where Pmin = 0 it keeps the run
    # there (before, the engines chose only on the set they solve and left the first choices
    # elsewhere, whose value could reach the goal, and lift the value of the solved states
    # too); on the qualitative path, the NumPy engine's and the compiled one's
    if kernels:
        pytest.importorskip("numba")
    from jostle.analysis import _topo

    monkeypatch.setattr(_topo, "use_kernels", lambda ind: kernels)
    checked = 0
    for seed, ind, ref in _brute_forced(60):
        r = reach_probability(ind)
        own = evaluate_adversary(ind, r.policy.sc_choice, r.policy.row_choice, exact=True).reach
        for s in range(ind.n_states):
            if ref.p_min[s] == 0:
                assert own[s] == 0, (seed, s)
                checked += 1
            assert abs(float(own[s]) - r.values[s]) <= 1e-8, (seed, s, r.method)
    assert checked >= 30, checked
