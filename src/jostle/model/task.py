"""Task and Sensor: a model plus goal, initial knowledge state, sensing and labels (thesis §2.2)."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_choice
from jostle.errors import ModelValidationError
from jostle.model.sparse import SparseModel

__all__ = ["SENSOR_KINDS", "Sensor", "Task"]

#: Sensor kinds of thesis §2.2.3: goal recognition only, perfect, non-deterministic reading sets,
#: probabilistic readings.
SENSOR_KINDS = ("goal", "perfect", "sets", "probabilistic")


def _ro(a: np.ndarray, dtype: type) -> np.ndarray:
    out: np.ndarray = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Sensor:
    """A sensor: per state, adversary choices, each a distribution over readings.

    The same grouped layout as :class:`SparseModel`, one level down: the sensor rows of state
    ``s`` are ``state_ptr[s]:state_ptr[s+1]`` (the adversary picks one: a non-deterministic
    sensor has one point-mass row per possible reading), and row ``j`` has readings
    ``reading[row_ptr[j]:row_ptr[j+1]]`` with probabilities ``prob[...]``.

    Parameters
    ----------
    kind : {"goal", "perfect", "sets", "probabilistic"}
    readings : tuple of str
        Reading labels.
    state_ptr, row_ptr, reading, prob : ndarray
    """

    kind: str
    readings: tuple[str, ...]
    state_ptr: np.ndarray
    row_ptr: np.ndarray
    reading: np.ndarray
    prob: np.ndarray
    prob_exact: tuple[Fraction, ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_choice("sensor type", self.kind, SENSOR_KINDS)
        object.__setattr__(self, "readings", tuple(self.readings))
        for k, dt in (("state_ptr", np.int64), ("row_ptr", np.int64), ("reading", np.int64),
                      ("prob", np.float64)):
            object.__setattr__(self, k, _ro(getattr(self, k), dt))
        if (np.diff(self.state_ptr) < 1).any() or (np.diff(self.row_ptr) < 1).any():
            raise ModelValidationError("sensor: every state needs a reading row and every row a reading")
        if len(self.reading) and (self.reading.min() < 0 or self.reading.max() >= len(self.readings)):
            raise ModelValidationError("sensor: reading index out of range")
        if (self.prob <= 0).any() or not np.isfinite(self.prob).all():
            raise ModelValidationError("sensor: reading probabilities must be in (0, 1]")
        sums = np.add.reduceat(self.prob, self.row_ptr[:-1])
        if (np.abs(sums - 1) > 1e-12).any():
            j = int(np.flatnonzero(np.abs(sums - 1) > 1e-12)[0])
            raise ModelValidationError(f"sensor row {j} sums to {float(sums[j])!r}; expected 1")

    @property
    def n_states(self) -> int:
        """Number of task states the sensor covers."""
        return len(self.state_ptr) - 1

    @property
    def n_rows(self) -> int:
        """Number of sensor rows (state, adversary choice)."""
        return int(self.state_ptr[-1])

    @cached_property
    def matrix(self) -> sp.csr_array:
        """Sensor rows as CSR of shape (n_rows, n_readings)."""
        return sp.csr_array((self.prob, self.reading, self.row_ptr),
                            shape=(self.n_rows, len(self.readings)))

    @cached_property
    def row_state(self) -> np.ndarray:
        """State of each sensor row."""
        return np.repeat(np.arange(self.n_states), np.diff(self.state_ptr))

    def possible_readings(self, s: int) -> np.ndarray:
        """Reading ids state ``s`` can give (any adversary choice)."""
        lo, hi = int(self.row_ptr[self.state_ptr[s]]), int(self.row_ptr[self.state_ptr[s + 1]])
        return np.unique(self.reading[lo:hi])

    @cached_property
    def support(self) -> sp.csr_array:
        """Boolean (n_states, n_readings) CSR: which readings each state can give."""
        rs = self.row_state[np.repeat(np.arange(self.n_rows), np.diff(self.row_ptr))]
        m = sp.coo_array((np.ones(len(rs)), (rs, self.reading)),
                         shape=(self.n_states, len(self.readings))).tocsr()
        m.data[:] = 1.0
        return m

    @staticmethod
    def goal_only(goal: np.ndarray) -> Sensor:
        """Goal recognition only (the near-sensorless default): readings "goal"/"not-goal"."""
        g = np.asarray(goal, dtype=bool)
        n = len(g)
        return Sensor("goal", ("not-goal", "goal"), np.arange(n + 1), np.arange(n + 1),
                      g.astype(np.int64), np.ones(n))

    @staticmethod
    def perfect(state_names: tuple[str, ...]) -> Sensor:
        """Perfect sensing: the reading is the state."""
        n = len(state_names)
        return Sensor("perfect", state_names, np.arange(n + 1), np.arange(n + 1),
                      np.arange(n), np.ones(n))


@dataclass(frozen=True, eq=False)
class Task:
    """A robot task: dynamics, goal, initial knowledge state, sensor and labels (thesis §2.2.1).

    Parameters
    ----------
    name : str
    model : SparseModel
        The dynamics, with state and action names.
    goal : ndarray of bool, shape (n_states,)
        Goal states (absorbing for every analysis).
    start : ndarray of bool, shape (n_states,)
        The initial knowledge state K0: the robot may start in any of these; the adversary picks.
    sensor : Sensor
        Defaults to goal recognition only.
    prob_exact : tuple of Fraction, optional
        Exact probabilities parallel to ``model.prob`` (for ``--exact`` analyses).
    """

    name: str
    model: SparseModel
    goal: np.ndarray
    start: np.ndarray
    sensor: Sensor | None = None
    prob_exact: tuple[Fraction, ...] | None = field(default=None, repr=False)
    strategies: dict[str, object] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        n = self.model.n_states
        goal = _ro(self.goal, bool)
        start = _ro(self.start, bool)
        if goal.shape != (n,) or start.shape != (n,):
            raise ModelValidationError(f"goal/start masks must have shape ({n},)")
        if not goal.any():
            raise ModelValidationError(f"task {self.name!r}: the goal set is empty")
        if not start.any():
            raise ModelValidationError(f"task {self.name!r}: the start knowledge state is empty")
        if self.model.state_names is None or self.model.action_names is None:
            raise ModelValidationError("a task's model must carry state and action names")
        sensor = self.sensor if self.sensor is not None else Sensor.goal_only(goal)
        if sensor.n_states != n:
            raise ModelValidationError(f"sensor covers {sensor.n_states} states; the task has {n}")
        if self.prob_exact is not None and len(self.prob_exact) != self.model.nnz:
            raise ModelValidationError("prob_exact must parallel model.prob")
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "sensor", sensor)

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.model.n_states

    @property
    def state_names(self) -> tuple[str, ...]:
        """State labels."""
        names = self.model.state_names
        return names if names is not None else tuple(map(str, range(self.n_states)))

    @property
    def action_names(self) -> tuple[str, ...]:
        """Action labels."""
        names = self.model.action_names
        return names if names is not None else tuple(map(str, range(self.model.n_actions)))

    def state_index(self, name: str) -> int:
        """Index of the state called ``name``."""
        try:
            return self._state_lookup[name]
        except KeyError:
            raise ModelValidationError(f"task {self.name!r} has no state {name!r}") from None

    @cached_property
    def _state_lookup(self) -> dict[str, int]:
        return {s: k for k, s in enumerate(self.state_names)}

    @cached_property
    def goal_recognizable(self) -> bool:
        """True when no reading can come from both a goal and a non-goal state (§3.9.4)."""
        assert self.sensor is not None
        sup = self.sensor.support
        g = sup[self.goal].sum(axis=0) > 0
        ng = sup[~self.goal].sum(axis=0) > 0
        return not bool((np.asarray(g) & np.asarray(ng)).any())

    def with_goal(self, goal: np.ndarray) -> Task:
        """A copy with another goal mask (the sensor is rebuilt when it is goal recognition)."""
        assert self.sensor is not None
        sensor = Sensor.goal_only(goal) if self.sensor.kind == "goal" else self.sensor
        return Task(self.name, self.model, goal, self.start & ~np.asarray(goal, bool)
                    if (self.start & ~np.asarray(goal, bool)).any() else self.start,
                    sensor, self.prob_exact, self.strategies)

    def __repr__(self) -> str:
        try:
            kind = self.sensor.kind if self.sensor is not None else "?"
            return (f"Task({self.name!r}, n_states={self.n_states}, "
                    f"n_actions={self.model.n_actions}, goal={int(self.goal.sum())}, "
                    f"start={int(self.start.sum())}, sensor={kind!r})")
        except Exception:
            return "Task(<invalid>)"
