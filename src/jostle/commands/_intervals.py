"""``jostle analyze`` on a task file with ambiguity sets (issue 17): the interval analyses.

A task file whose outcomes are intervals or L1 balls (``docs/taskfile.md``) loads to a nominal
task plus its sets (:func:`jostle.io.load_task_with_sets`).  ``jostle analyze`` prints the nominal
analysis as before and then, with :func:`interval_report`, the same figures when the adversary
also picks every row's distribution inside its set: qualitative sets, Pmin, certified worst and
best expected steps (:mod:`jostle.analysis.interval`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle.commands._common import format_table

__all__ = ["IntervalReport", "interval_report", "print_interval_report"]


@dataclass(frozen=True, eq=False)
class IntervalReport:
    """The interval analyses of one task under one strategy.

    Attributes
    ----------
    kind : {"intervals", "l1-ball"}
        Which sets the task file gives.
    model : IntervalModel
    qual : IntervalQualitative
    worst, best : IntervalSteps
        Certified expected robot steps against the worst and the best member of the sets.
    reach : IntervalReach
        Pmin of reaching the goal.
    seconds : float
        Time spent in the four analyses.
    """

    kind: str
    model: Any
    qual: Any
    worst: Any
    best: Any
    reach: Any
    seconds: float
    times: tuple[Any, ...] = ()  # worst-/best-case time to success (jostle.analysis.interval_time)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: per-state and start figures, the certified start brackets."""
        names = self.model.induced.state_names
        start = np.asarray(self.model.induced.start, dtype=bool)
        return {
            "kind": self.kind,
            "states": {s: {"p_reach_worst": float(self.reach.values[i]),
                           "expected_steps_worst": float(self.worst.values[i]),
                           "expected_steps_best": float(self.best.values[i])}
                       for i, s in enumerate(names)},
            "start": {"p_reach_worst": self.reach.start,
                      "expected_steps_worst": self.worst.start,
                      "expected_steps_best": self.best.start},
            "certified": {
                "expected_steps_worst": [float(self.worst.lower[start].max()),
                                         float(self.worst.upper[start].max())],
                "expected_steps_best": [float(self.best.lower[start].max()),
                                        float(self.best.upper[start].max())],
                "p_reach_worst": [float(self.reach.lower[start].min()),
                                  float(self.reach.upper[start].min())]},
            "qualitative": self.qual.to_dict(names),
            "time_to_success": {t.adversary: t.to_dict(curve=False) for t in self.times},
        }


def interval_report(induced: Any, ambiguity: Any, *, tol: float = 1e-9) -> IntervalReport:
    """Qualitative sets, Pmin and worst/best expected steps of an induced model with sets.

    Parameters
    ----------
    induced : InducedModel
        The task under a memoryless strategy (its model's rows are the task's rows).
    ambiguity : IntervalSet or L1BallSet
        Parallel to the task model's rows.
    tol : float
        Certified relative tolerance of the expected steps, absolute of Pmin.

    Returns
    -------
    IntervalReport

    Raises
    ------
    ModelValidationError
        When the sets do not parallel the induced model's rows.
    ConvergenceError
        When a certificate cannot reach ``tol``.
    """
    from jostle.analysis.interval import (
        IntervalModel,
        interval_expected_steps,
        interval_qualitative,
        interval_reach_probability,
    )
    from jostle.model.ambiguity import IntervalSet

    t0 = time.perf_counter()
    im = IntervalModel(induced, ambiguity)
    q = interval_qualitative(im)
    worst = interval_expected_steps(im, adversary="worst", tol=tol, qual=q)
    best = interval_expected_steps(im, adversary="best", tol=tol, qual=q)
    reach = interval_reach_probability(im, tol=tol, qual=q)
    kind = "intervals" if isinstance(ambiguity, IntervalSet) else "l1-ball"
    from jostle.analysis.interval_time import interval_time_to_success

    times = tuple(interval_time_to_success(
        im, adversary=a, qual=q, max_horizon=10_000,
        horizon=None if a == "worst" or np.isfinite(best.start) else 100) for a in ("worst", "best"))
    return IntervalReport(kind, im, q, worst, best, reach, time.perf_counter() - t0, times)


def _num(x: float) -> str:
    return "inf" if not np.isfinite(x) else f"{x:.6g}"


def print_interval_report(rep: IntervalReport, *, max_rows: int | None = None) -> None:
    """Print the interval section of ``jostle analyze`` (after the nominal one).

    Parameters
    ----------
    rep : IntervalReport
    max_rows : int, optional
        Print at most this many states (default: all).
    """
    names = rep.model.induced.state_names
    task = rep.model.induced.task
    what = ("per-successor intervals" if rep.kind == "intervals" else "L1 balls around the "
            "nominal distributions")
    print(f"\nambiguity sets ({what}): the figures above are the nominal task's; here the "
          "adversary also picks each row's distribution inside its set")
    shown = range(len(names)) if max_rows is None else range(min(len(names), max_rows))
    q = rep.qual  # the nominal section's labels: Pmin = 1, Pmin > 0, Pmax > 0, Pmax = 0
    cat = np.where(q.almost_sure, "almost-sure", np.where(
        ~q.avoidable, "positive", np.where(q.possible, "possible", "never")))
    rows = []
    for i in shown:
        role = "goal" if task.goal[i] else ("start" if task.start[i] else "")
        rows.append([names[i], role, str(cat[i]), float(rep.reach.values[i]),
                     float(rep.worst.values[i]), float(rep.best.values[i])])
    print(format_table(rows, header=["state", "role", "reached", "P(reach) worst",
                                     "E[steps] worst", "E[steps] best"]))
    print(f"start (the adversary picks): P(reach) >= {rep.reach.start:.6g}, E[steps] worst = "
          f"{_num(rep.worst.start)}, best = {_num(rep.best.start)} (over the sets; certified "
          f"to tol {rep.worst.tol:g}, policy iteration, {rep.worst.n_iter} + {rep.best.n_iter} "
          "steps)")
    for t in rep.times:
        print(t.describe())
