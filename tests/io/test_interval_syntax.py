"""Interval and L1-ball syntax in task files (issue 17): parsing, one-line errors, round trips.

Golden values are derived by hand below (closed forms in the docstrings); the fuzz tests feed the
interval syntax random numbers and junk and accept only the typed one-line errors.
"""

from __future__ import annotations

import copy
import json
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jostle.analysis import analyze
from jostle.analysis.interval import (
    IntervalModel,
    interval_expected_steps,
    interval_reach_probability,
)
from jostle.cli import main
from jostle.errors import ModelValidationError, TaskFileError
from jostle.induced import induce
from jostle.io import load_task, load_task_with_sets, save_task
from jostle.io.convert import FORMAT, task_and_sets_from_dict, task_from_dict, task_to_dict
from jostle.io.files import read_document
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.strategy import uniform

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"
ALLOWED = (TaskFileError, ModelValidationError)
SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])
F = Fraction


def _doc(actions: dict[str, Any], **extra: Any) -> dict[str, Any]:
    return {"format": FORMAT, "name": "iv", "states": ["s", "t", "G"], "goal": ["G"],
            "actions": actions, **extra}


def _row_entries(aset: IntervalSet | L1BallSet, r: int) -> dict[int, tuple[float, float]]:
    lo, hi = int(aset.row_ptr[r]), int(aset.row_ptr[r + 1])
    if isinstance(aset, IntervalSet):
        return {int(aset.succ[k]): (float(aset.lower[k]), float(aset.upper[k]))
                for k in range(lo, hi)}
    return {int(aset.succ[k]): (float(aset.center_prob[k]), float(aset.radius[r]))
            for k in range(lo, hi)}


def _steps(task: Any, aset: Any) -> tuple[np.ndarray, np.ndarray]:
    im = IntervalModel(induce(task, uniform(task)), aset)
    worst = interval_expected_steps(im, adversary="worst", tol=1e-12)
    best = interval_expected_steps(im, adversary="best", tol=1e-12)
    return worst.values, best.values


# -- golden values -------------------------------------------------------------------------------
def test_golden_interval_push_file() -> None:
    """examples/tasks/interval-push.toml, worst and best expected steps by hand.

    ``push`` at s1: s2 in [1/2, 3/4], s1 in [1/4, 1/2]; at s2: G in [1/3, 1/2], s1 in [1/4, 1/2],
    s2 in [0, 1/3].  From s1 the time is ``E1 = 1/p + E2`` (p = mass to s2), so E1 > E2 for every
    member.  Worst: p = 1/2 at s1; at s2 the lower bounds (1/3, 1/4, 0) leave 5/12, poured into
    s1 first (up to 1/2) and the last 1/6 into s2: ``E2 = 1 + E1/2 + E2/6`` with ``E1 = 2 + E2``,
    so E2 = 6, E1 = 8.  Best: p = 3/4; at s2 the 5/12 go to G first (up to 1/2, +1/6) and the last
    1/4 to s2 (E2 < E1): ``E2 = 1 + E1/4 + E2/4`` with ``E1 = 4/3 + E2``, so E2 = 8/3, E1 = 4.
    Nominal (the centres ``l + (u - l)(1 - sum l)/sum(u - l)``): s1 -> (s1 3/8, s2 5/8), s2 ->
    (s1 7/18, s2 5/27, G 23/54), so ``E1 = 8/5 + E2``, ``(23/54) E2 = 73/45``: E2 = 438/115,
    E1 = 622/115.
    """
    task, aset = load_task_with_sets(EXAMPLES / "interval-push.toml")
    assert isinstance(aset, IntervalSet)
    names = task.state_names
    s1, s2, g = (names.index(x) for x in ("s1", "s2", "G"))
    assert task.prob_exact is not None
    m = task.model
    nominal = {(int(m.pair_state[np.searchsorted(m.pair_ptr, r, side="right") - 1]),
                int(m.succ[k])): task.prob_exact[k]
               for r in range(m.n_rows) for k in range(int(m.row_ptr[r]), int(m.row_ptr[r + 1]))}
    assert nominal[(s1, s1)] == F(3, 8) and nominal[(s1, s2)] == F(5, 8)
    assert (nominal[(s2, s1)], nominal[(s2, s2)], nominal[(s2, g)]) == (F(7, 18), F(5, 27),
                                                                        F(23, 54))
    exact = analyze(induce(task, uniform(task)), exact=True).worst.exact
    assert exact is not None and exact[s1] == F(622, 115) and exact[s2] == F(438, 115)
    worst, best = _steps(task, aset)
    np.testing.assert_allclose(worst[[s1, s2]], [8.0, 6.0], rtol=1e-10)
    np.testing.assert_allclose(best[[s1, s2]], [4.0, 8.0 / 3.0], rtol=1e-10)


def test_golden_interval_push_cli(capsys: pytest.CaptureFixture[str]) -> None:
    """The same figures from ``jostle analyze --json`` (the nominal and the interval section)."""
    assert main(["analyze", str(EXAMPLES / "interval-push.toml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["start"]["expected_steps_worst"] == pytest.approx(622 / 115, rel=1e-10)
    iv = out["intervals"]
    assert iv["kind"] == "intervals"
    assert iv["start"]["expected_steps_worst"] == pytest.approx(8.0, rel=1e-9)
    assert iv["start"]["expected_steps_best"] == pytest.approx(4.0, rel=1e-9)
    assert iv["states"]["s2"]["expected_steps_best"] == pytest.approx(8 / 3, rel=1e-9)
    lo, hi = iv["certified"]["expected_steps_worst"]
    # the certificate is computed in float64: its lower end came out 2 ulp above 8 (measured)
    assert lo - 1e-13 <= 8.0 <= hi + 1e-13 and hi - lo <= 1e-8
    assert iv["start"]["p_reach_worst"] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize(("radius", "worst", "best"), [
    ("1/5", 2.5, 5 / 3),          # G's mass 1/2 -+ r/2: 1/(1/2 - 1/10), 1/(1/2 + 1/10)
    ("1/2", 4.0, 4 / 3),          # 1/(1/4), 1/(3/4)
    (1, float("inf"), 1.0),       # the ball reaches p_G = 0 (never) and p_G = 1
    (2, float("inf"), 1.0),       # the whole simplex
    (0, 2.0, 2.0),                # the point distribution: geometric(1/2)
])
def test_golden_l1_ball_coin(radius: Any, worst: float, best: float) -> None:
    """s -> {G: 1/2, s: 1/2} with an L1 ball of radius r: the adversary moves ``min(r/2, 1/2)``
    of mass between G and s, so worst = 1/(1/2 - r/2) (inf once r >= 1), best = 1/min(1, 1/2 + r/2).
    """
    doc = {"format": FORMAT, "name": "coin", "states": ["s", "G"], "goal": ["G"],
           "actions": {"flip": {"s": {"G": "1/2", "s": "1/2"}}}, "radius": {"flip": {"s": radius}}}
    task, aset = task_and_sets_from_dict(doc)
    assert isinstance(aset, L1BallSet)
    w, b = _steps(task, aset)
    assert w[0] == pytest.approx(worst, rel=1e-10)
    assert b[0] == pytest.approx(best, rel=1e-10)
    reach = interval_reach_probability(IntervalModel(induce(task, uniform(task)), aset))
    assert reach.values[0] == pytest.approx(0.0 if radius in (1, 2) else 1.0, abs=1e-9)


def test_l1_example_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(EXAMPLES / "l1-ball-coin.toml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["start"]["expected_steps_worst"] == pytest.approx(2.0, rel=1e-10)
    assert out["intervals"]["kind"] == "l1-ball"
    assert out["intervals"]["start"]["expected_steps_worst"] == pytest.approx(2.5, rel=1e-9)
    assert out["intervals"]["start"]["expected_steps_best"] == pytest.approx(5 / 3, rel=1e-9)


def test_text_output_has_the_interval_section(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(EXAMPLES / "interval-push.toml")]) == 0
    text = capsys.readouterr().out
    assert "ambiguity sets (per-successor intervals)" in text
    assert "E[steps] worst = 8, best = 4" in text


# -- semantics of the syntax ---------------------------------------------------------------------
def test_point_value_in_an_interval_row_is_a_degenerate_interval() -> None:
    """G = 1/2 means [1/2, 1/2]; the centre spreads the free mass 1 - 3/4 over the widths 1/4 and
    1/2 in proportion (1/3 of each): s = 1/4 + 1/12 = 1/3, t = 0 + 1/6."""
    task, aset = task_and_sets_from_dict(_doc({"go": {"s": {"G": "1/2", "s": ["1/4", "1/2"],
                                                             "t": [0, "1/2"]}}}))
    assert isinstance(aset, IntervalSet)
    assert _row_entries(aset, 0) == {0: (0.25, 0.5), 1: (0.0, 0.5), 2: (0.5, 0.5)}
    assert task.prob_exact is not None and list(task.prob_exact[:3]) == [F(1, 3), F(1, 6), F(1, 2)]


def test_triples_give_the_nominal() -> None:
    task, aset = task_and_sets_from_dict(_doc({"go": {"s": {"G": ["1/4", "1/3", "3/4"],
                                                             "s": ["1/4", "2/3", "3/4"]}}}))
    assert task.prob_exact is not None and list(task.prob_exact[:2]) == [F(2, 3), F(1, 3)]
    assert _row_entries(aset, 0) == {0: (0.25, 0.75), 2: (0.25, 0.75)}  # type: ignore[arg-type]


def test_zero_nominal_successor_stays_in_the_set() -> None:
    """An interval [0, 0] or a nominal 0 is no entry of the point row but a successor of the set."""
    task, aset = task_and_sets_from_dict(_doc({"go": {"s": {"G": ["1/2", "1/2", 1], "t": 0,
                                                             "s": [0, "1/2", "1/2"]}}}))
    assert task.model.row_ptr[1] == 2  # the point row: G and s
    assert isinstance(aset, IntervalSet) and _row_entries(aset, 0) == {
        0: (0.0, 0.5), 1: (0.0, 0.0), 2: (0.5, 1.0)}


def test_partial_adversary_rows_each_get_their_set() -> None:
    task, aset = task_and_sets_from_dict(_doc({"go": {"s": [{"G": ["1/2", 1], "s": [0, "1/2"]},
                                                            {"t": 1}]}}))
    assert task.model.n_rows == 4 and aset is not None and aset.n_rows == 4
    assert _row_entries(aset, 0) == {0: (0.0, 0.5), 2: (0.5, 1.0)}
    assert _row_entries(aset, 1) == {1: (1.0, 1.0)}
    assert _row_entries(aset, 2) == {1: (1.0, 1.0)} and _row_entries(aset, 3) == {2: (1.0, 1.0)}


def test_l1_ball_over_listed_successors_and_radius_per_distribution() -> None:
    doc = _doc({"go": {"s": [{"G": "1/2", "s": "1/2", "t": 0}, {"G": 1}], "t": "G"}},
               radius={"go": {"s": ["1/10", 0.5]}})
    task, aset = task_and_sets_from_dict(doc)
    assert isinstance(aset, L1BallSet)
    assert _row_entries(aset, 0) == {0: (0.5, 0.1), 1: (0.0, 0.1), 2: (0.5, 0.1)}
    assert _row_entries(aset, 1) == {2: (1.0, 0.5)}
    assert _row_entries(aset, 2) == {2: (1.0, 0.0)}  # no radius given: 0
    assert task.model.row_ptr[1] == 2  # the zero is no entry of the point row


def test_decimal_sums_within_tolerance() -> None:
    """Lower bounds summing to 1 + 1e-10 (decimals) load: the set is empty only within the
    tolerance, and the nominal (clipped to the bounds, the residual -1e-10 taken from the largest
    entry) sums to exactly 1."""
    task, aset = task_and_sets_from_dict(_doc({"go": {"s": {"G": [0.5000000001, 0.6],
                                                             "s": [0.5, 0.6]}}}))
    assert aset is not None
    assert task.prob_exact is not None
    assert (task.prob_exact[0], task.prob_exact[1]) == (F(1, 2), F(1, 2))  # s, then G


def test_decimal_centre_is_short_and_round_trips() -> None:
    """Decimal bounds give a centre with huge denominators; it is rounded to float64 decimals
    (the residual moved where there is room), so it sums to 1, stays inside, and reads back."""
    doc = _doc({"go": {"s": {"G": [0.12345678901234567, 0.7234567890123457],
                             "s": [0.1987654321987654, 0.5555555555555556],
                             "t": [0.0, 0.3333333333333333]}}})
    task, aset = task_and_sets_from_dict(doc)
    assert task.prob_exact is not None and sum(task.prob_exact[:3]) == 1
    assert all(len(str(q)) <= 40 for q in task.prob_exact)
    _check_sets(task, aset)
    task2, aset2 = task_and_sets_from_dict(task_to_dict(task, ambiguity=aset))
    _same(task, aset, task2, aset2)


def test_point_files_behave_as_before() -> None:
    """Every shipped point example loads with no sets, to the same task as ``load_task``."""
    point = [p for p in sorted(EXAMPLES.glob("*.toml"))
             if p.name not in ("interval-push.toml", "l1-ball-coin.toml")]
    assert len(point) >= 5
    for p in point:
        task, aset = load_task_with_sets(p)
        assert aset is None, p.name
        t0 = load_task(p)
        assert task.model.equals(t0.model) and task.prob_exact == t0.prob_exact
    assert task_to_dict(load_task(point[0])) == task_to_dict(load_task(point[0]), ambiguity=None)


def test_load_task_gives_the_nominal_task() -> None:
    t = load_task(EXAMPLES / "interval-push.toml")
    t2, _ = load_task_with_sets(EXAMPLES / "interval-push.toml")
    assert t.model.equals(t2.model) and t.prob_exact == t2.prob_exact


# -- one-line errors -----------------------------------------------------------------------------
_INFEASIBLE = [
    ('{ G = ["1/2", 1], s = ["3/4", 1] }', None,
     "action 'go', state 's': lower bounds sum to 1.25 (5/4); expected at most 1: no "
     "distribution fits the intervals"),
    ('{ G = [0, "1/4"], s = [0, "1/2"] }', None,
     "action 'go', state 's': upper bounds sum to 0.75 (3/4); expected at least 1: no "
     "distribution fits the intervals"),
    ('{ G = [0.3, 0.4], s = [0.3, 0.4] }', None,
     "action 'go', state 's': upper bounds sum to 0.8 (4/5); expected at least 1 within 1e-9 "
     "(decimals)"),
    ('{ G = ["1/2", "1/4"], s = [0, 1] }', None,
     "action 'go', state 's', next state 'G': interval ['1/2', '1/4']: lower bound 1/2 exceeds "
     "upper bound 1/4"),
    ('{ G = ["-1/4", 1], s = [0, 1] }', None,
     "action 'go', state 's', next state 'G', lower bound: probability '-1/4' is negative"),
    ('{ G = [0, "5/4"], s = [0, 1] }', None,
     "action 'go', state 's', next state 'G', upper bound: probability '5/4' exceeds 1"),
    ('{ G = [0, "1//2"], s = [0, 1] }', None,
     "action 'go', state 's', next state 'G', upper bound: malformed fraction '1//2'"),
    ('{ G = [0, 1, 1, 1], s = [0, 1] }', None,
     "action 'go', state 's', next state 'G': interval [0, 1, 1, 1] has 4 entries; expected "
     "[lower, upper] or [lower, nominal, upper]"),
    ('{ G = [], s = 1 }', None,
     "action 'go', state 's', next state 'G': interval [] has 0 entries"),
    ('{ G = ["1/4", "1/2", "3/4"], s = ["1/4", "3/4"] }', None,
     "action 'go', state 's': some intervals give a nominal ([lower, nominal, upper]) and others "
     "do not ([lower, upper]); give it for every interval or none"),
    ('{ G = ["1/4", "1/8", "3/4"], s = ["1/4", "7/8", 1] }', None,
     "action 'go', state 's', next state 'G': interval ['1/4', '1/8', '3/4']: nominal 1/8 "
     "outside [1/4, 3/4]"),
    ('{ G = ["1/4", "1/4", "3/4"], s = ["1/4", "1/4", "3/4"] }', None,
     "action 'go', state 's': nominal probabilities sum to 0.5 (1/2); expected 1 exactly"),
    ('{ G = "1/2", s = "1/2" }', '[radius.go]\ns = 3\n',
     "radius of action 'go', state 's': radius 3 outside [0, 2]; expected an L1 distance between "
     "distributions (2 covers the whole simplex)"),
    ('{ G = "1/2", s = "1/2" }', '[radius.go]\ns = "-1/10"\n',
     "radius of action 'go', state 's': radius '-1/10' outside [0, 2]"),
    ('{ G = "1/2", s = "1/2" }', '[radius.go]\ns = "nan"\n',
     "radius of action 'go', state 's': malformed radius 'nan'"),
    ('{ G = "1/2", s = "1/2" }', '[radius.go]\ns = true\n',
     "radius of action 'go', state 's': radius True is not a number or fraction string"),
    ('{ G = "1/2", s = "1/2" }', '[radius.go]\nt = 0.1\n',
     "radius of action 'go', state 't': action 'go' has no outcome at state 't'"),
    ('{ G = "1/2", s = "1/2" }', '[radius.push]\ns = 0.1\n',
     "radius names unknown action 'push'"),
    ('{ G = "1/2", s = "1/2" }', '[radius.go]\ns = [0.1, 0.2]\n',
     "radius of action 'go', state 's': 2 radii for 1 distribution(s); give one radius, or one "
     "per distribution"),
    ('{ G = "1/2", s = "1/2" }', 'radius = 0.1\n',
     "'radius' must be a table radius.ACTION.STATE = r, got 0.1"),
    ('{ G = ["1/2", 1], s = [0, "1/2"] }', '[radius.go]\ns = 0.1\n',
     "action 'go', state 's': intervals in a task with L1-ball radii (radius of action 'go', "
     "state 's'); a task's sets are all intervals or all L1 balls"),
]


@pytest.mark.parametrize(("outcome", "extra", "message"), _INFEASIBLE)
def test_infeasible_sets_are_one_line_errors(tmp_path: Path, outcome: str, extra: str | None,
                                             message: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    text = (f'format = "{FORMAT}"\nname = "bad"\nstates = ["s", "t", "G"]\ngoal = ["G"]\n'
            f'{extra if extra and not extra.startswith("[") else ""}'
            f'[actions.go]\ns = {outcome}\n'
            f'{extra if extra and extra.startswith("[") else ""}')
    path.write_text(text)
    assert main(["analyze", str(path)]) == 1
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1, cap.err
    assert err[0].startswith(f"jostle: error: {path}: "), err[0]
    assert message in err[0], err[0]
    assert "Traceback" not in cap.err and cap.out == ""
    with pytest.raises(TaskFileError, match=re.escape(f"{path}: ")):
        load_task_with_sets(path)
    with pytest.raises(TaskFileError):  # the point loader refuses the file too: it is bad as a whole
        load_task(path)


def test_writer_refuses_sets_that_do_not_fit_the_task() -> None:
    task, aset = task_and_sets_from_dict(_doc({"go": {"s": {"G": ["1/4", "3/4"],
                                                             "s": ["1/4", "3/4"]}}}))
    assert isinstance(aset, IntervalSet)
    np.testing.assert_array_equal(aset.succ, [0, 2, 1, 2])  # (s, go) over s, G; stays of t, G
    with pytest.raises(ModelValidationError, match=re.escape(
            "action 'go', state 's', distribution 0, next state 's': nominal 0.5 outside the "
            "interval [0.25, 0.4]")):
        task_to_dict(task, ambiguity=IntervalSet(aset.n_states, aset.row_ptr, aset.succ,
                                                  aset.lower, [0.4, 0.75, 1.0, 1.0]))
    with pytest.raises(ModelValidationError, match=re.escape(
            "ambiguity set has 1 rows over 3 states; the task's model has 3 rows over 3 states")):
        task_to_dict(task, ambiguity=IntervalSet(3, [0, 1], [0], [1.0], [1.0]))
    ball = L1BallSet(3, aset.row_ptr, aset.succ, [0.25, 0.75, 1.0, 1.0], [0.1, 0.0, 0.0])
    with pytest.raises(ModelValidationError, match=re.escape(
            "the L1 ball's centre 0.25 differs from the nominal 0.5")):
        task_to_dict(task, ambiguity=ball)


# -- round trips ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["interval-push.toml", "l1-ball-coin.toml"])
@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_example_files_round_trip(name: str, suffix: str, tmp_path: Path) -> None:
    task, aset = load_task_with_sets(EXAMPLES / name)
    out = tmp_path / f"again{suffix}"
    save_task(task, out, ambiguity=aset, description="round trip")
    task2, aset2 = load_task_with_sets(out)
    _same(task, aset, task2, aset2)
    assert read_document(out)["description"] == "round trip"


def _same(task: Any, aset: Any, task2: Any, aset2: Any) -> None:
    assert task2.model.equals(task.model)
    assert task2.prob_exact == task.prob_exact
    assert type(aset2) is type(aset)
    for f in ("row_ptr", "succ", "lower", "upper", "center_prob", "radius"):
        if hasattr(aset, f):
            np.testing.assert_array_equal(getattr(aset2, f), getattr(aset, f))


@st.composite
def _interval_rows(draw: st.DrawFn, states: list[str]) -> dict[str, Any]:
    """A feasible interval row: a random distribution widened by random amounts (exact or float)."""
    k = draw(st.integers(1, len(states)))
    nxt = draw(st.lists(st.sampled_from(states), min_size=k, max_size=k, unique=True))
    w = draw(st.lists(st.integers(0, 5), min_size=k, max_size=k).filter(lambda x: sum(x) > 0))
    p = [F(x, sum(w)) for x in w]
    triple = draw(st.booleans())
    as_float = draw(st.booleans())
    row: dict[str, Any] = {}
    for t, q in zip(nxt, p, strict=True):
        a, b = (F(draw(st.integers(0, 4)), 8) for _ in range(2))
        lo, hi = max(F(0), q - a), min(F(1), q + b)
        if draw(st.integers(0, 4)) == 0:
            lo = hi = q  # a point value inside an interval row
        fmt = (lambda x: float(x)) if as_float else str
        if lo == hi:
            row[t] = fmt(q)
        else:
            row[t] = [fmt(lo), fmt(q), fmt(hi)] if triple else [fmt(lo), fmt(hi)]
    return row


@st.composite
def _set_docs(draw: st.DrawFn) -> dict[str, Any]:
    states = ["s", "t", "G"]
    kind = draw(st.sampled_from(["intervals", "l1"]))
    actions: dict[str, Any] = {}
    radius: dict[str, Any] = {}
    for a in ("go", "push"):
        table: dict[str, Any] = {}
        for s in ("s", "t"):
            if draw(st.integers(0, 3)) == 0:
                continue
            if kind == "intervals":
                n = draw(st.integers(1, 2))
                rows = [draw(_interval_rows(states)) for _ in range(n)]
            else:
                n = draw(st.integers(1, 2))
                rows = []
                for _ in range(n):
                    w = draw(st.lists(st.integers(0, 3), min_size=3, max_size=3).filter(
                        lambda x: sum(x) > 0))
                    rows.append({t: str(F(x, sum(w))) for t, x in zip(states, w, strict=True)
                                 if x > 0 or draw(st.booleans())})  # zeros listed or not
                r = [str(F(draw(st.integers(0, 20)), 10)) for _ in range(n)]
                radius.setdefault(a, {})[s] = r[0] if n == 1 or draw(st.booleans()) else r
            table[s] = rows[0] if n == 1 else rows
        if table:
            actions[a] = table
    if not actions:
        actions = {"go": {"s": {"G": ["1/2", 1], "s": [0, "1/2"]}}}
        radius = {}
    return _doc(actions, **({"radius": radius} if radius else {}))


@SETTINGS
@given(_set_docs(), st.sampled_from([".toml", ".json"]))
def test_random_sets_round_trip(tmp_path: Path, doc: dict[str, Any], suffix: str) -> None:
    """dict -> (task, sets) -> file -> (task, sets) is the identity on valid documents."""
    task, aset = task_and_sets_from_dict(doc)  # every generated document is valid
    out = tmp_path / f"rt{suffix}"
    save_task(task, out, ambiguity=aset)
    task2, aset2 = load_task_with_sets(out)
    if aset is None or (isinstance(aset, IntervalSet) and (aset.lower == aset.upper).all()):
        assert aset2 is None  # every interval degenerate: a point task
        assert task2.model.equals(task.model)
        return
    _same(task, aset, task2, aset2)
    _check_sets(task2, aset2)


def _check_sets(task: Any, aset: Any) -> None:
    """Invariants of a loaded task with sets: the nominal row lies in its set."""
    m = task.model
    assert aset.n_rows == m.n_rows and aset.n_states == m.n_states
    for r in range(m.n_rows):
        ent = _row_entries(aset, r)
        for k in range(int(m.row_ptr[r]), int(m.row_ptr[r + 1])):
            j, p = int(m.succ[k]), float(m.prob[k])
            assert j in ent
            if isinstance(aset, IntervalSet):
                assert ent[j][0] - 1e-9 <= p <= ent[j][1] + 1e-9
            else:
                assert abs(ent[j][0] - p) <= 1e-12 and 0 <= ent[j][1] <= 2


# -- fuzz: random numbers and junk in the interval syntax ----------------------------------------
_NUMS = (st.integers(-3, 3) | st.floats(allow_nan=True, allow_infinity=True)
         | st.fractions(min_value=-2, max_value=2, max_denominator=12).map(str)
         | st.sampled_from(["1/2", "1/0", "-1/3", "3/2", "0.5", "1e-3", "1e-999", "nan", "inf",
                            "", " ", "0x1", "1_0", "٣", "1/3 ", "2/3"])
         | st.text(max_size=4) | st.booleans() | st.none())
_ENTRY = _NUMS | st.lists(_NUMS, max_size=4) | st.lists(st.lists(_NUMS, max_size=2), max_size=2)
_ROW = st.dictionaries(st.sampled_from(["s", "t", "G", "u"]), _ENTRY, max_size=3)
_RADIUS = (_NUMS | st.lists(_NUMS, max_size=3)
           | st.dictionaries(st.sampled_from(["s", "t", "G", "u"]), _NUMS | st.lists(_NUMS,
                                                                                    max_size=2)))


def _try(doc: dict[str, Any], path: Path | None = None) -> None:
    try:
        if path is None:
            task, aset = task_and_sets_from_dict(doc, source="fuzz")
        else:
            task, aset = load_task_with_sets(path)
    except ALLOWED as exc:
        assert "\n" not in str(exc)
        if path is not None and isinstance(exc, TaskFileError):
            assert str(exc).startswith(f"{path}: ")
        return
    m = task.model
    assert ((m.prob > 0) & (m.prob <= 1)).all()
    np.testing.assert_allclose(np.add.reduceat(m.prob, m.row_ptr[:-1]), 1.0, rtol=0, atol=1e-9)
    if aset is not None:
        _check_sets(task, aset)
        assert task_from_dict(doc if path is None else json.loads(json.dumps(doc))).model.equals(m)


@SETTINGS
@given(st.lists(_ROW | st.lists(_ROW, max_size=2), min_size=1, max_size=2),
       st.none() | st.dictionaries(st.sampled_from(["go", "push"]), _RADIUS, max_size=2))
def test_fuzz_interval_syntax_dicts(rows: list[Any], radius: Any) -> None:
    actions = {"go": {s: r for s, r in zip(("s", "t"), rows, strict=False)}}
    doc = _doc(actions, **({} if radius is None else {"radius": radius}))
    _try(doc)


def _tomlable(x: Any) -> bool:
    if x is None:
        return False
    if isinstance(x, dict):
        return all(_tomlable(v) for v in x.values())
    if isinstance(x, list):
        return all(_tomlable(v) for v in x)
    return True


@SETTINGS
@given(st.lists(_ROW, min_size=1, max_size=2),
       st.none() | st.dictionaries(st.sampled_from(["go"]), _RADIUS, max_size=1),
       st.sampled_from([".toml", ".json"]))
def test_fuzz_interval_syntax_files(tmp_path: Path, rows: list[Any], radius: Any,
                                    suffix: str) -> None:
    actions = {"go": {s: r for s, r in zip(("s", "t"), rows, strict=False)}}
    doc = _doc(actions, **({} if radius is None else {"radius": radius}))
    path = tmp_path / f"fuzz{suffix}"
    if suffix == ".json":
        text = json.dumps(doc, allow_nan=True)  # NaN/Infinity are refused by the reader
    else:
        if not _tomlable(doc):
            return
        text = tomli_w.dumps(copy.deepcopy(doc))
    path.write_text(text)
    _try(doc, path)


@SETTINGS
@given(st.text(max_size=40))
def test_fuzz_interval_text(text: str) -> None:
    """Random text where an interval goes: a TOML file must load or fail with one line."""
    body = (f'format = "{FORMAT}"\nname = "f"\nstates = ["s", "G"]\ngoal = ["G"]\n'
            f"[actions.go]\ns = {{ G = [{text}], s = [0, 1] }}\n")
    try:
        doc = __import__("tomllib").loads(body)
    except Exception:
        return
    _try(doc)


# -- whole path: degenerate intervals analyse to the nominal figures ------------------------------
def _as_triples(doc: dict[str, Any]) -> tuple[dict[str, Any], int]:
    """Every probability p of every action distribution written as the interval [p, p, p]."""
    out = copy.deepcopy(doc)
    n = 0
    for table in out["actions"].values():
        for s, spec in table.items():
            rows = spec if isinstance(spec, list) else [spec]
            for row in rows:
                if isinstance(row, dict):
                    for t, p in row.items():
                        row[t] = [p, p, p]
                        n += 1
            table[s] = spec
    return out, n


@pytest.mark.parametrize("path", sorted(p for p in EXAMPLES.glob("*.toml")
                                        if p.name not in ("interval-push.toml",
                                                          "l1-ball-coin.toml")),
                         ids=lambda p: p.name)
def test_degenerate_intervals_analyse_to_the_nominal(path: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """A shipped example with each probability p written [p, p, p]: the interval section of
    ``jostle analyze`` equals its nominal section (the sets are the points)."""
    doc, n = _as_triples(read_document(path))
    if n == 0:
        pytest.skip("no probabilistic outcome to write as an interval")
    f = tmp_path / path.name
    f.write_text(tomli_w.dumps(doc))
    strategies = ["uniform", *sorted(doc.get("strategies", {}))]
    for strat in strategies:
        assert main(["analyze", str(f), "--json", "--strategy", strat]) == 0
        out = json.loads(capsys.readouterr().out)
        iv = out["intervals"]
        for s, v in out["states"].items():
            for key in ("p_reach_worst", "expected_steps_worst", "expected_steps_best"):
                a, b = v[key], iv["states"][s][key]
                if a == "inf" or b == "inf":
                    assert a == b, (strat, s, key)
                else:
                    assert b == pytest.approx(a, rel=1e-8, abs=1e-9), (strat, s, key)
