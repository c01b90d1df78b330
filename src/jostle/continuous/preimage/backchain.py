"""Multi-step preimage backchaining and SELECT guessing in the plane (thesis §4.1–4.2).

Backchaining (LMT, thesis §4.1): starting from the goal, repeatedly compute the strong preimages
of the regions already labelled, for each of a finite set of commanded directions.  A *chain*
``d_1, ..., d_k`` has region ``P(d_1, ..., d_k)``: from any start in it, motion ``d_1`` is
guaranteed to enter ``P(d_2, ..., d_k)``, and so on until the goal.  When the start region ``S``
lies inside one chain's region, that chain is a guaranteed strategy.

Guessing (SELECT, thesis §4.2.1, reconstructed in thesis-notes §4.2.1): when no chain covers
``S`` but several together do, choose chain ``i`` at random with probability ``q_i`` and execute
it.  The worst-case success probability of a trial is ``c(q) = min_{x in S} sum_{i : x in P_i}
q_i``; the best ``q`` solves the linear program ``max t`` subject to ``sum_{i∋x} q_i >= t`` for all
``x`` in ``S``, ``sum q_i = 1``, ``q >= 0``.  Its value is one over the fractional covering number
of ``S`` by the chain regions, and the expected number of trials is ``1 / t*``.  We solve it
exactly on the cells of the arrangement of the regions inside ``S`` (every point of a cell is
covered by the same regions), with :func:`scipy.optimize.linprog`.

Modelling choices (ours, the thesis text is not available):

* the commanded directions form a finite set (default: 12, every 30 degrees), with one error
  cone and one friction coefficient for all motions;
* a motion terminates when it enters its subgoal, and that entry is recognised (perfect goal
  recognition).  Subgoals are shrunk by ``margin`` before use, as LMT shrink preimages by the
  sensing error, so that a chain's next motion starts strictly inside the next region;
* after a failed trial the system returns to a start in ``S`` chosen by the adversary (the
  "repeated goal reachability" assumption of thesis-notes §3.9); the trial's outcome counts only
  guaranteed successes (a start outside the chosen chain's region is counted as a failure, so the
  simulated loop can only be pessimistic);
* the probabilistic variant (start uniform in ``S``) is reported too: its best choice is the
  single chain of largest covered area (thesis-notes §4.2.1).

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §4.1, §4.2.1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jostle._optional import require
from jostle._rng import RNGLike
from jostle._validate import check_real, shorten
from jostle.continuous.preimage.cones import VelocityCone
from jostle.continuous.preimage.scene import Scene
from jostle.continuous.preimage.strong import strong_preimage
from jostle.errors import ParameterError

__all__ = [
    "BackchainResult",
    "ChainNode",
    "GuessingLoopResult",
    "GuessingParams",
    "SelectResult",
    "backchain",
    "demo_scene",
    "guessing_init",
    "guessing_step",
    "select_probabilities",
    "simulate_guessing_loop",
]


@dataclass(frozen=True, eq=False)
class ChainNode:
    """A chain of commanded motions and the region from which it is guaranteed to succeed.

    Attributes
    ----------
    directions : tuple of float
        Commanded directions in degrees, first motion first (empty for the goal itself).
    region : shapely geometry
        Starts from which the chain reaches the goal whatever the velocity errors.
    """

    directions: tuple[float, ...]
    region: Any

    @property
    def area(self) -> float:
        """Area of the region."""
        return float(self.region.area)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"directions_deg": list(self.directions), "area": self.area}


@dataclass(frozen=True, eq=False)
class SelectResult:
    """Optimal guessing probabilities over chains (the SELECT linear program).

    Attributes
    ----------
    q : ndarray
        Probability of each candidate chain.
    value : float
        ``t*``: the worst-case success probability of one trial.
    expected_trials : float
        ``1 / t*`` (``inf`` when some part of the start region is covered by no chain).
    uncovered_area : float
        Area of the start region covered by no candidate.
    uniform_start_success : float
        Per-trial success probability of ``q`` for a start uniform in the region.
    best_single : int
        Candidate of largest covered area (the best deterministic choice for a uniform start).
    n_cells : int
        Cells of the arrangement used as LP constraints.
    worst_point : ndarray, shape (2,)
        A point of the cell that attains ``t*``.
    """

    q: NDArray[np.float64]
    value: float
    expected_trials: float
    uncovered_area: float
    uniform_start_success: float
    best_single: int
    best_single_success: float
    n_cells: int
    worst_point: NDArray[np.float64]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"q": self.q.tolist(), "value": self.value, "expected_trials": self.expected_trials,
                "uncovered_area": self.uncovered_area,
                "uniform_start_success": self.uniform_start_success,
                "best_single": self.best_single, "best_single_success": self.best_single_success,
                "n_cells": self.n_cells, "worst_point": self.worst_point.tolist()}


@dataclass(frozen=True, eq=False)
class BackchainResult:
    """Backchaining from the goal over a set of commanded directions, then SELECT if needed.

    Attributes
    ----------
    nodes : list of ChainNode
        Every chain found (level order), the goal first.
    chain : ChainNode or None
        The shortest chain whose region contains the start region, if any.
    candidates : list of int
        Node indices offered to SELECT (chains with a region meeting the start region).
    select : SelectResult or None
        The guessing strategy when no chain covers the start region.
    """

    scene: Scene
    start: Any
    cone_half_angle_deg: float
    directions: tuple[float, ...]
    nodes: list[ChainNode]
    chain: ChainNode | None
    candidates: list[int] = field(default_factory=list)
    select: SelectResult | None = None
    params: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        out: dict[str, Any] = {
            "guaranteed": self.chain is not None,
            "chain_deg": None if self.chain is None else list(self.chain.directions),
            "n_chains": len(self.nodes) - 1,
            "start_area": float(self.start.area),
            "params": dict(self.params),
        }
        if self.select is not None:
            out["select"] = {
                **self.select.to_dict(),
                "chains_deg": [list(self.nodes[i].directions) for i in self.candidates],
            }
        return out


def demo_scene(*, friction: float = 1.5) -> Scene:
    """A slot in a floor below a ledge: the backchaining example of ``jostle preimage backchain``.

    World ``[0, 10] × [0, 6]``; a floor of height 1 with a slot ``[4.5, 5.5]`` whose bottom half
    is the goal; a ledge ``[0, 2] × [3.2, 3.5]`` on the left wall (ours).
    """
    obstacles = (
        np.asarray([(0, 0), (4.5, 0), (4.5, 1), (0, 1)], dtype=float),
        np.asarray([(5.5, 0), (10, 0), (10, 1), (5.5, 1)], dtype=float),
        np.asarray([(0, 3.2), (2, 3.2), (2, 3.5), (0, 3.5)], dtype=float),
    )
    goal = np.asarray([(4.5, 0), (5.5, 0), (5.5, 0.5), (4.5, 0.5)], dtype=float)
    return Scene(world=(0.0, 0.0, 10.0, 6.0), obstacles=obstacles, goal=goal, friction=friction)


def _polygon_of(start: ArrayLike | Any) -> Any:
    """The start region as a polygon; one-line errors for non-finite or empty boxes and polygons."""
    shp = require("shapely")
    poly: Any
    if hasattr(start, "geom_type"):
        poly = start
    else:
        try:
            arr = np.asarray(start, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(f"start={shorten(start, 80)}: expected a box (xmin, ymin, xmax, ymax) "
                                 "or polygon vertices") from None
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"start={shorten(start, 80)}: expected finite coordinates")
        if arr.shape == (4,):
            if not (arr[0] < arr[2] and arr[1] < arr[3]):
                raise ParameterError(f"start={shorten(start, 80)}: expected a box of positive area "
                                     "(xmin < xmax and ymin < ymax)")
            return shp.box(*arr)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
            raise ParameterError(f"start={shorten(start, 80)}: expected a box (xmin, ymin, xmax, ymax) "
                                 "or at least three (x, y) vertices")
        poly = shp.Polygon(arr)
    if poly.is_empty or not poly.is_valid or poly.area <= 0:
        raise ParameterError("start: expected a valid polygon of positive area")
    return poly


def backchain(scene: Scene, start: ArrayLike | Any, *, half_angle_deg: float = 5.0,
              directions_deg: Sequence[float] | None = None, depth: int = 2,
              margin: float = 0.05, min_area: float = 1e-3, max_nodes: int = 200,
              tree: Sequence[ChainNode] | None = None) -> BackchainResult:
    """Backchain strong preimages from the goal; fall back on SELECT guessing when needed.

    Parameters
    ----------
    scene : Scene
        Configuration space with its goal and friction.
    start : array_like or shapely Polygon
        The start region ``S`` (a polygon, or a box ``(xmin, ymin, xmax, ymax)``).
    half_angle_deg : float
        Velocity error cone half-angle (degrees), the same for every motion.
    directions_deg : sequence of float, optional
        Commanded directions (default every 30 degrees).
    depth : int
        Longest chain (motions) explored.
    margin : float
        Subgoals are shrunk by this distance before they are used as goals.
    min_area : float
        Regions smaller than this are dropped.
    max_nodes : int
        Bound on the chains kept.
    tree : sequence of ChainNode, optional
        Chains from an earlier call with the same scene and parameters (the chains do not depend
        on the start region); when given, backchaining is skipped.

    Returns
    -------
    BackchainResult

    Raises
    ------
    ParameterError
        On an empty start region or bad parameters.

    References
    ----------
    .. [1] M. Erdmann, 1989, §4.1 (planning by backchaining), §4.2.1 (SELECT).
    """
    check_real("half_angle_deg", half_angle_deg, nonneg=True, maximum=89.999)
    check_real("margin", margin, nonneg=True), check_real("min_area", min_area, nonneg=True)
    S = _polygon_of(start)
    if S.is_empty or S.area <= 0:
        raise ParameterError("start region: expected a region of positive area, got an empty one")
    if depth < 1 or max_nodes < 1:
        raise ParameterError(f"depth={depth!r}, max_nodes={max_nodes!r}: expected positive "
                             f"integers")
    if margin < 0 or min_area < 0:
        raise ParameterError(f"margin={margin!r}, min_area={min_area!r}: expected non-negative "
                             f"values")
    dirs = tuple(float(d) for d in
                 (range(0, 360, 30) if directions_deg is None else directions_deg))
    if not dirs:
        raise ParameterError("directions_deg: expected at least one commanded direction")
    cones = [VelocityCone.from_degrees(d, half_angle_deg) for d in dirs]
    tol = 1e-9 * max(1.0, S.area)
    if tree is None:
        nodes = _grow_tree(scene, dirs, cones, depth=depth, margin=margin, min_area=min_area,
                           max_nodes=max_nodes)
    else:
        nodes = list(tree)
    chain = None
    for node in nodes[1:]:
        if S.difference(node.region).area <= tol:
            chain = node
            break
    params = {"half_angle_deg": half_angle_deg, "directions_deg": list(dirs), "depth": depth,
              "margin": margin, "friction": scene.friction}
    cands = [i for i, nd in enumerate(nodes) if i > 0 and nd.region.intersection(S).area > tol]
    select = None
    if chain is None:
        select = select_probabilities(S, [nodes[i].region for i in cands])
    return BackchainResult(scene, S, float(half_angle_deg), dirs, nodes, chain, cands, select,
                           params)


def _grow_tree(scene: Scene, dirs: tuple[float, ...], cones: list[VelocityCone], *, depth: int,
               margin: float, min_area: float, max_nodes: int) -> list[ChainNode]:
    """Level-by-level strong preimages of the goal and of the regions already found."""
    shp = require("shapely")
    nodes = [ChainNode((), scene.goal_geometry)]
    frontier = [0]
    covered = scene.goal_geometry
    for _level in range(depth):
        new_frontier = []
        for ni in frontier:
            sub = nodes[ni].region
            if ni != 0 and margin > 0:
                sub = sub.buffer(-margin)
            if sub.is_empty:
                continue
            for d, cone in zip(dirs, cones):
                sp = strong_preimage(scene, cone, goal=sub)
                region = sp.region
                if region.area <= min_area:
                    continue
                # keep only chains that add territory not already covered by shorter ones
                if region.difference(covered).area <= min_area:
                    continue
                nodes.append(ChainNode((d, *nodes[ni].directions), region))
                covered = shp.union_all([covered, region])
                new_frontier.append(len(nodes) - 1)
                if len(nodes) > max_nodes:
                    break
            if len(nodes) > max_nodes:
                break
        frontier = new_frontier
        if not frontier or len(nodes) > max_nodes:
            break
    return nodes


def select_probabilities(start: Any, regions: Sequence[Any]) -> SelectResult:
    """The SELECT linear program on the arrangement of ``regions`` inside ``start``.

    Parameters
    ----------
    start : shapely Polygon
        The start region (knowledge state) ``S``.
    regions : sequence of shapely geometries
        Candidate preimages ``P_1, ..., P_m``.

    Returns
    -------
    SelectResult

    Notes
    -----
    ``max t`` subject to ``A q >= t 1``, ``1ᵀq = 1``, ``q >= 0``, where ``A[c, i] = 1`` when cell
    ``c`` of the arrangement lies in ``P_i``.  Solved by ``scipy.optimize.linprog`` (HiGHS).  With
    an uncovered cell the value is 0 and no guessing strategy converges.

    Examples
    --------
    >>> import shapely
    >>> S = shapely.box(0, 0, 3, 1)
    >>> P = [shapely.box(0, 0, 2, 1), shapely.box(1, 0, 3, 1), shapely.box(0, 0, 1, 1)]
    >>> r = select_probabilities(S, P)
    >>> round(r.value, 6), round(r.expected_trials, 6)
    (0.5, 2.0)
    """
    shp = require("shapely")
    from scipy.optimize import linprog

    if start.is_empty or start.area <= 0:
        raise ParameterError("start region: expected a region of positive area, got an empty one")
    m = len(regions)
    tol = 1e-9 * start.area
    covered_union = shp.union_all([r for r in regions]) if m else shp.Polygon()
    uncovered = start.difference(covered_union).area if m else start.area
    if m == 0:
        return SelectResult(np.zeros(0), 0.0, math.inf, float(start.area), 0.0, -1, 0.0, 0,
                            np.asarray(start.representative_point().coords[0]))
    lines = shp.union_all([start.boundary, *[shp.intersection(r, start).boundary
                                             for r in regions]])
    cells = [c for c in shp.get_parts(shp.polygonize(shp.get_parts(lines)))
             if c.area > tol and start.contains(c.representative_point())]
    pts = np.asarray([c.representative_point().coords[0] for c in cells]).reshape(-1, 2)
    A = np.zeros((len(cells), m))
    for i, r in enumerate(regions):
        A[:, i] = shp.intersects_xy(r, pts[:, 0], pts[:, 1])
    areas = np.asarray([c.area for c in cells])
    frac = np.asarray([r.intersection(start).area for r in regions]) / start.area
    best = int(np.argmax(frac))
    if uncovered > tol or np.any(A.sum(axis=1) == 0):
        # no convergent guessing strategy: report the best uniform-start mix (a single chain)
        q = np.zeros(m)
        q[best] = 1.0
        worst = int(np.argmin(A @ q)) if len(cells) else 0
        wp = pts[worst] if len(cells) else np.asarray(start.representative_point().coords[0])
        return SelectResult(q, 0.0, math.inf, float(uncovered), float(frac[best]), best,
                            float(frac[best]), len(cells), wp)
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-A, np.ones((len(cells), 1))])
    b_ub = np.zeros(len(cells))
    A_eq = np.ones((1, m + 1))
    A_eq[0, -1] = 0.0
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=[1.0],
                  bounds=[(0, 1)] * m + [(0, 1)], method="highs")
    if res.status != 0:
        raise ParameterError(f"SELECT linear program failed: {res.message}")
    q = np.clip(res.x[:m], 0.0, None)
    q = q / q.sum()
    cov = A @ q
    value = float(cov.min())
    worst = int(np.argmin(cov))
    uniform = float((areas * cov).sum() / start.area)
    return SelectResult(q, value, 1.0 / value, 0.0, uniform, best, float(frac[best]), len(cells),
                        pts[worst])


@dataclass(frozen=True)
class GuessingLoopResult:
    """Simulated SELECT loop: trials until a guessed chain succeeds."""

    mean_trials: float
    ci95: tuple[float, float]
    n_episodes: int
    start: str
    censored: int
    entropy: int | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mean_trials": self.mean_trials, "ci95": list(self.ci95),
                "n_episodes": self.n_episodes, "start": self.start, "censored": self.censored,
                "entropy": self.entropy}


@dataclass(frozen=True, eq=False)
class GuessingParams:
    """The SELECT loop as the Monte-Carlo engine's parameter point.

    Parameters
    ----------
    q : ndarray of float, shape (m,)
        The guessing probabilities of the candidate chains.
    regions : tuple of shapely geometries
        The chain regions ``P_i`` (a trial succeeds when its start lies in the guessed one).
    start_region : shapely geometry
        The start region ``S`` (sampled uniformly when ``worst_point`` is None).
    worst_point : ndarray of float, shape (2,), or None
        The adversary's start of every trial; None: a fresh uniform start in ``S`` per trial.
    """

    q: NDArray[np.float64]
    regions: tuple[Any, ...]
    start_region: Any
    worst_point: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        q = np.array(self.q, dtype=np.float64)
        if q.ndim != 1 or q.size != len(self.regions) or q.size == 0:
            raise ParameterError(f"q of shape {q.shape}: expected one probability per region "
                                 f"({len(self.regions)})")
        q.setflags(write=False)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "regions", tuple(self.regions))
        if self.worst_point is not None:
            w = np.array(self.worst_point, dtype=np.float64)
            if w.shape != (2,):
                raise ParameterError(f"worst_point of shape {w.shape}: expected (2,)")
            w.setflags(write=False)
            object.__setattr__(self, "worst_point", w)

    @property
    def cumulative(self) -> NDArray[np.float64]:
        """Cumulative ``q`` with its last entry exactly 1 (for inverse-CDF picks)."""
        cum = np.cumsum(self.q)
        cum[-1] = 1.0
        return cum


def guessing_init(params: GuessingParams, n: int, rng: np.random.Generator
                  ) -> tuple[NDArray[Any], ...]:
    """Start of a loop: a trial counter per episode (``rng`` unused)."""
    return (np.zeros(n),)


def guessing_step(params: GuessingParams, state: tuple[NDArray[Any], ...],
                  rng: np.random.Generator) -> tuple[tuple[NDArray[Any], ...], NDArray[Any]]:
    """One trial: a start (the worst point or uniform in ``S``), a guessed chain, its outcome.

    Parameters
    ----------
    params : GuessingParams
    state : tuple of ndarray
        Trial counters.
    rng : numpy.random.Generator
        Uniform starts (by rejection in the bounding box of ``S``) and one uniform per episode
        for the guess.

    Returns
    -------
    (state, done)
        ``done``: the start lies in the guessed chain's region.
    """
    shp = require("shapely")
    count = state[0]
    k = count.shape[0]
    if params.worst_point is not None:
        pts = np.broadcast_to(params.worst_point, (k, 2))
    else:
        S = params.start_region
        x0, y0, x1, y1 = S.bounds
        pts = np.empty((k, 2))
        todo = np.arange(k)
        while todo.size:  # rejection sampling in S
            cand = np.stack([rng.uniform(x0, x1, todo.size), rng.uniform(y0, y1, todo.size)],
                            axis=1)
            ok = np.asarray(shp.contains_xy(S, cand[:, 0], cand[:, 1]), dtype=bool)
            pts[todo[ok]] = cand[ok]
            todo = todo[~ok]
    pick = np.searchsorted(params.cumulative, rng.uniform(size=k), side="right")
    pick = np.minimum(pick, params.q.size - 1)
    success = np.zeros(k, dtype=bool)
    for i, r in enumerate(params.regions):
        sel = pick == i
        if sel.any():
            success[sel] = shp.intersects_xy(r, pts[sel, 0], pts[sel, 1])
    return (count + 1.0,), success


def simulate_guessing_loop(result: BackchainResult, *, n_episodes: int = 4000,
                           start: str = "worst", max_trials: int = 10000,
                           rng: RNGLike = None, backend: Any = "serial",
                           chunk_size: int | None = None) -> GuessingLoopResult:
    """Simulate the SELECT loop on the engine: guess chain ``i`` with chance ``q_i``, execute, repeat.

    Parameters
    ----------
    result : BackchainResult
        With a ``select`` strategy.
    n_episodes : int
        Loops simulated (vectorised over episodes; :func:`guessing_step` is one trial).
    start : {"worst", "uniform"}
        Each trial starts at the LP's worst point, or at a fresh uniform point of ``S``.
    max_trials : int
        Censoring bound (the engine's horizon).
    rng : Generator, int, SeedSequence or None
        Root randomness (chunk ``i`` uses child ``i``).
    backend : {"serial", "dask"} or a backend object
        Where the chunks run (same numbers for the same seed).
    chunk_size : int, optional
        Loops per chunk (default: the engine's).

    Returns
    -------
    GuessingLoopResult
        The mean number of trials with the engine's normal 95% interval (compare with
        ``1 / t*``); with censored loops the mean is a lower bound.
    """
    from jostle.mc.engine import DEFAULT_CHUNK_SIZE, simulate

    require("shapely")
    if result.select is None:
        raise ParameterError("result: has no SELECT strategy (a guaranteed chain exists)")
    if start not in ("worst", "uniform"):
        raise ParameterError(f"start={start!r}: expected one of 'worst', 'uniform'")
    if n_episodes <= 0 or max_trials <= 0:
        raise ParameterError(f"n_episodes={n_episodes!r}, max_trials={max_trials!r}: expected "
                             f"positive integers")
    params = GuessingParams(result.select.q,
                            tuple(result.nodes[i].region for i in result.candidates),
                            result.start,
                            result.select.worst_point if start == "worst" else None)
    sim = simulate(guessing_step, guessing_init, params, n_episodes=n_episodes,
                   horizon=max_trials, rng=rng, backend=backend,
                   chunk_size=DEFAULT_CHUNK_SIZE if chunk_size is None else chunk_size)
    return GuessingLoopResult(float(sim.mean), (float(sim.ci95[0]), float(sim.ci95[1])),
                              n_episodes, start, int(sim.n_censored), sim.entropy)
