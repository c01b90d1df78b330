"""Readers of Storm's DRN and PRISM's explicit files (issue 11).

Golden values are derived by hand in the fixture headers (``tests/data/models``) and checked again
with jostle's exact engine where the file carries exact numbers; the Storm cross-check (marked
``storm``) loads stormpy's own DRN export of a PRISM model and compares with Storm's exact values.
"""

from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from jostle.analysis import expected_steps, reach_probability
from jostle.errors import ModelValidationError, ParameterError
from jostle.induced import induce
from jostle.io import load_model, read_drn, read_prism
from jostle.io.explicit import ExplicitModel
from jostle.planning.optimal import plan_min_expected
from jostle.strategy import uniform

DATA = Path(__file__).resolve().parents[1] / "data" / "models"
INF = float("inf")


def _induced(m: ExplicitModel):  # type: ignore[no-untyped-def]
    return induce(m.task, uniform(m.task))


# ------------------------------------------------------------------------------------------------
# the hand-written MDP: nondeterminism, rewards, labels, a dead end
@pytest.mark.parametrize("path", [DATA / "small.drn", DATA / "small.tra"])
def test_small_structure(path: Path) -> None:
    m = load_model(path, goal="goal")
    assert (m.model_type, m.n_states, m.n_choices, m.n_transitions) == ("MDP", 5, 7, 12)
    t = m.task
    assert t.goal.tolist() == [False, False, False, True, False]
    assert t.start.tolist() == [True, False, False, False, False]
    assert bool(t.model.implicit_stay[4])  # the dead end
    assert m.labels["a trap?"].tolist() == [False, False, True, False, False]
    assert m.labels["deadlock"].tolist() == [False, False, False, False, True]
    assert m.state_rewards["cost"].tolist() == [1, 2, 0, 0, 0]
    assert m.choice_rewards["cost"].tolist() == [0, 3, 1, 0, 0, 0, 0]
    assert m.choice_labels == ("a", "b", "a", "b", "a", "b", "c")
    assert m.choice_state.tolist() == [0, 0, 1, 1, 2, 2, 3]
    # every choice sits in the row the mapping says, with the file's distribution
    for c, (s, r) in enumerate(zip(m.choice_state.tolist(), m.choice_row.tolist())):
        succ, _ = t.model.row_entries(int(r))
        assert int(t.model.pair_state[t.model.row_pair[r]]) == s
        assert len(succ) == 2 or c in (4, 6)


def test_small_drn_and_prism_agree() -> None:
    a = read_drn(DATA / "small.drn", goal="goal").task.model
    b = read_prism(DATA / "small.tra", goal="goal").task.model
    for k in ("state_ptr", "pair_action", "pair_ptr", "row_ptr", "succ", "prob"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert read_prism(DATA / "small.tra", goal="goal").task.state_names[:2] == ("(0)", "(1)")


@pytest.mark.parametrize("path", [DATA / "small.drn", DATA / "small.tra"])
def test_small_golden_values(path: Path) -> None:
    m = load_model(path, goal="goal")
    ind = _induced(m)
    # Pmin: the adversary loops 0 -a-> {1, 2}, 1 -b-> 1/5, 2 -b-> back to 0: x0 = 1/10 + x0/2
    pmin = reach_probability(ind)
    gold = np.array([0.2, 0.2, 0.2, 1.0, 0.0])
    # to the certified gap (1e-9: the engine may return the midpoint of its bracket)
    np.testing.assert_allclose(pmin.values, gold, rtol=0, atol=1e-9)
    assert ((pmin.lower <= gold) & (gold <= pmin.upper)).all()
    # Rmin (unit steps): y2 = 1, y1 = 1 + y0/2, y0 = 1 + y1/4 -> y0 = 10/7, y1 = 12/7
    rmin = expected_steps(ind, adversary="best")
    np.testing.assert_allclose(rmin.values[:4], [10 / 7, 12 / 7, 1.0, 0.0], rtol=1e-12)
    assert rmin.values[4] == INF
    # Rmax: Pmin < 1 at 0, 1, 2, so infinite there
    rmax = expected_steps(ind, adversary="worst")
    assert rmax.values.tolist() == [INF, INF, INF, 0.0, INF]
    # the same choices as robot actions: the optimal planner is Rmin
    act = load_model(path, goal="goal", choices="actions")
    assert act.task.action_names == ("a", "b", "c")
    opt = plan_min_expected(act.task)
    np.testing.assert_allclose(opt.values[:4], [10 / 7, 12 / 7, 1.0, 0.0], rtol=1e-9)
    assert opt.values[4] == INF


def test_unit_rewards() -> None:
    m = read_drn(DATA / "small.drn", goal="goal")
    assert m.reward_names == ("steps", "cost")
    assert m.is_unit_reward("steps") and not m.is_unit_reward("cost")
    with pytest.raises(ModelValidationError, match=re.escape("reward structure 'x' not in")):
        m.is_unit_reward("x")


def test_rational_drn_exact() -> None:
    m = read_drn(DATA / "chain.drn", goal="goal")
    assert m.value_type == "rational" and m.task.prob_exact is not None
    ind = _induced(m)
    assert reach_probability(ind).values.tolist() == [1.0, 1.0, 1.0]
    worst = expected_steps(ind, adversary="worst", exact=True)
    best = expected_steps(ind, adversary="best", exact=True)
    assert worst.exact is not None and best.exact is not None
    assert list(worst.exact) == [Fraction(9, 2), Fraction(5, 2), Fraction(0)]
    assert list(best.exact) == [Fraction(2), Fraction(1), Fraction(0)]


def test_dtmc_drn() -> None:
    m = read_drn(DATA / "coin.drn", goal=["done"])
    assert m.model_type == "DTMC" and m.n_choices == 3
    es = expected_steps(_induced(m), adversary="worst")
    np.testing.assert_allclose(es.values, [3.0, 1.0, 0.0], rtol=1e-12)
    assert m.is_unit_reward("steps")


def test_goal_union_and_choice_mapping() -> None:
    m = read_drn(DATA / "small.drn", goal=["goal", "a trap?"])
    assert m.task.goal.tolist() == [False, False, True, True, False]
    assert m.goal_labels == ("goal", "a trap?")
    with pytest.raises(ParameterError, match=re.escape("choices='x': expected one of")):
        read_drn(DATA / "small.drn", goal="goal", choices="x")


def test_repeated_labels_become_distinct_actions(tmp_path: Path) -> None:
    p = tmp_path / "dup.drn"
    p.write_text("@type: MDP\n@nr_states\n2\n@nr_choices\n3\n@model\nstate 0 init\n"
                 "\taction a\n\t\t1 : 1\n\taction a\n\t\t0 : 0.5\n\t\t1 : 0.5\n"
                 "state 1 goal\n\taction b\n\t\t1 : 1\n")
    m = read_drn(p, goal="goal", choices="actions")
    assert m.task.action_names == ("a#0", "a#1", "b")
    opt = plan_min_expected(m.task)
    assert opt.values.tolist() == [1.0, 0.0]


def test_unsorted_and_chunked_drn(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Chunk boundaries anywhere (tiny chunks) and unsorted targets give the same model."""
    import jostle.io.drn as ex

    ref = read_drn(DATA / "small.drn", goal="goal").task.model
    text = (DATA / "small.drn").read_text().replace("\t\t1 : 0.5\n\t\t2 : 0.5",
                                                    "\t\t2 : 0.5\n\t\t1 : 0.5")
    p = tmp_path / "m.drn"
    p.write_text(text)
    for size in (7, 64, 1 << 20):
        monkeypatch.setattr(ex, "_CHUNK", size)
        m = read_drn(p, goal="goal")
        for k in ("state_ptr", "pair_ptr", "row_ptr", "succ", "prob"):
            assert np.array_equal(getattr(m.task.model, k), getattr(ref, k)), (size, k)
        assert m.state_rewards["cost"].tolist() == [1, 2, 0, 0, 0]
        assert m.labels["a trap?"].tolist() == [False, False, True, False, False]


# ------------------------------------------------------------------------------------------------
# malformed files: one-line errors naming the line and what was expected
_HEAD = "@type: MDP\n@nr_states\n2\n@nr_choices\n1\n@model\n"
_OK_BODY = "state 0 init\n\taction a\n\t\t1 : 1\nstate 1 goal\n"

BAD_DRN = [
    ("@nr_states\n2\n@model\n" + _OK_BODY, ":3: '@model' before '@type'"),
    ("@type: CTMC\n", ":1: @type: CTMC; expected DTMC or MDP"),
    (_HEAD + "state 0 init\n\t\t1 : 1\nstate 1 goal\n",
     ":8: transition before any 'action' line"),
    (_HEAD + "state 0 init\n\taction a\n\t\t1 : x\nstate 1 goal\n",
     ":9: probability 'x'; expected a number"),
    (_HEAD + "state 0 init\n\taction a\n\t\t1 : 1\nstate 2 goal\n",
     ":10: state id '2'; expected 1"),
    (_HEAD + "state 0 init\n\taction a\n\t\t5 : 1\nstate 1 goal\n",
     ":9: target 5; expected a state id in 0..1"),
    (_HEAD + "state 0 init\n\taction a\n\t\t1 : 0.5\nstate 1 goal\n",
     ":8: choice of state 0 has probabilities summing to 0.5"),
    (_HEAD + "state 0 init\n\taction a\n\t\t1 : 0.5\n\t\t1 : 0.5\nstate 1 goal\n",
     ":8: state 0: target 1 listed twice"),
    (_HEAD + "state 0 init\n\taction a\n\t\t1 : 1\n", "1 states; expected @nr_states=2"),
    (_HEAD + "state 0 init\n\taction a\n\t\t1 : 1\n\taction b\n\t\t1 : 1\nstate 1 goal\n",
     "2 choices; expected @nr_choices=1"),
    (_HEAD + "state 0 init\n\taction a\n\tfoo\nstate 1 goal\n",
     ":9: 'foo'; expected 'TARGET : PROBABILITY'"),
    ("@type: MDP\n@nr_states\nmany\n", ":3: @nr_states is 'many'; expected a non-negative"),
    ("@type: MDP\n@parameters\np q\n", ":3: parameters 'p q'; expected a non-parametric"),
    ("@type: MDP\n", "file ends before '@model'"),
]


@pytest.mark.parametrize(("text", "message"), BAD_DRN)
def test_malformed_drn(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "bad.drn"
    p.write_text(text)
    with pytest.raises(ModelValidationError, match=re.escape(message)) as e:
        read_drn(p, goal="goal")
    assert "\n" not in str(e.value)


def test_goal_and_init_errors(tmp_path: Path) -> None:
    with pytest.raises(ModelValidationError,
                       match=re.escape("goal label 'nope' not in the file; expected one of")):
        read_drn(DATA / "small.drn", goal="nope")
    p = tmp_path / "noinit.drn"
    p.write_text(_HEAD + "state 0\n\taction a\n\t\t1 : 1\nstate 1 goal\n")
    with pytest.raises(ModelValidationError, match=re.escape("no state labelled 'init'")):
        read_drn(p, goal="goal")
    with pytest.raises(ModelValidationError, match=re.escape("expected a name ending in .drn")):
        load_model(tmp_path / "m.txt", goal="goal")


def _prism(tmp_path: Path, tra: str, lab: str | None = '0="init" 1="goal"\n0: 0\n1: 1\n') -> Path:
    p = tmp_path / "m.tra"
    p.write_text(tra)
    if lab is not None:
        (tmp_path / "m.lab").write_text(lab)
    return p


BAD_PRISM = [
    ("two states\n", ":1: header 'two states'; expected 'STATES TRANSITIONS'"),
    ("2 1 1\n0 0 1\n", ":2: 3 fields; expected 4 (or one more: an action label)"),
    ("2 1 1\n0 0 1 x\n", ":2: '0 0 1 x'; expected 4 numbers"),
    ("2 1 1\n0 1 1 1\n", "state 0 has choice 1 but not choice 0"),
    ("2 1 2\n0 0 1 1\n", "header declares 2 transitions; the file has 1"),
    ("2 1 1\n0 0 7 1\n", ":2: target 7; expected an integer in 0..1"),
]


@pytest.mark.parametrize(("tra", "message"), BAD_PRISM)
def test_malformed_prism(tmp_path: Path, tra: str, message: str) -> None:
    with pytest.raises(ModelValidationError, match=re.escape(message)):
        read_prism(_prism(tmp_path, tra), goal="goal")


def test_prism_label_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ModelValidationError, match=re.escape("m.lab: missing; expected the label")):
        read_prism(_prism(tmp_path, "2 1 1\n0 0 1 1\n", lab=None), goal="goal")
    with pytest.raises(ModelValidationError, match=re.escape("m.lab:2: label index '7'")):
        read_prism(_prism(tmp_path, "2 1 1\n0 0 1 1\n", lab='0="init" 1="goal"\n0: 7\n'),
                   goal="goal")


def test_prism_dtmc_and_storm_variant(tmp_path: Path) -> None:
    m = read_prism(_prism(tmp_path, "3 4\n0 0 0.5\n0 1 0.5\n1 2 1\n2 2 1\n",
                          '0="init" 1="goal"\n0: 0\n2: 1\n'), goal="goal")
    assert m.model_type == "DTMC"
    np.testing.assert_allclose(expected_steps(_induced(m)).values, [3.0, 1.0, 0.0], rtol=1e-12)
    (tmp_path / "m.tra").write_text("dtmc\n0 0 0.5\n0 1 0.5\n1 2 1\n2 2 1\n")
    (tmp_path / "m.lab").write_text("#DECLARATION\ninit goal\n#END\n0 init\n2 goal\n")
    m2 = read_prism(tmp_path / "m.tra", goal="goal")
    assert m2.task.model.equals(m.task.model)


# ------------------------------------------------------------------------------------------------
# a larger synthetic model: the vectorised paths against a direct construction
def _random_drn(path: Path, n: int, rng: np.random.Generator) -> tuple[list, list]:
    rows, states = [], []
    lines = ["@type: MDP", "@value_type: double", "@parameters", "", "@reward_models", "unit",
             "@nr_states", str(n), "@nr_choices", "0", "@model"]
    n_ch = 0
    for s in range(n):
        lines.append(f"state {s} [1]" + (" init" if s == 0 else "") + (" goal" if s == n - 1
                                                                           else ""))
        for _ in range(int(rng.integers(1, 4))):
            k = int(rng.integers(1, 4))
            tg = np.sort(rng.choice(n, size=k, replace=False))
            w = rng.random(k) + 0.1
            w = w / w.sum()
            lines.append(f"\taction {n_ch % 5} [0]")
            lines.extend(f"\t\t{int(t)} : {float(x)!r}" for t, x in zip(tg, w))
            rows.append((tg, w))
            states.append(s)
            n_ch += 1
    lines[9] = str(n_ch)
    path.write_text("\n".join(lines) + "\n")
    return rows, states


def test_random_model_roundtrip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import jostle.io.drn as ex

    rng = np.random.default_rng(11)
    rows, states = _random_drn(tmp_path / "r.drn", 400, rng)
    monkeypatch.setattr(ex, "_CHUNK", 4096)  # many chunks
    m = read_drn(tmp_path / "r.drn", goal="goal")
    assert m.n_choices == len(rows)
    for c, (tg, w) in enumerate(rows):
        succ, prob = m.task.model.row_entries(int(m.choice_row[c]))
        assert succ.tolist() == tg.tolist()
        np.testing.assert_allclose(prob, w, rtol=1e-15)
    assert m.choice_state.tolist() == states
    assert m.is_unit_reward("unit")


# ------------------------------------------------------------------------------------------------
# Storm's own DRN export of a PRISM model, against Storm's exact values
PRISM_MDP = """mdp
module m
  s : [0..5] init 0;
  [a] s=0 -> 0.3:(s'=1) + 0.7:(s'=2);
  [b] s=0 -> 0.5:(s'=0) + 0.5:(s'=5);
  [a] s=1 -> 0.9:(s'=4) + 0.1:(s'=0);
  [b] s=1 -> 1:(s'=3);
  [a] s=2 -> 0.4:(s'=5) + 0.6:(s'=4);
  [c] s=2 -> 1/3:(s'=2) + 2/3:(s'=5);
  [] s=3 -> 1:(s'=3);
  [] s=4 -> 1:(s'=4);
  [a] s=5 -> 1/7:(s'=4) + 6/7:(s'=2);
endmodule
label "goal" = s=4;
rewards "unit" true : 1; endrewards
"""


@pytest.mark.storm
def test_storm_drn_export_matches_storm(tmp_path: Path) -> None:
    stormpy = pytest.importorskip("stormpy")
    from stormpy import io as storm_io
    from stormpy.developer import DirectEncodingExporterOptions

    (tmp_path / "m.prism").write_text(PRISM_MDP)
    prog = stormpy.parse_prism_program(str(tmp_path / "m.prism"))
    fm = stormpy.build_model(prog)
    opts = DirectEncodingExporterOptions()
    opts.output_precision = 17
    storm_io.export_to_drn(fm, str(tmp_path / "m.drn"), options=opts)
    xm = stormpy.build_model[stormpy.Rational](prog)
    env = stormpy.environments.exact()

    def storm(prop: str) -> np.ndarray:
        res = stormpy.model_checking(xm, stormpy.parse_properties(prop)[0], environment=env)
        return np.array([float(Fraction(str(v))) if str(v) not in ("inf", "infinity")
                         else INF for v in res.get_value_vector()])

    m = read_drn(tmp_path / "m.drn", goal="goal")
    ind = _induced(m)
    assert m.is_unit_reward("unit")
    cases = [('Pmin=? [F "goal"]', reach_probability(ind).values),
             ('R{"unit"}max=? [F "goal"]', expected_steps(ind, adversary="worst").values),
             ('R{"unit"}min=? [F "goal"]', expected_steps(ind, adversary="best").values),
             ('R{"unit"}min=? [F "goal"]',
              plan_min_expected(read_drn(tmp_path / "m.drn", goal="goal",
                                         choices="actions").task).values)]
    for prop, mine in cases:
        ref = storm(prop)
        assert np.array_equal(np.isinf(ref), np.isinf(mine)), prop
        fin = np.isfinite(ref)
        assert fin.sum() >= 3, prop  # a non-trivial comparison
        np.testing.assert_allclose(mine[fin], ref[fin], rtol=1e-9, atol=1e-12, err_msg=prop)
