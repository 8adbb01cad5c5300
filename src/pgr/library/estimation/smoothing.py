"""A smoothing back end beside the EKF: every pose and reading kept, re-estimated by iSAM2 (GTSAM).

The factor graph (Kaess et al., iSAM2, IJRR 2012; the GTSAM library, Dellaert et al.):

* **Pose nodes** ``X_i``: the sensor pose ``(x, y, phi)``, the EKF's pose, at every scan time and at most
  ``node_interval`` s apart when nothing is seen. A prior on ``X_0`` holds the initial belief.
* **Pose-to-pose factors** (``BetweenFactorPose2``) from the odometry between two nodes, integrated with
  pgr's motion model (the function the EKF predicts with, :mod:`pgr.library.estimation.motion`) from the
  identity in node i's frame; their covariance is propagated with the same Jacobians and noise,
  ``Sigma <- G Sigma G^T + V M V^T + Q dt``, so the EKF and the smoother see the same process model.
* **Range-bearing factors** (``BearingRangeFactor2D``) ``X_i - L_j`` with a **robust kernel**: Cauchy
  by default, ``rho(e) = k^2/2 log(1 + e^2/k^2)`` on the whitened residual ``e`` with ``k = robust_k``
  (2.5: weight 1/2 at 2.5 sigma, 1/17 at 10 sigma), or Huber (quadratic within ``k`` sigma, linear
  outside), or none. Bearings are measured from the heading, counter-clockwise, as in the EKF.
* **Self-calibration** (off by default; ``speed_scale_std``, ``turn_scale_std``, ``turn_bias_std``
  > 0): a vector ``C`` of corrections of the controls, ``u0 (1 + c_v)``, ``u1 (1 + c_w) + b_w``, with a
  zero-mean prior of those standard deviations. The preintegrator carries ``J = d delta / d c``
  (``J <- G J + V B``), and each pose-to-pose factor joins ``X_i``, ``X_i+1`` and ``C`` with the
  odometry ``delta + J c`` (:func:`calibrated_between_error`, a ``gtsam.CustomFactor`` with analytic
  Jacobians). Measured on the datasets (notes of issue 17): no gain on MRCLAM Dataset 6, 0.1 m on
  Victoria Park at about 5x the time; hence off.
* **Noise against the residuals** (:func:`factor_residuals`, :func:`robust_scale`, :func:`redundancy`):
  each component's whitened residuals at the estimate, their robust scale (1.4826 MAD) and the
  components' redundancy numbers ``1 - (J C J^T)_kk / Sigma_kk`` (C from iSAM2's joint marginals), for
  variance-component estimation: ``sigma <- sigma * scale / sqrt(mean redundancy)``, iterated. The
  factors' noise can then differ from the association's (``range_scale``, ``bearing_scale``,
  ``odometry_scale_x``, ``_y``, ``_heading``; 1 by default; Victoria Park's are
  :data:`pgr.studies.dataset_runs.VICTORIA_PARK_SMOOTHER`).
* **The final estimate** (``final_batch``, off by default): after the last reading the whole graph is
  solved once more by Levenberg-Marquardt from iSAM2's estimate, to convergence, and the smoothed path,
  the map and their covariances are that solution's (iSAM2 relinearises only the variables that moved
  more than its threshold); the online estimate stays iSAM2's as it ran.
* In **localisation** (a surveyed map given) each landmark has a prior of ``map_prior_std``
  (1e-4 m): the map is held, only the poses are estimated.

**Incremental.** One ``ISAM2.update`` every ``update_every`` (5) nodes (relinearisation threshold
``relinearize_threshold`` 0.1, checked every ``relinearize_skip`` (10) updates: GTSAM's defaults), so
the newest pose is estimated as the data arrive:
``online`` is that estimate at each record (the newest node and the odometry since), the smoothed
path is every node re-estimated at the end with all readings.

**Association** (what a reading must pass before it becomes a factor):

* *known* (labels): a reading of a mapped landmark is **gated** at ``chi2(2, gate_probability)`` on its
  Mahalanobis distance with ``S = H C H^T + R``, ``C`` the joint marginal covariance of the newest
  pose and that landmark from iSAM2, propagated to the reading's time with the odometry's
  covariance. Readings outside the gate (barcode misreads) are rejected and counted.
* *unknown*: pgr's EKF association (:func:`pgr.library.estimation.association.associate`: the chi-square gate,
  JCBB, the new-landmark test), run unchanged on a view of the smoother that holds the predicted
  pose and the landmarks within reach with their joint marginal covariance from iSAM2. Unpaired
  features far from every landmark are candidates; a candidate seen ``confirm_count`` times within
  ``confirm_window`` s becomes a landmark and **all** its sightings become factors (the EKF can use
  only the last one).

**A team** (:func:`team_smoother_loop`, :class:`SharedGraph`): several robots in one iSAM2, known
association. Each robot has its own pose chain (keys ``x(i + robot * 2^40)``), start prior, odometry
factors and calibration; the landmarks are shared by label, so a landmark mapped by one robot is the
same variable for every robot that reads it, and its readings constrain every robot's heading (a
robot alone cannot observe a heading error made before its first reading: the map turns with it).
The robots' scans and nodes are fed in time order, as one robot's.

GTSAM is an optional dependency (``pip install 'pgr[smoothing]'``); without it the back end is one
line of error (:class:`SmoothingUnavailable`). Marginal covariances from GTSAM are in the pose's
tangent space (body frame); they are rotated into the map frame here before pgr's formulas see them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import DISTRIBUTION, ParameterError, PgrError
from pgr.library.estimation.association import AssociationConfig, associate, chi2_quantile, individual_d2
from pgr.library.estimation.ekf_slam import EKFSlam, control_noise
from pgr.library.estimation.measurement import inverse_measurement
from pgr.library.geometry.pose import wrap
from pgr.library.params import param, validate_fields

__all__ = [
    "SmootherConfig",
    "SmoothingUnavailable",
    "SmootherResult",
    "ISAM2Slam",
    "SharedGraph",
    "RobotStream",
    "smoother_loop",
    "team_smoother_loop",
    "require_gtsam",
    "ROBUST_KERNELS",
    "calibrated_between_error",
    "FactorResiduals",
    "factor_residuals",
    "robust_scale",
    "redundancy",
]

ROBUST_KERNELS = ("cauchy", "huber", "none")


class SmoothingUnavailable(PgrError):
    """The iSAM2 back end was asked for and GTSAM is not installed."""


def require_gtsam():
    """The ``gtsam`` module, or :class:`SmoothingUnavailable` with the one line that says how to get it."""
    try:
        import gtsam
    except ImportError:
        raise SmoothingUnavailable(
            f"--backend isam2 needs GTSAM (the 'smoothing' extra), which is not installed: "
            f"pip install '{DISTRIBUTION}[smoothing]' (or pip install gtsam)"
        ) from None
    return gtsam


def _noise_scale(key: str, doc: str) -> float:
    """A factor-noise scale of SmootherConfig, its range written once: three orders of magnitude either
    way, never so small that a factor's noise underflows to an exact constraint."""
    return param(key, doc, lo=1e-3, hi=1e3, lo_inclusive=True, default=1.0)


@dataclass(frozen=True)
class SmootherConfig:
    """Settings of the iSAM2 back end (the process and measurement noise are the EKF's; ``range_scale``,
    ``bearing_scale`` and ``odometry_scale_*`` scale them in the factors only, e.g. to the scatter of the
    residuals: :func:`factor_residuals`, :func:`robust_scale`, :func:`redundancy`)."""

    robust: str = param(
        "robust", "robust kernel of the range-bearing factors", kind="string", choices=ROBUST_KERNELS, default="cauchy"
    )
    robust_k: float = param(
        "robust_k",
        "width of the robust kernel, in standard deviations of the whitened residual",
        lo=0.0,
        hi=1e3,
        default=2.5,
    )
    node_interval: float = param(
        "node_interval",
        "longest time between two pose nodes when nothing is seen",
        units="s",
        lo=0.0,
        hi=1e4,
        default=1.0,
    )
    relinearize_threshold: float = param(
        "relinearize_threshold",
        "iSAM2 relinearises a variable whose update exceeds this",
        lo=0.0,
        hi=10.0,
        lo_inclusive=True,
        default=0.1,
    )
    relinearize_skip: int = param(
        "relinearize_skip",
        "updates between two relinearisation checks",
        kind="integer",
        lo=1,
        hi=1000,
        lo_inclusive=True,
        default=10,
    )
    odometry_floor: float = param(
        "odometry_floor",
        "standard deviation added to each axis of a pose-to-pose factor (a robot at rest has no lateral "
        "noise, and an exact constraint makes the system indeterminate)",
        units="m, rad",
        lo=0.0,
        hi=1.0,
        lo_inclusive=True,
        default=1e-3,
    )
    odometry_scale_x: float = _noise_scale(
        "odometry_scale_x",
        "factor on the standard deviation of each pose-to-pose factor along its x axis (along track; the "
        "factor's frame), the odometry noise of the vehicle model otherwise (1: the model's)",
    )
    odometry_scale_y: float = _noise_scale(
        "odometry_scale_y",
        "the same across track (the factor's y axis)",
    )
    odometry_scale_heading: float = _noise_scale(
        "odometry_scale_heading",
        "the same for the heading change",
    )
    range_scale: float = _noise_scale(
        "range_scale",
        "factor on the range standard deviation in the range-bearing factors (the association keeps the "
        "readings' own noise; 1: the readings' noise everywhere)",
    )
    bearing_scale: float = _noise_scale(
        "bearing_scale",
        "the same for the bearing standard deviation",
    )
    final_iterations: int = param(
        "final_iterations",
        "extra iSAM2 updates after the last reading (to converge the relinearisation)",
        kind="integer",
        lo=0,
        hi=100,
        lo_inclusive=True,
        default=3,
    )
    final_batch: bool = param(
        "final_batch",
        "after the last reading, the whole graph solved once more by Levenberg-Marquardt from iSAM2's "
        "estimate, to convergence: the smoothed path, the map and their covariances are that solution's "
        "(iSAM2 relinearises only the variables that moved more than the threshold at each update)",
        kind="bool",
        default=False,
    )
    map_prior_std: float = param(
        "map_prior_std",
        "standard deviation of the prior on a surveyed landmark (localisation)",
        units="m",
        lo=0.0,
        hi=1e3,
        default=1e-4,
    )
    wildfire_threshold: float = param(
        "wildfire_threshold",
        "iSAM2 stops back-substitution where the update falls below this",
        lo=0.0,
        hi=10.0,
        lo_inclusive=True,
        default=0.001,
    )
    update_every: int = param(
        "update_every",
        "pose nodes sent to iSAM2 together (1: an update at every node)",
        kind="integer",
        lo=1,
        hi=10_000,
        lo_inclusive=True,
        default=5,
    )
    gate: bool = param("gate", "gate known-association readings on the iSAM2 marginals", kind="bool", default=True)
    unknown_association: str = param(
        "unknown_association",
        "unknown association by the EKF front end run beside the smoother (ekf) or on iSAM2's joint marginals",
        kind="string",
        choices=("ekf", "marginals"),
        default="ekf",
    )
    front_end_reset: float = param(
        "front_end_reset",
        "the EKF front end's mean is replaced by the smoother's estimate this often (0: never)",
        units="s",
        lo=0.0,
        hi=1e6,
        lo_inclusive=True,
        default=10.0,
    )
    speed_scale_std: float = param(
        "speed_scale_std",
        "self-calibration: prior standard deviation of a relative correction of the first control "
        "(the speed: u0 (1 + c_v)), estimated with the path (0: not estimated)",
        lo=0.0,
        hi=1.0,
        lo_inclusive=True,
        default=0.0,
    )
    turn_scale_std: float = param(
        "turn_scale_std",
        "self-calibration: prior standard deviation of a relative correction of the second control "
        "(turn rate or steering angle: u1 (1 + c_w)) (0: not estimated)",
        lo=0.0,
        hi=1.0,
        lo_inclusive=True,
        default=0.0,
    )
    turn_bias_std: float = param(
        "turn_bias_std",
        "self-calibration: prior standard deviation of a bias added to the second control "
        "(u1 + b_w, in its units: rad/s for a turn rate, rad for a steering angle) (0: not estimated)",
        units="control units",
        lo=0.0,
        hi=10.0,
        lo_inclusive=True,
        default=0.0,
    )
    candidate_radius: float = param(
        "candidate_radius",
        "unknown association: landmarks this close to a feature's predicted position are tested against it",
        units="m",
        lo=0.0,
        hi=1e4,
        default=5.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def calibration_stds(self) -> tuple[float, ...]:
        """The prior standard deviations of the estimated calibration (speed scale, turn scale, turn
        bias), the ones not estimated left out; empty: no self-calibration."""
        return tuple(v for v in (self.speed_scale_std, self.turn_scale_std, self.turn_bias_std) if v > 0)

    def calibration_columns(self, u0: float, u1: float) -> np.ndarray:
        """d (u0', u1') / d c for the estimated corrections: u0' = u0 (1 + c_v), u1' = u1 (1 + c_w) + b_w."""
        cols = []
        if self.speed_scale_std > 0:
            cols.append((u0, 0.0))
        if self.turn_scale_std > 0:
            cols.append((0.0, u1))
        if self.turn_bias_std > 0:
            cols.append((0.0, 1.0))
        return np.array(cols, dtype=float).T.reshape(2, len(cols))

    @property
    def calibration_names(self) -> tuple[str, ...]:
        names = (
            ("speed_scale", self.speed_scale_std),
            ("turn_scale", self.turn_scale_std),
            ("turn_bias", self.turn_bias_std),
        )
        return tuple(n for n, v in names if v > 0)


@dataclass
class SmootherResult:
    """What :func:`smoother_loop` produced (the EKF's records, plus the online estimate and the nodes)."""

    poses: np.ndarray  # (K, 3) smoothed, at the odometry records
    dead_reckoning: np.ndarray  # (K, 3)
    online: np.ndarray  # (K, 3) the estimate available at each record's time
    cov_t: np.ndarray
    pose_covs: np.ndarray  # (E, 3, 3) map-frame covariances at ``cov_t``
    scans_used: int
    landmarks: np.ndarray  # (N, 2)
    landmark_covs: np.ndarray  # (N, 2, 2)
    labels: list
    node_t: np.ndarray
    counts: dict = field(default_factory=dict)
    calibration: dict = field(default_factory=dict)  # name -> (estimate, standard deviation)


# ---------------------------------------------------------------------------------------- SE(2) helpers
def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (+) b for poses (..., 3)."""
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    out[..., 1] = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    out[..., 2] = wrap(a[..., 2] + b[..., 2])
    return out


def _inverse(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty_like(a)
    out[..., 0] = -c * a[..., 0] - s * a[..., 1]
    out[..., 1] = s * a[..., 0] - c * a[..., 1]
    out[..., 2] = -a[..., 2]
    return out


def _rot3(phi: float) -> np.ndarray:
    """blockdiag(R(phi), 1): body-frame (tangent) perturbation -> map-frame perturbation of a pose."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _spd(C: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    C = 0.5 * (C + C.T)
    return C + floor * np.eye(C.shape[0])


class _Preintegrator:
    """The odometry since the last node, in that node's frame, with its covariance."""

    def __init__(self, motion, M, Q_rate, calibration=None) -> None:
        self.motion, self.M, self.Q_rate = motion, M, Q_rate
        # SmootherConfig with calibration columns (or None): the Jacobian of delta with respect to the
        # calibration, carried as G J + V B (B = d controls / d calibration), so that a correction c moves
        # the preintegrated odometry to delta + J c without integrating again
        self.calibration = calibration
        self.n_cal = len(calibration.calibration_stds) if calibration is not None else 0
        self.reset()

    def reset(self) -> None:
        self.delta = np.zeros(3)
        self.cov = np.zeros((3, 3))
        self.J = np.zeros((3, self.n_cal))
        self.steps = 0

    def step(self, u0: float, u1: float, dt: float) -> None:
        new, G, V = self.motion(self.delta, u0, u1, dt)
        Mk = control_noise(self.M, u0, u1, dt)
        self.cov = G @ self.cov @ G.T + V @ Mk @ V.T + self.Q_rate * dt
        if self.n_cal:
            self.J = G @ self.J + V @ self.calibration.calibration_columns(u0, u1)
        new[2] = float(wrap(new[2]))
        self.delta = new
        self.steps += 1


def calibrated_between_error(xi, xj, c, delta0, J, H=None):
    """The error of a pose-to-pose factor whose odometry depends on a calibration ``c``.

    The odometry is ``d = delta0 + J c`` (the preintegrated odometry, linear in the correction); the
    error is GTSAM's BetweenFactorPose2 error at that measurement, ``Logmap(D^-1 Xi^-1 Xj)`` (GTSAM
    4.3's Pose2 chart). ``xi``, ``xj``, ``d``: (x, y, theta). With ``H`` a list, it receives the
    Jacobians with respect to Xi, Xj (right perturbations ``X Exp(dx)``, GTSAM's retraction) and c.
    """
    gtsam = require_gtsam()
    d = delta0 + J @ c
    ci, si = math.cos(xi[2]), math.sin(xi[2])
    dx, dy = xj[0] - xi[0], xj[1] - xi[1]
    bx, by = ci * dx + si * dy, -si * dx + ci * dy  # Xi^-1 Xj
    bt = xj[2] - xi[2]
    cd, sd = math.cos(d[2]), math.sin(d[2])
    ex, ey = cd * (bx - d[0]) + sd * (by - d[1]), -sd * (bx - d[0]) + cd * (by - d[1])
    et = float(wrap(bt - d[2]))
    Hlog = np.zeros((3, 3), order="F") if H is not None else None
    e = np.asarray(
        gtsam.Pose2.Logmap(gtsam.Pose2(ex, ey, et), Hlog)
        if H is not None
        else gtsam.Pose2.Logmap(gtsam.Pose2(ex, ey, et)),
        dtype=float,
    ).reshape(3)
    if H is not None:
        ce, se = math.cos(et), math.sin(et)
        Hj = np.array([[ce, -se, 0.0], [se, ce, 0.0], [0.0, 0.0, 1.0]])
        # A left perturbation Pose2(a) E of E moves e by L a, L = [[I, J e_xy], [0, 1]]
        L = np.array([[1.0, 0.0, -ey], [0.0, 1.0, ex], [0.0, 0.0, 1.0]])
        # Xi Pose2(dx): E -> D^-1 Pose2(-dx) D E, a = -Ad(D^-1) dx; Ad(T) = [[R, (ty, -tx)], [0, 1]]
        tx, ty = -(cd * d[0] + sd * d[1]), -(-sd * d[0] + cd * d[1])  # the translation of D^-1
        AdDinv = np.array([[cd, sd, ty], [-sd, cd, -tx], [0.0, 0.0, 1.0]])
        Hi = -L @ AdDinv
        # d + dd = D Pose2(eta), eta = blockdiag(R(-d_theta), 1) dd: E -> Pose2(-eta) E
        Rd = np.array([[cd, sd, 0.0], [-sd, cd, 0.0], [0.0, 0.0, 1.0]])
        Hc = -L @ Rd @ J
        # the Jacobians above are of E's (x, y, theta); a right perturbation of E is
        # blockdiag(R(-theta_E), 1) of that, and Logmap's Jacobian is with respect to it
        T = Hlog @ np.array([[ce, se, 0.0], [-se, ce, 0.0], [0.0, 0.0, 1.0]])
        H[:] = [T @ Hi, T @ Hj, T @ Hc]
    return e


@dataclass
class _FrontEndLandmark:
    xy: np.ndarray  # a new landmark as the EKF front end placed it


@dataclass
class _Candidate:
    position: np.ndarray
    cov: np.ndarray
    seen: int
    last_t: float
    sightings: list  # (node, z (2,), R (2, 2))


class SharedGraph:
    """One iSAM2 and one landmark table that several :class:`ISAM2Slam` robots feed (a team).

    Each robot keeps its own pose chain (keys indexed by robot), preintegrator and start prior; the
    landmarks (by label), the factors waiting to be sent and iSAM2 itself are held here, so that a
    landmark one robot mapped is the same variable for every robot that reads it. An update sent by
    any robot sends everyone's waiting factors, and every robot then reads back its newest node.
    """

    def __init__(self, cfg: SmootherConfig | None = None) -> None:
        gtsam = require_gtsam()
        self.gtsam = gtsam
        self.cfg = cfg or SmootherConfig()
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(self.cfg.relinearize_threshold)
        params.relinearizeSkip = self.cfg.relinearize_skip
        params.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(self.cfg.wildfire_threshold))
        self.isam = gtsam.ISAM2(params)
        self.graph = gtsam.NonlinearFactorGraph()
        self.values = gtsam.Values()
        self.labels: list = []
        self.index: dict = {}
        self.lm_cache: list[np.ndarray] = []  # latest landmark estimates (refreshed when in reach)
        self.lm_sent = 0  # landmarks 0 .. lm_sent - 1 are in iSAM2
        self.robots: list[ISAM2Slam] = []
        self.updates = 0
        self.final = None  # SmootherConfig.final_batch: the batch solution (gtsam.Values) and its marginals
        self.marginals = None
        self.batch_iterations = 0

    def send(self) -> int:
        """One incremental update with everything waiting; returns the number of factors sent."""
        n = self.graph.size()
        self.isam.update(self.graph, self.values)
        self.updates += 1
        self.graph = self.gtsam.NonlinearFactorGraph()
        self.values = self.gtsam.Values()
        self.lm_sent = len(self.labels)
        self.final = self.marginals = None  # a batch solution stands only for the graph it solved
        return n

    def solve_batch(self, max_iterations: int = 100) -> None:
        """The whole graph by Levenberg-Marquardt from iSAM2's estimate (``SmootherConfig.final_batch``):
        ``final`` and ``marginals`` then stand for iSAM2's estimate and marginals in every result."""
        g = self.gtsam
        graph = self.isam.getFactorsUnsafe()
        p = g.LevenbergMarquardtParams()
        p.setMaxIterations(max_iterations)
        opt = g.LevenbergMarquardtOptimizer(graph, self.isam.calculateEstimate(), p)
        self.final = opt.optimize()
        self.batch_iterations = int(opt.iterations())
        self.marginals = g.Marginals(graph, self.final)

    def estimate(self):
        """The estimate of every variable: the batch solution after :meth:`solve_batch`, else iSAM2's."""
        return self.final if self.final is not None else self.isam.calculateEstimate()

    def marginal_covariance(self, key: int) -> np.ndarray:
        """The marginal covariance of one variable: of the batch solution after :meth:`solve_batch`, else
        iSAM2's."""
        src = self.marginals if self.marginals is not None else self.isam
        return np.asarray(src.marginalCovariance(key))


#: robot r's pose keys are symbol("x", i + r * ROBOT_KEY_STRIDE) (robot 0: symbol("x", i), as for one robot)
ROBOT_KEY_STRIDE = 1 << 40


class ISAM2Slam:
    """Range-bearing SLAM (or localisation on a given map) smoothed incrementally by iSAM2.

    Drive it like the EKF: :meth:`advance` with each odometry interval, :meth:`scan` with each scan's
    features (and labels, for known association), :meth:`node` where a pose node is wanted without
    readings, :meth:`finish` at the end. New nodes and factors go to iSAM2 every ``update_every``
    nodes (and whenever the association needs the marginals of something not yet sent).
    """

    def __init__(
        self,
        pose,
        pose_cov,
        motion,
        M: np.ndarray,
        Q_rate: np.ndarray,
        cfg: SmootherConfig | None = None,
        association: AssociationConfig | None = None,
        known_map: dict | None = None,
        t0: float = 0.0,
        front_end=None,
        shared: SharedGraph | None = None,
        robot: int = 0,
    ) -> None:
        gtsam = require_gtsam()
        self.gtsam = gtsam
        self.cfg = cfg or SmootherConfig()
        if shared is not None and (known_map is not None or front_end is not None):
            raise ParameterError("shared", "a team", "known association in SLAM (no known map, no front end)")
        if isinstance(robot, bool) or not isinstance(robot, int) or not 0 <= robot < 1 << 15:
            raise ParameterError("robot", robot, "an integer in [0, 32767]")
        if shared is not None and any(r.robot == robot for r in shared.robots):
            raise ParameterError("robot", robot, "a robot index not yet in the team")
        self.robot = robot
        self._key0 = robot * ROBOT_KEY_STRIDE
        self.association = association or AssociationConfig()
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ParameterError("pose", pose, "[x, y, phi] of finite numbers")
        P0 = np.zeros((3, 3)) if pose_cov is None else np.asarray(pose_cov, dtype=float).reshape(3, 3)
        if not np.all(np.isfinite(P0)) or np.any(np.linalg.eigvalsh(0.5 * (P0 + P0.T)) < -1e-12):
            raise ParameterError("pose_cov", pose_cov, "a finite, symmetric positive semi-definite 3 x 3 matrix")
        self._sh = shared if shared is not None else SharedGraph(self.cfg)
        self._sh.robots.append(self)
        # self-calibration: a correction c of the controls, estimated with the path (SmootherConfig)
        self.n_cal = len(self.cfg.calibration_stds)
        self.pre = _Preintegrator(motion, M, Q_rate, self.cfg if self.n_cal else None)  # odometry since the newest node
        self._cal = np.zeros(self.n_cal)  # the latest estimate of c
        self.node_t: list[float] = [float(t0)]
        self.deltas: list[np.ndarray] = []  # the odometry from node i to node i + 1, in node i's frame
        self.delta_J: list[np.ndarray] = []  # its Jacobian with respect to the calibration (3, n_cal)
        self._candidates: list[_Candidate] = []
        self._models: dict = {}
        sc = (self.cfg.odometry_scale_x, self.cfg.odometry_scale_y, self.cfg.odometry_scale_heading)
        self._odo_scale = None if sc == (1.0, 1.0, 1.0) else np.array(sc)
        self.counts = {
            "predictions": 0,
            "updates": 0,
            "nodes": 1,
            "features": 0,
            "associated": 0,
            "new": 0,
            "rejected": 0,
            "factors": 0,
        }
        self.localize = known_map is not None
        # unknown association by an EKF beside the smoother (:class:`pgr.library.estimation.ekf_slam.EKFSlam`):
        # its landmark j is the smoother's landmark _fe_map[j]
        self.front_end = front_end
        self._fe_motion = (motion, M, Q_rate)
        self._fe_map: dict[int, int] = {}
        self._fe_reset_t = float(t0)
        self._fresh_map: dict[int, int] = {}
        # the prior on the first pose: the map-frame covariance into the tangent (body) frame
        Rt = _rot3(float(p[2])).T
        prior = gtsam.noiseModel.Gaussian.Covariance(_spd(Rt @ P0 @ Rt.T))
        self._sh.graph.add(gtsam.PriorFactorPose2(self._X(0), gtsam.Pose2(*p), prior))
        self._sh.values.insert(self._X(0), gtsam.Pose2(*p))
        if self.n_cal:
            stds = np.array(self.cfg.calibration_stds)
            self._sh.graph.add(
                gtsam.PriorFactorVector(self._C, np.zeros(self.n_cal), gtsam.noiseModel.Diagonal.Sigmas(stds))
            )
            self._sh.values.insert(self._C, np.zeros(self.n_cal))
        if known_map:
            mp = gtsam.noiseModel.Isotropic.Sigma(2, max(self.cfg.map_prior_std, 1e-9))
            for lab, xy in known_map.items():
                j = self._new_landmark_id(lab, np.asarray(xy, dtype=float)[:2])
                if front_end is not None:
                    self._fe_map[front_end.add_landmark(self._sh.lm_cache[j], None, lab)] = j
                self._sh.graph.add(gtsam.PriorFactorPoint2(self._L(j), gtsam.Point2(*self._sh.lm_cache[j]), mp))
                self._sh.values.insert(self._L(j), gtsam.Point2(*self._sh.lm_cache[j]))
        # the newest node in iSAM2, its estimate, and the odometry from it to the newest node
        self._sent = 0
        self._last = p.copy()
        self._chain = (np.zeros(3), np.zeros((3, 3)))
        self._unsent_nodes = 0
        self.node_est = [p.copy()]  # each node's estimate when it was added (the online estimate)
        self.flush()

    # ------------------------------------------------------------------ keys and bookkeeping
    # the iSAM2, the waiting factors and the landmarks are the shared graph's (one robot: its own)
    @property
    def isam(self):
        return self._sh.isam

    @property
    def labels(self) -> list:
        return self._sh.labels

    def _X(self, i: int) -> int:
        return self.gtsam.symbol("x", self._key0 + i)

    def _L(self, j: int) -> int:
        return self.gtsam.symbol("l", j)

    @property
    def _C(self) -> int:
        return self.gtsam.symbol("c", self.robot)

    def _pre_delta(self) -> np.ndarray:
        """The odometry since the newest node, corrected by the latest calibration estimate."""
        if not self.n_cal:
            return self.pre.delta
        d = self.pre.delta + self.pre.J @ self._cal
        d[2] = float(wrap(d[2]))
        return d

    def calibrated_controls(self, u0: float, u1: float) -> tuple[float, float]:
        """The controls corrected by the latest calibration estimate."""
        if not self.n_cal:
            return u0, u1
        B = self.cfg.calibration_columns(u0, u1)
        du = B @ self._cal
        return u0 + float(du[0]), u1 + float(du[1])

    def calibration_estimate(self) -> np.ndarray:
        """The calibration c from all readings (empty without self-calibration)."""
        if not self.n_cal:
            return np.zeros(0)
        if self._sh.final is not None:
            return np.asarray(self._sh.final.atVector(self._C), dtype=float)
        return np.asarray(self.isam.calculateEstimateVector(self._C), dtype=float)

    def calibration(self) -> dict:
        """name -> (estimate, standard deviation) of the self-calibration (empty without)."""
        if not self.n_cal:
            return {}
        c = self.calibration_estimate()
        sd = np.sqrt(np.diag(self._sh.marginal_covariance(self._C)))
        return {n: (float(v), float(e)) for n, v, e in zip(self.cfg.calibration_names, c, sd, strict=True)}

    @property
    def n_nodes(self) -> int:
        return len(self.node_t)

    @property
    def n_landmarks(self) -> int:
        return len(self.labels)

    def _new_landmark_id(self, label, xy: np.ndarray) -> int:
        j = len(self.labels)
        self.labels.append(j if label is None else label)
        if label is not None:
            self._sh.index[label] = j
        self._sh.lm_cache.append(np.asarray(xy, dtype=float).copy())
        return j

    def flush(self) -> None:
        """Send the new nodes, landmarks and factors to iSAM2 (one incremental update).

        Without a front end the newest node's estimate is read back (the online estimate, the guess
        for the next node); with one, the front end's pose serves and the estimate is read back only
        when the front end is reset (reading it costs a back-substitution over the changed tree).
        """
        self.counts["factors"] += self._sh.send()
        self.counts["updates"] += 1
        for r in self._sh.robots:
            r._sent_newest()

    def _sent_newest(self) -> None:
        """After an update: the newest node is in iSAM2; its estimate (the online estimate) read back."""
        newest = self.n_nodes - 1
        if self.n_cal:
            self._cal = np.asarray(self.isam.calculateEstimateVector(self._C), dtype=float)
        if self.front_end is None:
            e = self.isam.calculateEstimatePose2(self._X(newest))
            self._last = np.array([e.x(), e.y(), e.theta()])
            self.node_est[newest] = self._last.copy()
        else:
            self._last = self.node_est[newest].copy()
        self._sent = newest
        self._chain = (np.zeros(3), np.zeros((3, 3)))
        self._unsent_nodes = 0

    def _noise(self, R: np.ndarray):
        """The range-bearing noise model of one reading (pgr's R is (range, bearing); GTSAM's is (bearing, range))."""
        key = R.tobytes()
        model = self._models.get(key)
        if model is None:
            g = self.gtsam
            Rg = np.array([[R[1, 1], R[1, 0]], [R[0, 1], R[0, 0]]])
            sc = (self.cfg.bearing_scale, self.cfg.range_scale)
            if sc != (1.0, 1.0):  # SmootherConfig.range_scale, bearing_scale: the factors' noise only
                Rg = np.array(sc)[:, None] * Rg * np.array(sc)[None, :]
            if Rg[0, 1] == 0.0:
                base = g.noiseModel.Diagonal.Sigmas(np.sqrt(np.diag(Rg)))
            else:
                base = g.noiseModel.Gaussian.Covariance(_spd(Rg))
            k = self.cfg.robust_k
            if self.cfg.robust == "cauchy":
                model = g.noiseModel.Robust.Create(g.noiseModel.mEstimator.Cauchy.Create(k), base)
            elif self.cfg.robust == "huber":
                model = g.noiseModel.Robust.Create(g.noiseModel.mEstimator.Huber.Create(k), base)
            else:
                model = base
            if len(self._models) < 4096:
                self._models[key] = model
        return model

    def _factor(self, node: int, j: int, z: np.ndarray, R: np.ndarray) -> None:
        g = self.gtsam
        f = g.BearingRangeFactor2D(self._X(node), self._L(j), g.Rot2(float(z[1])), float(z[0]), self._noise(R))
        self._sh.graph.add(f)

    # ------------------------------------------------------------------ odometry and nodes
    def advance(self, u0: float, u1: float, dt: float) -> None:
        """Integrate one odometry interval (the EKF's prediction)."""
        if dt > 0:
            self.pre.step(u0, u1, dt)
            self.counts["predictions"] += 1
            fe = self.front_end
            if fe is not None:
                motion, M, Q = self._fe_motion
                new, G, V = motion(fe.pose, *self.calibrated_controls(u0, u1), dt)
                new[2] = float(wrap(new[2]))
                fe.predict(new, G, V, control_noise(M, u0, u1, dt), Q * dt)

    def _since_sent(self) -> tuple[np.ndarray, np.ndarray]:
        """The odometry from the newest node in iSAM2 to now (its frame) and its covariance."""
        a, Ca = self._chain
        b, Cb = self._pre_delta(), self.pre.cov
        c, s = math.cos(a[2]), math.sin(a[2])
        Ja = np.array([[1.0, 0.0, -s * b[0] - c * b[1]], [0.0, 1.0, c * b[0] - s * b[1]], [0.0, 0.0, 1.0]])
        Jb = _rot3(float(a[2]))
        return _compose(a, b), Ja @ Ca @ Ja.T + Jb @ Cb @ Jb.T

    @property
    def predicted_pose(self) -> np.ndarray:
        """The online estimate now: the newest node in iSAM2 with the odometry since (with a front end,
        the front end's pose, which is reset to the smoother's every ``front_end_reset`` s)."""
        if self.front_end is not None:
            return self.front_end.pose.copy()
        return _compose(self._last, self._since_sent()[0])

    def _marginals(self, keys: list[int]) -> np.ndarray:
        """Joint marginal covariance of the newest node in iSAM2 and landmarks ``keys``, in the map frame."""
        if keys and max(keys) >= self._sh.lm_sent:
            self.flush()
        qk = [self._X(self._sent)] + [self._L(j) for j in keys]
        C = np.array(self.isam.jointMarginalCovariance(qk).fullMatrix(), dtype=float)  # blocks in qk's order
        T = _rot3(float(self._last[2]))
        C[:3, :] = T @ C[:3, :]
        C[:, :3] = C[:, :3] @ T.T
        return C

    def _predicted_joint(self, keys: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """(pose now, joint covariance of the pose now and landmarks ``keys``) in the map frame: the
        newest node in iSAM2 and its marginals carried forward by the odometry since (an EKF prediction)."""
        C = self._marginals(keys)
        d, Cd = self._since_sent()
        last = self._last
        c, s = math.cos(last[2]), math.sin(last[2])
        Ji = np.array([[1.0, 0.0, -s * d[0] - c * d[1]], [0.0, 1.0, c * d[0] - s * d[1]], [0.0, 0.0, 1.0]])
        Jd = _rot3(float(last[2]))
        P = C.copy()
        P[:3, :3] = Ji @ C[:3, :3] @ Ji.T + Jd @ Cd @ Jd.T
        P[:3, 3:] = Ji @ C[:3, 3:]
        P[3:, :3] = P[:3, 3:].T
        return _compose(last, d), 0.5 * (P + P.T)

    def _new_node(self, t: float) -> int:
        """A node at ``t`` joined to the newest one by the odometry since (sent at the next flush)."""
        g = self.gtsam
        i = self.n_nodes - 1
        d = self.pre.delta
        A = _rot3(float(d[2])).T  # the covariance of delta, (x, y, phi) in node i's frame, into the tangent at delta
        C = A @ self.pre.cov @ A.T
        if self._odo_scale is not None:  # SmootherConfig.odometry_scale_*: per axis of the factor's frame
            C = self._odo_scale[:, None] * C * self._odo_scale[None, :]
        noise = g.noiseModel.Gaussian.Covariance(_spd(C, self.cfg.odometry_floor**2))
        if self.n_cal:
            self._sh.graph.add(self._calibrated_factor(i, noise))
        else:
            self._sh.graph.add(g.BetweenFactorPose2(self._X(i), self._X(i + 1), g.Pose2(*d), noise))
        self.deltas.append(d.copy())  # uncorrected; with self-calibration d + delta_J[i] c
        self.delta_J.append(self.pre.J.copy())
        self._chain = self._since_sent()
        guess = self.predicted_pose if self.front_end is not None else _compose(self._last, self._chain[0])
        self._sh.values.insert(self._X(i + 1), g.Pose2(*guess))
        self.node_t.append(float(t))
        self.node_est.append(guess)
        self.pre.reset()
        self.counts["nodes"] += 1
        self._unsent_nodes += 1
        return i + 1

    def _calibrated_factor(self, i: int, noise):
        """The pose-to-pose factor X_i - X_(i+1) - C: the odometry delta0 + J c (:func:`calibrated_between_error`)."""
        g = self.gtsam
        delta0, J = self.pre.delta.copy(), self.pre.J.copy()
        kc = self._C

        def error(this, values, H):
            pi, pj = values.atPose2(this.keys()[0]), values.atPose2(this.keys()[1])
            xi = (pi.x(), pi.y(), pi.theta())
            xj = (pj.x(), pj.y(), pj.theta())
            out: list | None = [] if H is not None else None
            e = calibrated_between_error(xi, xj, values.atVector(this.keys()[2]), delta0, J, out)
            if H is not None:
                H[0], H[1], H[2] = out
            return e

        return g.CustomFactor(noise, [self._X(i), self._X(i + 1), kc], error)

    def _maybe_flush(self) -> None:
        if self._unsent_nodes >= self.cfg.update_every:
            self.flush()

    def node(self, t: float) -> None:
        """A pose node at ``t`` with no readings (nothing seen for ``node_interval`` s)."""
        if self.pre.steps == 0:
            return
        self._new_node(t)
        self._maybe_flush()

    # ------------------------------------------------------------------ readings
    def _refresh(self, js) -> None:
        for j in js:
            if j < self._sh.lm_sent:
                self._sh.lm_cache[j] = np.asarray(self.isam.calculateEstimatePoint2(self._L(j)), dtype=float)

    def scan(self, z: np.ndarray, R: np.ndarray, t: float, labels=None) -> None:
        """The features ``z`` (k, 2: range, bearing) of one scan at ``t`` with noise ``R`` ((2, 2) or (k, 2, 2))."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        k = z.shape[0]
        if k == 0 or z.size == 0:
            return
        if z.shape[1] != 2:
            raise ParameterError("z", z.shape, "features with 2 columns (range, bearing); no signature here")
        if not np.all(np.isfinite(z)):
            raise ParameterError("z", "non-finite values", "finite ranges and bearings (drop bad readings first)")
        R = np.asarray(R, dtype=float)
        if R.ndim == 2:
            R = np.broadcast_to(R, (k, 2, 2))
        if R.shape != (k, 2, 2):
            raise ParameterError("R", R.shape, f"(2, 2) or ({k}, 2, 2)")
        self.counts["features"] += k
        pending = None
        if labels is not None:
            labels = list(labels)
            if len(labels) != k:
                raise ParameterError("labels", len(labels), f"one label per feature ({k})")
            pairs, fresh = self._known(z, R, labels)
        elif self.front_end is not None:
            pairs, fresh = self._front_end(z, R, t)
        else:
            pairs, pending = self._unknown(z, R)
            fresh = []
        fresh_map = self._fresh_map if labels is None and self.front_end is not None else {}
        guess = self.predicted_pose
        node = self.n_nodes - 1 if self.pre.steps == 0 else self._new_node(t)  # no motion: the newest node
        for i, j in pairs:
            self._factor(node, j, z[i], R[i])
        self.counts["associated"] += len(pairs)
        for i, lab in fresh:
            if isinstance(lab, _FrontEndLandmark):  # the front end's estimate, and no label
                xy, lab = lab.xy, None
            else:
                xy = inverse_measurement(guess, z[i], False)[0]
            j = self._new_landmark_id(lab, xy)
            j_fe = fresh_map.get(i)
            if j_fe is not None:
                self._fe_map[j_fe] = j
            self._sh.values.insert(self._L(j), self.gtsam.Point2(*xy))
            self._factor(node, j, z[i], R[i])
            self.counts["new"] += 1
        if pending is not None:
            self._candidates_step(node, t, *pending)
        self._maybe_flush()

    def _known(self, z, R, labels):
        pairs, fresh, seen = [], [], set()
        known = [(i, self._sh.index[lab]) for i, lab in enumerate(labels) if lab in self._sh.index]
        for i, lab in enumerate(labels):
            if lab in self._sh.index:
                continue
            if self.localize:  # not on the given map: the map is held
                self.counts["unmapped"] = self.counts.get("unmapped", 0) + 1
                continue
            if lab in seen:  # the same new landmark twice in one scan: keep the first
                self.counts["rejected"] += 1
                continue
            seen.add(lab)
            fresh.append((i, lab))
        if not known or not self.cfg.gate:
            return known, fresh
        js = sorted({j for _, j in known})
        if not self.localize:
            self._refresh(js)
        pose, C = self._predicted_joint(js)
        view = EKFSlam.from_state(np.concatenate([pose, np.ravel([self._sh.lm_cache[j] for j in js])]), C)
        local = {j: a for a, j in enumerate(js)}
        fi = np.array([i for i, _ in known])
        cand = np.array([local[j] for _, j in known])
        d2 = individual_d2(view, z[fi], R[fi], cand)[np.arange(len(known)), np.arange(len(known))]
        gate = chi2_quantile(2, self.association.gate_probability)
        for (i, j), v in zip(known, d2, strict=True):
            if v < gate:
                pairs.append((i, j))
            else:
                self.counts["rejected"] += 1
        return pairs, fresh

    def _front_end(self, z, R, t):
        """Unknown association by the EKF front end: its pairs, its new landmarks."""
        fe = self.front_end
        if self.cfg.front_end_reset > 0 and t - self._fe_reset_t >= self.cfg.front_end_reset:
            self._reset_front_end()
            self._fe_reset_t = t
        n0 = fe.n_landmarks
        rep = fe.update(z, R, t=t)
        self.counts["rejected"] += len(rep.rejected)
        pairs = [(i, self._fe_map[j]) for i, j in rep.associated if j in self._fe_map]
        fresh = []
        self._fresh_map = {}
        for a, i in enumerate(rep.new):
            j_fe = n0 + a
            fresh.append((i, _FrontEndLandmark(fe.landmarks()[j_fe, :2].copy())))
            self._fresh_map[i] = j_fe
        return pairs, fresh

    def _reset_front_end(self) -> None:
        """The front end's mean (pose and landmarks) replaced by the smoother's estimate; its covariance kept."""
        self.flush()
        fe = self.front_end
        est = self.isam.calculateEstimate()
        e = est.atPose2(self._X(self._sent))
        self._last = np.array([e.x(), e.y(), e.theta()])
        self.node_est[self._sent] = self._last.copy()
        x = fe.mean
        x[:3] = _compose(self._last, self.pre.delta)
        for j_fe, j in self._fe_map.items():
            if j < self._sh.lm_sent and not self.localize:
                xy = np.asarray(est.atPoint2(self._L(j)), dtype=float)
                x[3 + fe.d * j_fe : 5 + fe.d * j_fe] = xy
                self._sh.lm_cache[j] = xy
        self.counts["front_end_resets"] = self.counts.get("front_end_resets", 0) + 1

    def _unknown(self, z, R):
        cfg = self.association
        pose = self.predicted_pose
        js: list[int] = []
        if self.n_landmarks:
            # the landmarks within candidate_radius of a feature's predicted position (the joint
            # marginal is computed for these only)
            ang = pose[2] + z[:, 1]
            fx = pose[0] + z[:, 0] * np.cos(ang)
            fy = pose[1] + z[:, 0] * np.sin(ang)
            lm = np.array(self._sh.lm_cache)
            d = np.hypot(lm[:, None, 0] - fx[None, :], lm[:, None, 1] - fy[None, :]).min(axis=1)
            js = [int(j) for j in np.flatnonzero(d <= self.cfg.candidate_radius)]
        self._refresh(js)
        pose, C = self._predicted_joint(js)
        pairs: list = []
        unmatched = list(range(z.shape[0]))
        if js:
            view = EKFSlam.from_state(np.concatenate([pose, np.ravel([self._sh.lm_cache[j] for j in js])]), C)
            res = associate(view, z, R, cfg)
            pairs = [(i, js[c]) for i, c in res.pairs]
            unmatched = res.unmatched
            self.counts["rejected"] += len(res.rejected)
        if self.localize:  # the map is held: nothing new enters it
            self.counts["unmapped"] = self.counts.get("unmapped", 0) + len(unmatched)
            return pairs, None
        return pairs, (pose, C[:3, :3], z, R, unmatched)

    def _candidates_step(self, node: int, t: float, pose, Prr, z, R, unmatched) -> None:
        """New-landmark candidates (unknown association), as the EKF's; a confirmed one enters the
        graph with every sighting."""
        cfg = self.association
        self._candidates = [c for c in self._candidates if t - c.last_t <= cfg.confirm_window]
        gate = chi2_quantile(2, cfg.gate_probability)
        used: set[int] = set()
        confirmed: list[_Candidate] = []
        for i in unmatched:
            lm, Gr, Gz = inverse_measurement(pose, z[i], False)
            C = Gr @ Prr @ Gr.T + Gz @ R[i] @ Gz.T
            sighting = (node, z[i].copy(), np.array(R[i]))
            best, best_d2 = -1, math.inf
            for ci, c in enumerate(self._candidates):
                if ci in used:
                    continue
                e = lm - c.position
                try:
                    d2 = float(e @ np.linalg.solve(C + c.cov, e))
                except np.linalg.LinAlgError:
                    continue
                if d2 < best_d2:
                    best, best_d2 = ci, d2
            if best >= 0 and best_d2 < gate:
                c = self._candidates[best]
                used.add(best)
                c.seen += 1
                c.last_t = t
                c.position, c.cov = lm, C  # keep the latest sighting: the pose has moved on
                c.sightings.append(sighting)
                if c.seen >= cfg.confirm_count:
                    confirmed.append(c)
            else:
                self._candidates.append(_Candidate(lm, C, 1, t, [sighting]))
                used.add(len(self._candidates) - 1)
                if cfg.confirm_count <= 1:
                    confirmed.append(self._candidates[-1])
        for c in confirmed:
            j = self._new_landmark_id(None, c.position)
            self._sh.values.insert(self._L(j), self.gtsam.Point2(*c.position))
            for nd, zz, RR in c.sightings:
                self._factor(nd, j, zz, RR)
            self.counts["new"] += 1
            self.counts["associated"] += len(c.sightings) - 1
        if confirmed:
            self._candidates = [c for c in self._candidates if not any(c is d for d in confirmed)]

    # ------------------------------------------------------------------ the end
    def finish(self, t: float, iterate: bool = True) -> None:
        """A node at ``t`` for the odometry after the newest node, the last update, the extra iterations
        (``iterate=False``: not yet; a team iterates once all its robots have finished)."""
        if self.pre.steps:
            self._new_node(max(float(t), self.node_t[-1] + 1e-9))
        self.flush()
        if not iterate:
            return
        for _ in range(self.cfg.final_iterations):
            self.isam.update()
            self.counts["updates"] += 1
        if self.cfg.final_batch:
            self._sh.solve_batch()
            self.counts["final_batch_iterations"] = self._sh.batch_iterations

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(node poses (n, 3), landmarks (N, 2)) from all readings."""
        est = self._sh.estimate()
        nodes = np.array([[p.x(), p.y(), p.theta()] for p in (est.atPose2(self._X(i)) for i in range(self.n_nodes))])
        lms = np.array([est.atPoint2(self._L(j)) for j in range(self.n_landmarks)]).reshape(-1, 2)
        return nodes, lms

    def pose_cov(self, i: int, pose: np.ndarray) -> np.ndarray:
        """The map-frame marginal covariance of node ``i`` (at its estimate ``pose``)."""
        T = _rot3(float(pose[2]))
        return T @ self._sh.marginal_covariance(self._X(i)) @ T.T

    def landmark_cov(self, j: int) -> np.ndarray:
        return self._sh.marginal_covariance(self._L(j))


def smoother_loop(
    x0,
    P0,
    odo_t: np.ndarray,
    controls: np.ndarray,
    motion,
    M: np.ndarray,
    Q_rate: np.ndarray,
    scan_t: np.ndarray,
    scans: list[np.ndarray],
    R_of,
    labels: list | None = None,
    cfg: SmootherConfig | None = None,
    association: AssociationConfig | None = None,
    known_map: dict | None = None,
    n_covs: int = 100,
) -> SmootherResult:
    """The EKF's :func:`pgr.studies.dataset_runs.filter_loop` with iSAM2: the same odometry intervals, the
    same scans, the same noise; returns the smoothed path at every odometry record, the online
    estimate and dead reckoning beside it."""
    import scipy.linalg.blas  # noqa: F401  (loaded before the limit, so that the limit covers its BLAS too)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: one BLAS thread (as the EKF's loop)
        return _smoother_loop(
            x0, P0, odo_t, controls, motion, M, Q_rate, scan_t, scans, R_of, labels, cfg, association, known_map, n_covs
        )


def _smoother_loop(
    x0, P0, odo_t, controls, motion, M, Q_rate, scan_t, scans, R_of, labels, cfg, association, known_map, n_covs
) -> SmootherResult:
    cfg = cfg or SmootherConfig()
    odo_t = np.asarray(odo_t, dtype=float)
    front_end = None
    if labels is None and cfg.unknown_association == "ekf":
        front_end = EKFSlam(x0, P0, association=association)
        if known_map is not None:
            front_end.grow_map = False
    sm = ISAM2Slam(x0, P0, motion, M, Q_rate, cfg, association, known_map, t0=float(odo_t[0]), front_end=front_end)
    run = _RobotRun(sm, x0, odo_t, controls, motion, scan_t, scans, R_of, labels, cfg)
    for _ in run.events():
        pass
    sm.finish(float(odo_t[-1]))
    return run.result(n_covs)


class _RobotRun:
    """One robot's records through the smoother: :meth:`events` feeds its odometry and scans in time
    order (a generator that yields the time of its next event before doing it, so that a team can
    merge several robots' streams), :meth:`result` makes the path at the records at the end."""

    def __init__(self, sm: ISAM2Slam, x0, odo_t, controls, motion, scan_t, scans, R_of, labels, cfg) -> None:
        self.sm, self.odo_t, self.controls, self.motion = sm, odo_t, controls, motion
        self.scan_t, self.scans, self.R_of, self.labels, self.cfg = scan_t, scans, R_of, labels, cfg
        self.x0 = np.asarray(x0, dtype=float)
        K = odo_t.size
        self.rec_node = np.zeros(K, dtype=np.int64)
        self.rec_delta = np.zeros((K, 3))  # the odometry since the record's node (uncorrected)
        self.rec_J = np.zeros((K, 3, sm.n_cal))  # its Jacobian with respect to the calibration
        self.rec_online = np.zeros((K, 3))  # the same, corrected by the calibration estimated by then
        self.dr = np.empty((K, 3))
        self.dr[0] = self.x0
        self.used = 0

    def _scan(self, si: int) -> None:
        z = self.scans[si]
        if len(z):
            self.sm.scan(z, self.R_of(z), float(self.scan_t[si]), None if self.labels is None else self.labels[si])
            self.used += 1

    def events(self):
        sm, odo_t, controls, motion, scan_t, cfg = (
            self.sm,
            self.odo_t,
            self.controls,
            self.motion,
            self.scan_t,
            self.cfg,
        )
        K = odo_t.size
        dr_pose = self.dr[0].copy()
        t_last = float(odo_t[0])
        s, S = 0, len(scan_t)
        while s < S and scan_t[s] < t_last:  # scans before the first control: at the initial pose
            yield t_last
            self._scan(s)
            s += 1
        for k in range(K - 1):
            u0, u1 = float(controls[k, 0]), float(controls[k, 1])
            t_next = float(odo_t[k + 1])
            while s < S and scan_t[s] < t_next:
                ts = float(scan_t[s])
                yield ts
                sm.advance(u0, u1, ts - t_last)
                t_last = max(t_last, ts)
                self._scan(s)
                s += 1
            sm.advance(u0, u1, t_next - t_last)
            t_last = max(t_last, t_next)
            if t_next - sm.node_t[-1] >= cfg.node_interval:
                yield t_next  # a node: it enters the shared graph
                sm.node(t_next)
            self.rec_node[k + 1] = sm.n_nodes - 1
            self.rec_delta[k + 1] = sm.pre.delta
            if sm.n_cal:
                self.rec_J[k + 1] = sm.pre.J
                self.rec_online[k + 1] = sm._pre_delta()
            dr_pose = motion(dr_pose, u0, u1, t_next - float(odo_t[k]))[0]
            self.dr[k + 1] = dr_pose

    def result(self, n_covs: int) -> SmootherResult:
        """The smoothed path at every record (after :meth:`ISAM2Slam.finish`), the online estimate, the rest."""
        sm, odo_t, rec_node, rec_delta = self.sm, self.odo_t, self.rec_node, self.rec_delta
        # the online estimate at each record: its node as estimated when it was added, with the odometry since
        online = _compose(np.array(sm.node_est)[rec_node], self.rec_online if sm.n_cal else rec_delta)
        online[0] = self.x0
        nodes, lms = sm.estimate()
        node_t = np.asarray(sm.node_t)
        total = np.zeros((len(nodes), 3))
        total[: len(sm.deltas)] = np.array(sm.deltas).reshape(-1, 3)
        if sm.n_cal:  # the odometry corrected by the final calibration
            c = sm.calibration_estimate()
            rec_delta = rec_delta + self.rec_J @ c
            rec_delta[:, 2] = wrap(rec_delta[:, 2])
            total[: len(sm.deltas)] += np.array(sm.delta_J).reshape(-1, 3, sm.n_cal) @ c
            total[:, 2] = wrap(total[:, 2])
        # the path: each record from the node before it with the odometry since, blended towards the node
        # after it so that the path is continuous (the odometry between two nodes is not their estimate's)
        a = _compose(nodes[rec_node], rec_delta)
        nxt = np.minimum(rec_node + 1, len(nodes) - 1)
        has_next = nxt > rec_node
        poses = a.copy()
        if np.any(has_next):
            # b: the same record reached backwards from node i+1, X_{i+1} (-) Delta_i,i+1^-1 (+) delta
            b = _compose(nodes[nxt], _compose(_inverse(total[rec_node]), rec_delta))
            span = np.maximum(node_t[nxt] - node_t[rec_node], 1e-12)
            w = np.clip((odo_t - node_t[rec_node]) / span, 0.0, 1.0)[:, None] * has_next[:, None]
            diff = b - a
            diff[:, 2] = wrap(diff[:, 2])
            poses = a + w * diff
            poses[:, 2] = wrap(poses[:, 2])
        step = max(1, sm.n_nodes // max(n_covs, 1))
        cov_idx = list(range(0, sm.n_nodes, step))
        covs = np.array([sm.pose_cov(i, nodes[i]) for i in cov_idx]).reshape(-1, 3, 3)
        lcovs = np.array([sm.landmark_cov(j) for j in range(sm.n_landmarks)]).reshape(-1, 2, 2)
        return SmootherResult(
            poses,
            self.dr,
            online,
            node_t[cov_idx],
            covs,
            self.used,
            lms,
            lcovs,
            list(sm.labels),
            node_t,
            dict(sm.counts),
            sm.calibration(),
        )


@dataclass(frozen=True)
class RobotStream:
    """One robot's inputs to :func:`team_smoother_loop` (the arguments of :func:`smoother_loop` that
    belong to one robot; the settings and the landmarks are the team's)."""

    x0: np.ndarray
    P0: np.ndarray
    odo_t: np.ndarray
    controls: np.ndarray
    motion: object
    M: object
    Q_rate: np.ndarray
    scan_t: np.ndarray
    scans: list
    R_of: object
    labels: list


def team_smoother_loop(
    streams: list[RobotStream],
    cfg: SmootherConfig | None = None,
    association: AssociationConfig | None = None,
    n_covs: int = 100,
) -> list[SmootherResult]:
    """:func:`smoother_loop` for a team: several robots, known association, in one iSAM2.

    Each robot has its own pose chain, start prior and odometry; the landmarks (by label) are shared,
    so a robot's readings of a landmark another robot mapped constrain both. The robots' records are
    fed in time order (merged), online, as one robot's are. Returns one result per stream; each holds
    the shared map (the same landmarks in every result) and its own robot's counts.
    """
    import scipy.linalg.blas  # noqa: F401  (loaded before the limit, so that the limit covers its BLAS too)
    from threadpoolctl import threadpool_limits

    if not streams:
        raise ParameterError("streams", 0, "at least one robot")
    for r, st in enumerate(streams):
        if st.labels is None or len(st.labels) != len(st.scans):
            raise ParameterError(f"streams[{r}].labels", "missing", "one list of labels per scan (known association)")
    with threadpool_limits(limits=1, user_api="blas"):
        import heapq

        cfg = cfg or SmootherConfig()
        shared = SharedGraph(cfg)
        runs = []
        for r, st in enumerate(streams):
            odo_t = np.asarray(st.odo_t, dtype=float)
            sm = ISAM2Slam(
                st.x0, st.P0, st.motion, st.M, st.Q_rate, cfg, association, t0=float(odo_t[0]), shared=shared, robot=r
            )
            runs.append(
                _RobotRun(sm, st.x0, odo_t, st.controls, st.motion, st.scan_t, st.scans, st.R_of, st.labels, cfg)
            )
        gens = [run.events() for run in runs]
        heap = []
        for r, g in enumerate(gens):
            t = next(g, None)
            if t is not None:
                heap.append((t, r))
        heapq.heapify(heap)
        while heap:  # the earliest pending event of any robot next (ties: the lower robot index)
            _, r = heapq.heappop(heap)
            t = next(gens[r], None)
            if t is not None:
                heapq.heappush(heap, (t, r))
        for run in runs:
            run.sm.finish(float(run.odo_t[-1]), iterate=False)
        for _ in range(cfg.final_iterations):
            shared.isam.update()
        if cfg.final_batch:
            shared.solve_batch()
            for run in runs:
                run.sm.counts["final_batch_iterations"] = shared.batch_iterations
        return [run.result(n_covs) for run in runs]


# ---------------------------------------------------------------------------------------- noise against residuals
@dataclass
class FactorResiduals:
    """The residuals of one factor type at an estimate, per component: ``error`` (n, k) unwhitened (the
    factor's own ``unwhitenedError``: estimate minus measurement), ``sigma`` (n, k) the standard deviation
    of each component in its noise model (the square root of the covariance's diagonal; the base model of
    a robust one), ``index`` (n,) the factor's position in the graph. ``components`` names the columns."""

    components: tuple[str, ...]
    error: np.ndarray
    sigma: np.ndarray
    index: np.ndarray

    @property
    def whitened(self) -> np.ndarray:
        return self.error / self.sigma


def factor_residuals(graph, values) -> dict[str, FactorResiduals]:
    """The residuals of the range-bearing (``range_bearing``: range, bearing) and pose-to-pose
    (``odometry``: dx, dy, dtheta in the factor's frame, GTSAM's ``Local(measured, X_i^-1 X_j)``)
    factors of ``graph`` at ``values``; other factors are left out, among them the self-calibrated
    pose-to-pose factors (``gtsam.CustomFactor``), so with self-calibration ``odometry`` is empty."""
    gtsam = require_gtsam()
    rows: dict[str, tuple[list, list, list]] = {"range_bearing": ([], [], []), "odometry": ([], [], [])}
    for i in range(graph.size()):
        f = graph.at(i)
        if isinstance(f, gtsam.BearingRangeFactor2D):
            e = np.asarray(f.unwhitenedError(values), dtype=float)[::-1]  # GTSAM's (bearing, range)
            nm = f.noiseModel()
            base = nm.noise() if isinstance(nm, gtsam.noiseModel.Robust) else nm
            sig = np.sqrt(np.diag(np.asarray(base.covariance(), dtype=float)))[::-1]
            kind = "range_bearing"
        elif isinstance(f, gtsam.BetweenFactorPose2):
            e = np.asarray(f.unwhitenedError(values), dtype=float)
            sig = np.sqrt(np.diag(np.asarray(f.noiseModel().covariance(), dtype=float)))
            kind = "odometry"
        else:
            continue
        rows[kind][0].append(e)
        rows[kind][1].append(sig)
        rows[kind][2].append(i)
    names = {"range_bearing": ("range", "bearing"), "odometry": ("dx", "dy", "dtheta")}
    out = {}
    for kind, (e, sig, idx) in rows.items():
        k = len(names[kind])
        out[kind] = FactorResiduals(
            names[kind],
            np.array(e, dtype=float).reshape(-1, k),
            np.array(sig, dtype=float).reshape(-1, k),
            np.array(idx, dtype=np.int64),
        )
    return out


def robust_scale(whitened: np.ndarray, redundancy=None) -> np.ndarray:
    """Per column, the robust standard deviation of ``whitened`` residuals (1.4826 times the median
    absolute deviation about the median), divided by the square root of the column's mean
    ``redundancy`` (the share of a residual's variance that is left after the fit; 1 if not given): the
    factor by which each component's standard deviation must be multiplied for the noise model to match
    the residuals (one step of variance-component estimation, robust to outliers)."""
    w = np.asarray(whitened, dtype=float)
    if w.ndim != 2 or w.shape[0] == 0 or not np.all(np.isfinite(w)):
        raise ParameterError("whitened", w.shape, "an (n, k) array of finite residuals, n >= 1")
    med = np.median(w, axis=0)
    s = 1.4826 * np.median(np.abs(w - med), axis=0)
    if redundancy is not None:
        r = np.asarray(redundancy, dtype=float).reshape(-1)
        if r.shape != s.shape or not np.all((r > 0) & (r <= 1 + 1e-9)):
            raise ParameterError("redundancy", redundancy, f"{s.size} numbers in (0, 1]")
        s = s / np.sqrt(r)
    return s


def redundancy(isam, graph, values, indices, eps: float = 1e-6) -> np.ndarray:
    """Each component's redundancy number of the factors ``indices`` of ``graph`` at ``values`` (iSAM2's
    estimate): ``1 - (J C J^T)_kk / Sigma_kk``, with J the Jacobian of the unwhitened error (numerical,
    in GTSAM's tangent spaces), C the joint marginal covariance of the factor's variables from ``isam``
    and Sigma the component's variance in the noise model (the base model of a robust one, the weight
    of the kernel left out), in the components' order of :func:`factor_residuals`. The factors must be
    of one type; returns (len(indices), k). Its sum over all of a graph's components (diagonal noise
    models) is the number of readings less the number of unknowns. ``isam`` may be anything with
    ``jointMarginalCovariance(keys)``: an ISAM2, or the ``gtsam.Marginals`` of a batch solution."""
    if not (isinstance(eps, float) and 0.0 < eps < 1e-2):
        raise ParameterError("eps", eps, "a step 0 < eps < 0.01")
    gtsam = require_gtsam()
    out = []
    for i in indices:
        f = graph.at(int(i))
        keys = list(f.keys())
        point = [chr(gtsam.Symbol(k).chr()) == "l" for k in keys]  # landmarks l(j); poses x(i)
        local = gtsam.Values()
        for key, pt in zip(keys, point, strict=True):
            if pt:
                local.insert(key, gtsam.Point2(*np.asarray(values.atPoint2(key), dtype=float)))
            else:
                local.insert(key, values.atPose2(key))
        e0 = np.asarray(f.unwhitenedError(local), dtype=float)
        cols = []
        for key, pt in zip(keys, point, strict=True):
            for d in range(2 if pt else 3):
                v2 = gtsam.Values(local)
                if pt:
                    v2.update(key, np.asarray(local.atPoint2(key), dtype=float) + eps * np.eye(2)[d])
                else:
                    v2.update(key, local.atPose2(key).retract(eps * np.eye(3)[d]))
                de = np.asarray(f.unwhitenedError(v2), dtype=float) - e0
                if de.size == 2:  # bearing: an angle
                    de[0] = float(wrap(de[0]))
                cols.append(de / eps)
        J = np.column_stack(cols)
        C = np.asarray(isam.jointMarginalCovariance(keys).fullMatrix(), dtype=float)
        nm = f.noiseModel()
        base = nm.noise() if isinstance(nm, gtsam.noiseModel.Robust) else nm
        S = np.diag(np.asarray(base.covariance(), dtype=float))
        r = 1.0 - np.diag(J @ C @ J.T) / S
        out.append(r[::-1] if isinstance(f, gtsam.BearingRangeFactor2D) else r)
    return np.array(out, dtype=float)
