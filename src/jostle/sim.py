"""Monte-Carlo simulation of an induced model under a concrete adversary (design §1.8).

Episodes advance together, vectorised: the next state of every live episode is drawn from its row
of the fixed-adversary chain by per-row cumulative sums and one ``searchsorted`` (each row's last
cumulative value set to exactly 1 so that no draw falls past the end).  Horizon truncation is
recorded apart from success: a mean over censored runs is only a lower bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from jostle._rng import RNGLike, as_generator, entropy_of
from jostle._validate import check_nonnegative_int
from jostle.analysis.expected import AdversaryPolicy, worst_adversary
from jostle.errors import ParameterError
from jostle.induced import InducedModel

__all__ = ["SimulationResult", "simulate"]


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Steps to the goal per episode; ``censored`` marks episodes cut at the horizon."""

    steps: np.ndarray
    censored: np.ndarray
    start_state: str
    horizon: int
    entropy: int | None

    @property
    def n_episodes(self) -> int:
        """Number of episodes."""
        return len(self.steps)

    @property
    def mean(self) -> float:
        """Mean steps over all episodes (a lower bound when some are censored)."""
        return float(self.steps.mean())

    @property
    def sem(self) -> float:
        """Standard error of the mean."""
        if len(self.steps) < 2:
            return float("nan")
        return float(self.steps.std(ddof=1) / np.sqrt(len(self.steps)))

    def ci95(self) -> tuple[float, float]:
        """Normal-approximation 95% confidence interval of the mean."""
        h = 1.959963984540054 * self.sem
        return (self.mean - h, self.mean + h)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        lo, hi = self.ci95()
        return {"n_episodes": self.n_episodes, "mean": self.mean, "ci95": [lo, hi],
                "censored": int(self.censored.sum()), "start_state": self.start_state,
                "horizon": self.horizon, "entropy": self.entropy}


def simulate(
    ind: InducedModel,
    adversary: AdversaryPolicy | None = None,
    *,
    n_episodes: int,
    horizon: int,
    start: str | None = None,
    rng: RNGLike = None,
) -> SimulationResult:
    """Simulate ``n_episodes`` runs of ``ind`` under ``adversary`` (default: the worst one).

    Parameters
    ----------
    ind : InducedModel
    adversary : AdversaryPolicy, optional
        A memoryless adversary; default :func:`jostle.analysis.worst_adversary`.
    n_episodes, horizon : int
        Number of runs and the step limit (runs still out then are censored).
    start : str, optional
        Start state (default: the first state of the start knowledge state).
    rng : Generator, int, SeedSequence or None
    """
    check_nonnegative_int("n_episodes", n_episodes)
    check_nonnegative_int("horizon", horizon)
    gen = as_generator(rng)
    pol = adversary if adversary is not None else worst_adversary(ind)
    P = sp.csr_array(pol.chain(ind))
    P.sort_indices()
    names = ind.state_names
    if start is None:
        s0 = int(np.flatnonzero(ind.start)[0])
    elif start in names:
        s0 = names.index(start)
    else:
        raise ParameterError(f"start={start!r}: not a state of task {ind.task.name!r}")
    cum = P.data.copy()
    seg_starts = P.indptr[:-1]
    # per-row cumulative sums: global cumsum minus the row's offset
    c = np.cumsum(cum)
    row_of = np.repeat(np.arange(P.shape[0]), np.diff(P.indptr))
    offset = np.concatenate([[0.0], c])[seg_starts]
    cum = c - offset[row_of]
    last = P.indptr[1:] - 1
    cum[last] = 1.0
    # global key: row index + cumulative value in (0, 1], so one searchsorted finds the entry
    key = row_of + cum
    state = np.full(n_episodes, s0, dtype=np.int64)
    steps = np.zeros(n_episodes, dtype=np.int64)
    live = ~ind.goal[state]
    idx = np.flatnonzero(live)
    for _ in range(horizon):
        if len(idx) == 0:
            break
        u = gen.random(len(idx))
        k = np.searchsorted(key, state[idx] + u, side="left")
        state[idx] = P.indices[k]
        steps[idx] += 1
        idx = idx[~ind.goal[state[idx]]]
    censored = np.zeros(n_episodes, dtype=bool)
    censored[idx] = True
    return SimulationResult(steps, censored, names[s0], horizon, entropy_of(rng))
