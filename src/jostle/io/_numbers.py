"""Number and probability parsing for task files (fractions, decimal sums); see :mod:`jostle.io.convert`."""

from __future__ import annotations

import math
from fractions import Fraction
from functools import lru_cache

from jostle._validate import is_decimal_text, parse_number_text
from jostle._validate import shorten as _s
from jostle.errors import TaskFileError

__all__ = ["DECIMAL_SUM_ATOL", "parse_probability"]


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


def _plain(vals: tuple[object, ...]) -> bool:
    """Every value a string or a float: checked before any cache lookup, since ``1 == 1.0 ==
    True`` hash alike and a cache would take an integer for the float it once saw."""
    return all(type(p) is str or type(p) is float for p in vals)


def _plain_or_interval(vals: tuple[object, ...]) -> bool:
    """Every value a string, a float or a list of strings and floats (see :func:`_plain`)."""
    return all(type(p) is str or type(p) is float
               or (type(p) is list and all(type(x) is str or type(x) is float for x in p))
               for p in vals)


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


def _fmt_prob(p: Fraction) -> str | float:
    return str(p) if p.denominator != 1 else float(p)
