"""Tray tilting (after Erdmann & Mason 1988): a part in a rectangular tray slides to a wall or corner.

Our discrete model (the mechanics are quasi-static and frictionless along the walls; the choices
are ours where the 1988 paper uses friction and a finer analysis):

- walls ``E, N, W, S`` have outward normals 0°, 90°, 180°, 270°; corners ``NE, NW, SW, SE``;
- a part pressed against wall ``w`` rotates quasi-statically to a stable edge on it, exactly as
  on a floor whose down direction is ``w``: from world orientation ``ψ`` to
  ``rot(w, ψ) = w - φ_k`` with ``k`` the resting pose of the down direction ``w - ψ`` in the part
  frame (:mod:`.resting`);
- states are ``(contact, ψ)`` after the first tilt, plus ``free`` (anywhere, any orientation,
  the start); actions tilt the tray towards one of the eight compass directions;
- an **axis tilt** towards wall ``w`` leaves the part on ``w`` (perhaps also touching another
  wall: "on ``w``" is all the state says) at ``rot(w, ψ)``;
- a **diagonal tilt** towards corner ``(w1, w2)`` leaves the part in that corner: a part already
  in it stays; one touching ``w1`` (or ``w2``) slides along it, at ``rot(w1, ψ)``; any other hits
  ``w1`` or ``w2`` first depending on where it is, which we do not track: the adversary picks
  (the ambiguous boundary of the issue), and each gives ``rot(w, ψ)``; in the corner the part
  then turns down the corner potential ``r(a1 - ψ) + r(a2 - ψ)`` to a local minimum
  (:meth:`TiltModel.settle_corner`);
- every settling is ambiguous within ``±slop_deg`` (default 2°, ours): impacts and noise push a
  part out of a marginal equilibrium, so the adversary may pick the settling of any orientation
  that close;
- from ``free`` every stable edge on the wall(s) reached is possible (the adversary picks).

:func:`tilt_task` builds the sensorless collapsing problem (goal: the part in one known state;
``stop@`` actions as in :func:`~.analysis.squeeze_task`) or, with a target, the pose-check task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from jostle.continuous.parts.resting import RestingDistribution
from jostle.errors import ModelValidationError
from jostle.model.builders import from_coo
from jostle.model.task import Sensor, Task

__all__ = ["CONTACTS", "TILTS", "TiltModel", "tilt_check_pymunk", "tilt_task"]

_WALL = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}
#: Contacts: the four walls, then the four corners.
CONTACTS = ("E", "N", "W", "S", "NE", "NW", "SW", "SE")
#: Tilt directions (the downhill compass direction).
TILTS = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")


def _walls(contact: str) -> tuple[str, ...]:
    return tuple(contact) if len(contact) == 2 else (contact,)


@dataclass(frozen=True, eq=False)
class TiltModel:
    """The tilting mechanics of a part: its resting distribution and the orientations it can take.

    Attributes
    ----------
    dist : RestingDistribution
    orientations : ndarray
        The world orientations ``w - φ_k`` (degrees in [0, period), merged within 1e-6), sorted.
    period : float
        ``360 / symmetry`` degrees: orientations a rotational symmetry of the part maps onto each
        other are one (no tilt can tell them apart).
    slop_deg : float
        Ambiguity of every settling (ours): the part may end where it would from any orientation
        within ``±slop_deg`` of its own (the adversary picks), so marginal equilibria (a basin
        a degree wide) and basin ends are non-deterministic, as impacts and noise make them.
    """

    dist: RestingDistribution
    orientations: np.ndarray
    period: float = 360.0
    slop_deg: float = 2.0

    @classmethod
    def of(cls, dist: RestingDistribution, *, slop_deg: float = 2.0) -> TiltModel:
        """All orientations a part can have against some wall, up to its symmetry."""
        period = 360.0 / dist.part.symmetry
        downs = np.array([p.down_angle_deg for p in dist.poses])
        psi = np.mod(np.array(list(_WALL.values()))[:, None] - downs[None, :], 360.0).ravel()
        psi = np.sort(np.mod(psi, period))
        keep = np.ones(len(psi), dtype=bool)
        keep[1:] = np.diff(psi) > 1e-6
        if len(psi) > 1 and psi[-1] - psi[0] > period - 1e-6:
            keep[-1] = False
        out = psi[keep]
        out.setflags(write=False)
        if not (math.isfinite(slop_deg) and 0 <= slop_deg < 45):
            raise ModelValidationError(f"slop_deg={slop_deg!r}; expected an angle in [0, 45)")
        return cls(dist, out, period, float(slop_deg))

    def index(self, psi: float) -> int:
        """Index of the orientation ``psi`` (degrees, taken modulo the period)."""
        P = self.period
        d = np.abs(np.mod(self.orientations - psi + P / 2, P) - P / 2)
        k = int(np.argmin(d))
        if d[k] > 1e-5:
            raise ModelValidationError(f"orientation {psi:.6g} deg is not a tilting orientation")
        return k

    def rot(self, wall: str, psi: float) -> float:
        """World orientation (degrees) after the part settles against ``wall`` from ``psi``."""
        w = _WALL[wall]
        k = int(self.dist.pose_of(np.radians([w - psi]))[0])
        return float(np.mod(w - self.dist.poses[k].down_angle_deg, 360.0))

    def _slop(self, psi: float) -> tuple[float, ...]:
        s = self.slop_deg
        return (psi,) if s == 0 else (psi - s, psi, psi + s)

    def rot_set(self, wall: str, psi: float) -> set[float]:
        """Orientations the part may settle at on ``wall`` from ``psi`` (within the slop)."""
        return {self._canon(self.rot(wall, p)) for p in self._slop(psi)}

    def _canon(self, psi: float) -> float:
        P = self.period
        d = np.abs(np.mod(self.orientations - psi + P / 2, P) - P / 2)
        j = int(np.argmin(d))
        return float(self.orientations[j]) if d[j] < 0.05 else float(np.mod(psi, P))

    @cached_property
    def _corner_tables(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per corner: a 0.01° grid of orientations and the grid minimum descent reaches from each.

        In corner ``(w1, w2)`` under gravity towards it the potential is, up to a constant,
        ``U(ψ) = r(a1 - ψ) + r(a2 - ψ)`` (the centre of mass's distances to the two walls, each a
        value of the radius function); the part turns (frictionless walls) down ``U`` to a local
        minimum, where an edge is flush with one of the walls (``U`` is concave between kinks).
        """
        from jostle.continuous.parts.support import radius_function

        part = self.dist.part
        grid = np.arange(0.0, 360.0, 0.01)
        out = {}
        com = np.asarray(part.com)
        for c in ("NE", "NW", "SW", "SE"):
            a1, a2 = _WALL[c[0]], _WALL[c[1]]
            u = (radius_function(part.hull_vertices, com, np.radians(a1 - grid))
                 + radius_function(part.hull_vertices, com, np.radians(a2 - grid)))
            n = len(grid)
            idx = np.arange(n)
            nb = np.stack([(idx - 1) % n, idx, (idx + 1) % n])
            nxt = nb[np.argmin(u[nb], axis=0), idx]
            for _ in range(int(np.ceil(np.log2(n))) + 2):
                nxt = nxt[nxt]
            out[c] = (grid, grid[nxt])
        return out

    def settle_corner(self, corner: str, psi: float) -> float:
        """Orientation (degrees) the part turns to in ``corner`` from ``psi`` (snapped)."""
        grid, end = self._corner_tables[corner]
        k = int(np.round(np.mod(psi, 360.0) / 0.01)) % len(grid)
        got = float(end[k])
        P = self.period
        d = np.abs(np.mod(self.orientations - got + P / 2, P) - P / 2)
        j = int(np.argmin(d))
        return float(self.orientations[j]) if d[j] < 0.05 else float(np.mod(got, P))

    def outcomes(self, contact: str | None, psi: float | None, tilt: str) -> list[tuple[str, float]]:
        """The (contact, orientation) outcomes of a tilt; ``contact=None`` is the free start."""
        if len(tilt) == 1:
            if contact is None or psi is None:
                return sorted({(tilt, self._canon(_WALL[tilt] - p.down_angle_deg))
                               for p in self.dist.poses})
            return sorted((tilt, p) for p in self.rot_set(tilt, psi))
        w1, w2 = tilt[0], tilt[1]
        if contact is None or psi is None:
            arrive = {self._canon(_WALL[w] - p.down_angle_deg) for w in (w1, w2)
                      for p in self.dist.poses}
        elif contact == tilt:
            arrive = {psi}
        else:
            touching = [w for w in (w1, w2) if w in _walls(contact)]
            arrive = set().union(*(self.rot_set(w, psi) for w in (touching or [w1, w2])))
        return sorted({(tilt, self.settle_corner(tilt, b)) for a in arrive
                       for b in self._slop(a)})

    def state_names(self) -> list[str]:
        """``<contact>@<ψ>`` for every contact and orientation."""
        return [f"{c}@{p:.4f}" for c in CONTACTS for p in self.orientations]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"part": self.dist.part.name, "orientations_deg": self.orientations.tolist(),
                "contacts": list(CONTACTS), "tilts": list(TILTS)}


def tilt_task(model: TiltModel, *, target: str | None = None) -> Task:
    """Tray tilting as a jostle task.

    Parameters
    ----------
    model : TiltModel
    target : str, optional
        A state name ``<contact>@<ψ>``.  Without it the task is sensorless: actions ``stop@<s>``
        declare the part to be in state ``s`` (to ``oriented`` if so, else to ``wrong``), so the
        guaranteed planner's bound is the number of tilts plus one.  With it, the goal is the
        target, recognised by a pose check (goal recognition).

    Returns
    -------
    Task
        States: ``free`` (the start), every ``<contact>@<ψ>``, and for the sensorless form
        ``oriented`` and ``wrong``.
    """
    names = ["free", *model.state_names()]
    n_or = len(model.orientations)
    sid = {nm: k for k, nm in enumerate(names)}

    def state_of(c: str, p: float) -> int:
        return 1 + CONTACTS.index(c) * n_or + model.index(p)

    S: list[int] = []
    A: list[int] = []
    C: list[int] = []
    N: list[int] = []
    tgt = None
    if target is not None:
        if target not in sid or target == "free":
            raise ModelValidationError(f"target={target!r}; expected a state like "
                                       f"{names[1]!r}")
        tgt = sid[target]
    for s in range(len(names)):
        if tgt is not None and s == tgt:
            continue
        if s == 0:
            contact, psi = None, None
        else:
            contact = CONTACTS[(s - 1) // n_or]
            psi = float(model.orientations[(s - 1) % n_or])
        for a, tilt in enumerate(TILTS):
            outs = sorted({state_of(c, p) for c, p in model.outcomes(contact, psi, tilt)})
            for ci, t in enumerate(outs):
                S.append(s)
                A.append(a)
                C.append(ci)
                N.append(t)
    anames = [f"tilt-{t}" for t in TILTS]
    n = len(names)
    if tgt is None:
        goal_id, wrong_id = n, n + 1
        for s in range(1, n):
            for k in range(1, n):
                S.append(s)
                A.append(len(TILTS) + k - 1)
                C.append(0)
                N.append(goal_id if s == k else wrong_id)
        anames += [f"stop@{names[k]}" for k in range(1, n)]
        names += ["oriented", "wrong"]
    ns = len(names)
    m = from_coo(ns, len(anames), np.array(S), np.array(A), np.array(C), np.array(N),
                 np.ones(len(S)), state_names=names, action_names=anames)
    goal = np.zeros(ns, dtype=bool)
    start = np.zeros(ns, dtype=bool)
    start[0] = True
    if tgt is None:
        goal[n] = True
        sensor: Sensor | None = Sensor("sets", ("nothing",), np.arange(ns + 1),
                                       np.arange(ns + 1), np.zeros(ns, np.int64), np.ones(ns))
    else:
        goal[tgt] = True
        sensor = None
    return Task(f"tilt[{model.dist.part.name}]", m, goal, start, sensor)





def _place(model: TiltModel, contact: str | None, psi: float, tray: tuple[float, float],
           rng: np.random.Generator) -> tuple[float, float]:
    """A centre-of-mass position in the tray for a part at ``psi`` touching ``contact``'s walls."""
    part = model.dist.part
    v = part.rotated(math.radians(psi))
    W, H = tray
    lo, hi = v.min(axis=0), v.max(axis=0)
    xmin, xmax = -lo[0], W - hi[0]
    ymin, ymax = -lo[1], H - hi[1]
    if xmin > xmax or ymin > ymax:
        raise ModelValidationError(f"part {part.name!r} does not fit the {W:g} x {H:g} tray at "
                                   f"{psi:.4g} deg")
    x = rng.uniform(xmin, xmax)
    y = rng.uniform(ymin, ymax)
    walls = _walls(contact) if contact is not None else ()
    gap = 1e-4 * part.size
    for w in walls:
        if w == "E":
            x = xmax - gap
        elif w == "W":
            x = xmin + gap
        elif w == "N":
            y = ymax - gap
        else:
            y = ymin + gap
    return x, y


def tilt_check_pymunk(model: TiltModel, tray: tuple[float, float], *, n_trials: int = 200,
                      tilt_deg: float = 15.0, wall_friction: float = 0.0, damping: float = 1e-3,
                      rng: Any = None) -> dict[str, Any]:
    """Check the tilting transition model against pymunk (top view of the tray, extra ``physics``).

    Each trial picks a random state (``free`` with a random orientation, or a model state placed
    against its walls at a random position) and a random tilt, simulates the part sliding under the
    in-plane gravity ``g sin(tilt_deg)`` along the tilt direction (frictionless floor, walls with
    ``wall_friction``, no restitution) until it sleeps, and reads the final contact (walls within
    1% of the part's size) and orientation (mod the period).  A trial agrees when that outcome is
    one the model allows.  ``damping`` (pymunk's fraction of velocity kept per second) makes the
    motion overdamped, i.e. quasi-static as the model assumes; with ``damping=1`` the part arrives
    at walls with speed and the impacts turn it (the model's assumption fails).

    Returns
    -------
    dict
        ``agree`` of ``n_checked`` settled trials (``n_trials`` = checked + unsettled; start
        states flush with neither of their walls are not drawn), ``unsettled`` and the first
        few disagreements.
    """
    from jostle._optional import require
    from jostle._rng import as_generator

    pymunk = require("pymunk")
    gen = as_generator(rng)
    part = model.dist.part
    W, H = float(tray[0]), float(tray[1])
    rel = part.hull_vertices - part.com
    from jostle.continuous.parts.physics import polygon_moment

    mass = part.area
    moment = polygon_moment(part.vertices, np.asarray(part.com))
    n_or = len(model.orientations)
    agree = unsettled = checked = 0
    bad: list[dict[str, Any]] = []
    while checked + unsettled < n_trials:
        s = int(gen.integers(0, 1 + len(CONTACTS) * n_or))
        if s == 0:
            contact, psi = None, float(gen.uniform(0, 360))
        else:
            contact = CONTACTS[(s - 1) // n_or]
            psi = float(model.orientations[(s - 1) % n_or])
            if len(contact) == 2 and abs(model.rot(contact[0], psi) - psi) % model.period > 1e-6 \
                    and abs(model.rot(contact[1], psi) - psi) % model.period > 1e-6:
                continue  # not a reachable corner configuration (flush with neither wall)
            if len(contact) == 1 and abs(model.rot(contact, psi) - psi) % model.period > 1e-6:
                continue  # wall states are flush with their wall
        tilt = TILTS[int(gen.integers(0, len(TILTS)))]
        x, y = _place(model, contact, psi, (W, H), gen)
        space = pymunk.Space()
        b = math.radians({"E": 0, "NE": 45, "N": 90, "NW": 135, "W": 180, "SW": 225, "S": 270,
                          "SE": 315}[tilt])
        g = 9.81 * math.sin(math.radians(tilt_deg)) * part.size
        space.gravity = (g * math.cos(b), g * math.sin(b))
        space.sleep_time_threshold = 0.3
        space.idle_speed_threshold = 1e-3 * part.size
        space.damping = damping
        for a_, b_ in (((0, 0), (W, 0)), ((W, 0), (W, H)), ((W, H), (0, H)), ((0, H), (0, 0))):
            seg = pymunk.Segment(space.static_body, a_, b_, 0.0)
            seg.friction = wall_friction
            seg.elasticity = 0.0
            space.add(seg)
        body = pymunk.Body(mass, moment)
        body.position = (x, y)
        body.angle = math.radians(psi)
        shape = pymunk.Poly(body, [tuple(p) for p in rel])
        shape.friction = wall_friction
        shape.elasticity = 0.0
        space.add(body, shape)
        for i in range(20000):
            space.step(1 / 240)
            if i % 40 == 39 and body.is_sleeping:
                break
        if not body.is_sleeping:
            unsettled += 1
            continue
        checked += 1
        ang = math.degrees(body.angle) % model.period
        v = part.rotated(body.angle) + np.array([body.position.x, body.position.y])
        tol = 0.01 * part.size
        touch = {"E": v[:, 0].max() > W - tol, "W": v[:, 0].min() < tol,
                 "N": v[:, 1].max() > H - tol, "S": v[:, 1].min() < tol}
        got_walls = "".join(w for w in ("N", "S") if touch[w]) + "".join(
            w for w in ("E", "W") if touch[w])
        allowed = model.outcomes(contact, psi if contact is not None else None, tilt)
        ok = False
        for c, p in allowed:
            dp = abs((p - ang + model.period / 2) % model.period - model.period / 2)
            if dp < 1.0 and (got_walls == c or (len(c) == 1 and c in got_walls)):
                ok = True
        agree += int(ok)
        if not ok and len(bad) < 5:
            bad.append({"from": f"{contact or 'free'}@{psi:.2f}", "tilt": tilt,
                        "got": f"{got_walls}@{ang:.2f}",
                        "allowed": [f"{c}@{p:.2f}" for c, p in allowed][:6]})
    return {"agree": agree, "n_checked": checked, "unsettled": unsettled, "disagreements": bad,
            "damping": damping, "tilt_deg": tilt_deg, "wall_friction": wall_friction}
