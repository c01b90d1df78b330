"""Sensor placement in discrete tasks: which partition of the states a K-reading sensor reports.

The sensor reads one of ``K`` readings on the non-goal states (a partition of them into at most
``K`` blocks) and its own reading on the goal states, so the goal stays recognisable (thesis
§3.9.4).  The objective is the best strategy's worst-case expected steps: the least, over the
planners ``guaranteed``, ``feedback``, ``guess`` and ``uniform`` (:func:`jostle.planning.make_plan`),
of the analysis engine's certified worst-case expected steps from the start.  Its proven lower bound
over every sensor is the optimal perfect-information strategy's value
(:func:`jostle.planning.dispatch.plan_optimal`): no sensor tells the robot more than the state.

Small tasks are searched exhaustively over restricted-growth strings (each partition once), finest
partitions first, stopping once the bound is attained; larger ones greedily (move one state at a
time to the block that helps most, until no move helps), reported with the bound and the gap.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §6.2.3 ("A Sensor
   Placement Example"), figure 1.17.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from jostle.design.problem import DesignProblem, DesignResult, LandscapePoint
from jostle.design.space import Categorical, Space
from jostle.design.sweep import Evaluator
from jostle.errors import ParameterError

__all__ = [
    "PLANNERS",
    "count_partitions",
    "greedy_partition",
    "partition_label",
    "partition_problem",
    "partition_sensor",
    "partitions",
    "sensor_steps",
]

#: Planners whose best certified worst-case expected steps is the objective.
PLANNERS: tuple[str, ...] = ("guaranteed", "feedback", "guess", "uniform")
#: Largest number of partitions searched exhaustively by default.
MAX_EXHAUSTIVE = 100


def partitions(n: int, k: int) -> Iterator[tuple[int, ...]]:
    """Restricted-growth strings of length ``n`` with at most ``k`` blocks (each partition once).

    Examples
    --------
    >>> list(partitions(3, 2))
    [(0, 0, 0), (0, 0, 1), (0, 1, 0), (0, 1, 1)]
    """
    def rec(prefix: list[int], m: int) -> Iterator[tuple[int, ...]]:
        if len(prefix) == n:
            yield tuple(prefix)
            return
        for b in range(min(m + 1, k)):
            prefix.append(b)
            yield from rec(prefix, max(m, b + 1))
            prefix.pop()

    if n == 0:
        yield ()
        return
    yield from rec([0], 1)


def count_partitions(n: int, k: int) -> int:
    """Number of partitions of ``n`` items into at most ``k`` blocks (sum of Stirling numbers)."""
    s = [[0] * (k + 1) for _ in range(n + 1)]
    s[0][0] = 1
    for i in range(1, n + 1):
        for j in range(1, k + 1):
            s[i][j] = j * s[i - 1][j] + s[i - 1][j - 1]
    return sum(s[n][1:k + 1])


def _task(path: str) -> Any:
    from jostle.io import load_task

    return load_task(path)


def partition_sensor(task: Any, labels: tuple[int, ...]) -> Any:
    """The sensor reading block ``labels[i]`` on the i-th non-goal state and ``"goal"`` on goals."""
    from jostle.model.task import Sensor

    n = task.n_states
    goal = np.asarray(task.goal, dtype=bool)
    ng = np.flatnonzero(~goal)
    if len(labels) != len(ng):
        raise ParameterError(f"partition of {len(labels)} states; the task has {len(ng)} non-goal "
                             "states")
    k = max(labels) + 1 if labels else 0
    reading = np.zeros(n, dtype=np.int64)
    reading[ng] = labels
    reading[goal] = k
    return Sensor("sets", (*tuple(f"r{i}" for i in range(k)), "goal"), np.arange(n + 1),
                  np.arange(n + 1), reading, np.ones(n))


def partition_label(task: Any, labels: tuple[int, ...]) -> str:
    """The partition in state names: blocks joined by ``" | "``, states by ``","``."""
    names = [s for s, g in zip(task.state_names, np.asarray(task.goal, bool)) if not g]
    blocks: dict[int, list[str]] = {}
    for s, b in zip(names, labels):
        blocks.setdefault(b, []).append(s)
    return " | ".join(",".join(v) for _, v in sorted(blocks.items()))


def _parse(task: Any, text: str) -> tuple[int, ...]:
    names = [s for s, g in zip(task.state_names, np.asarray(task.goal, bool)) if not g]
    where: dict[str, int] = {}
    for b, block in enumerate(text.split(" | ")):
        for s in block.split(","):
            where[s] = b
    return tuple(where[s] for s in names)


def sensor_steps(point: Mapping[str, Any], *, task: str, planners: tuple[str, ...] = PLANNERS,
                 tol: float = 1e-9, task_digest: str = "") -> float:
    """Best certified worst-case expected steps over ``planners`` with the partition sensor.

    ``point["partition"]`` is a :func:`partition_label` string; ``task`` a task file;
    ``task_digest`` (its SHA-256, unused here) makes resume keys change with the file's content.
    """
    from jostle.planning.dispatch import make_plan

    t = _task(task)
    labels = _parse(t, str(point["partition"]))
    tt = dataclasses.replace(t, sensor=partition_sensor(t, labels))
    best = math.inf
    for kind in planners:
        try:
            plan = make_plan(tt, kind, tol=tol)
        except ParameterError:
            continue  # a planner that does not apply to this task (e.g. belief)
        if plan.figures is not None:
            best = min(best, float(plan.figures.expected_steps_worst))
    return best


def perfect_information_bound(task_path: str, *, tol: float = 1e-9) -> float:
    """Worst-case expected steps of the optimal perfect-information strategy (a lower bound)."""
    from jostle.planning.dispatch import plan_optimal

    plan = plan_optimal(_task(task_path), tol=tol)
    return float(plan.figures.expected_steps_worst) if plan.figures is not None else math.inf


def _digest(path: str) -> str:
    import hashlib
    from pathlib import Path

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def partition_problem(task: str, readings: int, *, exhaustive_limit: int = MAX_EXHAUSTIVE
                      ) -> DesignProblem:
    """The ``sensor-partition`` problem for a task file and ``K = readings``.

    The space is the categorical ``partition`` over every partition of the non-goal states into
    at most ``K`` blocks, finest first (so the exhaustive search meets the bound early), when
    there are at most ``exhaustive_limit`` of them; otherwise the space holds the coarsest
    partition only and the method is ``"greedy"``.
    """
    if isinstance(readings, bool) or not isinstance(readings, int) or readings < 1:
        raise ParameterError(f"--readings={readings!r}: expected a positive integer")
    t = _task(task)
    n = int((~np.asarray(t.goal, bool)).sum())
    if n == 0:
        raise ParameterError(f"--task {task}: every state is a goal; nothing to sense")
    k = min(readings, n)
    total = count_partitions(n, k)
    if total <= exhaustive_limit:
        labs = sorted(partitions(n, k), key=lambda lab: (-len(set(lab)), lab))
        method = "exhaustive"
    else:
        labs = [tuple([0] * n)]
        method = "greedy"
    space = Space((Categorical("partition", tuple(partition_label(t, lab) for lab in labs)),))
    return DesignProblem(name="sensor-partition", space=space, evaluate=sensor_steps,
                         objective="worst-expected-steps", sense="min",
                         options={"task": str(task), "task_digest": _digest(task)},
                         lower_bound=perfect_information_bound(task),
                         method=method,
                         description=f"{t.name}: {total} partitions of {n} states into <= {k} "
                         "readings")


def greedy_partition(problem: DesignProblem, ev: Evaluator, readings: int, *,
                     max_passes: int = 10) -> DesignResult:
    """Greedy search for a K-reading partition, reported with the perfect-information bound.

    1. Construction: the states are placed one at a time, each in the block (of ``K``) that gives
       the best value while the states not yet placed keep readings of their own — a sensor that
       refines every completion of the partial partition, so each step looks ahead optimistically.
    2. Local search: from the constructed partition and from the coarsest one, move the single
       state whose move to another block improves most, until no move improves (or the bound is
       attained).  The better of the two ends is the answer: an upper bound on the optimum, with
       ``problem.lower_bound`` below it.
    """
    task = _task(problem.options["task"])
    n = int((~np.asarray(task.goal, bool)).sum())
    k = min(readings, n)
    land: list[LandscapePoint] = []
    seen: set[str] = set()

    def canon(lab: tuple[int, ...]) -> tuple[int, ...]:
        m: dict[int, int] = {}
        return tuple(m.setdefault(b, len(m)) for b in lab)

    def evaluate(labs: list[tuple[int, ...]], *, record: bool = True) -> list[float]:
        pts = [{"partition": partition_label(task, lab)} for lab in labs]
        vals = [v[0][0] for v in ev.batch(pts, desc="sensor-partition greedy")]
        for p, v, lab in zip(pts, vals, labs):
            if record and p["partition"] not in seen and len(set(lab)) <= k:
                seen.add(p["partition"])
                land.append(LandscapePoint(p, v))
        return vals

    # 1. construction with the unplaced states sensed perfectly
    placed: list[int] = []
    for i in range(n):
        tail = tuple(range(k, k + n - i - 1))
        opts = sorted({canon((*placed, b, *[t + n for t in tail])) for b in range(min(k, max(placed,
                       default=-1) + 2))})
        vals = evaluate(list(opts), record=(i == n - 1))
        best_opt = opts[int(np.argmin(vals))]
        placed = list(best_opt[: i + 1])
    starts = [canon(tuple(placed)), tuple([0] * n)]
    passes = 0
    ends: list[tuple[tuple[int, ...], float]] = []
    # 2. local search from each start
    for cur in dict.fromkeys(starts):
        cur_v = evaluate([cur])[0]
        while passes < max_passes * len(starts) and not _attained(problem, cur_v):
            passes += 1
            moves = sorted({canon((*cur[:i], b, *cur[i + 1:])) for i in range(n) for b in range(k)
                            if b != cur[i]} - {cur})
            if not moves:
                break
            vals = evaluate(moves)
            j = int(np.argmin(vals))
            if not vals[j] < cur_v - 1e-12:
                break
            cur, cur_v = moves[j], vals[j]
        ends.append((cur, cur_v))
    cur, _ = min(ends, key=lambda e: e[1])
    label = partition_label(task, cur)
    best = next(lp for lp in land if lp.params["partition"] == label)
    others = sorted((lp for lp in land if lp is not best), key=lambda lp: lp.value)
    ru = None if not others else {"params": dict(others[0].params), "value": others[0].value,
                                  "difference": best.value - others[0].value}
    lb = problem.lower_bound
    return DesignResult(problem=problem.name, objective=problem.objective, sense="min",
                        method="greedy", best_params=dict(best.params), best_value=best.value,
                        ci95=None, runner_up=ru, evaluations=ev.evaluations, landscape=tuple(land),
                        lower_bound=lb, seed=ev.seed,
                        details={"passes": passes, "gap_to_bound": None if lb is None else
                                 best.value - lb, "readings": k,
                                 "constructed": partition_label(task, starts[0])})


def _attained(problem: DesignProblem, value: float) -> bool:
    lb = problem.lower_bound
    return lb is not None and math.isfinite(value) and value - lb <= 1e-9 * max(1.0, abs(lb))
