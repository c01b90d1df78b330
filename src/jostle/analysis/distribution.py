"""Time to success: P[T <= k] for k = 0..horizon, its mean, variance and quantiles (design §1.6).

Under a *fixed* memoryless adversary the induced model is a Markov chain and T (robot steps to the
goal) has a true distribution: the CDF comes from propagating the start distribution, the mean and
variance from the linear systems ``m1 = 1 + P m1`` and ``m2 = 1 + 2 P m1 + P m2`` on the states
that reach the goal with probability 1 under that adversary.  Under ``adversary="envelope"`` the
curve is the pointwise lower envelope ``min over adversaries of P[T <= k]`` (each k its own
adversary; backward induction ``F_{k+1} = min-Bellman(F_k)``): a bound, not a distribution, and
labelled so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._validate import check_nonnegative_int
from jostle.analysis._linalg import solve_transient
from jostle.analysis._policy import sweep
from jostle.analysis.expected import AdversaryPolicy, expected_steps, worst_adversary
from jostle.analysis.qualitative import Qualitative, attractor, qualitative
from jostle.errors import ParameterError
from jostle.induced import InducedModel

__all__ = ["TimeToSuccess", "time_to_success"]


@dataclass(frozen=True, eq=False)
class TimeToSuccess:
    """The time-to-success curve from one start state.

    Attributes
    ----------
    cdf : ndarray, shape (horizon + 1,)
        ``cdf[k]`` = P[T <= k] (fixed adversary) or its lower envelope over adversaries.
    kind : {"distribution", "envelope"}
    start_state : str
    mean, variance : float
        Exact moments under the fixed adversary (``inf`` when the goal is missed with positive
        probability); NaN for an envelope.
    """

    cdf: np.ndarray
    kind: str
    start_state: str
    mean: float
    variance: float
    adversary: str

    @property
    def horizon(self) -> int:
        """Largest k computed."""
        return len(self.cdf) - 1

    @property
    def pmf(self) -> np.ndarray:
        """P[T = k] for k = 0..horizon (differences of the CDF)."""
        return np.diff(self.cdf, prepend=0.0)

    @property
    def tail(self) -> float:
        """Mass beyond the horizon, 1 - cdf[horizon]."""
        return float(1.0 - self.cdf[-1])

    def quantile(self, q: float) -> float:
        """Smallest k with cdf[k] >= q; ``inf`` when not reached within the horizon."""
        if not 0.0 <= q <= 1.0:
            raise ParameterError(f"q={q!r}: expected a probability in [0, 1]")
        hit = np.flatnonzero(self.cdf >= q - 1e-15)
        return float(hit[0]) if len(hit) else float("inf")

    @property
    def mean_truncated(self) -> float:
        """sum_{k < horizon} (1 - cdf[k]): a lower bound on E[T] that approaches it."""
        return float(np.sum(1.0 - self.cdf[:-1]))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the curve, moments and quartiles)."""
        return {"kind": self.kind, "adversary": self.adversary, "start_state": self.start_state,
                "horizon": self.horizon, "mean": self.mean, "variance": self.variance,
                "tail": self.tail, "median": self.quantile(0.5), "p95": self.quantile(0.95),
                "cdf": self.cdf.tolist()}

    def plot(self, **kw: Any) -> Any:
        """Plot the curve (see :func:`jostle.plotting.discrete.plot_time_to_success`)."""
        from jostle.plotting.discrete import plot_time_to_success

        return plot_time_to_success(self, **kw)


def time_to_success(
    ind: InducedModel,
    *,
    horizon: int | None = None,
    adversary: str | AdversaryPolicy = "worst",
    start: str | None = None,
    qual: Qualitative | None = None,
    max_horizon: int = 100_000,
    tail_tol: float = 1e-9,
) -> TimeToSuccess:
    """P[success within k robot steps] for k = 0..horizon.

    Parameters
    ----------
    ind : InducedModel
    horizon : int, optional
        Largest k; by default the curve is extended until the mass beyond it is below
        ``tail_tol`` (or ``max_horizon`` is reached).
    adversary : {"worst", "envelope"} or AdversaryPolicy
        ``"worst"``: the fixed adversary that maximises expected steps (and minimises reach
        probability where that is below 1); ``"envelope"``: the pointwise worst case over
        adversaries; or any memoryless adversary.
    start : str, optional
        Start state; by default the worst start of the knowledge state (largest expected steps).

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.strategy import uniform
    >>> from jostle.induced import induce
    >>> t = jostle.tasks.three_state()
    >>> r = time_to_success(induce(t, uniform(t)), horizon=3)
    >>> r.cdf.tolist(), r.mean, r.variance
    ([0.0, 0.5, 0.75, 0.875], 2.0, 2.0)
    """
    if horizon is not None:
        check_nonnegative_int("horizon", horizon)
    q = qual if qual is not None else qualitative(ind)
    names = ind.state_names
    if start is not None:
        if start not in names:
            raise ParameterError(f"start={start!r}: not a state of task {ind.task.name!r}")
        s0 = names.index(start)
    else:
        s0 = -1
    goal = ind.goal.astype(np.float64)
    if isinstance(adversary, str) and adversary == "envelope":
        if s0 < 0:
            # worst start: the one with the largest worst-case expected steps, ties by index
            es = expected_steps(ind, qual=q)
            idx = np.flatnonzero(ind.start)
            s0 = int(idx[np.argmax(es.values[idx])])
        f = goal.copy()
        out = [f[s0]]
        kmax = horizon if horizon is not None else max_horizon
        for _ in range(kmax):
            f = np.where(ind.goal, 1.0, sweep(ind, f, maximize=False))
            out.append(f[s0])
            if horizon is None and 1.0 - out[-1] <= tail_tol:
                break
        return TimeToSuccess(np.array(out), "envelope", names[s0], float("nan"), float("nan"),
                             "envelope")
    if isinstance(adversary, str):
        if adversary != "worst":
            raise ParameterError(
                f"adversary={adversary!r}: expected 'worst', 'envelope' or an AdversaryPolicy")
        pol = worst_adversary(ind, qual=q)
        label = "worst"
    else:
        pol = adversary
        label = "given"
    return _fixed_distribution(ind, pol, label, s0, horizon=horizon, max_horizon=max_horizon,
                               tail_tol=tail_tol)


def _fixed_distribution(ind: InducedModel, pol: AdversaryPolicy, label: str, s0: int, *,
                        horizon: int | None, max_horizon: int, tail_tol: float) -> TimeToSuccess:
    """The time-to-success distribution under the fixed adversary ``pol`` (``s0 < 0``: worst start)."""
    names = ind.state_names
    P = pol.chain(ind)
    # moments under the fixed chain
    n = ind.n_states
    Pc = sp.csr_array(P)
    reach_all = attractor_chain(Pc, ind.goal)
    F = reach_all & ~ind.goal
    lu: dict[str, Any] = {}  # one factorisation for both moments
    m1 = solve_transient(Pc, F, np.ones(n), np.where(ind.goal, 0.0, np.inf), cache=lu)
    m1 = np.where(reach_all, m1, np.inf)
    m2 = solve_transient(Pc, F, 1.0 + 2.0 * (Pc @ np.where(np.isfinite(m1), m1, 0.0)),
                         np.where(ind.goal, 0.0, np.inf), cache=lu)
    if s0 < 0:
        idx = np.flatnonzero(ind.start)
        s0 = int(idx[np.argmax(m1[idx])])
    mean = float(m1[s0])
    var = float(m2[s0] - m1[s0] ** 2) if np.isfinite(mean) else float("inf")
    # forward propagation of the start distribution
    d = np.zeros(n)
    d[s0] = 1.0
    cdf = [float(d[ind.goal].sum())]
    d[ind.goal] = 0.0
    PT = sp.csr_array(Pc.T)
    kmax = horizon if horizon is not None else max_horizon
    absorbed = cdf[0]
    for _ in range(kmax):
        d = PT @ d
        g = float(d[ind.goal].sum())
        d[ind.goal] = 0.0
        absorbed += g
        cdf.append(min(absorbed, 1.0))
        if horizon is None and (1.0 - absorbed <= tail_tol or d.sum() <= tail_tol):
            break
    return TimeToSuccess(np.array(cdf), "distribution", names[s0], mean, max(var, 0.0), label)


def attractor_chain(P: sp.csr_array, goal: np.ndarray) -> np.ndarray:
    """States of a Markov chain reaching ``goal`` with probability 1 (graph computation)."""
    n = len(goal)
    A = sp.csr_array((np.ones(P.nnz), P.indices, P.indptr), shape=P.shape)
    AT = sp.csr_array(A.T)
    # can reach goal with positive probability: backward BFS
    pos = goal.copy()
    frontier = np.flatnonzero(goal)
    while len(frontier):
        cand = np.unique(AT[frontier].indices) if len(frontier) else frontier
        new = cand[~pos[cand]]
        pos[new] = True
        frontier = new
    # probability 1: cannot reach a state with no positive-probability path
    bad = ~pos
    frontier = np.flatnonzero(bad)
    while len(frontier):
        cand = np.unique(AT[frontier].indices)
        new = cand[~bad[cand] & ~goal[cand]]
        bad[new] = True
        frontier = new
    _ = n
    return ~bad


_ = attractor
