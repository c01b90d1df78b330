"""The ``jostle plan`` CLI, in process (issue 3)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from jostle.commands import TOPICS
from jostle.commands import plan as plan_cmd
from jostle.errors import ParameterError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"


def _run(argv: list[str]) -> int:
    from jostle.cli import main

    assert "plan" in TOPICS  # registered by the main CLI
    return main(argv)


def test_guaranteed_none_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "three-state", "--strategy", "guaranteed", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["task"] == "three-state" and d["strategy"] == "guaranteed"
    assert d["exists"] is False and d["worst_case_bound"] == "inf"
    assert d["start"] == {"p_reach_worst": 0.0, "expected_steps_worst": "inf",
                          "expected_steps_best": "inf"}
    assert d["table"] == [] and d["blocking"] == [["s1", "s2"]]


def test_uniform_json_from_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", str(EXAMPLES / "three-state.toml"), "--strategy", "uniform",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["exists"] is True and d["worst_case_bound"] == "inf"
    assert d["start"]["expected_steps_worst"] == pytest.approx(2.0, abs=1e-9)
    assert d["start"]["p_reach_worst"] == 1.0
    assert d["table"][0] == {"state": "s1", "actions": {"A1": 0.5, "A2": 0.5}}


def test_guaranteed_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "combination-lock-4"]) == 0
    out = capsys.readouterr().out
    assert "worst-case steps (every adversary and coin): 4" in out
    assert "planner's label l(K0) = 4" in out
    assert _run(["plan", "near-sensorless-3", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["worst_case_bound"] == 4.0 and d["start"]["expected_steps_worst"] == 4.0
    assert d["table"][0]["action"] in {"rotate", "merge", "finish"}


def test_guess_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "three-state", "--strategy", "guess"]) == 0
    out = capsys.readouterr().out
    assert "guessing bound M*k = 2*1 = 2" in out
    assert "no guaranteed" not in out


def test_none_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "three-state"]) == 0
    out = capsys.readouterr().out
    assert "no guaranteed strategy exists" in out and "{s1,s2}" in out


def test_bad_task() -> None:
    with pytest.raises(ParameterError, match="near-sensorless-N"):
        plan_cmd.resolve_task("nonsense")


def test_dot_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "g.dot"
    assert _run(["plan", "near-sensorless-3", "--dot", str(out), "--json"]) == 0
    text = out.read_text()
    assert text.startswith('digraph "near-sensorless-n3 guaranteed"')
    assert 'm0 [label="{0,1,2}", style=bold];' in text and "not-goal / " in text
    json.loads(capsys.readouterr().out)
    out2 = tmp_path / "u.dot"
    assert _run(["plan", "three-state", "--strategy", "uniform", "--dot", str(out2)]) == 0
    assert 's0 -> s2 [label="A1 [0.5]"];' in out2.read_text()


def test_optimal_and_feedback_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "three-state-probabilistic", "--strategy", "optimal", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["start"]["expected_steps_worst"] == 1.0 and d["worst_case_bound"] == 1.0
    assert _run(["plan", "three-state", "--strategy", "feedback", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["planner_bound"] == 2.0
    assert d["start"]["expected_steps_worst"] == pytest.approx(2.0, abs=1e-9)


def test_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    fig = tmp_path / "c.png"
    assert _run(["compare", "three-state", "--figure", str(fig)]) == 0
    out, err = capsys.readouterr()
    assert "optimal (perfect information)" in out and "relaxation" in err
    assert fig.stat().st_size > 3000
    assert _run(["compare", "combination-lock-5", "--strategies", "guaranteed,uniform",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    rows = {r["strategy"]: r for r in d["strategies"]}
    assert rows["guaranteed"]["worst_case_bound"] == 5.0
    assert rows["uniform"]["expected_steps_worst"] == pytest.approx(62.0, rel=1e-9)  # 2^6 - 2
    # a bad option is one line on stderr and exit status 1 (ERROR), never a traceback
    assert _run(["compare", "three-state", "--strategies", "bogus"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--strategies: 'bogus'" in err


def test_multiguess_augmented_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "prime-clocks-4", "--strategy", "multiguess", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # at K0 the guess bound M k = 4 * 7 = 28 beats the guarantee's label 210 (= 2*3*5*7)
    k0 = d["augmented_table"][0]
    assert k0["entry"] == "guess" and k0["guaranteed_label"] == 210.0
    assert k0["guess_bound"] == 28.0
    assert d["start"]["expected_steps_worst"] <= d["planner_bound"] == 119.0  # 17 * 7
    assert _run(["plan", "prime-clocks-2", "--strategy", "multiguess"]) == 0
    out = capsys.readouterr().out
    assert "augmented table" in out and "guarantee" in out


def test_new_family_names(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "odometer-3", "--strategy", "guaranteed", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["task"] == "odometer-d3-b2" and d["worst_case_bound"] == 11.0  # 2 + 3 (2^2 - 1)
    assert _run(["plan", "subset-elimination-5", "--strategy", "guaranteed", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["worst_case_bound"] == 5.0


def test_belief_plan_json_and_text(capsys: pytest.CaptureFixture[str]) -> None:
    # keys in the dark, n = 4, k = 2, uniform prior on the 6 arrangements: the Bayes plan tries
    # keys without replacement, (n+1)/(k+1) = 5/3 expected tries; its worst start n-k+1 = 3
    assert _run(["plan", "keys-4-2", "--strategy", "belief", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["strategy"] == "belief" and d["exists"] is True
    assert d["belief"]["value"] == pytest.approx(5 / 3, abs=1e-9)
    assert d["belief"]["prior_expected"] == pytest.approx(5 / 3, abs=1e-9)
    assert d["start"]["expected_steps_worst"] == pytest.approx(3.0, abs=1e-9)
    assert d["table"][0]["action"] == "key1"
    assert _run(["plan", str(EXAMPLES / "three-state-noisy-sensor.toml"), "--strategy",
                 "belief"]) == 0
    out = capsys.readouterr().out
    assert "Bayes optimum over 2 beliefs" in out and "belief (posterior)" in out


def test_belief_plan_refuses_adversary_choices(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "three-state", "--strategy", "belief"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "adversary choices" in err[0] and "Traceback" not in err[0]


def test_cover_plan_and_exact_multiguess(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["plan", "prime-clocks-3", "--strategy", "cover", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    e = d["start"]["expected_steps_worst"]
    assert d["strategy"] == "cover" and e <= d["planner_bound"] and e < 19.3  # beats singletons
    assert d["guessing"]["cover"] == "lp-budget"
    # odometer d = 3: the exact improvement beats both the guaranteed plan (11) and plain
    # guessing (12.5), see tests/planning/test_multiguess_exact.py
    assert _run(["plan", "odometer-3", "--strategy", "multiguess"]) == 0
    out = capsys.readouterr().out
    assert "chosen by exact evaluation" in out
    assert _run(["plan", "odometer-3", "--strategy", "multiguess", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["start"]["expected_steps_worst"] < 11.0 - 1e-9


def test_weighted_random_action(capsys: pytest.CaptureFixture[str]) -> None:
    # A1 : A2 = 3 : 1 on figure 1.17: worst case 4 from s2, best 2 (tests/strategy/test_tabular.py)
    assert _run(["plan", "three-state", "--strategy", "uniform", "--weights", "A1=3,A2=1",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["start"]["expected_steps_worst"] == pytest.approx(4.0, abs=1e-9)
    assert d["start"]["expected_steps_best"] == pytest.approx(2.0, abs=1e-9)
    assert _run(["plan", "three-state", "--strategy", "uniform", "--weights", "A1"]) != 0
    assert "ACTION=WEIGHT" in capsys.readouterr().err
