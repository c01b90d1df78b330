"""Ambiguity sets: sets of distributions per model row (interval MDP semantics, issue 17).

An ambiguity set runs parallel to the rows of a :class:`~jostle.model.SparseModel` (or of an
induced model): row ``r`` has its own entries ``row_ptr[r]:row_ptr[r+1]`` over next states
``succ`` (increasing within a row; they may include successors the nominal row gives probability
0), and the adversary picks any distribution inside the set.  Two kinds:

* :class:`IntervalSet`: per-successor bounds ``l_i <= p_i <= u_i`` with ``sum p = 1``;
* :class:`L1BallSet`: ``||p - c||_1 <= r`` around a centre distribution ``c``, ``p`` in the
  simplex over the row's entries.

The adversary's inner problem, ``max`` (or ``min``) of ``p . v`` over the set for a value vector
``v``, is solved exactly by sorting the entries by value (O(k log k) per row, one ``np.lexsort`` on
(row, value) for all rows at once), never by enumerating vertices:

* intervals: start from ``l`` and pour the free mass ``1 - sum l`` into the best successors first,
  each up to ``u_i`` (the greedy vertex of the polytope for that order);
* L1 ball: move ``min(r/2, 1 - c_best)`` of mass from the worst successors (in order) to the best
  one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TypeAlias

import numpy as np

from jostle.errors import ModelValidationError

__all__ = ["AmbiguitySet", "IntervalSet", "L1BallSet", "row_expectation"]

_ATOL = 1e-12


def _ro(a: np.ndarray, dtype: type) -> np.ndarray:
    out: np.ndarray = np.array(a, dtype=dtype, copy=True).ravel()
    out.setflags(write=False)
    return out


def _check_layout(n_states: int, row_ptr: np.ndarray, succ: np.ndarray) -> None:
    if row_ptr.ndim != 1 or len(row_ptr) < 2 or row_ptr[0] != 0 or int(row_ptr[-1]) != len(succ):
        raise ModelValidationError(
            f"row_ptr has {len(row_ptr)} entries ending at {row_ptr[-1] if len(row_ptr) else None}; "
            f"expected at least 2 from 0, ending at nnz={len(succ)}")
    sizes = np.diff(row_ptr)
    if (sizes < 1).any():
        r = int(np.flatnonzero(sizes < 1)[0])
        raise ModelValidationError(f"ambiguity row {r} has no entry; expected at least one successor")
    bad = (succ < 0) | (succ >= n_states)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ModelValidationError(f"successor {int(succ[k])} out of range 0..{n_states - 1}")
    if len(succ) > 1:
        same_row = np.repeat(np.arange(len(sizes)), sizes)
        dec = (same_row[1:] == same_row[:-1]) & (succ[1:] <= succ[:-1])
        if dec.any():
            k = int(np.flatnonzero(dec)[0]) + 1
            raise ModelValidationError(
                f"ambiguity row {int(same_row[k])}: successors must increase; found {int(succ[k - 1])} "
                f"then {int(succ[k])}")


def _segment_sum(x: np.ndarray, row_ptr: np.ndarray) -> np.ndarray:
    return np.add.reduceat(x, row_ptr[:-1]) if len(x) else np.zeros(len(row_ptr) - 1)


def row_expectation(aset: AmbiguitySet, probs: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``sum_i p_i v[succ_i]`` per row, with ``0 * inf = 0``.

    Parameters
    ----------
    aset : AmbiguitySet
    probs : ndarray of float, shape (nnz,)
        Per-entry probabilities (e.g. from ``aset.extreme``).
    values : ndarray of float, shape (n_states,)

    Returns
    -------
    ndarray of float, shape (n_rows,)
    """
    v = np.asarray(values, dtype=np.float64)[aset.succ]
    terms = np.where(probs > 0, probs * np.where(probs > 0, v, 0.0), 0.0)
    return _segment_sum(terms, aset.row_ptr)


def _order(row_of: np.ndarray, key: np.ndarray, succ: np.ndarray) -> np.ndarray:
    """Entries sorted by row, then ``key`` ascending (ties by successor: deterministic)."""
    return np.lexsort((succ, key, row_of))


@dataclass(frozen=True, eq=False)
class IntervalSet:
    """Per-successor probability intervals for every row (an interval MDP's rows).

    Parameters
    ----------
    n_states : int
        Number of states successors range over.
    row_ptr : ndarray of int, shape (n_rows + 1,)
    succ : ndarray of int, shape (nnz,)
        Successors, increasing within a row.
    lower, upper : ndarray of float, shape (nnz,)
        ``0 <= lower <= upper <= 1``; each row has ``sum lower <= 1 <= sum upper`` (within
        ``atol``).
    atol : float
        Tolerance of the two sum checks.

    Raises
    ------
    ModelValidationError
        On a bound outside ``[0, 1]``, ``lower > upper``, or a row whose set is empty, naming the
        row and the sums.

    Examples
    --------
    >>> s = IntervalSet(2, [0, 2], [0, 1], [0.1, 0.5], [0.5, 0.9])
    >>> s.extreme(np.array([0.0, 1.0]), maximize=True).tolist()
    [0.1, 0.9]
    """

    n_states: int
    row_ptr: np.ndarray
    succ: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    atol: float = 1e-9

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "n_states", int(self.n_states))
        set_(self, "row_ptr", _ro(self.row_ptr, np.int64))
        set_(self, "succ", _ro(self.succ, np.int64))
        set_(self, "lower", _ro(self.lower, np.float64))
        set_(self, "upper", _ro(self.upper, np.float64))
        _check_layout(self.n_states, self.row_ptr, self.succ)
        lo, hi = self.lower, self.upper
        if lo.shape != self.succ.shape or hi.shape != self.succ.shape:
            raise ModelValidationError(
                f"lower has {lo.size} and upper {hi.size} entries; expected nnz={self.succ.size}")
        for name, x in (("lower", lo), ("upper", hi)):
            bad = ~((x >= 0) & (x <= 1))
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise ModelValidationError(
                    f"{name} bound {float(x[k])!r} of row {self._row_of_entry(k)}, successor "
                    f"{int(self.succ[k])}; expected a number in [0, 1]")
        bad = lo > hi
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(
                f"interval [{lo[k]:g}, {hi[k]:g}] of row {self._row_of_entry(k)}, successor "
                f"{int(self.succ[k])}: lower exceeds upper")
        sl, su = _segment_sum(lo, self.row_ptr), _segment_sum(hi, self.row_ptr)
        bad = sl > 1 + self.atol
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(
                f"row {r}: lower bounds sum to {sl[r]:.12g}; expected at most 1 (empty set)")
        bad = su < 1 - self.atol
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(
                f"row {r}: upper bounds sum to {su[r]:.12g}; expected at least 1 (empty set)")

    def _row_of_entry(self, k: int) -> int:
        return int(np.searchsorted(self.row_ptr, k, side="right") - 1)

    @property
    def n_rows(self) -> int:
        """Number of rows."""
        return len(self.row_ptr) - 1

    @property
    def nnz(self) -> int:
        """Number of entries."""
        return len(self.succ)

    @cached_property
    def row_of(self) -> np.ndarray:
        """Row of each entry."""
        return np.repeat(np.arange(self.n_rows), np.diff(self.row_ptr))

    @cached_property
    def tight(self) -> tuple[np.ndarray, np.ndarray]:
        """Tightened bounds: every value of ``[l_i, u_i]`` is reached by some member of the set.

        ``u_i' = min(u_i, 1 - sum_{j != i} l_j)``, ``l_i' = max(l_i, 1 - sum_{j != i} u_j)``.
        """
        sl = _segment_sum(self.lower, self.row_ptr)[self.row_of]
        su = _segment_sum(self.upper, self.row_ptr)[self.row_of]
        hi = np.minimum(self.upper, np.maximum(1.0 - (sl - self.lower), 0.0))
        lo = np.maximum(self.lower, np.minimum(1.0 - (su - self.upper), 1.0))
        lo = np.minimum(lo, hi)
        return lo, hi

    def extreme(self, values: np.ndarray, *, maximize: bool) -> np.ndarray:
        """The adversary's optimal distribution per row, as per-entry probabilities.

        Parameters
        ----------
        values : ndarray of float, shape (n_states,)
            Value of each state (``inf`` allowed).
        maximize : bool
            Maximise (``True``) or minimise ``p . values``.

        Returns
        -------
        ndarray of float, shape (nnz,)

        Notes
        -----
        Sort the row's entries from best to worst; ``p = l``, then each entry in that order gets
        ``min(u_i - l_i, budget left)`` of the budget ``1 - sum l`` (the vertex of the polytope
        that the greedy order selects; optimal by the exchange argument of the fractional
        knapsack).
        """
        v = np.asarray(values, dtype=np.float64)[self.succ]
        key = -v if maximize else v
        order = _order(self.row_of, key, self.succ)
        lo, hi = self.lower[order], self.upper[order]
        slack = hi - lo
        budget = 1.0 - _segment_sum(self.lower, self.row_ptr)
        cs = np.cumsum(slack)
        start = np.concatenate([[0.0], cs])[self.row_ptr[:-1]]
        before = cs - slack - start[self.row_of]  # slack of better entries in the same row
        give = np.clip(budget[self.row_of] - before, 0.0, slack)
        out = np.empty(self.nnz)
        out[order] = lo + give
        return out

    def feasible_within(self, inside: np.ndarray) -> np.ndarray:
        """Rows with a member putting all mass on ``inside`` (``l_i = 0`` outside, ``sum u >= 1``)."""
        ins = np.asarray(inside, dtype=bool)[self.succ]
        out_l = _segment_sum(np.where(ins, 0.0, self.lower), self.row_ptr)
        in_u = _segment_sum(np.where(ins, self.upper, 0.0), self.row_ptr)
        return (out_l <= 0.0) & (in_u >= 1.0 - self.atol)

    def possible_within(self, inside: np.ndarray) -> np.ndarray:
        """Entries on ``inside`` that some member with all mass inside makes positive."""
        ins = np.asarray(inside, dtype=bool)[self.succ]
        feas = self.feasible_within(inside)[self.row_of]
        in_l = _segment_sum(np.where(ins, self.lower, 0.0), self.row_ptr)[self.row_of]
        room = 1.0 - (in_l - self.lower)
        return ins & feas & (self.upper > 0) & (room > 0)

    def center(self) -> np.ndarray:
        """A member of each row's set: ``l`` plus the free mass spread in proportion to ``u - l``."""
        slack = self.upper - self.lower
        budget = 1.0 - _segment_sum(self.lower, self.row_ptr)
        tot = _segment_sum(slack, self.row_ptr)
        frac = np.divide(budget, tot, out=np.zeros_like(budget), where=tot > 0)
        return self.lower + slack * frac[self.row_of]

    def __repr__(self) -> str:
        return f"IntervalSet(n_states={self.n_states}, n_rows={self.n_rows}, nnz={self.nnz})"


@dataclass(frozen=True, eq=False)
class L1BallSet:
    """The L1 ball of radius ``r`` around a distribution, within the simplex over a row's entries.

    Parameters
    ----------
    n_states : int
    row_ptr : ndarray of int, shape (n_rows + 1,)
    succ : ndarray of int, shape (nnz,)
        Successors, increasing within a row.
    center : ndarray of float, shape (nnz,)
        A distribution per row (zeros allowed, so unobserved successors can be listed).
    radius : ndarray of float, shape (n_rows,)
        ``r >= 0`` per row (``r >= 2`` is the whole simplex).
    atol : float

    Raises
    ------
    ModelValidationError
        On a negative centre entry, a centre row not summing to 1, or a negative radius.

    Examples
    --------
    >>> b = L1BallSet(2, [0, 2], [0, 1], [0.5, 0.5], [0.2])
    >>> b.extreme(np.array([0.0, 1.0]), maximize=True).tolist()
    [0.4, 0.6]
    """

    n_states: int
    row_ptr: np.ndarray
    succ: np.ndarray
    center_prob: np.ndarray
    radius: np.ndarray
    atol: float = 1e-9

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "n_states", int(self.n_states))
        set_(self, "row_ptr", _ro(self.row_ptr, np.int64))
        set_(self, "succ", _ro(self.succ, np.int64))
        set_(self, "center_prob", _ro(self.center_prob, np.float64))
        set_(self, "radius", _ro(self.radius, np.float64))
        _check_layout(self.n_states, self.row_ptr, self.succ)
        c = self.center_prob
        if c.shape != self.succ.shape:
            raise ModelValidationError(f"center has {c.size} entries; expected nnz={self.succ.size}")
        bad = ~((c >= 0) & (c <= 1))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(f"center entry {float(c[k])!r} of successor {int(self.succ[k])}; "
                                       "expected a probability in [0, 1]")
        sums = _segment_sum(c, self.row_ptr)
        bad = np.abs(sums - 1.0) > self.atol
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(f"row {r}: center sums to {sums[r]:.12g}; expected 1")
        if self.radius.shape != (self.n_rows,):
            raise ModelValidationError(
                f"radius has {self.radius.size} entries; expected n_rows={self.n_rows}")
        bad = ~(self.radius >= 0)
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(f"row {r}: radius {float(self.radius[r])!r}; expected a number >= 0")

    @property
    def n_rows(self) -> int:
        """Number of rows."""
        return len(self.row_ptr) - 1

    @property
    def nnz(self) -> int:
        """Number of entries."""
        return len(self.succ)

    @cached_property
    def row_of(self) -> np.ndarray:
        """Row of each entry."""
        return np.repeat(np.arange(self.n_rows), np.diff(self.row_ptr))

    def extreme(self, values: np.ndarray, *, maximize: bool) -> np.ndarray:
        """The adversary's optimal distribution per row, as per-entry probabilities.

        Parameters
        ----------
        values : ndarray of float, shape (n_states,)
        maximize : bool

        Returns
        -------
        ndarray of float, shape (nnz,)

        Notes
        -----
        Sort the entries from worst to best; the best gets ``eps = min(r/2, 1 - c_best)`` more,
        taken from the worst entries in order, each down to 0 (an L1 move of ``2 eps <= r``).
        """
        v = np.asarray(values, dtype=np.float64)[self.succ]
        key = v if maximize else -v
        order = _order(self.row_of, key, self.succ)  # worst first, best last in each row
        c = self.center_prob[order]
        last = self.row_ptr[1:] - 1
        eps = np.minimum(self.radius / 2.0, 1.0 - c[last])
        eps = np.maximum(eps, 0.0)
        cs = np.cumsum(c)
        start = np.concatenate([[0.0], cs])[self.row_ptr[:-1]]
        before = cs - c - start[self.row_of]
        take = np.clip(eps[self.row_of] - before, 0.0, c)
        take[last] = 0.0
        p = c - take
        p[last] += eps
        out = np.empty(self.nnz)
        out[order] = p
        return out

    def feasible_within(self, inside: np.ndarray) -> np.ndarray:
        """Rows with a member on ``inside`` only: centre mass outside ``<= r/2`` and an entry inside."""
        ins = np.asarray(inside, dtype=bool)[self.succ]
        out_c = _segment_sum(np.where(ins, 0.0, self.center_prob), self.row_ptr)
        n_in = _segment_sum(ins.astype(np.float64), self.row_ptr)
        return (out_c <= self.radius / 2.0 + self.atol) & (n_in > 0)

    def possible_within(self, inside: np.ndarray) -> np.ndarray:
        """Entries on ``inside`` made positive by a member on ``inside`` (``c_i > 0`` or ``r > 0``)."""
        ins = np.asarray(inside, dtype=bool)[self.succ]
        feas = self.feasible_within(inside)[self.row_of]
        return ins & feas & ((self.center_prob > 0) | (self.radius[self.row_of] > 0))

    def center(self) -> np.ndarray:
        """The centre distribution."""
        return np.asarray(self.center_prob)

    def __repr__(self) -> str:
        return f"L1BallSet(n_states={self.n_states}, n_rows={self.n_rows}, nnz={self.nnz})"


#: What the analyses accept: rows parallel to a model's rows, each with ``extreme`` (the inner
#: optimisation), ``feasible_within``, ``possible_within`` and ``center``.
AmbiguitySet: TypeAlias = IntervalSet | L1BallSet
