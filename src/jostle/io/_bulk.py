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

from collections.abc import Mapping
from fractions import Fraction
from itertools import compress
from typing import Any

import numpy as np

from jostle.io._numbers import DECIMAL_SUM_ATOL, _point_row_values

__all__: list[str] = []


def _row_entry(vals: tuple[object, ...]) -> tuple[tuple[Fraction, ...], tuple[float, ...]] | None:
    """Normalised exact and float probabilities of one distinct value row, or None."""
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
    for ai, an in enumerate(actions):
        table = actions[an]
        if not isinstance(an, str) or not an or type(table) is not dict:
            return None
        for sn, spec in table.items():
            si = sidx.get(sn)
            if si is None or type(spec) is not dict or not spec:
                return None
            vals = tuple(spec.values())
            try:
                known = vals in cache
            except TypeError:  # an unhashable value: an interval (a list), a table, ...
                return None
            ent = cache[vals] if known else cache.setdefault(vals, _row_entry(vals))
            if ent is None:
                return None
            row_s.append(si)
            row_a.append(ai)
            lens.append(len(vals))
            names.extend(spec)
            exact.extend(ent[0])
            floats.extend(ent[1])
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
