"""Pure conversion between task dictionaries (the task-file shape) and :class:`Task`.

The shape (``format = "jostle-task/1"``) is documented in ``docs/taskfile.md`` with a JSON Schema
shipped as ``jostle/schemas/jostle-task-1.schema.json``.  Validation is complete before anything is
built: a bad entry raises :class:`~jostle.errors.TaskFileError` with one line naming the source
(file), the action, the state and the offending value; nothing is partially loaded.

A task file may also give **ambiguity sets** (issue 17): a successor written as an interval
``open = ["1/10", "3/10"]`` (or ``[lower, nominal, upper]``) makes its row an interval row, and a
top-level table ``radius.ACTION.STATE = r`` makes the rows of that state-action L1 balls of radius
``r`` around the written distribution.  :func:`task_and_sets_from_dict` returns the task (its rows
are the nominal distributions) with the :class:`~jostle.model.ambiguity.IntervalSet` or
:class:`~jostle.model.ambiguity.L1BallSet` parallel to its model's rows; :func:`task_from_dict`
returns the task alone.  The syntax is documented in ``docs/taskfile.md``.

The parsing helpers live in :mod:`jostle.io._numbers` (numbers, probabilities, sums) and
:mod:`jostle.io._sets` (outcome rows, intervals, radii, ambiguity sets); this module re-exports
their public names.
"""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction
from typing import Any

import numpy as np

from jostle._validate import shorten as _s
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io._bulk import interval_rows, interval_set, point_rows
from jostle.io._numbers import DECIMAL_SUM_ATOL as DECIMAL_SUM_ATOL
from jostle.io._numbers import _check_sum, _fmt_prob, _is_decimal, parse_probability
from jostle.io._sets import _ambiguity, _outcome_rows, _radii, _Row, _set_row, parse_radius
from jostle.model.ambiguity import AmbiguitySet, L1BallSet
from jostle.model.builders import from_coo
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import SENSOR_KINDS, Sensor, Task
from jostle.strategy.tabular import StationaryStrategy, strategy_from_table

__all__ = ["FORMAT", "parse_probability", "parse_radius", "task_and_sets_from_dict",
           "task_from_dict", "task_to_dict"]

FORMAT = "jostle-task/1"
_TOP_KEYS = {"format", "name", "states", "goal", "start", "actions", "sensor", "strategies",
             "description", "radius"}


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

    A document with ambiguity sets (intervals, ``radius``) gives its nominal task; the sets are
    validated all the same (see :func:`task_and_sets_from_dict`).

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
    return task_and_sets_from_dict(d, source=source)[0]


def task_and_sets_from_dict(d: Mapping[str, Any], *, source: str = "<dict>"
                            ) -> tuple[Task, AmbiguitySet | None]:
    """Build a :class:`Task` and its ambiguity sets from a task-file dictionary.

    Parameters
    ----------
    d : mapping
        The parsed TOML/JSON document.
    source : str
        Name used in error messages (the file path).

    Returns
    -------
    (Task, IntervalSet or L1BallSet or None)
        The task, whose rows are the nominal distributions, and the sets parallel to
        ``task.model``'s rows: an :class:`IntervalSet` when some successor is written as an
        interval (point entries and point rows are the degenerate intervals ``[p, p]``), an
        :class:`L1BallSet` when the document has a ``radius`` table (state-actions without a
        radius get radius 0), ``None`` for a point task.  Implicit stay rows (goal states, dead
        ends) are the point mass on their state.

    Raises
    ------
    TaskFileError
        One line naming the source, the action, the state and the offending value: an interval
        with ``lower > upper`` or a bound outside ``[0, 1]``, a row whose lower bounds sum above 1
        or upper bounds below 1 (exactly for fractions, within 1e-9 for decimals), a radius
        outside ``[0, 2]``, a nominal outside its interval, nominals given for some intervals of
        a row but not others, or intervals and radii in one document.

    Notes
    -----
    The nominal distribution of an interval row is the written one when every interval is
    ``[lower, nominal, upper]``; otherwise the set's centre ``l_i + (u_i - l_i) (1 - sum l) /
    sum (u - l)`` (exact fractions), a member of the set; with decimal bounds it is rounded to
    float64 decimals and its residual moved to where the intervals leave room, so it sums to
    exactly 1 inside the set (``_settle``).  An L1 ball's centre is the written
    distribution, over the successors listed (zeros included: the ball ranges over them).

    Examples
    --------
    >>> t, s = task_and_sets_from_dict({"format": "jostle-task/1", "name": "coin",
    ...     "states": ["a", "G"], "goal": ["G"],
    ...     "actions": {"flip": {"a": {"G": ["1/4", "3/4"], "a": ["1/4", "3/4"]}}}})
    >>> s
    IntervalSet(n_states=2, n_rows=2, nnz=3)
    >>> [str(p) for p in t.prob_exact]
    ['1/2', '1/2', '1']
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
    set_rows: dict[tuple[int, int, int], _Row] = {}
    n_rows: dict[tuple[str, str], int] = {}
    first_interval: str | None = None
    # plain distributions only (the common large file): one pass, exact arithmetic per distinct
    # row; anything else (or any error) is read by the general loop below
    bulk = point_rows(actions, sidx) if "radius" not in d else None
    bulk_sets = None
    if bulk is None and "radius" not in d:
        both = interval_rows(actions, sidx)
        if both is not None:
            bulk, bulk_sets = both
            first_interval = f"{src}: intervals"
    for ai, an in enumerate(anames if bulk is None else ()):
        table = actions[an]
        if not isinstance(an, str) or not an:
            raise TaskFileError(f"{src}: action name {_s(an)} is not a non-empty string")
        if not isinstance(table, Mapping):
            raise TaskFileError(f"{src}: action {_s(an)} must be a table STATE = outcome, got {_s(table)}")
        for sn, spec in table.items():
            where = f"{src}: action {_s(an)}, state {_s(sn)}"
            if sn not in sidx:
                raise TaskFileError(f"{where}: unknown state {_s(sn)}")
            rows = _outcome_rows(spec, where, sidx)
            n_rows[(an, sn)] = len(rows)
            for ci, row in enumerate(rows):
                set_rows[(sidx[sn], ai, ci)] = row
                if row.interval and first_interval is None:
                    first_interval = where
                tot = row.total if row.total is not None else sum(row.nominal.values(),
                                                                      Fraction(0))
                si = sidx[sn]
                for t, p in sorted(row.nominal.items()):
                    cols[0].append(si)
                    cols[1].append(ai)
                    cols[2].append(ci)
                    cols[3].append(t)
                    probs.append(p if tot == 1 else p / tot)
    radii = _radii(d, src, actions, n_rows)
    if radii and first_interval is not None:
        an, sn = next(iter(radii))
        raise TaskFileError(
            f"{first_interval}: intervals in a task with L1-ball radii (radius of action "
            f"{_s(an)}, state {_s(sn)}); a task's sets are all intervals or all L1 balls")
    sensor = _sensor(d, src, states, goal)
    if bulk is not None:
        s_, a_, c_, t_, probs, pf = bulk
    else:
        if not cols[0]:
            raise TaskFileError(f"{src}: no action applies in any state")
        s_, a_, c_, t_ = (np.asarray(c, dtype=np.int64) for c in cols)
        pf = np.array([p.numerator / p.denominator for p in probs])  # float(p), without a call
    # from_coo sorts lexicographically by (state, action, choice, next); carry exact values along
    order = np.lexsort((t_, c_, a_, s_))
    model = from_coo(len(states), len(anames), s_, a_, c_, t_, pf, state_names=states,
                     action_names=anames)
    # the model inserts stay entries for states without actions; rebuild the exact list to match
    exact_sorted = [probs[i] for i in order]
    exact_full = _align_exact(model, s_[order], a_[order], c_[order], t_[order], exact_sorted)
    task = Task(name, model, goal, start, sensor, exact_full)
    aset: AmbiguitySet | None = None
    if bulk_sets is not None:
        aset = interval_set(model, bulk_sets)
    if aset is None and (first_interval is not None or radii):
        rad = None if first_interval is not None else {
            (sidx[sn], anames.index(an)): r for (an, sn), r in radii.items()}
        aset = _ambiguity(model, set_rows, rad)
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
    return task, aset


def _align_exact(model: Any, s: np.ndarray, a: np.ndarray, c: np.ndarray, t: np.ndarray,
                 exact_sorted: list[Fraction]) -> tuple[Fraction, ...]:
    """Exact probabilities in model order (implicit stays get 1).

    The model's entries are the given ones in sorted order with one stay entry inserted for each
    state without actions, so the given list fills every other position in order.
    """
    stay = np.asarray(model.implicit_stay, dtype=bool)
    if not stay.any():
        return tuple(exact_sorted)
    lo = model.row_ptr[model.pair_ptr[model.state_ptr[:-1]]]
    hi = model.row_ptr[model.pair_ptr[model.state_ptr[1:]]]
    is_stay = np.repeat(stay, hi - lo)
    out = np.empty(len(is_stay), dtype=object)
    out[is_stay] = Fraction(1)
    given = np.empty(len(exact_sorted), dtype=object)
    given[:] = exact_sorted
    out[~is_stay] = given
    return tuple(out.tolist())


def task_to_dict(task: Task, *, strategies: Mapping[str, StationaryStrategy] | None = None,
                 ambiguity: AmbiguitySet | None = None, description: str | None = None
                 ) -> dict[str, Any]:
    """The task-file dictionary of ``task`` (inverse of :func:`task_from_dict`).

    Probabilities are written as exact fraction strings when the task carries exact values.

    Parameters
    ----------
    task : Task
    strategies : mapping, optional
        Strategies to write (default: the task's stationary ones).
    ambiguity : IntervalSet or L1BallSet, optional
        Sets parallel to ``task.model``'s rows, written inline (inverse of
        :func:`task_and_sets_from_dict`): interval entries as ``[lower, nominal, upper]``
        (bounds as floats, exactly as stored), an L1 ball as its row's distribution over the
        ball's successors (zeros included) and ``radius.ACTION.STATE`` (``min(r, 2)``: a ball of
        radius 2 is already the whole simplex).  Every non-stay row of an L1 task gets a radius.
    description : str, optional
        Free text written as ``description``.

    Raises
    ------
    ModelValidationError
        When ``ambiguity`` does not parallel the model's rows, a nominal probability lies
        outside its row's set, or an L1 ball's centre differs from the nominal row.
    """
    m = task.model
    names = task.state_names
    exact = task.prob_exact
    if ambiguity is not None and (ambiguity.n_rows != m.n_rows
                                  or ambiguity.n_states != m.n_states):
        raise ModelValidationError(
            f"ambiguity set has {ambiguity.n_rows} rows over {ambiguity.n_states} states; the "
            f"task's model has {m.n_rows} rows over {m.n_states} states")
    actions: dict[str, dict[str, Any]] = {a: {} for a in task.action_names}
    radius: dict[str, dict[str, Any]] = {}
    for p in range(m.n_pairs):
        a = int(m.pair_action[p])
        if a == STAY_ACTION:
            continue
        s = int(m.pair_state[p])
        rows = []
        set_rows: list[dict[str, Any] | None] = []
        radii: list[float] = []
        for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
            lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
            nominal = {int(m.succ[k]): (exact[k] if exact else Fraction(float(m.prob[k])))
                       for k in range(lo, hi)}
            rows.append({names[j]: v for j, v in nominal.items()})
            if ambiguity is not None:
                where = (f"action {_s(task.action_names[a])}, state {_s(names[s])}, "
                         f"distribution {r - int(m.pair_ptr[p])}")
                sr, rad = _set_row(ambiguity, r, nominal, names, where)
                set_rows.append(sr)
                radii.append(rad)
        nexts = [next(iter(r)) for r in rows]
        if any(sr is not None for sr in set_rows):
            dists = [sr if sr is not None else {k: _fmt_prob(v) for k, v in r.items()}
                     for sr, r in zip(set_rows, rows, strict=True)]
            spec: Any = dists[0] if len(dists) == 1 else dists
        elif all(len(r) == 1 for r in rows) and len(set(nexts)) == len(nexts):
            spec = nexts[0] if len(nexts) == 1 else nexts
        else:
            dists = [{k: _fmt_prob(v) for k, v in r.items()} for r in rows]
            spec = dists[0] if len(dists) == 1 else dists
        actions[task.action_names[a]][names[s]] = spec
        if isinstance(ambiguity, L1BallSet):
            radius.setdefault(task.action_names[a], {})[names[s]] = (
                radii[0] if len(set(radii)) == 1 else radii)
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
    if description is not None:
        out = {**{k: out[k] for k in ("format", "name")}, "description": str(description),
               **{k: v for k, v in out.items() if k not in ("format", "name")}}
    if radius:
        out["radius"] = radius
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
