"""Piecewise-sinusoidal functions of a direction: the radius function and the width function.

For a convex polygon with vertices ``v`` and a reference point ``c`` the *radius function*
``r(θ) = max_v (v - c)·u(θ)``, ``u(θ) = (cos θ, sin θ)``, is the height of ``c`` over a floor
whose downward direction, in the part's frame, is ``θ``; the *width (diameter) function* is
``d(θ) = r(θ) + r(θ + π)``, the distance between two parallel jaws closing along ``θ``.  Both
are, between breakpoints (edge normals), one sinusoid ``q·u(θ)``; at a breakpoint the derivative
jumps up, so local minima sit at breakpoints and local maxima inside intervals, at the direction of
``q``.  :func:`critical_points` finds them exactly from the signs of the one-sided derivatives
``q·u⊥(θ)`` at the interval ends (no sampling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Critical", "critical_points", "edge_normals", "radius_function", "width_function",
           "width_pieces"]

TWO_PI = 2.0 * np.pi


def edge_normals(hull: np.ndarray) -> np.ndarray:
    """Outward normal angles in [0, 2π) of the edges ``hull[i] -> hull[i+1]`` (CCW hull)."""
    e = np.roll(hull, -1, axis=0) - hull
    return np.mod(np.arctan2(-e[:, 0], e[:, 1]), TWO_PI)


@dataclass(frozen=True, eq=False)
class Critical:
    """Local minima and maxima of a piecewise sinusoid on the circle, in circular order.

    Attributes
    ----------
    min_break : ndarray of int64
        Breakpoint index of each local minimum.
    min_angle : ndarray of float64
        Its angle in [0, 2π).
    max_angle_before, max_angle_after : ndarray of float64
        Angles of the local maxima on either side (lifted so ``before < min_angle < after``).
    max_value_before, max_value_after : ndarray of float64
        The function's values there.
    """

    min_break: np.ndarray
    min_angle: np.ndarray
    max_angle_before: np.ndarray
    max_angle_after: np.ndarray
    max_value_before: np.ndarray
    max_value_after: np.ndarray

    @property
    def basin_width(self) -> np.ndarray:
        """Width of each minimum's basin (radians); they sum to 2π."""
        return self.max_angle_after - self.max_angle_before


def critical_points(breaks: np.ndarray, q: np.ndarray, *, tol: float) -> Critical:
    """Minima and maxima of ``f(θ) = q[j]·u(θ)`` on ``(breaks[j], breaks[j+1])`` (cyclic).

    Parameters
    ----------
    breaks : ndarray, shape (m,)
        Increasing breakpoint angles in [0, 2π).
    q : ndarray, shape (m, 2)
        The sinusoid of each interval (interval ``m-1`` wraps to ``breaks[0] + 2π``).
    tol : float
        A one-sided derivative counts as positive only above ``tol`` (a centre of mass exactly over
        a vertex makes the edge on that side unstable).

    Notes
    -----
    With ``dl[j] = q[j]·u⊥(breaks[j])`` and ``dr[j] = q[j]·u⊥(breaks[j+1])``, a minimum sits at
    breakpoint ``j`` when ``dr[j-1] <= tol < dl[j]``; a maximum inside interval ``j`` when
    ``dl[j] > tol >= dr[j]``, at the angle of ``q[j]``.  Within an interval the derivative
    ``|q| sin(arg q - θ)`` only decreases (the interval is shorter than π and excludes
    ``arg q + π``), and at a breakpoint it only jumps up, so minima and maxima alternate.
    """
    m = len(breaks)
    b1 = np.append(breaks[1:], breaks[0] + TWO_PI)
    dl = -q[:, 0] * np.sin(breaks) + q[:, 1] * np.cos(breaks)
    dr = -q[:, 0] * np.sin(b1) + q[:, 1] * np.cos(b1)
    pl, pr = dl > tol, dr > tol
    is_min = ~np.roll(pr, 1) & pl
    is_max = pl & ~pr
    if not is_min.any():  # cannot happen for a point strictly inside a convex polygon
        raise ValueError("no local minimum found; the reference point is not inside the hull")
    # events in circular order: min at breakpoint j has key 2j, max inside interval j key 2j+1
    mins = np.flatnonzero(is_min)
    maxs = np.flatnonzero(is_max)
    qa = np.arctan2(q[:, 1], q[:, 0])
    # lift each max angle into its interval
    lo = breaks
    max_ang = lo + np.mod(qa - lo, TWO_PI)
    max_ang = np.minimum(max_ang, b1)[maxs]
    max_val = np.hypot(q[maxs, 0], q[maxs, 1])
    # previous max for each min: the last max with interval index < j (cyclic)
    k = np.searchsorted(maxs, mins, side="left")  # first max with index >= j
    prev = (k - 1) % len(maxs)
    nxt = k % len(maxs)
    a_prev = max_ang[prev] - np.where(k == 0, TWO_PI, 0.0)
    a_next = max_ang[nxt] + np.where(k == len(maxs), TWO_PI, 0.0)
    ang = breaks[mins]
    if len(mins) == 1:  # one basin: the whole circle
        a_next = a_prev + TWO_PI
    _ = m
    return Critical(mins.astype(np.int64), ang, a_prev, a_next, max_val[prev], max_val[nxt])


def radius_function(hull: np.ndarray, com: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``r(θ) = max_v (v - com)·u(θ)`` by brute force over the vertices (for checks and plots)."""
    rel = hull - com
    t = np.asarray(theta, dtype=np.float64)
    return np.max(np.multiply.outer(np.cos(t), rel[:, 0]) + np.multiply.outer(np.sin(t), rel[:, 1]),
                  axis=-1)


def width_function(hull: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``d(θ)``: the hull's extent along ``u(θ)`` by brute force (for checks and plots)."""
    t = np.asarray(theta, dtype=np.float64)
    proj = np.multiply.outer(np.cos(t), hull[:, 0]) + np.multiply.outer(np.sin(t), hull[:, 1])
    return np.asarray(proj.max(axis=-1) - proj.min(axis=-1))


def _extreme_vertex(normals_sorted: np.ndarray, order: np.ndarray, n: int,
                    theta: np.ndarray) -> np.ndarray:
    """Hull vertex extreme in direction ``theta``: the end vertex of the last edge normal <= θ."""
    k = np.searchsorted(normals_sorted, np.mod(theta, TWO_PI), side="right") - 1
    edge = order[k % n]
    return (edge + 1) % n


def width_pieces(hull: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Breakpoints and sinusoids of the width function ``d(θ) = q·u(θ)`` on the full circle.

    Returns
    -------
    (breaks, q)
        Increasing breakpoints in [0, 2π) (the edge normals and their opposites, merged within
        1e-12 rad) and ``q[j] = v - w`` with ``v`` extreme along the interval's directions and
        ``w`` along their opposites.
    """
    n = len(hull)
    phi = edge_normals(hull)
    order = np.argsort(phi)
    ps = phi[order]
    allb = np.sort(np.concatenate([ps, np.mod(ps + np.pi, TWO_PI)]))
    keep = np.ones(len(allb), dtype=bool)
    keep[1:] = np.diff(allb) > 1e-12
    if allb[-1] - allb[0] > TWO_PI - 1e-12:
        keep[-1] = False
    br = allb[keep]
    b1 = np.append(br[1:], br[0] + TWO_PI)
    mid = 0.5 * (br + b1)
    v = _extreme_vertex(ps, order, n, mid)
    w = _extreme_vertex(ps, order, n, mid + np.pi)
    return br, hull[v] - hull[w]
