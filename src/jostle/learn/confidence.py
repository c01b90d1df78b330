"""Tasks learned from transition counts, with confidence sets at a stated level (issue 17).

From counts ``n(s, a, t)`` the learned task has the empirical distributions ``n(s, a, t) / n(s, a)``
(its nominal rows) and, per visited state-action, a confidence set for the true distribution over
the ``k`` states of the log (successors never seen included, so the true one may put mass there):

* ``"weissman"``: the L1 ball ``||p - p_hat||_1 <= sqrt(2/n * ln((2^k - 2) / delta'))`` (Weissman,
  Ordentlich, Seroussi, Verdu and Weinberger, *Inequalities for the L1 deviation of the empirical
  distribution*, HP Labs HPL-2003-97, 2003, Theorem 2.1), which holds with probability
  ``>= 1 - delta'`` for each state-action;
* ``"clopper-pearson"``: per successor the exact binomial (Clopper-Pearson) interval at level
  ``1 - delta' / k`` (``scipy.stats.beta`` quantiles), all ``k`` holding together with
  probability ``>= 1 - delta'`` by the union bound.

``delta' = delta / m`` over the ``m`` visited state-actions (union bound), so with probability at
least ``1 - delta`` over the data every true distribution lies in its set, and then every
quantity of the true model lies between its best and worst case over the sets: "with probability
>= 1 - delta over the data, the true expected time is <= U and >= L" (for a fixed strategy; the
log's transitions must be independent draws given the state and action, the Markov assumption of
the abstraction).  Unvisited state-actions are listed, never given a distribution: they are not
actions of the learned task, and a non-goal state with no visited action is a dead end (infinite
time), so the bound never rests on a guess.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from typing import Any

import numpy as np
from scipy.stats import beta

from jostle._validate import check_choice, check_real, shorten
from jostle.analysis import expected_steps
from jostle.analysis.interval import IntervalModel, interval_expected_steps
from jostle.errors import ModelValidationError, ParameterError
from jostle.induced import InducedModel, induce
from jostle.learn.logs import TransitionCounts
from jostle.model import Task, from_coo
from jostle.model.ambiguity import IntervalSet, L1BallSet
from jostle.model.sparse import STAY_ACTION
from jostle.strategy import uniform

__all__ = ["BOUNDS", "LearnedTask", "StepsBand", "clopper_pearson", "learn_task",
           "weissman_radius"]

#: Names of the confidence bounds.
BOUNDS = ("weissman", "clopper-pearson")


def weissman_radius(n: np.ndarray, k: int | np.ndarray, delta: float) -> np.ndarray:
    """L1 radius ``sqrt(2/n * ln((2^k - 2)/delta))`` holding with probability ``>= 1 - delta``.

    Parameters
    ----------
    n : ndarray of int
        Sample sizes (``>= 1``).
    k : int or ndarray of int
        Number of outcomes (``k = 1`` gives radius 0: a single outcome is certain).
    delta : float

    Returns
    -------
    ndarray of float

    Examples
    --------
    >>> round(float(weissman_radius(np.array([100]), 2, 0.05)[0]), 6)
    0.27162
    """
    delta = check_real("delta", delta, positive=True, maximum=1.0)
    n = np.asarray(n, dtype=np.float64)
    kk = np.broadcast_to(np.asarray(k, dtype=np.float64), n.shape)
    with np.errstate(divide="ignore"):
        log_term = kk * np.log(2.0) + np.log1p(-(2.0 ** (1.0 - kk))) - np.log(delta)
    r = np.sqrt(2.0 / n * np.maximum(log_term, 0.0))
    return np.where(kk <= 1, 0.0, r)


def clopper_pearson(x: np.ndarray, n: np.ndarray, alpha: float | np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided exact binomial interval at level ``1 - alpha`` for ``x`` successes in ``n``.

    Parameters
    ----------
    x, n : ndarray of int
    alpha : float or ndarray

    Returns
    -------
    (lower, upper) : tuple of ndarray
        ``lower = Beta(alpha/2; x, n - x + 1)`` (0 when ``x = 0``), ``upper = Beta(1 - alpha/2;
        x + 1, n - x)`` (1 when ``x = n``).

    Examples
    --------
    >>> lo, hi = clopper_pearson(np.array([0]), np.array([10]), 0.05)
    >>> (float(lo[0]), round(float(hi[0]), 6))
    (0.0, 0.308497)
    """
    if not (np.isfinite(a_ := np.asarray(alpha, dtype=np.float64)).all() and (a_ > 0).all()
            and (a_ <= 1).all()):
        raise ParameterError(f"alpha={shorten(alpha, 80)}: expected probabilities in (0, 1]")
    x = np.asarray(x, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(x > 0, beta.ppf(alpha / 2, x, n - x + 1), 0.0)
        hi = np.where(x < n, beta.ppf(1 - alpha / 2, x + 1, n - x), 1.0)
    return np.nan_to_num(lo, nan=0.0), np.nan_to_num(hi, nan=1.0)


@dataclass(frozen=True)
class StepsBand:
    """Expected robot steps from the start: the point estimate and the confidence band.

    Attributes
    ----------
    point : float
        On the empirical model.
    lower, upper : float
        Certified best and worst case over the confidence sets (certified lower end of the
        best case, upper end of the worst case).
    by_state : dict
        ``{state: (point, lower, upper)}``.
    """

    point: float
    lower: float
    upper: float
    by_state: dict[str, tuple[float, float, float]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, ``"inf"`` for infinite values."""
        def f(x: float) -> float | str:
            return x if np.isfinite(x) else "inf"
        return {"point": f(self.point), "lower": f(self.lower), "upper": f(self.upper)}


@dataclass(frozen=True, eq=False)
class LearnedTask:
    """A task learned from counts, its confidence sets and what they certify.

    Attributes
    ----------
    task : Task
        Empirical distributions; start = the episodes' first states; goal as given.
    counts : TransitionCounts
    ambiguity : IntervalSet or L1BallSet
        Rows parallel to ``task.model``'s rows.
    confidence : float
        ``1 - delta``.
    bound : str
    delta_pair : float
        ``delta / m`` per visited state-action.
    unvisited : tuple of (state, action)
        Non-goal states and actions of the log never tried there.
    dead_ends : tuple of str
        Non-goal states with no visited action.
    start_weights : ndarray, shape (n_states,)
        Fraction of the episodes starting in each state.
    support : {"states", "observed"}
        Outcomes the sets range over (see :func:`learn_task`).
    """

    task: Task
    counts: TransitionCounts
    ambiguity: IntervalSet | L1BallSet
    confidence: float
    bound: str
    delta_pair: float
    unvisited: tuple[tuple[str, str], ...]
    dead_ends: tuple[str, ...]
    start_weights: np.ndarray
    support: str = "states"

    @cached_property
    def induced(self) -> InducedModel:
        """The task under the uniform random strategy (the log's own policy is not assumed)."""
        return induce(self.task, uniform(self.task))

    @cached_property
    def interval_model(self) -> IntervalModel:
        """The induced model with the confidence sets."""
        return IntervalModel(self.induced, self.ambiguity)

    @property
    def statement(self) -> str:
        """The sentence the band supports."""
        pct = f"{100 * self.confidence:g}%"
        return (f"with probability >= {pct} over the data ({self.bound} bound, delta split over "
                f"{round((1 - self.confidence) / self.delta_pair)} state-actions by the union "
                "bound), the true expected time is <= U and >= L"
                + ("" if self.support == "states" else
                   ", assuming successors never observed from a state-action have probability 0"))

    def expected_steps(self, *, tol: float = 1e-6) -> StepsBand:
        """Point estimate and band of the expected steps, start-weighted by the episodes' starts.

        Parameters
        ----------
        tol : float
            Relative certification tolerance of the three analyses (1e-6: far below the band's
            statistical width, and reachable in float64 for expected times up to about 1e9).

        Returns
        -------
        StepsBand
        """
        pt = expected_steps(self.induced, adversary="worst", tol=tol).values
        worst = interval_expected_steps(self.interval_model, adversary="worst", tol=tol)
        best = interval_expected_steps(self.interval_model, adversary="best", tol=tol)
        w = self.start_weights
        on = w > 0

        def avg(x: np.ndarray) -> float:
            vals = x[on]
            if not np.isfinite(vals).all():
                return float("inf")
            return float(np.sum(w[on] * vals))

        names = self.task.state_names
        by = {names[i]: (float(pt[i]), float(best.lower[i]), float(worst.upper[i]))
              for i in range(len(names))}
        return StepsBand(avg(pt), avg(best.lower), avg(worst.upper), by)


def learn_task(counts: TransitionCounts, goal: Sequence[str], *, confidence: float = 0.95,
               bound: str = "weissman", support: str = "states", name: str = "learned"
               ) -> LearnedTask:
    """The task of a log's counts with confidence sets at level ``confidence``.

    Parameters
    ----------
    counts : TransitionCounts
    goal : sequence of str
        Goal state labels (absorbing; their logged steps are ignored).
    confidence : float
        ``1 - delta``, in (0, 1).
    bound : {"weissman", "clopper-pearson"}
    support : {"states", "observed"}
        Outcomes a set ranges over: every state of the log (``k = n``, no assumption; the
        adversary may then send a little mass to the worst state of all, which on large state
        spaces makes worst cases astronomically long), or only the successors observed from that
        state-action (an assumption, stated in :attr:`LearnedTask.statement`: successors never
        seen have probability 0).
    name : str
        Task name.

    Returns
    -------
    LearnedTask

    Raises
    ------
    ModelValidationError
        On a goal label not in the log, or no visited state-action outside the goal.
    ParameterError
        On a confidence outside (0, 1) or an unknown bound.

    Examples
    --------
    >>> from jostle.learn.logs import TransitionCounts
    >>> c = TransitionCounts(("a", "G"), ("go",), np.array([0, 0]), np.array([0, 0]),
    ...                      np.array([0, 1]), np.array([50, 50]), np.array([1, 0]), 100, 1)
    >>> lt = learn_task(c, ["G"], bound="clopper-pearson")
    >>> band = lt.expected_steps()
    >>> (band.point, band.lower < 2 < band.upper)
    (2.0, True)
    """
    bound = check_choice("bound", bound, BOUNDS)
    support = check_choice("support", support, ("states", "observed"))
    if not 0.0 < float(confidence) < 1.0:
        raise ParameterError(f"confidence {confidence!r}; expected a number in (0, 1)")
    delta = 1.0 - float(confidence)
    states = counts.states
    idx = {s: i for i, s in enumerate(states)}
    missing = [g for g in goal if g not in idx]
    if missing:
        raise ModelValidationError(f"goal label(s) {', '.join(map(repr, missing))} not in the log; "
                                   f"states seen: {', '.join(states[:20])}")
    n = len(states)
    gmask = np.zeros(n, dtype=bool)
    gmask[[idx[g] for g in goal]] = True
    keep = ~gmask[counts.state]
    s, a, t, c = (counts.state[keep], counts.action[keep], counts.next_state[keep],
                  counts.count[keep].astype(np.float64))
    if len(s) == 0:
        raise ModelValidationError("no logged step leaves a non-goal state; nothing to learn")
    n_act = len(counts.actions)
    pair_key = s * n_act + a
    upair, pinv = np.unique(pair_key, return_inverse=True)
    pinv = pinv.ravel()
    n_sa = np.bincount(pinv, weights=c)
    m_pairs = len(upair)
    delta_pair = delta / m_pairs
    model = from_coo(n, n_act, s, a, np.zeros_like(s), t, c / n_sa[pinv], state_names=states,
                     action_names=counts.actions, atol=1e-9)
    start = counts.start_count > 0
    start_w = counts.start_count / max(counts.start_count.sum(), 1)
    if not (start & ~gmask).any():
        start = start | ~gmask
    # exact empirical fractions n(s, a, t) / n(s, a), so a written task file sums to 1 exactly
    exact_of = {(int(i), int(j), int(k)): Fraction(int(x), int(d)) for i, j, k, x, d in
                zip(s, a, t, c, n_sa[pinv], strict=True)}
    ps_e = np.repeat(model.pair_state, np.diff(model.pair_ptr))
    pa_e = np.repeat(model.pair_action, np.diff(model.pair_ptr))
    ent_s = np.repeat(ps_e, np.diff(model.row_ptr))
    ent_a = np.repeat(pa_e, np.diff(model.row_ptr))
    exact = tuple(Fraction(1) if aa == STAY_ACTION else exact_of[(int(ss), int(aa), int(tt))]
                  for ss, aa, tt in zip(ent_s, ent_a, model.succ, strict=True))
    task = Task(name, model, gmask, start & ~gmask if (start & ~gmask).any() else start,
                prob_exact=exact)
    # ambiguity rows in the model's row order: one row per pair (no adversary choice), over all
    # n states (or the observed successors) for a visited pair, a point mass for the stay rows
    mp = model.pair_action
    stay = mp == STAY_ACTION
    seen_pairs = set(upair.tolist())
    row_t = model.pair_ptr[:-1][_pairs_for(model, pair_key, n_act)]
    n_rows = model.n_rows
    nn = np.zeros(n_rows)
    np.add.at(nn, row_t, c)
    nn[stay] = 1.0
    if support == "states":
        sizes = np.where(stay, 1, n).astype(np.int64)
    else:
        sizes = np.bincount(row_t, minlength=n_rows).astype(np.int64)
        sizes[stay] = 1
    row_ptr = np.concatenate([[0], np.cumsum(sizes)])
    total = int(row_ptr[-1])
    x = np.zeros(total)
    if support == "states":
        succ = np.arange(total, dtype=np.int64) - np.repeat(row_ptr[:-1], sizes)
        np.add.at(x, row_ptr[row_t] + t, c)
    else:
        succ = np.zeros(total, dtype=np.int64)
        first = np.searchsorted(row_t, row_t, side="left")  # row_t is sorted (model order)
        pos = row_ptr[row_t] + (np.arange(len(row_t)) - first)
        succ[pos] = t
        x[pos] = c
    succ[row_ptr[:-1][stay]] = model.pair_state[stay]
    st = np.repeat(stay, sizes)
    x[st] = 1.0
    ns = np.repeat(nn, sizes)
    k_row = sizes.astype(np.float64)
    if bound == "weissman":
        radius = np.where(stay, 0.0, weissman_radius(nn, k_row, delta_pair))
        amb: IntervalSet | L1BallSet = L1BallSet(n, row_ptr, succ, x / ns, radius)
    else:
        lo, hi = clopper_pearson(x, ns, np.repeat(delta_pair / k_row, sizes))
        amb = IntervalSet(n, row_ptr, succ, np.where(st, 1.0, lo), np.where(st, 1.0, hi))
    visited_states = np.zeros(n, dtype=bool)
    visited_states[s] = True
    unv = []
    for i in np.flatnonzero(~gmask):
        for j in range(n_act):
            if int(i) * n_act + j not in seen_pairs:
                unv.append((states[int(i)], counts.actions[j]))
    dead = tuple(states[int(i)] for i in np.flatnonzero(~gmask & ~visited_states))
    return LearnedTask(task, counts, amb, float(confidence), bound, delta_pair, tuple(unv), dead,
                       start_w, support)


def _pairs_for(model: Any, keys: np.ndarray, n_act: int) -> np.ndarray:
    ps, pa = model.pair_state, model.pair_action.astype(np.int64)
    pk = np.where(pa == STAY_ACTION, -1, ps * n_act + pa)
    order = np.argsort(pk, kind="stable")
    found = order[np.searchsorted(pk, keys, sorter=order)]
    return found
