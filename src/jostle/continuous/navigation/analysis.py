"""The bridge: a navigation strategy on a world discretised into cells, as a jostle :class:`Task`.

The discretised task's states are the free *sub-cells* (``sub`` per raster cell side) and its one
action is "step"; a sub-cell's outcome distribution is that of one step of the strategy from the
sub-cell's centre (where the step ends, mapped to its sub-cell; a blocked step stays).  The
continuous robot starts anywhere in a cell, the discretised one at its centre: that is the
discretisation error, which shrinks as ``sub`` grows (the report shows it against the continuous
Monte Carlo of :mod:`jostle.continuous.navigation.sim`).

The strategies' direction laws, integrated over the direction (ours, exact where stated):

- ``gradient`` / ``navfn``: deterministic lattice moves (exact).
- ``noise``: the direction of ``-∇U + eta·N(0, I)`` follows the projected normal law; its density
  at an angle δ from ``-∇U`` is ``(e^{-s²/2} + a √(2π) e^{-(s sin δ)²/2} Φ(a)) / (2π)`` with
  ``s = |∇U|/eta`` and ``a = s cos δ``; integrated by the midpoint rule on ``n_angles`` directions
  (renormalised), fine enough that a bin is a quarter of the law's angular spread.
- ``rpp``: states (sub-cell, steps of walk left); walk steps in uniformly random directions.
- ``feedback``: readings by the separable Gaussian cell probabilities; guided steps with the
  control error by 9-node Gauss-Hermite; random steps on ``n_angles`` directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

from jostle._validate import check_int
from jostle.continuous.navigation.model import NavParams
from jostle.errors import ParameterError, StateLimitError
from jostle.model.builders import from_coo
from jostle.model.task import Task

__all__ = ["MAX_TASK_ENTRIES", "NavTask", "navigation_task", "projected_normal_density"]

#: Largest number of aggregated transitions a discretised task may hold (about 1.2 GB built).
MAX_TASK_ENTRIES: int = 50_000_000

_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(9)
_GH_W = _GH_W / math.sqrt(2 * math.pi)


def projected_normal_density(delta: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Density of the angle of ``u + N(0, I)/s`` (``|u| = 1``) at offset ``delta`` from ``u``.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.linspace(-np.pi, np.pi, 20001)[:-1]
    >>> round(float(projected_normal_density(x, np.array(2.0)).sum() * 2 * np.pi / 20000), 9)
    1.0
    """
    a = s * np.cos(delta)
    return (np.exp(-0.5 * s * s) + a * math.sqrt(2 * math.pi) * np.exp(-0.5 * (s * np.sin(delta)) ** 2)
            * special.ndtr(a)) / (2 * math.pi)


@dataclass(frozen=True, eq=False)
class NavTask:
    """A discretised navigation task and how its states map back to the plane."""

    task: Task
    sub: int
    centers: np.ndarray        # (n_states, 2) sub-cell centres (row, col) in cell units
    phase: np.ndarray          # walk steps left (rpp), 0 otherwise
    start_state: int


class _Builder:
    def __init__(self, params: NavParams, sub: int) -> None:
        self.p = params
        self.k = sub
        world = params.world
        h, w = world.shape
        fs = np.repeat(np.repeat(world.free, sub, axis=0), sub, axis=1)
        self.fs = fs
        self.H, self.W = h * sub, w * sub
        self.ids = np.full(fs.shape, -1, dtype=np.int64)
        self.ids[fs] = np.arange(int(fs.sum()))
        a, b = np.nonzero(fs)
        self.centers = np.stack([(a + 0.5) / sub, (b + 0.5) / sub], axis=1)
        self.n = a.size

    def locate(self, er: np.ndarray, ec: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        """Sub-cell state of end points, or ``fallback`` where blocked (outside or occupied)."""
        a = np.floor(er * self.k).astype(np.int64)
        b = np.floor(ec * self.k).astype(np.int64)
        inside = (a >= 0) & (a < self.H) & (b >= 0) & (b < self.W)
        sid = self.ids[np.clip(a, 0, self.H - 1), np.clip(b, 0, self.W - 1)]
        return np.where(inside & (sid >= 0), sid, fallback)

    def raster(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.centers[states]
        return np.floor(c[:, 0]).astype(np.int64), np.floor(c[:, 1]).astype(np.int64)

    def lattice(self, table: np.ndarray, states: np.ndarray) -> np.ndarray:
        w = self.p.world.shape[1]
        i, j = self.raster(states)
        nxt = table[i * w + j]
        return self.locate(nxt // w + 0.5, nxt % w + 0.5, states)


def _aggregate(src: np.ndarray, dst: np.ndarray, prob: np.ndarray, n_next: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    key = src.astype(np.int64) * n_next + dst
    uk, inv = np.unique(key, return_inverse=True)
    return uk // n_next, uk % n_next, np.bincount(inv, weights=prob)


def _chunks(n: int, per_state: int) -> list[slice]:
    size = max(1, 4_000_000 // max(per_state, 1))
    return [slice(i, min(n, i + size)) for i in range(0, n, size)]


def navigation_task(params: NavParams, *, sub: int = 1, n_angles: int | None = None) -> NavTask:
    """Discretise ``params`` (world + strategy) into a jostle task with ``sub`` sub-cells per cell side.

    Raises
    ------
    StateLimitError
        When the task would exceed :data:`MAX_TASK_ENTRIES` transitions.
    """
    k = check_int("sub", sub, minimum=1, maximum=16)
    b = _Builder(params, k)
    s = params.strategy
    n = b.n
    L = params.walk if s == "rpp" else 1
    if n * L > 20_000_000:
        raise StateLimitError(f"navigation task: {n * L} states exceed the limit 20000000 "
                              f"(about {n * L * 200 / 1e9:.1f} GB); use a smaller world, sub or walk")
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    every = np.arange(n)
    if s in ("gradient", "navfn"):
        table = params.fields.potential_next if s == "gradient" else params.fields.navigation_next
        parts.append((every, b.lattice(table, every), np.ones(n)))
    elif s == "noise":
        world = params.world
        m = params.fields.potential_dir
        slope = np.hypot(m[0], m[1])
        smax = float(slope[world.free].max()) / max(params.eta, 1e-300)
        na = n_angles or int(min(2048, max(64, 2 ** math.ceil(math.log2(max(8 * math.pi * smax, 1.0))))))
        na = check_int("n_angles", na, minimum=8, maximum=65536)
        ang = 2 * math.pi * (np.arange(na) + 0.5) / na
        for sl in _chunks(n, na):
            st = every[sl]
            i, j = b.raster(st)
            mr, mc = m[0, i, j], m[1, i, j]
            base = np.arctan2(mr, mc)
            if params.eta == 0.0:
                nz = np.hypot(mr, mc) > 0
                er = b.centers[st, 0] + params.step * np.where(nz, mr / np.where(nz, np.hypot(mr, mc), 1), 0)
                ec = b.centers[st, 1] + params.step * np.where(nz, mc / np.where(nz, np.hypot(mr, mc), 1), 0)
                parts.append((st, b.locate(er, ec, st), np.ones(st.size)))
                continue
            sc = np.hypot(mr, mc) / params.eta
            wts = projected_normal_density(ang[None, :] - base[:, None], sc[:, None])
            wts /= wts.sum(axis=1, keepdims=True)
            er = b.centers[st, 0][:, None] + params.step * np.sin(ang)[None, :]
            ec = b.centers[st, 1][:, None] + params.step * np.cos(ang)[None, :]
            dst = b.locate(er, ec, np.broadcast_to(st[:, None], er.shape))
            parts.append(_aggregate(np.broadcast_to(st[:, None], er.shape).ravel(), dst.ravel(),
                                    wts.ravel(), n))
    elif s == "rpp":
        na = n_angles or 64
        ang = 2 * math.pi * (np.arange(na) + 0.5) / na
        # walk steps from every sub-cell, shared by all phases
        er = b.centers[:, 0][:, None] + params.step * np.sin(ang)[None, :]
        ec = b.centers[:, 1][:, None] + params.step * np.cos(ang)[None, :]
        wsrc, wdst, wp = _aggregate(np.repeat(every, na), b.locate(er, ec, every[:, None]).ravel(),
                                    np.full(n * na, 1.0 / na), n)
        desc = b.lattice(params.fields.potential_next, every)
        at_min = desc == every
        # phase 0 (descend): a move, or at a local minimum the first walk step (-> phase L-1)
        parts.append((every[~at_min], desc[~at_min], np.ones(int((~at_min).sum()))))
        sel = at_min[wsrc]
        parts.append((wsrc[sel], wdst[sel] + n * (L - 1), wp[sel]))
        for ph in range(1, L):  # walking with ph steps left -> ph - 1
            parts.append((wsrc + n * ph, wdst + n * (ph - 1), wp))
    else:  # feedback
        parts += _feedback(params, b, n_angles or 64)
    src = np.concatenate([q[0] for q in parts])
    dst = np.concatenate([q[1] for q in parts])
    prob = np.concatenate([q[2] for q in parts])
    if src.size > MAX_TASK_ENTRIES:
        raise StateLimitError(f"navigation task: {src.size} transitions exceed {MAX_TASK_ENTRIES}")
    n_states = n * L
    goal_sub = params.world.goal[np.floor(b.centers[:, 0]).astype(np.int64),
                                 np.floor(b.centers[:, 1]).astype(np.int64)]
    goal = np.tile(goal_sub, L)
    keep = ~goal[src]  # goal states absorb (the implicit stay)
    src, dst, prob = _aggregate(src[keep], dst[keep], prob[keep], n_states)
    names = tuple(f"c{i}" for i in range(n_states))
    model = from_coo(n_states, 1, src, np.zeros_like(src), np.zeros_like(src), dst, prob, atol=1e-9,
                     state_names=names, action_names=("step",))
    start = np.zeros(n_states, dtype=bool)
    r0, c0 = params.world.start
    sid = int(b.locate(np.array([r0]), np.array([c0]), np.array([-1]))[0])
    if sid < 0:
        raise ParameterError("navigation task: the start point is not in a free sub-cell")
    start[sid] = True
    task = Task(name=f"{params.world.name}/{s}", model=model, goal=goal, start=start)
    return NavTask(task=task, sub=k, centers=np.tile(b.centers, (L, 1)),
                   phase=np.repeat(np.arange(L), n), start_state=sid)


def _feedback(params: NavParams, b: _Builder, na: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    world = params.world
    h, w = world.shape
    sig = params.sigma_sense
    R = math.ceil(4 * sig) + 1 if sig > 0 else 0
    offs = np.arange(-R, R + 1)
    ang = 2 * math.pi * (np.arange(na) + 0.5) / na
    gh_x, gh_w = (_GH_X, _GH_W) if params.sigma_ctrl > 0 else (np.zeros(1), np.ones(1))
    out = []
    every = np.arange(b.n)
    per = offs.size**2 * gh_x.size + na
    for sl in _chunks(b.n, per):
        st = every[sl]
        pr, pc = b.centers[st, 0], b.centers[st, 1]
        i0, j0 = np.floor(pr).astype(np.int64), np.floor(pc).astype(np.int64)
        ri = i0[:, None] + offs[None, :]
        ci = j0[:, None] + offs[None, :]
        if sig > 0:
            prow = special.ndtr((ri + 1 - pr[:, None]) / sig) - special.ndtr((ri - pr[:, None]) / sig)
            pcol = special.ndtr((ci + 1 - pc[:, None]) / sig) - special.ndtr((ci - pc[:, None]) / sig)
        else:
            prow = (offs == 0)[None, :].astype(np.float64).repeat(st.size, 0)
            pcol = prow.copy()
        wr = prow[:, :, None] * pcol[:, None, :]                      # (m, O, O)
        rin = (ri >= 0) & (ri < h)
        cin = (ci >= 0) & (ci < w)
        inside = rin[:, :, None] & cin[:, None, :]
        rr = np.clip(ri, 0, h - 1)[:, :, None]
        cc = np.clip(ci, 0, w - 1)[:, None, :]
        g = inside & params.guaranteed[rr, cc]
        guided_w = np.where(g, wr, 0.0)
        random_w = 1.0 - guided_w.sum(axis=(1, 2))
        tr = params.theta[0][rr, cc]
        tc = params.theta[1][rr, cc]
        for x, wx in zip(gh_x, gh_w):
            a = params.sigma_ctrl * x
            dr = tr * math.cos(a) - tc * math.sin(a)
            dc = tr * math.sin(a) + tc * math.cos(a)
            er = pr[:, None, None] + params.step * dr
            ec = pc[:, None, None] + params.step * dc
            srcs = np.broadcast_to(st[:, None, None], er.shape)
            dst = b.locate(er, ec, srcs)
            m_ = guided_w > 0
            out.append(_aggregate(srcs[m_], dst[m_], (guided_w * wx)[m_], b.n))
        er = pr[:, None] + params.step * np.sin(ang)[None, :]
        ec = pc[:, None] + params.step * np.cos(ang)[None, :]
        srcs = np.broadcast_to(st[:, None], er.shape)
        dst = b.locate(er, ec, srcs)
        out.append(_aggregate(srcs.ravel(), dst.ravel(),
                              np.broadcast_to((random_w / na)[:, None], er.shape).ravel(), b.n))
    return out
