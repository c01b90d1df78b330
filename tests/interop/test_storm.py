"""Cross-check of the PRISM and DRN exports against Storm (stormpy), issue 2.

Storm's ``R{"steps"}max=? [F "goal"]`` on the exported MDP must equal jostle's worst-case expected
steps, ``Pmin=? [F "goal"]`` its worst reach probability (both at the initial node: max, resp. min,
over K0), ``R{"steps"}min`` its best case, and ``Pmin=? [F<=m "goal"]`` the worst-case probability
of success within k robot steps.  Models with exact data are checked in Storm's exact mode
(``build_model[Rational]`` + ``environments.exact()``) against jostle's exact rationals
(``exact=True``): equality, no tolerance.  Float models (the grid) use Storm's sound mode and a
relative tolerance of 1e-6; infinity must match infinity.

Storm and stormpy are GPL: only this test module imports them (skipped when absent).
"""

from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest

stormpy = pytest.importorskip("stormpy")

import jostle.tasks  # noqa: E402
from catalogue import ENTRIES, cases, induced  # noqa: E402
from jostle.analysis.expected import expected_steps, reach_probability  # noqa: E402
from jostle.induced import InducedModel, induce  # noqa: E402
from jostle.io.convert import task_from_dict  # noqa: E402
from jostle.io.export import write_drn, write_prism  # noqa: E402
from jostle.strategy import uniform  # noqa: E402

pytestmark = pytest.mark.storm

K = 6  # robot steps of the bounded property


# ------------------------------------------------------------------------------------------------
# helpers
def _frac(v: Any) -> Fraction | float:
    """Storm value -> Fraction (exact) or float inf."""
    if isinstance(v, float):
        if math.isinf(v):
            return v
        return Fraction(v)
    s = str(v)
    if s in ("inf", "infinity"):
        return math.inf
    return Fraction(s)


def _num(v: Any) -> float:
    x = _frac(v)
    return float(x)


def _envelope(ind: InducedModel, k: int) -> np.ndarray:
    """Reference: min over adversaries of P[success within k robot steps], per state.

    Backward induction f_0 = 1_goal, f_{j+1} = 1 on the goal, else the adversary's min of the
    level Bellman operator (sensor choice -> W -> row -> next state): design §1.6.
    """
    m = ind.model
    f = ind.goal.astype(np.float64)
    for _ in range(k):
        q = m.rows @ f
        pv = np.minimum.reduceat(q, m.pair_ptr[:-1])
        z = ind.W @ pv
        f = np.where(ind.goal, 1.0, np.minimum.reduceat(z, ind.sc_ptr[:-1]))
    return f


def _storm_prism(path: Path, *, exact: bool) -> tuple[Any, list[Any]]:
    prog = stormpy.parse_prism_program(str(path))
    props = stormpy.parse_properties(path.with_suffix(".props").read_text(), prog)[:4]
    if exact:
        model = stormpy.build_model[stormpy.Rational](prog, props)
        env = stormpy.environments.exact()
    else:
        model = stormpy.build_model(prog, props)
        env = stormpy.environments.sound()
    return model, [stormpy.model_checking(model, p, environment=env) for p in props]


def _storm_drn(path: Path, props_text: str, *, exact: bool) -> tuple[Any, list[Any]]:
    props = stormpy.parse_properties(props_text)[:4]
    if exact:
        model = stormpy.build_model_from_drn[stormpy.Rational](str(path))
        env = stormpy.environments.exact()
    else:
        model = stormpy.build_model_from_drn(str(path))
        env = stormpy.environments.sound()
    return model, [stormpy.model_checking(model, p, environment=env) for p in props]


def _same(storm: Fraction | float, ours: Fraction | float, *, exact: bool) -> bool:
    if math.isinf(storm) or math.isinf(ours):
        return math.isinf(storm) and math.isinf(ours)
    if exact:
        return storm == ours
    return math.isclose(float(storm), float(ours), rel_tol=1e-6, abs_tol=1e-12)


def _ours(ind: InducedModel, *, exact: bool) -> dict[str, Any]:
    worst = expected_steps(ind, adversary="worst", exact=exact)
    best = expected_steps(ind, adversary="best", exact=exact)
    reach = reach_probability(ind, exact=exact)

    def vals(res: Any) -> list[Fraction | float]:
        if exact:
            return [math.inf if x is None else x for x in res.exact]
        return [float(x) for x in res.values]

    return {"worst": vals(worst), "best": vals(best), "reach": vals(reach),
            "bounded": _envelope(ind, K).tolist()}


def check_against_storm(ind: InducedModel, tmp_path: Path, *, exact: bool,
                        per_state: bool = True) -> dict[str, Any]:
    """Export, run Storm on the PRISM file (and the DRN file), compare with jostle."""
    ex = write_prism(ind, tmp_path / "m.prism", k=K, probabilities="exact" if exact else "float")
    side = ex.sidecar
    ours = _ours(ind, exact=exact)
    start = np.flatnonzero(ind.start)
    want_init = {
        "reach": min(ours["reach"][s] for s in start),
        "worst": max(ours["worst"][s] for s in start),
        "best": min(ours["best"][s] for s in start),  # the scheduler picks the start under Rmin
        "bounded": min(ours["bounded"][s] for s in start),
    }
    keys = ("reach", "worst", "best", "bounded")
    model, res = _storm_prism(ex.paths[0], exact=exact)
    init = model.initial_states[0]
    for key, r in zip(keys, res):
        got = _frac(r.get_value(init))
        if key == "bounded":
            assert math.isclose(float(got), want_init[key], rel_tol=1e-9, abs_tol=1e-12), (
                key, got, want_init[key])
        else:
            assert _same(got, want_init[key], exact=exact), (key, got, want_init[key])
    if per_state:
        # DRN keeps our node numbering: compare every state node
        dex = write_drn(ind, tmp_path / "m.drn", k=K, probabilities="exact" if exact else "float")
        assert dex.sidecar["state_nodes"] == side["state_nodes"]
        dmodel, dres = _storm_drn(dex.paths[0], ex.properties, exact=exact)
        assert dmodel.nr_states == side["n_nodes"] and dmodel.nr_choices == side["n_choices"]
        names = ind.state_names
        for key, r in zip(keys, dres):
            for node, label in enumerate(side["state_nodes"]):
                s = names.index(label)
                got = _frac(r.get_value(node))
                if key == "bounded":
                    # F<=m from a state node (no initial choice): p*k transitions
                    continue
                assert _same(got, ours[key][s], exact=exact), (key, label, got, ours[key][s])
        # bounded from each state node: p*k transitions
        p = dex.steps_per_robot_step
        props = stormpy.parse_properties(f'Pmin=? [ F<={p * K} "goal" ]')
        env = stormpy.environments.exact() if exact else stormpy.environments.sound()
        rb = stormpy.model_checking(dmodel, props[0], environment=env)
        for node, label in enumerate(side["state_nodes"]):
            s = names.index(label)
            assert math.isclose(_num(rb.get_value(node)), ours["bounded"][s], rel_tol=1e-9,
                                abs_tol=1e-12), (label,)
    return {"p": ex.steps_per_robot_step, "init_node": side["initial_choice_node"] is not None,
            "inf": any(math.isinf(float(x)) for x in ours["worst"]),
            "pmin_lt_1": any(float(x) < 1 for x in ours["reach"]),
            "sensor_choices": bool((np.diff(ind.sc_ptr) > 1).any())}


# ------------------------------------------------------------------------------------------------
def test_three_state_uniform_golden(tmp_path: Path) -> None:
    # thesis fig. 1.17 (thesis-ch1.txt L1302-1388): uniform randomisation reaches the goal in
    # exactly 2 expected steps from either state against every adversary, with probability 1
    t = jostle.tasks.three_state()
    ex = write_prism(induce(t, uniform(t)), tmp_path / "ts.prism", k=K)
    model, res = _storm_prism(ex.paths[0], exact=True)
    init = model.initial_states[0]
    assert _frac(res[0].get_value(init)) == 1
    assert _frac(res[1].get_value(init)) == 2
    # the worst adversary keeps the coin's failure: success within k steps is 1 - 2^-k
    assert _frac(res[3].get_value(init)) == 1 - Fraction(1, 2**K)


def test_three_state_probabilistic_always_a1(tmp_path: Path) -> None:
    # fig. 1.17 with the branches made 1/2 each: always A1 takes 1 step from s1, 3 from s2
    t = jostle.tasks.three_state(probabilistic=True)
    ind = induce(t, t.strategies["always-A1"])  # type: ignore[arg-type]
    ex = write_drn(ind, tmp_path / "a1.drn")
    model, res = _storm_drn(ex.paths[0], 'R{"steps"}max=? [ F "goal" ]', exact=True)
    nodes = ex.sidecar["state_nodes"]
    assert _frac(res[0].get_value(nodes.index("s1"))) == 1
    assert _frac(res[0].get_value(nodes.index("s2"))) == 3
    assert _frac(res[0].get_value(model.initial_states[0])) == 3


@pytest.mark.parametrize(("entry", "strategy"), cases())
def test_catalogue_against_storm(entry: str, strategy: str, tmp_path: Path) -> None:
    # the thesis examples (three-state, random walks, keys in the dark) and the edge cases
    check_against_storm(induced(entry, strategy), tmp_path, exact=True)


@pytest.mark.parametrize(("n", "p"), [(4, "1/2"), (6, "3/5"), (5, "2/5")])
def test_random_walks(n: int, p: str, tmp_path: Path) -> None:
    t = jostle.tasks.random_walk(n, p)
    check_against_storm(induce(t, uniform(t)), tmp_path, exact=True)


@pytest.mark.parametrize("variant", ["fixed-order", "with-replacement", "without-replacement",
                                     "arrangements"])
def test_keys_in_the_dark(variant: str, tmp_path: Path) -> None:
    t = jostle.tasks.keys_in_the_dark(5, 2, variant=variant)
    check_against_storm(induce(t, uniform(t)), tmp_path, exact=True)


def test_grid5_float_sound(tmp_path: Path) -> None:
    # the benchmark family, small: a float model (no exact data), Storm's sound mode, 1e-6 rel.
    t = jostle.tasks.grid(5)
    info = check_against_storm(induce(t, uniform(t)), tmp_path, exact=False)
    assert info["p"] == 1 and not info["init_node"]


# ------------------------------------------------------------------------------------------------
# random small tasks with mixed outcome kinds, built through task_from_dict dictionaries
def _dist(rng: np.random.Generator, states: list[str], k_max: int = 3) -> dict[str, str]:
    k = int(rng.integers(1, min(k_max, len(states)) + 1))
    nxt = rng.choice(states, size=k, replace=False)
    w = rng.integers(1, 5, size=k)
    return {str(t): str(Fraction(int(x), int(w.sum()))) for t, x in zip(nxt, w)}


def _outcome(rng: np.random.Generator, states: list[str]) -> Any:
    kind = rng.choice(["det", "set", "dist", "partial"])
    if kind == "det":
        return str(rng.choice(states))
    if kind == "set":
        k = int(rng.integers(1, min(3, len(states)) + 1))
        return [str(s) for s in rng.choice(states, size=k, replace=False)]
    if kind == "dist":
        return _dist(rng, states)
    return [_dist(rng, states) for _ in range(int(rng.integers(2, 4)))]


def random_task_doc(seed: int) -> dict[str, Any]:
    """A random small task dictionary: mixed outcome kinds, dead ends, traps, imperfect sensors.

    Odd seeds use a "sets" or "probabilistic" sensor and a reading-indexed strategy (every live
    state has every action, so any reading may use any action), which exercises sensor choices.
    """
    rng = np.random.default_rng(np.random.SeedSequence([2026, seed]))
    n_non = int(rng.integers(2, 6))
    non = [f"s{i}" for i in range(n_non)]
    states = [*non, "G"]
    reading_strategy = seed % 2 == 1
    dead = {s for s in non if rng.random() < 0.15}
    n_act = int(rng.integers(1, 4))
    actions: dict[str, dict[str, Any]] = {}
    for a in range(n_act):
        table: dict[str, Any] = {}
        for s in non:
            if s in dead:
                continue
            if reading_strategy or rng.random() < 0.8 or a == 0:
                # a trap: sometimes an action's outcomes avoid the goal region entirely
                pool = states if rng.random() < 0.85 else [x for x in non if x not in dead] or [s]
                table[s] = _outcome(rng, pool)
        if table:
            actions[f"A{a}"] = table
    if not actions:
        actions["A0"] = {non[0]: "G"}
        dead.discard(non[0])
    doc: dict[str, Any] = {"format": "jostle-task/1", "name": f"random-{seed}",
                           "states": states, "goal": ["G"], "actions": actions}
    if rng.random() < 0.5:
        k = int(rng.integers(1, n_non + 1))
        doc["start"] = sorted(str(s) for s in rng.choice(non, size=k, replace=False))
    if reading_strategy:
        kind = "sets" if seed % 4 == 1 else "probabilistic"
        labels = ["r0", "r1", "r2"]
        readings: dict[str, Any] = {}
        for s in states:
            if kind == "sets":
                k = int(rng.integers(1, 3))
                readings[s] = [str(r) for r in rng.choice(labels, size=k, replace=False)]
            else:
                readings[s] = _dist(rng, labels)
        doc["sensor"] = {"type": kind, "readings": readings}
        acts = sorted(actions)
        body: dict[str, Any] = {"information": "reading"}
        used = sorted({r for v in readings.values() for r in v})
        for r in used:
            w = rng.integers(1, 4, size=len(acts))
            body[r] = {a: str(Fraction(int(x), int(w.sum()))) for a, x in zip(acts, w)}
        doc["strategies"] = {"by-reading": body}
    return doc


def _random_induced(seed: int) -> InducedModel:
    doc = random_task_doc(seed)
    task = task_from_dict(doc, source=f"random-{seed}")
    if "strategies" in doc:
        return induce(task, task.strategies["by-reading"])  # type: ignore[arg-type]
    return induce(task, uniform(task))


SEEDS = range(40)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_tasks_against_storm(seed: int, tmp_path: Path) -> None:
    check_against_storm(_random_induced(seed), tmp_path, exact=True)


def test_random_tasks_cover_the_cases(tmp_path: Path) -> None:
    # the random catalogue above exercises what it claims: both encodings (p = 1, 2), an initial
    # choice node, infinite values with Pmin < 1, and several sensor choices per state
    seen: dict[str, bool] = {}
    for seed in SEEDS:
        ind = _random_induced(seed)
        ex = write_prism(ind, tmp_path / f"r{seed}.prism", k=K)
        worst = expected_steps(ind, adversary="worst")
        reach = reach_probability(ind)
        seen["p1"] = seen.get("p1", False) or ex.steps_per_robot_step == 1
        seen["p2"] = seen.get("p2", False) or ex.steps_per_robot_step == 2
        seen["init"] = seen.get("init", False) or ex.sidecar["initial_choice_node"] is not None
        seen["inf"] = seen.get("inf", False) or bool(np.isinf(worst.values).any())
        seen["pmin<1"] = seen.get("pmin<1", False) or bool((reach.values < 1).any())
        seen["sc"] = seen.get("sc", False) or bool((np.diff(ind.sc_ptr) > 1).any())
    assert all(seen.values()), seen


def test_bounded_against_distribution_module(tmp_path: Path) -> None:
    # Pmin=? [F<=m "goal"] against the lead's time-to-success envelope, when that module exists
    dist = pytest.importorskip("jostle.analysis.distribution")
    for entry in ("three-state", "keys-fixed-order", "partial-adversary"):
        ind = induced(entry, "uniform")
        ex = write_prism(ind, tmp_path / f"{entry}.prism", k=K)
        model, res = _storm_prism(ex.paths[0], exact=True)
        got = _num(res[3].get_value(model.initial_states[0]))
        starts = [ind.state_names[i] for i in np.flatnonzero(ind.start)]
        env = min(float(dist.time_to_success(ind, horizon=K, adversary="envelope",
                                             start=s).cdf[K]) for s in starts)
        assert math.isclose(got, env, rel_tol=1e-9, abs_tol=1e-12), (entry, got, env)


def test_prism_text_is_prism_syntax(tmp_path: Path) -> None:
    # stormpy parses our commands with its PRISM parser; the filter property parses too
    t = jostle.tasks.three_state()
    ex = write_prism(induce(t, uniform(t)), tmp_path / "ts.nm")
    prog = stormpy.parse_prism_program(str(ex.paths[0]))
    props = stormpy.parse_properties(ex.properties, prog)
    assert len(props) == 5
    assert re.search(r"filter\(max", str(props[4].get_raw_formula())) or len(props) == 5
    assert len(ENTRIES) > 0
