"""The planar sense-or-randomize feedback loop as a value (thesis §5.3; chapter 1 L832-861).

See :mod:`jostle.continuous.plane` for the loop's definition and the thesis references.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from jostle._validate import check_real
from jostle.calibration import Calibrated, Fit
from jostle.continuous.noise import (
    THESIS_SIGMA_SENSE,
    THESIS_SIGMA_VEL,
    GaussianSensing,
    ProportionalVelocityError,
    Thresholds,
    guaranteed_thresholds,
)
from jostle.errors import ParameterError

__all__ = [
    "CALIBRATED",
    "DEFAULT_STEP",
    "HIT_RULES",
    "MOTIONS",
    "START_LAWS",
    "STEP",
    "FeedbackLoop",
    "PlaneEpisodes",
]

#: Random-motion laws of the randomizing branch (the thesis's law is NOT FOUND).
MOTIONS: tuple[str, ...] = ("direction", "disk")
#: When a step counts as reaching the goal.
HIT_RULES: tuple[str, ...] = ("segment", "endpoint")
#: Start laws: on the first axis at distance ``start``, or uniform on the sphere of that radius.
START_LAWS: tuple[str, ...] = ("axis", "sphere")
#: The step length ``L``, a calibrated parameter (design §1.8): the thesis gives neither the step
#: nor the random-motion law, and ``L`` is what puts the zero a0 of the expected radial velocity
#: near the thesis's "approximately 3" (figure 1.9; L = 1 gives 4.1).  The fit is
#: :func:`jostle.report.calibration.fit_plane_step` (Brent's method on a0(L) - 3 with the
#: direction law, the root 0.2679 rounded to 0.05); this is its cached output, which every
#: ``jostle reproduce`` runs again and compares.  a0 is then the calibration target, not a
#: prediction; the thresholds, the times and the 3-D extension are predictions.
STEP: Calibrated = Calibrated(
    name="step", value=0.25, target="fig1.9/a0",
    fit=Fit(method="Brent's method (scipy.optimize.brentq) on a0(L) - target",
            range=(0.01, 10.0), objective="a0(L) - 3", objective_value=-6.787948509945352e-07,
            evaluations=11, optimum=0.267858, resolution=0.05, seed=None,
            budget="semi-analytic (deterministic)"),
    fitter="jostle.report.calibration:fit_plane_step",
    model="jostle.continuous.plane.model.DEFAULT_STEP",
    note="random-motion law 'direction'; a0 at the raw root 3")
#: Default step length: the calibrated :data:`STEP` (a0 = 2.948 at 0.25, 3 at the raw root).
DEFAULT_STEP: float = STEP.value
#: The calibrated parameters of this model.
CALIBRATED: tuple[Calibrated, ...] = (STEP,)


def _option(name: str, value: Any, valid: tuple[str, ...]) -> str:
    if value not in valid:
        raise ParameterError(f"{name}={value!r}: expected one of {', '.join(map(repr, valid))}")
    return str(value)




@dataclass(frozen=True)
class FeedbackLoop:
    """The sense-or-randomize loop of thesis §5.3 with its free parameters exposed.

    Parameters
    ----------
    goal_radius : float
        Radius of the goal disk about the origin, positive.
    step : float
        Commanded displacement per iteration (``L``; calibrated, default :data:`DEFAULT_STEP`,
        fitted so that a0 is about 3 as in thesis figure 1.9: see :data:`STEP`).
    motion : {"direction", "disk"}
        Random-motion law (ours; the thesis's is NOT FOUND).
    sigma_sense : float
        Sensing standard deviation per axis (thesis 7/3).
    sigma_vel : float
        Velocity-error standard deviation relative to the commanded speed (thesis 1/6).
    k_sigma : float
        Standard deviations in the bounds that fix the threshold (thesis-notes §5.2: 3).
    dim : int
        Dimension (2 for the thesis; 3 for our extension).
    bias : tuple of float, optional
        Constant sensor bias (our experiment of thesis-notes §5.4.3).
    hit : {"segment", "endpoint"}
        Goal test: the step's straight segment meets the goal disk, or its end point lies in it.

    Attributes
    ----------
    thresholds : Thresholds
        Guaranteed-progress thresholds from the bounds (derived, not a free field).
    threshold : float
        ``thresholds.sensed``: readings at least this far give a step toward the origin.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §5.3;
       thesis-ch1.txt L856-861, L926-934.

    Examples
    --------
    >>> round(FeedbackLoop(goal_radius=1.0).threshold, 3)
    8.083
    """

    goal_radius: float = 1.0
    step: float = DEFAULT_STEP
    motion: str = "direction"
    sigma_sense: float = THESIS_SIGMA_SENSE
    sigma_vel: float = THESIS_SIGMA_VEL
    k_sigma: float = 3.0
    dim: int = 2
    bias: tuple[float, ...] | None = None
    hit: str = "segment"
    thresholds: Thresholds = field(init=False, repr=False, compare=False)
    threshold: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal_radius", check_real("goal_radius", self.goal_radius,
                                                      positive=True))
        object.__setattr__(self, "step", check_real("step", self.step, positive=True))
        object.__setattr__(self, "motion", _option("motion", self.motion, MOTIONS))
        object.__setattr__(self, "hit", _option("hit", self.hit, HIT_RULES))
        check_real("sigma_sense", self.sigma_sense, nonneg=True)
        check_real("sigma_vel", self.sigma_vel, nonneg=True)
        sensing = GaussianSensing(sigma=self.sigma_sense, dim=self.dim, bias=self.bias)
        velocity = ProportionalVelocityError(rel_sigma=self.sigma_vel, dim=self.dim)
        object.__setattr__(self, "sigma_sense", sensing.sigma)
        object.__setattr__(self, "sigma_vel", velocity.rel_sigma)
        object.__setattr__(self, "dim", sensing.dim)
        object.__setattr__(self, "bias", sensing.bias)
        th = guaranteed_thresholds(sensing, velocity, k_sigma=self.k_sigma)
        object.__setattr__(self, "k_sigma", float(self.k_sigma))
        object.__setattr__(self, "thresholds", th)
        object.__setattr__(self, "threshold", th.sensed)

    @property
    def sensing(self) -> GaussianSensing:
        """The sensing-error model."""
        return GaussianSensing(sigma=self.sigma_sense, dim=self.dim, bias=self.bias)

    @property
    def velocity(self) -> ProportionalVelocityError:
        """The velocity-error model."""
        return ProportionalVelocityError(rel_sigma=self.sigma_vel, dim=self.dim)

    @property
    def random_second_moment(self) -> float:
        """``E|c|²`` of a random command: ``L²`` (direction) or ``L² d/(d+2)`` (disk)."""
        if self.motion == "direction":
            return self.step**2
        return self.step**2 * self.dim / (self.dim + 2.0)

    def replace(self, **changes: Any) -> FeedbackLoop:
        """A copy with some fields changed (validated again)."""
        kw = {k: getattr(self, k) for k in ("goal_radius", "step", "motion", "sigma_sense",
                                            "sigma_vel", "k_sigma", "dim", "bias", "hit")}
        kw.update(changes)
        return FeedbackLoop(**kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "goal_radius": self.goal_radius, "step": self.step, "motion": self.motion,
            "sigma_sense": self.sigma_sense, "sigma_vel": self.sigma_vel,
            "k_sigma": self.k_sigma, "dim": self.dim,
            "bias": None if self.bias is None else list(self.bias), "hit": self.hit,
            "threshold_sensed": self.thresholds.sensed, "threshold_true": self.thresholds.true,
        }


@dataclass(frozen=True)
class PlaneEpisodes:
    """Parameters of a batch of episodes: the loop and where episodes start.

    Parameters
    ----------
    loop : FeedbackLoop
        The strategy and errors.
    start : float
        Distance of the start from the origin (must be outside the goal).
    start_law : {"axis", "sphere"}
        Start on the first axis (no loss by symmetry without bias) or uniformly on the sphere of
        radius ``start`` (use with a bias).
    """

    loop: FeedbackLoop
    start: float
    start_law: str = "axis"

    def __post_init__(self) -> None:
        if not isinstance(self.loop, FeedbackLoop):
            raise ParameterError(f"loop={self.loop!r}: expected a FeedbackLoop")
        start = check_real("start", self.start, nonneg=True)
        if start <= self.loop.goal_radius:
            raise ParameterError(
                f"start={self.start!r}: expected a start outside the goal disk of radius "
                f"{self.loop.goal_radius!r}"
            )
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "start_law", _option("start_law", self.start_law, START_LAWS))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"loop": self.loop.to_dict(), "start": self.start, "start_law": self.start_law}


