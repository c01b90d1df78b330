"""Shared input checks: option enums, finite numbers, index ranges."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TypeVar

from jostle.errors import ParameterError

__all__ = ["check_choice", "check_nonnegative_int", "check_positive", "check_probability"]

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


def check_real(name: str, value: object, *, positive: bool = False, nonneg: bool = False) -> float:
    """Return ``value`` as a finite float (optionally > 0 or >= 0), else raise naming it."""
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
    return x
