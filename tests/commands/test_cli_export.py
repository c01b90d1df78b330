"""``jostle export``, in process: every option and format, exit codes, one-line errors.

The written files are read back by the small parsers below (independent of jostle's readers) and
solved by plain value iteration, against values derived by hand for thesis figure 1.17
(``three-state.toml``) under uniform random action: ``E = 1 + E/2 = 2`` robot steps against every
adversary, and ``P[T <= k] = 1 - 2**-k``.  The induced model of that task has 8 nodes: the 3
states, the 4 (state, action) pairs and the initial node at which the adversary picks the start
in ``{s1, s2}``; one robot step crosses 2 of them (state, then pair), so k robot steps are
``2k + 1`` transitions from the initial node.  Its choices: 1 at G (the stay), 1 at each of s1
and s2 (the coin), 1 at each deterministic pair, 2 at each set-valued pair and 2 at the initial
node: 11.
"""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path

import pytest

from jostle.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"
THREE = str(EXAMPLES / "three-state.toml")

#: node -> list of choices, each a list of (successor, probability)
Mdp = dict[int, list[list[tuple[int, Fraction]]]]


def _export(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    code = main(["export", *argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _parse_drn(text: str) -> tuple[Mdp, dict[int, set[str]], dict[int, Fraction]]:
    """States' choices, labels and state rewards of a DRN file (the subset jostle writes)."""
    mdp: Mdp = {}
    labels: dict[int, set[str]] = {}
    reward: dict[int, Fraction] = {}
    body = text.split("@model\n", 1)[1]
    s = -1
    for ln in body.splitlines():
        if m := re.fullmatch(r"state (\d+) \[([^\]]*)\]\s*(.*)", ln):
            s = int(m.group(1))
            mdp[s] = []
            reward[s] = Fraction(m.group(2))
            labels[s] = set(m.group(3).split())
        elif re.fullmatch(r"\taction \d+", ln):
            mdp[s].append([])
        elif m := re.fullmatch(r"\t\t(\d+) : (\S+)", ln):
            mdp[s][-1].append((int(m.group(1)), Fraction(m.group(2))))
        elif ln.strip():
            raise AssertionError(f"unexpected DRN line {ln!r}")
    return mdp, labels, reward


def _parse_prism(text: str) -> tuple[Mdp, int, dict[str, tuple[int, int]], tuple[int, int]]:
    """Commands, initial node, labels (as node ranges) and the reward range of a PRISM model."""
    init = int(re.search(r"s : \[0\.\.\d+\] init (\d+);", text).group(1))  # type: ignore[union-attr]
    mdp: Mdp = {}
    for m in re.finditer(r"\[\] s=(\d+) -> (.*);", text):
        succ = [(int(t), Fraction(p)) for p, t in re.findall(r"([\d/]+):\(s'=(\d+)\)", m.group(2))]
        mdp.setdefault(int(m.group(1)), []).append(succ)

    def rng(expr: str) -> tuple[int, int]:
        if m := re.fullmatch(r"s<(\d+)", expr):
            return (0, int(m.group(1)))
        m = re.fullmatch(r"\(?s>=(\d+) & s<(\d+)\)?", expr)
        assert m is not None, expr
        return (int(m.group(1)), int(m.group(2)))

    labels = {k: rng(v) for k, v in re.findall(r'label "(\w+)" = (.*);', text)}
    rew = re.search(r'rewards "steps"\n\s*(.*) : 1;\nendrewards', text)
    assert rew is not None
    return mdp, init, labels, rng(rew.group(1))


def _worst_steps(mdp: Mdp, goal: set[int], reward: dict[int, Fraction], n_iter: int = 400
                 ) -> dict[int, float]:
    """max over choices of the expected reward collected before the goal (value iteration)."""
    v = dict.fromkeys(mdp, 0.0)
    for _ in range(n_iter):
        v = {s: 0.0 if s in goal else float(reward[s]) + max(
            sum(float(p) * v[t] for t, p in ch) for ch in mdp[s]) for s in mdp}
    return v


def _p_within(mdp: Mdp, goal: set[int], m: int) -> dict[int, Fraction]:
    """min over choices of P[goal within m transitions] (exact backward recursion)."""
    f = {s: Fraction(int(s in goal)) for s in mdp}
    for _ in range(m):
        f = {s: Fraction(1) if s in goal else min(sum((p * f[t] for t, p in ch), Fraction(0))
                                                  for ch in mdp[s]) for s in mdp}
    return f


def test_drn(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "three.drn"
    code, stdout, err = _export(capsys, [THREE, "--to", "drn", "-o", str(out)])
    assert code == 0 and stdout == "" and err == f"wrote {out}\n"
    text = out.read_text(encoding="utf-8")
    assert "@type: MDP" in text and "@value_type: rational" in text
    assert re.search(r"@nr_states\n8\n", text) and re.search(r"@nr_choices\n11\n", text)
    mdp, labels, reward = _parse_drn(text)
    assert len(mdp) == 8 and sum(len(c) for c in mdp.values()) == 11
    for s, chs in mdp.items():
        for ch in chs:
            assert sum(p for _, p in ch) == 1, (s, ch)
    goal = {s for s, lab in labels.items() if "goal" in lab}
    (init,) = (s for s, lab in labels.items() if "init" in lab)
    assert len(goal) == 1 and len([s for s, lab in labels.items() if "start" in lab]) == 2
    # the "steps" reward counts robot steps: 2 from the initial node against the worst adversary
    v = _worst_steps(mdp, goal, reward)
    assert v[init] == pytest.approx(2.0, abs=1e-9)
    # within k robot steps (2k + 1 transitions): 1 - 2**-k against every adversary
    for k in range(5):
        assert _p_within(mdp, goal, 2 * k + 1)[init] == 1 - Fraction(1, 2 ** k)
    side = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
    assert side["task"] == "three-state" and side["strategy"] == "uniform"


def test_prism_and_steps(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "three.prism"
    for k in (3, 0):
        code, _, err = _export(capsys, [THREE, "--to", "prism", "-o", str(out),
                                        "--steps", str(k)])
        assert code == 0 and err == f"wrote {out}\n"
        props = out.with_suffix(".props").read_text(encoding="utf-8")
        assert f'Pmin=? [ F<={2 * k + 1} "goal" ];' in props
        assert 'R{"steps"}max=? [ F "goal" ];' in props and 'Pmin=? [ F "goal" ];' in props
        side = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
        assert side["export"] == "prism" and side["k"] == k and side["bound"] == 2 * k + 1
    text = out.read_text(encoding="utf-8")
    assert "\nmdp\n" in text
    mdp, init, labels, (r0, r1) = _parse_prism(text)
    assert len(mdp) == 8 and sum(len(c) for c in mdp.values()) == 11
    goal = set(range(*labels["goal"]))
    reward = {s: Fraction(int(r0 <= s < r1)) for s in mdp}
    assert _worst_steps(mdp, goal, reward)[init] == pytest.approx(2.0, abs=1e-9)
    assert _p_within(mdp, goal, 7)[init] == Fraction(7, 8)  # the F<=7 property of --steps 3
    # the default --steps is 10
    code, _, _ = _export(capsys, [THREE, "--to", "prism", "-o", str(out)])
    assert code == 0 and 'Pmin=? [ F<=21 "goal" ];' in out.with_suffix(".props").read_text()


def test_dot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "three.dot"
    code, _, err = _export(capsys, [THREE, "--to", "dot", "-o", str(out)])
    assert code == 0 and err == f"wrote {out}\n"
    text = out.read_text(encoding="utf-8")
    assert text.startswith('digraph "three-state" {') and text.rstrip().endswith("}")
    assert 'label="three-state under uniform"' in text
    states = dict(re.findall(r'^  (s\d+) \[label="([^"]+)"', text, flags=re.M))
    assert sorted(states.values()) == ["G", "s1", "s2"]
    assert len(re.findall(r'shape=doublecircle', text)) == 1  # the goal
    pairs = re.findall(r'p\d+ \[label="(s\d), (A\d)", shape=box\]', text)
    assert sorted(pairs) == [("s1", "A1"), ("s1", "A2"), ("s2", "A1"), ("s2", "A2")]
    # the adversary's choices: two at each of the two set-valued pairs
    assert len(re.findall(r"shape=diamond", text)) == 4
    # the robot's coin: weight 1/2 from each non-goal state to each of its two pairs
    assert len(re.findall(r's\d -> p\d \[label="0\.5", color=blue\]', text)) == 4


def test_strategy_option(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "a1.drn"
    code, _, _ = _export(capsys, [THREE, "--strategy", "always-A1", "--to", "drn", "-o", str(out)])
    assert code == 0
    mdp, labels, reward = _parse_drn(out.read_text(encoding="utf-8"))
    goal = {s for s, lab in labels.items() if "goal" in lab}
    (init,) = (s for s, lab in labels.items() if "init" in lab)
    # always A1: the adversary keeps s2 in s2 forever; the worst-case reach probability is 0
    assert all(_p_within(mdp, goal, m)[init] == 0 for m in (1, 5, 20))
    assert _worst_steps(mdp, goal, reward, n_iter=50)[init] >= 49  # grows without bound
    sfile = tmp_path / "direct.toml"
    sfile.write_text('information = "state"\ns1 = "A1"\ns2 = "A2"\n', encoding="utf-8")
    code, _, _ = _export(capsys, [THREE, "--strategy", str(sfile), "--to", "drn", "-o", str(out)])
    assert code == 0
    mdp, labels, reward = _parse_drn(out.read_text(encoding="utf-8"))
    goal = {s for s, lab in labels.items() if "goal" in lab}
    (init,) = (s for s, lab in labels.items() if "init" in lab)
    assert _worst_steps(mdp, goal, reward)[init] == pytest.approx(1.0, abs=1e-12)


def test_output_is_replaced_atomically(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "three.dot"
    out.write_text("old", encoding="utf-8")
    assert _export(capsys, [THREE, "--to", "dot", "--output", str(out)])[0] == 0
    assert out.read_text(encoding="utf-8").startswith("digraph")
    assert [p.name for p in tmp_path.iterdir()] == ["three.dot"]  # no temporary left, no sidecar


@pytest.mark.parametrize(("argv", "status", "needle"), [
    ([THREE, "--to", "drn"], 2, "-o/--output"),
    ([THREE, "-o", "x.drn"], 2, "--to"),
    ([THREE, "--to", "xml", "-o", "x.xml"], 2, "'xml'"),
    (["no-such-task.toml", "--to", "drn", "-o", "x.drn"], 1, "no-such-task.toml"),
    ([THREE, "--to", "prism", "-o", "x.prism", "--steps", "-1"], 1, "--steps"),
    ([THREE, "--strategy", "nosuch", "--to", "dot", "-o", "x.dot"], 1, "'nosuch'"),
    ([], 2, "TASK"),
])
def test_errors_are_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                             monkeypatch: pytest.MonkeyPatch, argv: list[str], status: int,
                             needle: str) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = _export(capsys, argv)
    assert code == status
    assert out == "" and err.count("\n") == 1 and needle in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written on an error


def test_help_lists_every_option(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", "--help"]) == 0
    out = capsys.readouterr().out
    for opt in ("--strategy", "--to", "-o FILE, --output FILE", "--steps", "prism,drn,dot"):
        assert opt in out
