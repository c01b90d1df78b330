"""The report's calibration fits: each calibrated parameter fitted to its thesis figure, by code.

Two parameters of the continuous models are calibrated (declared in the models with their cached
fit, :class:`jostle.calibration.Calibrated`):

- the peg-in-hole's ``sensed_gain`` (:data:`jostle.continuous.peg.model.SENSED_GAIN`), fitted
  by :func:`fit_sensed_gain` so that the mean motions from the fast quadrant come as close as the
  model allows to the thesis's "about 3" (thesis-ch1.txt L806-809);
- the planar loop's step ``L`` (:data:`jostle.continuous.plane.model.STEP`), fitted by
  :func:`fit_plane_step` so that the zero ``a0`` of the expected radial velocity is the thesis's
  "approximately 3" (figure 1.9).

Each fit also yields its *sensitivity sweep*: every prediction of the section as a function of
the parameter over the searched range (:class:`PegGainSweep`, :class:`PlaneStepSweep`), drawn by
:mod:`jostle.plotting.calibration`.  The targets are passed in by the caller (the report's
claims); nothing here types in a thesis number.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from jostle.calibration import Calibrated, Fit, GridFit, grid_search, round_to

__all__ = [
    "PEG_GAIN_GRID",
    "PegGainSweep",
    "PlaneStepSweep",
    "fit_plane_step",
    "fit_sensed_gain",
    "peg_gain_sweep",
    "plane_step_sweep",
]

#: The gains searched for the peg: 0.60, 0.65, ..., 1.00 (1 = the full suggested motion).
PEG_GAIN_GRID: tuple[float, ...] = tuple(round(0.6 + 0.05 * i, 2) for i in range(9))
_PEG_RESOLUTION = 0.05
_PLANE_RESOLUTION = 0.05
_PLANE_BRACKET = (0.01, 10.0)


def _peg_target() -> float:
    from jostle.report.sections.peg import CLAIMS

    v = CLAIMS["fast"].value
    assert v is not None
    return float(v)


def _plane_target() -> float:
    from jostle.report.sections.plane import CLAIMS

    v = CLAIMS["a0"].value
    assert v is not None
    return float(v)


# --- peg-in-hole: the sensed gain ---------------------------------------------------------------


def _markov_others(exp: Any, fast_quadrant: int) -> float:
    """The Markov chain's expected motions averaged over starts outside the fast quadrant."""
    mk = exp.markov
    if mk is None:
        return math.nan
    tr = exp.trials
    w = np.array([np.sum(tr.start_quadrant == q) for q in range(1, 5)], dtype=np.float64)
    w[fast_quadrant - 1] = 0.0
    return float(np.sum(w * mk.expected) / max(w.sum(), 1.0))


@dataclass(frozen=True, eq=False)
class PegGainSweep:
    """The peg experiment over a grid of sensed gains, with common random numbers.

    Every gain runs the same ``n_episodes`` runs from the same seed, so starts and calibration
    biases are shared and differences between gains are not sampling noise of the starts.

    Attributes
    ----------
    gains : ndarray
    fast, fast_lo, fast_hi : ndarray
        Mean motions from the quadrant opposite the camera (the calibration target) and its
        95% interval, per gain.
    others, others_lo, others_hi : ndarray
        Mean motions from the other three quadrants (a prediction).
    markov_others : ndarray
        The quadrant chain's estimate for starts outside the fast quadrant (a prediction).
    overall : ndarray
        Mean motions over all inserted runs.
    fastest : list of str
        The fastest quadrant per gain (a prediction: the one opposite the camera).
    target : float
        The thesis's figure the fit aims at.
    fit : GridFit
        The search on ``(fast - target)^2``.
    n_episodes, seed : int
    experiments : dict of float to PegExperiment
        The experiment at each gain (the report reuses the one at the calibrated value).
    """

    gains: np.ndarray
    fast: np.ndarray
    fast_lo: np.ndarray
    fast_hi: np.ndarray
    others: np.ndarray
    others_lo: np.ndarray
    others_hi: np.ndarray
    markov_others: np.ndarray
    overall: np.ndarray
    fastest: list[str]
    target: float
    fit: GridFit
    n_episodes: int
    seed: int
    experiments: dict[float, Any]

    def calibrated(self, *, note: str = "") -> Calibrated:
        """The fit as a :class:`Calibrated` record (value: the optimum rounded to 0.05)."""
        f = self.fit
        fit = Fit(method=f.method + " (common random numbers across gains)",
                  range=(float(self.gains[0]), float(self.gains[-1])),
                  objective=f"(mean motions from the fast quadrant - {self.target:g})^2",
                  objective_value=f.objective_value, evaluations=f.evaluations,
                  optimum=round(f.optimum, 6), resolution=_PEG_RESOLUTION, seed=self.seed,
                  budget=f"{self.n_episodes} runs per gain")
        return Calibrated(name="sensed_gain", value=fit.value,
                          target="ch1.1/fast-quadrant-motions", fit=fit,
                          fitter="jostle.report.calibration:fit_sensed_gain",
                          model="jostle.continuous.peg.model.PegParams.sensed_gain", note=note)

    def at(self, gain: float) -> Any:
        """The experiment at ``gain`` (one of the grid's), or None."""
        for g, e in self.experiments.items():
            if math.isclose(g, gain, abs_tol=1e-9):
                return e
        return None

    def rows(self) -> list[list[Any]]:
        """Table rows (header first): the predictions against the gain."""
        out: list[list[Any]] = [["sensed gain", "fast quadrant (calibration target)",
                                 "(fast - target)^2", "others (prediction)",
                                 "Markov, others (prediction)", "overall", "fastest"]]
        for i, g in enumerate(self.gains):
            out.append([float(g), round(float(self.fast[i]), 3),
                        round(float(self.fit.values[i]), 4), round(float(self.others[i]), 2),
                        round(float(self.markov_others[i]), 2),
                        round(float(self.overall[i]), 2), self.fastest[i]])
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"gains": self.gains.tolist(), "fast": self.fast.tolist(),
                "fast_ci95": [self.fast_lo.tolist(), self.fast_hi.tolist()],
                "others": self.others.tolist(),
                "others_ci95": [self.others_lo.tolist(), self.others_hi.tolist()],
                "markov_others": self.markov_others.tolist(), "overall": self.overall.tolist(),
                "fastest": self.fastest, "objective": self.fit.values.tolist(),
                "target": self.target, "optimum": self.fit.optimum,
                "n_episodes": self.n_episodes, "seed": self.seed}


def peg_gain_sweep(params: Any = None, *, gains: Sequence[float] = PEG_GAIN_GRID,
                   n_episodes: int = 20_000, seed: int = 20261213,
                   target: float | None = None, markov: bool = True,
                   log: Any = None) -> PegGainSweep:
    """Run the peg experiment at every gain of ``gains`` (same seed) and fit the gain.

    Parameters
    ----------
    params : PegParams, optional
        The other parameters (default :class:`~jostle.continuous.peg.PegParams`).
    gains : sequence of float
        Increasing, evenly spaced gains.
    n_episodes : int
        Runs per gain.
    seed : int
        One seed for every gain (common random numbers).
    target : float, optional
        The fast quadrant's target mean motions (default: the report's claim, 3).
    markov : bool
        Also solve the quadrant chain at each gain (the Markov estimate, a prediction).
    log : callable, optional
        Progress messages.

    Returns
    -------
    PegGainSweep
    """
    from jostle.continuous.peg import PegParams, experiment
    from jostle.solvers import foundation_solver

    base = PegParams() if params is None else params
    tgt = _peg_target() if target is None else float(target)
    g = np.asarray(gains, dtype=np.float64)
    cols: dict[str, list[float]] = {k: [] for k in ("fast", "flo", "fhi", "oth", "olo", "ohi",
                                                    "mk", "all")}
    fastest: list[str] = []
    exps: dict[float, Any] = {}
    opp = base.opposite_quadrant
    for x in g.tolist():
        if log is not None:
            log(f"peg gain {x:g} ({n_episodes} runs)")
        p = dataclasses.replace(base, sensed_gain=x)
        exp = experiment(p, n_episodes=n_episodes, rng=seed,
                         markov_solver=foundation_solver if markov else None)
        st = exp.quadrants[f"Q{opp}"]
        cols["fast"].append(st.mean_motions)
        cols["flo"].append(st.ci95[0])
        cols["fhi"].append(st.ci95[1])
        cols["oth"].append(exp.others_mean)
        cols["olo"].append(exp.others_ci95[0])
        cols["ohi"].append(exp.others_ci95[1])
        cols["mk"].append(_markov_others(exp, opp))
        cols["all"].append(exp.overall_mean)
        fastest.append(exp.fast_quadrant)
        exps[x] = exp
    fast = np.array(cols["fast"])
    fit = grid_search(None, g, values=(fast - tgt) ** 2)
    return PegGainSweep(gains=g, fast=fast, fast_lo=np.array(cols["flo"]),
                        fast_hi=np.array(cols["fhi"]), others=np.array(cols["oth"]),
                        others_lo=np.array(cols["olo"]), others_hi=np.array(cols["ohi"]),
                        markov_others=np.array(cols["mk"]), overall=np.array(cols["all"]),
                        fastest=fastest, target=tgt, fit=fit, n_episodes=int(n_episodes),
                        seed=int(seed), experiments=exps)


def fit_sensed_gain(*, n_episodes: int = 20_000, seed: int = 20261213,
                    target: float | None = None) -> Calibrated:
    """Fit the peg's ``sensed_gain`` to the thesis's fast-quadrant figure (the cached fit's code).

    Runs :func:`peg_gain_sweep` over :data:`PEG_GAIN_GRID` with the default parameters and
    returns the fit; with the defaults it reproduces
    :data:`jostle.continuous.peg.model.SENSED_GAIN` exactly.

    Parameters
    ----------
    n_episodes : int
        Runs per gain.
    seed : int
        Common seed.
    target : float, optional
        Default: the report's claim (about 3 motions).

    Returns
    -------
    Calibrated
    """
    return peg_gain_sweep(n_episodes=n_episodes, seed=seed, target=target,
                          markov=False).calibrated()


# --- planar loop: the step L ---------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PlaneStepSweep:
    """The planar loop's predictions against the step ``L``.

    Attributes
    ----------
    steps : ndarray
    a0 : dict of str to ndarray
        The zero of the expected radial velocity per random-motion law (``direction`` is the
        model's; the calibration target).
    goals : tuple of float
    start : float
    diffusion_time : ndarray, shape (len(steps), len(goals))
        Expected passage time from ``start`` to each goal radius by the radial diffusion (a
        prediction; figures 5.8-5.10).
    thresholds : tuple of float
        The guaranteed-progress thresholds (sensed, true): they do not depend on ``L``.
    """

    steps: np.ndarray
    a0: dict[str, np.ndarray]
    goals: tuple[float, ...]
    start: float
    diffusion_time: np.ndarray
    thresholds: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"steps": self.steps.tolist(), "a0": {k: v.tolist() for k, v in self.a0.items()},
                "goals": list(self.goals), "start": self.start,
                "diffusion_time": self.diffusion_time.tolist(),
                "thresholds": list(self.thresholds)}


def plane_step_sweep(steps: Sequence[float], *, goals: Sequence[float] = (0.5, 1.0, 3.0, 5.0),
                     start: float = 10.0, motions: Sequence[str] = ("direction", "disk"),
                     loop: Any = None, n_grid: int = 1500) -> PlaneStepSweep:
    """a0 (each motion law) and the diffusion's passage times (direction law) against ``L``.

    Parameters
    ----------
    steps : sequence of float
        Step lengths.
    goals : sequence of float
        Goal radii for the passage times.
    start : float
        Start distance.
    motions : sequence of str
        Random-motion laws for a0.
    loop : FeedbackLoop, optional
        The other parameters.
    n_grid : int
        Tabulation points of each diffusion (:func:`~jostle.continuous.plane.diffusion.
        loop_diffusion`; fewer for quick reports).

    Returns
    -------
    PlaneStepSweep
    """
    from jostle.continuous.plane import FeedbackLoop, zero_velocity_radius
    from jostle.continuous.plane.diffusion import loop_diffusion, passage_time

    base = FeedbackLoop() if loop is None else loop
    L = np.asarray(steps, dtype=np.float64)
    a0 = {mo: np.array([zero_velocity_radius(base.replace(step=x, motion=mo)) for x in L])
          for mo in motions}
    times = np.empty((L.size, len(goals)))
    for i, x in enumerate(L.tolist()):
        d = loop_diffusion(base.replace(step=x, motion="direction"), r_min=min(goals),
                           n_grid=n_grid)
        times[i] = [passage_time(d, gr, start) for gr in goals]
    th = base.thresholds
    return PlaneStepSweep(steps=L, a0=a0, goals=tuple(float(x) for x in goals),
                          start=float(start), diffusion_time=times,
                          thresholds=(th.sensed, th.true))


def fit_plane_step(*, target: float | None = None, motion: str = "direction",
                   loop: Any = None, xtol: float = 1e-6) -> Calibrated:
    """Fit the planar loop's step ``L`` so that a0 equals the thesis's figure 1.9 value.

    Brent's method (``scipy.optimize.brentq``) on ``a0(L) - target`` over ``L`` in
    ``[0.01, 10]``, the search of :func:`jostle.continuous.plane.step_for_zero`, with the
    evaluations counted; the value is the root rounded to 0.05 (a0 moves by about 0.14 per 0.05
    of ``L`` near the root, within the claim's tolerance of 0.25).

    Parameters
    ----------
    target : float, optional
        The wanted a0 (default: the report's claim, 3).
    motion : {"direction", "disk"}
        Random-motion law.
    loop : FeedbackLoop, optional
        The other parameters.
    xtol : float
        Absolute tolerance on ``L``.

    Returns
    -------
    Calibrated
    """
    from scipy.optimize import brentq

    from jostle.continuous.plane import FeedbackLoop, zero_velocity_radius

    tgt = _plane_target() if target is None else float(target)
    base = (FeedbackLoop() if loop is None else loop).replace(motion=motion)
    n_eval = 0

    def f(x: float) -> float:
        nonlocal n_eval
        n_eval += 1
        return float(zero_velocity_radius(base.replace(step=x))) - tgt

    lo, hi = _PLANE_BRACKET
    root = float(brentq(f, lo, hi, xtol=xtol))
    evaluations = n_eval
    fit = Fit(method="Brent's method (scipy.optimize.brentq) on a0(L) - target",
              range=(lo, hi), objective=f"a0(L) - {tgt:g}", objective_value=f(root),
              evaluations=evaluations, optimum=round(root, 6), resolution=_PLANE_RESOLUTION,
              seed=None, budget="semi-analytic (deterministic)")
    return Calibrated(name="step", value=round_to(round(root, 6), _PLANE_RESOLUTION),
                      target="fig1.9/a0", fit=fit,
                      fitter="jostle.report.calibration:fit_plane_step",
                      model="jostle.continuous.plane.model.DEFAULT_STEP",
                      note=f"random-motion law {motion!r}; a0 at the raw root "
                           f"{tgt + fit.objective_value:.6g}")
