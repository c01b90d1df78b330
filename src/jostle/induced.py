"""induce(task, strategy): the model whose only remaining choices are the adversary's (design §1.5).

One robot step at state ``s`` has fixed phases (thesis §2.2.2, §3.6):

1. with a non-deterministic sensor the adversary picks a sensor row (a *sensor choice*) and chance
   the reading;
2. the robot's coins pick the action from the strategy's distribution for what it knows;
3. the adversary, having seen the action, picks a row (outcome or candidate distribution) of
   ``(s, a)``;
4. chance picks the next state from that row.

The adversary sees the whole past and the action just drawn but no coin not yet tossed, so a worst
case computed on this model holds for every resolution of the non-determinism.

Rather than materialising the phases as extra states, the induced model keeps them as levels of
one Bellman operator: ``sc_ptr`` groups each state's sensor choices, ``W`` (n_sensor_choices x
n_pairs) gives the probability with which each pair (s, a) is executed under each sensor choice,
and the model's rows hold the adversary's outcome choices.  One application of the operator is
exactly one robot step, so "within k steps" needs no phase bookkeeping::

    q = rows @ v                                # per row (adversary choice)
    m = maximum.reduceat(q, pair_ptr[:-1])      # adversary picks a row per executed pair
    z = W @ m                                   # robot's coins mix the pairs
    v' = 1 + maximum.reduceat(z, sc_ptr[:-1])   # adversary picks the sensor choice
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from jostle.errors import ModelValidationError
from jostle.model.sparse import STAY_ACTION, SparseModel
from jostle.model.task import Task
from jostle.strategy.tabular import StationaryStrategy

__all__ = ["InducedModel", "induce"]


@dataclass(frozen=True, eq=False)
class InducedModel:
    """A task under a strategy: every remaining choice belongs to the adversary.

    Attributes
    ----------
    task : Task
    strategy_name : str
    model : SparseModel
        Dynamics (for a memoryless strategy, the task's own model).
    W : scipy.sparse.csr_array, shape (n_sensor_choices, n_pairs)
        Probability that each pair is executed under each sensor choice; rows sum to 1.
    sc_ptr : ndarray of int64, shape (n_states + 1,)
        Sensor choices of state ``s`` are ``sc_ptr[s]:sc_ptr[s+1]`` (at least one each).
    goal, start : ndarray of bool
    """

    task: Task
    strategy_name: str
    model: SparseModel
    W: sp.csr_array
    sc_ptr: np.ndarray
    goal: np.ndarray
    start: np.ndarray
    strategy: StationaryStrategy | None = field(default=None, repr=False)

    @property
    def n_states(self) -> int:
        """Number of induced states."""
        return self.model.n_states

    @property
    def state_names(self) -> tuple[str, ...]:
        """Labels of the induced states."""
        return self.task.state_names

    @cached_property
    def sc_state(self) -> np.ndarray:
        """State of each sensor choice."""
        return np.repeat(np.arange(self.n_states), np.diff(self.sc_ptr))

    @cached_property
    def WT(self) -> sp.csr_array:
        """Transpose of W as CSR (pairs -> sensor choices)."""
        return sp.csr_array(self.W.T)

    @cached_property
    def rowsT(self) -> sp.csr_array:
        """Transpose of the rows as CSR (states -> rows having them as successor)."""
        return sp.csr_array(self.model.rows.T)

    @cached_property
    def pair_padding(self) -> np.ndarray | None:
        """Row indices per pair, shape (k, n_pairs), padded with ``n_rows`` (a sentinel).

        Given when the largest pair has ``1 < k <= 4`` rows and the padding costs at most twice
        the rows (the adversary's max over a pair is then ``k - 1`` elementwise maxima); else
        None.
        """
        m = self.model
        sizes = np.diff(m.pair_ptr)
        k = int(sizes.max()) if len(sizes) else 0
        if not (1 < k <= 4 and k * m.n_pairs <= 2 * m.n_rows):
            return None
        offs = np.arange(k)
        idx = m.pair_ptr[:-1, None] + offs[None, :]
        return np.ascontiguousarray(np.where(offs[None, :] < sizes[:, None], idx, m.n_rows).T)

    @cached_property
    def deterministic_w(self) -> bool:
        """True when every sensor choice executes exactly one pair, with weight 1."""
        W = self.W
        return bool(W.nnz == W.shape[0] and (np.diff(W.indptr) == 1).all()
                    and (W.data == 1.0).all())

    def exact_weights(self) -> dict[tuple[int, int], Fraction]:
        """Exact W entries ``{(sensor choice, pair): Fraction}`` (small models only; built once)."""
        return dict(self._exact_weights_cached)

    @cached_property
    def _exact_weights_cached(self) -> dict[tuple[int, int], Fraction]:
        return _exact_weights(self)

    def __repr__(self) -> str:
        return (f"InducedModel(task={self.task.name!r}, strategy={self.strategy_name!r}, "
                f"n_states={self.n_states}, n_rows={self.model.n_rows})")


def induce(task: Task, strategy: StationaryStrategy) -> InducedModel:
    """Compose a task with a stationary strategy into an :class:`InducedModel`.

    Parameters
    ----------
    task : Task
    strategy : StationaryStrategy
        Indexed by state or by the task sensor's reading.

    Raises
    ------
    ModelValidationError
        When the strategy puts mass on an action that does not apply at a state consistent with the
        information (naming reading, action and state), or gives no action at a non-goal state
        where some action applies.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> task = jostle.tasks.three_state()
    >>> induce(task, uniform(task)).W.shape
    (3, 5)
    """
    m = task.model
    n = m.n_states
    goal = task.goal
    sensor = task.sensor
    assert sensor is not None
    free = goal | m.implicit_stay  # states that just stay: goal (absorbing) and dead ends
    if strategy.information == "state":
        if strategy.n_info != n:
            raise ModelValidationError(
                f"strategy {strategy.name!r} has {strategy.n_info} state rows; task has {n} states")
        coo = strategy.table.tocoo()
        s_of, a_of, w = coo.row.astype(np.int64), coo.col.astype(np.int64), coo.data
        sc_of = s_of.copy()  # one sensor choice per state, indexed by state
        keep = ~free[s_of]
        s_of, a_of, w, sc_of = s_of[keep], a_of[keep], w[keep], sc_of[keep]
        pair = m.pair_indices(s_of, a_of)
        if (pair < 0).any():
            k = int(np.flatnonzero(pair < 0)[0])
            raise ModelValidationError(
                f"strategy {strategy.name!r} puts mass {w[k]:g} on action "
                f"{task.action_names[a_of[k]]!r}, which does not apply in state "
                f"{task.state_names[s_of[k]]!r}")
        n_sc_per_state = np.ones(n, dtype=np.int64)
    else:
        if strategy.n_info != len(sensor.readings):
            raise ModelValidationError(
                f"strategy {strategy.name!r} has {strategy.n_info} reading rows; the sensor has "
                f"{len(sensor.readings)} readings")
        sw = (sensor.matrix @ strategy.table).tocoo()  # (sensor rows, actions)
        j_of, a_of, w = sw.row.astype(np.int64), sw.col.astype(np.int64), sw.data
        s_of = sensor.row_state[j_of]
        n_sc_per_state = np.diff(sensor.state_ptr).astype(np.int64)
        n_sc_per_state[free] = 1
        # renumber sensor choices after collapsing free states to one choice
        sc_ptr0 = np.concatenate([[0], np.cumsum(n_sc_per_state)])
        local = j_of - sensor.state_ptr[s_of]
        sc_of = sc_ptr0[s_of] + local
        keep = ~free[s_of]
        j_of, s_of, a_of, w, sc_of = j_of[keep], s_of[keep], a_of[keep], w[keep], sc_of[keep]
        pair = m.pair_indices(s_of, a_of)
        if (pair < 0).any():
            k = int(np.flatnonzero(pair < 0)[0])
            j, a = int(j_of[k]), int(a_of[k])
            reads = sensor.reading[sensor.row_ptr[j]:sensor.row_ptr[j + 1]]
            tab = strategy.table
            r = next(int(r) for r in reads
                     if a in tab.indices[tab.indptr[r]:tab.indptr[r + 1]])
            raise ModelValidationError(
                f"strategy {strategy.name!r} puts mass on action {task.action_names[a]!r} for "
                f"reading {sensor.readings[r]!r}, but that action does not apply in state "
                f"{task.state_names[int(s_of[k])]!r}, which can give that reading")
    sc_ptr = np.concatenate([[0], np.cumsum(n_sc_per_state)]).astype(np.int64)
    n_sc = int(sc_ptr[-1])
    # free states: one sensor choice executing their first pair with weight 1
    fs = np.flatnonzero(free)
    rows_sc = np.concatenate([sc_of, sc_ptr[fs]])
    cols_pair = np.concatenate([pair, m.state_ptr[fs]])
    data = np.concatenate([w, np.ones(len(fs))])
    W = sp.csr_array((data, (rows_sc, cols_pair)), shape=(n_sc, m.n_pairs))
    W.sum_duplicates()
    sums = np.asarray(W.sum(axis=1)).ravel()
    bad = np.abs(sums - 1.0) > 1e-9
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        s = int(np.searchsorted(sc_ptr, k, side="right") - 1)
        what = "gives no action" if sums[k] == 0 else f"gives total weight {sums[k]:g}"
        extra = "" if strategy.information == "state" else " for a reading this state can give"
        raise ModelValidationError(
            f"strategy {strategy.name!r} {what} in state {task.state_names[s]!r}{extra}; "
            "expected a distribution over the actions that apply there")
    W = sp.csr_array((W.data / np.repeat(sums, np.diff(W.indptr)), W.indices, W.indptr),
                     shape=W.shape)
    return InducedModel(task, strategy.name, m, W, sc_ptr, goal, task.start, strategy)


def _exact_weights(ind: InducedModel) -> dict[tuple[int, int], Fraction]:
    """Exact W entries from the task's and strategy's exact data (falls back to float -> Fraction)."""
    strat = ind.strategy
    task = ind.task
    m = ind.model
    out: dict[tuple[int, int], Fraction] = {}
    W = ind.W
    if strat is None or strat.table_exact is None:
        for i in range(W.shape[0]):
            for k in range(W.indptr[i], W.indptr[i + 1]):
                out[(i, int(W.indices[k]))] = Fraction(float(W.data[k])).limit_denominator(10**12)
        return out
    free = ind.goal | m.implicit_stay
    sensor = task.sensor
    assert sensor is not None
    # the strategy's exact weights grouped by information index, once (scanning the whole table
    # per state made this quadratic: 1.1 million lookups on a 611-state model)
    by_info: dict[int, list[tuple[int, Fraction]]] = {}
    for (i, a), w in strat.table_exact.items():
        by_info.setdefault(int(i), []).append((int(a), w))
    for s in range(m.n_states):
        base = int(ind.sc_ptr[s])
        if free[s]:
            out[(base, int(m.state_ptr[s]))] = Fraction(1)
            continue
        if strat.information == "state":
            dists = [{s: Fraction(1)}]
            key_is_state = True
        else:
            key_is_state = False
            dists = []
            for j in range(int(sensor.state_ptr[s]), int(sensor.state_ptr[s + 1])):
                d: dict[int, Fraction] = {}
                for e in range(int(sensor.row_ptr[j]), int(sensor.row_ptr[j + 1])):
                    pe = (sensor.prob_exact[e] if sensor.prob_exact is not None
                          else Fraction(float(sensor.prob[e])).limit_denominator(10**12))
                    d[int(sensor.reading[e])] = d.get(int(sensor.reading[e]), Fraction(0)) + pe
                dists.append(d)
        for c, d in enumerate(dists):
            acc: dict[int, Fraction] = {}
            for info, pinfo in d.items():
                for a, w in by_info.get(info, ()):
                    pair = m.pair_index(s, a)
                    acc[pair] = acc.get(pair, Fraction(0)) + pinfo * w
            _ = key_is_state
            for pair, w in acc.items():
                if w:
                    out[(base + c, pair)] = w
    return out


_ = STAY_ACTION
