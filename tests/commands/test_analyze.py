"""``jostle analyze``, in process: every option, text and ``--json``, exit codes, one-line errors.

Golden values are derived by hand from the tasks (not read off the program):

* thesis figure 1.17 (``three-state.toml``) under uniform random action: from either state the
  coin reaches G with probability 1/2 whatever the adversary does, so ``E = 1 + E/2 = 2`` against
  every adversary, and T is geometric(1/2): sd ``sqrt(2)``, median 1, 95th percentile 5
  (``1 - 2**-5 >= 0.95 > 1 - 2**-4``), horizon 30 (the least k with ``2**-k < 1e-9``);
* ``always-A1`` on the same task: 1 step from s1; from s2 the adversary may keep the robot in s2
  forever (P(reach) 0, worst inf), or send it to s1 (best 2);
* weights 3/4 on A1, 1/4 on A2 (a strategy file): the worst adversary sends every miss to s2,
  ``E2 = 1 + 3/4 E2 = 4``, ``E1 = 1 + 1/4 E2 = 2``; the best sends it to s1,
  ``E1 = 1 + 1/4 E1 = 4/3``, ``E2 = 1 + 3/4 E1 = 2``; T from s2 is geometric(1/4);
* ``three-state-probabilistic.toml`` under always-A1: ``E2 = 1 + (E1 + E2)/2``, ``E1 = 1``: 3;
* ``random-walk-toward.toml`` (p = 3/5 toward 0, reflecting at 10): the expected time to step
  down from j is ``m_10 = 1/p``, ``m_j = 1/p + (q/p) m_{j+1}``, and ``E_i = m_1 + ... + m_i``;
* ``keys-fixed-order.toml`` (10 keys, 3 open): the adversary picks the failing key until the
  eighth try, ``n - k + 1 = 8`` (thesis-ch1.txt L1189-1201), and the best case opens at once: 1.
"""

from __future__ import annotations

import json
import math
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from jostle.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"
THREE = str(EXAMPLES / "three-state.toml")


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    code = main(["analyze", *argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict[str, Any]:
    code, out, err = _run(capsys, [*argv, "--json"])
    assert code == 0, err
    d = json.loads(out)
    assert isinstance(d, dict)
    return d


def _table(out: str) -> dict[str, list[str]]:
    """The state table of the text output: state -> [role, reached, P, worst, best]."""
    lines = out.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("state "))
    rows: dict[str, list[str]] = {}
    for ln in lines[head + 2:]:
        if not ln.strip():
            break
        cells = ln.split()
        if len(cells) == 5:  # no role
            cells.insert(1, "")
        rows[cells[0]] = cells[1:]
    return rows


def _walk_times() -> dict[str, Fraction]:
    p, q, n = Fraction(3, 5), Fraction(2, 5), 10
    m = {n: 1 / p}
    for j in range(n - 1, 0, -1):
        m[j] = 1 / p + (q / p) * m[j + 1]
    return {str(i): sum((m[j] for j in range(1, i + 1)), Fraction(0)) for i in range(1, n + 1)}


# -- the thesis's figure 1.17 -------------------------------------------------------------------
def test_three_state_uniform_text(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, [THREE])
    assert code == 0 and err == ""
    assert out.startswith("task 'three-state' under strategy 'uniform': 3 states, sensor 'goal'\n")
    t = _table(out)
    assert t["s1"] == ["start", "almost-sure", "1", "2", "2"]
    assert t["s2"] == ["start", "almost-sure", "1", "2", "2"]
    assert t["G"] == ["goal", "sure", "1", "0", "0"]
    assert "start {s1, s2} (the adversary picks): P(reach) >= 1, E[steps] worst = 2 " in out
    assert "best = 2\n" in out
    assert "certified: worst-case bracket width <= " in out and "tol 1e-09)" in out
    assert ("mean 2, sd 1.414213562, median 1, 95th percentile 5 (horizon 30, mass beyond "
            f"{2.0 ** -30:.2g})") in out


def test_three_state_uniform_json(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, [THREE])
    assert set(d) == {"task", "strategy", "states", "start"}  # no timings for a task file
    assert d["task"] == "three-state" and d["strategy"] == "uniform"
    assert list(d["states"]) == ["s1", "s2", "G"]
    for s in ("s1", "s2"):
        v = d["states"][s]
        assert v["p_reach_worst"] == pytest.approx(1.0, abs=1e-12)
        assert v["expected_steps_worst"] == pytest.approx(2.0, rel=1e-9)
        assert v["expected_steps_best"] == pytest.approx(2.0, rel=1e-9)
    assert d["states"]["G"] == {"p_reach_worst": 1.0, "expected_steps_worst": 0.0,
                                "expected_steps_best": 0.0}
    assert d["start"]["expected_steps_worst"] == pytest.approx(2.0, rel=1e-9)
    assert d["start"]["expected_steps_best"] == pytest.approx(2.0, rel=1e-9)


def test_exact_gives_fractions(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [THREE, "--exact"])
    assert code == 0
    assert _table(out)["s1"] == ["start", "almost-sure", "1", "2", "2"]
    assert "E[steps] worst = 2 (from s1)" in out
    assert "certified:" not in out  # exact: no bracket to report
    walk = _walk_times()
    code, out, _ = _run(capsys, [str(EXAMPLES / "random-walk-toward.toml"), "--exact"])
    assert code == 0
    t = _table(out)
    for i in ("1", "5", "10"):
        assert t[i][3] == str(walk[i]) == t[i][4]  # one action, no adversary: worst = best
    assert walk["10"] == Fraction(2372200, 59049)
    assert f"E[steps] worst = {walk['10']} (from 10)" in out
    # --json with --exact: the same values as floats
    d = _json(capsys, [str(EXAMPLES / "random-walk-toward.toml"), "--exact"])
    for i, e in walk.items():
        assert d["states"][i]["expected_steps_worst"] == pytest.approx(float(e), rel=1e-12)


# -- --strategy: a name in the task file, a strategy file ----------------------------------------
def test_named_strategy_that_can_fail(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [THREE, "--strategy", "always-A1"])
    assert code == 0
    t = _table(out)
    assert t["s1"] == ["start", "sure", "1", "1", "1"]
    assert t["s2"] == ["start", "possible", "0", "inf", "2"]
    assert "P(reach) >= 0, E[steps] worst = inf (from s2), best = 2" in out
    assert "time to success" not in out  # no distribution for an infinite expectation
    d = _json(capsys, [THREE, "--strategy", "always-A1"])
    assert d["strategy"] == "always-A1"
    assert d["states"]["s2"] == {"p_reach_worst": 0.0, "expected_steps_worst": "inf",
                                 "expected_steps_best": pytest.approx(2.0, rel=1e-9)}
    assert d["start"]["expected_steps_worst"] == "inf" and d["start"]["p_reach_worst"] == 0.0


def test_probabilistic_task_named_strategy(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [str(EXAMPLES / "three-state-probabilistic.toml"),
                                 "--strategy", "always-A1", "--exact"])
    assert code == 0
    t = _table(out)
    assert t["s1"][3:] == ["1", "1"] and t["s2"][3:] == ["3", "3"]


def test_strategy_files(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    w = tmp_path / "weighted.toml"
    w.write_text('name = "weighted"\ninformation = "reading"\n'
                 'not-goal = { A1 = "3/4", A2 = "1/4" }\n', encoding="utf-8")
    code, out, _ = _run(capsys, [THREE, "--strategy", str(w), "--exact"])
    assert code == 0
    assert out.startswith("task 'three-state' under strategy 'weighted'")
    t = _table(out)
    assert t["s1"][3:] == ["2", "4/3"] and t["s2"][3:] == ["4", "2"]
    assert "E[steps] worst = 4 (from s2), best = 2" in out  # best: from the worst start
    # T from s2 under the worst adversary is geometric(1/4): sd sqrt(3/4)/(1/4), median 3
    # (1 - (3/4)**3 >= 1/2), 95th percentile 11, horizon 73 ((3/4)**73 < 1e-9 <= (3/4)**72)
    assert (f"mean 4, sd {math.sqrt(12):.10g}, median 3, 95th percentile 11 (horizon 73, "
            f"mass beyond {0.75 ** 73:.2g})") in out
    s = tmp_path / "direct.json"
    s.write_text(json.dumps({"information": "state", "s1": "A1", "s2": "A2"}), encoding="utf-8")
    d = _json(capsys, [THREE, "--strategy", str(s)])
    assert d["strategy"] == "direct"  # named after the file
    assert d["start"] == {"p_reach_worst": 1.0, "expected_steps_worst": 1.0,
                          "expected_steps_best": 1.0}


def test_keys_fixed_order(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, [str(EXAMPLES / "keys-fixed-order.toml")])
    assert d["start"]["expected_steps_worst"] == pytest.approx(10 - 3 + 1, rel=1e-9)
    assert d["start"]["expected_steps_best"] == pytest.approx(1.0, rel=1e-9)
    assert d["start"]["p_reach_worst"] == pytest.approx(1.0, abs=1e-12)


# -- --horizon, --tol ---------------------------------------------------------------------------
def test_horizon(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, [THREE, "--horizon", "3"])
    assert code == 0
    # within 3 steps the geometric(1/2) law has mass 7/8 < 0.95: the 95th percentile lies beyond
    # (true value 5; Cantelli's interval from the exact mean and variance, issue 12)
    assert ("mean 2, sd 1.414213562, median 1, 95th percentile not determined (certified in "
            f"[4, 10]) (horizon 3, mass beyond {2.0 ** -3:.2g})") in out
    # a horizon also gives the distribution when the expectation is infinite: s2 never succeeds
    code, out, _ = _run(capsys, [THREE, "--strategy", "always-A1", "--horizon", "4"])
    assert code == 0
    assert ("time to success from s2 under the worst adversary: mean inf, sd inf, median inf, "
            "95th percentile inf (horizon 4, mass beyond 1)") in out


def test_tol(capsys: pytest.CaptureFixture[str]) -> None:
    walk = float(_walk_times()["10"])
    for tol in (1e-3, 1e-12):
        code, out, _ = _run(capsys, [str(EXAMPLES / "random-walk-toward.toml"),
                                     "--tol", f"{tol:g}"])
        assert code == 0 and f"tol {tol:g})" in out
        width = float(out.split("bracket width <= ")[1].split()[0])
        assert width <= tol * walk
        d = _json(capsys, [str(EXAMPLES / "random-walk-toward.toml"), "--tol", f"{tol:g}"])
        assert d["start"]["expected_steps_worst"] == pytest.approx(walk, rel=max(tol, 1e-12))


# -- --goal and --choices: a model file (the task's induced model, exported as DRN) ---------------
def test_model_file_goal_and_choices(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    drn = tmp_path / "a1.drn"
    assert main(["export", THREE, "--strategy", "always-A1", "--to", "drn", "-o", str(drn)]) == 0
    capsys.readouterr()
    # always-A1 reads the goal sensor only: one transition per robot step, plus the initial
    # choice of the start.  As the adversary's choices: inf from s2, best 1 + 1 (start s1, A1).
    d = _json(capsys, [str(drn), "--goal", "goal"])
    assert set(d) == {"task", "strategy", "states", "start", "seconds"}
    assert d["start"]["expected_steps_worst"] == "inf" and d["start"]["p_reach_worst"] == 0.0
    assert d["start"]["expected_steps_best"] == pytest.approx(2.0, rel=1e-9)
    # as robot actions under uniform random choice: from s2 E = 1 + (1 + E)/2 = 3 (s1 then G,
    # or s2 again), and the initial node: 1 + (1 + 3)/2 = 3
    d = _json(capsys, [str(drn), "--goal", "goal", "--choices", "actions"])
    assert d["start"]["expected_steps_worst"] == pytest.approx(3.0, rel=1e-9)
    assert d["start"]["p_reach_worst"] == pytest.approx(1.0, abs=1e-12)
    code, out, err = _run(capsys, [str(drn), "--goal", "goal"])
    assert code == 0 and "E[steps] worst = inf" in out
    code, out, err = _run(capsys, [str(drn)])  # a model file needs --goal
    assert code == 1 and out == "" and err.count("\n") == 1 and "--goal" in err
    code, out, err = _run(capsys, [str(drn), "--goal", "nolabel"])
    assert code == 1 and err.count("\n") == 1 and "'nolabel'" in err


# -- errors: exit status and one line on stderr --------------------------------------------------
@pytest.mark.parametrize(("argv", "status", "needle"), [
    (["no-such-task.toml"], 1, "no-such-task.toml"),
    ([THREE, "--strategy", "nosuch"], 1, "'nosuch'"),
    ([THREE, "--tol", "0"], 1, "--tol"),
    ([THREE, "--tol", "-1"], 1, "--tol"),
    ([THREE, "--horizon", "-2"], 1, "--horizon"),
    ([THREE, "--horizon", "x"], 2, "--horizon"),
    ([THREE, "--choices", "foo"], 2, "--choices"),
    ([], 2, "TASK"),
])
def test_errors_are_one_line(capsys: pytest.CaptureFixture[str], argv: list[str], status: int,
                             needle: str) -> None:
    code, out, err = _run(capsys, argv)
    assert code == status
    assert out == "" and err.count("\n") == 1 and needle in err
    assert "Traceback" not in err


def test_bad_task_file_is_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('format = "jostle-task/1"\nname = "bad"\nstates = ["a", "G"]\ngoal = ["G"]\n'
                   '[actions.go]\na = { G = "1/2", a = "1/3" }\n', encoding="utf-8")
    code, out, err = _run(capsys, [str(bad)])
    assert code == 1 and out == "" and err.count("\n") == 1
    assert str(bad) in err and "sum to" in err


def test_help_lists_every_option(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["analyze", "--help"])
    out = capsys.readouterr().out
    assert code == 0
    for opt in ("--goal", "--choices", "--strategy", "--exact", "--json", "--horizon", "--tol"):
        assert opt in out
