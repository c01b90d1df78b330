"""Bayes-optimal planning over beliefs (POMDP on the reachable beliefs), re-checked by analysis.

References used here, none sharing code with the planner: closed forms (derived in comments), an
exact depth-limited expectimin over *full* (unconditioned) beliefs in Fractions, enumeration of
every deterministic policy on the finite belief graph (each evaluated by the analysis engine on
the task itself), the perfect-information optimum, and KnowledgeSpace's Bayes filter.
"""

from __future__ import annotations

import dataclasses
import doctest
import itertools
import json
import math
from collections import defaultdict
from fractions import Fraction
from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jostle.planning.belief as belief_mod
import jostle.tasks
from catalogue import get
from jostle.analysis import expected_steps
from jostle.errors import ModelValidationError, ParameterError, StateLimitError
from jostle.induced import induce
from jostle.induced_product import induce_product
from jostle.io.convert import task_from_dict
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Sensor, Task
from jostle.planning import belief_strategy, explore_beliefs, plan_belief
from jostle.planning.optimal import plan_min_expected
from jostle.strategy import uniform
from jostle.strategy.knowledge import KnowledgeSpace

INF = float("inf")


# -- tasks -------------------------------------------------------------------------------------------
def noisy_lr(*, look: bool = False, recognizable: bool = False) -> Task:
    """L or R; goL opens from L (stays at R), goR the mirror; a noisy sensor.

    p(l | L) = 4/5, p(l | R) = 3/10.  Unless ``recognizable``, G reads l or r with probability 1/2:
    the robot never knows it has arrived.  ``look`` (stay put) makes the belief set infinite.
    """
    acts: dict[str, Any] = {"goL": {"L": "G", "R": "R"}, "goR": {"R": "G", "L": "L"}}
    if look:
        acts["look"] = {"L": "L", "R": "R"}
    g_read = {"goal": 1} if recognizable else {"l": "1/2", "r": "1/2"}
    return task_from_dict({
        "format": "jostle-task/1", "name": "noisy-lr", "states": ["L", "R", "G"], "goal": ["G"],
        "start": ["L", "R"], "actions": acts,
        "sensor": {"type": "probabilistic", "readings": {
            "L": {"l": "4/5", "r": "1/5"}, "R": {"l": "3/10", "r": "7/10"}, "G": g_read}}})


def noisy_three_state() -> Task:
    """Figure 1.17 with branches 1/2 and a noisy sensor: p(x | s1) = 2/3, p(x | s2) = 1/3."""
    return task_from_dict({
        "format": "jostle-task/1", "name": "noisy-three-state", "states": ["s1", "s2", "G"],
        "goal": ["G"], "start": ["s1", "s2"],
        "actions": {"A1": {"s1": "G", "s2": {"s1": "1/2", "s2": "1/2"}},
                    "A2": {"s1": {"s1": "1/2", "s2": "1/2"}, "s2": "G"}},
        "sensor": {"type": "probabilistic", "readings": {
            "s1": {"x": "2/3", "y": "1/3"}, "s2": {"x": "1/3", "y": "2/3"}, "G": {"g": 1}}}})


def keys(n: int, k: int) -> Task:
    return jostle.tasks.keys_in_the_dark(n, k, variant="arrangements")


# -- references ----------------------------------------------------------------------------------
def _exact_pomdp(task: Task) -> tuple[dict[tuple[int, int], dict[int, Fraction]],
                                      dict[int, dict[int, Fraction]], set[int]]:
    """Transitions, likelihoods (exact) and the goal set, read off the task's arrays."""
    m = task.model
    pe = task.prob_exact
    trans: dict[tuple[int, int], dict[int, Fraction]] = {}
    for p in range(m.n_pairs):
        a, s = int(m.pair_action[p]), int(m.pair_state[p])
        if a == STAY_ACTION:
            continue
        r = int(m.pair_ptr[p])
        lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
        trans[(s, a)] = {int(m.succ[j]): (pe[j] if pe else Fraction(float(m.prob[j])))
                         for j in range(lo, hi)}
    sens = task.sensor
    assert sens is not None
    lik: dict[int, dict[int, Fraction]] = {}
    for s in range(task.n_states):
        j = int(sens.state_ptr[s])
        lo, hi = int(sens.row_ptr[j]), int(sens.row_ptr[j + 1])
        lik[s] = {int(sens.reading[k]): (sens.prob_exact[k] if sens.prob_exact
                                          else Fraction(float(sens.prob[k]))) for k in range(lo, hi)}
    return trans, lik, set(np.flatnonzero(task.goal).tolist())


def reference_value(task: Task, prior: dict[int, Fraction], horizon: int, *, upper: bool
                    ) -> Fraction | float:
    """Exact optimum over all history-dependent strategies for ``horizon`` steps (expectimin).

    Full beliefs (goal mass kept), the cost of a step is P(true state ∉ G); the robot reads, then
    acts with an action applying at every non-goal state of its posterior.  ``upper=False``:
    the cost beyond the horizon is dropped (a lower bound on the optimum); ``upper=True``: a
    strategy must have put the true state in G surely by the horizon (an upper bound).
    """
    trans, lik, goal = _exact_pomdp(task)
    na = task.model.n_actions

    @cache
    def W(b: tuple[tuple[int, Fraction], ...], h: int) -> Fraction | float:
        if sum(p for s, p in b if s not in goal) == 0:
            return Fraction(0)
        if h == 0:
            return INF if upper else Fraction(0)
        by_reading: dict[int, dict[int, Fraction]] = defaultdict(dict)
        for s, p in b:
            for r, q in lik[s].items():
                by_reading[r][s] = by_reading[r].get(s, Fraction(0)) + p * q
        total: Fraction | float = Fraction(0)
        for w in by_reading.values():
            z = sum(w.values(), Fraction(0))
            if z == 0:
                continue
            post = {s: v / z for s, v in w.items()}
            cost = sum((v for s, v in post.items() if s not in goal), Fraction(0))
            best: Fraction | float = INF
            for a in range(na):
                if any(s not in goal and (s, a) not in trans for s in post):
                    continue
                nxt: dict[int, Fraction] = defaultdict(Fraction)
                for s, v in post.items():
                    if s in goal:
                        nxt[s] += v
                    else:
                        for s2, q in trans[(s, a)].items():
                            nxt[s2] += v * q
                val = W(tuple(sorted(nxt.items())), h - 1)
                best = min(best, cost + val)
            if best == INF:
                return INF
            total = total + z * best
        return total

    return W(tuple(sorted((s, p) for s, p in prior.items() if p > 0)), horizon)


def uniform_prior(task: Task) -> dict[int, Fraction]:
    s = np.flatnonzero(task.start).tolist()
    return {x: Fraction(1, len(s)) for x in s}


def prior_weighted(task: Task, strategy: Any, prior: np.ndarray) -> float:
    """Σ_x prior(x) E_x of a finite-memory strategy, from the analysis engine."""
    ind = induce_product(task, strategy)
    v = expected_steps(ind).values
    st_ = np.flatnonzero(ind.start)
    ev = v[st_]
    w = prior[ind.product_state[st_]]
    return float(w @ ev) if np.isfinite(ev[w > 0]).all() else INF


# -- keys in the dark ------------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "k"), [(4, 2), (5, 1), (6, 2), (6, 3), (8, 3)])
def test_keys_without_replacement_closed_form(n: int, k: int) -> None:
    # Under the uniform prior on the C(n, k) placements, after failed tries of a set S the belief
    # is uniform on the placements avoiding S, so a tried key is useless (a self-loop costing a
    # step) and every untried key is alike: the Bayes-optimal strategy tries keys without
    # replacement, in some order.  The number of tries T is the position of the first good key in
    # that order, P(T > t) = C(n - t, k) / C(n, k), so E[T] = Σ_{t>=0} C(n - t, k) / C(n, k)
    # = C(n + 1, k + 1) / C(n, k) = (n + 1)/(k + 1) (hockey stick).  The strategy is deterministic,
    # so the adversary's placement (good keys last in the order) needs n - k + 1 tries.
    t = keys(n, k)
    p = plan_belief(t)
    assert p.exists and p.figures is not None
    assert p.value == pytest.approx((n + 1) / (k + 1), rel=1e-9)
    assert p.prior_expected == pytest.approx((n + 1) / (k + 1), rel=1e-9)
    assert p.figures.expected_steps_worst == pytest.approx(n - k + 1, rel=1e-9)
    assert p.figures.worst_case_steps == n - k + 1
    assert p.figures.p_reach_worst == pytest.approx(1.0)
    # beliefs <-> sets S of failed keys with |S| <= n - k (deduplication merges every order)
    assert p.n_beliefs == sum(math.comb(n, i) for i in range(n - k + 1))
    # without replacement: the plan visits n - k + 1 beliefs and tries a different key at each
    rows = p.table()
    assert len(rows) == n - k + 1
    assert len({r.action for r in rows}) == n - k + 1
    # the same figure from the analysis engine on the thesis's "without replacement" chain
    wr = jostle.tasks.keys_in_the_dark(n, k, variant="without-replacement")
    assert expected_steps(induce(wr, uniform(wr))).start == pytest.approx(p.value, rel=1e-9)


@pytest.mark.parametrize(("n", "k"), [(4, 2), (5, 2), (4, 1)])
def test_keys_depth_limited_reference(n: int, k: int) -> None:
    # every strategy's cost truncated at n - k + 1 steps is at most its cost, and the
    # without-replacement strategy surely finishes by then: lower = upper = the optimum
    t = keys(n, k)
    lo = reference_value(t, uniform_prior(t), n - k + 1, upper=False)
    up = reference_value(t, uniform_prior(t), n - k + 1, upper=True)
    assert lo == up == Fraction(n + 1, k + 1)
    assert plan_belief(t).value == pytest.approx(float(lo), rel=1e-9)


# -- probabilistic sensing -----------------------------------------------------------------------
@pytest.mark.parametrize("recognizable", [False, True])
def test_noisy_sensor_closed_form(recognizable: bool) -> None:
    # Prior 1/2, 1/2.  P(l) = (4/5 + 3/10)/2 = 11/20, posterior P(L | l) = 8/11; P(r) = 9/20,
    # P(L | r) = 2/9.  After l: goL succeeds w.p. 8/11, else the state is R (known given ¬G) and
    # goR finishes: 1 + 3/11 = 14/11 (goR first: 1 + 8/11).  After r: goR, 1 + 2/9 = 11/9.
    # Value 11/20 · 14/11 + 9/20 · 11/9 = 7/10 + 11/20 = 5/4.  Per start: from L, read l (4/5):
    # 1 step, read r: 2 steps, E_L = 6/5; from R, E_R = 7/10 + 2 · 3/10 = 13/10 (the worst start).
    t = noisy_lr(recognizable=recognizable)
    p = plan_belief(t)
    assert p.value == pytest.approx(1.25, rel=1e-12)
    assert p.prior_expected == pytest.approx(1.25, rel=1e-12)
    assert p.figures is not None
    assert p.figures.expected_steps_worst == pytest.approx(1.3, rel=1e-12)
    assert p.figures.worst_case_steps == 2
    lo = reference_value(t, uniform_prior(t), 2, upper=False)
    up = reference_value(t, uniform_prior(t), 2, upper=True)
    assert lo == up == Fraction(5, 4)
    assert [r.action for r in p.table()] == ["goL", "goR", "goR", "goL"]


def test_noisy_three_state_sensing_helps() -> None:
    # posteriors 2/3 and 1/3 on s1; from (2/3, 1/3) A1 succeeds w.p. 2/3, else the state is
    # (1/2, 1/2) again and a fresh reading gives the same two posteriors: V = 1 + V/3, V = 3/2.
    # (Goal recognition only: V(1/2) = 2, thesis-notes.md §3.2.4.)
    p = plan_belief(noisy_three_state())
    assert p.n_beliefs == 2
    assert p.value == pytest.approx(1.5, rel=1e-12)
    assert p.prior_expected == pytest.approx(1.5, rel=1e-9)
    lo = reference_value(noisy_three_state(), uniform_prior(noisy_three_state()), 40, upper=False)
    assert float(lo) <= 1.5 + 1e-12 and 1.5 - float(lo) < 1e-6


@pytest.mark.parametrize("b", [0.9, 0.5, 0.2, 1.0])
def test_three_state_belief_dp(b: float) -> None:
    # thesis-notes.md §3.2.4 (derived): V(b) = 1 + min(b, 1 - b) · V(1/2), V(1/2) = 2
    t = jostle.tasks.three_state(probabilistic=True)
    prior = {"s1": b, "s2": 1 - b} if b < 1 else {"s1": 1.0}
    p = plan_belief(t, prior=prior)
    want = 1 + 2 * min(b, 1 - b)
    assert p.value == pytest.approx(want, rel=1e-9)
    assert p.prior_expected == pytest.approx(want, rel=1e-9)
    lo = reference_value(t, {0: Fraction(b).limit_denominator(100),
                             1: 1 - Fraction(b).limit_denominator(100)}, 40, upper=False)
    assert float(lo) <= want + 1e-12 and want - float(lo) < 1e-6


# -- brute force over policies -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["three-state-0.9", "noisy-lr", "noisy-lr-recognizable",
                                  "noisy-three-state"])
def test_all_deterministic_policies(name: str) -> None:
    # every deterministic policy on the (finite) belief graph, each evaluated by the analysis
    # engine on the task itself: the plan's value is the minimum, and the plan attains it
    prior: Any = None
    if name == "three-state-0.9":
        t, prior = jostle.tasks.three_state(probabilistic=True), {"s1": 0.9, "s2": 0.1}
    elif name == "noisy-three-state":
        t = noisy_three_state()
    else:
        t = noisy_lr(recognizable=name.endswith("recognizable"))
    g = explore_beliefs(t, prior=prior)
    choices = [g.act_action[g.act_ptr[k]:g.act_ptr[k + 1]].tolist() for k in range(g.n_posts)]
    assert math.prod(len(c) for c in choices) <= 64
    vals = []
    for pol in itertools.product(*choices):
        s = belief_strategy(g, np.array(pol))
        vals.append(prior_weighted(t, s, g.prior))
    p = plan_belief(t, prior=prior)
    assert min(vals) == pytest.approx(p.value, rel=1e-9)
    assert p.strategy is not None
    assert prior_weighted(t, p.strategy, g.prior) == pytest.approx(min(vals), rel=1e-9)


# -- fully observable ------------------------------------------------------------------------------
def _perfect(task: Task) -> Task:
    return dataclasses.replace(task, sensor=Sensor.perfect(task.state_names))


@pytest.mark.parametrize("task", [
    _perfect(jostle.tasks.random_walk(4, "1/3")),
    _perfect(jostle.tasks.three_state(probabilistic=True)),
    _perfect(noisy_three_state()),
    _perfect(jostle.tasks.keys_in_the_dark(5, 2, variant="without-replacement")),
], ids=lambda t: t.name)
def test_fully_observable_equals_plan_min_expected(task: Task) -> None:
    p = plan_belief(task)
    v = plan_min_expected(task).values
    start = np.asarray(task.start, bool)
    want = float(v[start].mean())
    assert p.value == pytest.approx(want, rel=1e-9)
    assert p.prior_expected == pytest.approx(want, rel=1e-9)
    assert p.figures is not None
    assert p.figures.expected_steps_worst == pytest.approx(float(v[start].max()), rel=1e-9)


# -- the Bayes filter against KnowledgeSpace's -----------------------------------------------------
@pytest.mark.parametrize("task", [noisy_lr(), noisy_three_state(), keys(4, 2)], ids=lambda t: t.name)
def test_graph_is_the_bayes_filter(task: Task) -> None:
    g = explore_beliefs(task)
    ks = KnowledgeSpace(task)
    goal = np.asarray(task.goal, bool)
    for p in range(g.n_priors):
        for e in range(int(g.sense_ptr[p]), int(g.sense_ptr[p + 1])):
            post, z = ks.belief_update(g.priors[p:p + 1], int(g.sense_reading[e]))
            np.testing.assert_allclose(post[0], g.posts[g.sense_post[e]], atol=1e-12)
            assert z[0] == pytest.approx(g.sense_prob[e], abs=1e-12)
    for k in range(g.n_posts):
        for e in range(int(g.act_ptr[k]), int(g.act_ptr[k + 1])):
            f = ks.belief_forward(g.posts[k:k + 1], int(g.act_action[e]))[0]
            assert f[goal].sum() == pytest.approx(g.act_goal[e], abs=1e-12)
            if g.act_prior[e] >= 0:
                c = np.where(goal, 0.0, f)
                np.testing.assert_allclose(c / c.sum(), g.priors[g.act_prior[e]], atol=1e-12)
            else:
                assert f[goal].sum() == pytest.approx(1.0)


# -- errors ------------------------------------------------------------------------------------------
def test_inadmissible_actions() -> None:
    t = jostle.tasks.keys_in_the_dark(4, 2, variant="fixed-order")  # the adversary places the keys
    with pytest.raises(ParameterError, match=r"action 'try' at state 'tried0' has 2 adversary"):
        plan_belief(t)
    with pytest.raises(ParameterError, match=r"action 'L' at state 'a'"):
        plan_belief(get("probabilistic-sensor").task())


def test_inadmissible_sensor() -> None:
    t = task_from_dict({
        "format": "jostle-task/1", "name": "sets", "states": ["a", "b", "G"], "goal": ["G"],
        "start": ["a", "b"], "actions": {"A": {"a": "G", "b": "a"}},
        "sensor": {"type": "sets", "readings": {"a": ["x"], "b": ["x", "y"], "G": ["g", "x"]}}})
    with pytest.raises(ParameterError, match=r"sensor has 2 adversary choices at state 'b'"):
        plan_belief(t)
    # reading sets at a goal state do not matter (no reading is taken there)
    t = dataclasses.replace(t, sensor=dataclasses.replace(
        t.sensor, state_ptr=np.array([0, 1, 2, 4]), row_ptr=np.array([0, 1, 2, 3, 4]),
        reading=np.array([0, 1, 2, 0]), prob=np.ones(4)))
    assert plan_belief(t).value == pytest.approx(1.5)


def test_belief_limit() -> None:
    # "look" leaves the state and takes a fresh noisy reading: the posterior after i l's and j r's
    # depends on (i, j), infinitely many beliefs
    with pytest.raises(StateLimitError, match=r"exceeds max_beliefs=300.*infinite") as ei:
        plan_belief(noisy_lr(look=True), max_beliefs=300)
    assert ei.value.n_states > 300


def test_shrinking_mass_is_not_merged_into_a_cycle() -> None:
    # s0 leaks to G at rate 3/4 and s1 is a trap: given ¬G the belief's s0 mass shrinks by 4x a
    # step without end (value inf: s1 never reaches G).  Rounding beliefs to an absolute grid
    # would merge the tail into a self-loop with a tiny spurious leak (a huge *finite* value);
    # per-entry relative rounding keeps the beliefs apart, and the chain ends in the limit error
    # or, past float64's range, in the underflow error.
    t = task_from_dict({
        "format": "jostle-task/1", "name": "leak", "states": ["s0", "s1", "G"], "goal": ["G"],
        "start": ["s0", "s1"], "actions": {"A0": {"s0": {"s0": "1/4", "G": "3/4"}, "s1": "s1"}}})
    with pytest.raises(StateLimitError, match=r"exceeds max_beliefs=400"):
        plan_belief(t, max_beliefs=400)
    with pytest.raises(StateLimitError, match=r"underflowed to 0.*infinite"):
        plan_belief(t)


def test_bad_prior_and_limit_parameter() -> None:
    t = noisy_lr()
    with pytest.raises(ParameterError, match=r"state 'G', which is not in the start"):
        plan_belief(t, prior={"L": 0.5, "G": 0.5})
    with pytest.raises(ParameterError, match=r"sums to 0.5"):
        plan_belief(t, prior={"L": 0.5})
    with pytest.raises(ParameterError, match=r"probability -0.5"):
        plan_belief(t, prior=[1.5, -0.5, 0.0])
    with pytest.raises(ParameterError, match=r"shape \(2,\)"):
        plan_belief(t, prior=[0.5, 0.5])
    with pytest.raises(ParameterError, match=r"max_beliefs=0"):
        plan_belief(t, max_beliefs=0)


def test_policy_with_inapplicable_action_is_rejected() -> None:
    t = task_from_dict({
        "format": "jostle-task/1", "name": "partial", "states": ["a", "b", "G"], "goal": ["G"],
        "start": ["a", "b"], "actions": {"A": {"a": "G", "b": "G"}, "B": {"a": "G"}}})
    g = explore_beliefs(t)
    with pytest.raises(ModelValidationError, match=r"action 'B'"):
        belief_strategy(g, np.array([1]))
    p = plan_belief(t)  # B does not apply at b, so the belief {a, b} must use A
    assert p.value == 1.0 and p.table()[0].action == "A"


# -- edge cases and output -------------------------------------------------------------------------
def test_prior_partly_in_goal_and_on_a_subset() -> None:
    t = jostle.tasks.three_state(probabilistic=True)
    t3 = dataclasses.replace(t, start=np.array([True, True, True]))
    p = plan_belief(t3, prior={"G": 1.0})
    assert p.value == 0.0 and p.prior_expected == 0.0 and p.n_beliefs == 0
    p = plan_belief(t3)  # 2/3 of the mass outside G, at the belief (1/2, 1/2): 2/3 · 2
    assert p.value == pytest.approx(4 / 3, rel=1e-9)
    assert p.prior_expected == pytest.approx(4 / 3, rel=1e-9)
    p = plan_belief(t3, prior={"G": 0.5, "s1": 0.5})  # worst over the support {s1, G}
    assert p.value == pytest.approx(0.5) and p.figures is not None
    assert p.figures.expected_steps_worst == pytest.approx(1.0)


def test_no_plan_and_json() -> None:
    # from s, "go" reaches G or a dead end with probability 1/2 each: no a.s. strategy
    t = task_from_dict({
        "format": "jostle-task/1", "name": "dead-end", "states": ["s", "dead", "G"],
        "goal": ["G"], "start": ["s"], "actions": {"go": {"s": {"G": "1/2", "dead": "1/2"}}}})
    p = plan_belief(t)
    assert not p.exists and p.strategy is None and p.figures is None and p.value == INF
    d = p.to_dict()
    assert d["value"] == "inf" and d["exists"] is False
    json.dumps(d, allow_nan=False)
    d = plan_belief(keys(4, 2)).to_dict()
    text = json.dumps(d, allow_nan=False)
    assert d["n_beliefs"] == 11 and d["figures"]["worst_case_steps"] == 3.0
    assert json.loads(text)["table"][0]["action"] == "key1"


def test_doctests() -> None:
    res = doctest.testmod(belief_mod, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0


# -- property ----------------------------------------------------------------------------------------
@st.composite
def admissible_tasks(draw: st.DrawFn) -> Task:
    """Random small tasks without adversaries; every action applies at every non-goal state."""
    k = draw(st.integers(1, 3))
    states = [f"s{i}" for i in range(k)] + ["G"]
    acts: dict[str, Any] = {}
    for a in range(draw(st.integers(1, 2))):
        tab: dict[str, Any] = {}
        for s in states[:-1]:
            if draw(st.booleans()):
                tab[s] = draw(st.sampled_from(states))
            else:
                x, y = draw(st.lists(st.sampled_from(states), min_size=2, max_size=2, unique=True))
                w = draw(st.integers(1, 3))
                tab[s] = {x: f"{w}/4", y: f"{4 - w}/4"}
        acts[f"A{a}"] = tab
    kind = draw(st.sampled_from(["goal", "perfect", "probabilistic"]))
    sensor: dict[str, Any] = {"type": kind}
    if kind == "probabilistic":
        rd = {}
        for s in states:
            w = draw(st.integers(0, 3))
            rd[s] = {"r0": f"{w}/3", "r1": f"{3 - w}/3"} if 0 < w < 3 else {f"r{w // 3}": 1}
        sensor["readings"] = rd
    return task_from_dict({"format": "jostle-task/1", "name": "random", "states": states,
                           "goal": ["G"], "start": states[:-1], "actions": acts, "sensor": sensor})


@settings(max_examples=40, deadline=None)
@given(admissible_tasks())
def test_property_between_perfect_information_and_uniform(task: Task) -> None:
    try:
        p = plan_belief(task, max_beliefs=400)
    except StateLimitError:
        return  # an infinite (or large) belief set: nothing to compare
    start = np.asarray(task.start, bool)
    uni = expected_steps(induce(task, uniform(task))).values[start].mean()
    full = plan_min_expected(task).values[start].mean()
    if not math.isfinite(p.value):
        assert not math.isfinite(uni) and not p.exists
        return
    assert p.prior_expected == pytest.approx(p.value, rel=1e-7)
    assert p.value <= uni * (1 + 1e-9)
    assert full <= p.value * (1 + 1e-9)
