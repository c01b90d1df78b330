"""Figures of the navigation wing: the world, its potential and traps, runs, and convergence curves."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_eta_curve", "plot_world"]


def plot_world(params: Any, *, paths: Sequence[np.ndarray] = (), trap: np.ndarray | None = None,
               ax: Any = None, show_potential: bool = True, **style: Any) -> PlotHandles:
    """The world (obstacles black), the potential's contours, its local minima, traps and paths.

    ``trap`` is a bool raster of trap cells (from the discretised task's analysis) drawn in red.
    """
    fig, ax = new_axes(ax, figsize=(6.0, 6.0))
    world = params.world
    h, w = world.shape
    img = np.ones((h, w, 3))
    img[~world.free] = 0.1
    img[world.goal] = (0.2, 0.7, 0.3)
    if trap is not None:
        img[trap & world.free] = (1.0, 0.75, 0.7)
    arts = [ax.imshow(img, origin="upper", extent=(0, w, h, 0), interpolation="nearest")]
    if show_potential:
        u = np.where(np.isfinite(params.fields.potential), params.fields.potential, np.nan)
        arts.append(ax.contour(np.arange(w) + 0.5, np.arange(h) + 0.5, u, levels=20, linewidths=0.5,
                               colors="0.55"))
    mr, mc = np.nonzero(params.fields.minima)
    arts += ax.plot(mc + 0.5, mr + 0.5, "x", color="C3", ms=6, label="local minima of U")
    for k, p in enumerate(paths):
        arts += ax.plot(p[:, 1], p[:, 0], lw=0.9, color=f"C{k % 10}", alpha=0.85)
    arts += ax.plot([world.start[1]], [world.start[0]], "o", color="C0", ms=6, label="start")
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_title(f"{world.name}: {params.strategy}")
    ax.legend(loc="lower right", fontsize=8)
    return PlotHandles(fig, ax, arts)


def plot_eta_curve(etas: Sequence[float], means: Sequence[float], lo: Sequence[float],
                   hi: Sequence[float], success: Sequence[float], *, ax: Any = None,
                   analysed: Sequence[float] | None = None, **style: Any) -> PlotHandles:
    """Mean steps to the goal (with 95% CIs) and success rate against the noise amplitude."""
    fig, ax = new_axes(ax)
    e = np.asarray(etas, dtype=np.float64)
    m = np.asarray(means, dtype=np.float64)
    arts = [ax.fill_between(e, lo, hi, color="C0", alpha=0.25)]
    arts += ax.plot(e, m, "o-", color="C0", label="simulated mean steps (>= when censored)")
    if analysed is not None:
        arts += ax.plot(e, analysed, "s--", color="C2", label="discretised task (certified)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("noise amplitude η (slope of the well = 1)")
    ax.set_ylabel("steps to the goal")
    ax2 = ax.twinx()
    arts += ax2.plot(e, success, ":", color="C3", label="success rate")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("success within the horizon", color="C3")
    ax.legend(loc="upper center", fontsize=8)
    return PlotHandles(fig, ax, arts)
