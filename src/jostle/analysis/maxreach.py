"""Certified maximal reach probability (Pmax) of an induced model (issue 11).

``Pmax(s)`` is the probability of eventually reaching the goal from ``s`` when the adversary
helps (Storm's ``Pmax=? [F "goal"]`` on the benchmark's mapping).  Method:

0. Fast path: when ``M`` (below) holds no end component, checked in linear time
   (:func:`_end_component_free`; so on 14 of the benchmark's 15 models with a maybe set), and
   the compiled kernels are in use, Pmax is the unique fixed point on ``M`` and is certified
   exactly as Pmin (:func:`jostle.analysis._topo.reach` with ``maximize=True``: components in
   topological order, a checked bound on the largest expected time in ``M``, residual
   bracket).  When that certificate misses ``tol`` the method below runs.
1. Qualitative sets: ``Z`` (Pmax = 0, ``~Qualitative.possible``), ``S1`` (Pmax = 1,
   ``Qualitative.almost_sure_some``, goal included), the maybe set ``M`` of the rest.
2. The flat MDP (:mod:`jostle.analysis._mec`: a node per state and per pair) and its maximal end
   components inside ``M``.  Pmax is constant on each (the adversary moves between their nodes
   almost surely), so each collapses into one node whose choices are its members' exits; the
   quotient has no end component in ``M``, every adversary leaves ``M`` almost surely there and
   the value is the unique fixed point of its Bellman operator.
3. Policy iteration on the quotient (sparse LU evaluations, strict-gain switches; every policy is
   proper, so nothing is singular), and again for ``t``, the largest expected number of flat
   steps to leave ``M`` in the quotient.
4. The certificate, in the original model:

   * **lower**: the quotient's policy is lifted to a concrete memoryless adversary (inside a
     component, each node takes an internal choice one step closer, by breadth-first distance, to
     the member owning the chosen exit) and evaluated by sparse LU, refined in extended precision
     (``np.longdouble`` residuals), with its expected time ``h`` in ``M``.  With
     ``e = T_pi v - v`` and ``r = 1 + P h - h`` (rounding slack added to both),
     ``l = max(0, v - d h)``, ``d = max(-e)^+ / (1 - max r^+)``; ``l <= T_pi l`` is checked, and
     since the adversary is proper, ``l <= v_pi <= Pmax``.
   * **upper**: ``u = min(1, v' + eta t)``, ``v'`` the value made constant on each component,
     ``eta`` the largest positive residual ``T v' - v'`` on the flat nodes (slack added, divided
     by ``1 - max(1 + P_a t - t)^+`` over exits).  Internal choices give ``T u = u``, exits give
     ``T u <= v' + eta + eta (t - 1)``, so ``T u <= u``; :func:`upper_violation` checks this by
     **one Bellman pass of the original model** in extended precision.  By Knaster–Tarski
     ``Pmax = lfp T <= u``.  When the largest exit time over every exit is too long (near-ties),
     ``t`` is recomputed over the exits within ``delta`` of optimal (``tol/4``, ``tol/1000``): an
     excluded exit only needs ``eta max(t) <= delta``, and the check decides.

   Both bounds are computed in extended precision and rounded outward to float64 (in double
   precision a residual of ~1e-16 times horizons of 10^6 flat steps would miss 1e-9).

   The answer is returned only when ``max(upper - lower) <= tol`` (absolute), else
   :class:`~jostle.errors.ConvergenceError` names the gap reached; values are clipped to their
   bracket.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_int, check_real
from jostle.analysis import _topo
from jostle.analysis._linalg import chain_matrix, factorize, segment_argbest
from jostle.analysis._mec import FlatMDP, flatten, maximal_end_components
from jostle.analysis._policy import AdversaryPolicy, default_policy, gap_error
from jostle.analysis.expected import ReachProbability
from jostle.analysis.qualitative import Qualitative, qualitative
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel

__all__ = ["fast_max_reach", "max_reach_probability", "qualitative_max_reach", "upper_violation"]

_EPS = float(np.finfo(np.float64).eps)
#: value-iteration sweeps before the first policy of the quotient is chosen: 30 on small
#: quotients, 200 from 10^4 nodes (measured: zeroconf.20-2-false, 75 758 quotient nodes, 19
#: policy-iteration steps and 3.2 s with 30 sweeps, 2 steps and 1.4 s with 200; tireworld.17,
#: 3 000 nodes, 0.095 s with 30 and 0.13 s with 200)
_WARM_SWEEPS = 30
_WARM_SWEEPS_LARGE = 200
_LARGE = 10_000


_LD = np.longdouble
_EPS_LD = float(np.finfo(np.longdouble).eps)


def _slack(scale: float) -> float:
    """Rounding slack of one sparse pass in double precision (as ``_policy.residual``)."""
    return 16.0 * _EPS * (scale + 1.0)


def _slack_ld(scale: float) -> float:
    """Rounding slack of one sparse pass in extended precision (``np.longdouble``)."""
    return 16.0 * _EPS_LD * (scale + 1.0)


def _ld_csr(A: Any) -> sp.csr_array:
    """``A`` (CSR) with its values in extended precision (the float64 values are exact there)."""
    A = sp.csr_array(A)
    return sp.csr_array((A.data.astype(_LD), A.indices, A.indptr), shape=A.shape)


def _row_defect(ind: InducedModel) -> float:
    """Largest ``|sum - 1|`` of the model's rows and of W's rows, in extended precision.

    The float64 probabilities of a row need not sum to exactly 1 (they do within a few eps):
    on a row whose successors share one value ``c`` the Bellman pass gives ``c * sum``, not
    ``c``.  The certificates are stated for the rows normalised to 1, so this defect (times the
    largest value) joins their slack.
    """
    m = ind.model
    rs = np.add.reduceat(np.asarray(m.prob).astype(_LD), m.row_ptr[:-1])
    W = sp.csr_array(ind.W)
    ws = np.add.reduceat(W.data.astype(_LD), W.indptr[:-1]) if W.nnz else np.ones(1, _LD)
    return float(max(np.abs(rs - 1).max(), np.abs(ws - 1).max()))


def _round(x: np.ndarray, *, down: bool) -> np.ndarray:
    """Extended-precision values rounded to float64 downward (``down``) or upward."""
    f = np.asarray(x).astype(np.float64)
    fx = f.astype(_LD)
    if down:
        return np.where(fx > x, np.nextafter(f, -np.inf), f)
    return np.where(fx < x, np.nextafter(f, np.inf), f)


def _sweep_ld(ind: InducedModel, u: np.ndarray) -> np.ndarray:
    """The max Bellman operator of the original model, evaluated in extended precision."""
    m = ind.model
    q = _ld_csr(m.rows) @ np.asarray(u).astype(_LD)
    pv = np.maximum.reduceat(q, m.pair_ptr[:-1])
    z = _ld_csr(ind.W) @ pv
    return np.asarray(np.maximum.reduceat(z, ind.sc_ptr[:-1]))


def upper_violation(ind: InducedModel, u: np.ndarray, *, target: np.ndarray,
                    zero: np.ndarray) -> float:
    """How far ``u`` is from a certified upper bound of Pmax (<= 0: it is one).

    ``u`` bounds Pmax from above when ``u >= 1`` on ``target`` (states with Pmax = 1),
    ``u >= 0`` on ``zero`` (Pmax = 0) and ``T u <= u`` on the rest, for ``T`` the adversary's max
    Bellman operator of reachability (Knaster–Tarski: the least fixed point, Pmax, lies below
    every such ``u``).  One Bellman pass of the original model in extended precision
    (``np.longdouble``, on the model's own float64 probabilities); its rounding is covered by a
    slack of ``16 eps_ld (max|u| + 1)``, plus twice the rows' own deviation of their sums from 1
    (a few float64 eps at most: the certificate holds for the rows normalised to 1) times
    ``max|u|``.

    Parameters
    ----------
    ind : InducedModel
    u : ndarray of float64, shape (n_states,)
    target, zero : ndarray of bool, shape (n_states,)

    Returns
    -------
    float
        The largest of ``(T u - u) - slack`` on the rest, ``1 - u`` on ``target`` and ``-u`` on
        ``zero`` (``-inf`` when there is nothing to check).
    """
    u = np.asarray(u)
    if u.dtype != _LD:
        u = u.astype(np.float64)
    target = np.asarray(target, dtype=bool)
    zero = np.asarray(zero, dtype=bool)
    rest = ~(target | zero)
    worst = -np.inf
    if target.any():
        worst = max(worst, float((1.0 - u[target]).max()))
    if zero.any():
        worst = max(worst, float((-u[zero]).max()))
    if not np.isfinite(u).all():
        return float("inf")
    if rest.any():
        tu = _sweep_ld(ind, u)
        gap = (tu[rest] - u[rest].astype(_LD)).max()
        scale = float(np.abs(u).max())
        worst = max(worst, float(gap) - _slack_ld(scale) - 2 * _row_defect(ind) * scale)
    return worst


# ------------------------------------------------------------------------------------------------
def _quotient_pi(Q: sp.csr_array, qptr: np.ndarray, r: np.ndarray, *, max_iter: int
                 ) -> tuple[np.ndarray, np.ndarray, int]:
    """Maximising policy iteration on an end-component-free quotient: ``x = max_a (r_a + Q_a x)``.

    Every policy is proper (the quotient has no end component), so each evaluation is a
    nonsingular sparse solve; a choice switches only on a strict gain above rounding.  Returns
    (values, chosen choice per node, iterations).
    """
    K = len(qptr) - 1
    x = np.zeros(K)
    for _ in range(_WARM_SWEEPS_LARGE if K >= _LARGE else _WARM_SWEEPS):
        x = np.maximum.reduceat(r + Q @ x, qptr[:-1])
    _, pol = segment_argbest(r + Q @ x, qptr, maximize=True)
    for it in range(1, max_iter + 1):
        A = sp.csc_array(sp.eye_array(K, format="csc") - sp.csr_array(Q[pol]))
        lu = factorize(A)
        b = r[pol]
        x = lu.solve(b)
        x = x + lu.solve(b - A @ x)
        val = r + Q @ x
        best, arg = segment_argbest(val, qptr, maximize=True)
        cur = val[pol]
        sw = (best - cur) > 1e-13 * np.maximum(1.0, np.abs(cur)) + 4 * _EPS * np.abs(cur)
        if not sw.any():
            return x, pol, it
        pol = np.where(sw, arg, pol)
    raise ConvergenceError(
        f"quotient policy iteration did not converge within max_iter={max_iter} iterations",
        n_iter=max_iter, gap=float("inf"), tol=0.0)


def _route(flat: FlatMDP, label: np.ndarray, internal: np.ndarray, exit_node: np.ndarray
           ) -> np.ndarray:
    """Per node of a component: an internal choice one breadth-first step closer to the exit.

    ``exit_node`` lists one member per component.  Returns a global choice index per node (-1
    outside the components and at the exit nodes).
    """
    from scipy.sparse.csgraph import shortest_path

    C = flat.C
    N = flat.n_nodes
    nc = flat.n_choices
    ent_choice = np.repeat(np.arange(nc, dtype=np.int64), np.diff(C.indptr))
    ent_succ = C.indices.astype(np.int64)
    keep = internal[ent_choice]
    src = ent_succ[keep]
    dst = flat.owner[ent_choice[keep]]
    G = sp.csr_array((np.ones(len(src) + len(exit_node)),
                      (np.concatenate([src, np.full(len(exit_node), N)]),
                       np.concatenate([dst, exit_node]))), shape=(N + 1, N + 1))
    d = shortest_path(G, method="D", directed=True, unweighted=True, indices=N)[:N] - 1.0
    ent_d = d[ent_succ]
    cmin = np.full(nc, np.inf)
    has = np.flatnonzero(np.diff(C.indptr))
    if len(has):
        cmin[has] = np.minimum.reduceat(ent_d, C.indptr[has])
    cmin = np.where(internal, cmin, np.inf)
    best, arg = segment_argbest(cmin, flat.choice_ptr, maximize=False)
    out = np.full(N, -1, dtype=np.int64)
    inside = label >= 0
    ok = inside & np.isfinite(best) & (best < d)
    if not (ok | ~inside)[np.setdiff1d(np.flatnonzero(inside), exit_node)].all():
        raise RuntimeError("end-component routing failed: a member cannot reach its exit")
    out[ok] = arg[ok]
    out[exit_node] = -1
    return out


def _policy_on_targets(ind: InducedModel, q: Qualitative) -> tuple[np.ndarray, np.ndarray]:
    """A proper adversary on the Pmax = 1 set (the Prob1E witness, safe rows elsewhere)."""
    sc0, _ = default_policy(ind)
    one = q.almost_sure_some
    scw, _ = q.prob1e_witness
    sc = np.where(one & (scw >= 0), scw, sc0)
    return sc, q.prob1e_rows


def max_reach_probability(ind: InducedModel, *, tol: float = 1e-9, max_iter: int = 1000,
                          qual: Qualitative | None = None) -> ReachProbability:
    """Probability of eventually reaching the goal with the best adversary (Pmax), certified.

    Parameters
    ----------
    ind : InducedModel
    tol : float
        Absolute certified gap required on every state: ``upper - lower <= tol``.
    max_iter : int
        Policy-iteration limit (each of the two quotient solves).
    qual : Qualitative, optional
        Precomputed qualitative sets.

    Returns
    -------
    ReachProbability
        Values, their certified bracket and a memoryless adversary attaining the lower bound
        (``adversary="best"``).

    Raises
    ------
    ConvergenceError
        When the certified gap exceeds ``tol`` or policy iteration exceeds ``max_iter``.

    Notes
    -----
    The algorithm and its certificate are in the module docstring: a fast path where the
    maybe set has no end component; otherwise maximal end components of
    the maybe set on the flat MDP, policy iteration on their quotient, a lower bound from the
    exact evaluation of a concrete adversary and an upper bound ``u`` with ``T u <= u``
    checked by one Bellman pass (:func:`upper_violation`).

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> t = jostle.tasks.three_state()
    >>> max_reach_probability(induce(t, uniform(t))).start
    1.0
    """
    check_real("tol", tol, positive=True)
    check_int("max_iter", max_iter, minimum=0)
    q = qual if qual is not None else qualitative(ind)
    done = qualitative_max_reach(ind, q, tol=tol)
    if done is not None:
        return done
    one = np.asarray(q.almost_sure_some, dtype=bool)
    zero = ~np.asarray(q.possible, dtype=bool)
    M = ~one & ~zero
    sc, rows = _policy_on_targets(ind, q)
    if max_iter > 0:
        fast = fast_max_reach(ind, q, tol=tol)
        if fast is not None:
            return fast
    v, lower, upper, pol, it, _ = _solve(ind, M, one, zero, sc, rows, tol=tol,
                                         max_iter=max_iter)
    gap = float((upper[M] - lower[M]).max())
    method = "mec-quotient policy-iteration+superfixpoint-certificate"
    if not gap <= tol:
        raise gap_error("certified gap", gap, tol, it, "Pmax: lower bound from the lifted "
                        "adversary, upper bound from a checked super-fixed point")
    v = np.clip(v, lower, upper)
    return ReachProbability(v, lower, upper, "best", pol, method, it, True, tol, ind.start,
                            ind.state_names, None)


def qualitative_max_reach(ind: InducedModel, q: Qualitative, *, tol: float
                          ) -> ReachProbability | None:
    """Pmax where the qualitative sets decide every state (the maybe set is empty: 1 on
    Pmax = 1, else 0), with the proper adversary on the Pmax = 1 set; else None."""
    one = np.asarray(q.almost_sure_some, dtype=bool)
    if (~one & np.asarray(q.possible, dtype=bool)).any():
        return None
    sc, rows = _policy_on_targets(ind, q)
    base = one.astype(np.float64)
    return ReachProbability(base, base.copy(), base.copy(), "best", AdversaryPolicy(sc, rows),
                            "qualitative", 0, True, tol, ind.start, ind.state_names, None)


def fast_max_reach(ind: InducedModel, q: Qualitative, *, tol: float, relative: bool = False
                   ) -> ReachProbability | None:
    """Pmax by the compiled topological engine where the maybe set has no end component.

    Certified as Pmin (:func:`jostle.analysis._topo.reach`, ``maximize=True``); None without
    the kernels, with end components in the maybe set, or when the certificate misses ``tol``
    (absolute, or with ``relative`` relative to the lower bound).
    """
    one = np.asarray(q.almost_sure_some, dtype=bool)
    M = ~one & np.asarray(q.possible, dtype=bool)
    if not M.any() or not _topo.use_kernels(ind):
        return None
    # no cycle in M: the one-pass bounds, whose success rules out end components too
    got = _topo.acyclic_reach(ind, M, one.astype(np.float64), tol=tol, maximize=True,
                              relative=relative)
    if got is None and not _end_component_free(ind, M):
        return None
    sc, rows = _policy_on_targets(ind, q)
    if got is None:
        got = _topo.reach(ind, M, one.astype(np.float64), tol=tol, sc0=sc, row0=rows,
                          maximize=True, relative=relative, acyclic=False)
    if got is None:
        return None
    v, gpol, lower, upper, method = got
    on_m = M[ind.model.pair_state]
    pol = AdversaryPolicy(np.where(M, gpol.sc_choice, sc), np.where(on_m, gpol.row_choice, rows))
    return ReachProbability(v, lower, upper, "best", pol, method, 0, True, tol, ind.start,
                            ind.state_names, None)


def _end_component_free(ind: InducedModel, M: np.ndarray) -> bool:
    """Whether every adversary leaves ``M`` almost surely (``M`` holds no end component).

    The states that cannot avoid leaving ``M`` with positive probability at each step form an
    attractor of the complement (rows "any", pairs "all", sensor choices "any", states "all");
    ``M`` is end-component free exactly when that attractor covers it (a state outside it has a
    choice whose every executed pair can stay, and those states form a closed sub-model, which
    holds an end component).  Linear time.
    """
    from jostle.analysis.qualitative import attractor

    att = attractor(ind, ~M, row="any", pair="all", sc="any", state="all", within=M,
                    ranks=False)
    return bool(att.inside[M].all())


def _solve(ind: InducedModel, M: np.ndarray, one: np.ndarray, zero: np.ndarray,
           sc: np.ndarray, rows: np.ndarray, *, tol: float, max_iter: int
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, AdversaryPolicy, int, np.ndarray | None]:
    """Values, certified (lower, upper), the lifted adversary, the iterations and the checked
    super-fixed point (extended precision; ``upper`` is it rounded up; None when none passed)."""
    m = ind.model
    n = ind.n_states
    flat = flatten(ind)
    N = flat.n_nodes
    nsc = flat.n_sc
    # region: maybe states and the pairs their sensor choices execute
    wpos = sp.csr_array(ind.W)
    wpos.eliminate_zeros()
    pair_used = (wpos.T @ M[ind.sc_state].astype(np.float64)) > 0
    region = np.concatenate([M, pair_used])
    label, internal, k = maximal_end_components(flat, region)
    # quotient: components collapse, the other region nodes stay
    qid = np.full(N, -1, dtype=np.int64)
    in_mec = label >= 0
    qid[in_mec] = label[in_mec]
    single = region & ~in_mec
    qid[single] = k + np.arange(int(single.sum()))
    K = k + int(single.sum())
    kept = np.flatnonzero(region[flat.owner] & ~internal)
    kq = qid[flat.owner[kept]]
    order = np.argsort(kq, kind="stable")
    kept, kq = kept[order], kq[order]
    cnt = np.bincount(kq, minlength=K)
    if (cnt == 0).any():
        raise RuntimeError("a maximal end component of the maybe set has no exit")
    qptr = np.concatenate([[0], np.cumsum(cnt)]).astype(np.int64)
    Ck = sp.csr_array(flat.C[kept])
    coo = Ck.tocoo()
    inreg = region[coo.col]
    Q = sp.csr_array((coo.data[inreg], (coo.row[inreg], qid[coo.col[inreg]])),
                     shape=(len(kept), K))
    node_one = np.concatenate([one, np.zeros(flat.n_pairs, dtype=bool)]).astype(np.float64)
    b = Ck @ node_one
    xq, polq, it1 = _quotient_pi(Q, qptr, b, max_iter=max_iter)
    # lift the quotient policy to a concrete adversary of the original model
    chosen = kept[polq]  # global choice per quotient node
    node_choice = np.full(N, -1, dtype=np.int64)
    sing_nodes = np.flatnonzero(single)
    node_choice[sing_nodes] = chosen[qid[sing_nodes]]
    if k:
        exit_choice = chosen[:k]
        exit_node = flat.owner[exit_choice]
        routed = _route(flat, label, internal, exit_node)
        mec_nodes = np.flatnonzero(in_mec)
        node_choice[mec_nodes] = routed[mec_nodes]
        node_choice[exit_node] = exit_choice
    st = np.flatnonzero(region[:n])
    sc = sc.copy()
    rows = rows.copy()
    sc[st] = node_choice[st]
    pr = np.flatnonzero(region[n:])
    rows[pr] = node_choice[n + pr] - nsc
    if (sc[st] < 0).any() or (rows[pr] < 0).any():
        raise RuntimeError("lifting the quotient policy left a node without a choice")
    pol = AdversaryPolicy(sc, rows)
    # lower bound: exact evaluation of the lifted adversary, with its expected time in M
    P = chain_matrix(ind, sc, rows)
    idx = np.flatnonzero(M)
    PM = sp.csr_array(P[idx])
    A = sp.csc_array(sp.eye_array(len(idx), format="csc") - sp.csr_array(PM[:, idx]))
    lu = factorize(A)

    def solve(rhs: np.ndarray) -> np.ndarray:
        y = lu.solve(rhs)
        return np.asarray(y + lu.solve(rhs - A @ y))

    vfull = one.astype(np.float64)
    vfull[idx] = solve(PM @ one.astype(np.float64))
    hfull = np.zeros(n)
    hfull[idx] = solve(np.ones(len(idx)))
    # the policy's chain in extended precision (W x R products unrounded); the value refined
    # there (iterative refinement: residuals in extended precision, corrections from the LU)
    PL = sp.csr_array(_ld_csr(ind.W)[sc] @ _ld_csr(m.rows)[rows])[idx]
    x = vfull.astype(_LD)
    for _ in range(3):
        x[idx] += solve((PL @ x - x[idx]).astype(np.float64)).astype(_LD)
    e = PL @ x - x[idx]
    pminus = max(0.0, float((-e).max())) + _slack_ld(1.0)
    hmax = float(np.abs(hfull).max())
    rh = max(0.0, float((1.0 + PM @ hfull - hfull[idx]).max())) + _slack(hmax)
    lower = one.astype(np.float64)
    if rh < 0.5 and np.isfinite(hmax):
        d = pminus / (1.0 - rh)
        lo = np.maximum(_LD(0), x - _LD(d) * hfull.astype(_LD))
        lo[~M] = x[~M]
        # check l <= T_pi l (then l <= v_pi <= Pmax, the adversary being proper)
        if float((PL @ lo - lo[idx]).min()) >= -_slack_ld(1.0):
            lower[idx] = _round(lo[idx], down=True)
        else:
            lower[idx] = 0.0
    else:
        lower[idx] = 0.0
    # upper bound: v made constant on the components, plus eta * t (extended precision)
    vS = x.copy()
    if k:
        c = np.full(k, -np.inf, dtype=_LD)
        sm = np.flatnonzero(in_mec[:n])
        np.maximum.at(c, label[sm], vS[sm])
        vS[sm] = c[label[sm]]
    vP = np.maximum.reduceat(_ld_csr(m.rows) @ vS, m.pair_ptr[:-1])
    vf = np.concatenate([vS, vP])
    if k:
        vf[in_mec] = c[label[in_mec]]
    CL = _ld_csr(flat.C)
    Tf = np.maximum.reduceat(CL @ vf, flat.choice_ptr[:-1])
    eta0 = max(0.0, float((Tf - vf)[region].max())) + _slack_ld(1.0)
    # t: the largest expected time to leave M in the quotient, first over every exit, then only
    # over the exits within delta of optimal (an excluded exit a needs only
    # eta * max(t) <= delta, as its own residual is below -delta; the check decides)
    gains = b + Q @ xq - xq[kq]
    upper = np.where(M, 1.0, one.astype(np.float64))
    best_gap = np.inf
    u_ext: np.ndarray | None = None
    it2 = 0
    for delta in (np.inf, tol / 4.0, tol * 1e-3):
        sel = gains >= -delta
        cnt_d = np.bincount(kq[sel], minlength=K)
        if (cnt_d == 0).any():
            continue
        qptr_d = np.concatenate([[0], np.cumsum(cnt_d)]).astype(np.int64)
        try:
            tq, _, itd = _quotient_pi(sp.csr_array(Q[np.flatnonzero(sel)]), qptr_d,
                                      np.ones(int(sel.sum())), max_iter=max_iter)
        except ConvergenceError:
            continue
        it2 += itd
        tf = np.zeros(N)
        tf[region] = tq[qid[region]]
        tmax = float(tf.max())
        ex = kept[sel]
        rt = max(0.0, float((1.0 + flat.C[ex] @ tf - tf[flat.owner[ex]]).max())) + _slack(tmax)
        if not (rt < 0.5 and np.isfinite(tmax)):
            continue
        eta = _LD(eta0 / (1.0 - rt))
        uf = np.minimum(_LD(1), vf + eta * tf.astype(_LD))
        u = np.where(M, uf[:n], one.astype(_LD))
        if upper_violation(ind, u, target=one, zero=zero) <= 0.0:
            uu = np.where(M, _round(u, down=False), one.astype(np.float64))
            g = float((uu - lower)[M].max())
            if g < best_gap:
                upper, best_gap, u_ext = uu, g, u
            if g <= tol:
                break
    vfull = x.astype(np.float64)
    return vfull, lower, upper, pol, it1 + it2, u_ext
