"""Figures of the parts wing: stable poses, the squeeze function and plan, the shake loop.

Every function has the shape ``plot_x(data, *, ax=None, **style) -> PlotHandles``, imports
matplotlib inside (Agg backend), creates axes only when none is given and never calls
``plt.show()``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_physics_sweep", "plot_rest_comparison", "plot_resting", "plot_squeeze",
           "plot_tilt_storyboard", "plot_time_to_success"]


def _rot(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.column_stack([c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1]])


def plot_resting(dist: Any, *, ax: Any = None, color: str = "tab:blue") -> PlotHandles:
    """The part drawn resting on each stable edge, with the edge's probability.

    Parameters
    ----------
    dist : RestingDistribution
    ax : matplotlib Axes, optional
    color : str
        Fill colour of the part.
    """
    part = dist.part
    fig, ax = new_axes(ax, figsize=(max(4.0, 1.9 * dist.n_poses), 2.6))
    rel = part.vertices - part.com
    x0 = 0.0
    gap = 0.25 * part.size
    arts: list[Any] = []
    for p in dist.poses:
        ang = math.radians(270.0 - p.down_angle_deg)  # the resting edge's normal points down
        v = _rot(rel, ang)
        c = np.zeros(2)
        shift = np.array([x0 - v[:, 0].min(), -v[:, 1].min()])
        v, c = v + shift, c + shift
        arts.extend(ax.fill(v[:, 0], v[:, 1], color=color, alpha=0.55, lw=1.0, ec="k"))
        arts.append(ax.plot([c[0]], [c[1]], "k+", ms=8)[0])
        arts.append(ax.text(0.5 * (v[:, 0].min() + v[:, 0].max()), -0.12 * part.size,
                            f"pose {p.pose}\np = {p.probability:.3f}", ha="center", va="top",
                            fontsize=8))
        x0 = v[:, 0].max() + gap
    ax.axhline(0.0, color="k", lw=1.5)
    ax.set_aspect("equal")
    ax.set_ylim(-0.45 * part.size, 1.1 * part.size)
    ax.set_axis_off()
    ax.set_title(f"{part.name}: quasi-static resting distribution (+ centre of mass)", fontsize=9)
    return PlotHandles(fig, ax, arts)


def plot_squeeze(plan: Any, *, ax: Any = None, n_orientations: int = 720) -> PlotHandles:
    """Width and squeeze functions over one period (left) and the plan collapsing orientations.

    The right panel shows, after each squeeze of the plan, the orientations (mod the period) that
    ``n_orientations`` evenly spaced initial orientations have reached.
    """
    from jostle.continuous.parts.squeeze import apply_plan
    from jostle.continuous.parts.support import width_function

    s = plan.squeeze
    T = s.period
    fig, ax = new_axes(ax, figsize=(9.0, 3.6))
    if ax.get_subplotspec() is not None:
        gs = ax.get_subplotspec().subgridspec(1, 2)
        ax.remove()
        ax = fig.add_subplot(gs[0])
        ax2 = fig.add_subplot(gs[1])
    else:  # pragma: no cover - axes not from a grid
        ax2 = ax.twinx()
    th = np.linspace(0.0, math.pi, 1000)
    d = width_function(s.part.hull_vertices, th)
    arts = [ax.plot(np.degrees(th), d, color="tab:blue", label="width d(θ)")[0]]
    axr = ax.twinx()
    sv = np.mod(s(th), math.pi)
    arts.append(axr.plot(np.degrees(th), np.degrees(sv), ".", ms=1.5, color="tab:red",
                         label="squeeze s(θ) mod 180°")[0])
    for m in np.mod(s.steps_lo, math.pi):
        ax.axvline(math.degrees(m), color="0.7", lw=0.6)
    ax.set_xlabel("jaw direction in the part frame θ (deg)")
    ax.set_ylabel("width")
    axr.set_ylabel("s(θ) (deg)", color="tab:red")
    ax.set_title(f"{s.part.name}: width and squeeze functions (period {math.degrees(T):.4g}°)",
                 fontsize=9)
    psi = np.linspace(0, 2 * np.pi, n_orientations, endpoint=False)
    ax2.scatter(np.zeros_like(psi), np.degrees(np.mod(psi, T)), s=2, color="0.5")
    for i in range(plan.length):
        out = apply_plan(s, plan.angles[: i + 1], psi)
        u = np.unique(np.round(np.degrees(out), 6))
        arts.append(ax2.scatter(np.full(len(u), i + 1), u, s=18, color="tab:red"))
    ax2.set_xticks(range(plan.length + 1))
    ax2.set_xticklabels(["start"] + [f"{math.degrees(a):.1f}°" for a in plan.angles], fontsize=8)
    ax2.set_xlabel("after the squeeze at (world closing direction)")
    ax2.set_ylabel(f"orientation ψ mod {math.degrees(T):.4g}° (deg)")
    ax2.set_title(f"Goldberg's plan: {plan.length} squeezes, final ψ = "
                  f"{math.degrees(plan.final_orientation):.4g}°", fontsize=9)
    return PlotHandles(fig, ax, arts)


def plot_time_to_success(result: dict[str, Any], *, ax: Any = None) -> PlotHandles:
    """The shake-until-sensed loop: certified CDF of the shakes, its mean and the simulated mean.

    ``result`` is the dictionary of :func:`jostle.commands.parts.shake_analysis`.
    """
    fig, ax = new_axes(ax, figsize=(6.0, 3.6))
    h = result["hard_shake"]
    cdf = np.asarray(h["time_to_success"]["cdf"])
    k = np.arange(len(cdf))
    arts = [ax.step(k, cdf, where="post", color="tab:blue",
                    label="P[sensed within k shakes] (certified engine)")[0]]
    p = h["probability"]
    arts.append(ax.plot(k, 1 - (1 - p) ** k, "o", ms=3, mfc="none", color="k",
                        label="1 - (1 - p)^k (closed form)")[0])
    arts.append(ax.axvline(h["certified"]["value"], color="tab:blue", ls="--",
                           label=f"E[shakes] = {h['certified']['value']:.3f}"))
    arts.append(ax.axvline(h["simulated"]["mean"], color="tab:orange", ls=":",
                           label=f"simulated mean {h['simulated']['mean']:.3f}"))
    mix = result.get("best_mix", {})
    if "expected_from_drop" in mix:
        arts.append(ax.axvline(mix["expected_from_drop"], color="tab:green", ls="-.",
                               label=f"best tap/shake mix {mix['expected_from_drop']:.3f}"))
    ax.set_xlabel("shakes k")
    ax.set_ylabel("probability")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"{result['part']}: shake until pose {result['target']} is sensed "
                 f"(p = {p:.3f}, sensor {result['sensor']})", fontsize=9)
    return PlotHandles(fig, ax, arts)


def plot_physics_sweep(sweep: dict[str, Any], *, ax: Any = None) -> PlotHandles:
    """Total-variation distance between physical and quasi-static distributions vs restitution.

    ``sweep``: ``{"restitution": [...], "curves": {height_label: [tv, ...]},
    "noise": {height_label: [tv0, ...]}, "part": name}``; the bars show ``noise``, the total
    variation sampling alone would give.
    """
    fig, ax = new_axes(ax, figsize=(6.0, 3.6))
    arts = []
    e = np.asarray(sweep["restitution"])
    for label, tv in sweep["curves"].items():
        err = np.asarray(sweep.get("noise", {}).get(label, np.zeros(len(tv))))
        arts.append(ax.errorbar(e, tv, yerr=err, marker="o", ms=3, capsize=2,
                                label=f"drop height {label}"))
    ax.set_xlabel("restitution")
    ax.set_ylabel("total variation vs quasi-static\n(bars: sampling noise alone)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    ax.set_title(f"{sweep['part']}: pymunk drops depart from the quasi-static distribution",
                 fontsize=9)
    return PlotHandles(fig, ax, arts)


def _place_in_tray(part: Any, contact: str, psi: float, W: float, H: float) -> np.ndarray:
    v = part.rotated(math.radians(psi))
    lo, hi = v.min(axis=0), v.max(axis=0)
    x = 0.5 * (W - hi[0] - lo[0])
    y = 0.5 * (H - hi[1] - lo[1])
    walls = tuple(contact)
    if "E" in walls:
        x = W - hi[0]
    if "W" in walls:
        x = -lo[0]
    if "N" in walls:
        y = H - hi[1]
    if "S" in walls:
        y = -lo[1]
    return np.asarray(v + np.array([x, y]))


def plot_tilt_storyboard(result: dict[str, Any], part: Any, *, ax: Any = None) -> PlotHandles:
    """The tilting plan as a storyboard: after each tilt, every state the part may be in.

    ``result`` is the dictionary of :func:`jostle.report.sections.parts.tilt_analysis`; without a
    guaranteed plan the figure says so.
    """
    W, H = result["tray"]
    steps = result.get("storyboard") or []
    k = max(len(steps) - 1, 1)
    fig, ax = new_axes(ax, figsize=(2.0 * k + 0.5, 2.4))
    arts: list[Any] = []
    if not steps:
        arts.append(ax.text(0.5, 0.5, f"{part.name}: no guaranteed tilting plan",
                            ha="center", va="center", transform=ax.transAxes))
        ax.set_axis_off()
        return PlotHandles(fig, ax, arts)
    gap = 0.25 * W
    for i, st in enumerate(steps[1:]):
        x0 = i * (W + gap)
        arts.extend(ax.plot([x0, x0 + W, x0 + W, x0, x0], [0, 0, H, H, 0], color="k", lw=1.0))
        for name in st["knowledge"]:
            contact, psi = name.split("@")
            v = _place_in_tray(part, contact, float(psi), W, H) + np.array([x0, 0.0])
            arts.extend(ax.fill(v[:, 0], v[:, 1], alpha=0.35, ec="k", lw=0.6))
        prev = steps[i]["action"].removeprefix("tilt-")
        arts.append(ax.text(x0 + W / 2, -0.08 * H, f"after tilt {prev}", ha="center", va="top",
                            fontsize=8))
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(f"{part.name}: sensorless tilting plan, {result['tilts']} tilts "
                 f"(all states the part may be in)", fontsize=9)
    return PlotHandles(fig, ax, arts)


def plot_rest_comparison(phys: Any, *, ax: Any = None) -> PlotHandles:
    """Quasi-static probabilities against pymunk frequencies (with 95% intervals), per pose.

    ``phys`` is a :class:`~jostle.continuous.parts.physics.PhysicalDistribution`.
    """
    fig, ax = new_axes(ax, figsize=(6.0, 3.4))
    qs = phys.quasi_static
    k = np.arange(qs.n_poses)
    ci = np.asarray(phys.ci95)
    pr = phys.probabilities
    arts = [ax.bar(k - 0.2, qs.probabilities, width=0.4, label="quasi-static (exact)"),
            ax.bar(k + 0.2, pr, width=0.4, label=f"pymunk ({phys.n_drops} drops)",
                   yerr=np.maximum(0.0, np.vstack([pr - ci[:, 0], ci[:, 1] - pr])), capsize=3)]
    ax.set_xticks(k)
    ax.set_xticklabels([f"pose {p.pose}\n{p.down_angle_deg:.0f}°" for p in qs.poses], fontsize=8)
    ax.set_ylabel("probability")
    ax.legend(fontsize=7)
    pp = phys.params
    ax.set_title(f"{qs.part.name}: restitution {pp.restitution:g}, friction {pp.friction:g}, "
                 f"height {pp.height:g} (TV {phys.total_variation:.3f})", fontsize=9)
    return PlotHandles(fig, ax, arts)
