"""Figures of the loops wing: the jamming diagram with a jiggle, success curves, needle and key."""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.plotting import PlotHandles, new_axes

__all__ = ["plot_curve", "plot_jamming", "plot_key", "plot_needle"]


def plot_jamming(drawer: Any, curve: Any = None, *, ax: Any = None, **style: Any) -> PlotHandles:
    """The jamming diagram in Whitney's coordinates, the nominal push and its jiggle box.

    With ``curve`` (an :class:`~jostle.continuous.loops.AmplitudeCurve`) and no ``ax``, a second
    panel shows the success probability against the jiggle scale.
    """
    if ax is None and curve is not None:
        from jostle._optional import require

        require("matplotlib")
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11.0, 4.2), layout="constrained")
        ax, ax2 = fig.subplots(1, 2)
    else:
        fig, ax = new_axes(ax, figsize=(6.0, 4.5))
        ax2 = None
    slot = drawer.slot
    u0 = float(np.tan(np.radians(drawer.push_angle)))
    span = max(2.5 / slot.mu, abs(u0) * 2.0)
    u = np.linspace(-span, span, 801)
    g = slot.boundary(u)
    gm = -slot.boundary(-u)
    top = max(float(np.max(gm[np.abs(u) < span / 2])), drawer.push_moment + drawer.moment_amp) + 2.0
    bot = min(float(np.min(g[np.abs(u) < span / 2])), drawer.push_moment - drawer.moment_amp) - 2.0
    arts = [ax.fill_between(u, bot, np.minimum(g, top), color="#d95f02", alpha=0.35,
                            label="jammed (this contact)"),
            ax.fill_between(u, np.maximum(gm, bot), top, color="#7570b3", alpha=0.35,
                            label="jammed (mirrored contact)")]
    phi = np.radians(drawer.push_angle + drawer.angle_amp * np.array([-1.0, 1.0]))
    ub = np.tan(phi)
    vb = drawer.push_moment + drawer.moment_amp * np.array([-1.0, 1.0])
    arts += ax.plot([ub[0], ub[1], ub[1], ub[0], ub[0]], [vb[0], vb[0], vb[1], vb[1], vb[0]],
                    color="k", lw=1.2, label="jiggle range")
    arts += ax.plot([u0], [drawer.push_moment], "ko", label="nominal push")
    for cu, cv in slot.corners:
        arts += ax.plot([cu], [cv], "s", color="#d95f02", ms=5)
    ax.set_xlim(-span, span)
    ax.set_ylim(bot, top)
    ax.set_xlabel("F_x / F_z")
    ax.set_ylabel("M / (r F_z)")
    ax.set_title(f"jamming diagram: mu={slot.mu:g}, λ={slot.lam:.3g}; p={drawer.p_attempt():.3f}")
    ax.legend(loc="upper left", fontsize=8)
    if ax2 is not None and curve is not None:
        plot_curve(curve, ax=ax2, xlabel="jiggle scale (1 = as given)")
    return PlotHandles(fig, ax, arts)


def plot_curve(curve: Any, *, ax: Any = None, xlabel: str = "amplitude", **style: Any) -> PlotHandles:
    """Per-attempt success probability (left axis) and expected attempts (right) vs amplitude."""
    fig, ax = new_axes(ax)
    arts = ax.plot(curve.amplitude, curve.p, color=style.get("color", "C0"), label="p per attempt")
    arts += ax.plot([curve.best_amplitude], [curve.best_p], "o", color="C3", label="best")
    ax.axhline(curve.p_deterministic, color="0.5", ls=":", label="deterministic action")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success probability per attempt")
    ax.set_ylim(0, 1.02)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"{curve.name}: best p={curve.best_p:.3f} at {curve.best_amplitude:.3g}")
    return PlotHandles(fig, ax, arts)


def plot_needle(needle: Any, *, ax: Any = None, **style: Any) -> PlotHandles:
    """Probability that one attempt threads the eye, against the starting offset."""
    fig, ax = new_axes(ax)
    x = np.linspace(-2.0 * max(abs(needle.start), 1.0), 2.0 * max(abs(needle.start), 1.0), 401)
    arts = ax.plot(x, needle.p_attempt(x), color="C0")
    ax.axvline(needle.start, color="0.5", ls=":", label="start")
    ax.set_xlabel("lateral offset of the thread tip")
    ax.set_ylabel("P(thread on this attempt)")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=8)
    return PlotHandles(fig, ax, arts)


def plot_key(key: Any, *, ax: Any = None, **style: Any) -> PlotHandles:
    """Expected approach time against the oscillation amplitude, with its optimum."""
    fig, ax = new_axes(ax)
    a = np.linspace(0.0, 5.0 * key.sigma, 401)
    t = np.asarray(key.attempt_time(a)) / np.asarray(key.p_attempt(a))
    best_a, best_t = key.best_amplitude()
    arts = ax.plot(a, t, color="C0", label="expected approach time")
    arts += ax.plot([best_a], [best_t], "o", color="C3", label=f"best a={best_a:.3g}")
    ax.axhline(t[0], color="0.5", ls=":", label="straight approach")
    ax.set_xlabel("oscillation amplitude a")
    ax.set_ylabel("expected time to enter the keyhole")
    ax.legend(fontsize=8)
    return PlotHandles(fig, ax, arts)
