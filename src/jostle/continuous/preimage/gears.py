"""Meshing two spur gears by twirl-and-try, from the tooth geometry (thesis §1.2.3, figure 1.11).

The thesis twirls two gears to random orientations ``(α, β)``, brings them together, and tries
again when they do not mesh; the successful orientations form diagonal stripes whose exact shape
"depends on the exact geometry of the parts" (thesis-ch1.txt L1003-1016), and the loop takes
``1/p`` attempts.  Here nothing about the stripes is assumed:

1. the teeth are polygons (:class:`~jostle.continuous.preimage.gear_geometry.GearModel`: involute
   or trapezoidal teeth, module, pressure angle, addendum, dedendum, backlash);
2. an attempt from ``(α, β)`` succeeds when gear 2, translated from far away along the centre line,
   reaches the working centre distance without the outlines overlapping (a swept-region collision
   test, :func:`~jostle.continuous.preimage.gear_geometry.clearance`);
3. :func:`analyse_gears` computes the success region on a grid of one period cell
   ``[0, 2π/n1) × [0, 2π/n2)`` (each gear looks the same after one tooth pitch, so the region on the
   torus ``[0, 2π)²`` is this cell repeated ``n1 × n2`` times), and *observes* its area ``p``, its
   stripes (connected components, labelled on the torus and in the square) and their slope (the
   dominant Fourier mode);
4. :func:`simulate_twirl_loop` runs the loop on the Monte-Carlo engine: each attempt draws a uniform
   ``(α, β)`` and succeeds when it lands in the computed region.

What the meshing geometry implies, for comparison (not used by the computation): for involute
teeth the contact is conjugate, so while the contact stays on involute flanks (no interference, and
a contact ratio of at least 1) the gear-2 orientations that fit at the working distance, for any
``α``, form one interval of exactly ``b / r2`` per tooth pitch: the region is the band
``{n1 α + n2 β ∈ I (mod 2π)}`` of area ``p = b / (π m)``.  Such a band has ``gcd(n1, n2)``
components on the torus, crosses the square in ``n1 + n2`` stripes, and has slope ``−n1/n2``.
That ``p`` is the old idealised phase model's closed form ``1 − 2·tip`` read with the tooth width
``tip = s / (π m)`` in pitches (:func:`idealised_p`); it applies to straight-sided teeth only in the
rack limit (large tooth counts), and not to tapered non-involute teeth, whose ``p`` is smaller and
moves with the tooth counts.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §1.2.3, figure 1.11
   (thesis-ch1.txt L971-1038).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jostle._rng import RNGLike, as_generator, entropy_of
from jostle._validate import check_int, check_real
from jostle.continuous.preimage.gear_geometry import (
    DEFAULT_MAX_BYTES,
    PROFILES,
    GearModel,
    clearance,
)
from jostle.errors import ParameterError, StateLimitError

__all__ = [
    "PROFILES",
    "GearLoopResult",
    "GearModel",
    "GearResult",
    "TwirlParams",
    "analyse_gears",
    "conjugate_p",
    "idealised_p",
    "simulate_twirl_loop",
    "twirl_init",
    "twirl_step",
]

_MAX_NODES = 20_000_000
#: Default cells per axis of the period cell.
DEFAULT_GRID = 128


def idealised_p(model: GearModel) -> float:
    """The old idealised phase model's closed form ``1 − 2·tip``, with ``tip = s / (π m)``.

    ``s`` is the tooth thickness at the pitch circle, so this is ``b / (π m)``: the fraction of a
    pitch left free when a tooth of width ``tip`` pitches enters a space of width ``1 − tip``.
    """
    return 1.0 - 2.0 * model.thickness / model.circular_pitch


def conjugate_p(model: GearModel) -> float | None:
    """``b / (π m)`` where involute conjugate action implies it, else None.

    Applies to involute teeth without interference and with a contact ratio of at least 1: then
    the fitting orientations of gear 2 are one interval of ``b / r2`` per pitch for every ``α``.
    """
    if model.profile != "involute" or not model.interference_free() or model.contact_ratio() < 1:
        return None
    return model.backlash / model.circular_pitch


@dataclass(frozen=True, eq=False)
class GearResult:
    """The computed success region of one period cell, its area and its stripes.

    Attributes
    ----------
    p : float
        Area fraction of the success region in ``[0, 2π)²`` (equal to that of the period cell): a
        stratified estimate, one jittered sample per grid cell.
    p_se : float
        Standard error of ``p`` from the cells on the region's boundary, ``√B / (2 G²)`` (each
        boundary cell a Bernoulli of variance at most 1/4; the others are exact).
    expected_attempts : float
        ``1 / p`` (``inf`` when ``p = 0``), the twirl-and-try loop's mean (thesis-ch1.txt L994-1000).
    stripes : int
        Connected components of the region in the square ``[0, 2π)²`` (8-connectivity, not wrapped).
    torus_components : int
        Connected components on the torus (edges identified).
    slope : float
        ``dβ/dα`` of the stripes from the dominant Fourier mode of the cell (``inf``: vertical).
    mode : (int, int)
        That mode ``(k_α, k_β)`` in cycles per cell; stripes ``k_α n1 α + k_β n2 β = const``.
    mask : ndarray of bool, shape (G, G)
        ``mask[j, i]``: success from ``(alpha[i], beta[j])`` (rows β, columns α).
    gap : ndarray of float, shape (G, G)
        The approach's least clearance there (``>= 0``: success), same layout.
    alpha, beta : ndarray, shape (G,)
        The jittered sample orientations in the cell.
    dy : float
        Line spacing of the swept-region test.
    model : GearModel
    entropy : int or None
        Seed of the jitter.
    """

    p: float
    p_se: float
    expected_attempts: float
    stripes: int
    torus_components: int
    slope: float
    mode: tuple[int, int]
    mask: NDArray[np.bool_]
    gap: NDArray[np.float64]
    alpha: NDArray[np.float64]
    beta: NDArray[np.float64]
    dy: float
    model: GearModel
    entropy: int | None

    def __post_init__(self) -> None:
        for name in ("mask", "gap", "alpha", "beta"):
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __repr__(self) -> str:
        return (f"GearResult(teeth={self.model.teeth}, profile={self.model.profile!r}, "
                f"backlash={self.model.backlash:g}, p={self.p:.6g}, stripes={self.stripes})")

    @property
    def grid(self) -> int:
        """Cells per axis of the period cell."""
        return int(self.mask.shape[0])

    @property
    def boundary_cells(self) -> int:
        """Cells whose value differs from one of their 8 neighbours (periodic)."""
        return int(_boundary(self.mask).sum())

    def to_dict(self) -> dict[str, Any]:
        """The machine-readable shape of ``jostle preimage gears --json``."""
        cf = conjugate_p(self.model)
        return {"p": self.p, "p_se": self.p_se, "expected_attempts": self.expected_attempts,
                "stripes": self.stripes, "torus_components": self.torus_components,
                "slope": self.slope, "conjugate_p": cf, "teeth": list(self.model.teeth),
                "profile": self.model.profile, "backlash": self.model.backlash,
                "module": self.model.module, "grid": self.grid, "dy": self.dy,
                "seed": self.entropy}

    def details(self) -> dict[str, Any]:
        """A fuller record (the model, the Fourier mode, the meshing-geometry facts)."""
        m = self.model
        return {**self.to_dict(), "mode": list(self.mode), "boundary_cells": self.boundary_cells,
                "idealised_p": idealised_p(m), "interference_free": m.interference_free(),
                "contact_ratio": m.contact_ratio(), "model": m.to_dict()}


def _boundary(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    out = np.zeros(mask.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                out |= np.roll(mask, (di, dj), axis=(0, 1)) != mask
    return out


def _components(mask: NDArray[np.bool_], teeth: tuple[int, int], *, torus: bool) -> int:
    """Connected components (8-connectivity) of the cell tiled ``n1 × n2`` times.

    The cell is labelled once; the copies are joined by the labels facing each other across cell
    edges and corners, and the components of that graph are counted (exact, without building the
    tiled image).  ``torus`` identifies the outer edges as well.
    """
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n1, n2 = teeth  # copies along α (columns) and β (rows)
    labelled, c = ndimage.label(mask, structure=np.ones((3, 3), dtype=int))
    lab: NDArray[np.int64] = np.asarray(labelled, dtype=np.int64)
    if c == 0:
        return 0
    n_nodes = n1 * n2 * c
    if n_nodes > _MAX_NODES:
        raise StateLimitError(f"stripe labelling: {n1}x{n2} cells x {c} components = {n_nodes} "
                              f"nodes; expected at most {_MAX_NODES}", n_states=n_nodes)
    g_b, g_a = mask.shape
    links: list[tuple[int, int, NDArray[np.int64]]] = []  # (d_alpha, d_beta, label pairs)

    def pairs(l1: NDArray[np.int64], l2: NDArray[np.int64]) -> NDArray[np.int64]:
        ok = (l1 > 0) & (l2 > 0)
        if not ok.any():
            return np.zeros((0, 2), dtype=np.int64)
        return np.unique(np.stack([l1[ok], l2[ok]], axis=1), axis=0).astype(np.int64)

    right, up = [], []
    for d in (-1, 0, 1):  # row r of the right edge touches rows r + d of the next copy
        r = np.arange(max(0, -d), g_b - max(0, d))
        right.append(pairs(lab[r, -1], lab[r + d, 0]))
        q = np.arange(max(0, -d), g_a - max(0, d))
        up.append(pairs(lab[-1, q], lab[0, q + d]))
    links.append((1, 0, np.concatenate(right)))
    links.append((0, 1, np.concatenate(up)))
    links.append((1, 1, pairs(lab[-1:, -1], lab[:1, 0])))     # top-right corner -> (0, 0)
    links.append((1, -1, pairs(lab[:1, -1], lab[-1:, 0])))    # bottom-right -> top-left
    grid_i, grid_j = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
    ci, cj = grid_i.ravel(), grid_j.ravel()
    src_all, dst_all = [], []
    for da, db, lp in links:
        if lp.size == 0:
            continue
        ti, tj = ci + da, cj + db
        if torus:
            ti, tj, keep = np.mod(ti, n1), np.mod(tj, n2), np.ones(ci.size, dtype=bool)
        else:
            keep = (ti >= 0) & (ti < n1) & (tj >= 0) & (tj < n2)
        s_copy = (ci[keep] * n2 + cj[keep])[:, None] * c
        t_copy = (ti[keep] * n2 + tj[keep])[:, None] * c
        src_all.append((s_copy + (lp[None, :, 0] - 1)).ravel())
        dst_all.append((t_copy + (lp[None, :, 1] - 1)).ravel())
    if src_all:
        src, dst = np.concatenate(src_all), np.concatenate(dst_all)
    else:
        src = dst = np.zeros(0, dtype=np.int64)
    graph = coo_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n_nodes, n_nodes))
    k, _ = connected_components(graph, directed=False)
    return int(k)


def _dominant_mode(mask: NDArray[np.bool_]) -> tuple[int, int]:
    """Dominant non-constant Fourier mode ``(k_α, k_β)`` of the cell (rows β, columns α)."""
    f = np.abs(np.fft.fft2(mask.astype(np.float64) - mask.mean()))
    f[0, 0] = 0.0
    kb = np.fft.fftfreq(mask.shape[0], d=1.0 / mask.shape[0])
    ka = np.fft.fftfreq(mask.shape[1], d=1.0 / mask.shape[1])
    i, j = np.unravel_index(int(np.argmax(f)), f.shape)
    a, b = round(float(ka[j])), round(float(kb[i]))
    if b < 0 or (b == 0 and a < 0):  # the mode and its conjugate: report k_β >= 0
        a, b = -a, -b
    return a, b


def analyse_gears(model: GearModel, *, grid: int | None = None, dy: float | None = None,
                  rng: RNGLike = None, max_bytes: int = DEFAULT_MAX_BYTES) -> GearResult:
    """Compute the success region of the straight approach on a grid of one period cell.

    Parameters
    ----------
    model : GearModel
        The two gears.
    grid : int, optional
        Cells per axis of the period cell ``[0, 2π/n1) × [0, 2π/n2)`` (default 128, range
        ``[8, 4096]``); the torus ``[0, 2π)²`` holds ``n1 × n2`` such cells.
    dy : float, optional
        Line spacing of the swept-region test (default ``module / 400``; at least
        ``module / 20000``).
    rng : Generator, int, SeedSequence or None
        Places each sample orientation uniformly inside its grid cell: ``alpha[i]`` is uniform in
        column ``i``, ``beta[j]`` in row ``j``, so every cell's sample is uniform in the cell and
        the area estimate is unbiased (cell centres would alias with the stripes).
    max_bytes : int
        Memory budget of the collision test (:class:`StateLimitError` beyond it).

    Returns
    -------
    GearResult

    Raises
    ------
    ParameterError
        On a grid or line spacing out of range.
    StateLimitError
        When the grid and line spacing need more than ``max_bytes``.

    Notes
    -----
    The sample orientations form a product grid, so one collision test per pair is an outer
    minimum of two envelopes (see :mod:`jostle.continuous.preimage.gear_geometry`).  The
    stripes are counted by labelling the cell and joining its ``n1 × n2`` copies across their
    edges; the slope is ``−k_α n1 / (k_β n2)`` for the dominant mode of the cell.

    Examples
    --------
    >>> res = analyse_gears(GearModel((20, 30), backlash=0.5), grid=48, rng=0)
    >>> res.stripes, res.torus_components, res.slope
    (50, 10, -0.6666666666666666)

    References
    ----------
    .. [1] M. Erdmann, 1989, §1.2.3, figure 1.11.
    """
    g = DEFAULT_GRID if grid is None else check_int("grid", grid, minimum=8, maximum=4096)
    step = model.module / 400 if dy is None else check_real("dy", dy, positive=True)
    if step < model.module / 20000 or step > model.module / 10:
        raise ParameterError(f"dy={dy!r}: expected a line spacing in [module/20000, module/10] "
                             f"= [{model.module / 20000:.3g}, {model.module / 10:.3g}]")
    max_bytes = check_int("max_bytes", max_bytes, minimum=2**20)
    ent = entropy_of(rng)
    gen = as_generator(rng)
    n1, n2 = model.teeth
    ha, hb = 2 * math.pi / n1 / g, 2 * math.pi / n2 / g
    alpha = (np.arange(g) + gen.uniform(0.0, 1.0, g)) * ha
    beta = (np.arange(g) + gen.uniform(0.0, 1.0, g)) * hb
    gap = clearance(model, alpha, beta, dy=step, max_bytes=max_bytes).T  # rows β, columns α
    mask = gap >= 0.0
    p = float(mask.mean())
    se = math.sqrt(int(_boundary(mask).sum())) / (2 * g * g)
    k_a, k_b = _dominant_mode(mask)
    slope = (0.0 if k_a == 0 else -math.inf) if k_b == 0 else -k_a * n1 / (k_b * n2)
    return GearResult(
        p=p, p_se=se, expected_attempts=math.inf if p == 0 else 1.0 / p,
        stripes=_components(mask, model.teeth, torus=False),
        torus_components=_components(mask, model.teeth, torus=True),
        slope=float(slope), mode=(k_a, k_b), mask=mask, gap=gap, alpha=alpha, beta=beta,
        dy=step, model=model, entropy=ent)


# ------------------------------------------------------------------------- the twirl loop
@dataclass(frozen=True, eq=False)
class TwirlParams:
    """The computed region as the Monte-Carlo engine's parameter point.

    Parameters
    ----------
    mask : ndarray of bool, shape (Gb, Ga)
        Success per grid cell of the period cell (rows β, columns α), from :func:`analyse_gears`.
    teeth : (int, int)
        ``(n1, n2)``: the cell is ``[0, 2π/n1) × [0, 2π/n2)``.
    """

    mask: NDArray[np.bool_]
    teeth: tuple[int, int]

    def __post_init__(self) -> None:
        arr = np.array(self.mask, dtype=bool)
        if arr.ndim != 2 or arr.size == 0:
            raise ParameterError(f"mask of shape {arr.shape}: expected a non-empty 2-D array")
        arr.setflags(write=False)
        object.__setattr__(self, "mask", arr)
        n1, n2 = (check_int("teeth", int(k), minimum=1) for k in self.teeth)
        object.__setattr__(self, "teeth", (n1, n2))


def twirl_init(params: TwirlParams, n: int, rng: np.random.Generator
               ) -> tuple[NDArray[Any], ...]:
    """Start of a loop: an attempt counter per episode (``rng`` unused)."""
    return (np.zeros(n),)


def twirl_step(params: Any, state: tuple[NDArray[Any], ...], rng: np.random.Generator
               ) -> tuple[tuple[NDArray[Any], ...], NDArray[Any]]:
    """One attempt: twirl both gears to uniform orientations; success inside the region.

    Parameters
    ----------
    params : TwirlParams
    state : tuple of ndarray
        Attempt counters.
    rng : numpy.random.Generator
        Two uniforms per episode.

    Returns
    -------
    (state, done)
    """
    count = state[0]
    k = count.shape[0]
    n1, n2 = params.teeth
    g_b, g_a = params.mask.shape
    a = rng.uniform(0.0, 2 * math.pi, k)
    b = rng.uniform(0.0, 2 * math.pi, k)
    i = np.minimum((np.mod(a * n1, 2 * math.pi) / (2 * math.pi) * g_a).astype(np.int64), g_a - 1)
    j = np.minimum((np.mod(b * n2, 2 * math.pi) / (2 * math.pi) * g_b).astype(np.int64), g_b - 1)
    return (count + 1.0,), params.mask[j, i]


@dataclass(frozen=True)
class GearLoopResult:
    """Simulated twirl-and-try loops: attempts until the gears mesh.

    ``ci95`` is the engine's normal 95% interval of the mean; with censored loops the mean is a
    lower bound.
    """

    mean_attempts: float
    ci95: tuple[float, float]
    n_episodes: int
    censored: int
    max_attempts: int
    entropy: int | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mean_attempts": self.mean_attempts, "ci95": list(self.ci95),
                "n_episodes": self.n_episodes, "censored": self.censored,
                "max_attempts": self.max_attempts, "entropy": self.entropy}


def simulate_twirl_loop(result: GearResult, *, n_episodes: int = 2000, max_attempts: int = 1000,
                        rng: RNGLike = None, backend: Any = "serial",
                        chunk_size: int | None = None) -> GearLoopResult:
    """Simulate the loop on the engine: twirl, approach, test, repeat, against the computed region.

    Parameters
    ----------
    result : GearResult
        The computed region (:func:`analyse_gears`).
    n_episodes : int
        Loops simulated.
    max_attempts : int
        Attempts after which a loop is censored.
    rng : Generator, int, SeedSequence or None
        Root randomness (chunk ``i`` uses child ``i``).
    backend : {"serial", "dask"} or a backend object
        Where the chunks run (same numbers for the same seed).
    chunk_size : int, optional
        Loops per chunk (default: the engine's).

    Returns
    -------
    GearLoopResult
        Compare its mean and interval with ``result.expected_attempts``.

    Examples
    --------
    >>> res = analyse_gears(GearModel((20, 30), backlash=1.0), grid=32, rng=0)
    >>> loop = simulate_twirl_loop(res, n_episodes=4000, rng=1)
    >>> bool(loop.ci95[0] < res.expected_attempts < loop.ci95[1])
    True
    """
    from jostle.mc.engine import DEFAULT_CHUNK_SIZE, simulate

    n = check_int("n_episodes", n_episodes, minimum=1)
    h = check_int("max_attempts", max_attempts, minimum=1)
    cs = DEFAULT_CHUNK_SIZE if chunk_size is None else check_int("chunk_size", chunk_size,
                                                                 minimum=1)
    sim = simulate(twirl_step, twirl_init, TwirlParams(result.mask, result.model.teeth),
                   n_episodes=n, horizon=h, rng=rng, backend=backend, chunk_size=cs)
    return GearLoopResult(float(sim.mean), (float(sim.ci95[0]), float(sim.ci95[1])), n,
                          int(sim.n_censored), h, sim.entropy)
