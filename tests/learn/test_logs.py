"""Reading step logs: vectorised CSV parsing against a plain count, JSON Lines, discretiser."""

from __future__ import annotations

import collections
import json
import re
from pathlib import Path

import numpy as np
import pytest
from tests.learn import _logs

from jostle.errors import ModelValidationError
from jostle.learn import Discretiser, count_transitions


def _as_dict(c) -> dict[tuple[str, str, str], int]:
    return {(c.states[s], c.actions[a], c.states[t]): int(n)
            for s, a, t, n in zip(c.state, c.action, c.next_state, c.count, strict=True)}


def test_csv_counts_match_plain_python(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    cols = _logs.simulate(500, rng=rng)
    p = _logs.write_csv(tmp_path / "log.csv", cols, shuffle=rng)
    c = count_transitions(p)
    ep, st, s, t = cols
    want = collections.Counter((_logs.NAMES[x], "move", _logs.NAMES[y]) for x, y in zip(s, t, strict=True))
    assert _as_dict(c) == dict(want)
    assert c.n_steps == len(ep) and c.n_episodes == 500
    first = s[st == 0]
    assert c.start_count[c.states.index("a")] == int((first == 0).sum())
    assert c.start_count[c.states.index("b")] == int((first == 1).sum())


def test_csv_blocks_empty_lines_crlf_and_quotes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import jostle.learn.logs as logs
    monkeypatch.setattr(logs, "_BLOCK", 64)  # many blocks, cut inside lines
    text = ("episode,step,state,action,next_state\r\n"
            "1,0,long-state-name,push,G\r\n\r\n"
            "1,1,s,push,long-state-name\r\n"
            "2,3,s,\"push\",G\r\n"
            "2,2,long-state-name,push,s\r\n")
    p = tmp_path / "x.csv"
    p.write_text(text, newline="")
    c = count_transitions(p)
    assert _as_dict(c) == {("long-state-name", "push", "G"): 1, ("s", "push", "long-state-name"): 1,
                           ("s", "push", "G"): 1, ("long-state-name", "push", "s"): 1}
    # episode 1 starts at step 0 in long-state-name; episode 2 at step 2 in long-state-name
    assert c.start_count[c.states.index("long-state-name")] == 2


def test_jsonl_equals_csv(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    cols = _logs.simulate(200, rng=rng)
    pc = _logs.write_csv(tmp_path / "log.csv", cols)
    ep, st, s, t = cols
    pj = tmp_path / "log.jsonl"
    pj.write_text("\n".join(json.dumps({"episode": int(e), "step": int(k), "state": _logs.NAMES[x],
                                        "action": "move", "next_state": _logs.NAMES[y]})
                            for e, k, x, y in zip(ep, st, s, t, strict=True)) + "\n")
    a, b = count_transitions(pc), count_transitions(pj)
    assert _as_dict(a) == _as_dict(b)
    assert dict(zip(a.states, a.start_count.tolist(), strict=True)) == dict(
        zip(b.states, b.start_count.tolist(), strict=True))


def test_discretiser(tmp_path: Path) -> None:
    p = tmp_path / "c.csv"
    p.write_text("episode,step,action,r,next_r\n0,0,go,2.5,1.5\n0,1,go,1.5,0.2\n")
    c = count_transitions(p, discretiser=Discretiser({"r": [1.0, 2.0]}))
    assert _as_dict(c) == {("r2", "go", "r1"): 1, ("r1", "go", "r0"): 1}
    assert Discretiser.parse(["r=1,2"]).bins == {"r": (1.0, 2.0)}
    with pytest.raises(ModelValidationError, match=re.escape("bin edges of feature 'r' must increase")):
        Discretiser({"r": [2.0, 1.0]})


@pytest.mark.parametrize(("text", "msg"), [
    ("episode,step,state,action\n1,0,a,b\n", "header lacks column(s) next_state"),
    ("episode,step,state,action,next_state\n1,x,a,go,G\n", "column 'step' must hold non-negative integers"),
    ("episode,step,state,action,next_state\n1,0,a,go\n", "every row needs 5 comma-separated fields"),
    ("episode,step,state,action,next_state\n", "the log has no step"),
])
def test_bad_logs_raise_one_line(tmp_path: Path, text: str, msg: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ModelValidationError, match=re.escape(msg)):
        count_transitions(p)
