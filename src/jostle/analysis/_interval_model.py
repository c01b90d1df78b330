"""The interval model and its graph helpers (entry module: :mod:`jostle.analysis.interval`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg

from jostle.errors import ModelValidationError
from jostle.induced import InducedModel
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.model.sparse import SparseModel

__all__ = ["IntervalModel"]


@dataclass(frozen=True, eq=False)
class IntervalModel:
    """An induced model with an ambiguity set per row.

    Parameters
    ----------
    induced : InducedModel
        The layout (states, sensor choices, pairs, rows) and the nominal distributions.
    ambiguity : IntervalSet or L1BallSet
        Rows parallel to ``induced.model``'s rows, over the same states.

    Raises
    ------
    ModelValidationError
        When the ambiguity set has another number of rows or states.
    """

    induced: InducedModel
    ambiguity: IntervalSet | L1BallSet

    def __post_init__(self) -> None:
        m = self.induced.model
        if self.ambiguity.n_rows != m.n_rows:
            raise ModelValidationError(
                f"ambiguity set has {self.ambiguity.n_rows} rows; the induced model has {m.n_rows}")
        if self.ambiguity.n_states != m.n_states:
            raise ModelValidationError(
                f"ambiguity set ranges over {self.ambiguity.n_states} states; the model has "
                f"{m.n_states}")

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.induced.n_states

    @property
    def goal(self) -> np.ndarray:
        """Goal mask."""
        return self.induced.goal

    def __repr__(self) -> str:
        return f"IntervalModel(n_states={self.n_states}, ambiguity={self.ambiguity!r})"


def _kernels_module(n_entries: int) -> Any | None:
    """:mod:`jostle.analysis._kernels_interval` when the engine's rule says to use compiled
    kernels on a model of ``n_entries`` set entries, else None, without importing numba.

    The rule is the point engine's (:func:`jostle.analysis._topo.use_kernels_for`): numba
    installed, and either the kernels loaded already or the model large enough to pay for
    loading them (importing numba costs about half a second in a fresh process)."""
    from jostle.analysis._topo import use_kernels_for

    if not use_kernels_for(n_entries):
        return None
    from jostle.analysis import _kernels_interval

    return _kernels_interval if _kernels_interval.available() else None


# -- layout helpers ------------------------------------------------------------------------------
def _pair_of_row(m: SparseModel) -> np.ndarray:
    return np.repeat(np.arange(m.n_pairs), np.diff(m.pair_ptr))


def _entries_matrix(im: IntervalModel, probs: np.ndarray, rows: np.ndarray | None = None
                    ) -> sp.csr_array:
    a = im.ambiguity
    A = sp.csr_array((probs, a.succ, a.row_ptr), shape=(a.n_rows, a.n_states))
    return A if rows is None else A[rows]


def _adjacency(im: IntervalModel, entry_ok: np.ndarray, sc_ok: np.ndarray | None = None,
               row_ok: np.ndarray | None = None) -> sp.csr_array:
    """State graph s -> t: some allowed sensor choice of s, executed pair, allowed row, entry."""
    ind, m = im.induced, im.induced.model
    R = _entries_matrix(im, entry_ok.astype(np.float64))
    if row_ok is not None:
        R = sp.diags_array(row_ok.astype(np.float64)) @ R
    P2R = sp.csr_array((np.ones(m.n_rows), (_pair_of_row(m), np.arange(m.n_rows))),
                       shape=(m.n_pairs, m.n_rows))
    Wb = sp.csr_array((np.ones_like(ind.W.data), ind.W.indices, ind.W.indptr), shape=ind.W.shape)
    n_sc = len(ind.sc_state)
    keep = np.ones(n_sc) if sc_ok is None else sc_ok.astype(np.float64)
    S2SC = sp.csr_array((keep, (ind.sc_state, np.arange(n_sc))), shape=(im.n_states, n_sc))
    adj = S2SC @ (Wb @ (P2R @ R))
    adj.eliminate_zeros()
    return sp.csr_array(adj)


def _reach_back(adj: sp.csr_array, target: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """States with a path to ``target`` in ``adj`` whose inner states avoid ``blocked``."""
    n = adj.shape[0]
    A = sp.csr_array(adj)
    src = np.repeat(np.arange(n), np.diff(A.indptr))
    keep = ~blocked[src] & (A.data != 0)
    ts = np.flatnonzero(target)
    G = sp.csr_array((np.ones(int(keep.sum()) + len(ts)),
                      (np.concatenate([A.indices[keep], np.full(len(ts), n)]),
                       np.concatenate([src[keep], ts]))), shape=(n + 1, n + 1))
    order = csg.breadth_first_order(G, n, directed=True, return_predecessors=False)
    out = np.zeros(n + 1, dtype=bool)
    out[order] = True
    return out[:n]


def _support_induced(im: IntervalModel) -> InducedModel:
    """The induced model with each row uniform over its possible successors (``u_i > 0``)."""
    ind, m, a = im.induced, im.induced.model, im.ambiguity
    ok = a.possible_within(np.ones(a.n_states, dtype=bool))
    cnt = np.add.reduceat(ok.astype(np.int64), a.row_ptr[:-1])
    row_ptr = np.concatenate([[0], np.cumsum(cnt)])
    prob = np.repeat(1.0 / cnt, cnt)
    sm = SparseModel(n_states=m.n_states, n_actions=m.n_actions, state_ptr=m.state_ptr,
                     pair_action=m.pair_action, pair_ptr=m.pair_ptr, row_ptr=row_ptr,
                     succ=a.succ[ok], prob=prob, atol=1e-9, state_names=m.state_names,
                     action_names=m.action_names)
    return InducedModel(ind.task, ind.strategy_name + "+support", sm, ind.W, ind.sc_ptr, ind.goal,
                        ind.start)


def _sc_all(im: IntervalModel, pair_ok: np.ndarray) -> np.ndarray:
    """Sensor choices all of whose executed pairs are ``pair_ok``."""
    W = im.induced.W
    bad = sp.csr_array((np.ones_like(W.data), W.indices, W.indptr), shape=W.shape) @ (
        ~pair_ok).astype(np.float64)
    return np.asarray(bad) == 0


def _rows_to_pairs_any(im: IntervalModel, row_ok: np.ndarray) -> np.ndarray:
    return np.logical_or.reduceat(row_ok, im.induced.model.pair_ptr[:-1])


def _sc_to_states_any(im: IntervalModel, sc_ok: np.ndarray) -> np.ndarray:
    return np.logical_or.reduceat(sc_ok, im.induced.sc_ptr[:-1])
