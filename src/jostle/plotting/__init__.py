"""Plotting (matplotlib, optional extra ``plot``), imported lazily inside each function.

Every plotting function has the shape ``plot_x(result, *, ax=None, **style) -> PlotHandles``: it
creates axes only when none is given and never calls ``plt.show()``.  Topic modules:
``jostle.plotting.discrete`` (time to success, expected steps), ``jostle.plotting.plane``,
``jostle.plotting.peg``, ``jostle.plotting.preimage``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["PlotHandles", "new_axes", "save_figure"]


@dataclass
class PlotHandles:
    """What a plotting function returns: the figure, the axes and the artists it drew."""

    figure: Any
    ax: Any
    artists: list[Any] = field(default_factory=list)


def new_axes(ax: Any = None, *, figsize: tuple[float, float] = (6.0, 4.0)) -> tuple[Any, Any]:
    """Return ``(figure, ax)``: the given axes' figure, or a new Agg figure when ``ax`` is None."""
    from jostle._optional import require

    mpl = require("matplotlib")
    if ax is not None:
        return ax.figure, ax
    mpl.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot(1, 1, 1)


def save_figure(fig: Any, path: Any, *, dpi: int = 110) -> None:
    """Save ``fig`` as PNG at ``path`` atomically (temporary file, then replace)."""
    import io

    from jostle._atomic import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write_bytes(path, buf.getvalue())
