"""Closed forms, parameter curves and the bridge: each loop as a jostle :class:`~jostle.model.Task`.

The bridge turns a loop into the discrete task the thesis has in mind (a state before success, the
goal recognised on success) with the per-attempt probabilities the mechanics give, so the certified
engine, the planners and the discrete simulator apply unchanged.  For the memoryless loops (drawer,
tap, key) the task is a single geometric loop and the engine's expected attempts are ``1/p`` by
construction: a check of the code, not a finding.  The findings are the probabilities themselves
(from the contact mechanics) and, for the needle, whose success depends on where the last miss left
the thread, the expected attempts of the offset chain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle._validate import check_int, check_real
from jostle.continuous.loops.model import Drawer, Needle, Tap, _bounded_min
from jostle.errors import ParameterError
from jostle.model.builders import from_coo
from jostle.model.task import Task

__all__ = ["AmplitudeCurve", "drawer_curve", "loop_task", "needle_task", "tap_curve"]


def loop_task(name: str, p: float, *, action: str = "attempt") -> Task:
    """A two-state loop: from ``trying``, ``action`` reaches ``done`` with probability ``p``.

    Examples
    --------
    >>> t = loop_task("drawer", 0.25)
    >>> t.state_names, t.action_names
    (('trying', 'done'), ('attempt',))
    """
    q = check_real("p", p, nonneg=True)
    if q > 1.0:
        raise ParameterError(f"p={p!r}: expected a probability in [0, 1]")
    if q == 0.0:
        rows = ([0], [0], [0], [0], [1.0])
    elif q == 1.0:
        rows = ([0], [0], [0], [1], [1.0])
    else:
        rows = ([0, 0], [0, 0], [0, 0], [1, 0], [q, 1.0 - q])
    model = from_coo(2, 1, *rows, state_names=("trying", "done"), action_names=(action,))
    return Task(name=name, model=model, goal=np.array([False, True]), start=np.array([True, False]))


def needle_task(needle: Needle, *, n_cells: int = 201, span: float | None = None) -> Task:
    """The needle's offset chain on ``n_cells`` cells of ``[-span, span]`` plus the goal ``threaded``.

    Each cell's transitions are those of its centre (:meth:`Needle.kernel`); the outer cells take
    the tails.  The start is the cell holding ``needle.start``.  The discretisation error shrinks
    with the cell size (tested against the Monte Carlo of the continuous offsets).
    """
    n = check_int("n_cells", n_cells, minimum=3, maximum=20001)
    if span is None:
        span = max(abs(needle.start) * 1.5, 6.0 * needle.sigma_sense + needle.half, 1.0)
    sp_ = check_real("span", span, positive=True)
    edges = np.linspace(-sp_, sp_, n + 1)
    centers = 0.5 * (edges[:-1] + edges[1:])
    k, p = needle.kernel(centers, edges)
    src, dst = np.nonzero(k > 0)
    state = np.concatenate([src, np.nonzero(p > 0)[0]])
    nxt = np.concatenate([dst, np.full(int((p > 0).sum()), n)])
    prob = np.concatenate([k[src, dst], p[p > 0]])
    names = (*(f"x{i}" for i in range(n)), "threaded")
    model = from_coo(n + 1, 1, state, np.zeros_like(state), np.zeros_like(state), nxt, prob,
                     atol=1e-9, state_names=names, action_names=("attempt",))
    goal = np.zeros(n + 1, dtype=bool)
    goal[n] = True
    start = np.zeros(n + 1, dtype=bool)
    start[int(np.clip(np.searchsorted(edges, needle.start, side="right") - 1, 0, n - 1))] = True
    return Task(name="needle", model=model, goal=goal, start=start)


@dataclass(frozen=True, eq=False)
class AmplitudeCurve:
    """Per-attempt success probability against a randomization amplitude, with its optimum.

    ``helps`` is the range of amplitudes where randomizing beats the deterministic action
    (amplitude 0); ``stops_helping`` the smallest amplitude above the optimum at which the
    probability has fallen to half its best (the expected attempts doubled), ``None`` if it never
    does within the range scanned.
    """

    name: str
    amplitude: np.ndarray
    p: np.ndarray
    best_amplitude: float
    best_p: float
    p_deterministic: float
    helps: tuple[float, float] | None
    stops_helping: float | None

    @property
    def expected_attempts(self) -> np.ndarray:
        """``1/p`` (``inf`` where p = 0)."""
        with np.errstate(divide="ignore"):
            return np.where(self.p > 0, 1.0 / np.where(self.p > 0, self.p, 1.0), np.inf)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the curve itself as lists)."""
        def fin(x: float) -> Any:
            return x if math.isfinite(x) else "inf"

        return {"name": self.name, "amplitude": self.amplitude.tolist(), "p": self.p.tolist(),
                "best_amplitude": self.best_amplitude, "best_p": self.best_p,
                "best_expected_attempts": fin(1.0 / self.best_p) if self.best_p > 0 else "inf",
                "p_deterministic": self.p_deterministic,
                "helps": list(self.helps) if self.helps else None,
                "stops_helping": self.stops_helping}


def _curve(name: str, amps: np.ndarray, pf: Any, p0: float, refine: bool) -> AmplitudeCurve:
    ps = np.array([pf(float(a)) for a in amps])
    i = int(np.argmax(ps))
    best_a, best_p = float(amps[i]), float(ps[i])
    if refine and 0 < i < amps.size - 1:
        a = _bounded_min(lambda s: -pf(s), float(amps[i - 1]), float(amps[i + 1]))
        if pf(a) > best_p:
            best_a, best_p = a, float(pf(a))
    better = amps[ps > p0 + 1e-12]
    helps = (float(better.min()), float(better.max())) if better.size else None
    above = np.nonzero((amps > best_a) & (ps <= 0.5 * best_p))[0]
    stops = float(amps[above[0]]) if above.size and best_p > 0 else None
    ro = np.asarray(amps, dtype=np.float64).copy()
    ro.setflags(write=False)
    ps.setflags(write=False)
    return AmplitudeCurve(name=name, amplitude=ro, p=ps, best_amplitude=best_a, best_p=best_p,
                          p_deterministic=p0, helps=helps, stops_helping=stops)


def drawer_curve(drawer: Drawer, *, s_max: float | None = None, n: int = 121) -> AmplitudeCurve:
    """Success probability of the jiggled drawer as both amplitudes scale by ``s`` in [0, s_max].

    The amplitude reported is the scale ``s`` (``s = 1`` is the drawer as given).
    """
    m = check_int("n", n, minimum=3, maximum=100_000)
    lim = (88.9 - abs(drawer.push_angle)) / drawer.angle_amp if drawer.angle_amp > 0 else 10.0
    hi = min(lim, 6.0) if s_max is None else check_real("s_max", s_max, positive=True)
    if hi > lim:
        raise ParameterError(f"s_max={s_max!r}: the jiggled force must stay within 89 degrees of "
                             f"the axis; expected s_max <= {lim:.6g}")
    amps = np.linspace(0.0, hi, m)
    return _curve("drawer", amps, lambda s: drawer.scaled(s).p_attempt(), drawer.scaled(0.0).p_attempt(),
                  refine=True)


def tap_curve(tap: Tap, *, j_hi: float | None = None, n: int = 121) -> AmplitudeCurve:
    """Release probability of one tap against the largest impulse ``j_max`` in [0, j_hi]."""
    m = check_int("n", n, minimum=3, maximum=100_000)
    hi = 4.0 * max(tap.hold, tap.gap / tap.gain) if j_hi is None else check_real("j_hi", j_hi, positive=True)
    amps = np.linspace(0.0, hi, m)
    return _curve("tap", amps, lambda j: tap.scaled(j).p_attempt(), tap.scaled(0.0).p_attempt(),
                  refine=False)
