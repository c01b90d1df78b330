"""Figures of the camera-guided peg-in-hole (thesis ch. 1.1, figures 1.3-1.7).

Every function has the shape ``plot_x(data, *, ax=None, **style) -> PlotHandles``, imports
matplotlib inside (Agg backend), creates axes only when none is given and never calls
``plt.show()``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_comparison", "plot_histograms", "plot_scene", "plot_start_plane",
           "plot_trajectories"]

_KIND_COLOURS = {"sensed": "tab:blue", "random": "tab:orange", "fallback": "tab:red",
                 "spiral": "tab:purple"}


def _hole_outline(ax: Any, params: Any, **kw: Any) -> Any:
    hx, hy = params.hole_w / 2.0, params.hole_h / 2.0
    (line,) = ax.plot([hx, -hx, -hx, hx, hx], [hy, hy, -hy, -hy, hy], color="k", lw=1.2, **kw)
    return line


def plot_scene(params: Any, pose: Any, *, ax: Any = None, rng: Any = 0) -> PlotHandles:
    """The scene seen from above: hole, peg, its shadow, the lit region and the extracted edges.

    Parameters
    ----------
    params : PegParams
    pose : array_like, shape (3,)
        Peg pose ``(x, y, theta)`` (mm, mm, rad).
    ax : matplotlib Axes, optional
    rng : seed for the edge noise of the reading shown.

    Returns
    -------
    PlotHandles
    """
    from jostle._rng import as_generator
    from jostle.continuous.peg.geometry import (
        extract_edges,
        peg_corners,
        shadow_shapely,
        visible_region_shapely,
    )
    from jostle.continuous.peg.model import camera_reading

    fig, ax = new_axes(ax, figsize=(6.0, 4.5))
    pose = np.asarray(pose, dtype=np.float64).reshape(1, 3)
    arts: list[Any] = [_hole_outline(ax, params, label="hole")]
    vis = visible_region_shapely(params.rect, pose[0], params.camera, params.peg_height)
    geoms = getattr(vis, "geoms", [vis])
    first = True
    for g in geoms:
        if g.is_empty or not hasattr(g, "exterior"):
            continue
        x, y = g.exterior.xy
        arts.append(ax.fill(x, y, color="gold", alpha=0.6, lw=0,
                            label="visible (lit) hole" if first else None)[0])
        first = False
    hull = shadow_shapely(params.rect, pose[0], params.camera, params.peg_height)
    hx_, hy_ = hull.exterior.xy
    arts.append(ax.fill(hx_, hy_, color="0.5", alpha=0.35, lw=0, label="peg as imaged")[0])
    c = peg_corners(params.rect, pose)[0]
    arts.append(ax.plot(*np.vstack([c, c[:1]]).T, color="tab:green", lw=1.5,
                        label="peg footprint")[0])
    edges = extract_edges(params.rect, pose, params.camera, params.peg_height)
    first = True
    for j in range(10):
        if edges.length[0, j] < params.min_edge_length:
            continue
        p0, p1 = edges.p0[0, j], edges.p1[0, j]
        arts.append(ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color="tab:red", lw=2.5,
                            label="extracted edges" if first else None)[0])
        first = False
    reading = camera_reading(params, pose, rng=as_generator(rng))
    if bool(reading.valid[0]):
        m = reading.motion[0]
        arts.append(ax.annotate("", xy=(pose[0, 0] + m[0], pose[0, 1] + m[1]),
                                xytext=(pose[0, 0], pose[0, 1]),
                                arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 2}))
        status = (f"reading: suggested motion ({m[0]:.2f}, {m[1]:.2f}) mm, "
                  f"{math.degrees(m[2]):.2f} deg")
    else:
        status = "no useful reading"
    d = np.array([params.camera_x, params.camera_y])
    d = 22.0 * d / max(float(np.hypot(*d)), 1e-9)
    arts.append(ax.annotate("camera", xy=(d[0], d[1]), xytext=(0.8 * d[0], 0.8 * d[1]),
                            arrowprops={"arrowstyle": "->", "color": "0.3"}, color="0.3"))
    ax.set_aspect("equal")
    ax.set_xlim(-30, 30)
    ax.set_ylim(-22, 22)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"pose ({pose[0, 0]:.1f}, {pose[0, 1]:.1f}) mm, "
                 f"{math.degrees(pose[0, 2]):.1f} deg: {status}", fontsize=8)
    ax.legend(fontsize=7, loc="lower left")
    return PlotHandles(fig, ax, arts)


def plot_trajectories(trajectories: Any, params: Any, *, ax: Any = None) -> PlotHandles:
    """Sample runs in the plane, each motion coloured by its kind (sensed / random / ...)."""
    fig, ax = new_axes(ax, figsize=(5.5, 5.0))
    arts: list[Any] = [_hole_outline(ax, params)]
    seen: set[str] = set()
    for tr in trajectories:
        p = np.asarray(tr.poses)
        arts.append(ax.plot(p[0, 0], p[0, 1], "ko", ms=3)[0])
        for i, kind in enumerate(tr.kinds):
            col = _KIND_COLOURS.get(kind, "k")
            arts.append(ax.plot(p[i:i + 2, 0], p[i:i + 2, 1], color=col, lw=1.0,
                                label=kind if kind not in seen else None)[0])
            seen.add(kind)
        marker = "g*" if tr.outcome == "inserted" else "rx"
        arts.append(ax.plot(p[-1, 0], p[-1, 1], marker, ms=7)[0])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("sample runs: motions coloured by kind (black dots: starts)", fontsize=9)
    if seen:
        ax.legend(fontsize=8)
    return PlotHandles(fig, ax, arts)


def plot_start_plane(trials: Any, *, ax: Any = None, bins: int = 24) -> PlotHandles:
    """Start positions binned, coloured by mean motions to insertion (figure 1.7's regions)."""
    fig, ax = new_axes(ax, figsize=(5.8, 5.0))
    ins = np.asarray(trials.inserted)
    xy = np.asarray(trials.start)[ins, :2]
    m = np.asarray(trials.motions)[ins].astype(np.float64)
    r = trials.params.start_radius
    edges = np.linspace(-r, r, bins + 1)
    s, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=[edges, edges], weights=m)
    c, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=[edges, edges])
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(c > 0, s / np.maximum(c, 1), np.nan)
    finite = mean[np.isfinite(mean)]
    vmax = float(np.percentile(finite, 95)) if finite.size else None
    im = ax.pcolormesh(edges, edges, mean.T, cmap="viridis", shading="flat", vmax=vmax)
    fig.colorbar(im, ax=ax, label="mean motions to insertion (clipped at the 95th percentile)")
    _hole_outline(ax, trials.params)
    ax.axhline(0, color="w", lw=0.6)
    ax.axvline(0, color="w", lw=0.6)
    p = trials.params
    d = np.array([p.camera_x, p.camera_y])
    d = 0.9 * r * d / max(float(np.hypot(*d)), 1e-9)
    ax.annotate("to camera", xy=(d[0], d[1]), xytext=(0.5 * d[0], 0.5 * d[1]), color="w",
                arrowprops={"arrowstyle": "->", "color": "w"})
    ax.set_aspect("equal")
    ax.set_xlabel("start x (mm)")
    ax.set_ylabel("start y (mm)")
    ax.set_title("mean motions by start position", fontsize=9)
    return PlotHandles(fig, ax, [im])


def plot_histograms(experiment: Any, *, ax: Any = None, max_motions: int = 60) -> PlotHandles:
    """Histograms of motions to insertion per start quadrant."""
    fig, ax = new_axes(ax, figsize=(6.0, 4.0))
    tr = experiment.trials
    bins = np.arange(0.5, max_motions + 1.5, 1.0)
    arts: list[Any] = []
    for q in range(1, 5):
        sel = (tr.start_quadrant == q) & tr.inserted
        st = experiment.quadrants[f"Q{q}"]
        h = ax.hist(np.minimum(tr.motions[sel], max_motions), bins=bins, histtype="step",
                    density=True, lw=1.4, label=f"Q{q}: mean {st.mean_motions:.1f}")
        arts.append(h[2][0])
    ax.set_xlabel(f"motions to insertion (recognition included; last bin >= {max_motions})")
    ax.set_ylabel("fraction of runs")
    ax.legend(fontsize=8)
    ax.set_title("motions per start quadrant", fontsize=9)
    return PlotHandles(fig, ax, arts)


def plot_comparison(comparison: Any, *, ax: Any = None) -> PlotHandles:
    """Mean motions (log scale) and the share never inserted, per strategy."""
    fig, ax = new_axes(ax, figsize=(7.0, 4.0))
    labels = list(comparison.results)
    means = [comparison.results[k].overall_mean for k in labels]
    never = [float((comparison.results[k].trials.outcome != 0).mean()) for k in labels]
    x = np.arange(len(labels))
    bars = ax.bar(x, means, color="tab:blue")
    ax.set_yscale("log")
    ax.set_ylabel("mean motions (inserted runs)")
    ax.set_xticks(x, labels, rotation=20, fontsize=8)
    for xi, m, nv in zip(x, means, never):
        ax.text(xi, m, f"{m:.1f}\n{100 * nv:.0f}% never", ha="center", va="bottom", fontsize=7)
    ax.set_title("strategies on the same simulator and starts", fontsize=9)
    return PlotHandles(fig, ax, list(bars))
