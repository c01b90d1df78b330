"""Figures of learned tasks: the confidence band on expected steps against the data size."""

from __future__ import annotations

import math
from typing import Any

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_peg_band"]

_COLORS = {"weissman": "tab:blue", "clopper-pearson": "tab:orange"}


def plot_peg_band(study: Any, *, ax: Any = None, ymax: float | None = None) -> PlotHandles:
    """Point Markov estimate and the certified band of expected motions against N runs.

    Parameters
    ----------
    study : PegLearningStudy
    ax : matplotlib Axes, optional
    ymax : float, optional
        Top of the axis (infinite upper ends are drawn as arrows at the top).

    Returns
    -------
    PlotHandles
    """
    fig, ax = new_axes(ax, figsize=(6.5, 4.2))
    arts: list[Any] = []
    first = next(iter(study.bands.values()))
    ns = [b.n_runs for b in first]
    finite_up = [b.upper for v in study.bands.values() for b in v if math.isfinite(b.upper)]
    top = ymax if ymax is not None else max(3 * study.reference_mean,
                                            min(max(finite_up, default=60.0), 80.0))
    for k, (name, bands) in enumerate(study.bands.items()):
        c = _COLORS.get(name, f"C{k}")
        x = [b.n_runs * (1.0 + 0.06 * (k - 0.5)) for b in bands]
        lo = [b.lower for b in bands]
        hi = [min(b.upper, top) for b in bands]
        arts.append(ax.vlines(x, lo, hi, colors=c, lw=3, alpha=0.8,
                              label=f"{100 * study.confidence:g}% band ({name})"))
        for xi, b in zip(x, bands, strict=True):
            if not math.isfinite(b.upper):
                arts.append(ax.annotate("", xy=(xi, top), xytext=(xi, top * 0.85),
                                        arrowprops={"arrowstyle": "->", "color": c}))
    arts.append(ax.plot(ns, [b.point for b in first], "ko-", ms=4, label="point Markov estimate")[0])
    arts.append(ax.plot(ns, [b.sim_mean for b in first], "s", color="tab:green", ms=4,
                        label="same runs' mean motions")[0])
    arts.append(ax.axhline(study.reference_mean, color="tab:green", lw=1, ls="--",
                           label=f"mean of {study.reference_runs:,} independent runs"))
    arts.append(ax.axhline(study.reference_markov, color="k", lw=0.8, ls=":",
                           label="Markov estimate of those runs"))
    ax.set_xscale("log")
    ax.set_ylim(0, top)
    ax.set_xlabel("runs logged (N)")
    ax.set_ylabel("expected motions to insertion")
    ax.set_title("Peg-in-hole learned from N runs: worst and best case at the stated level")
    ax.legend(fontsize=7, loc="upper right")
    return PlotHandles(fig, ax, arts)
