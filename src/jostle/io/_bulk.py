"""Bulk reading of point rows (entry module: :mod:`jostle.io.convert`), issue 12 item 7.

A large task file is almost always a table of plain distributions ``STATE = {NEXT = p, ...}``
whose few distinct value rows repeat (a corridor's 10^5 rows are one row).  This path reads such
a table with one dictionary lookup per entry and the exact arithmetic once per distinct row; it
gives up (returns None) on anything else -- an interval, a list of outcomes, a name it does not
know, a value it cannot read, a row that does not sum to 1 -- and the general path then reads
the whole table again, entry by entry, with its one-line error naming the entry.  What it
returns is exactly what the general path builds for the same table (the rows' entries, the
exact probabilities normalised as there, zero entries dropped), so the two cannot disagree on
a file both accept: ``tests/io/test_bulk.py`` holds them equal.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from fractions import Fraction
from functools import lru_cache
from itertools import compress
from typing import Any

import numpy as np

from jostle.errors import TaskFileError
from jostle.io._numbers import (
    DECIMAL_SUM_ATOL,
    _is_decimal,
    _plain,
    _plain_or_interval,
    _point_row_values,
    _valid_probability,
)

__all__: list[str] = []


class _Decline(Exception):
    """A table the bulk readers do not read (the general reader then does)."""


def _tables(actions: Mapping[str, Any], sidx: dict[str, int]
            ) -> Iterator[tuple[int, int, dict[str, Any]]]:
    """``(action index, state index, distribution)`` of every entry of an ``actions`` table of
    distributions, raising :class:`_Decline` on a bad action name, table, state or outcome."""
    for ai, an in enumerate(actions):
        table = actions[an]
        if not isinstance(an, str) or not an or type(table) is not dict:
            raise _Decline
        for sn, spec in table.items():
            si = sidx.get(sn)
            if si is None or type(spec) is not dict or not spec:
                raise _Decline
            yield ai, si, spec


def _row_entry(vals: tuple[object, ...]) -> tuple[tuple[Fraction, ...], tuple[float, ...]] | None:
    """Normalised exact and float probabilities of one distinct value row, or None."""
    if not _plain(vals):
        return None
    r = _point_row_values(vals)
    if r is None:
        return None
    fr, dec, tot = r
    if not (tot == 1 or (dec and abs(tot - 1) <= DECIMAL_SUM_ATOL)):
        return None
    if tot != 1:
        fr = tuple(f / tot for f in fr)
    return fr, tuple(f.numerator / f.denominator for f in fr)


def point_rows(actions: Mapping[str, Any], sidx: dict[str, int]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[Fraction],
                          np.ndarray] | None:
    """``(state, action, choice, next, exact probabilities, float probabilities)`` per entry of
    an ``actions`` table made only of plain distributions, or None (see the module notes)."""
    row_s: list[int] = []
    row_a: list[int] = []
    lens: list[int] = []
    names: list[object] = []
    exact: list[Fraction] = []
    floats: list[float] = []
    cache: dict[tuple[object, ...], tuple[tuple[Fraction, ...], tuple[float, ...]] | None] = {}
    try:
        for ai, si, spec in _tables(actions, sidx):
            vals = tuple(spec.values())
            if not _plain(vals):  # an interval (a list), an integer, a table, ...
                return None
            known = vals in cache
            ent = cache[vals] if known else cache.setdefault(vals, _row_entry(vals))
            if ent is None:
                return None
            row_s.append(si)
            row_a.append(ai)
            lens.append(len(vals))
            names.extend(spec)
            exact.extend(ent[0])
            floats.extend(ent[1])
    except _Decline:
        return None
    if not row_s:
        return None
    try:
        js = [sidx[k] for k in names]  # type: ignore[index]
    except (KeyError, TypeError):
        return None
    n = np.asarray(lens, dtype=np.int64)
    s_ = np.repeat(np.asarray(row_s, dtype=np.int64), n)
    a_ = np.repeat(np.asarray(row_a, dtype=np.int64), n)
    t_ = np.asarray(js, dtype=np.int64)
    pf = np.asarray(floats, dtype=np.float64)
    keep = pf > 0
    if not keep.all():  # zero entries are dropped, as in the general path
        s_, a_, t_, pf = s_[keep], a_[keep], t_[keep], pf[keep]
        exact = list(compress(exact, keep.tolist()))
    return s_, a_, np.zeros_like(s_), t_, exact, pf


def _interval_entry_rows(vals: tuple[object, ...], js: list[int]
                         ) -> tuple[list[tuple[int, Fraction, float]],
                                    list[tuple[int, float, float]]] | None:
    """One row of an interval task: (nominal entries (successor, exact, float) normalised,
    set entries (successor, lower, upper) sorted by successor), or None."""
    if not _plain_or_interval(vals):
        return None
    if not any(type(p) is list for p in vals):  # a point row of an interval task: [p, p]
        ent = _row_entry(vals)
        if ent is None or len(set(js)) != len(js):
            return None
        nom = [(j, q, f) for j, q, f in zip(js, ent[0], ent[1], strict=True) if f > 0]
        return nom, sorted((j, f, f) for j, f in zip(js, ent[1], strict=True))
    if len(set(js)) != len(js):
        return None
    order = sorted(range(len(js)), key=js.__getitem__)
    ranks = [0] * len(js)
    for r, i in enumerate(order):
        ranks[i] = r
    got = _rank_row((tuple(tuple(p) if type(p) is list else p for p in vals), tuple(ranks)))
    if got is None:
        return None
    by_rank = [js[i] for i in order]
    return ([(by_rank[r], q, f) for r, q, f in got[0]],
            [(by_rank[r], lo, hi) for r, lo, hi in got[1]])


@lru_cache(maxsize=1 << 12)
def _rank_row(key: tuple[tuple[object, ...], tuple[int, ...]]
              ) -> tuple[tuple[tuple[int, Fraction, float], ...],
                         tuple[tuple[int, float, float], ...]] | None:
    """One distinct interval row, by the general reader's :func:`jostle.io._sets._interval_row`
    with successor ``r`` standing for the one of rank ``r`` (the same order, so the same
    tie-breaks): (normalised nominal entries, set entries), by rank; None on any error (the
    general reader then reports it, with the entry's location)."""
    from jostle.io._sets import _interval_entry, _interval_row

    vals, ranks = key
    entries: dict[int, tuple[Fraction, Fraction | None, Fraction]] = {}
    decimal = False
    try:
        for r, p in zip(ranks, vals, strict=True):
            if type(p) is tuple:
                lo, mid, hi, dec = _interval_entry(list(p), "")
            else:
                f = _valid_probability(p)  # a str or a float: checked by the caller
                if f is None:
                    return None
                lo = hi = mid = f
                dec = _is_decimal(p)
            decimal = decimal or dec
            entries[r] = (lo, mid, hi)
        row = _interval_row(entries, decimal, "")
    except TaskFileError:
        return None
    tot = sum(row.nominal.values(), Fraction(0))
    norm = ((r, q if tot == 1 else q / tot) for r, q in sorted(row.nominal.items()))
    return (tuple((r, q, q.numerator / q.denominator) for r, q in norm),
            tuple((r, float(lo), float(hi)) for r, (lo, hi) in sorted(row.bounds.items())))


def interval_rows(actions: Mapping[str, Any], sidx: dict[str, int]
                  ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[Fraction],
                                   np.ndarray],
                             tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
                             ] | None:
    """The nominal entries (as :func:`point_rows`) and the set entries ``(state, action, next,
    lower, upper)`` of an ``actions`` table of distributions with intervals (``[l, u]`` or
    ``[l, nominal, u]``) and plain entries, or None on anything else; the same rows as the
    general path's :func:`jostle.io._sets._interval_row`, from a cache per distinct row."""
    ns: list[int] = []
    na: list[int] = []
    nt: list[int] = []
    exact: list[Fraction] = []
    floats: list[float] = []
    bs: list[int] = []
    ba: list[int] = []
    bt: list[int] = []
    blo: list[float] = []
    bhi: list[float] = []
    try:
        for ai, si, spec in _tables(actions, sidx):
            try:
                js = [sidx[k] for k in spec]
            except (KeyError, TypeError):
                return None
            got = _interval_entry_rows(tuple(spec.values()), js)
            if got is None:
                return None
            nom, bnd = got
            for j, q, f in nom:
                ns.append(si)
                na.append(ai)
                nt.append(j)
                exact.append(q)
                floats.append(f)
            for j, lo, hi in bnd:
                bs.append(si)
                ba.append(ai)
                bt.append(j)
                blo.append(lo)
                bhi.append(hi)
    except _Decline:
        return None
    if not ns:
        return None
    s_ = np.asarray(ns, dtype=np.int64)
    nominal = (s_, np.asarray(na, dtype=np.int64), np.zeros_like(s_),
               np.asarray(nt, dtype=np.int64), exact, np.asarray(floats, dtype=np.float64))
    sets = (np.asarray(bs, dtype=np.int64), np.asarray(ba, dtype=np.int64),
            np.asarray(bt, dtype=np.int64), np.asarray(blo, dtype=np.float64),
            np.asarray(bhi, dtype=np.float64))
    return nominal, sets


def interval_set(model: Any, sets: tuple[np.ndarray, ...]) -> Any:
    """The :class:`~jostle.model.ambiguity.IntervalSet` parallel to ``model``'s rows from the set
    entries of :func:`interval_rows` (one row per (state, action); implicit stays ``[1, 1]``)."""
    from jostle.model.ambiguity import IntervalSet
    from jostle.model.sparse import STAY_ACTION

    bs, ba, bt, blo, bhi = sets
    stay = np.flatnonzero(np.asarray(model.pair_action) == STAY_ACTION)
    st_s = np.asarray(model.pair_state, dtype=np.int64)[stay]
    s = np.concatenate([bs, st_s])
    a = np.concatenate([ba, np.full(len(st_s), -1, dtype=np.int64)])
    t = np.concatenate([bt, st_s])
    lo = np.concatenate([blo, np.ones(len(st_s))])
    hi = np.concatenate([bhi, np.ones(len(st_s))])
    order = np.lexsort((t, a, s))
    s, a, t, lo, hi = s[order], a[order], t[order], lo[order], hi[order]
    new_row = np.ones(len(s), dtype=bool)
    new_row[1:] = (s[1:] != s[:-1]) | (a[1:] != a[:-1])
    row_ptr = np.append(np.flatnonzero(new_row), len(s))
    if len(row_ptr) - 1 != model.n_rows:  # cannot happen for a table the model was built from
        from jostle.errors import ModelValidationError

        raise ModelValidationError(f"internal: {len(row_ptr) - 1} interval rows for a model of "
                                   f"{model.n_rows} rows")
    return IntervalSet(model.n_states, row_ptr, t, lo, hi)
