"""Certified expected steps by policy iteration (entry module: :mod:`jostle.analysis.interval`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from jostle._validate import check_choice, check_int, check_real
from jostle.analysis._interval_bellman import (
    _bellman,
    _Choice,
    _FixedMembers,
    _kernel_arrays,
    _sweep,
)
from jostle.analysis._interval_model import (
    IntervalModel,
    _adjacency,
    _entries_matrix,
    _pair_of_row,
    _reach_back,
)
from jostle.analysis._interval_qual import IntervalQualitative, _finite_set
from jostle.analysis._linalg import bandwidth, csr_rows, factorize
from jostle.errors import ConvergenceError

__all__ = ["IntervalSteps", "interval_expected_steps"]


#: Rows a chain may differ in from the last factorised one for a preconditioned GMRES solve
_STALE_ROWS = 8

#: Unknowns below which a chain is factorised afresh by SuperLU with no reuse and no structure
#: test (banded and triangular factorisations start at 256 and 1 000 unknowns anyway)
_SMALL = 256

#: Transient states from which evaluations go to MKL PARDISO (extra ``fast``) with one symbolic
#: analysis of the union pattern for the whole policy iteration (measured on the grid family,
#: python benchmarks/bench_learn.py --compare: at 2,500 unknowns a numerical factorisation costs
#: 31 ms against SuperLU's 5 ms; at 10^4, 11 ms plus a 19 ms analysis against 24 ms)
_PARDISO_MIN = 8_000

#: Sweeps before each policy improvement (modified policy iteration), each with the members of
#: the last greedy step fixed: a point model's step (G(150) with ``± 0.05`` intervals: 0.2 ms
#: stacked, against 1.0 ms for the sorted step), so as many as the point engine's policy
#: iteration takes (:func:`jostle.analysis._policy.policy_iteration`).  Measured (same process,
#: best of 3, G(30), G(100), G(150) with point, ``± 0.02`` and ``± 0.05`` intervals): 30 to 150
#: sweeps are within the noise of each other on the wide sets (3 or 4 evaluations on G(150),
#: 180-200 ms), 60 the fastest on point intervals (G(150): 104-110 against 112-122 ms for 90-150);
#: the sorted step with ``clip(sqrt(n) / 5, 2, 40)`` sweeps used before took 310 ms on G(150)
#: ``± 0.05`` (5 evaluations)
_SWEEPS = 60

#: Bandwidth (lower + upper) up to which the chains go to LAPACK's banded LU, not PARDISO (as
#: :func:`jostle.analysis._linalg.banded_lu`'s ``max_band``; a walk of 2·10^4 states: one
#: evaluation 1 ms against PARDISO's 16 ms analysis and 7 ms per chain)
_BANDED = 8


def _chain(im: IntervalModel, ch: _Choice) -> sp.csr_array:
    """The Markov chain of a fixed adversary choice (n_states x n_states)."""
    ind, a = im.induced, im.ambiguity
    R = csr_rows(a.row_ptr, a.succ, ch.probs, ch.rows, a.n_states)  # pairs x states
    W = ind.W
    if ind.deterministic_w:
        pairs = W.indices[W.indptr[ch.sc]]
        return csr_rows(R.indptr, R.indices, R.data, pairs, a.n_states)
    Ws = csr_rows(W.indptr, W.indices, W.data, ch.sc, W.shape[1])
    return sp.csr_array(Ws @ R)


def _same(a: _Choice, b: _Choice) -> bool:
    return bool(np.array_equal(a.sc, b.sc) and np.array_equal(a.rows, b.rows)
                and np.array_equal(a.probs, b.probs))


def _mixture_chain(im: IntervalModel) -> sp.csr_array:
    """The chain of the adversary mixing uniformly over sensor choices and rows, each row's
    member the set's centre (a member of every set)."""
    ind, m = im.induced, im.induced.model
    n_sc = len(ind.sc_state)
    sc_w = 1.0 / np.diff(ind.sc_ptr)[ind.sc_state]
    S2SC = sp.csr_array((sc_w, (ind.sc_state, np.arange(n_sc))), shape=(im.n_states, n_sc))
    row_w = 1.0 / np.diff(m.pair_ptr)[_pair_of_row(m)]
    P2R = sp.csr_array((row_w, (_pair_of_row(m), np.arange(m.n_rows))), shape=(m.n_pairs, m.n_rows))
    R = _entries_matrix(im, np.asarray(im.ambiguity.center(), dtype=np.float64))
    return sp.csr_array(S2SC @ (ind.W @ (P2R @ R)))


class _TransposedLU:
    """``solve`` of ``A`` from SuperLU's factors of ``A^T``: a CSR matrix's arrays read as CSC
    are its transpose, so a small system is factorised without a format conversion (SciPy's
    CSR -> CSC costs about as much as SuperLU on a 200-state chain)."""

    def __init__(self, A: sp.csr_array) -> None:
        At = sp.csc_array((A.data, A.indices, A.indptr), shape=A.shape[::-1])
        self._lu = spla.splu(At, permc_spec="MMD_AT_PLUS_A")

    def solve(self, b: np.ndarray) -> np.ndarray:
        return np.asarray(self._lu.solve(b, trans="T"))


def _solve_reusing(A: sp.csc_array | sp.csr_array, b: np.ndarray, cache: dict[str, Any] | None
                   ) -> np.ndarray:
    """Solve ``A x = b`` to a residual below ``1e-13 max(1, |x|)``.

    Below ``_SMALL`` unknowns, SuperLU directly (a CSR ``A`` through its transpose), with no
    reuse; otherwise:

    With a ``cache`` from an earlier call whose matrix differs in at most ``_STALE_ROWS`` rows or
    1 % of them (policy iteration changes few choices per step), GMRES preconditioned by the
    earlier factorisation converges in about as many steps as rows changed (restarts of at most
    40 steps, two of them); otherwise (or when it misses the residual) a fresh factorisation by
    :func:`jostle.analysis._linalg.factorize`
    (banded, triangular or SuperLU by structure), iteratively refined.
    """
    tol = 1e-13
    if A.shape[0] < _SMALL:
        lu: Any = _TransposedLU(A) if isinstance(A, sp.csr_array) else factorize(A)
        return _refined(A, b, lu, tol)
    ps = None if cache is None else cache.get("pardiso")
    if ps is not None and ps.n == A.shape[0]:
        y = ps.solve(A, b)
        if y is not None and np.abs(b - A @ y).max() <= tol * max(1.0, float(np.abs(y).max())):
            return np.asarray(y)
    if cache is not None and "lu" in cache and cache["A"].shape == A.shape:
        D = sp.csr_array(A - cache["A"])
        D.eliminate_zeros()
        changed = int((np.diff(D.indptr) > 0).sum())
        if changed <= max(_STALE_ROWS, A.shape[0] // 100):
            lu = cache["lu"]
            M = spla.LinearOperator(A.shape, matvec=lu.solve, dtype=np.float64)
            x0 = cache.get("x")
            y, _ = spla.gmres(A, b, x0=x0, M=M, rtol=1e-15, atol=0.0,
                              restart=min(changed + 2, 40), maxiter=2)
            if np.abs(b - A @ y).max() <= tol * max(1.0, float(np.abs(y).max())):
                cache["x"] = y
                return np.asarray(y)
    lu = factorize(A)
    x = _refined(A, b, lu, tol)
    if cache is not None:
        cache.update(A=A, lu=lu, x=x)
    return x


def _refined(A: Any, b: np.ndarray, lu: Any, tol: float) -> np.ndarray:
    """``lu.solve(b)`` iteratively refined (at most 4 rounds) towards a residual below
    ``tol max(1, |x|)``: long-horizon chains (values ~1e8 and more) need the residual of the
    solve well below 1 for the certificate of interval_expected_steps."""
    x = lu.solve(b)
    for _ in range(4):
        r = b - A @ x
        if np.abs(r).max() <= tol * max(1.0, float(np.abs(x).max())):
            break
        x = x + lu.solve(r)
    return np.asarray(x)


def _evaluate(im: IntervalModel, ch: _Choice | sp.csr_array, F: np.ndarray, *,
              outside_ok: bool = True, check_proper: bool = True,
              cache: dict[str, Any] | None = None) -> np.ndarray | None:
    """Expected steps of a fixed choice (or chain) on ``F`` (None when some F state is not
    absorbed, or, with ``outside_ok=False``, when it leaves ``F`` and the goal).  With
    ``check_proper=False`` the caller guarantees that every F state is absorbed; ``cache``
    carries a factorisation between calls (see :func:`_solve_reusing`).  A choice's system is
    assembled by a compiled pass when numba is installed
    (:func:`jostle.analysis._kernels_interval.system`), which also treats mass leaving ``F`` and
    the goal as not absorbed (None): no caller's choice does that (``F`` is closed under the
    worst case's successors, and the best case's greedy choices stay in it)."""
    arr = _kernel_arrays(im) if isinstance(ch, _Choice) else None
    n = im.n_states
    idx = np.flatnonzero(F)
    k = len(idx)
    if arr is not None:
        assert isinstance(ch, _Choice)
        indptr, indices, data, _, leaves = arr.system(F, im.goal, ch.sc, ch.rows, ch.probs)
        if leaves:
            return None
        if check_proper and not arr.proper(F, ch.sc, ch.rows, ch.probs):
            return None  # some F state does not reach the goal in the chain's graph
        A = sp.csr_array((data, indices, indptr), shape=(k, k))
    else:
        A_or_none = _system_numpy(im, ch, F, idx, outside_ok=outside_ok,
                                  check_proper=check_proper)
        if A_or_none is None:
            return None
        A = A_or_none
    x = _solve_reusing(A, np.ones(k), cache)
    if not np.isfinite(x).all() or (x < 1.0 - 1e-6).any():
        raise ConvergenceError(
            f"policy evaluation on {len(idx)} states is numerically singular (values "
            f"{float(np.min(x)):.3g} .. {float(np.max(x)):.3g}; expected finite values >= 1): the "
            "adversary's expected times exceed what float64 solves resolve", n_iter=0,
            gap=float("inf"), tol=0.0)
    v = np.full(n, np.inf)
    v[im.goal] = 0.0
    v[idx] = np.atleast_1d(x)
    return v


def _system_numpy(im: IntervalModel, ch: _Choice | sp.csr_array, F: np.ndarray,
                  idx: np.ndarray, *, outside_ok: bool, check_proper: bool
                  ) -> sp.csc_array | None:
    """``I - P_FF`` of :func:`_evaluate` by SciPy products (a chain given as a matrix, or no
    numba), None on the same conditions."""
    P = _chain(im, ch) if isinstance(ch, _Choice) else ch
    n = im.n_states
    if not outside_ok:
        out = ~(F | im.goal)
        if (np.asarray(P[idx] @ out.astype(np.float64)) > 0).any():
            return None
    if check_proper:
        # properness: every F state reaches the goal in the chain's graph
        reach = _reach_back(P, im.goal, np.zeros(n, dtype=bool))
        if not reach[idx].all():
            return None
    P = sp.csr_array(P)
    pos = np.full(n, -1, dtype=np.int64)
    pos[idx] = np.arange(len(idx))
    row = np.repeat(np.arange(n), np.diff(P.indptr))
    keep = (pos[row] >= 0) & (pos[P.indices] >= 0)
    k = len(idx)
    return sp.csc_array(sp.coo_array(
        (np.concatenate([-P.data[keep], np.ones(k)]),
         (np.concatenate([pos[row[keep]], np.arange(k)]),
          np.concatenate([pos[P.indices[keep]], np.arange(k)]))), shape=(k, k)))


@dataclass(frozen=True, eq=False)
class IntervalSteps:
    """Certified worst or best expected robot steps on an interval model.

    Attributes
    ----------
    values, lower, upper : ndarray, shape (n_states,)
        The value and its certified bracket (``inf`` where the goal is not reached with
        probability 1 under this quantifier).
    adversary : {"worst", "best"}
    method : str
    n_iter : int
        Policy evaluations (plus value-iteration sweeps for the best case's first proper choice).
    converged : bool
    tol : float
    start_mask : ndarray of bool
    state_names : tuple of str
    """

    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    adversary: str
    method: str
    n_iter: int
    converged: bool
    tol: float
    start_mask: np.ndarray
    state_names: tuple[str, ...]

    @property
    def start(self) -> float:
        """Largest value over the start knowledge state (the adversary picks the start)."""
        return float(self.values[self.start_mask].max())

    def value_of(self, state: str) -> float:
        """Value at the state named ``state``."""
        return float(self.values[self.state_names.index(state)])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"adversary": self.adversary, "method": self.method, "n_iter": self.n_iter,
                "converged": self.converged, "tol": self.tol, "start": self.start,
                "values": dict(zip(self.state_names, self.values.tolist(), strict=True)),
                "lower": dict(zip(self.state_names, self.lower.tolist(), strict=True)),
                "upper": dict(zip(self.state_names, self.upper.tolist(), strict=True))}


def interval_expected_steps(im: IntervalModel, *, adversary: str = "worst", tol: float = 1e-9,
                            max_iter: int = 1000, qual: IntervalQualitative | None = None
                            ) -> IntervalSteps:
    """Expected robot steps to the goal against the worst or best member of the ambiguity sets.

    Parameters
    ----------
    im : IntervalModel
    adversary : {"worst", "best"}
        The adversary maximises ("worst") or minimises ("best") the expected steps.
    tol : float
        Stop when ``upper - lower <= tol * max(1, lower)`` on every state where the value is
        finite.
    max_iter : int
        Limit on policy evaluations (and, for ``"best"``, on the value-iteration sweeps that find
        the first proper choice).
    qual : IntervalQualitative, optional
        Precomputed qualitative sets.

    Returns
    -------
    IntervalSteps

    Raises
    ------
    ConvergenceError
        When the certified gap is still above ``tol`` after ``max_iter`` evaluations.

    Notes
    -----
    Finite exactly on Pmin = 1 (worst) or Pmax = 1 (best), ``inf`` elsewhere; for the best case
    the rows are restricted to members on that set (mass elsewhere would make the time infinite).
    Modified policy iteration: each step takes the adversary's greedy choice (the sorted vertex of
    every row's set, the best row per pair, the best sensor choice) for the values swept
    ``k = 60`` more times by ``T_M``, the Bellman operator with every row's member fixed to the
    greedy member ``M`` of ``T v`` (a point model's step, a quarter of ``T``'s cost).  Monotone:
    ``T_M v = T v >= v`` for a policy's value ``v`` (worst case; ``<=`` for the best), so the
    iterates ``w = T_M^k v`` increase, ``T w >= T_M w >= w``, and the greedy choice for ``w``
    has a value at least ``w``.  With no row or sensor choice (the members are the only choice)
    ``k = 0``: sweeps with the members fixed would only iterate the chain its evaluation solves.
    Each choice's chain ``(I - P_FF) v = 1`` is solved sparsely (banded LU, MKL PARDISO with one
    symbolic analysis for the whole iteration, or a structure-aware LU, GMRES preconditioned by
    the last LU when the chain changed in few rows; the residual is checked either way).  The
    worst case starts from the chain mixing uniformly over sensor choices and rows with the sets'
    centres (proper: every adversary is, on Pmin = 1), or, when the members are the only choice,
    from the breadth-first distance ``d`` to the goal through possible successors (``T d >= d``:
    each of them is at least ``d - 1`` away).  The Bellman operator ``T`` is monotone and
    positively homogeneous apart from its unit cost, ``T(a v) = 1 + a (T v - 1)``, so with
    ``rho+ = max(Tv - v, 0)`` and ``rho- = max(v - Tv, 0)`` over the finite states,
    ``T(v / (1 - rho+)) <= v / (1 - rho+)`` and ``T(v / (1 + rho-)) >= v / (1 + rho-)``: as ``T``'s
    iterates converge to the value from any start (every worst-case choice is proper on Pmin = 1;
    improper best-case choices cost infinity), ``lower = v / (1 + rho-)`` and
    ``upper = v / (1 - rho+)`` bracket it.  The best case needs a proper first choice: the sets'
    centres (the nominal rows of a learned task), mixed uniformly over rows and sensor choices or
    else on the first ones, when their chain stays in the finite set and reaches the goal (its
    values ``v`` have ``T v <= v``, so the greedy choice for them is proper), else the greedy
    choice once value iteration from 0 has a residual below 1/2 (a greedy improper choice would
    need a residual of at least 1 on its closed set).  The bracket holds for any ``v``, so both
    the evaluated values and the swept ones are tested against ``tol`` (the sweeps spread a
    residual left at a few states, which often certifies without another evaluation).

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> from jostle.model.ambiguity import IntervalSet
    >>> task = jostle.tasks.three_state()
    >>> ind = induce(task, uniform(task))
    >>> m = ind.model
    >>> iset = IntervalSet(m.n_states, m.row_ptr, m.succ, m.prob, m.prob)
    >>> round(interval_expected_steps(IntervalModel(ind, iset)).start, 9)
    2.0
    """
    adversary = check_choice("adversary", adversary, ("worst", "best"))
    check_real("tol", tol, positive=True)
    check_int("max_iter", max_iter, minimum=0)
    maximize = adversary == "worst"
    distance = None
    if qual is not None:
        fin = qual.almost_sure if maximize else qual.almost_sure_some
    else:
        fin, distance = _finite_set(im, worst=maximize)
    F = fin & ~im.goal
    n = im.n_states
    v = np.full(n, np.inf)
    v[im.goal] = 0.0
    v[F] = 0.0
    fixed = ~F  # inf outside F, 0 on goal
    if not F.any():
        return IntervalSteps(v, v.copy(), v.copy(), adversary, "qualitative", 0, True, tol,
                             np.asarray(im.induced.start), im.induced.state_names)
    lu_cache = _solver_cache(im, F)
    try:
        return _policy_iteration(im, F, v, fixed, maximize=maximize, adversary=adversary,
                                 tol=tol, max_iter=max_iter, lu_cache=lu_cache,
                                 distance=distance)
    finally:
        if "pardiso" in lu_cache:
            lu_cache["pardiso"].close()


def _solver_cache(im: IntervalModel, F: np.ndarray) -> dict[str, Any]:
    """The evaluations' solver state: a PARDISO pattern solver (analysis of the union of every
    choice's pattern on ``F``, done once) when ``F`` is large, pypardiso is installed and the
    union pattern is not banded (banded chains go to LAPACK's banded LU)."""
    cache: dict[str, Any] = {}
    k = int(F.sum())
    if k < _PARDISO_MIN:
        return cache
    from jostle.analysis import _pardiso

    if not _pardiso.available():
        return cache
    idx = np.flatnonzero(F)
    adj = _adjacency(im, np.ones(im.ambiguity.nnz, dtype=bool))
    pat = sp.eye_array(k, format="csr") + sp.csr_array(adj[idx][:, idx])
    if sum(bandwidth(pat)) <= _BANDED:
        return cache  # every chain is banded: LAPACK's banded LU is linear
    try:
        cache["pardiso"] = _pardiso.PatternSolver(pat)
    except Exception:  # any PARDISO failure: SuperLU serves instead (as in _policy)
        pass
    return cache


def _bracket(v: np.ndarray, tv: np.ndarray, F: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, float]:
    """``(lower, upper, relative gap)`` from the residual ``T v - v`` on ``F`` (Notes of
    :func:`interval_expected_steps`); an infinite gap when ``max(T v - v) >= 1``."""
    d = tv[F] - v[F]
    rp, rm = max(float(d.max()), 0.0), max(float(-d.min()), 0.0)
    lower, upper = v.copy(), v.copy()
    if rp >= 1.0:
        return lower, upper, float("inf")
    lower[F] = v[F] / (1.0 + rm)
    upper[F] = v[F] / (1.0 - rp)
    return lower, upper, float(((upper[F] - lower[F]) / np.maximum(1.0, lower[F])).max())


def _policy_iteration(im: IntervalModel, F: np.ndarray, v: np.ndarray, fixed: np.ndarray, *,
                      maximize: bool, adversary: str, tol: float, max_iter: int,
                      lu_cache: dict[str, Any], distance: np.ndarray | None
                      ) -> IntervalSteps:
    """The policy iteration of :func:`interval_expected_steps` from its first values ``v``."""
    n_iter = 0
    names = im.induced.state_names
    vc: np.ndarray | None = None
    ind = im.induced
    # with no row or sensor choice, the members are the only choice, and sweeps with them fixed
    # only iterate the greedy chain (its evaluation does that exactly)
    members_only = ind.model.n_rows == ind.model.n_pairs and len(ind.sc_state) == ind.n_states
    n_sweeps = 0 if members_only else _SWEEPS
    if maximize:
        if members_only:
            # the members are the only choice: start from the breadth-first distance d, a
            # sub-solution (T d >= d: every possible successor is at least d - 1 away), whose
            # greedy members already order the successors by remoteness
            if distance is None:
                from jostle.analysis._interval_qual import _Graph

                may = im.ambiguity.possible_within(np.ones(im.n_states, dtype=bool))
                distance = _Graph(im).distance(may, im.goal)
            v = v.copy()
            v[F] = distance[F]
        else:
            # every adversary is proper on Pmin = 1, the uniform mixture of centres too
            vc = _evaluate(im, _mixture_chain(im), F, check_proper=False, cache=lu_cache)
            n_iter += 1
            assert vc is not None
            v = vc
    else:
        # a proper first choice without value iteration: the uniform mixture of sensor choices
        # and rows with each set's centre (the nominal point of a learned task), else the first
        # sensor choice and row with the centres; when the chain stays in F and is proper, its
        # values v satisfy T v <= v (the min is below the average), so the greedy choice for v
        # is proper too
        m = im.induced.model
        ctr = _Choice(sc=im.induced.sc_ptr[:-1].copy(), rows=m.pair_ptr[:-1].copy(),
                      probs=np.asarray(im.ambiguity.center(), dtype=np.float64))
        # (with the members the only choice, the mixture is the centres' choice itself)
        vc = None if members_only else _evaluate(im, _mixture_chain(im), F, outside_ok=False,
                                                 cache=lu_cache)
        if vc is None:
            vc = _evaluate(im, ctr, F, outside_ok=False, cache=lu_cache)
        if vc is not None:
            v = vc
            n_iter += 1
    if not maximize and vc is None:
        sweeps = 0
        while True:
            tv = _sweep(im, v, maximize=False, fixed=fixed)
            sweeps += 1
            res = np.abs(tv[F] - v[F]).max()
            if res < 0.5:
                break  # keep v: its greedy choice is proper (see Notes)
            v = tv
            if sweeps >= max_iter * 100:
                raise ConvergenceError(
                    f"best-case value iteration: residual {res:g} after {sweeps} sweeps; expected "
                    "below 0.5 to start policy iteration", n_iter=sweeps, gap=float(res), tol=tol)
        n_iter += sweeps
    gap = np.inf
    prev: _Choice | None = None
    start = np.asarray(im.induced.start)
    tv, ch = _bellman(im, v, maximize=maximize, fixed=fixed)
    for _ in range(max_iter):
        lower, upper, gap = _bracket(v, tv, F)
        if gap <= tol:
            return IntervalSteps(v, lower, upper, adversary, "policy-iteration", n_iter, True,
                                 tol, start, names)
        # modified policy iteration: greedy on more sweeps with the members of T v fixed
        # (monotone, see Notes)
        w = tv
        if n_sweeps:
            step = _FixedMembers(im, ch.probs, F, maximize=maximize)
            for _ in range(n_sweeps):
                w = step(w)
        tw, ch = _bellman(im, w, maximize=maximize, fixed=fixed)
        lower, upper, gap_w = _bracket(w, tw, F)
        if gap_w <= tol:  # the swept values are certified already (see Notes)
            return IntervalSteps(w, lower, upper, adversary, "policy-iteration", n_iter, True,
                                 tol, start, names)
        if prev is not None and _same(prev, ch):
            break  # the greedy choice is stable: another evaluation cannot tighten the gap
        prev = ch
        nv = _evaluate(im, ch, F, check_proper=not maximize, cache=lu_cache)
        n_iter += 1
        if nv is None:  # cannot happen for a greedy choice of a proper one; be safe
            raise ConvergenceError("policy iteration met an improper choice", n_iter=n_iter,
                                   gap=float("inf"), tol=tol)
        v = nv
        tv, ch = _bellman(im, v, maximize=maximize, fixed=fixed)
    raise ConvergenceError(
        f"interval expected steps ({adversary}): certified gap {gap:g} after {n_iter} "
        f"iterations (largest finite value {float(np.max(v[F])):.3g}); expected at most "
        f"tol={tol:g}", n_iter=n_iter, gap=gap, tol=tol)
