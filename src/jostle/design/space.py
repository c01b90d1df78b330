"""Design parameters and spaces: continuous bounds, integer ranges, categorical choices.

A :class:`Space` is an ordered tuple of named parameters.  It builds the grids the optimisers
evaluate (every point a plain ``dict`` of name to value, in a fixed order) and parses the CLI's
``--param NAME=LO:HI`` (a range) or ``--param NAME=VALUE`` (fix the parameter).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from itertools import product
from typing import Any

import numpy as np

from jostle.errors import ParameterError

__all__ = ["Categorical", "Continuous", "Integer", "Parameter", "Space", "parse_param"]


@dataclass(frozen=True)
class Continuous:
    """A real parameter in ``[low, high]`` (``low == high`` fixes it)."""

    name: str
    low: float
    high: float

    def __post_init__(self) -> None:
        for k in ("low", "high"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int | float | np.number) or not math.isfinite(v):
                raise ParameterError(f"parameter {self.name!r}: {k}={v!r}; expected a finite number")
            object.__setattr__(self, k, float(v))
        if self.low > self.high:
            raise ParameterError(f"parameter {self.name!r}: low={self.low!r} > high={self.high!r}; "
                                 "expected LO <= HI")

    @property
    def fixed(self) -> bool:
        """True when the range is a single value."""
        return self.low == self.high

    def grid(self, n: int) -> list[float]:
        """``n`` evenly spaced values from ``low`` to ``high`` (one when fixed)."""
        if self.fixed or n <= 1:
            return [self.low] if self.fixed else [0.5 * (self.low + self.high)]
        return [float(x) for x in np.linspace(self.low, self.high, n)]

    def contains(self, x: Any) -> bool:
        """Whether ``x`` lies in the range."""
        return isinstance(x, int | float) and self.low <= float(x) <= self.high

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"name": self.name, "kind": "continuous", "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Integer:
    """An integer parameter in ``low..high`` (inclusive)."""

    name: str
    low: int
    high: int

    def __post_init__(self) -> None:
        for k in ("low", "high"):
            v = getattr(self, k)
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise ParameterError(f"parameter {self.name!r}: {k}={v!r}; expected an integer")
            object.__setattr__(self, k, int(v))
        if self.low > self.high:
            raise ParameterError(f"parameter {self.name!r}: low={self.low!r} > high={self.high!r}; "
                                 "expected LO <= HI")

    @property
    def fixed(self) -> bool:
        """True when the range is a single value."""
        return self.low == self.high

    def grid(self, n: int) -> list[int]:
        """All values when there are at most ``n``, else ``n`` evenly spaced distinct ones."""
        size = self.high - self.low + 1
        if size <= max(n, 1):
            return list(range(self.low, self.high + 1))
        return sorted({round(x) for x in np.linspace(self.low, self.high, n)})

    def contains(self, x: Any) -> bool:
        """Whether ``x`` is an integer in the range."""
        return isinstance(x, int) and not isinstance(x, bool) and self.low <= x <= self.high

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"name": self.name, "kind": "integer", "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Categorical:
    """A parameter taking one of a finite tuple of values (strings, numbers or tuples)."""

    name: str
    choices: tuple[Any, ...]

    def __post_init__(self) -> None:
        ch = tuple(self.choices)
        if not ch:
            raise ParameterError(f"parameter {self.name!r}: no choices; expected at least one")
        object.__setattr__(self, "choices", ch)

    @property
    def fixed(self) -> bool:
        """True when there is one choice."""
        return len(self.choices) == 1

    def grid(self, n: int) -> list[Any]:
        """Every choice (a categorical grid is never thinned)."""
        return list(self.choices)

    def contains(self, x: Any) -> bool:
        """Whether ``x`` is one of the choices."""
        return x in self.choices

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"name": self.name, "kind": "categorical", "choices": list(self.choices)}


Parameter = Continuous | Integer | Categorical


@dataclass(frozen=True)
class Space:
    """An ordered set of named design parameters.

    Parameters
    ----------
    params : sequence of Continuous, Integer or Categorical
        Distinct names.

    Examples
    --------
    >>> s = Space((Continuous("x", 0, 1), Integer("k", 1, 3)))
    >>> [p for p in s.grid(3)][:2]
    [{'x': 0.0, 'k': 1}, {'x': 0.0, 'k': 2}]
    """

    params: tuple[Parameter, ...]
    names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        ps = tuple(self.params)
        names = tuple(p.name for p in ps)
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise ParameterError(f"parameter {dup!r} declared twice; expected distinct names")
        for p in ps:
            if not isinstance(p, Continuous | Integer | Categorical):
                raise ParameterError(f"{p!r}: expected a Continuous, Integer or Categorical parameter")
        object.__setattr__(self, "params", ps)
        object.__setattr__(self, "names", names)

    def __getitem__(self, name: str) -> Parameter:
        for p in self.params:
            if p.name == name:
                return p
        raise ParameterError(f"parameter {name!r}: expected one of {', '.join(self.names)}")

    @property
    def varied(self) -> tuple[Parameter, ...]:
        """The parameters that are not fixed."""
        return tuple(p for p in self.params if not p.fixed)

    @property
    def is_discrete(self) -> bool:
        """True when no varied parameter is continuous."""
        return not any(isinstance(p, Continuous) for p in self.varied)

    @property
    def size(self) -> float:
        """Number of points of a discrete space (``inf`` with a continuous parameter)."""
        n = 1.0
        for p in self.varied:
            if isinstance(p, Continuous):
                return math.inf
            n *= (p.high - p.low + 1) if isinstance(p, Integer) else len(p.choices)
        return n

    def grid(self, budget: int) -> list[dict[str, Any]]:
        """A product grid of at most about ``budget`` points, in lexicographic parameter order.

        Discrete parameters keep all their values while they fit; the continuous ones share the
        rest of the budget evenly (at least 2 values each).
        """
        budget = max(int(budget), 1)
        varied = self.varied
        disc = [p for p in varied if not isinstance(p, Continuous)]
        cont = [p for p in varied if isinstance(p, Continuous)]
        n_disc = 1
        for p in disc:
            n_disc *= len(p.grid(budget))
        per = max(2, math.floor((budget / max(n_disc, 1)) ** (1 / len(cont)) + 1e-9)) if cont else 1
        axes = [p.grid(per if isinstance(p, Continuous) else budget) for p in self.params]
        return [dict(zip(self.names, vals)) for vals in product(*axes)]

    def validate_point(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """Return ``point`` as a dict in parameter order, checked against the space."""
        extra = set(point) - set(self.names)
        if extra:
            raise ParameterError(f"parameter {sorted(extra)[0]!r}: expected one of {', '.join(self.names)}")
        out = {}
        for p in self.params:
            if p.name not in point:
                raise ParameterError(f"point {dict(point)!r}: missing parameter {p.name!r}")
            x = point[p.name]
            if isinstance(p, Continuous) and isinstance(x, int | np.integer) and not isinstance(x, bool):
                x = float(x)
            if not p.contains(x):
                raise ParameterError(f"parameter {p.name!r}={x!r}: outside its range {p.to_dict()}")
            out[p.name] = x
        return out

    def with_overrides(self, overrides: Iterable[tuple[str, Any]]) -> Space:
        """The space with parameters replaced by ``(name, range or value)`` pairs (parse_param)."""
        params = list(self.params)
        for name, spec in overrides:
            idx = next((i for i, p in enumerate(params) if p.name == name), None)
            if idx is None:
                raise ParameterError(f"--param {name}: unknown parameter; expected one of "
                                     f"{', '.join(self.names)}")
            params[idx] = _override(params[idx], spec)
        return Space(tuple(params))

    def to_dict(self) -> list[dict[str, Any]]:
        """JSON-ready description."""
        return [p.to_dict() for p in self.params]


def _override(p: Parameter, spec: tuple[str, ...]) -> Parameter:
    def num(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise ParameterError(f"--param {p.name}={':'.join(spec)}: {text!r} is not a number") from None
        if not math.isfinite(x):
            raise ParameterError(f"--param {p.name}={':'.join(spec)}: expected finite numbers")
        return x

    if isinstance(p, Categorical):
        wanted = [c for c in p.choices if str(c) in spec]
        if len(wanted) != len(spec):
            bad = next(s for s in spec if s not in {str(c) for c in p.choices})
            raise ParameterError(f"--param {p.name}: {bad!r}; expected choices among "
                                 f"{', '.join(str(c) for c in p.choices)}")
        return replace(p, choices=tuple(wanted))
    if len(spec) == 1:
        lo = hi = num(spec[0])
    elif len(spec) == 2:
        lo, hi = num(spec[0]), num(spec[1])
    else:
        raise ParameterError(f"--param {p.name}={':'.join(spec)}: expected NAME=LO:HI or NAME=VALUE")
    if isinstance(p, Integer):
        if not (lo.is_integer() and hi.is_integer()):
            raise ParameterError(f"--param {p.name}={':'.join(spec)}: expected integers")
        lo, hi = int(lo), int(hi)
    if lo > hi:
        raise ParameterError(f"--param {p.name}={':'.join(spec)}: expected LO <= HI")
    return replace(p, low=lo, high=hi)  # type: ignore[arg-type]


def parse_param(text: str) -> tuple[str, tuple[str, ...]]:
    """Split ``NAME=LO:HI`` (or ``NAME=VALUE``, or ``NAME=a,b`` for a categorical) into its parts.

    Raises
    ------
    ParameterError
        On a missing ``=`` or an empty name or value.
    """
    if "=" not in text:
        raise ParameterError(f"--param {text!r}: expected NAME=LO:HI or NAME=VALUE")
    name, _, rest = text.partition("=")
    name = name.strip()
    parts: Sequence[str] = rest.split(",") if "," in rest else rest.split(":")
    parts = tuple(s.strip() for s in parts)
    if not name or not all(parts):
        raise ParameterError(f"--param {text!r}: expected NAME=LO:HI or NAME=VALUE")
    return name, tuple(parts)
