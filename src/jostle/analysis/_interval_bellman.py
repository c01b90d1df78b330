"""Inner problem by sorting, interval Bellman operator (entry: :mod:`jostle.analysis.interval`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle.analysis._interval_model import IntervalModel, _kernels_module
from jostle.analysis._linalg import StackedRows
from jostle.model.ambiguity import IntervalSet, L1BallSet

__all__: list[str] = []


# -- the inner problem, fast --------------------------------------------------------------------
def _row_params(aset: IntervalSet | L1BallSet
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(base, slack, budget, free)`` of every entry and row: for intervals the lower bounds,
    ``u - l``, ``1 - sum l`` and "the budget and the slack are positive"; for L1 balls the
    centre, the centre, ``min(r / 2, 1)`` and "``r > 0`` and two entries or more"."""
    ptr = aset.row_ptr
    if isinstance(aset, IntervalSet):
        base = np.asarray(aset.lower, dtype=np.float64)
        slack = np.asarray(aset.upper - aset.lower, dtype=np.float64)
        budget = 1.0 - np.add.reduceat(base, ptr[:-1])
        free = (budget > 0) & (np.add.reduceat(slack, ptr[:-1]) > 0)
    else:
        base = slack = np.asarray(aset.center_prob, dtype=np.float64)
        budget = np.minimum(aset.radius / 2.0, 1.0)
        free = (aset.radius > 0) & (np.diff(ptr) > 1)
    return base, slack, np.broadcast_to(budget, free.shape), free


class _Inner:
    """The adversary's exact inner problem for every row at once, cached per ambiguity set.

    Same optimum as :meth:`IntervalSet.extreme` / :meth:`L1BallSet.extreme` (ties broken by
    successor, so the same vertex), computed faster and more accurately:

    * rows without freedom (interval rows whose slack or free budget is zero, e.g. point
      intervals; L1 balls of radius 0) are never sorted: their member is ``l`` (or the centre);
    * the other rows are grouped by size (power-of-two buckets, padded), each bucket a 2-D array
      sorted along its rows by a stable ``argsort``, and the per-row cumulative sums are taken
      along the rows (exact per row, where one global cumulative sum loses ~1e-16 x nnz);
    * the member depends on the values only through the row's order, so the last order and
      member of every row are kept: a call checks the orders (one gather and one comparison per
      entry) and sorts and recomputes only the rows whose order the new values break (value and
      policy iteration change few orders per step).
    """

    def __init__(self, aset: IntervalSet | L1BallSet) -> None:
        self.aset = aset
        self.interval = isinstance(aset, IntervalSet)
        ptr = aset.row_ptr
        size = np.diff(ptr)
        base, slack, budget, free = _row_params(aset)
        self.base, self.slack = np.append(base, 0.0), np.append(slack, 0.0)
        self.key = np.empty(aset.nnz + 1)
        self.buckets: list[dict[str, Any]] = []
        self.out: dict[bool, np.ndarray] = {}
        # the sets' sparsity pattern as a matrix whose data each product replaces
        self.pattern = sp.csr_array((np.zeros(aset.nnz), aset.succ, ptr),
                                    shape=(aset.n_rows, aset.n_states))
        rows = np.flatnonzero(free)
        if len(rows) == 0:
            return
        bk = np.ceil(np.log2(size[rows])).astype(np.int64)
        for b in np.unique(bk):
            rb = rows[bk == b]
            width = int(size[rb].max())
            offs = np.arange(width)
            valid = offs[None, :] < size[rb][:, None]
            ent = np.where(valid, ptr[rb][:, None] + offs[None, :], aset.nnz)  # nnz: padding
            boundary = np.zeros(ent.size - 1, dtype=bool)
            boundary[width - 1::width] = True
            self.buckets.append({"ent": ent, "budget": budget[rb], "state": {}, "width": width,
                                 "boundary": boundary})

    def extreme(self, values: np.ndarray, *, maximize: bool, copy: bool = True) -> np.ndarray:
        """Per-entry probabilities of the adversary's optimal member of every row's set (with
        ``copy=False``, a view of the cached member: read only, valid until the next call)."""
        aset = self.aset
        out = self.out.get(maximize)
        if out is None:
            out = self.base.copy()
            self.out[maximize] = out
        if not self.buckets:  # no row has freedom (point intervals, radius 0): the member is fixed
            return out[:-1].copy() if copy else out[:-1]
        v = np.asarray(values, dtype=np.float64)
        big = np.finfo(np.float64).max
        # sort key: intervals best first (padding last), L1 balls worst first (padding first)
        sign = -1.0 if maximize == self.interval else 1.0
        key = self.key  # one buffer for every call: nnz entries and the padding's slot
        body = key[:-1]
        np.take(v, aset.succ, out=body)
        if sign != 1.0:
            np.negative(body, out=body)
        if self.interval:
            key[-1] = np.inf
        else:
            np.clip(body, -big, big, out=body)
            key[-1] = -np.inf
        for bk in self.buckets:
            st = bk["state"].get(maximize)
            if st is None:
                perm = np.argsort(key[bk["ent"]], axis=1, kind="stable")
                rr = np.arange(len(perm))[:, None]
                inc = np.zeros(perm.size - 1, dtype=bool)
                st = {"gidx": bk["ent"][rr, perm], "inc": inc}
                self._set_inc(bk, inc, np.arange(len(perm)), perm)
                bk["state"][maximize] = st
                self._member(bk, st, None, out)
                continue
            # flat comparisons of neighbours; pairs across a row boundary count as in order
            ks = key[st["gidx"].ravel()]
            ok = (ks[1:] > ks[:-1]) | ((ks[1:] == ks[:-1]) & st["inc"]) | bk["boundary"]
            bad = np.flatnonzero(~ok)
            if len(bad):
                bad = np.unique(bad // bk["width"])
                ent = bk["ent"][bad]
                perm = np.argsort(key[ent], axis=1, kind="stable")
                rr = np.arange(len(bad))[:, None]
                st["gidx"][bad] = ent[rr, perm]
                inc = st["inc"].reshape(-1)
                self._set_inc(bk, inc, bad, perm)
                self._member(bk, st, bad, out)
        res: np.ndarray = out[:-1].copy() if copy else out[:-1]
        return res

    @staticmethod
    def _set_inc(bk: dict[str, Any], inc: np.ndarray, rows: np.ndarray, perm: np.ndarray) -> None:
        """Flat flags "entry k+1 follows entry k in the row's original order" for ``rows``."""
        w = bk["width"]
        if w < 2:
            return
        pos = (rows[:, None] * w + np.arange(w - 1)[None, :]).ravel()
        inc[pos] = (perm[:, 1:] > perm[:, :-1]).ravel()

    def _member(self, bk: dict[str, Any], st: dict[str, Any], sel: np.ndarray | None,
                out: np.ndarray) -> None:
        """Write the greedy member of the bucket's rows ``sel`` (all: None) into ``out``."""
        g = st["gidx"] if sel is None else st["gidx"][sel]
        budget = bk["budget"] if sel is None else bk["budget"][sel]
        if self.interval:
            lo, sl = self.base[g], self.slack[g]
            before = np.cumsum(sl, axis=1) - sl
            p = lo + np.clip(budget[:, None] - before, 0.0, sl)
        else:
            c = self.base[g]
            eps = np.maximum(np.minimum(budget, 1.0 - c[:, -1]), 0.0)
            before = np.cumsum(c, axis=1) - c
            take = np.clip(eps[:, None] - before, 0.0, c)
            take[:, -1] = 0.0
            p = c - take
            p[:, -1] += eps
        out[g] = p
        out[-1] = 0.0


def _inner(im: IntervalModel) -> _Inner:
    inner = im.__dict__.get("_inner_cache")
    if inner is None:
        inner = _Inner(im.ambiguity)
        object.__setattr__(im, "_inner_cache", inner)
    return inner


#: Set entries up to which the Bellman steps run compiled (:mod:`jostle.analysis._kernels_interval`):
#: its per-entry cost is higher than NumPy's vectorised passes, its per-call cost far lower.
#: Measured (one process, best of 30, ``± 0.05`` intervals; compiled / NumPy, us): the grid
#: G(10), 717 entries: step 29/56, fixed-member step 11/27, step with choices 22/97; G(20), 3 037:
#: 46/71, 19/31, 52/117; G(30), 6 957: 96/92, 32/38, 104/149; a walk of 2 001 states, 4 001
#: entries: 94/66, 36/24, 103/75; G(150), 178 797: 2 240/920, 570/280
KERNEL_NNZ = 3_000


def _compiled(im: IntervalModel) -> Any | None:
    """The compiled Bellman steps' arrays: :func:`_kernel_arrays` up to :data:`KERNEL_NNZ` set
    entries, else None."""
    if im.ambiguity.nnz > KERNEL_NNZ:
        return None
    return _kernel_arrays(im)


def _kernel_arrays(im: IntervalModel) -> Any | None:
    """The compiled kernels' arrays (:class:`jostle.analysis._kernels_interval.IntervalArrays`),
    built once per model from the inner problem's; None without numba, or when the kernels are
    not loaded and the model is too small to pay for loading them (:func:`_kernels_module`)."""
    arr = im.__dict__.get("_kernel_cache")
    if arr is None:
        ki = _kernels_module(im.ambiguity.nnz)
        if ki is None:
            return None
        base, slack, budget, free = _row_params(im.ambiguity)
        arr = ki.IntervalArrays(im, base, slack, budget, free,
                                isinstance(im.ambiguity, IntervalSet))
        object.__setattr__(im, "_kernel_cache", arr)
    return arr


class _FixedMembers:
    """The Bellman step at the states of ``active`` with every row's member fixed to ``probs``:
    a point model's step (the extremum over rows and sensor choices only), for the sweeps of
    modified policy iteration, on rows stacked once (:class:`jostle.analysis._linalg.
    StackedRows`: one sparse product and one extremum per sweep).  Otherwise (pairs of more
    than four rows), and on models small enough for the compiled step (:data:`KERNEL_NNZ`),
    :func:`_sweep` with ``probs``.
    """

    def __init__(self, im: IntervalModel, probs: np.ndarray, active: np.ndarray, *,
                 maximize: bool) -> None:
        a = im.ambiguity
        self.im, self.probs, self.maximize = im, probs, maximize
        self.idx = np.flatnonzero(active)
        self.fixed = ~np.asarray(active, dtype=bool)
        self.rows: StackedRows | None = None
        if _compiled(im) is None:
            rows = StackedRows(im.induced, a.row_ptr, a.succ, probs, self.idx)
            self.rows = rows if rows.S is not None else None

    def __call__(self, v: np.ndarray) -> np.ndarray:
        im, maximize, rows = self.im, self.maximize, self.rows
        if rows is None:
            return _sweep(im, v, maximize=maximize, fixed=self.fixed, probs=self.probs)
        y = rows.extremum(v, maximize=maximize)
        if not rows.by_state:
            y = _state_values(im, y, maximize=maximize)[1][self.idx]
        out = v.copy()
        out[im.goal] = 0.0
        out[self.idx] = 1.0 + y
        return out


# -- Bellman operator ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Choice:
    sc: np.ndarray     # chosen sensor choice per state (global index)
    rows: np.ndarray   # chosen row per pair
    probs: np.ndarray  # per-entry distribution of every row


def _first_hit(vals: np.ndarray, best: np.ndarray, ptr: np.ndarray) -> np.ndarray:
    grp = np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))
    hit = np.flatnonzero((vals == best[grp]) | (np.isnan(vals)))
    g, first = np.unique(grp[hit], return_index=True)
    out = ptr[:-1].copy()
    out[g] = hit[first]
    return out


def _row_values(aset: IntervalSet | L1BallSet, probs: np.ndarray, v: np.ndarray,
                inner: _Inner | None = None) -> np.ndarray:
    """``row_expectation`` (``0 * inf = 0``): a sparse product on the set's fixed pattern when
    ``v`` is finite, else one product and one segment sum."""
    if inner is not None and np.isfinite(v).all():
        A = inner.pattern
        A.data = probs
        return np.asarray(A @ v)
    vs = v[aset.succ]
    if np.isfinite(vs).all():
        terms = probs * vs
    else:
        with np.errstate(invalid="ignore"):
            terms = probs * vs
        terms[probs == 0] = 0.0
    return np.add.reduceat(terms, aset.row_ptr[:-1])


def _pair_values(im: IntervalModel, v: np.ndarray, *, maximize: bool, copy: bool = True,
                 probs: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(member probabilities, row values, pair values) of the adversary's extremal choices;
    with ``copy=False`` the probabilities are the inner problem's own buffer (read only); with
    ``probs`` given, those members (no inner problem: the rows' extremum only)."""
    ind, m = im.induced, im.induced.model
    inner = _inner(im)
    if probs is None:
        probs = inner.extreme(v, maximize=maximize, copy=copy)
    q = _row_values(im.ambiguity, probs, v, inner)
    if m.n_rows == m.n_pairs:
        return probs, q, q
    red = np.maximum if maximize else np.minimum
    pad = ind.pair_padding
    if pad is not None:  # few rows per pair: gathers and elementwise extrema beat reduceat
        qq = np.append(q, -np.inf if maximize else np.inf)
        pv = qq[pad[0]]
        for col in pad[1:]:
            red(pv, qq[col], out=pv)
        return probs, q, pv
    return probs, q, red.reduceat(q, m.pair_ptr[:-1])


def _state_values(im: IntervalModel, pm: np.ndarray, *, maximize: bool
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(per sensor choice, per state) values from pair values: ``W`` mixes, then the extremum."""
    ind = im.induced
    W = ind.W
    if ind.deterministic_w:
        z = pm[W.indices]
    else:
        inf = np.isinf(pm)
        z = np.asarray(W @ np.where(inf, 0.0, pm))
        if inf.any():
            hit = np.asarray(sp.csr_array((np.ones_like(W.data), W.indices, W.indptr),
                                          shape=W.shape) @ inf.astype(np.float64)) > 0
            z = np.where(hit, np.inf, z)
    if len(z) == ind.n_states:
        return z, z
    red = np.maximum if maximize else np.minimum
    return z, red.reduceat(z, ind.sc_ptr[:-1])


def _sweep(im: IntervalModel, v: np.ndarray, *, maximize: bool, cost: float = 1.0,
           fixed: np.ndarray | None = None, probs: np.ndarray | None = None) -> np.ndarray:
    """The Bellman step of :func:`_bellman` without the choice bookkeeping; with ``probs``, the
    step with every row's member fixed to those probabilities (the extremum over rows and sensor
    choices only: a point model's step)."""
    arr = _compiled(im)
    if arr is not None:
        return arr.sweep(v, im.goal, maximize=maximize, cost=cost, fixed=fixed, probs=probs)
    _, _, pm = _pair_values(im, v, maximize=maximize, copy=False, probs=probs)
    _, y = _state_values(im, pm, maximize=maximize)
    out = cost + y
    out[im.goal] = 0.0
    if fixed is not None:
        out[fixed] = v[fixed]
    return out


def _bellman(im: IntervalModel, v: np.ndarray, *, maximize: bool, cost: float = 1.0,
             fixed: np.ndarray | None = None) -> tuple[np.ndarray, _Choice]:
    """One robot step: ``cost + ext_sc W ext_rows ext_{p in set} p . v``; goal states 0."""
    arr = _compiled(im)
    if arr is not None:
        out, sc, rows, probs = arr.bellman(v, im.goal, maximize=maximize, cost=cost,
                                           fixed=fixed)
        return out, _Choice(sc=sc, rows=rows, probs=probs)
    ind, m = im.induced, im.induced.model
    probs, q, pm = _pair_values(im, v, maximize=maximize)
    rows = m.pair_ptr[:-1].copy() if m.n_rows == m.n_pairs else _first_hit(q, pm, m.pair_ptr)
    z, y = _state_values(im, pm, maximize=maximize)
    sc = ind.sc_ptr[:-1].copy() if len(z) == ind.n_states else _first_hit(z, y, ind.sc_ptr)
    out = cost + y
    out[im.goal] = 0.0
    if fixed is not None:
        out[fixed] = v[fixed]
    return out, _Choice(sc=sc, rows=rows, probs=probs)
