"""The estimator side of the closed loop: what the controller sees in place of the true pose.

An estimator adapter answers three calls of the closed-loop engine (:mod:`pgr.library.simulation.closed_loop`):
``pose()`` (the rear-axle pose the controller is given, in the map frame), ``advance()`` (the robot
moved over one control period with the applied inputs) and ``observe()`` (a laser scan may be due),
and gives its result at the end.

* :class:`SlamEstimator` is Fig. 6.11: the odometry reports the speed and steering with Gaussian
  noise and the EKF predicts with (6-10); at every laser period the laser scans the true site
  (:mod:`pgr.library.estimation.laser`), circle features are extracted (:mod:`pgr.library.estimation.features`) and
  the EKF updates with unknown association (gating, JCBB, confirmed new pipes, rejected fakes). The
  EKF tracks the sensor pose; the map frame is the frame of the start pose, as in (6-8), and the
  filter starts at the known start pose, optionally with an initial error (``initial_pose_std``).
* :class:`PerfectEstimator` gives the true pose: the closed loop then drives exactly as the
  single-run simulator does (a test holds the two together).

Each adapter also answers ``landmarks()`` (the map, for goals anchored to landmarks:
:class:`pgr.library.simulation.goals.Anchor`) and ``lost(t, watch)``: why the estimate can no longer be trusted
at ``t`` (:class:`MapWatch`: no laser update for too long, or the pose uncertainty too large), or "".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.ekf_slam import EKFSlam
from pgr.library.estimation.features import CircleExtractor, extract_circles
from pgr.library.estimation.laser import LaserParams, Site, heading_bearings, scan, sensor_pose
from pgr.library.estimation.measurement import BEARING_STD, RANGE_STD, SIGNATURE_STD, MeasurementNoise
from pgr.library.estimation.motion import car_motion, unicycle_motion
from pgr.library.geometry.pose import Pose, wrap
from pgr.library.models import Car
from pgr.library.params import param, param_of, validate_fields

__all__ = [
    "EstimatorConfig",
    "EstimationSpec",
    "MapWatch",
    "ClosedLoopEstimate",
    "SlamEstimator",
    "PerfectEstimator",
    "map_metrics",
]


@dataclass(frozen=True)
class EstimatorConfig:
    """The odometry noise, the filter's measurement-noise floors and its association settings."""

    association: str = param(
        "association",
        "data association: joint compatibility (JCBB) or nearest neighbour",
        kind="string",
        default="jcbb",
        choices=("jcbb", "nn"),
    )
    signature: bool = param(
        "signature", "keep the pipe diameter as a landmark signature s (6-18)", kind="bool", default=False
    )
    speed_noise: float = param(
        "speed_noise",
        "odometry speed noise, standard deviation",
        units="m/s",
        default=0.005,
        lo=0.0,
        lo_inclusive=True,
        hi=10.0,
    )
    steer_noise: float = param(
        "steer_noise",
        "odometry steering (car) or turn-rate (unicycle) noise",
        units="rad, rad/s",
        default=math.radians(0.5),
        lo=0.0,
        lo_inclusive=True,
        hi=10.0,
    )
    range_std: float = param_of(RANGE_STD, default=0.005, doc="filter: range noise floor added to each feature")
    bearing_std: float = param_of(BEARING_STD, default=math.radians(0.2), doc="filter: bearing noise floor")
    signature_std: float = param_of(SIGNATURE_STD, default=0.005, doc="filter: signature noise floor")
    pose_rate_std: float = param(
        "pose_rate_std",
        "unmodelled motion (Euler vs exact arc) per sqrt(s)",
        units="m, rad",
        default=0.002,
        lo=0.0,
        lo_inclusive=True,
        hi=10.0,
    )
    known_radius: bool = param(
        "known_radius", "refit each circle with the pipes' known radius", kind="bool", default=True
    )
    confirm_count: int = param(
        "confirm_count",
        "sightings before a new pipe enters the map",
        kind="integer",
        default=2,
        lo=1,
        lo_inclusive=True,
        hi=100,
    )
    gate_probability: float = param(
        "gate_probability",
        "chi-square gate of the association",
        default=0.99,
        lo=0.5,
        lo_inclusive=True,
        hi=1.0,
        hi_inclusive=False,
    )
    initial_pose_std: tuple[float, float, float] = param(
        "initial_pose_std",
        "error of the initial estimate [sx m, sy m, stheta rad]",
        kind="nonneg3",
        default=(0.0, 0.0, 0.0),
    )
    seed: int = param(
        "seed", "seed of the odometry and laser noise", kind="integer", default=0, lo=0, lo_inclusive=True
    )
    feature_max_range: float = param(
        "feature_max_range",
        "features farther than this are not used; default: all",
        units="m",
        default=math.inf,
        lo=0.0,
        infinite_ok=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        AssociationConfig(self.association, self.gate_probability, confirm_count=self.confirm_count)


@dataclass(frozen=True)
class MapWatch:
    """When the closed loop stops trusting its estimate (the run then ends: ``lost``)."""

    max_blind_time: float = param(
        "max_blind_time",
        "the run stops when no laser update has corrected the estimate for this long; inf: never",
        units="s",
        default=30.0,
        lo=0.0,
        infinite_ok=True,
    )
    max_pose_std: float = param(
        "max_pose_std",
        "... or when the 1-sigma position uncertainty of the robot relative to its map exceeds this; inf: never",
        units="m",
        default=0.25,
        lo=0.0,
        infinite_ok=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    def check(self, t: float, last_update: float, position_std: float) -> str:
        """Why the estimate is lost at ``t`` (the last corrected at ``last_update``), or ""."""
        if t - last_update > self.max_blind_time:
            return (
                f"the estimate lost the map: no laser update for {t - last_update:.1f} s"
                f" (max_blind_time {self.max_blind_time:g} s) at t = {t:.2f} s"
            )
        if position_std > self.max_pose_std:
            return (
                f"the estimate lost the map: position sigma {position_std:.3f} m beyond max_pose_std"
                f" {self.max_pose_std:g} m at t = {t:.2f} s"
            )
        return ""


@dataclass(frozen=True)
class EstimationSpec:
    """Everything the EKF-SLAM of the loop needs: the laser, the true site it scans, the filter."""

    laser: LaserParams = field(default_factory=LaserParams)
    site: Site = field(default_factory=Site)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


@dataclass
class ClosedLoopEstimate:
    """The estimator's side of a closed-loop run."""

    landmarks: np.ndarray  # (N, d) map estimate
    landmark_covs: np.ndarray  # (N, d, d)
    pipes: np.ndarray  # (P, 3) the true site
    walls: np.ndarray
    cov_t: np.ndarray
    pose_covs: np.ndarray  # (E, 3, 3) of the sensor pose
    counts: dict
    metrics: dict
    scan_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    scans: np.ndarray = field(default_factory=lambda: np.empty((0, 0), dtype=np.float32))
    #: the map as it changed: times (M,), landmark counts (M,), the landmarks stacked (sum of counts, 2)
    map_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    map_count: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    map_xy: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))


def map_metrics(lms: np.ndarray, pipes: np.ndarray, max_dist: float = 0.3) -> dict:
    """The map against the true pipes: a one-to-one assignment within ``max_dist``, RMS and counts."""
    if lms.size == 0 or pipes.size == 0:
        return {"map_landmarks": int(lms.shape[0]), "map_matched": 0, "map_rmse_m": math.nan, "map_spurious": 0}
    from scipy.optimize import linear_sum_assignment

    D = np.linalg.norm(lms[:, None, :2] - pipes[None, :, :2], axis=2)
    ri, ci = linear_sum_assignment(D)
    ok = D[ri, ci] <= max_dist
    d = D[ri[ok], ci[ok]]
    return {
        "map_landmarks": int(lms.shape[0]),
        "map_matched": int(ok.sum()),
        "map_rmse_m": float(np.sqrt(np.mean(d**2))) if d.size else math.nan,
        "map_spurious": int(lms.shape[0] - ok.sum()),
    }


class SlamEstimator:
    """EKF-SLAM in the loop (see the module docstring); one filter and one map for the whole run."""

    #: the pose covariance is kept every this many control samples (for plots)
    COV_EVERY = 10
    #: the map is kept when a landmark enters or leaves it or moves by more than this (m) ...
    MAP_MOVE = 0.01
    #: ... at most once in this many seconds (the last map is always kept)
    MAP_PERIOD = 1.0

    def __init__(self, model, spec: EstimationSpec, start: Pose, control_period: float, scan_record_every: int = 0):
        lp, site, ec = spec.laser, spec.site, spec.estimator
        lp.check_period(control_period)
        self.model, self.spec = model, spec
        self.rng = np.random.default_rng(ec.seed)
        err0 = self.rng.standard_normal(3) * np.asarray(ec.initial_pose_std)
        P0 = np.diag(np.square(np.maximum(ec.initial_pose_std, 1e-6)))
        assoc = AssociationConfig(
            ec.association, ec.gate_probability, confirm_count=ec.confirm_count, confirm_window=10 * lp.scan_period
        )
        self.ekf = EKFSlam(sensor_pose(start, lp) + err0, P0, signature=ec.signature, association=assoc)
        self.floor = MeasurementNoise(ec.range_std, ec.bearing_std, ec.signature_std).matrix(ec.signature)
        radius = float(np.median(site.pipes[:, 2])) if (ec.known_radius and site.pipes.size) else None
        self.extractor = CircleExtractor(known_radius=radius)
        self.M = np.diag([ec.speed_noise**2 + 1e-12, ec.steer_noise**2 + 1e-12])
        self.Q_rate = np.eye(3) * ec.pose_rate_std**2
        self.h = control_period
        self.scan_every = max(1, int(round(lp.scan_period / control_period)))
        self.scan_record_every = scan_record_every
        self._heading = start[2] + err0[2]  # the estimate's heading, followed continuously
        self.cov_t: list[float] = []
        self.covs: list[np.ndarray] = []
        self.scans_t: list[float] = []
        self.scans_r: list[np.ndarray] = []
        self.feature_counts = {"scans": 0, "features": 0, "bad_readings": 0}
        self.last_update = 0.0  # the time of the last update that associated a feature (the start: known)
        self._relative_std = 0.0  # map_relative_std() at the last scan
        self.map_t: list[float] = []
        self.map_snapshots: list[np.ndarray] = []
        self._keep_map(0.0)

    # -- what the controller sees ------------------------------------------------------------------

    def pose(self) -> Pose:
        """The rear-axle pose of the estimate: the EKF's sensor pose moved back by the laser mount."""
        sp = self.ekf.pose
        mx, my, myaw = self.spec.laser.mount
        self._heading = self._heading + wrap(float(sp[2]) - myaw - self._heading)
        c, s = math.cos(self._heading), math.sin(self._heading)
        return float(sp[0] - c * mx + s * my), float(sp[1] - s * mx - c * my), self._heading

    def pose_std(self) -> tuple[float, float, float]:
        C = self.ekf.pose_cov
        return math.sqrt(max(C[0, 0], 0)), math.sqrt(max(C[1, 1], 0)), math.sqrt(max(C[2, 2], 0))

    def pose_cross_cov(self) -> tuple[float, float, float]:
        """The off-diagonal terms (xy, x theta, y theta) of the EKF's pose covariance (the sensor pose,
        as :meth:`pose_std`)."""
        C = self.ekf.pose_cov
        return float(C[0, 1]), float(C[0, 2]), float(C[1, 2])

    @property
    def n_landmarks(self) -> int:
        return self.ekf.n_landmarks

    def landmarks(self) -> np.ndarray:
        """The map estimate (N, 2 or 3): landmark positions in the map frame."""
        return self.ekf.landmarks()

    def lost(self, t: float, watch: MapWatch) -> str:
        """Why the estimate cannot be trusted at ``t`` (:class:`MapWatch`), or ""."""
        return watch.check(t, self.last_update, self._relative_std)

    def map_relative_std(self) -> float:
        """The 1-sigma position uncertainty of the robot relative to its map: the position block of the
        pose covariance conditioned on the landmarks, P_rr - P_rm P_mm^-1 P_mr. The uncertainty in the
        start frame grows along any SLAM tour (the whole map drifts with the robot); relative to the map
        it stays small while the laser keeps measuring landmarks, and grows when it does not."""
        P = self.ekf.cov
        C = P[:2, :2]
        if self.ekf.n_landmarks:
            Prm = P[:2, 3:]
            try:
                C = C - Prm @ np.linalg.solve(P[3:, 3:], Prm.T)
            except np.linalg.LinAlgError:
                pass
        return math.sqrt(max(float(C[0, 0] + C[1, 1]), 0.0))

    def _keep_map(self, t: float, final: bool = False) -> None:
        """Keep the map at ``t`` when it changed (:attr:`MAP_MOVE`, :attr:`MAP_PERIOD`)."""
        lms = self.ekf.landmarks()[:, :2]
        if self.map_snapshots:
            last = self.map_snapshots[-1]
            same = last.shape == lms.shape and (last.size == 0 or float(np.abs(last - lms).max()) <= self.MAP_MOVE)
            if same or (not final and t - self.map_t[-1] < self.MAP_PERIOD):
                return
        self.map_t.append(t)
        self.map_snapshots.append(lms.copy())

    def sample(self, k: int, t: float) -> None:
        """Keep the pose covariance at the sample ``k`` (every :attr:`COV_EVERY`)."""
        if k % self.COV_EVERY == 0:
            self.cov_t.append(t)
            self.covs.append(self.ekf.pose_cov.copy())

    # -- the robot moves and senses ----------------------------------------------------------------

    def advance(self, u1: float, u2: float, h: float) -> tuple[float, float]:
        """Odometry of the applied inputs over ``h`` with noise, and the EKF prediction (6-10).

        Returns the measured (speed, turn rate)."""
        ec, lp = self.spec.estimator, self.spec.laser
        v_m = u1 + self.rng.standard_normal() * ec.speed_noise
        u2_m = u2 + self.rng.standard_normal() * ec.steer_noise
        a, b, _ = lp.mount
        if isinstance(self.model, Car):
            L = self.model.wheelbase
            new, G, V = car_motion(self.ekf.pose, v_m, u2_m, h, L, a, b, midpoint=True)
            w_m = v_m * math.tan(u2_m) / L
        else:
            new, G, V = unicycle_motion(self.ekf.pose, v_m, u2_m, h, a, b, midpoint=True)
            w_m = u2_m
        self.ekf.predict(new, G, V, self.M, self.Q_rate * h)
        self.ekf.pose[2] = wrap(float(self.ekf.pose[2]))
        return v_m, w_m

    def observe(self, true_pose: Pose, k: int, t: float) -> None:
        """At the end of control period ``k`` (time ``t``): a scan of the true site when one is due."""
        if (k + 1) % self.scan_every:
            return
        lp, ec = self.spec.laser, self.spec.estimator
        ranges = scan(true_pose, self.spec.site, lp, self.rng)
        fc = self.feature_counts
        if self.scan_record_every and fc["scans"] % self.scan_record_every == 0:
            self.scans_t.append(t)
            self.scans_r.append(ranges.astype(np.float32))
        f = extract_circles(ranges, lp, self.extractor)
        fc["scans"] += 1
        fc["features"] += len(f.features)
        fc["bad_readings"] += f.bad_readings
        feats = [ft for ft in f.features if ft.range <= ec.feature_max_range]
        if feats:
            z = np.array([ft.z for ft in feats])
            Rk = np.array([ft.cov for ft in feats])
            z[:, 1] = heading_bearings(z[:, 1], lp.mount[2])
            if not ec.signature:
                z = z[:, :2]
                Rk = Rk[:, :2, :2]
            rep = self.ekf.update(z, Rk + self.floor[None], t=t)
            if rep.associated:
                self.last_update = t
            self._keep_map(t)
        self._relative_std = self.map_relative_std()  # once a scan: MapWatch reads it

    def result(self, metrics: dict, t_end: float | None = None) -> ClosedLoopEstimate:
        ekf, site = self.ekf, self.spec.site
        if t_end is not None:
            self._keep_map(t_end, final=True)
        lms = ekf.landmarks().copy()
        n = ekf.n_landmarks
        return ClosedLoopEstimate(
            landmarks=lms,
            landmark_covs=np.array([ekf.landmark_cov(j).copy() for j in range(n)])
            if n
            else np.empty((0, ekf.d, ekf.d)),
            pipes=site.pipes.copy(),
            walls=site.walls.copy(),
            cov_t=np.asarray(self.cov_t),
            pose_covs=np.asarray(self.covs),
            counts={**ekf.counts, **self.feature_counts},
            metrics={**metrics, **map_metrics(lms, site.pipes)},
            scan_t=np.asarray(self.scans_t),
            scans=np.asarray(self.scans_r)
            if self.scans_r
            else np.empty((0, self.spec.laser.n_beams), dtype=np.float32),
            map_t=np.asarray(self.map_t),
            map_count=np.array([len(m) for m in self.map_snapshots], dtype=np.int64),
            map_xy=np.concatenate(self.map_snapshots).reshape(-1, 2),
        )


class PerfectEstimator:
    """The true pose, no map: the closed loop with it is the single-run simulator."""

    def __init__(self, model, start: Pose, landmarks=None) -> None:
        self.model = model
        self._pose = tuple(float(v) for v in start)
        self._landmarks = np.empty((0, 2)) if landmarks is None else np.asarray(landmarks, dtype=float)[:, :2]
        self.n_landmarks = len(self._landmarks)

    def landmarks(self) -> np.ndarray:
        """The true landmarks it was given (a perfect map)."""
        return self._landmarks

    def lost(self, t: float, watch: MapWatch) -> str:
        return ""

    def pose(self) -> Pose:
        return self._pose  # type: ignore[return-value]

    def pose_std(self) -> tuple[float, float, float]:
        return 0.0, 0.0, 0.0

    def pose_cross_cov(self) -> tuple[float, float, float]:
        return 0.0, 0.0, 0.0

    def sample(self, k: int, t: float) -> None:
        pass

    def advance(self, u1: float, u2: float, h: float) -> tuple[float, float]:
        self._pose = self.model.step(*self._pose, u1, u2, h)
        return u1, self.model.turn_rate(u1, u2)

    def observe(self, true_pose: Pose, k: int, t: float) -> None:
        pass

    def result(self, metrics: dict, t_end: float | None = None) -> ClosedLoopEstimate:
        e = np.empty((0, 2))
        return ClosedLoopEstimate(e, np.empty((0, 2, 2)), e, e, np.empty(0), np.empty((0, 3, 3)), {}, metrics)
