"""Outcome rows, intervals, L1-ball radii and ambiguity sets of task files; see :mod:`jostle.io.convert`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from jostle._validate import parse_number_text
from jostle._validate import shorten as _s
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io._numbers import (
    DECIMAL_SUM_ATOL,
    _check_sum,
    _fmt_prob,
    _frac,
    _is_decimal,
    _point_row_values,
    _total,
    _valid_probability,
    parse_probability,
)
from jostle.model.ambiguity import AmbiguitySet, IntervalSet, L1BallSet
from jostle.model.sparse import STAY_ACTION

__all__ = ["parse_radius"]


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
