"""What the Monte-Carlo engine returns: episode results, sweeps, binomial proportions (design §1.8).

:class:`SimulationResult` is the one result of a batch of episodes (every simulator in jostle
returns it or wraps it); :class:`Proportion` is the one estimate of a success probability from
independent trials, with its Wilson score interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jostle._validate import check_int
from jostle.errors import ParameterError

__all__ = ["Z95", "Proportion", "SimulationResult", "SweepResult", "binomial_se", "wilson_interval"]

#: The two-sided 95% normal quantile, Φ⁻¹(0.975).
Z95: float = 1.959963984540054


def binomial_se(p: float, n: int, *, floor: float = 0.0) -> float:
    """Binomial standard error ``sqrt(max(p (1 - p), floor) / n)`` of a frequency over ``n`` trials.

    Parameters
    ----------
    p : float
        The probability the error is taken at (the estimate, or a claimed value under test).
    n : int
        Trials.
    floor : float
        Lower bound on the variance ``p (1 - p)``, so that a check at ``p`` = 0 or 1 keeps a
        positive tolerance.

    Returns
    -------
    float

    Examples
    --------
    >>> binomial_se(0.5, 100)
    0.05
    """
    return math.sqrt(max(p * (1.0 - p), floor) / n)


def wilson_interval(successes: int, n: int, *, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95%).

    Parameters
    ----------
    successes, n : int
        Successes among ``n > 0`` independent trials (``0 <= successes <= n``).
    z : float
        Normal quantile of the interval (default: 95%).

    Returns
    -------
    (float, float)
        ``(centre - half, centre + half)`` clipped to [0, 1], with ``p̂ = successes / n``,
        ``centre = (p̂ + z²/2n) / (1 + z²/n)`` and
        ``half = z sqrt(p̂(1 - p̂)/n + z²/4n²) / (1 + z²/n)``.

    Raises
    ------
    ParameterError
        If ``n <= 0`` or ``successes`` is not in ``[0, n]``.

    Examples
    --------
    >>> lo, hi = wilson_interval(0, 10)
    >>> lo, round(hi, 4)
    (0.0, 0.2775)
    """
    n = check_int("n", n, minimum=1)
    successes = check_int("successes", successes, minimum=0, maximum=n)
    phat = successes / n
    den = 1 + z * z / n
    centre = (phat + z * z / (2 * n)) / den
    half = z * math.sqrt(phat * (1 - phat) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Proportion:
    """A success probability estimated from independent trials, with its 95% Wilson interval.

    Attributes
    ----------
    successes : int
        Trials that succeeded.
    n : int
        Trials (``n > 0``).
    entropy : int or None
        Root seed entropy of the trials, when known.

    Examples
    --------
    >>> est = Proportion(successes=25, n=100)
    >>> est.p, tuple(round(x, 4) for x in est.ci95)
    (0.25, (0.1755, 0.343))
    """

    successes: int
    n: int
    entropy: int | None = None

    def __post_init__(self) -> None:
        n = check_int("n", self.n, minimum=1)
        k = check_int("successes", self.successes, minimum=0, maximum=n)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "successes", k)

    @property
    def p(self) -> float:
        """The success frequency ``successes / n``."""
        return self.successes / self.n

    @property
    def ci95(self) -> tuple[float, float]:
        """95% Wilson score interval of the probability (see :func:`wilson_interval`)."""
        return wilson_interval(self.successes, self.n)

    @property
    def se(self) -> float:
        """Binomial standard error ``sqrt(p (1 - p) / n)`` at the estimate."""
        return binomial_se(self.p, self.n)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary ``{"p", "ci95", "n", "successes", "entropy"}``."""
        return {"p": self.p, "ci95": list(self.ci95), "n": self.n, "successes": self.successes,
                "entropy": self.entropy}


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of a batch of episodes from one parameter point.

    Attributes
    ----------
    steps : ndarray of int64, shape (n_episodes,)
        Steps to success; ``horizon`` for a censored episode.
    success : ndarray of bool, shape (n_episodes,)
        Whether the episode reached the goal within the horizon.
    horizon : int
        The step limit.
    chunk_size, n_chunks : int
        The chunking (fixed by ``n_episodes`` and ``chunk_size`` only).
    entropy : int or None
        Root seed entropy, when it can be recovered.
    episode_steps : int
        Episode-steps actually simulated (for throughput figures).
    params : Any
        The parameter point.
    final : tuple of ndarray or None
        With ``keep_final``: each episode's state when it first reported ``done`` (or at the
        horizon when censored), one array per state component with a leading episode axis.
    """

    steps: np.ndarray
    success: np.ndarray
    horizon: int
    chunk_size: int
    n_chunks: int
    entropy: int | None
    episode_steps: int
    params: Any = None
    final: tuple[np.ndarray, ...] | None = None

    def __post_init__(self) -> None:
        steps = np.ascontiguousarray(self.steps, dtype=np.int64)
        success = np.ascontiguousarray(self.success, dtype=bool)
        if steps.shape != success.shape or steps.ndim != 1 or steps.size == 0:
            raise ParameterError("steps and success must be non-empty 1-D arrays of equal length")
        steps.setflags(write=False)
        success.setflags(write=False)
        object.__setattr__(self, "steps", steps)
        object.__setattr__(self, "success", success)
        if self.final is not None:
            final = tuple(np.ascontiguousarray(a) for a in self.final)
            for a in final:
                if a.shape[:1] != steps.shape:
                    raise ParameterError(
                        f"final state array of shape {a.shape}: expected a leading axis of "
                        f"{steps.size} episodes"
                    )
                a.setflags(write=False)
            object.__setattr__(self, "final", final)

    def __repr__(self) -> str:
        return (f"SimulationResult(n_episodes={self.n_episodes}, mean={self.mean:.6g}, "
                f"n_censored={self.n_censored}, horizon={self.horizon})")

    @property
    def n_episodes(self) -> int:
        """Number of episodes."""
        return int(self.steps.size)

    @property
    def n_censored(self) -> int:
        """Episodes cut off by the horizon."""
        return int(self.n_episodes - np.count_nonzero(self.success))

    @property
    def success_rate(self) -> float:
        """Fraction of episodes that reached the goal within the horizon."""
        return float(np.count_nonzero(self.success)) / self.n_episodes

    @property
    def proportion(self) -> Proportion:
        """The success rate as a binomial :class:`Proportion` (Wilson interval)."""
        return Proportion(successes=int(np.count_nonzero(self.success)), n=self.n_episodes,
                          entropy=self.entropy)

    @property
    def mean_is_lower_bound(self) -> bool:
        """True when some episode was censored: :attr:`mean` then only bounds E[T] from below."""
        return self.n_censored > 0

    @property
    def mean(self) -> float:
        """Mean steps, censored episodes counted at the horizon (a lower bound if any)."""
        return float(self.steps.mean(dtype=np.float64))

    @property
    def std(self) -> float:
        """Sample standard deviation of the steps (ddof=1; 0 for one episode)."""
        if self.n_episodes < 2:
            return 0.0
        return float(self.steps.astype(np.float64).std(ddof=1))

    @property
    def sem(self) -> float:
        """Standard error of the mean, ``std / sqrt(n_episodes)``."""
        return self.std / math.sqrt(self.n_episodes)

    @property
    def ci95(self) -> tuple[float, float]:
        """Normal-approximation 95% confidence interval for the mean (CLT, ``n`` large)."""
        half = Z95 * self.std / math.sqrt(self.n_episodes)  # this order: same bits as before
        return (self.mean - half, self.mean + half)

    def quantiles(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Empirical quantiles of the time to success (inverted-CDF rule).

        A quantile that falls among censored episodes is ``inf`` (it lies beyond the horizon).
        """
        qs = np.asarray(q, dtype=np.float64)
        if np.any((qs < 0) | (qs > 1)):
            raise ParameterError(f"q={q!r}: expected probabilities in [0, 1]")
        t = np.where(self.success, self.steps, np.iinfo(np.int64).max)
        vals = np.quantile(t, qs, method="inverted_cdf")
        return np.where(vals == np.iinfo(np.int64).max, np.inf, vals.astype(np.float64))

    def cdf(self) -> tuple[np.ndarray, np.ndarray]:
        """The empirical distribution: ``(k, P[T <= k])`` for k = 1..horizon at success steps."""
        k, counts = np.unique(self.steps[self.success], return_counts=True)
        return k, np.cumsum(counts) / self.n_episodes

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (no per-episode arrays)."""
        q = self.quantiles([0.1, 0.25, 0.5, 0.75, 0.9, 0.99])
        return {
            "n_episodes": self.n_episodes,
            "mean": self.mean,
            "ci95": list(self.ci95),
            "std": self.std,
            "quantiles": {"0.1": q[0], "0.25": q[1], "0.5": q[2], "0.75": q[3], "0.9": q[4],
                          "0.99": q[5]},
            "n_censored": self.n_censored,
            "mean_is_lower_bound": self.mean_is_lower_bound,
            "horizon": self.horizon,
            "chunk_size": self.chunk_size,
            "n_chunks": self.n_chunks,
            "entropy": self.entropy,
        }

    def to_dict(self, *, arrays: bool = False) -> dict[str, Any]:
        """JSON-ready dictionary; with ``arrays`` the per-episode steps and success too."""
        d = self.summary()
        to_d = getattr(self.params, "to_dict", None)
        d["params"] = to_d() if callable(to_d) else repr(self.params)
        if arrays:
            d["steps"] = self.steps.tolist()
            d["success"] = self.success.tolist()
        return d


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Results of a sweep: one :class:`SimulationResult` per parameter point, in point order."""

    results: tuple[SimulationResult, ...]
    entropy: int | None
    n_computed: int = 0
    n_loaded: int = 0
    backend: str = "serial"
    labels: tuple[Any, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.results)

    def __getitem__(self, i: int) -> SimulationResult:
        return self.results[i]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"entropy": self.entropy, "backend": self.backend, "n_computed": self.n_computed,
                "n_loaded": self.n_loaded, "points": [r.to_dict() for r in self.results],
                "labels": list(self.labels)}
