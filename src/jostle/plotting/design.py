"""Landscape figures of design problems (issue 16): the objective over the designs, the optimum marked."""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_landscape"]


def plot_landscape(result: Any, *, ax: Any = None, **style: Any) -> PlotHandles:
    """The objective against the varied parameters of a :class:`~jostle.design.DesignResult`.

    One numeric parameter: a line (error bars for Monte-Carlo points) with the optimum marked;
    two: a scatter coloured by value; otherwise (categorical, partitions): one bar per design.
    """
    fig, ax = new_axes(ax, figsize=style.pop("figsize", (6.4, 4.2)))
    land = list(result.landscape)
    names = [n for n in land[0].params if len({repr(p.params[n]) for p in land}) > 1] if land else []
    numeric = [n for n in names if all(isinstance(p.params[n], int | float) for p in land)]
    vals = np.array([p.value for p in land], dtype=np.float64)
    best = result.best_params
    arts: list[Any] = []
    title = f"{result.problem}: best {result.objective} = {result.best_value:.4g}"
    if len(names) == 1 and len(numeric) == 1:
        n = numeric[0]
        x = np.array([float(p.params[n]) for p in land])
        order = np.argsort(x, kind="stable")
        se = np.array([np.nan if p.se is None else p.se for p in land])
        if np.isfinite(se).any():
            arts.append(ax.errorbar(x[order], vals[order], yerr=1.96 * np.nan_to_num(se[order]),
                                    fmt="o-", ms=3, color="C0", capsize=2, label="designs (±95%)"))
        else:
            arts += ax.plot(x[order], vals[order], "o-", ms=3, color="C0", label="designs")
        arts += ax.plot([float(best[n])], [result.best_value], "*", ms=14, color="C3", ls="none",
                        label="optimum")
        ax.set_xlabel(n)
    elif len(numeric) == 2 and len(names) == 2:
        xn, yn = numeric
        x = np.array([float(p.params[xn]) for p in land])
        y = np.array([float(p.params[yn]) for p in land])
        finite = np.isfinite(vals)
        sc = ax.scatter(x[finite], y[finite], c=vals[finite], s=40, cmap=style.get("cmap", "viridis"))
        fig.colorbar(sc, ax=ax, label=result.objective)
        arts += [sc]
        arts += ax.plot([float(best[xn])], [float(best[yn])], "*", ms=16, color="C3", mec="k",
                        ls="none", label="optimum")
        ax.set_xlabel(xn)
        ax.set_ylabel(yn)
        ax.legend(loc="best", fontsize=8)
        ax.set_title(title, fontsize=10)
        return PlotHandles(fig, ax, arts)
    else:
        def short(text: str, limit: int = 44) -> str:
            return text if len(text) <= limit else text[: limit - 1] + "…"

        labels = [short("; ".join(str(p.params[n]) for n in names) or "(one design)") for p in land]
        order = np.argsort(vals if result.sense == "min" else -vals, kind="stable")[:15]
        colors = ["C3" if land[i].params == best else "C0" for i in order]
        arts.append(ax.barh(range(len(order)), vals[order], color=colors))
        ax.set_yticks(range(len(order)))
        ax.set_yticklabels([labels[i] for i in order], fontsize=7)
        ax.invert_yaxis()
        ax.set_xlabel(result.objective)
        if result.lower_bound is not None and np.isfinite(result.lower_bound):
            ax.axvline(result.lower_bound, color="0.4", ls=":", label="proven bound")
            ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
        ax.set_title(title, fontsize=9)
        return PlotHandles(fig, ax, arts)
    ax.set_ylabel(result.objective)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=10)
    return PlotHandles(fig, ax, arts)
