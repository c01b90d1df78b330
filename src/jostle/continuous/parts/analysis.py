"""The parts wing's bridges to jostle tasks, and its closed forms.

- :func:`squeeze_task`: Goldberg's squeezing problem discretised exactly: states are the stable
  relative orientations (the squeeze function's values mod T), actions are squeezes at the critical
  offsets (one per cell of the offsets' partition), no sensor; the jostle guaranteed planner over
  knowledge states then finds a shortest collapsing plan, a cross-check of Goldberg's algorithm.
- :func:`shake_task`: states are the stable poses; a hard shake draws the resting distribution, a
  tap tips the part over a neighbouring barrier, a vibration when a small random tilt leaves the
  basin (:class:`~.model.ShakeModel`); sensors none (goal recognition), camera (perfect) or
  set-valued.
- closed forms: :func:`rectangle_long_edge_probability`, :func:`hard_shake_expected`.

``jostle.continuous`` may not import ``jostle.analysis`` or ``jostle.planning`` (design §1.11): the
tasks built here are analysed in ``jostle.commands.parts`` and the report.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from jostle._validate import check_real
from jostle.continuous.parts.model import ShakeModel
from jostle.continuous.parts.squeeze import SqueezeFunction
from jostle.errors import ModelValidationError
from jostle.model.builders import from_coo
from jostle.model.task import Sensor, Task

__all__ = [
    "SENSORS",
    "hard_shake_expected",
    "rectangle_jaw_tolerance",
    "rectangle_long_edge_probability",
    "shake_task",
    "squeeze_actions",
    "squeeze_cell_widths",
    "squeeze_task",
]

#: Sensors of the shake task.
SENSORS = ("none", "camera", "sets")


def rectangle_long_edge_probability(a: float, b: float) -> float:
    """Closed form: an a x b rectangle lands on one of its two long edges with ``(2/π)·atan(L/S)``.

    The basin of an edge runs between the two diagonals through its ends: a long edge (length L)
    subtends ``π - 2 atan(S/L) = 2 atan(L/S)`` of the 2π directions, two of them ``(2/π) atan(L/S)``.

    Examples
    --------
    >>> round(rectangle_long_edge_probability(1, 1), 12)
    0.5
    """
    a, b = check_real("a", a, positive=True), check_real("b", b, positive=True)
    long_, short = max(a, b), min(a, b)
    return 2.0 / math.pi * math.atan(long_ / short)


def rectangle_jaw_tolerance(a: float, b: float) -> float:
    """Closed form: the largest jaw error (radians) an a x b rectangle's two-squeeze plan survives.

    After the first squeeze the two possible relative orientations are π/2 apart; the second
    squeeze must put both into the wide step (width ``π - 2 atan(S/L)``), leaving
    ``(π/2 - 2 atan(S/L))/2 = π/4 - atan(S/L)`` to spare on each side.

    Examples
    --------
    >>> round(math.degrees(rectangle_jaw_tolerance(2, 1)), 6)
    18.434949
    """
    a, b = check_real("a", a, positive=True), check_real("b", b, positive=True)
    long_, short = max(a, b), min(a, b)
    return math.pi / 4 - math.atan(short / long_)


def hard_shake_expected(p: float) -> float:
    """Expected hard shakes until a pose of probability ``p`` is sensed: ``1/p`` (geometric)."""
    p = check_real("p", p, minimum=0.0, maximum=1.0)
    return math.inf if p <= 0 else 1.0 / p


def squeeze_actions(squeeze: SqueezeFunction, *, eps: float = 0.0) -> np.ndarray:
    """Representative relative offsets ``δ`` (radians in [0, T)), one per cell of the partition.

    A squeeze rotated by ``δ`` from the last one meets relative orientation ``s_j`` at ``δ + s_j``
    (give or take the jaw error ``eps``); its outcome set changes only where ``δ + s_j ± eps``
    crosses a step end ``M_i``, so the critical offsets are ``(M_i - s_j ∓ eps) mod T`` and one
    midpoint per cell between consecutive ones suffices.
    """
    eps = check_real("eps", eps, nonneg=True)
    T = squeeze.period
    base = squeeze.steps_lo[:, None] - squeeze.values[None, :]
    shifts = (0.0,) if eps == 0 else (-eps, eps)
    crit = np.sort(np.concatenate([np.mod(base + e, T).ravel() for e in shifts]))
    keep = np.ones(len(crit), dtype=bool)
    keep[1:] = np.diff(crit) > 1e-9
    c = crit[keep]
    nxt = np.append(c[1:], c[0] + T)
    return np.asarray(np.mod(0.5 * (c + nxt), T))


def squeeze_cell_widths(squeeze: SqueezeFunction, *, eps: float = 0.0) -> np.ndarray:
    """Width (radians) of the cell each of :func:`squeeze_actions`' offsets stands for.

    Weighting the actions by these widths is squeezing at a uniformly random angle.
    """
    eps = check_real("eps", eps, nonneg=True)
    T = squeeze.period
    mids = squeeze_actions(squeeze, eps=eps)
    base = squeeze.steps_lo[:, None] - squeeze.values[None, :]
    shifts = (0.0,) if eps == 0 else (-eps, eps)
    crit = np.sort(np.concatenate([np.mod(base + e, T).ravel() for e in shifts]))
    keep = np.ones(len(crit), dtype=bool)
    keep[1:] = np.diff(crit) > 1e-9
    c = crit[keep]
    w = np.diff(np.append(c, c[0] + T))
    assert len(w) == len(mids)
    return np.asarray(w)


def _outcome_sets(squeeze: SqueezeFunction, deltas: np.ndarray, eps: float
                  ) -> list[list[np.ndarray]]:
    """For each state j and action, the stable orientations ``s(δ' + s_j)``, |δ' - δ| <= eps."""
    T = squeeze.period
    n = squeeze.n_steps
    vals = np.mod(squeeze.values, T)
    order = np.argsort(vals)
    sorted_vals = vals[order]
    out: list[list[np.ndarray]] = []
    lo_ext, _ = squeeze.lifted(3)
    for j in range(n):
        row = []
        for d in deltas:
            a = d + vals[j] - eps
            b = d + vals[j] + eps
            # lifted step indices covering [a, b], shifted into the 3-period table's middle
            k0 = math.floor((a - squeeze.steps_lo[0]) / T)
            off = (1 - k0) * T
            ia = int(np.searchsorted(lo_ext, a + off, side="right") - 1)
            ib = int(np.searchsorted(lo_ext, b + off, side="right") - 1)
            ks = np.arange(ia, ib + 1) % n
            tv = np.mod(squeeze.values[ks], T)
            idx = np.searchsorted(sorted_vals, tv - 1e-9)
            idx = np.clip(idx, 0, n - 1)
            row.append(np.unique(order[idx]))
        out.append(row)
    return out


def squeeze_task(squeeze: SqueezeFunction, *, eps: float = 0.0, target: int | None = None
                 ) -> Task:
    """Goldberg's squeezing problem as a jostle task (after the first squeeze).

    States ``theta=<deg>`` are the stable relative orientations ``s_j mod T`` (where the first
    squeeze leaves the part).  Action ``squeeze+<deg>`` squeezes at that offset from the last
    squeeze: ``j -> s(δ' + s_j) mod T`` for the actual offset ``δ'``, which the jaws get wrong by
    up to ``eps`` radians (the adversary picks; ``eps = 0``: deterministic).

    - ``target=None`` (sensorless): also states ``oriented`` (the goal) and ``wrong`` (a dead end)
      and actions ``stop@<j>``, declaring the part at orientation ``j``: from ``j`` to
      ``oriented``, from every other state to ``wrong``; the sensor gives one reading everywhere.
      K0 is every orientation, so the guaranteed planner's bound is the number of squeezes after
      the first plus one stop, Goldberg's plan length when ``eps = 0``.
    - ``target=j`` (a pose check): the goal is orientation ``j``, recognised by the sensor (goal
      recognition); K0 is every other orientation.
    """
    T = squeeze.period
    n = squeeze.n_steps
    if not (math.isfinite(eps) and 0 <= eps < T / 2):
        raise ModelValidationError(f"eps={eps!r}; expected a jaw error in [0, T/2)")
    vals = np.mod(squeeze.values, T)
    deltas = squeeze_actions(squeeze, eps=eps)
    na = len(deltas)
    sets = _outcome_sets(squeeze, deltas, eps)
    S: list[int] = []
    A: list[int] = []
    C: list[int] = []
    Nx: list[int] = []
    for j in range(n):
        if target is not None and j == target:
            continue
        for a in range(na):
            outs = sets[j][a]
            S.extend([j] * len(outs))
            A.extend([a] * len(outs))
            C.extend(range(len(outs)))
            Nx.extend(outs.tolist())
    names = [f"theta={math.degrees(v):.6f}" for v in vals]
    anames = [f"squeeze+{math.degrees(x):.6f}" for x in deltas]
    if target is None:
        goal_id, wrong_id = n, n + 1
        for j in range(n):
            for k in range(n):
                S.append(j)
                A.append(na + k)
                C.append(0)
                Nx.append(goal_id if j == k else wrong_id)
        names += ["oriented", "wrong"]
        anames += [f"stop@{j}" for j in range(n)]
    ns = len(names)
    model = from_coo(ns, len(anames), np.array(S), np.array(A), np.array(C), np.array(Nx),
                     np.ones(len(S)), state_names=names, action_names=anames)
    goal = np.zeros(ns, dtype=bool)
    start = np.zeros(ns, dtype=bool)
    start[:n] = True
    if target is None:
        goal[n] = True
        sensor: Sensor | None = Sensor("sets", ("nothing",), np.arange(ns + 1),
                                       np.arange(ns + 1), np.zeros(ns, np.int64), np.ones(ns))
    else:
        if not 0 <= int(target) < n:
            raise ModelValidationError(f"target={target!r}; expected an orientation 0..{n - 1}")
        goal[int(target)] = True
        start[int(target)] = False
        sensor = None
    tag = f", eps={math.degrees(eps):g}deg" if eps else ""
    return Task(f"squeeze[{squeeze.part.name}{tag}]", model, goal, start, sensor)


def _group_sensor(n: int, groups: Sequence[Sequence[int]], names: Sequence[str]) -> Sensor:
    """Set-valued sensor: state ``s`` can read any group containing it (the adversary picks)."""
    member: list[list[int]] = [[] for _ in range(n)]
    for g, grp in enumerate(groups):
        for s in grp:
            member[int(s)].append(g)
    if any(not m for m in member):
        bad = [s for s in range(n) if not member[s]]
        raise ModelValidationError(f"set-valued sensor: states {bad} are in no reading set; "
                                   "expected every state in at least one")
    cnt = np.array([len(m) for m in member])
    state_ptr = np.concatenate([[0], np.cumsum(cnt)])
    rows = sum(cnt)
    return Sensor("sets", tuple(names), state_ptr, np.arange(rows + 1),
                  np.concatenate([np.array(m) for m in member]), np.ones(rows))


def shake_task(model: ShakeModel, target: int, *, sensor: str = "none",
               groups: Sequence[Sequence[int]] | None = None) -> Task:
    """The shaking and tapping problem of a part as a jostle task (thesis ch. 1 opening, §1.4.11).

    Parameters
    ----------
    model : ShakeModel
        The part's stable poses, resting distribution and tap model.
    target : int
        The pose wanted (the goal).
    sensor : {"none", "camera", "sets"}
        ``"none"``: goal recognition only (the loop stops when the target is seen);
        ``"camera"``: the pose is read exactly; ``"sets"``: a set-valued reading, one of
        ``groups`` containing the pose (the adversary picks among them).
    groups : sequence of sequence of int, optional
        Reading sets for ``sensor="sets"``; default: poses of equal resting height (within 1e-9
        relative) share a reading, as an overhead camera measuring only the height would give.

    Returns
    -------
    Task
        States ``pose<i>``; actions ``shake`` (the resting distribution from every pose), ``tap``
        and ``vibrate`` (tip to a neighbour with the tap and vibration models' probabilities,
        :class:`~.model.ShakeModel`); the target is the goal and K0 is every other pose.
    """
    from jostle._validate import check_choice

    check_choice("sensor", sensor, SENSORS)
    n = model.n_poses
    if not (isinstance(target, int | np.integer) and 0 <= int(target) < n):
        raise ModelValidationError(f"target pose {target!r}; expected an integer in 0..{n - 1}")
    if n < 2:
        raise ModelValidationError(f"part {model.name!r} has one stable pose; nothing to shake for")
    mats = (model.shake_matrix(), model.tap_matrix(), model.vibrate_matrix())
    s_, a_, t_, p_ = [], [], [], []
    for s in range(n):
        if s == target:
            continue
        for a, M in enumerate(mats):
            nz = np.flatnonzero(M[s] > 0)
            s_.append(np.full(len(nz), s))
            a_.append(np.full(len(nz), a, np.int64))
            t_.append(nz)
            p_.append(M[s, nz])
    names = [f"pose{i}" for i in range(n)]
    sm = from_coo(n, 3, np.concatenate(s_), np.concatenate(a_),
                  np.zeros(sum(map(len, s_)), np.int64), np.concatenate(t_), np.concatenate(p_),
                  state_names=names, action_names=["shake", "tap", "vibrate"], atol=1e-9)
    goal = np.zeros(n, dtype=bool)
    goal[int(target)] = True
    start = ~goal
    if sensor == "none":
        sens = None
    elif sensor == "camera":
        sens = Sensor.perfect(tuple(names))
    else:
        if groups is None:
            h = np.array(model.heights)
            keys: dict[int, list[int]] = {}
            scale = float(np.abs(h).max())
            for i, hi in enumerate(h):
                keys.setdefault(round(hi / (1e-9 * scale)), []).append(i)
            groups = list(keys.values())
        gnames = ["{" + ",".join(names[i] for i in g) + "}" for g in groups]
        sens = _group_sensor(n, groups, gnames)
    return Task(f"shake[{model.name}]->pose{int(target)}", sm, goal, start, sens)
