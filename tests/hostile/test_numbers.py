"""Strict number grammar, exact sums and linear duplicate checks (issue 12, items 1 and 5)."""

from __future__ import annotations

import re
import time
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jostle.tasks
from jostle._validate import MAX_EXPONENT, parse_number_text, shorten
from jostle.errors import ModelValidationError, ParameterError, TaskFileError
from jostle.io.convert import parse_probability, task_from_dict
from jostle.io.files import load_strategy
from jostle.strategy.tabular import weighted

HUGE = "1e0000000000009999999999"  # the exponent hides behind leading zeros


@pytest.mark.parametrize(("text", "value"), [
    ("1/3", Fraction(1, 3)), (" 2/4 ", Fraction(1, 2)), ("0.25", Fraction(1, 4)),
    (".5", Fraction(1, 2)), ("3.", Fraction(3)), ("1e-3", Fraction(1, 1000)),
    ("-0.5", Fraction(-1, 2)), ("+7", Fraction(7)), ("1e-0000000003", Fraction(1, 1000)),
    (f"1e{MAX_EXPONENT}", Fraction(10) ** MAX_EXPONENT),
])
def test_grammar_accepts(text: str, value: Fraction) -> None:
    assert parse_number_text(text, "w") == value


@pytest.mark.parametrize(("text", "message"), [
    (HUGE, "out of range (exponent beyond ±400)"),
    (f"1e{MAX_EXPONENT + 1}", "out of range"),
    ("1e-99999", "out of range"),
    ("3_0/10_0", "malformed number '3_0/10_0'"),
    ("1_000", "malformed number"),
    ("\u0663/\u0661\u0660", "malformed number"),  # Arabic-Indic ٣/١٠
    ("\uff13", "malformed number"),  # full-width 3
    ("nan", "malformed number"), ("inf", "malformed number"), ("0x10", "malformed number"),
    ("", "malformed number"), ("1/0", "(division by zero)"), ("1.5/2", "malformed number"),
    ("1" * 101, "longer than 100 characters"),
])
def test_grammar_rejects(text: str, message: str) -> None:
    with pytest.raises(ModelValidationError, match=re.escape(message)):
        parse_number_text(text, "w")


@settings(max_examples=300, deadline=200)
@given(st.text(alphabet=st.sampled_from("0123456789eE+-./_ \u0663\uff13nai"), max_size=40))
def test_grammar_fuzz_is_fast_and_typed(text: str) -> None:
    # any text: a Fraction or one ModelValidationError, each in well under the deadline
    try:
        val = parse_number_text(text, "w")
    except ModelValidationError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(val, Fraction)
        assert val == 0 or abs(val.numerator).bit_length() < 1400


def test_huge_exponent_everywhere_fails_fast() -> None:
    task = jostle.tasks.three_state()
    t0 = time.perf_counter()
    with pytest.raises(TaskFileError, match="out of range"):
        parse_probability(HUGE, "task")
    with pytest.raises(ParameterError, match="out of range"):
        weighted(task, {"A1": HUGE, "A2": 1})
    with pytest.raises(TaskFileError, match="out of range"):
        task_from_dict(_coin(HUGE, "1/2"))
    assert time.perf_counter() - t0 < 2.0


def _coin(p: object, q: object) -> dict[str, object]:
    return {"format": "jostle-task/1", "name": "coin", "states": ["a", "G"], "goal": ["G"],
            "actions": {"flip": {"a": {"G": p, "a": q}}}}


def test_strategy_file_huge_exponent(tmp_path: Path) -> None:
    task = jostle.tasks.three_state()
    f = tmp_path / "s.toml"
    f.write_text(f's1 = {{ A1 = "{HUGE}", A2 = "0" }}\n')
    t0 = time.perf_counter()
    with pytest.raises(ModelValidationError, match="out of range"):
        load_strategy(task, str(f))
    assert time.perf_counter() - t0 < 2.0


def test_fractions_must_sum_to_exactly_one() -> None:
    # 7/10 + 2999999999/10000000000 is within 1e-9 of 1, but fractions are exact
    with pytest.raises(TaskFileError, match=re.escape("expected 1 exactly")):
        task_from_dict(_coin("7/10", "2999999999/10000000000"))
    assert task_from_dict(_coin("7/10", "3/10")).n_states == 2
    # decimals get the documented 1e-9 (then renormalised) ...
    t = task_from_dict(_coin(0.7, 0.2999999999))
    assert t.prob_exact is not None and sum(t.prob_exact[:2]) == 1
    # ... but not more
    with pytest.raises(TaskFileError, match=re.escape("within 1e-9 (decimals)")):
        task_from_dict(_coin(0.7, 0.29999999))


def test_strategy_fractions_exact() -> None:
    from jostle.strategy.tabular import strategy_from_table

    task = jostle.tasks.three_state()
    with pytest.raises(ModelValidationError, match="weights sum to"):
        strategy_from_table(task, "s", "state",
                            {"s1": {"A1": "7/10", "A2": "2999999999/10000000000"}})
    s = strategy_from_table(task, "s", "state", {"s1": {"A1": 0.7, "A2": 0.2999999999}})
    assert s.table_exact is not None and s.table_exact[(0, 0)] + s.table_exact[(0, 1)] == 1


@pytest.mark.parametrize("bad", ["3_0/10_0", "\u0663/\u0661\u0660"])
def test_underscores_and_other_digits_rejected_in_task_files(bad: str) -> None:
    with pytest.raises(TaskFileError, match="malformed fraction"):
        task_from_dict(_coin(bad, "7/10"))


def test_duplicate_detection_is_linear() -> None:
    # 2*10^5 names and a duplicate at the end: list.count made this quadratic (minutes)
    names = [f"x{i}" for i in range(200_000)] + ["x0"]
    d = {"format": "jostle-task/1", "name": "dup", "states": ["a", "G"], "goal": ["G"],
         "actions": {"go": {"a": names}}}
    t0 = time.perf_counter()
    with pytest.raises(TaskFileError, match="outcome set lists 'x0' twice"):
        task_from_dict(d)
    assert time.perf_counter() - t0 < 5.0


def test_long_values_are_shortened_in_messages() -> None:
    big = "y" * 1_000_000
    with pytest.raises(TaskFileError) as info:
        task_from_dict(_coin(0.5, 0.5) | {"goal": [big]})
    msg = str(info.value)
    assert len(msg) < 600 and "… (1000002 chars)" in msg
    assert shorten("abc") == "'abc'"
