"""Stationary randomized strategies indexed by state or by sensor reading.

A strategy maps what the robot knows to a distribution over actions.  Here the information is
either the true state (``information="state"``, perfect information) or the current sensor reading
only (``information="reading"``: the memoryless feedback loop of thesis §2.5 and §3.7).  Uniform
random selection (thesis §1.3, figure 1.17) and deterministic policies are special cases.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_choice
from jostle.errors import ModelValidationError
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task

__all__ = ["INFORMATION_KINDS", "StationaryStrategy", "strategy_from_table", "uniform", "weighted"]

INFORMATION_KINDS = ("state", "reading")


@dataclass(frozen=True, eq=False)
class StationaryStrategy:
    """A stationary randomized strategy: a CSR table (information index -> distribution over actions).

    Parameters
    ----------
    name : str
    information : {"state", "reading"}
        What indexes the table: task states, or the task sensor's readings.
    table : scipy.sparse.csr_array, shape (n_info, n_actions)
        Row ``i`` is the action distribution used when the information is ``i``; an empty row
        means "no action defined" (allowed only where nothing applies, e.g. goal states).
    table_exact : dict, optional
        ``{(i, a): Fraction}`` exact weights for ``--exact`` analyses.
    """

    name: str
    information: str
    table: sp.csr_array
    table_exact: Mapping[tuple[int, int], Fraction] | None = None

    def __post_init__(self) -> None:
        check_choice("information", self.information, INFORMATION_KINDS)
        t = sp.csr_array(self.table, dtype=np.float64)
        t.sum_duplicates()
        t.eliminate_zeros()
        if (t.data < 0).any() or not np.isfinite(t.data).all():
            raise ModelValidationError(f"strategy {self.name!r}: negative or non-finite weight")
        sums = np.asarray(t.sum(axis=1)).ravel()
        nonempty = np.diff(t.indptr) > 0
        bad = nonempty & (np.abs(sums - 1) > 1e-12)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(
                f"strategy {self.name!r}: the distribution for {self.information} {i} sums to "
                f"{float(sums[i])!r}; expected 1")
        object.__setattr__(self, "table", t)

    @classmethod
    def _canonical(cls, name: str, information: str, table: sp.csr_array) -> StationaryStrategy:
        """A strategy from a table its maker built valid: float64 CSR in canonical form (sorted
        indices, no duplicates, no zeros), each non-empty row summing to 1.

        For tables built inside jostle (the planner's), where the checks of the constructor
        would cost more than building the table (a tenth of a plan on 1.5·10^4 states); every
        table from outside goes through the constructor.
        """
        check_choice("information", information, INFORMATION_KINDS)
        out = object.__new__(cls)
        for k, val in (("name", name), ("information", information), ("table", table),
                       ("table_exact", None)):
            object.__setattr__(out, k, val)
        return out

    @property
    def n_info(self) -> int:
        """Number of information values (rows of the table)."""
        return int(self.table.shape[0])

    def __repr__(self) -> str:
        return f"StationaryStrategy({self.name!r}, information={self.information!r})"


def uniform(task: Task) -> StationaryStrategy:
    """Every step, an action chosen uniformly at random among those that apply (thesis §1.3).

    The choice is made among the actions applicable at the *current state*; where the sensor cannot
    tell states apart this presumes, as in the thesis's examples, that the robot knows which
    actions it can execute (in figure 1.17 both actions apply everywhere).

    Examples
    --------
    >>> import jostle.tasks
    >>> s = uniform(jostle.tasks.three_state())
    >>> s.table.toarray().round(3).tolist()[:2]
    [[0.5, 0.5], [0.5, 0.5]]
    """
    m = task.model
    real = m.pair_action != STAY_ACTION
    ps = m.pair_state[real]
    pa = m.pair_action[real].astype(np.int64)
    counts = np.bincount(ps, minlength=m.n_states)
    w = 1.0 / counts[ps]
    table = sp.csr_array((w, (ps, pa)), shape=(m.n_states, m.n_actions))
    # exact weights 1/k, built only when an exact analysis asks (a dict of 10^4 Fractions cost
    # 25 ms per call, more than the analyses it preceded: issue 11); for large models the float
    # weights 1/k are recovered exactly by Fraction.limit_denominator when ever needed
    exact = _UniformExact(ps, pa, counts) if m.n_pairs <= 10_000 else None
    return StationaryStrategy("uniform", "state", table, exact)


class _UniformExact(Mapping[tuple[int, int], Fraction]):
    """``{(state, action): Fraction(1, k)}`` for the uniform strategy, built on first access."""

    def __init__(self, ps: np.ndarray, pa: np.ndarray, counts: np.ndarray) -> None:
        self._args: tuple[np.ndarray, np.ndarray, np.ndarray] | None = (ps, pa, counts)
        self._d: dict[tuple[int, int], Fraction] = {}

    def _table(self) -> dict[tuple[int, int], Fraction]:
        if self._args is not None:
            ps, pa, counts = self._args
            self._d = {(int(s), int(a)): Fraction(1, int(counts[s])) for s, a in zip(ps, pa)}
            self._args = None
        return self._d

    def __getitem__(self, key: tuple[int, int]) -> Fraction:
        return self._table()[key]

    def __iter__(self) -> Iterator[tuple[int, int]]:
        return iter(self._table())

    def __len__(self) -> int:
        return len(self._table())


def weighted(task: Task, weights: dict[str, object]) -> StationaryStrategy:
    """Every step, an action drawn among those that apply with probability proportional to its weight.

    ``weights`` maps action names to non-negative weights (numbers or exact fraction strings
    ``"1/3"``); actions not named get weight 0.  At each state the weights of the applicable
    actions are renormalised; a non-goal state where every applicable action has weight 0 falls
    back to uniform choice among them (ours: the strategy stays total).  With equal weights this
    is :func:`uniform` (thesis §1.3: "random action selection, uniform or weighted").

    Raises
    ------
    ParameterError
        For an unknown action name, a negative weight, or weights that are all zero.

    Examples
    --------
    >>> import jostle.tasks
    >>> s = weighted(jostle.tasks.three_state(), {"A1": 3, "A2": 1})
    >>> s.table.toarray().round(3).tolist()[:2]
    [[0.75, 0.25], [0.75, 0.25]]
    """
    from jostle.errors import ParameterError

    names = list(task.action_names)
    wa = [Fraction(0)] * len(names)
    for a, x in weights.items():
        if a not in names:
            raise ParameterError(f"weights: unknown action {a!r}; expected one of {names}")
        try:
            w = _parse_weight(x, f"weights[{a!r}]")
        except ModelValidationError as e:
            raise ParameterError(str(e)) from None
        if w < 0:
            raise ParameterError(f"weights[{a!r}] = {x!r}: expected a non-negative weight")
        wa[names.index(a)] = w
    if not any(wa):
        raise ParameterError(f"weights {weights!r}: at least one action needs a positive weight")
    m = task.model
    real = m.pair_action != STAY_ACTION
    ps = m.pair_state[real]
    pa = m.pair_action[real].astype(np.int64)
    cnt = np.bincount(ps, minlength=m.n_states)
    wf = np.array([float(w) for w in wa])[pa]
    tot = np.bincount(ps, weights=wf, minlength=m.n_states)
    with np.errstate(divide="ignore", invalid="ignore"):
        vals = np.where(tot[ps] > 0, wf / tot[ps], 1.0 / cnt[ps])
    keep = vals > 0
    table = sp.csr_array((vals[keep], (ps[keep], pa[keep])), shape=(m.n_states, m.n_actions))
    # exact weights only for models small enough for exact analysis (as in :func:`uniform`)
    exact = None
    if m.n_pairs <= 10_000:
        tot_x = [Fraction(0)] * m.n_states
        for s_, a in zip(ps.tolist(), pa.tolist()):
            tot_x[s_] += wa[a]
        exact = {}
        for s_, a, k in zip(ps.tolist(), pa.tolist(), keep.tolist()):
            if k:
                exact[(s_, a)] = wa[a] / tot_x[s_] if tot_x[s_] > 0 else Fraction(1, int(cnt[s_]))
    label = ",".join(f"{names[i]}={wa[i]}" for i in range(len(names)) if wa[i])
    return StationaryStrategy(f"weighted({label})", "state", table, exact)


_EXP = __import__("re").compile(r"[eE]\s*([+-]?\d+)")


def _check_number_text(x: str, where: str) -> None:
    """Reject number strings outside jostle's strict grammar (ASCII digits, bounded exponent)."""
    from jostle._validate import parse_number_text

    parse_number_text(x, where, what="fraction")


def _parse_weight(x: object, where: str) -> Fraction:
    if isinstance(x, bool):
        raise ModelValidationError(f"{where}: weight {x!r} is not a number")
    if isinstance(x, int | float):
        if x != x or x in (float("inf"), float("-inf")):
            raise ModelValidationError(f"{where}: weight {x!r} is not finite")
        return Fraction(repr(float(x))) if isinstance(x, float) else Fraction(x)
    if isinstance(x, str):
        _check_number_text(x, where)
        try:
            return Fraction(x.strip())
        except (ValueError, ZeroDivisionError):
            raise ModelValidationError(
                f"{where}: malformed fraction {x!r}; expected e.g. \"1/3\"") from None
    raise ModelValidationError(f"{where}: weight {x!r} is not a number or fraction string")


def strategy_from_table(
    task: Task,
    name: str,
    information: str,
    table: Mapping[str, object],
    *,
    source: str = "<strategy>",
) -> StationaryStrategy:
    """Build a strategy from ``{info_label: action | [actions] | {action: weight}}``.

    ``info_label`` is a state name (``information="state"``) or a reading label
    (``information="reading"``).  A single action name means "always that action"; a list means
    uniform over the list; a mapping gives weights (numbers or fraction strings), which must sum
    to 1.  Information values not listed get no action (allowed only where none is needed).

    Raises
    ------
    ModelValidationError
        Naming the source, the entry and the offending value.
    """
    check_choice("information", information, INFORMATION_KINDS)
    labels = task.state_names if information == "state" else task.sensor.readings  # type: ignore[union-attr]
    lookup = {s: k for k, s in enumerate(labels)}
    acts = {a: k for k, a in enumerate(task.action_names)}
    rows: list[int] = []
    cols: list[int] = []
    exact: dict[tuple[int, int], Fraction] = {}
    for key, spec in table.items():
        where = f"{source}: strategy {name!r}, {information} {key!r}"
        if key not in lookup:
            raise ModelValidationError(
                f"{where}: unknown {information}; expected one of {list(labels)}")
        if isinstance(spec, str):
            dist = {spec: Fraction(1)}
        elif isinstance(spec, list):
            if not spec:
                raise ModelValidationError(f"{where}: empty action list")
            dist = {}
            for a in spec:
                if not isinstance(a, str):
                    raise ModelValidationError(f"{where}: action {a!r} is not a name")
                if a in dist:
                    raise ModelValidationError(f"{where}: action {a!r} listed twice")
                dist[a] = Fraction(1, len(spec))
        elif isinstance(spec, Mapping):
            dist = {str(a): _parse_weight(w, f"{where}, action {a!r}") for a, w in spec.items()}
        else:
            raise ModelValidationError(
                f"{where}: {spec!r} is not an action, a list of actions or {{action = weight}}")
        total = sum(dist.values(), Fraction(0))
        for a, w in dist.items():
            if a not in acts:
                raise ModelValidationError(f"{where}: unknown action {a!r}")
            if w < 0:
                raise ModelValidationError(f"{where}, action {a!r}: negative weight {w}")
        from jostle._validate import is_decimal_text  # decimals within 1e-9; fractions exactly 1

        decimal = isinstance(spec, Mapping) and any(
            isinstance(w, float) or (isinstance(w, str) and is_decimal_text(w))
            for w in spec.values())
        if total != 1 and (not decimal or abs(total - 1) > Fraction(1, 10**9)):
            shown = float(total) if abs(total) < 10**300 else "a huge number"
            raise ModelValidationError(f"{where}: weights sum to {shown!r}; expected 1")
        for a, w in dist.items():
            if w > 0:
                rows.append(lookup[key])
                cols.append(acts[a])
                exact[(lookup[key], acts[a])] = w / total
    data = np.array([float(exact[(r, c)]) for r, c in zip(rows, cols)])
    tab = sp.csr_array((data, (np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64))),
                       shape=(len(labels), len(acts)))
    return StationaryStrategy(name, information, tab, exact)
