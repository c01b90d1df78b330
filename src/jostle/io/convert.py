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
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from typing import Any

import numpy as np

from jostle._validate import is_decimal_text, parse_number_text
from jostle._validate import shorten as _s
from jostle.errors import ModelValidationError, TaskFileError
from jostle.model.ambiguity import AmbiguitySet, IntervalSet, L1BallSet
from jostle.model.builders import from_coo
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import SENSOR_KINDS, Sensor, Task
from jostle.strategy.tabular import StationaryStrategy, strategy_from_table

__all__ = ["FORMAT", "parse_probability", "parse_radius", "task_and_sets_from_dict",
           "task_from_dict", "task_to_dict"]

FORMAT = "jostle-task/1"
_TOP_KEYS = {"format", "name", "states", "goal", "start", "actions", "sensor", "strategies",
             "description", "radius"}


#: Tolerance on the sum of a distribution written with decimals (fractions must sum to exactly 1).
DECIMAL_SUM_ATOL = Fraction(1, 10**9)


#: Smallest positive probability accepted (below it float64 loses the value).
_TINY = Fraction(1, 10**300)


def _is_decimal(x: object) -> bool:
    """Whether a probability is written as a decimal (a float, or a string like "0.3")."""
    return isinstance(x, float) or (isinstance(x, str) and _is_decimal_text(x))


@lru_cache(maxsize=1 << 16)
def _is_decimal_text(x: str) -> bool:
    return is_decimal_text(x)


@lru_cache(maxsize=1 << 14)
def _point_row_values(values: tuple[object, ...]
                      ) -> tuple[tuple[Fraction, ...], bool, Fraction] | None:
    """(probabilities, any decimal?, exact sum) of a row's raw values, or None when a value is
    not a plain valid number or text (the caller then parses entry by entry, with locations).

    Cached on the raw values: a large file repeats the same few rows (a corridor's 10^5 rows are
    one row), and hashing the texts is far cheaper than exact arithmetic on every row.
    """
    fr: list[Fraction] = []
    dec = False
    for p in values:
        if type(p) is not str and type(p) is not float:
            return None
        f = _valid_probability(p)
        if f is None:
            return None
        fr.append(f)
        dec = dec or _is_decimal(p)
    return tuple(fr), dec, sum(fr, Fraction(0))


@lru_cache(maxsize=1 << 16)
def _total(values: tuple[Fraction, ...]) -> Fraction:
    """Exact sum of a row's probabilities (cached: large files repeat the same rows)."""
    return sum(values, Fraction(0))


@lru_cache(maxsize=1 << 16)
def _valid_probability(x: str | float) -> Fraction | None:
    """The probability a text or float denotes when it is valid, else None (cached; the caller
    then re-parses it with its location for the one-line error)."""
    try:
        if isinstance(x, float):
            if not math.isfinite(x):
                return None
            val = _float_fraction(x)
        else:
            val = _text_fraction(x)
    except TaskFileError:
        return None
    if val < 0 or val > 1 or (0 < val < _TINY):
        return None
    return val


@lru_cache(maxsize=1 << 16)
def _text_fraction(x: str) -> Fraction:
    """:func:`parse_number_text` of ``x`` without a location (cached; errors are not)."""
    return parse_number_text(x, "", what="fraction", error=TaskFileError)


@lru_cache(maxsize=1 << 16)
def _float_fraction(x: float) -> Fraction:
    """A float as the Fraction of its shortest decimal representation (cached)."""
    return Fraction(repr(x))


def parse_probability(x: object, where: str) -> Fraction:
    """A probability from a number or an exact fraction string ("1/3"), as a Fraction.

    Floats are read through their shortest decimal representation, so ``0.1`` is exactly 1/10.
    Strings follow jostle's strict number grammar (:func:`jostle._validate.parse_number_text`:
    ASCII digits, no underscores, exponents within ±400, at most 100 characters).
    """
    if type(x) is str or type(x) is float:  # the common case, cached (checks included)
        ok = _valid_probability(x)
        if ok is not None:
            return ok
    if isinstance(x, bool):
        raise TaskFileError(f"{where}: probability {_s(x)} is a boolean; expected a number or \"p/q\"")
    if isinstance(x, int):
        if x.bit_length() > 64:
            raise TaskFileError(f"{where}: probability {_s(x, 60)} exceeds 1")
        val = Fraction(x)
    elif isinstance(x, float):
        if not math.isfinite(x):
            raise TaskFileError(f"{where}: probability {_s(x)} is not finite")
        val = _float_fraction(x)
    elif isinstance(x, str):
        try:  # the same text recurs across a large file ("3/5" 10^5 times): parse it once
            val = _text_fraction(x)
        except TaskFileError:
            val = parse_number_text(x, where, what="fraction", error=TaskFileError)
    else:
        raise TaskFileError(f"{where}: probability {_s(x)} is not a number or fraction string")
    if val < 0:
        raise TaskFileError(f"{where}: probability {_s(x)} is negative")
    if val > 1:
        raise TaskFileError(f"{where}: probability {_s(x)} exceeds 1")
    if val > 0 and val < _TINY:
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


@dataclass
class _Row:
    """One row of an (action, state) entry as written.

    ``nominal`` holds the point distribution's positive entries (not yet normalised);
    ``bounds`` holds ``(lower, upper)`` for every listed successor, zeros included (for a point
    row the normalised ``(p, p)``); ``interval`` says whether some entry was written as an
    interval.
    """

    nominal: dict[int, Fraction]
    bounds: dict[int, tuple[Fraction, Fraction]]
    interval: bool = False
    #: the exact sum of ``nominal`` when the builder knows it (None: sum it)
    total: Fraction | None = None


def _point_row(j: int) -> _Row:
    return _Row({j: Fraction(1)}, {j: (Fraction(1), Fraction(1))})


def _interval_entry(p: list[Any], where: str) -> tuple[Fraction, Fraction | None, Fraction, bool]:
    """``[lower, upper]`` or ``[lower, nominal, upper]`` -> (lower, nominal or None, upper, decimal)."""
    if len(p) not in (2, 3):
        n = f"{len(p)} entr{'y' if len(p) == 1 else 'ies'}"
        raise TaskFileError(f"{where}: interval {_s(p, 80)} has {n}; expected [lower, upper] or "
                            "[lower, nominal, upper]")
    parts = ("lower bound", "upper bound") if len(p) == 2 else ("lower bound", "nominal",
                                                               "upper bound")
    vals = [parse_probability(x, f"{where}, {part}") for x, part in zip(p, parts, strict=True)]
    lo, hi = vals[0], vals[-1]
    mid = vals[1] if len(vals) == 3 else None
    if lo > hi:
        raise TaskFileError(f"{where}: interval {_s(p, 80)}: lower bound {_frac(lo)} exceeds upper "
                            f"bound {_frac(hi)}")
    decimal = any(_is_decimal(x) for x in p)
    tol = DECIMAL_SUM_ATOL if decimal else Fraction(0)
    if mid is not None and not lo - tol <= mid <= hi + tol:
        raise TaskFileError(f"{where}: interval {_s(p, 80)}: nominal {_frac(mid)} outside "
                            f"[{_frac(lo)}, {_frac(hi)}]")
    return lo, mid, hi, decimal


#: Longest fraction text of a nominal kept exact (longer ones are rounded, see :func:`_settle`).
_NOMINAL_CHARS = 40


def _settle(nom: dict[int, Fraction], entries: dict[int, tuple[Fraction, Fraction | None, Fraction]]
            ) -> dict[int, Fraction]:
    """A nominal summing to exactly 1, inside the intervals when the set is exactly non-empty.

    Kept as is when it already sums to 1 with short fractions (at most :data:`_NOMINAL_CHARS`
    characters: what files of exact fractions give).  Otherwise (decimal bounds, whose centre has
    huge denominators, or decimals summing to 1 only within 1e-9) each entry is rounded to the
    float64 decimal nearest and clipped into its interval, and the residual ``1 - sum`` is moved
    into the entries with the most room first.  So the nominal row needs no renormalisation and a
    written file reads back to the same nominal.
    """
    lo = {j: e[0] for j, e in entries.items()}
    hi = {j: e[2] for j, e in entries.items()}
    if sum(nom.values(), Fraction(0)) == 1 and all(
            len(str(q)) <= _NOMINAL_CHARS and lo[j] <= q <= hi[j] for j, q in nom.items()):
        return nom
    out = {j: min(max(Fraction(repr(float(q))), lo[j]), hi[j]) for j, q in nom.items()}
    d = 1 - sum(out.values(), Fraction(0))
    if d > 0:
        for j in sorted(out, key=lambda j: (out[j] - hi[j], j)):  # most room first
            step = min(d, max(hi[j] - out[j], Fraction(0)))
            out[j] += step
            d -= step
    elif d < 0:
        for j in sorted(out, key=lambda j: (lo[j] - out[j], j)):
            step = min(-d, max(out[j] - lo[j], Fraction(0)))
            out[j] -= step
            d += step
    if d != 0:  # the set is empty but within the decimal tolerance: the sum still must be 1
        j = max(out, key=lambda j: (out[j], -j))
        out[j] = max(out[j] + d, Fraction(0))
    return out


def _interval_row(entries: dict[int, tuple[Fraction, Fraction | None, Fraction]], decimal: bool,
                  w: str) -> _Row:
    """Check an interval row's set is non-empty and pick its nominal distribution.

    The nominal is the written one when every interval gives ``[lower, nominal, upper]`` (point
    entries count as their own nominal), else the centre ``l + (u - l) (1 - sum l) / sum (u - l)``
    (the lower bounds plus the free mass spread in proportion to each interval's width: a member
    of the set, and :meth:`IntervalSet.center`).
    """
    sl = sum((e[0] for e in entries.values()), Fraction(0))
    su = sum((e[2] for e in entries.values()), Fraction(0))
    tol = DECIMAL_SUM_ATOL if decimal else Fraction(0)
    how = " within 1e-9 (decimals)" if decimal else ""
    if sl > 1 + tol:
        raise TaskFileError(f"{w}: lower bounds sum to {float(sl)!r} ({_frac(sl)}); expected at "
                            f"most 1{how}: no distribution fits the intervals")
    if su < 1 - tol:
        raise TaskFileError(f"{w}: upper bounds sum to {float(su)!r} ({_frac(su)}); expected at "
                            f"least 1{how}: no distribution fits the intervals")
    given = [e[1] for e in entries.values()]
    if all(g is not None for g in given):
        nom = {j: e[1] for j, e in entries.items() if e[1] is not None}
        _check_sum(sum(nom.values(), Fraction(0)), decimal, w, "nominal probabilities")
    elif any(g is not None and e[0] != e[2] for g, e in zip(given, entries.values(), strict=True)):
        raise TaskFileError(f"{w}: some intervals give a nominal ([lower, nominal, upper]) and "
                            "others do not ([lower, upper]); give it for every interval or none")
    elif sl >= 1:
        nom = {j: e[0] / sl for j, e in entries.items()}
    elif su <= 1:
        nom = {j: e[2] / su for j, e in entries.items()}
    else:
        frac = (1 - sl) / (su - sl)
        nom = {j: e[0] + (e[2] - e[0]) * frac for j, e in entries.items()}
    nom = _settle(nom, entries)
    # a nominal below what float64 represents is dropped from the point row (it stays in the set)
    nominal = {j: q for j, q in nom.items() if q > 0 and float(q) > 0}
    if not nominal:  # cannot happen for a non-empty set; be safe
        raise TaskFileError(f"{w}: the nominal distribution is empty")
    return _Row(nominal, {j: (e[0], e[2]) for j, e in entries.items()}, True)


def _outcome_rows(spec: object, where: str, sidx: dict[str, int]) -> list[_Row]:
    """Rows of one (action, state) entry: a list of distributions {next: p} (with their sets)."""

    def state_of(name: object) -> int:
        if not isinstance(name, str):
            raise TaskFileError(f"{where}: next state {_s(name)} is not a state name")
        if name not in sidx:
            raise TaskFileError(f"{where}: unknown next state {_s(name)}")
        return sidx[name]

    def dist(d: Mapping[str, Any], w: str) -> _Row:
        if not d:
            raise TaskFileError(f"{w}: empty distribution")
        vals = tuple(d.values())
        plain = all(type(p) is str or type(p) is float for p in vals)
        row = _point_row_values(vals) if plain else None
        if row is not None:  # every value a valid number, seen before or now cached
            fr, dec_row, tot_row = row
            js = [state_of(k) for k in d]
            if len(set(js)) == len(js):
                _check_sum(tot_row, dec_row, w)
                out0 = {j: f for j, f in zip(js, fr) if f}
                if tot_row == 1:
                    return _Row(out0, {j: (f, f) for j, f in zip(js, fr)}, total=tot_row)
                return _Row(out0, {j: (f / tot_row, f / tot_row) for j, f in zip(js, fr)},
                            total=tot_row)
        entries: dict[int, tuple[Fraction, Fraction | None, Fraction]] = {}
        decimal = False
        interval = False
        for k, p in d.items():
            j = state_of(k)
            fast = _valid_probability(p) if type(p) is str or type(p) is float else None
            mid: Fraction | None
            if fast is not None:  # the common case: no location string is built
                lo = hi = mid = fast
                dec = _is_decimal(p)
            elif isinstance(p, list):
                lo, mid, hi, dec = _interval_entry(p, f"{w}, next state {_s(k)}")
                interval = True
            else:
                lo = hi = parse_probability(p, f"{w}, next state {_s(k)}")
                mid, dec = lo, _is_decimal(p)
            decimal = decimal or dec
            entries[j] = (lo, mid, hi)
        if interval:
            return _interval_row(entries, decimal, w)
        out = {j: e[0] for j, e in entries.items() if e[0]}
        tot = _total(tuple(out.values()))
        _check_sum(tot, decimal, w)
        if tot == 1:  # exact: no renormalising division (Fraction division is the slow part)
            return _Row(out, {j: (e[0], e[0]) for j, e in entries.items()}, total=tot)
        return _Row(out, {j: (e[0] / tot, e[0] / tot) for j, e in entries.items()}, total=tot)

    if isinstance(spec, str):
        return [_point_row(state_of(spec))]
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
            return [_point_row(state_of(x)) for x in spec]
        if all(isinstance(x, Mapping) for x in spec):
            return [dist(x, f"{where}, distribution {i}") for i, x in enumerate(spec)]
        raise TaskFileError(
            f"{where}: {_s(spec)} mixes state names and distributions; expected a list of state "
            "names (non-deterministic) or a list of distributions (partial adversary)")
    raise TaskFileError(
        f"{where}: outcome {_s(spec)} is not a state name, a list of states, a distribution or a "
        "list of distributions")


def parse_radius(x: object, where: str) -> Fraction:
    """An L1-ball radius in ``[0, 2]`` from a number or an exact fraction string, as a Fraction.

    Same number grammar as :func:`parse_probability`; 2 is the largest L1 distance between two
    distributions (a ball of radius 2 is the whole simplex over the row's successors).

    Raises
    ------
    TaskFileError
        One line naming ``where`` and the value.
    """
    if isinstance(x, bool) or not isinstance(x, int | float | str):
        raise TaskFileError(f"{where}: radius {_s(x)} is not a number or fraction string")
    if isinstance(x, int):
        if x.bit_length() > 64:
            raise TaskFileError(f"{where}: radius {_s(x, 60)} outside [0, 2]")
        val = Fraction(x)
    elif isinstance(x, float):
        if not math.isfinite(x):
            raise TaskFileError(f"{where}: radius {_s(x)} is not finite")
        val = Fraction(repr(x))
    else:
        val = parse_number_text(x, where, what="radius", error=TaskFileError)
    if not 0 <= val <= 2:
        raise TaskFileError(f"{where}: radius {_s(x)} outside [0, 2]; expected an L1 distance "
                            "between distributions (2 covers the whole simplex)")
    return val


def _radii(d: Mapping[str, Any], src: str, actions: Mapping[str, Any],
           n_rows: dict[tuple[str, str], int]) -> dict[tuple[str, str], list[Fraction]]:
    """``radius.ACTION.STATE = r`` (or a list, one per distribution) -> {(action, state): radii}."""
    spec = d.get("radius", {})
    if not isinstance(spec, Mapping):
        raise TaskFileError(f"{src}: 'radius' must be a table radius.ACTION.STATE = r, got "
                            f"{_s(spec)}")
    out: dict[tuple[str, str], list[Fraction]] = {}
    for an, table in spec.items():
        if an not in actions:
            raise TaskFileError(f"{src}: radius names unknown action {_s(an)}")
        if not isinstance(table, Mapping):
            raise TaskFileError(f"{src}: radius.{an} must be a table STATE = r, got {_s(table)}")
        for sn, r in table.items():
            where = f"{src}: radius of action {_s(an)}, state {_s(sn)}"
            k = n_rows.get((an, sn))
            if k is None:
                raise TaskFileError(f"{where}: action {_s(an)} has no outcome at state {_s(sn)}")
            if isinstance(r, list):
                if len(r) != k:
                    raise TaskFileError(f"{where}: {len(r)} radii for {k} distribution(s); give "
                                        "one radius, or one per distribution")
                out[(an, sn)] = [parse_radius(x, f"{where}, distribution {i}")
                                 for i, x in enumerate(r)]
            else:
                out[(an, sn)] = [parse_radius(r, where)] * k
    return out


def _ambiguity(model: Any, rows: dict[tuple[int, int, int], _Row],
               radii: dict[tuple[int, int], list[Fraction]] | None) -> AmbiguitySet:
    """The sets parallel to ``model``'s rows (implicit stays: the point mass on the state).

    Intervals (``radii is None``): each row over its listed successors, ``[p, p]`` for point
    entries.  L1 balls: centre = the row's normalised distribution over its listed successors
    (zeros included), radius from ``radii`` (0 where none is given).
    """
    row_ptr = [0]
    succ: list[int] = []
    a_col: list[float] = []
    b_col: list[float] = []
    radius: list[float] = []
    for p in range(model.n_pairs):
        s, a = int(model.pair_state[p]), int(model.pair_action[p])
        for ci in range(int(model.pair_ptr[p + 1]) - int(model.pair_ptr[p])):
            if a == STAY_ACTION:
                items: list[tuple[int, float, float]] = [(s, 1.0, 1.0)]
                r = 0.0
            else:
                row = rows[(s, a, ci)]
                if radii is None:
                    items = [(j, float(lo), float(hi)) for j, (lo, hi) in sorted(row.bounds.items())]
                else:
                    tot = sum(row.nominal.values(), Fraction(0))
                    items = [(j, float(row.nominal.get(j, Fraction(0)) / tot), 0.0)
                             for j in sorted(row.bounds)]
                rl = radii.get((s, a)) if radii is not None else None
                r = float(rl[ci]) if rl else 0.0
            for j, x, y in items:
                succ.append(j)
                a_col.append(x)
                b_col.append(y)
            row_ptr.append(len(succ))
            radius.append(r)
    n = model.n_states
    if radii is None:
        return IntervalSet(n, np.array(row_ptr), np.array(succ), np.array(a_col), np.array(b_col))
    return L1BallSet(n, np.array(row_ptr), np.array(succ), np.array(a_col), np.array(radius))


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
    if not cols[0]:
        raise TaskFileError(f"{src}: no action applies in any state")
    # from_coo sorts lexicographically by (state, action, choice, next); carry exact values along
    s_, a_, c_, t_ = (np.asarray(c, dtype=np.int64) for c in cols)
    order = np.lexsort((t_, c_, a_, s_))
    pf = np.array([p.numerator / p.denominator for p in probs])  # float(p), without a call
    model = from_coo(len(states), len(anames), s_, a_, c_, t_, pf, state_names=states,
                     action_names=anames)
    # the model inserts stay entries for states without actions; rebuild the exact list to match
    exact_sorted = [probs[i] for i in order]
    exact_full = _align_exact(model, s_[order], a_[order], c_[order], t_[order], exact_sorted)
    task = Task(name, model, goal, start, sensor, exact_full)
    aset: AmbiguitySet | None = None
    if first_interval is not None or radii:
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


def _set_row(aset: AmbiguitySet, r: int, nominal: dict[int, Fraction], names: tuple[str, ...],
             where: str) -> tuple[dict[str, Any] | None, float]:
    """Row ``r`` of ``aset`` in task-file form: ``(entries or None when it is the point row, radius)``.

    Interval entries are ``[lower, nominal, upper]`` (floats, the nominal exact), degenerate
    ones the nominal alone; an L1 row lists the nominal over the ball's successors, zeros
    included.
    """
    lo, hi = int(aset.row_ptr[r]), int(aset.row_ptr[r + 1])
    succ = [int(j) for j in aset.succ[lo:hi]]
    missing = sorted(set(nominal) - set(succ))
    if missing:
        raise ModelValidationError(f"{where}: next state {_s(names[missing[0]])} has nominal "
                                   f"probability {float(nominal[missing[0]])!r} but is not a "
                                   "successor of the ambiguity set's row")
    if isinstance(aset, L1BallSet):
        c = aset.center_prob[lo:hi]
        for j, cj in zip(succ, c, strict=True):
            if abs(float(cj) - float(nominal.get(j, Fraction(0)))) > 1e-12:
                raise ModelValidationError(
                    f"{where}, next state {_s(names[j])}: the L1 ball's centre {float(cj)!r} "
                    f"differs from the nominal {float(nominal.get(j, Fraction(0)))!r}; the task "
                    "file's ball is centred on the nominal distribution")
        r_ = min(float(aset.radius[r]), 2.0)  # a radius >= 2 is the whole simplex
        if succ == sorted(nominal):
            return None, r_
        return {names[j]: _fmt_prob(nominal.get(j, Fraction(0))) for j in succ}, r_
    out: dict[str, Any] = {}
    plain = succ == sorted(nominal)
    for k, j in zip(range(lo, hi), succ, strict=True):
        lk, uk = float(aset.lower[k]), float(aset.upper[k])
        q = nominal.get(j, Fraction(0))
        if not lk - 1e-9 <= float(q) <= uk + 1e-9:  # the reader's tolerance for decimals
            raise ModelValidationError(
                f"{where}, next state {_s(names[j])}: nominal {float(q)!r} outside the interval "
                f"[{lk!r}, {uk!r}]")
        if lk == uk == float(q):
            out[names[j]] = _fmt_prob(q)
        else:
            plain = False
            # a bound equal (in float64) to the nominal is written as the nominal itself, so the
            # reader's exact check lower <= nominal <= upper holds for the same floats
            fq = _fmt_prob(q)
            out[names[j]] = [fq if lk == float(q) else lk, fq, fq if uk == float(q) else uk]
    return (None if plain else out), 0.0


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
