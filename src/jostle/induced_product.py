"""induce_product(task, strategy): a task under a finite-memory strategy (design §1.5).

The product is explored from the start only: its states are the reachable pairs *(task state,
mode)*.  One robot step at product state ``(s, m)`` has the phases of :mod:`jostle.induced`:

1. the adversary picks a sensor row of ``s`` and chance the reading ``σ`` (under
   ``information="state"`` the robot reads ``s`` itself, one sensor choice);
2. the robot's coins draw *(action a, next mode m')* from the strategy's row for ``(m, σ)``;
3. the adversary, having seen ``a``, picks a row of ``(s, a)``;
4. chance picks ``s'``; the next product state is ``(s', m')``.

Because the next mode may depend on the reading, a product *pair* is ``((s, m), (a, m'))``: its
action id in the product model numbers the distinct ``(a, m')`` combinations (in increasing order
of ``a * n_modes + m'``), and its rows are the task's rows of ``(s, a)`` remapped to product
successors.  ``W`` mixes the pairs under each sensor choice, exactly as :func:`jostle.induced.induce`
does, so every analysis reads a product model as it reads any induced model, and a worst case
computed on it holds for every adversary (the adversary of the product sees the mode, which only
strengthens it).  Goal states and dead ends keep one implicit stay pair.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from jostle._segments import ranges as _ranges
from jostle.errors import ModelValidationError, ParameterError, StateLimitError
from jostle.induced import InducedModel
from jostle.model.builders import from_coo
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.strategy.finite import FiniteMemoryStrategy
from jostle.strategy.knowledge import KeyInterner

__all__ = ["ProductModel", "induce_product"]


@dataclass(frozen=True, eq=False)
class ProductModel(InducedModel):
    """An :class:`~jostle.induced.InducedModel` over reachable (task state, mode) pairs.

    Attributes
    ----------
    product_state, product_mode : ndarray of int64, shape (n_states,)
        The task state and the strategy mode of each product state.
    pair_combo_action, pair_combo_mode : ndarray of int64, shape (n_pairs,)
        Task action and next mode of each product pair (-1 for implicit stays).
    finite_strategy : FiniteMemoryStrategy
    """

    product_state: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    product_mode: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    pair_combo_action: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    pair_combo_mode: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    finite_strategy: FiniteMemoryStrategy | None = field(default=None, repr=False)

    @cached_property
    def _names(self) -> tuple[str, ...]:
        sn = self.task.state_names
        fs = self.finite_strategy
        if fs is None or fs.n_modes == 1:
            return tuple(sn[int(s)] for s in self.product_state)
        return tuple(f"{sn[int(s)]}|{fs.mode_label(int(m))}"
                     for s, m in zip(self.product_state, self.product_mode))

    @property
    def state_names(self) -> tuple[str, ...]:
        """Labels ``"state|mode"`` of the product states (``"state"`` with one mode)."""
        return self._names

    def __repr__(self) -> str:
        return (f"ProductModel(task={self.task.name!r}, strategy={self.strategy_name!r}, "
                f"n_states={self.n_states}, n_rows={self.model.n_rows})")




def _choices(task: Task, strategy: FiniteMemoryStrategy, s: np.ndarray, mode: np.ndarray,
             free: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per (product state k, local sensor choice c): entries (k, c, combo column, weight)."""
    sensor = task.sensor
    assert sensor is not None
    if strategy.information == "state":
        k = np.arange(len(s))
        c = np.zeros(len(s), dtype=np.int64)
        info = s.astype(np.int64)
        p = np.ones(len(s))
    else:
        ok, j = _ranges(sensor.state_ptr[s], sensor.state_ptr[s + 1])
        own, e = _ranges(sensor.row_ptr[j], sensor.row_ptr[j + 1])
        k = ok[own]
        c = (j - sensor.state_ptr[s[ok]])[own]
        info = sensor.reading[e].astype(np.int64)
        p = sensor.prob[e]
    keep = ~free[s[k]]
    k, c, info, p = k[keep], c[keep], info[keep], p[keep]
    rows = mode[k] * strategy.n_info + info
    t = strategy.table
    own, e = _ranges(t.indptr[rows], t.indptr[rows + 1])
    return k, c, info, rows, own, t.indices[e].astype(np.int64), p[own] * t.data[e]


def induce_product(task: Task, strategy: FiniteMemoryStrategy, *,
                   max_states: int | None = None) -> ProductModel:
    """Compose a task with a finite-memory strategy into a :class:`ProductModel`.

    Parameters
    ----------
    task : Task
    strategy : FiniteMemoryStrategy
        Indexed by the task sensor's readings (``information="reading"``) or by states.
    max_states : int, optional
        Limit on product states; exceeding it raises :class:`StateLimitError`.

    Returns
    -------
    ProductModel
        Start states ``(s, initial_mode)`` for ``s`` in K0.

    Raises
    ------
    ModelValidationError
        When the strategy's sizes do not match the task, puts mass on an action that does not
        apply in a reachable state, or gives no action for information that can occur there.
    StateLimitError
        With the number of product states reached.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.strategy.finite import from_stationary
    >>> from jostle.analysis import expected_steps
    >>> t = jostle.tasks.three_state()
    >>> round(expected_steps(induce_product(t, from_stationary(t, uniform(t)))).start, 9)
    2.0
    """
    if max_states is not None and (not isinstance(max_states, int) or max_states < 1):
        raise ParameterError(f"max_states={max_states!r}; expected an integer >= 1 or None")
    m = task.model
    sensor = task.sensor
    assert sensor is not None
    n_info = m.n_states if strategy.information == "state" else len(sensor.readings)
    if strategy.n_info != n_info or strategy.n_actions != m.n_actions:
        raise ModelValidationError(
            f"strategy {strategy.name!r} has n_info={strategy.n_info}, n_actions="
            f"{strategy.n_actions}; task {task.name!r} needs {n_info} {strategy.information} "
            f"values and {m.n_actions} actions")
    nm = strategy.n_modes
    goal = np.asarray(task.goal, bool)
    free = goal | np.asarray(m.implicit_stay, bool)
    interner = KeyInterner()
    s0 = np.flatnonzero(task.start).astype(np.int64)
    interner.intern(s0 * nm + strategy.initial_mode)
    st_parts = [s0]
    md_parts = [np.full(len(s0), strategy.initial_mode, dtype=np.int64)]
    fs, fm = st_parts[0], md_parts[0]
    while len(fs):
        k, _c, info, _rows, own, col, _w = _choices(task, strategy, fs, fm, free)
        a, m2 = np.divmod(col, nm)
        s_of = fs[k[own]]
        pair = task.model.pair_indices(s_of, a)
        if (pair < 0).any():
            q = int(np.flatnonzero(pair < 0)[0])
            raise ModelValidationError(
                f"strategy {strategy.name!r} puts mass on action {task.action_names[a[q]]!r} in "
                f"mode {strategy.mode_label(int(fm[k[own[q]]]))!r} for {strategy.information} "
                f"{_info_label(task, strategy, int(info[own[q]]))!r}, but that action does not "
                f"apply in state {task.state_names[int(s_of[q])]!r}, which is reachable there")
        r_own, r = _ranges(m.pair_ptr[pair], m.pair_ptr[pair + 1])
        e_own, e = _ranges(m.row_ptr[r], m.row_ptr[r + 1])
        nxt_s = m.succ[e].astype(np.int64)
        nxt_m = m2[r_own[e_own]]
        before = len(interner)
        ids = interner.intern(nxt_s * nm + nxt_m)
        fresh = ids >= before
        uid, first = np.unique(ids[fresh], return_index=True)
        fs, fm = nxt_s[fresh][first], nxt_m[fresh][first]
        st_parts.append(fs)
        md_parts.append(fm)
        if max_states is not None and len(interner) > max_states:
            raise StateLimitError(
                f"product of task {task.name!r} and strategy {strategy.name!r} exceeded "
                f"max_states={max_states} ({len(interner)} reached)", n_states=len(interner))
        _ = uid
    ps = np.concatenate(st_parts)
    pm = np.concatenate(md_parts)
    n = len(ps)
    # every product state's (sensor choice, combo, weight)
    k, c, info, _rows, own, col, w = _choices(task, strategy, ps, pm, free)
    # no action for information that occurs at a non-free state
    got = np.zeros(len(k), dtype=bool)
    got[own] = True
    if not got.all():
        q = int(np.flatnonzero(~got)[0])
        raise ModelValidationError(
            f"strategy {strategy.name!r} gives no action in mode "
            f"{strategy.mode_label(int(pm[k[q]]))!r} for {strategy.information} "
            f"{_info_label(task, strategy, int(info[q]))!r}, which state "
            f"{task.state_names[int(ps[k[q]])]!r} can give there")
    kk = k[own]
    combo_key, combo_id = np.unique(col, return_inverse=True)
    combo_id = combo_id.ravel()
    # distinct (product state, combo)
    pc = np.unique(kk * len(combo_key) + combo_id)
    P_of, C_of = np.divmod(pc, len(combo_key))
    a_of, m2_of = np.divmod(combo_key[C_of], nm)
    tpair = task.model.pair_indices(ps[P_of], a_of)
    r_own, r = _ranges(m.pair_ptr[tpair], m.pair_ptr[tpair + 1])
    e_own, e = _ranges(m.row_ptr[r], m.row_ptr[r + 1])
    src = P_of[r_own[e_own]]
    nxt = interner.lookup(m.succ[e].astype(np.int64) * nm + m2_of[r_own[e_own]])
    choice = (r - m.pair_ptr[tpair][r_own])[e_own]
    model = from_coo(n, max(len(combo_key), 1), src, C_of[r_own[e_own]], choice, nxt, m.prob[e],
                     atol=m.atol)
    # W: sensor choices x product pairs
    n_sc = np.where(free[ps], 1, np.diff(sensor.state_ptr)[ps] if strategy.information == "reading"
                    else 1).astype(np.int64)
    sc_ptr = np.concatenate([[0], np.cumsum(n_sc)]).astype(np.int64)
    width = len(combo_key) + 1
    pkeys = model.pair_state * width + (model.pair_action.astype(np.int64) + 1)
    q = kk * width + combo_id + 1
    ppos = np.searchsorted(pkeys, q)
    fidx = np.flatnonzero(free[ps])
    W = sp.csr_array((np.concatenate([w, np.ones(len(fidx))]),
                      (np.concatenate([sc_ptr[kk] + c[own], sc_ptr[fidx]]),
                       np.concatenate([ppos, model.state_ptr[fidx]]))),
                     shape=(int(sc_ptr[-1]), model.n_pairs))
    W.sum_duplicates()
    sums = np.asarray(W.sum(axis=1)).ravel()
    bad = np.abs(sums - 1.0) > 1e-9
    if bad.any():  # pragma: no cover - guarded by the checks above
        raise ModelValidationError(
            f"strategy {strategy.name!r}: a sensor choice executes total weight "
            f"{sums[int(np.flatnonzero(bad)[0])]:g}; expected 1")
    W = sp.csr_array((W.data / np.repeat(sums, np.diff(W.indptr)), W.indices, W.indptr),
                     shape=W.shape)
    start = np.zeros(n, dtype=bool)
    start[:len(s0)] = True
    combo_a, combo_m = np.divmod(combo_key, nm)
    pa = model.pair_action.astype(np.int64)
    stay = pa == STAY_ACTION
    pad_a = np.append(combo_a, -1)  # index -1 (stay) lands on the pad
    pad_m = np.append(combo_m, -1)
    pca = np.where(stay, -1, pad_a[pa])
    pcm = np.where(stay, -1, pad_m[pa])
    return ProductModel(task, strategy.name, model, W, sc_ptr, goal[ps], start, None,
                        ps, pm, pca, pcm, strategy)


def _info_label(task: Task, strategy: FiniteMemoryStrategy, i: int) -> str:
    if strategy.information == "state":
        return task.state_names[i]
    assert task.sensor is not None
    return task.sensor.readings[i]
