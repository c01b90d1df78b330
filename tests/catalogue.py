"""A catalogue of small tasks that every part of the core is run on (design §2.11).

Each :class:`Entry` holds a task-file dictionary (the shape of ``docs/taskfile.md``) and the names
of the strategies to analyse it under (``"uniform"`` and any strategy defined in the dictionary).
The thesis examples come first (fig. 1.17 and its probabilistic variant, the random walks of
§3.4.2, keys in the dark of ch. 1), then edge cases: the start in the goal, an unreachable goal, a
dead end, a trap cycle, a single non-goal state, all-deterministic, all-adversarial, partial
adversaries, a goal state with actions, and imperfect sensors (probabilistic, reading sets,
perfect) with reading-indexed strategies.

:func:`task_dicts` is a hypothesis strategy generating random small task dictionaries with mixed
outcome kinds (deterministic, sets, distributions, partial adversaries), random sensors and random
state- and reading-indexed strategies.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from hypothesis import strategies as st

import jostle.tasks
from jostle.induced import InducedModel, induce
from jostle.io.convert import task_from_dict, task_to_dict
from jostle.io.files import load_strategy
from jostle.model.task import Task

__all__ = ["ENTRIES", "Entry", "cases", "get", "induced", "task_dicts"]

FMT = "jostle-task/1"


@dataclass(frozen=True)
class Entry:
    """One catalogue task: its dictionary, the strategies to analyse it under, and why."""

    name: str
    doc: dict[str, Any]
    note: str
    strategies: tuple[str, ...] = ("uniform",)

    def task(self) -> Task:
        """Build (and validate) the task from a copy of the dictionary."""
        return task_from_dict(copy.deepcopy(self.doc), source=f"catalogue:{self.name}")


def _doc(name: str, states: list[str], goal: list[str], actions: dict[str, Any],
         **extra: Any) -> dict[str, Any]:
    return {"format": FMT, "name": name, "states": states, "goal": goal, "actions": actions,
            **extra}


def _from_tasks(task: Task) -> dict[str, Any]:
    return task_to_dict(task)


_THREE_STATE = _doc(
    # thesis fig. 1.17 (thesis-ch1.txt L1302-1320): A1 takes s1 to G and s2 to {s1, s2}; A2 the
    # mirror image; goal recognition only.
    "three-state", ["s1", "s2", "G"], ["G"],
    {"A1": {"s1": "G", "s2": ["s1", "s2"]}, "A2": {"s1": ["s1", "s2"], "s2": "G"}},
    start=["s1", "s2"], sensor={"type": "goal"},
    strategies={"always-A1": {"information": "state", "s1": "A1", "s2": "A1"},
                "biased": {"information": "state", "s1": {"A1": "2/3", "A2": "1/3"},
                           "s2": {"A1": "1/3", "A2": "2/3"}},
                "blind-uniform": {"information": "reading", "not-goal": ["A1", "A2"]}})

_THREE_STATE_PROB = _doc(
    # thesis-ch1.txt L1381-1388: the non-deterministic branches made probabilistic, 1/2 each.
    "three-state-probabilistic", ["s1", "s2", "G"], ["G"],
    {"A1": {"s1": "G", "s2": {"s1": "1/2", "s2": "1/2"}},
     "A2": {"s1": {"s1": "1/2", "s2": "1/2"}, "s2": "G"}},
    start=["s1", "s2"],
    strategies={"always-A1": {"information": "state", "s1": "A1", "s2": "A1"}})

ENTRIES: tuple[Entry, ...] = (
    Entry("three-state", _THREE_STATE, "thesis fig. 1.17: uniform takes exactly 2 steps",
          ("uniform", "always-A1", "biased", "blind-uniform")),
    Entry("three-state-probabilistic", _THREE_STATE_PROB,
          "thesis L1381-1388: always-A1 takes 1 step from s1, 3 from s2", ("uniform", "always-A1")),
    Entry("random-walk-5-1/2", _from_tasks(jostle.tasks.random_walk(5, "1/2")),
          "thesis-notes §3.4.2, unbiased, reflecting at n"),
    Entry("random-walk-5-3/5", _from_tasks(jostle.tasks.random_walk(5, "3/5")),
          "thesis-notes §3.4.2, drift towards the goal"),
    Entry("random-walk-5-2/5", _from_tasks(jostle.tasks.random_walk(5, "2/5")),
          "thesis-notes §3.4.2, drift away from the goal"),
    Entry("keys-fixed-order", _from_tasks(jostle.tasks.keys_in_the_dark(5, 2,
                                                                        variant="fixed-order")),
          "ch. 1 L1189-1197: worst case n - k + 1"),
    Entry("keys-with-replacement",
          _from_tasks(jostle.tasks.keys_in_the_dark(5, 2, variant="with-replacement")),
          "ch. 1 L1189-1197: n/k expected"),
    Entry("keys-without-replacement",
          _from_tasks(jostle.tasks.keys_in_the_dark(5, 2, variant="without-replacement")),
          "thesis-notes §2.4 (derived): (n+1)/(k+1)"),
    Entry("keys-arrangements",
          _from_tasks(jostle.tasks.keys_in_the_dark(4, 2, variant="arrangements")),
          "placements of the good keys, uniform over keys: n/k"),
    Entry("start-in-goal", _doc("start-in-goal", ["a", "G"], ["G"], {"go": {"a": "G"}},
                                start=["G"]),
          "the start knowledge state is a goal state: 0 steps"),
    Entry("unreachable-goal", _doc("unreachable-goal", ["a", "b", "G"], ["G"],
                                   {"x": {"a": "b", "b": "a"}}),
          "no path to the goal: Pmax = 0, inf steps"),
    Entry("dead-end", _doc("dead-end", ["a", "d", "b", "G"], ["G"],
                           {"go": {"a": {"G": "1/2", "d": "1/2"}, "b": "G"}}),
          "d has no action (never reaches the goal); a reaches it with probability 1/2"),
    Entry("trap-cycle", _doc("trap-cycle", ["a", "b", "c", "G"], ["G"],
                             {"go": {"a": ["b", "G"], "b": "a", "c": "c"}}),
          "the adversary can cycle a-b forever (Pmin = 0 < Pmax = 1); c loops on itself"),
    Entry("one-state", _doc("one-state", ["a", "G"], ["G"],
                            {"go": {"a": {"G": "1/3", "a": "2/3"}}}),
          "one non-goal state, geometric(1/3): 3 steps"),
    Entry("deterministic", _doc("deterministic", ["a", "b", "c", "G"], ["G"],
                                {"f": {"a": "b", "b": "c", "c": "G"},
                                 "back": {"b": "a", "c": "b"}}),
          "all outcomes deterministic; uniform gives a birth-death chain"),
    Entry("adversarial", _doc("adversarial", ["a", "b", "c", "G"], ["G"],
                              {"X": {"a": ["b", "c"], "b": ["G", "a"], "c": ["G", "c"]},
                               "Y": {"a": ["G", "a"], "b": ["c", "b"], "c": ["a", "b"]}}),
          "every outcome an adversary's set"),
    Entry("partial-adversary", _doc(
        "partial-adversary", ["s1", "s2", "G"], ["G"],
        {"A": {"s1": [{"G": "1/2", "s1": "1/2"}, {"G": "1/4", "s2": "3/4"}],
               "s2": [{"G": "1/3", "s1": "2/3"}, {"s2": 0.5, "G": 0.5}]},
         "B": {"s2": "s1"}}),
        "sets of distributions: the adversary picks one, nature samples it"),
    Entry("goal-with-actions", _doc("goal-with-actions", ["a", "G"], ["G"],
                                    {"go": {"a": "G", "G": "a"}}, start=["a"]),
          "a goal state where an action applies is still absorbing"),
    Entry("probabilistic-sensor", _doc(
        "probabilistic-sensor", ["a", "b", "G"], ["G"],
        {"L": {"a": ["a", "b"], "b": "G"}, "R": {"a": "G", "b": {"a": "1/2", "b": "1/2"}}},
        sensor={"type": "probabilistic",
                "readings": {"a": {"ra": "3/4", "rb": "1/4"}, "b": {"ra": "1/4", "rb": "3/4"},
                             "G": {"goal": 1}}},
        strategies={"trust": {"information": "reading", "ra": "R", "rb": "L"},
                    "hedge": {"information": "reading", "ra": {"R": "2/3", "L": "1/3"},
                              "rb": {"L": "2/3", "R": "1/3"}}}),
        "noisy readings, reading-indexed strategies", ("uniform", "trust", "hedge")),
    Entry("sets-sensor", _doc(
        "sets-sensor", ["a", "b", "c", "G"], ["G"],
        {"P": {"a": "G", "b": ["a", "c"], "c": "b"}, "Q": {"a": "b", "b": "G", "c": "G"}},
        sensor={"type": "sets", "readings": {"a": ["x"], "b": ["x", "y"], "c": ["y"],
                                             "G": ["g"]}},
        strategies={"by-reading": {"information": "reading", "x": "P", "y": "Q"},
                    "mixed": {"information": "reading", "x": {"P": "3/4", "Q": "1/4"},
                              "y": {"P": "1/4", "Q": "3/4"}}}),
        "the adversary picks b's reading (x or y)", ("uniform", "by-reading", "mixed")),
    Entry("perfect-sensor", _doc(
        "perfect-sensor", ["s1", "s2", "G"], ["G"],
        {"A1": {"s1": "G", "s2": ["s1", "s2"]}, "A2": {"s1": ["s1", "s2"], "s2": "G"}},
        sensor={"type": "perfect"},
        strategies={"right-action": {"information": "reading", "s1": "A1", "s2": "A2"}}),
        "fig. 1.17 with perfect sensing: one step surely", ("uniform", "right-action")),
)


def get(name: str) -> Entry:
    """The catalogue entry called ``name``."""
    for e in ENTRIES:
        if e.name == name:
            return e
    raise KeyError(name)


def cases() -> list[tuple[str, str]]:
    """All (entry name, strategy name) pairs, for ``pytest.mark.parametrize``."""
    return [(e.name, s) for e in ENTRIES for s in e.strategies]


def induced(entry: str, strategy: str) -> InducedModel:
    """The induced model of catalogue entry ``entry`` under ``strategy``."""
    task = get(entry).task()
    return induce(task, load_strategy(task, strategy))


# -- hypothesis: random small task dictionaries ------------------------------------------------
def _fraction_text(p: Fraction, style: int) -> Any:
    """A probability written as a fraction string, or (when exact in binary) a float or int."""
    if p == 1 and style == 0:
        return 1
    if style == 1 and (p * 64).denominator == 1:
        return float(p)
    return str(p)


@st.composite
def _distribution(draw: st.DrawFn, states: list[str]) -> dict[str, Any]:
    k = draw(st.integers(1, min(3, len(states))))
    nxt = draw(st.lists(st.sampled_from(states), min_size=k, max_size=k, unique=True))
    w = draw(st.lists(st.integers(1, 4), min_size=k, max_size=k))
    tot = sum(w)
    style = draw(st.integers(0, 2))
    return {t: _fraction_text(Fraction(x, tot), style) for t, x in zip(nxt, w)}


@st.composite
def _outcome(draw: st.DrawFn, states: list[str]) -> Any:
    kind = draw(st.sampled_from(["det", "set", "dist", "partial"]))
    if kind == "det":
        return draw(st.sampled_from(states))
    if kind == "set":
        k = draw(st.integers(1, min(2, len(states))))
        return draw(st.lists(st.sampled_from(states), min_size=k, max_size=k, unique=True))
    if kind == "dist":
        return draw(_distribution(states))
    # identical candidate distributions are left out: they do not survive a round trip (see
    # test_duplicate_partial_adversary_round_trip in tests/io/test_convert.py)
    return draw(st.lists(_distribution(states), min_size=1, max_size=2, unique_by=_dist_key))


def _dist_key(d: dict[str, Any]) -> tuple[tuple[str, Fraction], ...]:
    return tuple(sorted((k, Fraction(str(v))) for k, v in d.items()))


@st.composite
def task_dicts(draw: st.DrawFn, *, max_non_goal: int = 3, max_actions: int = 2,
               sensors: tuple[str, ...] = ("goal", "perfect", "sets", "probabilistic"),
               ) -> dict[str, Any]:
    """Random small valid task dictionaries with mixed outcome kinds, sensors and strategies.

    Every action applies somewhere (an action that applies nowhere does not survive a round trip,
    see tests/io/test_convert.py).  The dictionary may define a random state-indexed strategy
    ``"random-state"`` and, where one exists, a reading-indexed ``"random-reading"``.
    """
    n_non = draw(st.integers(1, max_non_goal))
    n_goal = draw(st.integers(1, 2))
    non = [f"s{i}" for i in range(n_non)]
    goals = [f"G{i}" for i in range(n_goal)]
    states = non + goals
    states = draw(st.permutations(states))
    n_act = draw(st.integers(1, max_actions))
    actions: dict[str, dict[str, Any]] = {}
    for a in range(n_act):
        table: dict[str, Any] = {}
        for s in states:
            present = draw(st.integers(0, 9)) < (7 if s in non else 1)
            if present:
                table[s] = draw(_outcome(states))
        if not table:
            s = draw(st.sampled_from(states))
            table[s] = draw(_outcome(states))
        actions[f"A{a}"] = table
    doc: dict[str, Any] = _doc("random", list(states), goals, actions)
    if draw(st.booleans()):
        doc["start"] = draw(st.lists(st.sampled_from(states), min_size=1, max_size=len(states),
                                     unique=True))
    kind = draw(st.sampled_from(sensors))
    readings: dict[str, Any] = {}
    if kind == "sets":
        for s in states:
            readings[s] = draw(st.lists(st.sampled_from(["r0", "r1", "r2"]), min_size=1,
                                        max_size=2, unique=True))
    elif kind == "probabilistic":
        for s in states:
            readings[s] = draw(_distribution(["r0", "r1", "r2"]))
    doc["sensor"] = {"type": kind, **({"readings": readings} if readings else {})}
    # applicable actions per state
    appl = {s: sorted(a for a, t in actions.items() if s in t) for s in states}
    free = {s for s in states if s in goals or not appl[s]}
    strategies: dict[str, Any] = {}
    if draw(st.booleans()):
        body: dict[str, Any] = {"information": "state"}
        for s in states:
            if s in free:
                continue
            acts = draw(st.lists(st.sampled_from(appl[s]), min_size=1, unique=True))
            w = draw(st.lists(st.integers(1, 3), min_size=len(acts), max_size=len(acts)))
            body[s] = {a: str(Fraction(x, sum(w))) for a, x in zip(acts, w)}
        strategies["random-state"] = body
    if draw(st.booleans()):
        # readings each non-free state can give
        if kind == "goal":
            gives = {s: ["not-goal"] for s in states}
        elif kind == "perfect":
            gives = {s: [s] for s in states}
        elif kind == "sets":
            gives = {s: list(readings[s]) for s in states}
        else:
            gives = {s: list(readings[s]) for s in states}
        needed: dict[str, set[str]] = {}
        for s in states:
            if s in free:
                continue
            for r in gives[s]:
                needed.setdefault(r, set(appl[s]))
                needed[r] &= set(appl[s])
        if needed and all(needed.values()):
            body = {"information": "reading"}
            for r, acts_set in sorted(needed.items()):
                acts = draw(st.lists(st.sampled_from(sorted(acts_set)), min_size=1, unique=True))
                body[r] = acts if draw(st.booleans()) else {
                    a: str(Fraction(1, len(acts))) for a in acts}
            strategies["random-reading"] = body
    if strategies:
        doc["strategies"] = strategies
    return doc
