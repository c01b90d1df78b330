"""Exact policy iteration in rational arithmetic, for ``exact=True`` (design §1.6).

Package-internal part of :mod:`jostle.analysis.expected` (split from it, issue 10): the optimal
float policy is re-evaluated exactly from the task's exact probabilities, and switched and
re-solved until exactly no adversary switch improves.  Each evaluation is sparse
(:func:`jostle.analysis._linalg.solve_exact_sparse`).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from jostle.analysis._linalg import solve_exact_sparse
from jostle.analysis._policy import AdversaryPolicy
from jostle.errors import ConvergenceError
from jostle.induced import InducedModel

__all__ = ["exact_policy_iteration", "exact_rows"]


def exact_rows(ind: InducedModel) -> list[Fraction]:
    m = ind.model
    px = ind.task.prob_exact if ind.model is ind.task.model else None
    if px is not None:
        # rows were renormalised in floating point; renormalise the exact ones the same way
        out = list(px)
        for r in range(m.n_rows):
            lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
            tot = sum(out[lo:hi], Fraction(0))
            if tot != 1:
                for k in range(lo, hi):
                    out[k] = out[k] / tot
        return out
    return [Fraction(float(x)).limit_denominator(10**12) for x in m.prob]


def exact_policy_iteration(
    ind: InducedModel,
    F: np.ndarray,
    cost: Fraction,
    outside: list[Fraction | None],
    policy: AdversaryPolicy,
    *,
    maximize: bool,
    max_iter: int = 1000,
) -> tuple[list[Fraction | None], AdversaryPolicy]:
    """Exact policy iteration in rationals, started from ``policy``.

    ``outside[s]`` is the fixed exact value of a state not in F (None means +infinity: rows
    reaching it are unusable for a minimiser and never optimal for anyone).
    """
    m = ind.model
    prob = exact_rows(ind)
    W = ind.exact_weights()
    idx = [int(i) for i in np.flatnonzero(F)]
    pos = {s: k for k, s in enumerate(idx)}
    sc = policy.sc_choice.copy()
    rows = policy.row_choice.copy()
    n_sc_rows: dict[int, list[tuple[int, Fraction]]] = {}
    for (j, p), w in W.items():
        n_sc_rows.setdefault(j, []).append((p, w))

    def row_terms(r: int) -> list[tuple[int, Fraction]]:
        lo, hi = int(m.row_ptr[r]), int(m.row_ptr[r + 1])
        return [(int(m.succ[k]), prob[k]) for k in range(lo, hi)]

    def value_of_row(r: int, v: dict[int, Fraction]) -> Fraction | None:
        acc = Fraction(0)
        for t, pt in row_terms(r):
            vt = v[t] if t in pos else outside[t]
            if vt is None:
                return None
            acc += pt * vt
        return acc

    for _ in range(max_iter):
        # evaluate: x_s = cost + sum_p W[sc_s, p] sum_t P(t | rows[p]) x_t
        A: list[dict[int, Fraction]] = []
        bvec = [cost] * len(idx)
        for k, s in enumerate(idx):
            Ak: dict[int, Fraction] = {k: Fraction(1)}
            for p, w in n_sc_rows[int(sc[s])]:
                for t, pt in row_terms(int(rows[p])):
                    if t in pos:
                        c = pos[t]
                        Ak[c] = Ak.get(c, Fraction(0)) - w * pt
                    else:
                        vt = outside[t]
                        if vt is None:
                            raise ConvergenceError("exact evaluation met an infinite successor")
                        bvec[k] += w * pt * vt
            A.append({c: a for c, a in Ak.items() if a != 0})
        x = solve_exact_sparse(A, bvec)  # sparse: rational search, else sparse elimination
        v = {s: x[k] for k, s in enumerate(idx)}
        changed = False
        better = (lambda a, b: a > b) if maximize else (lambda a, b: a < b)
        pair_val: dict[int, Fraction | None] = {}
        for s in idx:
            for p in range(int(m.state_ptr[s]), int(m.state_ptr[s + 1])):
                cur = value_of_row(int(rows[p]), v)
                best_r, best_v = int(rows[p]), cur
                for r in range(int(m.pair_ptr[p]), int(m.pair_ptr[p + 1])):
                    val = value_of_row(r, v)
                    if val is None:
                        continue
                    if best_v is None or better(val, best_v):
                        best_r, best_v = r, val
                if best_r != int(rows[p]):
                    rows[p] = best_r
                    changed = True
                pair_val[p] = best_v
        for s in idx:
            def sc_val(j: int, pair_val: dict[int, Fraction | None] = pair_val) -> Fraction | None:
                acc = Fraction(0)
                for p, w in n_sc_rows[j]:
                    pv = pair_val.get(p)
                    if pv is None:
                        return None
                    acc += w * pv
                return acc
            cur = sc_val(int(sc[s]))
            for j in range(int(ind.sc_ptr[s]), int(ind.sc_ptr[s + 1])):
                val = sc_val(j)
                if val is not None and (cur is None or better(val, cur)):
                    sc[s], cur, changed = j, val, True
        if not changed:
            out: list[Fraction | None] = [outside[s] if s not in pos else v[s]
                                          for s in range(m.n_states)]
            return out, AdversaryPolicy(sc, rows)
    raise ConvergenceError(f"exact policy iteration did not converge in {max_iter} iterations",
                           n_iter=max_iter)
