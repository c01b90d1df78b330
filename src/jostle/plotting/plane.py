"""Plots of the planar feedback loop (thesis figure 1.9, figures 5.8-5.10), matplotlib inside.

Every function has the shape ``plot_x(result, *, ax=None, **style) -> PlotHandles``, creates an Agg
figure only when no axes are given and never calls ``plt.show()``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_convergence_times", "plot_radial_velocity", "plot_time_distribution",
           "plot_trajectories"]


def plot_radial_velocity(moments: Any, *, ax: Any = None, estimate: Any = None,
                         a0: float | None = None, **style: Any) -> PlotHandles:
    """Expected radial velocity against the distance from the origin (thesis figure 1.9).

    Parameters
    ----------
    moments : RadialMoments
        Semi-analytic curve (:func:`jostle.continuous.plane.radial_moments`).
    ax : matplotlib Axes, optional
        Where to draw (a new Agg figure when omitted).
    estimate : MomentEstimate, optional
        Monte-Carlo points with 95% error bars.
    a0 : float, optional
        The zero of the velocity, marked.
    **style
        Passed to the curve's ``plot``.

    Returns
    -------
    PlotHandles
    """
    fig, ax = new_axes(ax, figsize=(6.4, 4.0))
    loop = moments.loop
    arts = [ax.plot(moments.a, moments.drift, label="expected radial velocity (semi-analytic)",
                    **({"color": "C0"} | style))[0]]
    ax.axhline(0.0, color="0.5", lw=0.8)
    if estimate is not None:
        lo, hi = estimate.ci95("drift")
        arts.append(ax.errorbar(estimate.a, estimate.drift, yerr=[estimate.drift - lo,
                                                                  hi - estimate.drift],
                                fmt="o", ms=3, color="C1", label="Monte Carlo (95% CI)"))
    th = loop.thresholds
    arts.append(ax.axvline(th.sensed, color="C2", ls="--",
                           label=f"guaranteed progress: sensed ≥ {th.sensed:.2f}"))
    arts.append(ax.axvline(th.true, color="C3", ls=":",
                           label=f"guaranteed strategy: true ≥ {th.true:.2f}"))
    if a0 is not None and np.isfinite(a0):
        arts.append(ax.plot([a0], [0.0], "k^", label=f"a0 = {a0:.2f}")[0])
    ax.set_xlabel("distance a from the origin")
    ax.set_ylabel("expected radial velocity per step")
    ax.set_title(f"step L = {loop.step:g}, random motion: {loop.motion}, dim {loop.dim}")
    ax.legend(fontsize=7)
    return PlotHandles(figure=fig, ax=ax, artists=arts)


def plot_convergence_times(grid: Any, *, ax: Any = None, bias: float = 0.0,
                           **style: Any) -> PlotHandles:
    """Mean convergence time against the goal radius, simulation (95% CI) and diffusion.

    Parameters
    ----------
    grid : TimeGrid
        From :func:`jostle.continuous.plane.diffusion.time_grid`.
    ax : matplotlib Axes, optional
        Where to draw.
    bias : float
        Which bias magnitude's rows to draw.
    **style
        Passed to the simulation markers.

    Returns
    -------
    PlotHandles
    """
    fig, ax = new_axes(ax, figsize=(6.4, 4.0))
    rows = [r for r in grid.rows if r.bias == bias]
    arts = []
    for k, s in enumerate(sorted({r.start for r in rows})):
        sel = sorted((r for r in rows if r.start == s), key=lambda r: r.goal_radius)
        g = np.array([r.goal_radius for r in sel])
        m = np.array([r.simulated.mean for r in sel])
        lo = np.array([r.simulated.ci95[0] for r in sel])
        hi = np.array([r.simulated.ci95[1] for r in sel])
        arts.append(ax.errorbar(g, m, yerr=[m - lo, hi - m], fmt="o", ms=4, color=f"C{k}",
                                label=f"simulated, start {s:g}", **style))
        d = np.array([r.diffusion for r in sel], dtype=float)
        if np.any(np.isfinite(d)):
            arts.append(ax.plot(g, d, "-", color=f"C{k}", label=f"diffusion, start {s:g}")[0])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("goal radius")
    ax.set_ylabel("expected steps to the goal")
    ax.set_title(f"convergence times (step L = {grid.loop.step:g}, bias {bias:g})")
    ax.legend(fontsize=7)
    return PlotHandles(figure=fig, ax=ax, artists=arts)


def plot_trajectories(traj: Any, *, ax: Any = None, **style: Any) -> PlotHandles:
    """Sample paths of the loop in the plane with the goal disk and the threshold circles.

    Parameters
    ----------
    traj : Trajectories
        From :func:`jostle.continuous.plane.sample_trajectories` (first two axes drawn).
    ax : matplotlib Axes, optional
        Where to draw.
    **style
        Passed to each path's ``plot``.

    Returns
    -------
    PlotHandles
    """
    fig, ax = new_axes(ax, figsize=(5.5, 5.5))
    loop = traj.loop
    t = np.linspace(0, 2 * np.pi, 200)
    arts = []
    for r, lab, c in ((loop.goal_radius, "goal", "k"),
                      (loop.thresholds.sensed, "sensed threshold", "C2"),
                      (loop.thresholds.true, "true threshold", "C3")):
        arts.append(ax.plot(r * np.cos(t), r * np.sin(t), color=c, lw=1.0, label=lab)[0])
    for i in range(traj.paths.shape[0]):
        p = traj.paths[i]
        ok = np.isfinite(p[:, 0])
        arts.append(ax.plot(p[ok, 0], p[ok, 1], lw=0.7, **style)[0])
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("sample trajectories of the sense-or-randomize loop")
    ax.legend(fontsize=7, loc="upper right")
    return PlotHandles(figure=fig, ax=ax, artists=arts)


def plot_time_distribution(results: Sequence[Any], labels: Sequence[str], *, ax: Any = None,
                           **style: Any) -> PlotHandles:
    """Empirical CDFs ``P[T <= k]`` of convergence times.

    Parameters
    ----------
    results : sequence of SimulationResult
        The simulations.
    labels : sequence of str
        One legend label each.
    ax : matplotlib Axes, optional
        Where to draw.
    **style
        Passed to each ``step`` call.

    Returns
    -------
    PlotHandles
    """
    fig, ax = new_axes(ax, figsize=(6.4, 4.0))
    arts = []
    for res, lab in zip(results, labels):
        k, F = res.cdf()
        arts.append(ax.step(k, F, where="post", label=lab, **style)[0])
    ax.set_xscale("log")
    ax.set_xlabel("steps k")
    ax.set_ylabel("P[T ≤ k]")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7)
    return PlotHandles(figure=fig, ax=ax, artists=arts)
