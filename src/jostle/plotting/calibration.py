"""Sensitivity figures of calibrated parameters: each prediction against the parameter.

Every function has the shape ``plot_x(result, *, ax=None, **style) -> PlotHandles`` (here the
figure has two panels, so ``ax`` is a pair), creates an Agg figure only when no axes are given and
never calls ``plt.show()``.  The sweeps come from :mod:`jostle.report.calibration`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jostle.plotting import PlotHandles

__all__ = ["plot_peg_sensitivity", "plot_plane_sensitivity"]


def _two_axes(ax: Any, figsize: tuple[float, float]) -> tuple[Any, Any, Any]:
    if ax is not None:
        a1, a2 = ax
        return a1.figure, a1, a2
    from jostle._optional import require

    require("matplotlib").use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    return fig, a1, a2


def plot_peg_sensitivity(sweep: Any, *, gain: float, others: tuple[float, float] | None = None,
                         markov: tuple[float, float] | None = None, ax: Any = None,
                         **style: Any) -> PlotHandles:
    """The peg's predictions against the sensed gain, the calibration target beside them.

    Parameters
    ----------
    sweep : PegGainSweep
        From :func:`jostle.report.calibration.peg_gain_sweep`.
    gain : float
        The calibrated value used by the report, marked.
    others, markov : (value, tolerance), optional
        The thesis's figures for the slower quadrants and the Markov estimate, drawn as bands.
    ax : pair of matplotlib Axes, optional
    **style
        Passed to the curves' ``plot``.

    Returns
    -------
    PlotHandles
        ``ax`` is the pair (calibration panel, predictions panel).
    """
    fig, a1, a2 = _two_axes(ax, (10.0, 4.0))
    g = sweep.gains
    arts = [a1.plot(g, sweep.fast, "o-", color="C0",
                    label="mean motions from the fast quadrant", **style)[0]]
    a1.fill_between(g, sweep.fast_lo, sweep.fast_hi, color="C0", alpha=0.2, lw=0)
    a1.axhline(sweep.target, color="k", ls="--", lw=1, label=f"thesis: about {sweep.target:g}")
    a1.axvline(gain, color="C3", ls=":", label=f"calibrated gain {gain:g}")
    a1.axvline(sweep.fit.optimum, color="C3", lw=0.6, alpha=0.6,
               label=f"fit optimum {sweep.fit.optimum:.3f}")
    a1.set_xlabel("sensed gain (fraction of the suggested motion commanded)")
    a1.set_ylabel("mean motions")
    a1.set_title("calibration: the fast quadrant (target)")
    a1.legend(fontsize=7)
    arts.append(a2.plot(g, sweep.others, "s-", color="C1",
                        label="other quadrants (simulated)", **style)[0])
    a2.fill_between(g, sweep.others_lo, sweep.others_hi, color="C1", alpha=0.2, lw=0)
    if np.isfinite(sweep.markov_others).any():
        arts.append(a2.plot(g, sweep.markov_others, "^-", color="C2",
                            label="Markov estimate, other quadrants", **style)[0])
    for val, col, lab in ((others, "C1", "thesis: about"), (markov, "C2", "thesis Markov:")):
        if val is not None:
            a2.axhspan(val[0] - val[1], val[0] + val[1], color=col, alpha=0.08)
            a2.axhline(val[0], color=col, ls="--", lw=1, label=f"{lab} {val[0]:g} ± {val[1]:g}")
    a2.axvline(gain, color="C3", ls=":", label=f"calibrated gain {gain:g}")
    a2.set_xlabel("sensed gain")
    a2.set_ylabel("mean motions")
    a2.set_title("predictions against the gain")
    a2.legend(fontsize=7)
    fig.suptitle(f"Peg-in-hole: sensitivity to the calibrated gain ({sweep.n_episodes} runs per "
                 f"gain, common seed {sweep.seed})", fontsize=10)
    return PlotHandles(figure=fig, ax=(a1, a2), artists=arts)


def plot_plane_sensitivity(sweep: Any, *, step: float, target: float, target_tol: float = 0.0,
                           optimum: float | None = None, ax: Any = None,
                           **style: Any) -> PlotHandles:
    """The planar loop's a0 (calibration target) and passage times (predictions) against ``L``.

    Parameters
    ----------
    sweep : PlaneStepSweep
        From :func:`jostle.report.calibration.plane_step_sweep`.
    step : float
        The calibrated step used by the report, marked.
    target, target_tol : float
        The thesis's a0 and the claim's tolerance (a band).
    optimum : float, optional
        The fit's raw root, marked.
    ax : pair of matplotlib Axes, optional
    **style
        Passed to the curves' ``plot``.

    Returns
    -------
    PlotHandles
        ``ax`` is the pair (a0 panel, predictions panel).
    """
    fig, a1, a2 = _two_axes(ax, (10.0, 4.0))
    L = sweep.steps
    arts = []
    for i, (mo, v) in enumerate(sweep.a0.items()):
        arts.append(a1.plot(L, v, "o-" if mo == "direction" else "s--", color=f"C{i}",
                            label=f"a0, {mo} law" + (" (the model's)" if mo == "direction"
                                                     else ""), **style)[0])
    if target_tol > 0:
        a1.axhspan(target - target_tol, target + target_tol, color="k", alpha=0.07)
    a1.axhline(target, color="k", ls="--", lw=1, label=f"thesis: a0 ≈ {target:g}")
    a1.axvline(step, color="C3", ls=":", label=f"calibrated L = {step:g}")
    if optimum is not None:
        a1.axvline(optimum, color="C3", lw=0.6, alpha=0.6, label=f"fit root {optimum:.4f}")
    a1.set_xscale("log")
    a1.set_xlabel("step L")
    a1.set_ylabel("a0 (zero of the expected radial velocity)")
    a1.set_title("calibration: a0 (target)")
    a1.legend(fontsize=7)
    for j, gr in enumerate(sweep.goals):
        arts.append(a2.plot(L, sweep.diffusion_time[:, j], "o-", color=f"C{j}",
                            label=f"goal radius {gr:g}", **style)[0])
    a2.axvline(step, color="C3", ls=":", label=f"calibrated L = {step:g}")
    a2.set_xscale("log")
    a2.set_yscale("log")
    a2.set_xlabel("step L")
    a2.set_ylabel(f"expected steps from {sweep.start:g} (radial diffusion)")
    a2.set_title("predictions: convergence times against L")
    a2.legend(fontsize=7)
    fig.suptitle("Planar loop: sensitivity to the calibrated step L (thresholds "
                 f"{sweep.thresholds[0]:.2f} and {sweep.thresholds[1]:.2f} do not depend on L)",
                 fontsize=10)
    return PlotHandles(figure=fig, ax=(a1, a2), artists=arts)
