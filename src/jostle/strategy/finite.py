"""Finite-memory strategies: a mode (finite memory) plus the current information (design §1.4).

A :class:`FiniteMemoryStrategy` is a stochastic Mealy machine.  At each robot step, in mode ``m``
with current information ``i`` (the sensor reading, or the true state under perfect information),
the robot draws a pair *(action, next mode)* from the row ``table[m * n_info + i]``.  So the mode may
change at random (the guess of guess-and-commit, thesis §3.9) and may depend on the reading (a
knowledge state updated by the sensing step, thesis §3.2.5).  A stationary strategy is the case
``n_modes = 1``.

Column ``c`` of the table encodes the pair ``(action, next mode) = divmod(c, n_modes)``.  An empty
row means "no action defined": allowed only where none is needed (the goal, dead ends, or
information that cannot occur in that mode); :func:`jostle.induced_product.induce_product` checks
this on the reachable part.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_choice
from jostle.errors import ModelValidationError, ParameterError
from jostle.model.task import Task
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["FINITE_INFORMATION", "FiniteMemoryStrategy", "from_stationary"]

#: What the table is indexed by, besides the mode: the sensor reading or the true state.
FINITE_INFORMATION = ("reading", "state")


@dataclass(frozen=True, eq=False)
class FiniteMemoryStrategy:
    """A randomized strategy with finite memory (modes) over readings or states.

    Parameters
    ----------
    name : str
    information : {"reading", "state"}
        What the robot observes each step besides its mode.
    n_modes, n_info, n_actions : int
        Sizes: modes, information values (readings or states), task actions.
    table : scipy.sparse.csr_array, shape (n_modes * n_info, n_actions * n_modes)
        Row ``m * n_info + i``: distribution over ``(action, next mode)``, column
        ``action * n_modes + next_mode``; each non-empty row sums to 1.
    initial_mode : int
        The mode at the start.
    mode_names : tuple of str, optional
        Labels of the modes (e.g. the knowledge state a mode stands for).

    Raises
    ------
    ModelValidationError
        On a bad shape, a negative or non-finite weight, or a row not summing to 1.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> s = from_stationary(jostle.tasks.three_state(), uniform(jostle.tasks.three_state()))
    >>> s.n_modes, s.action_distribution(np.array([0]), np.array([0])).toarray().tolist()
    (1, [[0.5, 0.5]])
    """

    name: str
    information: str
    n_modes: int
    n_info: int
    n_actions: int
    table: sp.csr_array = field(repr=False)
    initial_mode: int = 0
    mode_names: tuple[str, ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_choice("information", self.information, FINITE_INFORMATION)
        for k in ("n_modes", "n_info", "n_actions"):
            v = getattr(self, k)
            if not isinstance(v, int | np.integer) or int(v) < 1:
                raise ModelValidationError(f"strategy {self.name!r}: {k}={v!r}; expected an int >= 1")
            object.__setattr__(self, k, int(v))
        shape = (self.n_modes * self.n_info, self.n_actions * self.n_modes)
        t = sp.csr_array(self.table, dtype=np.float64)
        if t.shape != shape:
            raise ModelValidationError(
                f"strategy {self.name!r}: table has shape {t.shape}; expected {shape} "
                "(n_modes * n_info rows, n_actions * n_modes columns)")
        t.sum_duplicates()
        t.eliminate_zeros()
        if (t.data < 0).any() or not np.isfinite(t.data).all():
            raise ModelValidationError(f"strategy {self.name!r}: negative or non-finite weight")
        sums = np.asarray(t.sum(axis=1)).ravel()
        sums = np.where(np.diff(t.indptr) > 0, sums, 1.0)
        bad = np.abs(sums - 1.0) > 1e-12
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            m, i = divmod(r, self.n_info)
            raise ModelValidationError(
                f"strategy {self.name!r}: the distribution for mode {m}, {self.information} {i} "
                f"sums to {float(sums[r])!r}; expected 1")
        t.data /= np.repeat(sums, np.diff(t.indptr))
        object.__setattr__(self, "table", t)
        if not 0 <= int(self.initial_mode) < self.n_modes:
            raise ModelValidationError(
                f"strategy {self.name!r}: initial_mode={self.initial_mode!r}; expected "
                f"0..{self.n_modes - 1}")
        object.__setattr__(self, "initial_mode", int(self.initial_mode))
        if self.mode_names is not None:
            names = tuple(self.mode_names)
            if len(names) != self.n_modes:
                raise ModelValidationError(
                    f"strategy {self.name!r}: {len(names)} mode names for {self.n_modes} modes")
            object.__setattr__(self, "mode_names", names)

    def mode_label(self, m: int) -> str:
        """Name of mode ``m`` (its index when the strategy carries no names)."""
        return self.mode_names[m] if self.mode_names is not None else str(m)

    def _rows(self, mode: np.ndarray, info: np.ndarray) -> np.ndarray:
        mode = np.asarray(mode, dtype=np.int64).ravel()
        info = np.asarray(info, dtype=np.int64).ravel()
        if mode.shape != info.shape:
            raise ParameterError(f"mode has shape {mode.shape}, info {info.shape}; expected equal")
        if len(mode) and (mode.min() < 0 or mode.max() >= self.n_modes):
            raise ParameterError(f"mode out of range 0..{self.n_modes - 1}")
        if len(info) and (info.min() < 0 or info.max() >= self.n_info):
            raise ParameterError(f"{self.information} out of range 0..{self.n_info - 1}")
        return mode * self.n_info + info

    def action_distribution(self, mode: np.ndarray, info: np.ndarray) -> sp.csr_array:
        """Distribution over actions for each (mode, information) of a batch: CSR (batch, n_actions)."""
        rows = self._rows(mode, info)
        sub = self.table[rows]
        collapse = sp.csr_array((np.ones(self.n_actions * self.n_modes),
                                 (np.arange(self.n_actions * self.n_modes),
                                  np.repeat(np.arange(self.n_actions), self.n_modes))),
                                shape=(self.n_actions * self.n_modes, self.n_actions))
        return sp.csr_array(sub @ collapse)

    def next_mode(self, mode: np.ndarray, info: np.ndarray, action: np.ndarray) -> sp.csr_array:
        """Distribution over the next mode given (mode, information, action): CSR (batch, n_modes).

        A row is empty where the strategy never takes ``action`` on that (mode, information).
        """
        rows = self._rows(mode, info)
        action = np.asarray(action, dtype=np.int64).ravel()
        sub = sp.csr_array(self.table[rows]).tocoo()
        a_of, m_of = np.divmod(sub.col.astype(np.int64), self.n_modes)
        keep = a_of == action[sub.row]
        w = sub.data[keep]
        tot = np.bincount(sub.row[keep], weights=w, minlength=len(rows))
        return sp.csr_array((w / tot[sub.row[keep]], (sub.row[keep], m_of[keep])),
                            shape=(len(rows), self.n_modes))

    def __repr__(self) -> str:
        return (f"FiniteMemoryStrategy({self.name!r}, information={self.information!r}, "
                f"n_modes={self.n_modes})")


def from_stationary(task: Task, strategy: StationaryStrategy) -> FiniteMemoryStrategy:
    """A stationary strategy as a one-mode :class:`FiniteMemoryStrategy` (same behaviour).

    Parameters
    ----------
    task : Task
        Gives the number of actions.
    strategy : StationaryStrategy
        Indexed by ``"state"`` or ``"reading"``.
    """
    t = sp.csr_array(strategy.table)
    n_actions = task.model.n_actions
    if t.shape[1] != n_actions:
        raise ModelValidationError(
            f"strategy {strategy.name!r} has {t.shape[1]} action columns; task has {n_actions}")
    # with one mode, column action * 1 + 0 is the action itself
    return FiniteMemoryStrategy(strategy.name, strategy.information, 1, int(t.shape[0]),
                                n_actions, t, 0, ("m0",))
