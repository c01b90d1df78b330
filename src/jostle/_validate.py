"""Shared input checks: option enums, finite numbers, index ranges."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable
from typing import Any, TypeVar

import numpy as np

from jostle.errors import ParameterError

__all__ = ["check_choice", "check_int", "check_nonnegative_int", "check_positive", "check_probability"]

T = TypeVar("T", bound=str)


def check_choice(name: str, value: str, valid: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``valid``, else raise listing the valid values."""
    options = tuple(valid)
    if value not in options:
        raise ParameterError(
            f"{name}={value!r}: expected one of {', '.join(repr(o) for o in options)}"
        )
    return value


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and positive (or zero when allowed)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r}: expected a number") from None
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name}={value!r}: expected a finite number {bound}")
    return x


def check_probability(name: str, value: float) -> float:
    """Return ``value`` as float if it lies in [0, 1]."""
    x = float(value)
    if not (0.0 <= x <= 1.0):
        raise ParameterError(f"{name}={value!r}: expected a probability in [0, 1]")
    return x


def check_nonnegative_int(name: str, value: int) -> int:
    """Return ``value`` if it is an integer >= 0."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ParameterError(f"{name}={value!r}: expected a non-negative integer")
    return value


def check_real(name: str, value: object, *, positive: bool = False, nonneg: bool = False,
               minimum: float | None = None, maximum: float | None = None,
               open_minimum: bool = False) -> float:
    """Return ``value`` as a finite float, else raise naming it.

    ``positive`` asks for ``> 0``, ``nonneg`` for ``>= 0``; ``minimum`` and ``maximum`` bound it
    (``> minimum`` with ``open_minimum``, ``>= minimum`` without; ``<= maximum``).
    """
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r}: expected a real number") from None
    if not math.isfinite(x):
        raise ParameterError(f"{name}={value!r}: expected a finite number")
    if positive and x <= 0:
        raise ParameterError(f"{name}={value!r}: expected a positive number")
    if nonneg and x < 0:
        raise ParameterError(f"{name}={value!r}: expected a non-negative number")
    if minimum is not None and (x < minimum or (open_minimum and x == minimum)):
        rel = ">" if open_minimum else ">="
        raise ParameterError(f"{name}={value!r}: expected a number {rel} {minimum}")
    if maximum is not None and x > maximum:
        raise ParameterError(f"{name}={value!r}: expected a number <= {maximum}")
    return x


def check_int(name: str, value: object, *, minimum: int | None = None,
              maximum: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer (not a bool) within the bounds, else raise naming it."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ParameterError(f"{name}={value!r}: expected an integer")
    x = int(value)
    if minimum is not None and x < minimum:
        raise ParameterError(f"{name}={value!r}: expected an integer >= {minimum}")
    if maximum is not None and x > maximum:
        raise ParameterError(f"{name}={value!r}: expected an integer <= {maximum}")
    return x


# --- hostile-input boundary (issue 12): strict number grammar, shortened values, memory estimates

#: Longest number text accepted (characters), and the largest decimal exponent magnitude.
MAX_NUMBER_CHARS = 100
MAX_EXPONENT = 400

_NUMBER_RE = re.compile(
    r"[ \t]*(?P<sign>[+-]?)(?:(?P<num>[0-9]+)[ \t]*/[ \t]*(?P<den>[0-9]+)"
    r"|(?P<mant>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+))(?:[eE](?P<exp>[+-]?[0-9]+))?)[ \t]*",
    re.ASCII)


def shorten(value: object, limit: int = 200) -> str:
    """``repr(value)``, cut to ``limit`` characters with ``… (N chars)`` when longer.

    Error messages name the offending value; a hostile value (a megabyte-long string) must not
    become a megabyte-long error line.

    Examples
    --------
    >>> shorten("x" * 300, 10)
    "'xxxxxxxx… (302 chars)"
    """
    try:
        text = repr(value)
    except Exception:  # a repr that fails must not hide the error being reported
        text = f"<{type(value).__name__}>"
    if len(text) <= limit:
        return text
    return f"{text[:max(limit - 1, 1)]}… ({len(text)} chars)"


def parse_number_text(text: str, where: str, *, what: str = "number",
                      error: type[Exception] | None = None) -> Any:
    """Parse ``text`` as an exact :class:`~fractions.Fraction` under jostle's strict grammar.

    Accepted: an optional sign, then ``P/Q`` (ASCII digits) or a decimal ``D``, ``D.D``, ``.D``
    with an optional exponent ``e[+-]N``; blanks around it.  Rejected: non-ASCII digits (the
    Arabic-Indic ``٣``, full-width ``３``), underscores (``3_0``), ``nan``/``inf``, texts longer
    than :data:`MAX_NUMBER_CHARS`, and exponents beyond :data:`MAX_EXPONENT` in magnitude
    (leading zeros do not hide one: ``1e0000000000009999999999`` is refused at once instead of
    building a ten-billion-digit integer).

    Raises
    ------
    ModelValidationError
        (or ``error``) One line naming ``where``, the (shortened) text and the grammar.
    """
    from fractions import Fraction

    from jostle.errors import ModelValidationError

    err: type[Exception] = ModelValidationError if error is None else error

    if not isinstance(text, str):
        raise err(f"{where}: {what} {shorten(text, 60)} is not a string")
    if len(text) > MAX_NUMBER_CHARS:
        raise err(
            f"{where}: {what} {shorten(text, 60)} is longer than {MAX_NUMBER_CHARS} characters")
    m = _NUMBER_RE.fullmatch(text)
    if m is None:
        raise err(
            f"{where}: malformed {what} {shorten(text, 60)}; expected ASCII digits as in 3, 0.25, "
            "1e-3 or \"1/3\" (no underscores)")
    exp = m.group("exp")
    if exp is not None:
        digits = exp.lstrip("+-").lstrip("0") or "0"
        if len(digits) > 4 or int(digits) > MAX_EXPONENT:
            raise err(
                f"{where}: {what} {shorten(text, 60)} is out of range (exponent beyond "
                f"±{MAX_EXPONENT})")
    if m.group("den") is not None:
        den = int(m.group("den"))
        if den == 0:
            raise err(
                f"{where}: malformed {what} {shorten(text, 60)} (division by zero)")
        val = Fraction(int(m.group("num")), den)
    else:
        val = Fraction(m.group("mant") + ("" if exp is None else "e" + exp))
    return -val if m.group("sign") == "-" else val


def is_decimal_text(text: str) -> bool:
    """True when ``text`` is a decimal number (not an exact ``P/Q`` or integer) under the grammar."""
    m = _NUMBER_RE.fullmatch(text) if isinstance(text, str) else None
    return m is not None and m.group("mant") is not None and (
        "." in m.group("mant") or m.group("exp") is not None)


def available_memory() -> int | None:
    """Bytes this process can still allocate, as far as the system says, or None when unknown.

    The smaller of ``MemAvailable`` (``/proc/meminfo``) and the headroom under the address-space
    limit ``RLIMIT_AS`` (``ulimit -v``) minus the current virtual size.
    """
    limits: list[int] = []
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            used = 0
            try:
                with open("/proc/self/statm", encoding="ascii") as fh:
                    used = int(fh.read().split()[0]) * (os.sysconf("SC_PAGE_SIZE"))
            except (OSError, ValueError, IndexError):
                pass
            limits.append(max(int(soft) - used, 0))
    except (ImportError, OSError, ValueError):  # pragma: no cover - not on POSIX
        pass
    return min(limits) if limits else None


def format_bytes(n: float) -> str:
    """``n`` bytes as a short human-readable text (``1.5 GB``)."""
    for unit in ("bytes", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000 or unit == "PB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"  # pragma: no cover


def check_memory(what: str, n_bytes: float, *, fraction: float = 0.8,
                 error: type[Exception] | None = None) -> None:
    """Raise before allocating when ``n_bytes`` exceed ``fraction`` of the memory available.

    Parameters
    ----------
    what : str
        The option or size responsible, named in the message (``"--trials=2147483648"``).
    n_bytes : float
        The estimate of what the computation would allocate.
    fraction : float
        Share of :func:`available_memory` that may be used.
    error : exception class, optional
        Raised (default :class:`~jostle.errors.ParameterError`); must take one message.
    """
    avail = available_memory()
    cap = (avail if avail is not None else 2**40) * fraction
    if n_bytes > cap:
        exc = ParameterError if error is None else error
        shown = "unknown" if avail is None else format_bytes(avail)
        raise exc(f"{what}: would need about {format_bytes(n_bytes)} of memory; "
                  f"{shown} available")


def umask() -> int:
    """The process's file-mode creation mask, read without changing it where possible."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)  # pragma: no cover - not Linux: the classic (racy) read
    os.umask(old)  # pragma: no cover
    return old  # pragma: no cover


__all__ += ["MAX_EXPONENT", "MAX_NUMBER_CHARS", "available_memory", "check_memory", "check_real",
            "format_bytes", "is_decimal_text", "parse_number_text", "shorten", "umask"]
