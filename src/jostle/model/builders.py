"""Vectorised compilation of SparseModel arrays from COO entries or outcome tables.

``from_coo`` is the one compiler: entries ``(state, action, choice, next, prob)`` are sorted
lexicographically, grouped by ``np.unique``-style boundary detection and cumulative sums.  Other
front ends (outcome dicts, task files) are adapters onto it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from jostle.errors import ModelValidationError
from jostle.model.sparse import STAY_ACTION, SparseModel

__all__ = ["from_coo", "from_outcomes"]


def from_coo(
    n_states: int,
    n_actions: int,
    state: np.ndarray | Sequence[int],
    action: np.ndarray | Sequence[int],
    choice: np.ndarray | Sequence[int],
    next_state: np.ndarray | Sequence[int],
    prob: np.ndarray | Sequence[float],
    *,
    atol: float = 1e-12,
    state_names: Sequence[str] | None = None,
    action_names: Sequence[str] | None = None,
    sum_duplicates: bool = False,
) -> SparseModel:
    """Compile COO entries into a :class:`SparseModel`.

    Parameters
    ----------
    n_states, n_actions : int
        Sizes.  States that get no entry (goal states, dead ends) receive the implicit stay row.
    state, action, choice, next_state : array_like of int, shape (nnz,)
        One entry per (state, action, adversary choice, next state).  Choice ids need not be
        contiguous: they are renumbered in increasing order within each pair.
    prob : array_like of float, shape (nnz,)
        Probability of the entry; each row must sum to 1 within ``atol``.
    sum_duplicates : bool
        Add the probabilities of repeated (state, action, choice, next) entries instead of
        rejecting them (for generators where two moves land on the same cell).

    Raises
    ------
    ModelValidationError
        On a duplicate entry, an index out of range, or a row that is not a distribution.

    Examples
    --------
    >>> m = from_coo(2, 1, [0], [0], [0], [1], [1.0])
    >>> (m.n_pairs, m.n_rows, bool(m.implicit_stay[1]))
    (2, 2, True)
    """
    s = np.asarray(state, dtype=np.int64).ravel()
    a = np.asarray(action, dtype=np.int64).ravel()
    c = np.asarray(choice, dtype=np.int64).ravel()
    t = np.asarray(next_state, dtype=np.int64).ravel()
    p = np.asarray(prob, dtype=np.float64).ravel()
    if not (len(s) == len(a) == len(c) == len(t) == len(p)):
        raise ModelValidationError(
            f"COO arrays differ in length: state {len(s)}, action {len(a)}, choice {len(c)}, "
            f"next {len(t)}, prob {len(p)}")
    n = int(n_states)
    names = tuple(state_names) if state_names is not None else None
    anames = tuple(action_names) if action_names is not None else None

    def lab(k: int) -> str:
        return names[k] if names else str(k)

    for arr, what, hi in ((s, "state", n), (t, "next state", n), (a, "action", n_actions)):
        bad = (arr < 0) | (arr >= hi)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ModelValidationError(f"{what} index {int(arr[k])} out of range 0..{hi - 1}")
    # stay entries for states with no entry
    has = np.zeros(n, dtype=bool)
    has[s] = True
    lonely = np.flatnonzero(~has)
    s = np.concatenate([s, lonely])
    a = np.concatenate([a, np.full(len(lonely), STAY_ACTION)])
    c = np.concatenate([c, np.zeros(len(lonely), dtype=np.int64)])
    t = np.concatenate([t, lonely])
    p = np.concatenate([p, np.ones(len(lonely))])

    order = np.lexsort((t, c, a, s))
    s, a, c, t, p = s[order], a[order], c[order], t[order], p[order]
    m = len(s)
    new_pair = np.ones(m, dtype=bool)
    new_row = np.ones(m, dtype=bool)
    if m > 1:
        new_pair[1:] = (s[1:] != s[:-1]) | (a[1:] != a[:-1])
        new_row[1:] = new_pair[1:] | (c[1:] != c[:-1])
        dup = ~new_row[1:] & (t[1:] == t[:-1])
        if dup.any() and sum_duplicates:
            keep = np.ones(m, dtype=bool)
            keep[1:] = ~dup
            grp = np.cumsum(keep) - 1
            p = np.bincount(grp, weights=p).astype(np.float64)
            s, a, c, t = s[keep], a[keep], c[keep], t[keep]
            new_pair, new_row = new_pair[keep], new_row[keep]
            m = len(s)
        elif dup.any():
            k = int(np.flatnonzero(dup)[0]) + 1
            an = anames[a[k]] if anames and a[k] >= 0 else str(a[k])
            raise ModelValidationError(
                f"duplicate entry: state {lab(int(s[k]))!r}, action {an!r}, choice {int(c[k])}, "
                f"next state {lab(int(t[k]))!r}")
    row_starts = np.flatnonzero(new_row)
    pair_starts = np.flatnonzero(new_pair)
    row_ptr = np.append(row_starts, m)
    # pair_ptr indexes rows: the row number at which each pair starts
    row_id_of_entry = np.cumsum(new_row) - 1
    pair_ptr = np.append(row_id_of_entry[pair_starts], len(row_starts))
    pair_state = s[pair_starts]
    state_ptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(state_ptr, pair_state + 1, 1)
    state_ptr = np.cumsum(state_ptr)
    return SparseModel(
        n_states=n,
        n_actions=int(n_actions),
        state_ptr=state_ptr,
        pair_action=a[pair_starts],
        pair_ptr=pair_ptr,
        row_ptr=row_ptr,
        succ=t,
        prob=p,
        atol=atol,
        state_names=names,
        action_names=anames,
    )


def from_outcomes(
    states: Sequence[str],
    actions: Sequence[str],
    outcomes: Mapping[str, Mapping[str, Sequence[Mapping[str, float]]]],
    *,
    atol: float = 1e-12,
) -> SparseModel:
    """Build a model from ``outcomes[action][state] = [row, ...]``, each row ``{next: prob}``.

    A deterministic outcome is ``[{next: 1.0}]``; an outcome set ``[{x1: 1.0}, {x2: 1.0}]``; a
    distribution ``[{x1: p1, x2: p2}]``; a partial adversary a list of distributions.

    Examples
    --------
    >>> m = from_outcomes(["a", "G"], ["go"], {"go": {"a": [{"G": 0.5, "a": 0.5}]}})
    >>> m.n_rows
    2
    """
    sidx = {name: k for k, name in enumerate(states)}
    aidx = {name: k for k, name in enumerate(actions)}
    cols: list[list[float]] = [[], [], [], [], []]
    for an, table in outcomes.items():
        if an not in aidx:
            raise ModelValidationError(f"unknown action {an!r}; expected one of {list(actions)}")
        for sn, rows in table.items():
            if sn not in sidx:
                raise ModelValidationError(f"action {an!r}: unknown state {sn!r}")
            if len(rows) == 0:
                raise ModelValidationError(f"action {an!r}, state {sn!r}: empty outcome set")
            for ci, row in enumerate(rows):
                if len(row) == 0:
                    raise ModelValidationError(
                        f"action {an!r}, state {sn!r}, choice {ci}: empty distribution")
                for tn, pr in row.items():
                    if tn not in sidx:
                        raise ModelValidationError(
                            f"action {an!r}, state {sn!r}: unknown next state {tn!r}")
                    for col, v in zip(cols, (sidx[sn], aidx[an], ci, sidx[tn], float(pr))):
                        col.append(v)
    return from_coo(len(states), len(actions), *(np.asarray(col) for col in cols), atol=atol,
                    state_names=states, action_names=actions)
