"""Plots of discrete analyses: time-to-success curves and expected steps per state."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_expected_steps", "plot_time_to_success"]


def plot_time_to_success(result: Any, *, ax: Any = None, label: str | None = None,
                         **style: Any) -> PlotHandles:
    """Step plot of P[T <= k] (a TimeToSuccess), with the mean marked when finite."""
    fig, ax = new_axes(ax)
    k = np.arange(len(result.cdf))
    (line,) = ax.step(k, result.cdf, where="post",
                      label=label or f"{result.kind} ({result.adversary})", **style)
    arts = [line]
    if np.isfinite(result.mean):
        arts.append(ax.axvline(result.mean, color=line.get_color(), ls=":", lw=1))
    ax.set_xlabel("robot steps k")
    ax.set_ylabel("P[goal reached within k steps]")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    return PlotHandles(fig, ax, arts)


def plot_expected_steps(xs: Sequence[float], curves: dict[str, Sequence[float]], *,
                        ax: Any = None, logy: bool = False, xlabel: str = "state",
                        ylabel: str = "expected steps", markers: dict[str, Any] | None = None
                        ) -> PlotHandles:
    """Expected steps per state for several models (lines), with optional reference markers."""
    fig, ax = new_axes(ax)
    arts = []
    for name, ys in curves.items():
        (ln,) = ax.plot(xs, ys, "-", label=name)
        arts.append(ln)
    for name, ys in (markers or {}).items():
        arts.append(ax.plot(xs, ys, "o", ms=4, mfc="none", label=name)[0])
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return PlotHandles(fig, ax, arts)
