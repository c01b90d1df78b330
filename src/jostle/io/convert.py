"""Pure conversion between task dictionaries (the task-file shape) and :class:`Task`.

The shape (``format = "jostle-task/1"``) is documented in ``docs/taskfile.md`` with a JSON Schema
shipped as ``jostle/schemas/jostle-task-1.schema.json``.  Validation is complete before anything is
built: a bad entry raises :class:`~jostle.errors.TaskFileError` with one line naming the source
(file), the action, the state and the offending value; nothing is partially loaded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from fractions import Fraction
from typing import Any

import numpy as np

from jostle._validate import is_decimal_text, parse_number_text
from jostle._validate import shorten as _s
from jostle.errors import TaskFileError
from jostle.model.builders import from_coo
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import SENSOR_KINDS, Sensor, Task
from jostle.strategy.tabular import StationaryStrategy, strategy_from_table

__all__ = ["FORMAT", "parse_probability", "task_from_dict", "task_to_dict"]

FORMAT = "jostle-task/1"
_TOP_KEYS = {"format", "name", "states", "goal", "start", "actions", "sensor", "strategies",
             "description"}


#: Tolerance on the sum of a distribution written with decimals (fractions must sum to exactly 1).
DECIMAL_SUM_ATOL = Fraction(1, 10**9)


def _is_decimal(x: object) -> bool:
    """Whether a probability is written as a decimal (a float, or a string like "0.3")."""
    return isinstance(x, float) or (isinstance(x, str) and is_decimal_text(x))


def parse_probability(x: object, where: str) -> Fraction:
    """A probability from a number or an exact fraction string ("1/3"), as a Fraction.

    Floats are read through their shortest decimal representation, so ``0.1`` is exactly 1/10.
    Strings follow jostle's strict number grammar (:func:`jostle._validate.parse_number_text`:
    ASCII digits, no underscores, exponents within ±400, at most 100 characters).
    """
    if isinstance(x, bool):
        raise TaskFileError(f"{where}: probability {_s(x)} is a boolean; expected a number or \"p/q\"")
    if isinstance(x, int):
        if x.bit_length() > 64:
            raise TaskFileError(f"{where}: probability {_s(x, 60)} exceeds 1")
        val = Fraction(x)
    elif isinstance(x, float):
        if not math.isfinite(x):
            raise TaskFileError(f"{where}: probability {_s(x)} is not finite")
        val = Fraction(repr(x))
    elif isinstance(x, str):
        val = parse_number_text(x, where, what="fraction", error=TaskFileError)
    else:
        raise TaskFileError(f"{where}: probability {_s(x)} is not a number or fraction string")
    if val < 0:
        raise TaskFileError(f"{where}: probability {_s(x)} is negative")
    if val > 1:
        raise TaskFileError(f"{where}: probability {_s(x)} exceeds 1")
    if val > 0 and val < Fraction(1, 10**300):
        raise TaskFileError(f"{where}: probability {_s(x)} is too small to represent (below 1e-300)")
    return val


def _check_sum(total: Fraction, decimal: bool, where: str, label: str = "probabilities") -> None:
    """Exact fractions must sum to exactly 1; decimals within :data:`DECIMAL_SUM_ATOL`."""
    if total == 1 or (decimal and abs(total - 1) <= DECIMAL_SUM_ATOL):
        return
    how = "within 1e-9 (decimals)" if decimal else "exactly (fractions are exact)"
    raise TaskFileError(
        f"{where}: {label} sum to {float(total)!r} ({_frac(total)}); expected 1 {how}")


def _frac(x: Fraction) -> str:
    t = str(x)
    return t if len(t) <= 80 else f"{t[:79]}… ({len(t)} chars)"


def _names(d: Mapping[str, Any], key: str, src: str, *, known: dict[str, int] | None = None,
           nonempty: bool = True) -> list[str]:
    v = d[key]
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise TaskFileError(f"{src}: {_s(key)} must be a list of state names, got {_s(v)}")
    if nonempty and not v:
        raise TaskFileError(f"{src}: {_s(key)} is empty; expected at least one state")
    seen: set[str] = set()
    for x in v:
        if x in seen:
            raise TaskFileError(f"{src}: {_s(key)} lists state {_s(x)} twice")
        seen.add(x)
        if known is not None and x not in known:
            raise TaskFileError(f"{src}: {_s(key)} names unknown state {_s(x)}")
        if known is None and not x.strip():
            raise TaskFileError(f"{src}: {_s(key)} contains an empty name")
    return v


def _outcome_rows(spec: object, where: str, sidx: dict[str, int]) -> list[dict[int, Fraction]]:
    """Rows of one (action, state) entry: a list of distributions {next: p}."""

    def state_of(name: object) -> int:
        if not isinstance(name, str):
            raise TaskFileError(f"{where}: next state {_s(name)} is not a state name")
        if name not in sidx:
            raise TaskFileError(f"{where}: unknown next state {_s(name)}")
        return sidx[name]

    def dist(d: Mapping[str, Any], w: str) -> dict[int, Fraction]:
        if not d:
            raise TaskFileError(f"{w}: empty distribution")
        out: dict[int, Fraction] = {}
        decimal = False
        for k, p in d.items():
            j = state_of(k)
            pr = parse_probability(p, f"{w}, next state {_s(k)}")
            decimal = decimal or _is_decimal(p)
            if pr > 0:
                out[j] = pr
        _check_sum(sum(out.values(), Fraction(0)), decimal, w)
        return out

    if isinstance(spec, str):
        return [{state_of(spec): Fraction(1)}]
    if isinstance(spec, Mapping):
        return [dist(spec, where)]
    if isinstance(spec, list):
        if not spec:
            raise TaskFileError(f"{where}: empty outcome set")
        if all(isinstance(x, str) for x in spec):
            seen: set[str] = set()
            for x in spec:  # linear: a set, not list.count
                if x in seen:
                    raise TaskFileError(f"{where}: outcome set lists {_s(x)} twice")
                seen.add(x)
            return [{state_of(x): Fraction(1)} for x in spec]
        if all(isinstance(x, Mapping) for x in spec):
            return [dist(x, f"{where}, distribution {i}") for i, x in enumerate(spec)]
        raise TaskFileError(
            f"{where}: {_s(spec)} mixes state names and distributions; expected a list of state "
            "names (non-deterministic) or a list of distributions (partial adversary)")
    raise TaskFileError(
        f"{where}: outcome {_s(spec)} is not a state name, a list of states, a distribution or a "
        "list of distributions")


def _sensor(d: Mapping[str, Any], src: str, states: list[str], goal: np.ndarray) -> Sensor:
    spec = d.get("sensor", {"type": "goal"})
    if not isinstance(spec, Mapping):
        raise TaskFileError(f"{src}: 'sensor' must be a table, got {_s(spec)}")
    kind = spec.get("type", "goal")
    if kind not in SENSOR_KINDS:
        raise TaskFileError(f"{src}: sensor type {_s(kind)}; expected one of {list(SENSOR_KINDS)}")
    extra = set(spec) - {"type", "readings"}
    if extra:
        raise TaskFileError(f"{src}: sensor has unknown key(s) {_s(sorted(extra))}")
    if kind == "goal":
        return Sensor.goal_only(goal)
    if kind == "perfect":
        return Sensor.perfect(tuple(states))
    readings = spec.get("readings")
    if not isinstance(readings, Mapping):
        raise TaskFileError(f"{src}: sensor type {_s(kind)} needs a table 'readings' (readings.STATE)")
    for s in readings:
        if s not in states:
            raise TaskFileError(f"{src}: sensor readings name unknown state {_s(s)}")
    labels: list[str] = []
    lab_idx: dict[str, int] = {}

    def lab(r: object, where: str) -> int:
        if not isinstance(r, str) or not r:
            raise TaskFileError(f"{where}: reading {_s(r)} is not a non-empty string")
        if r not in lab_idx:
            lab_idx[r] = len(labels)
            labels.append(r)
        return lab_idx[r]

    state_ptr = [0]
    row_ptr = [0]
    reading: list[int] = []
    prob: list[float] = []
    exact: list[Fraction] = []
    for s in states:
        where = f"{src}: sensor readings.{s}"
        if s not in readings:
            raise TaskFileError(f"{where} missing; every state needs its readings")
        v = readings[s]
        if kind == "sets":
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not v:
                raise TaskFileError(f"{where}: {_s(v)}; expected a non-empty list of readings")
            if len(set(map(str, v))) != len(v):
                raise TaskFileError(f"{where}: a reading is listed twice in {_s(v)}")
            for r in v:  # one point-mass row per possible reading: the adversary picks
                reading.append(lab(r, where))
                prob.append(1.0)
                exact.append(Fraction(1))
                row_ptr.append(len(reading))
            state_ptr.append(state_ptr[-1] + len(v))
        else:
            if not isinstance(v, Mapping) or not v:
                raise TaskFileError(f"{where}: {_s(v)}; expected a table {{READING = p}}")
            ps = {r: parse_probability(p, f"{where}, reading {_s(r)}") for r, p in v.items()}
            tot = sum(ps.values(), Fraction(0))
            _check_sum(tot, any(_is_decimal(p) for p in v.values()), where)
            for r, p in ps.items():
                if p > 0:
                    reading.append(lab(r, where))
                    exact.append(p / tot)
                    prob.append(float(p / tot))
            row_ptr.append(len(reading))
            state_ptr.append(state_ptr[-1] + 1)
    return Sensor(kind, tuple(labels), np.array(state_ptr), np.array(row_ptr),
                  np.array(reading), np.array(prob), tuple(exact))


def task_from_dict(d: Mapping[str, Any], *, source: str = "<dict>") -> Task:
    """Build and validate a :class:`Task` from a task-file dictionary.

    Parameters
    ----------
    d : mapping
        The parsed TOML/JSON document.
    source : str
        Name used in error messages (the file path).

    Raises
    ------
    TaskFileError
        One line naming the source, the action, the state and the offending value.

    Examples
    --------
    >>> t = task_from_dict({"format": "jostle-task/1", "name": "coin", "states": ["a", "G"],
    ...                     "goal": ["G"], "actions": {"flip": {"a": {"G": "1/2", "a": "1/2"}}}})
    >>> t
    Task('coin', n_states=2, n_actions=1, goal=1, start=1, sensor='goal')
    """
    src = source
    if not isinstance(d, Mapping):
        raise TaskFileError(f"{src}: a task must be a table/object, got {type(d).__name__}")
    unknown = set(d) - _TOP_KEYS
    if unknown:
        raise TaskFileError(f"{src}: unknown key(s) {_s(sorted(map(str, unknown)))}; "
                            f"expected {sorted(_TOP_KEYS)}")
    for key in ("format", "name", "states", "goal", "actions"):
        if key not in d:
            raise TaskFileError(f"{src}: missing required key {_s(key)}")
    if d["format"] != FORMAT:
        raise TaskFileError(f"{src}: format {_s(d['format'])}; expected {_s(FORMAT)}")
    name = d["name"]
    if not isinstance(name, str) or not name:
        raise TaskFileError(f"{src}: 'name' must be a non-empty string, got {_s(name)}")
    states = _names(d, "states", src)
    sidx = {s: k for k, s in enumerate(states)}
    goal_names = _names(d, "goal", src, known=sidx)
    goal = np.zeros(len(states), dtype=bool)
    goal[[sidx[g] for g in goal_names]] = True
    if "start" in d:
        start_names = _names(d, "start", src, known=sidx)
        start = np.zeros(len(states), dtype=bool)
        start[[sidx[s] for s in start_names]] = True
    else:
        start = ~goal
        if not start.any():
            raise TaskFileError(f"{src}: every state is a goal state; give 'start' explicitly")
    actions = d["actions"]
    if not isinstance(actions, Mapping) or not actions:
        raise TaskFileError(f"{src}: 'actions' must be a non-empty table of actions")
    anames = list(actions)
    cols: tuple[list[int], list[int], list[int], list[int]] = ([], [], [], [])
    probs: list[Fraction] = []
    for ai, an in enumerate(anames):
        table = actions[an]
        if not isinstance(an, str) or not an:
            raise TaskFileError(f"{src}: action name {_s(an)} is not a non-empty string")
        if not isinstance(table, Mapping):
            raise TaskFileError(f"{src}: action {_s(an)} must be a table STATE = outcome, got {_s(table)}")
        for sn, spec in table.items():
            where = f"{src}: action {_s(an)}, state {_s(sn)}"
            if sn not in sidx:
                raise TaskFileError(f"{where}: unknown state {_s(sn)}")
            for ci, row in enumerate(_outcome_rows(spec, where, sidx)):
                tot = sum(row.values(), Fraction(0))
                for t, p in sorted(row.items()):
                    for col, v in zip(cols, (sidx[sn], ai, ci, t)):
                        col.append(v)
                    probs.append(p / tot)
    sensor = _sensor(d, src, states, goal)
    if not cols[0]:
        raise TaskFileError(f"{src}: no action applies in any state")
    # from_coo sorts lexicographically by (state, action, choice, next); carry exact values along
    s_, a_, c_, t_ = (np.asarray(c, dtype=np.int64) for c in cols)
    order = np.lexsort((t_, c_, a_, s_))
    pf = np.array([float(p) for p in probs])
    model = from_coo(len(states), len(anames), s_, a_, c_, t_, pf, state_names=states,
                     action_names=anames)
    # the model inserts stay entries for states without actions; rebuild the exact list to match
    exact_sorted = [probs[i] for i in order]
    exact_full = _align_exact(model, s_[order], a_[order], c_[order], t_[order], exact_sorted)
    task = Task(name, model, goal, start, sensor, exact_full)
    strategies = d.get("strategies", {})
    if not isinstance(strategies, Mapping):
        raise TaskFileError(f"{src}: 'strategies' must be a table of strategies")
    built: dict[str, object] = {}
    for sname, sspec in strategies.items():
        if not isinstance(sspec, Mapping):
            raise TaskFileError(f"{src}: strategy {_s(sname)} must be a table")
        info = sspec.get("information", "state")
        if info not in ("state", "reading"):
            raise TaskFileError(
                f"{src}: strategy {_s(sname)}: information {_s(info)}; expected 'state' or 'reading'")
        body = {k: v for k, v in sspec.items() if k != "information"}
        built[sname] = strategy_from_table(task, sname, info, body, source=src)
    object.__setattr__(task, "strategies", built)
    return task


def _align_exact(model: Any, s: np.ndarray, a: np.ndarray, c: np.ndarray, t: np.ndarray,
                 exact_sorted: list[Fraction]) -> tuple[Fraction, ...]:
    """Exact probabilities in model order (implicit stays get 1)."""
    out: list[Fraction] = []
    k = 0
    for st in range(model.n_states):
        if model.implicit_stay[st]:
            out.append(Fraction(1))
            continue
        lo = int(model.row_ptr[model.pair_ptr[model.state_ptr[st]]])
        hi = int(model.row_ptr[model.pair_ptr[model.state_ptr[st + 1]]])
        out.extend(exact_sorted[k:k + hi - lo])
        k += hi - lo
    return tuple(out)


def _fmt_prob(p: Fraction) -> str | float:
    return str(p) if p.denominator != 1 else float(p)


def task_to_dict(task: Task, *, strategies: Mapping[str, StationaryStrategy] | None = None
                 ) -> dict[str, Any]:
    """The task-file dictionary of ``task`` (inverse of :func:`task_from_dict`).

    Probabilities are written as exact fraction strings when the task carries exact values.
    """
    m = task.model
    names = task.state_names
    exact = task.prob_exact
    actions: dict[str, dict[str, Any]] = {a: {} for a in task.action_names}
    for p in range(m.n_pairs):
        a = int(m.pair_action[p])
        if a == STAY_ACTION:
            continue
        s = int(m.pair_state[p])
        rows = []
        for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
            lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
            rows.append({names[int(m.succ[k])]: (exact[k] if exact else Fraction(float(m.prob[k])))
                         for k in range(lo, hi)})
        nexts = [next(iter(r)) for r in rows]
        if all(len(r) == 1 for r in rows) and len(set(nexts)) == len(nexts):
            spec: Any = nexts[0] if len(nexts) == 1 else nexts
        else:
            dists = [{k: _fmt_prob(v) for k, v in r.items()} for r in rows]
            spec = dists[0] if len(dists) == 1 else dists
        actions[task.action_names[a]][names[s]] = spec
    sensor = task.sensor
    assert sensor is not None
    sens: dict[str, Any] = {"type": sensor.kind}
    if sensor.kind in ("sets", "probabilistic"):
        rd: dict[str, Any] = {}
        for s in range(task.n_states):
            j0, j1 = int(sensor.state_ptr[s]), int(sensor.state_ptr[s + 1])
            if sensor.kind == "sets":
                rd[names[s]] = [sensor.readings[int(sensor.reading[sensor.row_ptr[j]])]
                                for j in range(j0, j1)]
            else:
                lo, hi = int(sensor.row_ptr[j0]), int(sensor.row_ptr[j0 + 1])
                rd[names[s]] = {
                    sensor.readings[int(sensor.reading[k])]: _fmt_prob(
                        sensor.prob_exact[k] if sensor.prob_exact else Fraction(float(sensor.prob[k])))
                    for k in range(lo, hi)}
        sens["readings"] = rd
    out: dict[str, Any] = {
        "format": FORMAT,
        "name": task.name,
        "states": list(names),
        "goal": [names[i] for i in np.flatnonzero(task.goal)],
        "start": [names[i] for i in np.flatnonzero(task.start)],
        "actions": actions,  # an action that applies nowhere stays, as an empty table
        "sensor": sens,
    }
    strats = dict(strategies) if strategies is not None else {
        k: v for k, v in task.strategies.items() if isinstance(v, StationaryStrategy)}
    if strats:
        sd: dict[str, Any] = {}
        for sname, st in strats.items():
            labels = names if st.information == "state" else sensor.readings
            body: dict[str, Any] = {"information": st.information}
            tab = st.table
            for i in range(tab.shape[0]):
                lo, hi = int(tab.indptr[i]), int(tab.indptr[i + 1])
                if lo == hi:
                    continue
                body[labels[i]] = {
                    task.action_names[int(tab.indices[k])]: _fmt_prob(
                        st.table_exact[(i, int(tab.indices[k]))] if st.table_exact
                        else Fraction(float(tab.data[k])))
                    for k in range(lo, hi)}
            sd[sname] = body
        out["strategies"] = sd
    return out
