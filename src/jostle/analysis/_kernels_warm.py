"""Warm-up of the compiled kernels (issue 11): every kernel compiled, or loaded from numba's
on-disk cache, on a two-state model, with the signatures a solve uses (read-only model
arrays: :func:`jostle.analysis._kernels.ro`), so that no solve pays a compilation.

Split from :mod:`jostle.analysis._kernels`, whose :func:`~jostle.analysis._kernels.warm` calls
:func:`warm_all` when numba is installed.
"""

from __future__ import annotations

import numpy as np

from jostle.analysis._kernels import _greedy, _topological, is_simple, ro

__all__ = ["warm_all"]


def warm_all() -> None:
    """Compile (or load) every kernel of the engine on a two-state model."""
    i64 = np.int64
    # the model's arrays read-only, as _arrays gives them (one signature per kernel: ro)
    sc_ptr = ro([0, 1, 2], i64)
    w_ptr = ro([0, 1, 2], i64)
    w_idx = ro([0, 1], i64)
    w_val = ro([1.0, 1.0], np.float64)
    pair_ptr = ro([0, 1, 2], i64)
    row_ptr = ro([0, 2, 3], i64)
    succ = ro([0, 1, 1], i64)
    prob = ro([0.5, 0.5, 1.0], np.float64)
    F = np.array([True, False])
    from jostle.analysis._kernels_graph import _adjacency, _max_gap, _sort_within, _tarjan

    _max_gap(row_ptr)

    ptr, adj, loop = _adjacency(2, F, sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr, succ)
    order, comp_ptr = _tarjan(2, F, ptr, adj)
    _sort_within(order, comp_ptr, np.zeros(2, i64))
    v = np.zeros(2)
    one_c = np.ones(2)
    is_simple(sc_ptr, w_ptr, w_val)
    _topological(2, F, v, one_c, True, True, True, 1e-12, 1e-15, 100, 1000, 1, 1000, 1, 1, True,
                 1e-12, 0, order,
                 comp_ptr, loop, sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob)
    from jostle.analysis._kernels_pi import _improve, _policy_matrix, _proper, _residual

    first = np.array([0], i64)
    m_ptr, m_idx, m_val, m_rhs = _policy_matrix(first, np.array([0, -1], i64), v, one_c,
                                                sc_ptr[:-1].copy(), pair_ptr[:-1].copy(),
                                                w_ptr, w_idx, w_val, row_ptr, succ, prob)
    _residual(m_ptr, m_idx, m_val, m_rhs.copy(), m_rhs)
    _improve(first, v, True, sc_ptr[:-1].copy(), pair_ptr[:-1].copy(), sc_ptr, w_ptr, w_idx,
             w_val, pair_ptr, row_ptr, succ, prob)
    _proper(first, np.array([0, -1], i64), sc_ptr[:-1].copy(), pair_ptr[:-1].copy(), w_ptr,
            w_idx, w_val, row_ptr, succ, prob)
    from jostle.analysis._kernels_pi import _greedy_if_proper

    _greedy_if_proper(first, np.array([0, -1], i64), v, True, sc_ptr[:-1].copy(),
                      pair_ptr[:-1].copy(), sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr,
                      succ, prob)
    _greedy(2, F, v, one_c, True, True, sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ,
            prob, sc_ptr[:-1].copy(), pair_ptr[:-1].copy(), np.zeros(2), np.zeros(2))
    from jostle.analysis._kernels_layout import warm as warm_layout

    warm_layout()
    from jostle.analysis._kernels_qual import warm as warm_qual

    rev = warm_qual(sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr, succ)
    from jostle.analysis._kernels_prob1e import warm as warm_prob1e

    warm_prob1e(rev, sc_ptr, w_ptr, w_idx, pair_ptr, row_ptr, succ)
    from jostle.analysis._kernels_cert import warm as warm_cert

    warm_cert(sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob)
    from jostle.analysis._kernels_twosided import warm as warm_twosided

    warm_twosided(sc_ptr, w_ptr, w_idx, w_val, pair_ptr, row_ptr, succ, prob)
    from jostle.analysis._kernels_table import warm as warm_table

    warm_table()
    from jostle.analysis._kernels_interval import warm as warm_interval

    warm_interval()
