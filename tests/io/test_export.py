"""Structural tests of the PRISM, DRN and DOT exports (no Storm needed; see tests/interop).

The PRISM and DRN texts are parsed back here (lightly: one module, one variable, commands
``[] s=i -> p:(s'=t) + ...;``) into an explicit MDP; a small value iteration and a bounded
backward induction on that MDP, written here, are compared with jostle's analyses, so the encoding
(p, rewards, labels, the initial choice node) is checked semantically as well as syntactically.
"""

from __future__ import annotations

import json
import os
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import jostle.io.export as export_mod
import jostle.io.export._layout as layout_mod
import jostle.io.export.prism as prism_mod
import jostle.tasks
from catalogue import cases, induced
from jostle.analysis.expected import expected_steps, reach_probability
from jostle.errors import ParameterError
from jostle.induced import InducedModel, induce
from jostle.io.convert import task_from_dict
from jostle.io.export import (
    DOT_LIMIT,
    to_dot,
    to_drn,
    to_prism,
    write_dot,
    write_drn,
    write_prism,
)
from jostle.strategy import uniform

Choice = dict[int, Fraction]
MDP = dict[int, list[Choice]]

_CMD = re.compile(r"^\s*\[\] s=(\d+) -> (.*);$")
_UPD = re.compile(r"^(\S+):\(s'=(\d+)\)$")


def parse_prism(text: str) -> tuple[MDP, int, int, dict[str, str], str]:
    """(choices per node, n_nodes, init, labels, reward expression) of our PRISM text."""
    assert text.count("\nmdp\n") == 1 and text.count("module ") == 1
    m = re.search(r"s : \[0\.\.(\d+)\] init (\d+);", text)
    assert m, "one variable s over all nodes"
    n_nodes, init = int(m.group(1)) + 1, int(m.group(2))
    mdp: MDP = {}
    for line in text.splitlines():
        c = _CMD.match(line)
        if not c:
            continue
        choice: Choice = {}
        for upd in c.group(2).split(" + "):
            u = _UPD.match(upd.strip())
            assert u, upd
            t = int(u.group(2))
            assert t not in choice, "targets unique within a command"
            choice[t] = Fraction(u.group(1))
        mdp.setdefault(int(c.group(1)), []).append(choice)
    labels = dict(re.findall(r'label "(\w+)" = (.*);', text))
    rew = re.search(r'rewards "steps"\n\s*(.*) : 1;\nendrewards', text)
    assert rew
    return mdp, n_nodes, init, labels, rew.group(1)


def parse_drn(text: str) -> tuple[MDP, dict[int, int], dict[int, set[str]], int, int]:
    """(choices per node, reward per node, labels per node, nr_states, nr_choices)."""
    head, body = text.split("@model\n")
    nr_states = int(re.search(r"@nr_states\n(\d+)", head).group(1))  # type: ignore[union-attr]
    nr_choices = int(re.search(r"@nr_choices\n(\d+)", head).group(1))  # type: ignore[union-attr]
    assert "@type: MDP" in head and "@reward_models\nsteps\n" in head
    mdp: MDP = {}
    rew: dict[int, int] = {}
    labels: dict[int, set[str]] = {}
    node = -1
    for line in body.splitlines():
        if line.startswith("state "):
            parts = line.split()
            node = int(parts[1])
            assert node == len(rew), "states in order"
            rew[node] = int(parts[2].strip("[]"))
            labels[node] = set(parts[3:])
            mdp[node] = []
        elif line.startswith("\taction "):
            assert int(line.split()[1]) == len(mdp[node]), "actions numbered within a state"
            mdp[node].append({})
        else:
            t, p = line.strip().split(" : ")
            mdp[node][-1][int(t)] = Fraction(p)
    return mdp, rew, labels, nr_states, nr_choices


def _range_mask(expr: str, n: int) -> np.ndarray:
    """Evaluate our simple label/reward expressions (ranges and equalities over s) on 0..n-1."""
    s = np.arange(n)
    py = expr.replace("&", " and ").replace("|", " or ")
    out = np.zeros(n, dtype=bool)
    for i in range(n):
        out[i] = bool(eval(py.replace("s", str(s[i])).replace("=", "==").replace(">==", ">=")
                           .replace("<==", "<=")))
    return out


def _vi(mdp: MDP, n: int, goal: np.ndarray, reward: np.ndarray, *, maximize: bool,
        sweeps: int = 20_000) -> np.ndarray:
    """Plain value iteration for expected reward to the goal (reference, small models)."""
    v = np.zeros(n)
    for _ in range(sweeps):
        new = np.zeros(n)
        for s in range(n):
            if goal[s]:
                continue
            vals = [sum(float(p) * v[t] for t, p in ch.items()) for ch in mdp[s]]
            new[s] = reward[s] + (max(vals) if maximize else min(vals))
        if np.allclose(new, v, rtol=0, atol=1e-13):
            break
        v = new
    return v


def _bounded(mdp: MDP, n: int, goal: np.ndarray, m: int) -> list[Fraction]:
    """min over schedulers of P[F<=m goal], exactly, by backward induction."""
    f = [Fraction(1) if goal[s] else Fraction(0) for s in range(n)]
    for _ in range(m):
        f = [Fraction(1) if goal[s] else min(sum((p * f[t] for t, p in ch.items()), Fraction(0))
                                               for ch in mdp[s]) for s in range(n)]
    return f


def _envelope(ind: InducedModel, k: int) -> np.ndarray:
    m = ind.model
    f = ind.goal.astype(np.float64)
    for _ in range(k):
        pv = np.minimum.reduceat(m.rows @ f, m.pair_ptr[:-1])
        f = np.where(ind.goal, 1.0, np.minimum.reduceat(ind.W @ pv, ind.sc_ptr[:-1]))
    return f


def _three() -> InducedModel:
    t = jostle.tasks.three_state()
    return induce(t, uniform(t))


# ------------------------------------------------------------------------------------------------
def test_three_state_prism_structure() -> None:
    ex = to_prism(_three(), k=10)
    mdp, n, init, labels, rew = parse_prism(ex.model)
    # G, s1, s2; 4 pair nodes (s1,A1) (s1,A2) (s2,A1) (s2,A2); an initial choice node
    assert n == 8 and init == 7 and ex.steps_per_robot_step == 2
    assert ex.bound == 2 * 10 + 1
    assert sorted(mdp) == list(range(8))
    assert sum(len(c) for c in mdp.values()) == 11  # commands: 1 + 2 + 6 + 2
    assert all(sum(ch.values()) == 1 for chs in mdp.values() for ch in chs)
    assert labels["goal"] == "s<1"
    assert _range_mask(labels["goal"], n).tolist() == [True] + [False] * 7
    assert _range_mask(rew, n).tolist() == [False, True, True] + [False] * 5
    assert mdp[7] == [{1: 1}, {2: 1}]  # the adversary picks the start, no reward
    assert mdp[1] == [{3: Fraction(1, 2), 4: Fraction(1, 2)}]  # the coin over (s1, A1), (s1, A2)
    sc = ex.sidecar
    assert sc["state_nodes"] == ["G", "s1", "s2"]
    assert sc["pair_nodes"] == [["s1", "A1"], ["s1", "A2"], ["s2", "A1"], ["s2", "A2"]]
    assert sc["initial_choice_node"] == 7 and sc["steps_per_robot_step"] == 2
    assert sc["ranges"] == {"goal": [0, 1], "start": [1, 3], "steps": [1, 3], "pair": [3, 7]}
    assert sc["probabilities"] == "exact"
    json.dumps(sc)  # JSON-ready


def test_properties_text() -> None:
    ex = to_prism(_three(), k=4)
    lines = [ln for ln in ex.properties.splitlines() if ln and not ln.startswith("//")]
    assert lines == ['Pmin=? [ F "goal" ];', 'R{"steps"}max=? [ F "goal" ];',
                     'R{"steps"}min=? [ F "goal" ];', 'Pmin=? [ F<=9 "goal" ];',
                     'filter(max, R{"steps"}min=? [ F "goal" ], "start");']


def test_p1_collapse_and_single_start() -> None:
    # keys in the dark, fixed order: one action, one sensor choice, a single start: p = 1, no
    # initial node, m = k
    t = jostle.tasks.keys_in_the_dark(4, 1, variant="fixed-order")
    ex = to_prism(induce(t, uniform(t)), k=5)
    assert ex.steps_per_robot_step == 1 and ex.bound == 5
    assert ex.sidecar["initial_choice_node"] is None
    mdp, n, init, _, _ = parse_prism(ex.model)
    assert n == t.n_states and ex.sidecar["state_nodes"][init] == "tried0"
    # the non-deterministic try: two commands (open, next) from every non-final state
    assert [len(mdp[i]) for i in range(n)] == [1, 2, 2, 2, 1]


def test_p1_mixture_of_single_row_pairs() -> None:
    # two probabilistic actions under uniform: one command, the W-weighted mixture
    doc = {"format": "jostle-task/1", "name": "mix", "states": ["a", "b", "G"], "goal": ["G"],
           "actions": {"x": {"a": {"G": "1/2", "b": "1/2"}, "b": "a"},
                       "y": {"a": {"G": "1/4", "a": "3/4"}, "b": "G"}}}
    t = task_from_dict(doc)
    ex = to_prism(induce(t, uniform(t)))
    assert ex.steps_per_robot_step == 1
    mdp, _, _, _, _ = parse_prism(ex.model)
    names = ex.sidecar["state_nodes"]
    a, b, g = names.index("a"), names.index("b"), names.index("G")
    assert mdp[a] == [{g: Fraction(3, 8), b: Fraction(1, 4), a: Fraction(3, 8)}]
    assert mdp[b] == [{a: Fraction(1, 2), g: Fraction(1, 2)}]


def test_goal_start_dead_end_and_goal_with_actions() -> None:
    # a start set containing the goal, a dead end d, and a goal with an action (ignored: the goal
    # is absorbing in every analysis and in the export)
    doc = {"format": "jostle-task/1", "name": "edges", "states": ["a", "d", "G"], "goal": ["G"],
           "start": ["a", "G"], "actions": {"go": {"a": ["G", "d"], "G": "a"}}}
    t = task_from_dict(doc)
    ind = induce(t, uniform(t))
    ex = to_prism(ind)
    mdp, n, init, labels, rew = parse_prism(ex.model)
    names = ex.sidecar["state_nodes"]
    g, a, d = names.index("G"), names.index("a"), names.index("d")
    assert (g, a, d) == (0, 1, 2)  # goal, non-goal start, other
    assert mdp[g] == [{g: 1}] and mdp[d] == [{d: 1}]
    assert _range_mask(labels["start"], n)[[g, a, d]].tolist() == [True, True, False]
    assert _range_mask(rew, n)[[g, a, d]].tolist() == [False, True, True]
    assert mdp[init] == [{a: 1}, {g: 1}]


@pytest.mark.parametrize(("entry", "strategy"), cases())
def test_catalogue_prism_semantics(entry: str, strategy: str) -> None:
    # value iteration on the parsed PRISM MDP reproduces jostle's numbers at the initial node,
    # and the bounded property reproduces the worst-case success-within-k envelope
    ind = induced(entry, strategy)
    k = 4
    ex = to_prism(ind, k=k)
    mdp, n, init, labels, rew = parse_prism(ex.model)
    assert sorted(mdp) == list(range(n))
    for chs in mdp.values():
        for ch in chs:
            assert sum(ch.values()) == 1 and all(0 < p <= 1 for p in ch.values())
            assert all(0 <= t < n for t in ch)
    goal = _range_mask(labels["goal"], n)
    reward = _range_mask(rew, n).astype(float)
    worst = expected_steps(ind, adversary="worst")
    reach = reach_probability(ind)
    names = ex.sidecar["state_nodes"]
    # Pmin via the bounded induction to a long horizon is a lower bound approaching the value
    far = _bounded(mdp, n, goal, 60 * ex.steps_per_robot_step)
    if np.isfinite(worst.start):
        v = _vi(mdp, n, goal, reward, maximize=True)
        assert v[init] == pytest.approx(worst.start, rel=1e-6)
        for node, label in enumerate(names):
            assert v[node] == pytest.approx(worst.value_of(label), rel=1e-6, abs=1e-9)
    assert float(far[init]) <= reach.start + 1e-12
    bounded = _bounded(mdp, n, goal, ex.bound)
    env = _envelope(ind, k)
    assert float(bounded[init]) == pytest.approx(float(env[ind.start].min()), rel=1e-12,
                                                 abs=1e-15)


@pytest.mark.parametrize(("entry", "strategy"), cases())
def test_prism_and_drn_encode_the_same_mdp(entry: str, strategy: str) -> None:
    ind = induced(entry, strategy)
    pr = to_prism(ind)
    dr = to_drn(ind)
    mdp_p, n, init, labels, rew = parse_prism(pr.model)
    mdp_d, rew_d, lab_d, nr_states, nr_choices = parse_drn(dr.text)
    assert nr_states == n == dr.sidecar["n_nodes"]
    assert nr_choices == sum(len(c) for c in mdp_d.values()) == dr.sidecar["n_choices"]
    assert mdp_p == mdp_d
    assert [rew_d[i] for i in range(n)] == _range_mask(rew, n).astype(int).tolist()
    assert [("goal" in lab_d[i]) for i in range(n)] == _range_mask(labels["goal"], n).tolist()
    assert [("start" in lab_d[i]) for i in range(n)] == _range_mask(labels["start"], n).tolist()
    assert [i for i in range(n) if "init" in lab_d[i]] == [init]
    side_p = dict(pr.sidecar, export=None)
    side_d = dict(dr.sidecar, export=None)
    assert side_p == side_d


def test_deterministic_output() -> None:
    a = to_prism(_three()).model
    b = to_prism(_three()).model
    assert a == b
    assert to_drn(_three()).text == to_drn(_three()).text


def test_streamed_chunks_equal_whole(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    t = jostle.tasks.grid(6)
    ind = induce(t, uniform(t))
    whole_p, whole_d = to_prism(ind).model, to_drn(ind).text
    monkeypatch.setattr(layout_mod, "_CHUNK", 5)  # many chunk boundaries
    assert to_prism(ind).model == whole_p
    assert to_drn(ind).text == whole_d
    ex = write_drn(ind, tmp_path / "g.drn")
    assert ex.paths[0].read_text() == whole_d


def test_float_mode_and_grid() -> None:
    t = jostle.tasks.grid(4)
    ind = induce(t, uniform(t))
    ex = to_prism(ind)  # the grid carries no exact data: shortest round-trip decimals
    assert ex.sidecar["probabilities"] == "float"
    assert ex.steps_per_robot_step == 1 and ex.sidecar["initial_choice_node"] is None
    mdp, _n, init, _, _ = parse_prism(ex.model)
    assert ex.sidecar["state_nodes"][init] == "3,3"
    # the adversary's axis choice: two commands in cells with both coordinates positive
    names = ex.sidecar["state_nodes"]
    assert len(mdp[names.index("2,3")]) == 2 and len(mdp[names.index("0,3")]) == 1
    for chs in mdp.values():
        for ch in chs:
            assert abs(float(sum(ch.values())) - 1) < 1e-12
    with pytest.raises(ParameterError, match=re.escape("probabilities='exact'")):
        to_prism(ind, probabilities="exact")
    three = to_prism(_three(), probabilities="float").model
    assert "0.5:(s'=" in three


def test_bad_options() -> None:
    ind = _three()
    with pytest.raises(ParameterError, match=re.escape("k=-1")):
        to_prism(ind, k=-1)
    with pytest.raises(ParameterError, match=re.escape("k=True")):
        to_drn(ind, k=True)
    with pytest.raises(ValueError, match="probabilities"):
        to_prism(ind, probabilities="decimal")


def test_write_prism_files(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "three.prism"
    ex = write_prism(_three(), path, k=3)
    assert ex.paths == (path, path.with_suffix(".props"), path.with_suffix(".json"))
    assert path.read_text() == to_prism(_three(), k=3).model and ex.model == ""
    assert path.with_suffix(".props").read_text() == ex.properties
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["bound"] == 7 and side["state_nodes"] == ["G", "s1", "s2"]
    assert sorted(os.listdir(path.parent)) == ["three.json", "three.prism", "three.props"]
    assert ex.to_dict()["paths"] == [str(p) for p in ex.paths]


def test_write_refuses_companion_clash(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"\.props/\.json companions"):
        write_prism(_three(), tmp_path / "m.json")
    with pytest.raises(ParameterError, match=r"ending in \.drn"):
        write_drn(_three(), tmp_path / "m.json")
    assert os.listdir(tmp_path) == []


def test_atomic_write_leaves_nothing_half_written(monkeypatch: pytest.MonkeyPatch,
                                                   tmp_path: Path) -> None:
    path = tmp_path / "m.prism"
    path.write_text("old model\n")
    path.with_suffix(".props").write_text("old props\n")

    # the failure strikes while the model file is being streamed, after the other temporaries
    # were opened: no target changes, no temporary remains
    monkeypatch.setattr(prism_mod, "_json_text", lambda obj: "{}\n")
    orig = prism_mod._write_all

    def failing(items: list[tuple[Path, object]]) -> None:
        def bad_body() -> object:
            yield "partial"
            raise RuntimeError("disk full")
        orig([(items[0][0], bad_body()), *items[1:]])  # type: ignore[list-item]

    monkeypatch.setattr(prism_mod, "_write_all", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        write_prism(_three(), path)
    assert path.read_text() == "old model\n"
    assert path.with_suffix(".props").read_text() == "old props\n"
    assert sorted(os.listdir(tmp_path)) == ["m.prism", "m.props"]


def test_drn_write_streams(tmp_path: Path) -> None:
    t = jostle.tasks.random_walk(3)
    ind = induce(t, uniform(t))
    ex = write_drn(ind, tmp_path / "w.drn")
    assert ex.text == "" and ex.paths == (tmp_path / "w.drn", tmp_path / "w.json")
    assert (tmp_path / "w.drn").read_text() == to_drn(ind).text
    head = to_drn(ind).text.split("@model")[0]
    assert "@value_type: rational" in head
    assert "@value_type: double" in to_drn(ind, probabilities="float").text


# ------------------------------------------------------------------------------------------------
def test_dot_small() -> None:
    ex = to_dot(_three())
    text = ex.text
    assert text.startswith('digraph "three-state" {') and text.rstrip().endswith("}")
    # 3 states, 4 pairs, 4 adversary rows (A1 at s2 and A2 at s1 have two outcomes each)
    assert ex.n_nodes == 3 + 4 + 4
    for label in ('label="s1"', 'label="G", shape=doublecircle', 'label="s1, A2"'):
        assert label in text
    assert text.count("->") == 4 + 4 + 2 + 4  # W edges, row edges, single-row edges, dashed


def test_dot_sensor_choices_drawn() -> None:
    doc = {"format": "jostle-task/1", "name": "sensing", "states": ["a", "b", "G"],
           "goal": ["G"], "actions": {"x": {"a": "G", "b": "a"}, "y": {"a": "b", "b": "G"}},
           "sensor": {"type": "sets", "readings": {"a": ["r0", "r1"], "b": ["r1"], "G": ["g"]}},
           "strategies": {"s": {"information": "reading", "r0": "x", "r1": ["x", "y"]}}}
    t = task_from_dict(doc)
    ind = induce(t, t.strategies["s"])  # type: ignore[arg-type]
    text = to_dot(ind).text
    assert text.count("sensor choice") == 2  # state a: readings r0 or r1, the adversary picks
    ex = to_prism(ind)
    assert ex.steps_per_robot_step == 1  # every pair here has a single row


def test_dot_refuses_large_unless_forced(tmp_path: Path) -> None:
    t = jostle.tasks.grid(20)
    ind = induce(t, uniform(t))
    with pytest.raises(ParameterError, match=re.escape(f"max_nodes={DOT_LIMIT}")):
        to_dot(ind)
    ex = write_dot(ind, tmp_path / "g.dot", force=True)
    assert ex.n_nodes > DOT_LIMIT and ex.paths[0].read_text().startswith("digraph")
    # 400 states, 399 executed pairs, 2 rows for each of the 19*19 cells with x, y > 0
    with pytest.raises(ParameterError, match=re.escape("has 1521 nodes")):
        to_dot(ind, max_nodes=10)


def test_exports_do_not_import_storm() -> None:
    # Storm and stormpy are GPL: nothing under src/jostle imports them
    files = sorted(Path(export_mod.__file__).parent.glob("*.py"))
    assert len(files) >= 5  # the package and its writers
    for f in files:
        src = f.read_text()
        assert "import stormpy" not in src and "from stormpy" not in src, f
