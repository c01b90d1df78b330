"""Parameters, camera and motions of the camera-guided peg-in-hole (thesis ch. 1.1).

Every physical choice of the simulator is a field of :class:`PegParams`, with a default and a
comment saying where it comes from: the thesis (sizes, random-motion size, start radius,
thesis-ch1.txt L732-745) or, where the thesis is silent, a choice of ours (camera placement, edge
noise, blooming, matching thresholds, calibration-bias distribution, control error, false-positive
rate).  Nothing is fitted per start quadrant: the quadrant structure must come out of the model.
One parameter is *calibrated*, i.e. fitted to a thesis figure: the sensed gain
(:data:`SENSED_GAIN`), fitted to the fast quadrant's "about 3" motions; the report labels that
figure a calibration and the slower quadrants and the Markov estimate predictions.

The camera model (:func:`camera_reading`)
-----------------------------------------
1. The noise-free edges of the lit part of the hole come from
   :func:`jostle.continuous.peg.geometry.extract_edges` (perspective occlusion by the peg).
2. Each visible edge is a row of edge points at ``pixel`` spacing, each displaced from the true
   edge by *blooming* (a parabolic bulge of peak ``blooming`` mm away from the lit region, "the
   image edges bulge out in a curved fashion", L768-771) and Gaussian noise of ``edge_noise`` mm.
   The least-squares line through ``K = L / pixel`` such points is then offset by ``2/3`` of the
   peak bulge (the mean of the parabola; by symmetry it does not tilt the line) plus
   ``N(0, edge_noise**2 / K)``, and tilted by ``N(0, 12 edge_noise**2 / (K L**2))``, the
   closed-form sampling law of a least-squares fit; we draw these two numbers directly.
3. Matching (L650-656, issue 5): a hole edge and a shadow (peg) edge form a *pair* when both are
   at least ``min_edge_length`` long, their normals agree within ``angle_tol_deg`` and the peg
   edge lies inside the hole edge within ``gap_max``.  The reading is usable only with a pair on
   an x side and a pair on a y side (two perpendicular pairs); otherwise there is no reading.
4. From the two pairs the system estimates the hole's and the peg's corner and orientation, and
   from the known part sizes their centres (figures 1.5-1.6); the suggested image motion aligns
   the peg's estimated centre and orientation with the hole's.  The system does not know about
   parallax: it takes the projected top edge of a far side for the peg's edge.
5. A reading that says "aligned" (suggested motion below ``align_tol`` and ``align_tol_deg``)
   while no slit of light is seen means the insertion just failed: the reading is not useful and
   the randomized strategy makes a random motion (ours: the thesis's loop has no other way out of
   that state).

Motions (:func:`execute_motion`)
--------------------------------
A sensed image motion ``(t, dtheta)`` is mapped to the robot by the estimated calibration, which
differs from the true one by a fixed, unknown similarity (rotation ``cal_rot``, scale ``cal_scale``)
and by an offset ``cal_off`` of the rotation axis from the peg's centre (L748-766); these are drawn
once per run.  Every executed motion (sensed, random, fallback or spiral) carries control error:
``N(0, (control_rel |t| + control_abs)**2)`` per axis on the translation and
``N(0, (control_rot_rel |dtheta| + control_rot_abs_deg)**2)`` on the rotation.

References
----------
.. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, ch. 1.1.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from jostle._validate import check_real
from jostle.calibration import Calibrated, Fit
from jostle.continuous.peg.geometry import Rectangles, extract_edges, quadrant_of
from jostle.errors import ParameterError

__all__ = [
    "CALIBRATED",
    "SENSED_GAIN",
    "STRATEGIES",
    "CameraReading",
    "PegParams",
    "camera_reading",
    "draw_calibration",
    "execute_motion",
    "random_motion",
    "spiral_offset",
    "uniform_pose",
]

#: Strategies the simulator runs on one footing.
STRATEGIES: tuple[str, ...] = ("randomized", "deterministic", "spiral")

#: The sensed gain, a calibrated parameter (design §1.8): the fraction of the camera's suggested
#: motion the loop commands.  The thesis does not give it; it is fitted by
#: :func:`jostle.report.calibration.fit_sensed_gain` (the experiment at gains 0.60, 0.65, ...,
#: 1.00 with common random numbers, 20000 runs each, objective (fast-quadrant mean - 3)^2, the
#: vertex of the parabola through the best gain and its neighbours, rounded to 0.05).  This is
#: its cached output; the full ``jostle reproduce`` runs the same search and checks that it gives
#: the same value (``--refit`` uses the fresh one).
SENSED_GAIN: Calibrated = Calibrated(
    name="sensed_gain", value=0.8, target="ch1.1/fast-quadrant-motions",
    fit=Fit(method="grid of 9 points on [0.6, 1], then the vertex of the parabola through the "
                   "best point and its neighbours (common random numbers across gains)",
            range=(0.6, 1.0), objective="(mean motions from the fast quadrant - 3)^2",
            objective_value=0.06939599519729697, evaluations=9, optimum=0.80822,
            resolution=0.05, seed=20261213, budget="20000 runs per gain"),
    fitter="jostle.report.calibration:fit_sensed_gain",
    model="jostle.continuous.peg.model.PegParams.sensed_gain",
    note="the fast quadrant's mean has its minimum (3.26) near 0.8: the thesis's 3 lies just "
         "below what the model reaches, so the fit goes to the minimum")
#: The calibrated parameters of this model.
CALIBRATED: tuple[Calibrated, ...] = (SENSED_GAIN,)


@dataclass(frozen=True)
class PegParams:
    """All parameters of the peg-in-hole simulator (lengths in mm, angles in degrees).

    Parameters
    ----------
    hole_w, hole_h, peg_w, peg_h : float
        Hole 31.75 x 19 mm, peg 31 x 18 mm (thesis-ch1.txt L732-733).
    camera_x, camera_y, camera_z : float
        Camera centre above the plate (ours).  The thesis says only that the camera is above,
        looking down, "offset slightly to one side" (L800-803); we put it 72 mm off-centre
        towards +x,+y, 500 mm up.
    peg_height : float
        Height of the occluding prism (the peg and the gripper's fingers) above the plate (ours).
    pixel : float
        Spacing of edge points in plate units (ours; a 512-pixel image of a 128 mm field).
    edge_noise : float
        Standard deviation of each edge point normal to its edge (ours).
    blooming : float
        Peak outward bulge of an edge from the lit region (ours; L768-771 states the effect).
    min_edge_length : float
        Shortest visible edge the matcher accepts (ours).
    angle_tol_deg : float
        "Nearly parallel": largest angle between paired hole and peg edges (ours).
    gap_max : float
        "Close": largest distance from a peg edge to its hole edge (ours).
    align_tol, align_tol_deg : float
        A suggested motion below both means "aligned, insert" (ours).
    sensed_gain : float
        Fraction of the suggested motion that is commanded: CALIBRATED (:data:`SENSED_GAIN`,
        fitted to the fast quadrant's "about 3" motions; default 0.8).  A conservative gain
        below 1 keeps a biased first motion from overshooting past the hole into the blind band
        on the camera's side; with 1 (the full alignment, L657-660) the fast quadrant's mean
        more than doubles (the report's section peg-calibration draws every figure against it).
    calib_rot_deg, calib_scale, calib_offset : float
        Standard deviations of the per-run calibration bias: rotation (degrees), relative scale,
        and the rotation axis's offset from the peg centre per axis (mm); Gaussian (ours; the
        thesis states a "fixed but unknown bias", L760-766).
    control_rel, control_abs : float
        Translation control error: relative to the commanded length, plus a floor in mm (ours).
    control_rot_rel, control_rot_abs_deg : float
        Rotation control error, relative and floor in degrees (ours).
    random_step : float
        Largest random translation (thesis: "about 2.5mm", L734); uniform in the disc.
    random_rot_deg : float
        Largest random rotation, uniform in ``[-r, r]`` (ours; the thesis says only that random
        motions were planar translations and rotations, L729-730).
    false_positive : float
        Probability that a picture of a peg not in the hole shows the "slit" (ours; the thesis
        reports "a couple" of false recognitions in some fifty trials, L877-878).
    start_radius : float
        Starts are uniform in the disc of this radius about the hole's centre (thesis: about 10
        mm, L735-737).
    start_rot_deg : float
        Start rotation uniform in ``[-r, r]`` (ours).
    strategy : str
        ``"randomized"`` (the thesis's loop), ``"deterministic"`` (the same loop with a fixed
        fallback motion instead of a random one) or ``"spiral"`` (a blind spiral search about the
        start).
    fallback_angle_deg : float
        Direction of the deterministic strategy's fallback translation, of length
        ``random_step`` (ours).
    spiral_pitch, spiral_step : float
        Distance between spiral turns and between successive search points (ours; both below the
        0.75 mm clearance so the search cannot step over the hole).
    """

    hole_w: float = 31.75
    hole_h: float = 19.0
    peg_w: float = 31.0
    peg_h: float = 18.0
    camera_x: float = 60.0
    camera_y: float = 40.0
    camera_z: float = 500.0
    peg_height: float = 10.0
    pixel: float = 0.25
    edge_noise: float = 0.05
    blooming: float = 0.15
    min_edge_length: float = 3.0
    angle_tol_deg: float = 5.0
    gap_max: float = 12.0
    align_tol: float = 0.1
    align_tol_deg: float = 0.2
    sensed_gain: float = SENSED_GAIN.value
    calib_rot_deg: float = 3.0
    calib_scale: float = 0.06
    calib_offset: float = 1.0
    control_rel: float = 0.02
    control_abs: float = 0.02
    control_rot_rel: float = 0.02
    control_rot_abs_deg: float = 0.05
    random_step: float = 2.5
    random_rot_deg: float = 2.0
    false_positive: float = 0.004
    start_radius: float = 10.0
    start_rot_deg: float = 2.0
    strategy: str = "randomized"
    fallback_angle_deg: float = 0.0
    spiral_pitch: float = 0.6
    spiral_step: float = 0.6
    rect: Rectangles = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        positive = ("camera_z", "peg_height", "pixel", "min_edge_length", "angle_tol_deg",
                    "sensed_gain",
                    "gap_max", "random_step", "start_radius", "spiral_pitch", "spiral_step")
        nonneg = ("edge_noise", "blooming", "align_tol", "align_tol_deg", "calib_rot_deg",
                  "calib_scale", "calib_offset", "control_rel", "control_abs",
                  "control_rot_rel", "control_rot_abs_deg", "random_rot_deg", "start_rot_deg")
        for f in fields(self):
            if f.name in ("strategy", "rect"):
                continue
            v = check_real(f.name, getattr(self, f.name),
                           minimum=0.0 if (f.name in positive or f.name in nonneg) else None,
                           open_minimum=f.name in positive)
            object.__setattr__(self, f.name, v)
        if self.false_positive < 0.0 or self.false_positive >= 1.0:
            raise ParameterError(
                f"false_positive={self.false_positive!r}: expected a probability in [0, 1)")
        if self.angle_tol_deg >= 45.0:
            raise ParameterError(
                f"angle_tol_deg={self.angle_tol_deg!r}: expected less than 45 degrees, or "
                "perpendicular edges would pair")
        if self.camera_z <= self.peg_height:
            raise ParameterError(
                f"camera_z={self.camera_z!r}: expected the camera above the peg "
                f"(peg_height={self.peg_height!r})")
        if self.strategy not in STRATEGIES:
            raise ParameterError(
                f"strategy={self.strategy!r}: expected one of {', '.join(STRATEGIES)}")
        object.__setattr__(self, "rect", Rectangles(self.hole_w, self.hole_h, self.peg_w,
                                                    self.peg_h))

    @property
    def camera(self) -> np.ndarray:
        """Camera centre ``(x, y, z)`` as an array."""
        return np.array([self.camera_x, self.camera_y, self.camera_z])

    @property
    def camera_quadrant(self) -> int:
        """Quadrant (1-4, counter-clockwise from +x,+y) of the camera's offset direction."""
        return int(quadrant_of(np.array([[self.camera_x, self.camera_y]]))[0])

    @property
    def opposite_quadrant(self) -> int:
        """The quadrant diagonally opposite the camera (the thesis's fast region)."""
        return (self.camera_quadrant + 1) % 4 + 1

    def replace(self, **changes: Any) -> PegParams:
        """A copy with some fields changed (unknown names raise ParameterError)."""
        names = {f.name for f in fields(self) if f.init}
        bad = sorted(set(changes) - names)
        if bad:
            raise ParameterError(f"unknown PegParams field(s) {bad}; expected some of "
                                 f"{sorted(names)}")
        cur = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        cur.update(changes)
        return PegParams(**cur)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of every parameter."""
        d = asdict(self)
        d.pop("rect", None)
        return d


@dataclass(frozen=True, eq=False)
class CameraReading:
    """The camera's reading for a batch of poses.

    Attributes
    ----------
    valid : ndarray of bool, shape (n,)
        Two perpendicular pairs were matched.
    aligned : ndarray of bool, shape (n,)
        Valid and the suggested motion is below the alignment tolerances.
    motion : ndarray, shape (n, 3)
        Suggested image motion ``(dx, dy, dtheta)`` (mm, mm, rad); zero where not valid.
    x_pair, y_pair : ndarray of int, shape (n, 2)
        ``(hole side, shadow edge)`` indices of the pairs used (``-1`` where none).
    """

    valid: np.ndarray
    aligned: np.ndarray
    motion: np.ndarray
    x_pair: np.ndarray
    y_pair: np.ndarray

    @property
    def useful(self) -> np.ndarray:
        """Valid and not claiming an alignment the failed insertion disproves."""
        return np.asarray(self.valid & ~self.aligned)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (lists, one entry per pose)."""
        return {"valid": self.valid.tolist(), "aligned": self.aligned.tolist(),
                "motion": self.motion.tolist(), "x_pair": self.x_pair.tolist(),
                "y_pair": self.y_pair.tolist()}


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)


def camera_reading(params: PegParams, pose: np.ndarray, *,
                   rng: np.random.Generator) -> CameraReading:
    """Take a picture, extract edges, match them and suggest a motion, for poses ``(n, 3)``.

    Parameters
    ----------
    params : PegParams
    pose : ndarray, shape (n, 3)
    rng : numpy.random.Generator
        Draws the edge noise: exactly ``20 n`` standard normals.

    Returns
    -------
    CameraReading

    References
    ----------
    .. [1] M. Erdmann, 1989, ch. 1.1, figures 1.3-1.6, thesis-ch1.txt L641-665.
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    n = pose.shape[0]
    edges = extract_edges(params.rect, pose, params.camera, params.peg_height)
    z = rng.standard_normal((n, 10, 2))
    length = edges.length
    k_pts = np.maximum(length / params.pixel, 2.0)
    sd_off = params.edge_noise / np.sqrt(k_pts)
    sd_ang = params.edge_noise * np.sqrt(12.0 / k_pts) / np.maximum(length, params.pixel)
    phi_true = np.arctan2(edges.normal[..., 1], edges.normal[..., 0])
    phi = phi_true + sd_ang * z[..., 1]
    # blooming pushes every edge away from the lit region: outward for the hole's sides
    # (normal = away from lit), into the shadow for the shadow's edges (normal = toward lit)
    sign = np.concatenate([np.ones(4), -np.ones(6)])
    shift = sign * (2.0 / 3.0) * params.blooming + sd_off * z[..., 0]
    mid = edges.midpoint + shift[..., None] * edges.normal
    nu = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    rho = np.einsum("nej,nej->ne", nu, mid)
    seen = length >= params.min_edge_length
    # pairs: hole side s (0-3) with shadow edge k (4-9)
    cos_tol = math.cos(math.radians(params.angle_tol_deg))
    par = np.einsum("nsj,nkj->nsk", nu[:, :4], nu[:, 4:]) >= cos_tol
    gap = rho[:, :4, None] - np.einsum("nsj,nkj->nsk", nu[:, :4], mid[:, 4:])
    ok = par & seen[:, :4, None] & seen[:, None, 4:] & (gap > 0.0) & (gap <= params.gap_max)
    gap_m = np.where(ok, gap, np.inf)
    k_best = np.argmin(gap_m, axis=2)  # (n, 4)
    has = ok.any(axis=2)
    rows = np.arange(n)
    quality = np.where(has, np.minimum(length[:, :4], length[rows[:, None], 4 + k_best]), -1.0)
    sx = np.where(quality[:, 0] >= quality[:, 2], 0, 2)
    sy = np.where(quality[:, 1] >= quality[:, 3], 1, 3)
    hx_ok = has[rows, sx]
    hy_ok = has[rows, sy]
    valid = hx_ok & hy_ok
    kx = 4 + k_best[rows, sx]
    ky = 4 + k_best[rows, sy]

    def _corner(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        a, b = nu[rows, i], nu[rows, j]
        ra, rb = rho[rows, i], rho[rows, j]
        det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        det = np.where(np.abs(det) < 1e-9, 1e-9, det)
        x = (ra * b[:, 1] - rb * a[:, 1]) / det
        y = (a[:, 0] * rb - b[:, 0] * ra) / det
        return np.stack([x, y], axis=-1)

    half_pi = np.pi / 2.0
    ex = phi[rows, sx] - sx * half_pi
    ey = phi[rows, sy] - sy * half_pi
    psi_h = _wrap(ex + 0.5 * _wrap(ey - ex))
    px_ = phi[rows, kx] - sx * half_pi
    py_ = phi[rows, ky] - sy * half_pi
    psi_p = _wrap(px_ + 0.5 * _wrap(py_ - px_))
    sgx = np.where(sx == 0, 1.0, -1.0)
    sgy = np.where(sy == 1, 1.0, -1.0)

    def _centre(corner: np.ndarray, psi: np.ndarray, hw: float, hh: float) -> np.ndarray:
        c, s = np.cos(psi), np.sin(psi)
        ox, oy = sgx * hw, sgy * hh
        return corner - np.stack([c * ox - s * oy, s * ox + c * oy], axis=-1)

    c_hole = _centre(_corner(sx, sy), psi_h, params.hole_w / 2.0, params.hole_h / 2.0)
    c_peg = _centre(_corner(kx, ky), psi_p, params.peg_w / 2.0, params.peg_h / 2.0)
    t = c_hole - c_peg
    dth = _wrap(psi_h - psi_p)
    motion = np.where(valid[:, None], np.column_stack([t, dth]), 0.0)
    aligned = valid & (np.hypot(motion[:, 0], motion[:, 1]) <= params.align_tol) & (
        np.abs(motion[:, 2]) <= math.radians(params.align_tol_deg))
    motion = motion * params.sensed_gain
    x_pair = np.where(valid[:, None], np.column_stack([sx, kx]), -1)
    y_pair = np.where(valid[:, None], np.column_stack([sy, ky]), -1)
    return CameraReading(valid=valid, aligned=aligned, motion=motion, x_pair=x_pair,
                         y_pair=y_pair)


def draw_calibration(params: PegParams, n: int, *, rng: np.random.Generator) -> np.ndarray:
    """Per-run calibration bias: rotation (rad), relative scale, axis offset x, y (mm).

    Gaussian with standard deviations ``calib_rot_deg``, ``calib_scale`` and ``calib_offset``.

    Parameters
    ----------
    params : PegParams
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (n, 4)
    """
    z = rng.standard_normal((n, 4))
    sd = np.array([math.radians(params.calib_rot_deg), params.calib_scale,
                   params.calib_offset, params.calib_offset])
    return z * sd


def random_motion(params: PegParams, n: int, *, rng: np.random.Generator) -> np.ndarray:
    """Random planar motions: translation uniform in the disc of radius ``random_step``,
    rotation uniform in ``[-random_rot_deg, random_rot_deg]`` (thesis-ch1.txt L734, L831-839).

    Parameters
    ----------
    params : PegParams
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (n, 3)
    """
    return uniform_pose(params.random_step, params.random_rot_deg, n, rng=rng)


def uniform_pose(radius: float, rot_deg: float, n: int, *, rng: np.random.Generator
                 ) -> np.ndarray:
    """Planar poses with translation uniform in the disc of ``radius`` and rotation uniform in
    ``[-rot_deg, rot_deg]`` (degrees): the start poses and the random motions.

    Parameters
    ----------
    radius : float
        Disc radius (mm).
    rot_deg : float
        Largest rotation magnitude (degrees).
    n : int
    rng : numpy.random.Generator
        One ``random((n, 3))`` draw.

    Returns
    -------
    ndarray, shape (n, 3)
        ``(x, y, theta)`` with ``theta`` in radians.
    """
    radius = check_real("radius", radius, nonneg=True)
    rot_deg = check_real("rot_deg", rot_deg, nonneg=True)
    u = rng.random((n, 3))
    r = radius * np.sqrt(u[:, 0])
    a = 2.0 * np.pi * u[:, 1]
    rot = math.radians(rot_deg) * (2.0 * u[:, 2] - 1.0)
    return np.column_stack([r * np.cos(a), r * np.sin(a), rot])


def execute_motion(params: PegParams, pose: np.ndarray, command: np.ndarray,
                   calibration: np.ndarray, sensed: np.ndarray, *,
                   rng: np.random.Generator) -> np.ndarray:
    """Execute commanded motions and return the new poses ``(n, 3)``.

    Parameters
    ----------
    params : PegParams
    pose : ndarray, shape (n, 3)
    command : ndarray, shape (n, 3)
        Image motions where ``sensed`` (mapped through the biased calibration), robot motions
        elsewhere.
    calibration : ndarray, shape (n, 4)
        From :func:`draw_calibration`.
    sensed : ndarray of bool, shape (n,)
    rng : numpy.random.Generator
        Draws exactly ``3 n`` standard normals (control error).

    Notes
    -----
    Sensed translation ``t`` becomes ``(1 + s) R(phi) t``; every rotation ``dtheta`` turns the peg
    about its centre plus the axis offset ``o``, moving the centre by ``(I - R(dtheta)) o``.
    """
    z = rng.standard_normal((pose.shape[0], 3))
    t = command[:, :2]
    phi, s = calibration[:, 0], calibration[:, 1]
    c, sn = np.cos(phi), np.sin(phi)
    ts = (1.0 + s)[:, None] * np.column_stack([c * t[:, 0] - sn * t[:, 1],
                                               sn * t[:, 0] + c * t[:, 1]])
    t = np.where(sensed[:, None], ts, t)
    dth = command[:, 2]
    t = t + z[:, :2] * (params.control_rel * np.hypot(t[:, 0], t[:, 1])
                        + params.control_abs)[:, None]
    dth = dth + z[:, 2] * (params.control_rot_rel * np.abs(dth)
                           + math.radians(params.control_rot_abs_deg))
    o = calibration[:, 2:]
    cr, sr = np.cos(dth), np.sin(dth)
    axis = o - np.column_stack([cr * o[:, 0] - sr * o[:, 1], sr * o[:, 0] + cr * o[:, 1]])
    return np.column_stack([pose[:, :2] + t + axis, pose[:, 2] + dth])


def spiral_offset(params: PegParams, k: np.ndarray) -> np.ndarray:
    """Points ``k`` (0, 1, ...) of the Archimedean search spiral, as offsets in mm.

    ``r = pitch * phi / (2 pi)`` with points spaced by ``spiral_step`` along the curve:
    ``phi_k = sqrt(4 pi k step / pitch)`` (arc length ``pitch phi^2 / (4 pi)``).

    Parameters
    ----------
    params : PegParams
    k : array_like of int, shape (n,)

    Returns
    -------
    ndarray, shape (n, 2)
    """
    k = np.asarray(k, dtype=np.float64)
    phi = np.sqrt(4.0 * np.pi * k * params.spiral_step / params.spiral_pitch)
    r = params.spiral_pitch * phi / (2.0 * np.pi)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])
