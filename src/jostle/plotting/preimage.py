"""Figures for preimages, sieves, gears and backchaining (thesis figures 1.11, 1.14–1.16).

Every function has the shape ``plot_x(result, *, ax=None, **style) -> PlotHandles``; matplotlib
is imported inside (Agg backend) and ``plt.show()`` is never called.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = [
    "plot_backchain",
    "plot_gear_backlash",
    "plot_gear_outlines",
    "plot_gear_stripes",
    "plot_probability_field",
    "plot_scene",
    "plot_sieve",
]


def _fill(ax: Any, geom: Any, **kw: Any) -> list[Any]:
    from jostle._optional import require

    shapely = require("shapely")

    artists = []
    for part in shapely.get_parts(geom):
        if part.geom_type != "Polygon" or part.is_empty:
            continue
        x, y = part.exterior.xy
        artists.extend(ax.fill(x, y, **kw))
        kw.pop("label", None)
    return artists


def plot_scene(scene: Any, *, ax: Any = None,
               window: tuple[float, float, float, float] | None = None,
               **style: Any) -> PlotHandles:
    """Draw a :class:`~jostle.continuous.preimage.Scene`: C-obstacles grey, the goal green."""
    fig, ax = new_axes(ax, figsize=style.pop("figsize", (8.0, 4.0)))
    arts = _fill(ax, scene.obstacle_geometry, color="0.55", lw=0, label="C-obstacles")
    arts += _fill(ax, scene.goal_geometry.difference(scene.obstacle_geometry), color="#b9e4b9",
                  lw=0, label="goal")
    x0, y0, x1, y1 = window if window is not None else scene.world
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    return PlotHandles(fig, ax, arts)


def plot_sieve(result: Any, *, ax: Any = None, periods: float = 1.5, **style: Any) -> PlotHandles:
    """The configuration-space sieve with its strong preimages shaded (figures 1.15, 1.16).

    Parameters
    ----------
    result : SieveResult
    ax : matplotlib Axes, optional
    periods : float
        Periods shown on each side of the start window.
    """
    x0, x1 = result.params["window"]
    h = result.params["height"]
    b = x1 - x0
    sc = result.scene
    win = (x0 - periods * b, sc.world[1], x1 + periods * b, h * 1.05)
    handles = plot_scene(sc, ax=ax, window=win, **style)
    ax = handles.ax
    arts = _fill(ax, result.preimage.region, color="#4a78c2", alpha=0.55, lw=0,
                 label="strong preimage")
    sx, sy = result.start_region.exterior.xy
    arts += ax.plot(sx, sy, color="k", lw=1, ls="--", label="start strip")
    cone = result.params["cone"]["half_angle_deg"]
    mc = result.monte_carlo
    ttl = (f"sieve: perfect {result.perfect:.3f}, strong-preimage bound "
           f"{result.strong_preimage_bound:.3f}" + (f", Monte Carlo {mc.p:.3f}" if mc else "")
           + f" (cone {cone:g}°)")
    ax.set_title(ttl, fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    ax.set_xlabel("x (configuration space)")
    ax.set_ylabel("y")
    handles.artists.extend(arts)
    return handles


def plot_probability_field(field: Any, *, ax: Any = None, **style: Any) -> PlotHandles:
    """Monte-Carlo success probability from each start (a :class:`ProbabilityField`)."""
    fig, ax = new_axes(ax, figsize=style.pop("figsize", (8.0, 4.0)))
    xs, ys = field.xs, field.ys
    dx = (xs[1] - xs[0]) / 2 if xs.size > 1 else 0.5
    dy = (ys[1] - ys[0]) / 2 if ys.size > 1 else 0.5
    im = ax.imshow(np.ma.masked_invalid(field.p), origin="lower", vmin=0, vmax=1,
                   extent=(xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy), cmap="viridis",
                   aspect="equal", interpolation="nearest")
    fig.colorbar(im, ax=ax, label="P(reach goal)")
    _fill(ax, field.scene.obstacle_geometry, color="0.55", lw=0)
    ax.set_xlim(xs[0] - dx, xs[-1] + dx)
    ax.set_ylim(ys[0] - dy, ys[-1] + dy)
    ax.set_title(f"success probability, {field.n_samples} random velocities per start "
                 f"(cone {math.degrees(field.cone.half_angle):g}°)", fontsize=9)
    return PlotHandles(fig, ax, [im])


def plot_gear_stripes(result: Any, *, ax: Any = None, max_pixels: int = 1024, **style: Any
                      ) -> PlotHandles:
    """The computed success region of two gears on the torus ``[0, 2π)²`` (figure 1.11).

    The period cell of :func:`~jostle.continuous.preimage.gears.analyse_gears` is repeated
    ``n1 × n2`` times (subsampled to at most ``max_pixels`` per axis); one period cell is outlined.
    """
    fig, ax = new_axes(ax, figsize=style.pop("figsize", (5.2, 5.0)))
    n, m = result.model.teeth
    cell = np.asarray(result.mask)
    step = max(1, math.ceil(max(n, m) * cell.shape[0] / max_pixels))
    tiled = np.tile(cell[::step, ::step], (m, n))
    im = ax.imshow(tiled, origin="lower", extent=(0, 2 * math.pi, 0, 2 * math.pi),
                   cmap=style.pop("cmap", "Greys"), vmin=0, vmax=1.3, interpolation="nearest",
                   aspect="auto")
    cw, ch = 2 * math.pi / n, 2 * math.pi / m
    arts: list[Any] = [im]
    arts += ax.plot([0, cw, cw, 0, 0], [0, 0, ch, ch, 0], color="tab:red", lw=1.0,
                    label="period cell (computed)")
    ax.set_xlim(0, 2 * math.pi)
    ax.set_ylim(0, 2 * math.pi)
    ax.set_xlabel(f"α, orientation of gear 1 ({n} teeth)")
    ax.set_ylabel(f"β, orientation of gear 2 ({m} teeth)")
    mod = result.model
    ax.set_title(f"{mod.profile} teeth, backlash {mod.backlash:g} m: p = {result.p:.4f}, "
                 f"{result.stripes} stripes, slope {result.slope:.3g}", fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    return PlotHandles(fig, ax, arts)


def plot_gear_backlash(curves: Any, *, ax: Any = None, **style: Any) -> PlotHandles:
    """Computed ``p`` against the backlash, one curve per profile, with ``b / (π m)``.

    Parameters
    ----------
    curves : mapping of str to (backlash, p, p_se) arrays
        Label → computed points (:func:`~jostle.continuous.preimage.gears.analyse_gears`).
    """
    fig, ax = new_axes(ax, figsize=style.pop("figsize", (5.6, 4.0)))
    arts: list[Any] = []
    bmax = 0.0
    for label, (b, p, se) in curves.items():
        b, p, se = (np.asarray(v, dtype=float) for v in (b, p, se))
        bmax = max(bmax, float(b.max()))
        arts.append(ax.errorbar(b, p, yerr=2 * se, marker="o", ms=3, lw=1, capsize=2,
                                label=label))
    xs = np.linspace(0.0, bmax, 50)
    arts += ax.plot(xs, xs / math.pi, color="0.3", ls="--", lw=1,
                    label="b/(π m): involute conjugate action = 1 − 2·tip")
    ax.set_xlabel("backlash b (modules)")
    ax.set_ylabel("p (success area, collision geometry)")
    ax.set_title("meshing probability per attempt against backlash", fontsize=9)
    ax.legend(fontsize=7)
    return PlotHandles(fig, ax, arts)


def plot_gear_outlines(model: Any, alpha: float, beta: float, *, ax: Any = None, **style: Any
                       ) -> PlotHandles:
    """Both gears' outlines in the meshing zone at the working distance, orientations (α, β)."""
    fig, ax = new_axes(ax, figsize=style.pop("figsize", (5.0, 4.0)))
    a = model.centre_distance
    y = model.zone_half_height()
    g1 = model.outline(0, alpha, teeth=model.zone_teeth(0))
    g2 = model.outline(1, beta, centre=(a, 0.0), teeth=model.zone_teeth(1))
    arts = _fill(ax, g1, color="tab:blue", alpha=0.5, lw=0, label="gear 1")
    arts += _fill(ax, g2, color="tab:orange", alpha=0.5, lw=0, label="gear 2")
    r1 = model.pitch_radius(0)
    ax.set_xlim(r1 - 2.5 * model.module - y / 3, r1 + 2.5 * model.module + y / 3)
    ax.set_ylim(-y, y)
    ax.set_aspect("equal")
    ax.set_title(f"α = {alpha:.3g}, β = {beta:.3g} at the working distance {a:g}", fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    return PlotHandles(fig, ax, arts)


def plot_backchain(result: Any, *, ax: Any = None, max_regions: int = 8, **style: Any
                   ) -> PlotHandles:
    """Chain regions found by backchaining, the start region and the chosen chain or guesses."""
    handles = plot_scene(result.scene, ax=ax, **style)
    ax = handles.ax
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    if result.chain is not None:
        shown = [result.nodes.index(result.chain)]
    elif result.select is not None and result.select.q.size:
        shown = [result.candidates[i] for i in np.flatnonzero(result.select.q > 1e-9)]
    else:
        shown = list(range(1, min(len(result.nodes), max_regions + 1)))
    arts = []
    for k, i in enumerate(shown[:max_regions]):
        node = result.nodes[i]
        lab = " → ".join(f"{d:g}°" for d in node.directions)
        if result.select is not None and result.chain is None and result.select.q.size:
            lab += f" (q={result.select.q[result.candidates.index(i)]:.2f})"
        arts += _fill(ax, node.region, color=cmap(k % 10), alpha=0.35, lw=0, label=lab)
    sx, sy = result.start.exterior.xy
    arts += ax.plot(sx, sy, color="k", lw=1.5, label="start region")
    if result.chain is not None:
        ttl = "guaranteed chain: " + " → ".join(f"{d:g}°" for d in result.chain.directions)
    elif result.select is not None and math.isfinite(result.select.expected_trials):
        ttl = (f"no guaranteed chain; SELECT: success ≥ {result.select.value:.3f} per trial, "
               f"{result.select.expected_trials:.3g} expected trials")
    else:
        ttl = "no guaranteed chain and no covering guess"
    ax.set_title(ttl, fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    handles.artists.extend(arts)
    return handles
