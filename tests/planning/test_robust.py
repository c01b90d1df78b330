"""The robust planner (min over actions, max over interval sets) against independent references.

References: (1) every deterministic robot strategy, each one's interval model solved by the
certified worst case of :func:`interval_expected_steps`, minimum per state; (2) the point planner
:func:`plan_min_expected` on the vertex task (one adversary row per vertex of every set), a
finite game with the same value since a linear objective is extremal at a vertex.
"""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from tests._interval_tasks import point_set, random_interval_task

import jostle.tasks
from jostle.analysis.interval import IntervalModel, interval_expected_steps
from jostle.cli import main
from jostle.errors import ModelValidationError
from jostle.induced import induce
from jostle.model import Task, from_coo
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.model.sparse import STAY_ACTION
from jostle.planning.optimal import plan_min_expected
from jostle.planning.robust import plan_robust_min_expected, robust_almost_sure_region
from jostle.strategy import uniform
from jostle.strategy.tabular import StationaryStrategy


def _by_enumeration(task: Task, aset: IntervalSet | L1BallSet) -> np.ndarray:
    m = task.model
    n = m.n_states
    opts = []
    for s in range(n):
        acts = [int(a) for a in m.pair_action[m.state_ptr[s]:m.state_ptr[s + 1]] if a != STAY_ACTION]
        opts.append(acts if acts and not task.goal[s] else [None])
    best = np.full(n, np.inf)
    for choice in itertools.product(*opts):
        rr = [s for s, a in enumerate(choice) if a is not None]
        cc = [a for a in choice if a is not None]
        st = StationaryStrategy("d", "state", sp.csr_array((np.ones(len(rr)), (rr, cc)),
                                                           shape=(n, m.n_actions)))
        v = interval_expected_steps(IntervalModel(induce(task, st), aset), adversary="worst",
                                    tol=1e-11).values
        best = np.minimum(best, v)
    return best


@pytest.mark.parametrize("seed", range(40))
def test_robust_equals_policy_enumeration_and_vertex_game(seed: int) -> None:
    task, iset, vert = random_interval_task(seed)
    r = plan_robust_min_expected(task, iset, tol=1e-10)
    want = _by_enumeration(task, iset)
    np.testing.assert_array_equal(np.isinf(r.values), np.isinf(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(r.values[fin], want[fin], rtol=1e-8)
    assert (r.lower[fin] <= want[fin] * (1 + 1e-9)).all()
    assert (r.upper[fin] >= want[fin] * (1 - 1e-9)).all()
    assert r.converged
    pv = plan_min_expected(vert, tol=1e-10).values
    np.testing.assert_array_equal(np.isinf(r.values), np.isinf(pv))
    np.testing.assert_allclose(r.values[fin], pv[fin], rtol=1e-8)
    W, _ = robust_almost_sure_region(task, iset)
    np.testing.assert_array_equal(W, np.isfinite(want))


def test_cases_exercise_real_choices() -> None:
    """The random cases are not trivial: in many the optimum beats the uniform strategy."""
    beats = 0
    for seed in range(40):
        task, iset, _ = random_interval_task(seed)
        r = plan_robust_min_expected(task, iset, tol=1e-10)
        uni = interval_expected_steps(IntervalModel(induce(task, uniform(task)),
                                                    iset), adversary="worst").values
        fin = np.isfinite(r.values)
        if (uni[fin] > r.values[fin] * (1 + 1e-6)).any() or (np.isinf(uni) & fin).any():
            beats += 1
    assert beats >= 10


def test_point_intervals_equal_point_planner() -> None:
    task = jostle.tasks.grid(6)
    r = plan_robust_min_expected(task, point_set(task.model), tol=1e-10)
    want = plan_min_expected(task, tol=1e-10).values
    np.testing.assert_allclose(r.values, want, rtol=1e-9)


def test_two_actions_closed_form() -> None:
    """One state x, action "safe" succeeds w.p. in [0.3, 0.4] (else stays): worst 1/0.3; action
    "risky" succeeds w.p. in [0.1, 0.9]: worst 1/0.1.  The robust choice is "safe" (nominally,
    0.5 vs 0.35, "risky" is better)."""
    m = from_coo(2, 2, [0, 0, 0, 0], [0, 0, 1, 1], [0, 0, 0, 0], [0, 1, 0, 1],
                 [0.65, 0.35, 0.5, 0.5], state_names=["x", "G"], action_names=["safe", "risky"])
    task = Task("two", m, np.array([False, True]), np.array([True, False]))
    iset = IntervalSet(2, [0, 2, 4, 5], [0, 1, 0, 1, 1], [0.6, 0.3, 0.1, 0.1, 1.0],
                       [0.7, 0.4, 0.9, 0.9, 1.0])
    r = plan_robust_min_expected(task, iset)
    assert r.values[0] == pytest.approx(1 / 0.3, rel=1e-12)
    assert r.to_dict()["actions"]["x"] == ["safe"]
    assert plan_min_expected(task).values[0] == pytest.approx(2.0, rel=1e-12)
    ball = L1BallSet(2, [0, 2, 4, 5], [0, 1, 0, 1, 1], [0.65, 0.35, 0.5, 0.5, 1.0],
                     [0.1, 0.9, 0.0])
    rb = plan_robust_min_expected(task, ball)
    assert rb.values[0] == pytest.approx(1 / 0.3, rel=1e-12)  # safe: 0.35 - 0.05; risky: 0.05


def test_unreachable_with_sets_is_infinite() -> None:
    """Both actions may stay forever (a member with zero success mass): W excludes x."""
    m = from_coo(2, 1, [0, 0], [0, 0], [0, 0], [0, 1], [0.8, 0.2], state_names=["x", "G"],
                 action_names=["go"])
    task = Task("u", m, np.array([False, True]), np.array([True, False]))
    iset = IntervalSet(2, [0, 2, 3], [0, 1, 1], [0.6, 0.0, 1.0], [1.0, 0.4, 1.0])
    r = plan_robust_min_expected(task, iset)
    assert r.values[0] == np.inf and r.start == np.inf
    assert robust_almost_sure_region(task, iset)[0].tolist() == [False, True]


def test_mismatched_sets_raise() -> None:
    task = jostle.tasks.three_state(probabilistic=True)
    with pytest.raises(ModelValidationError, match=re.escape("expected the task's")):
        plan_robust_min_expected(task, IntervalSet(2, [0, 1], [0], [1.0], [1.0]))


TWO_ACTIONS = """
format = "jostle-task/1"
name = "two-actions"
states = ["x", "G"]
goal = ["G"]
start = ["x"]
[actions.safe]
x = { G = ["3/10", "2/5"], x = ["3/5", "7/10"] }
[actions.risky]
x = { G = ["1/10", "9/10"], x = ["1/10", "9/10"] }
"""


def test_cli_plan_optimal_on_interval_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                           ) -> None:
    """``jostle plan FILE --strategy optimal`` adds the robust optimum over the file's sets:
    "safe" with worst case 1 / 0.3 (the closed form of test_two_actions_closed_form)."""
    path = tmp_path / "two.toml"
    path.write_text(TWO_ACTIONS)
    assert main(["plan", str(path), "--strategy", "optimal", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["robust"]
    assert d["actions"]["x"] == ["safe"]
    assert d["start"] == pytest.approx(1 / 0.3, rel=1e-12)
    lo, hi = d["start_bracket"]
    assert lo <= 1 / 0.3 * (1 + 1e-12) and hi >= 1 / 0.3 * (1 - 1e-12)
    assert main(["plan", str(path), "--strategy", "optimal"]) == 0
    out = capsys.readouterr().out
    assert "robust optimum over the ambiguity sets" in out and "safe" in out
