"""Pmin of interval models by interval iteration; entry module :mod:`jostle.analysis.interval`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jostle._validate import check_int, check_real
from jostle.analysis._interval_bellman import _sweep
from jostle.analysis._interval_model import IntervalModel
from jostle.analysis._interval_qual import IntervalQualitative, interval_qualitative
from jostle.errors import ConvergenceError

__all__ = ["IntervalReach", "interval_reach_probability"]


@dataclass(frozen=True, eq=False)
class IntervalReach:
    """Pmin: probability of reaching the goal against the worst member of the sets.

    Attributes
    ----------
    values, lower, upper : ndarray, shape (n_states,)
    n_iter : int
    tol : float
    start_mask : ndarray of bool
    state_names : tuple of str
    """

    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    n_iter: int
    tol: float
    start_mask: np.ndarray
    state_names: tuple[str, ...]

    @property
    def start(self) -> float:
        """Smallest value over the start knowledge state."""
        return float(self.values[self.start_mask].min())


def _reach_op(im: IntervalModel, x: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    y = _sweep(im, x, maximize=False, cost=0.0, fixed=fixed)
    y[im.goal] = 1.0
    return y


def interval_reach_probability(im: IntervalModel, *, tol: float = 1e-9, max_iter: int = 100_000,
                               qual: IntervalQualitative | None = None) -> IntervalReach:
    """Pmin of reaching the goal, by interval iteration.

    Parameters
    ----------
    im : IntervalModel
    tol : float
        Stop when ``upper - lower <= tol`` on every state.
    max_iter : int
        Sweep limit.
    qual : IntervalQualitative, optional

    Returns
    -------
    IntervalReach

    Raises
    ------
    ConvergenceError
        When the gap exceeds ``tol`` after ``max_iter`` sweeps.

    Notes
    -----
    Lower iterates start at 0 and upper ones at 1, with the Pmin = 0 states fixed at 0 (which
    makes the fixpoint unique for minimum reachability, Haddad and Monmege 2018) and the Pmin = 1
    states at 1; both are iterated by the same sorted inner optimisation.
    """
    check_real("tol", tol, positive=True)
    check_int("max_iter", max_iter, minimum=0)
    q = qual if qual is not None else interval_qualitative(im)
    n = im.n_states
    fixed = q.avoidable | q.almost_sure | im.goal
    base = np.where(q.almost_sure | im.goal, 1.0, 0.0)
    lo = base.copy()
    hi = np.where(q.avoidable, 0.0, 1.0)
    hi[im.goal] = 1.0
    it = 0
    gap = float((hi - lo).max()) if n else 0.0
    while gap > tol:
        if it >= max_iter:
            raise ConvergenceError(f"interval Pmin: gap {gap:g} after {it} sweeps; expected at most "
                                   f"tol={tol:g}", n_iter=it, gap=gap, tol=tol)
        lo = _reach_op(im, lo, fixed)
        hi = _reach_op(im, hi, fixed)
        it += 1
        gap = float((hi - lo).max())
    return IntervalReach((lo + hi) / 2, lo, hi, it, tol, np.asarray(im.induced.start),
                         im.induced.state_names)
