"""EKF-SLAM over the real datasets: the filter loop, dead reckoning, alignment and error metrics.

The loop is event-driven: odometry record k holds its control from t_k to t_(k+1); a scan that
falls inside that interval is preceded by a prediction to its time. Dead reckoning integrates the
same motion model with the same controls and no updates, so the two are compared on equal terms.

Alignments (what ``position_rmse_m`` means):

* **Victoria Park** has no ground truth, only GPS in a local east-north frame, and the initial
  heading is not recorded. The filter starts at the first GPS fix with heading 36 deg (the usual
  choice); the errors are then taken after the **rigid 2-D alignment** (rotation and translation,
  no scale; least squares over the GPS fixes in the run, Umeyama 1991) of the estimated path onto
  the fixes. GPS jumps (:func:`gps_jumps`: a fix 10 m from the median of its neighbours) are left
  out and counted; the error over all fixes is reported beside (``position_rmse_all_fixes_m``).
  Dead reckoning is aligned the same way, by its own best fit. The errors in the start
  frame without any fit are reported beside them (``*_anchored_m``).
* **MRCLAM**: the filter starts at the Vicon pose at the first odometry time, so the map frame *is*
  the ground-truth frame and no fit is made. Landmark errors compare each mapped landmark with its
  surveyed position (by label with known association; by a one-to-one assignment within 1 m with
  unknown association, the unmatched ones counted as spurious).
"""

from __future__ import annotations

import bisect
import math
import time as _time
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from pgr.library.datasets.loaders import VICTORIA_PARK_VEHICLE, MRCLAMRobot, VictoriaPark
from pgr.library.errors import ParameterError
from pgr.library.estimation import kernel as _kernel
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.ekf_slam import EKFSlam, StepNoise, control_noise
from pgr.library.estimation.measurement import MeasurementNoise
from pgr.library.estimation.motion import StepModel, unicycle_motion, victoria_park_motion
from pgr.library.geometry.pose import wrap
from pgr.library.params import param, validate_fields

__all__ = [
    "SlamRun",
    "VictoriaParkConfig",
    "VICTORIA_PARK_SMOOTHER",
    "MRCLAMConfig",
    "run_victoria_park",
    "run_mrclam",
    "run_mrclam_team",
    "TeamRun",
    "rigid_align",
    "filter_loop",
    "estimate",
    "Estimate",
    "BACKENDS",
    "MODES",
]

#: ``ekf``: pgr's EKF-SLAM (:mod:`pgr.library.estimation.ekf_slam`); ``isam2``: the smoother
#: (:mod:`pgr.library.estimation.smoothing`, needs GTSAM)
BACKENDS = ("ekf", "isam2")
#: ``slam``: map and path; ``localize``: the surveyed map given, only the pose estimated (MRCLAM)
MODES = ("slam", "localize")


#: The iSAM2 settings of :func:`run_victoria_park` (``SmootherConfig`` fields): an update every 20
#: scans (about 4 s of driving; for time), and the smoother's factors weighted by the noise the robot's
#: own residuals show (2026-12-17, variance-component estimation: BENCHMARKS.md, "Victoria Park: the
#: smoother's noise from its residuals"). VictoriaParkConfig's noise, which the EKF and the association
#: use, is 1.6-13 times the noise its residuals show (their robust whitened scatter is 0.09-0.19), unevenly
#: between the components. Iterated from
#: it (each component's standard deviation times the robust scale of its whitened residuals, 1.4826
#: MAD, over the root of its mean redundancy number) to its fixed point (the last step within 1 % of 1), the
#: factors' standard deviations are these multiples of the model's: range x 0.117 (0.059 m), bearing x 0.079
#: (0.16 deg; the association keeps 0.5 m and 2 deg), and per axis of each pose-to-pose factor (its
#: frame) x 0.21 along track, x 0.61 across, x 0.23 in heading. No GPS is used to choose them; read
#: afterwards by the metric: path RMS 1.967 -> 1.508 m, iSAM2's online estimate 2.248 -> 1.543 m.
#: With these tighter factors iSAM2's partial relinearisation leaves the graph short of its optimum (the
#: whole graph by Levenberg-Marquardt from iSAM2's estimate: cost 47,986 -> 46,769 in 15 iterations), so the
#: final estimate is that batch solution (``final_batch``, about 6 s of CPU and 1-2 s for its marginals):
#: path RMS 1.508 -> 1.485 m against GPS, read afterwards. With the model's noise the same pass changed
#: nothing (2,414.2 -> 2,414.0).
VICTORIA_PARK_SMOOTHER = MappingProxyType(
    {
        "update_every": 20,
        "final_batch": True,
        "range_scale": 0.1171,
        "bearing_scale": 0.0792,
        "odometry_scale_x": 0.2089,
        "odometry_scale_y": 0.6136,
        "odometry_scale_heading": 0.2255,
    }
)  # read-only: SmootherConfig(**VICTORIA_PARK_SMOOTHER, ...) validates it


@dataclass(frozen=True)
class VictoriaParkConfig:
    """Filter settings for Victoria Park (tuned once, documented in the README). The smoother (the
    ``isam2`` back end) weights its factors by the noise its residuals show, not by these numbers
    alone: :data:`VICTORIA_PARK_SMOOTHER`."""

    speed_std: float = 0.5  # m/s
    steer_std: float = math.radians(3.0)
    pose_rate_std: tuple[float, float, float] = (0.05, 0.05, math.radians(0.5))  # per sqrt(s)
    noise: MeasurementNoise = MeasurementNoise(range_std=0.5, bearing_std=math.radians(2.0), signature_std=0.2)
    signature: bool = False
    max_range: float = 30.0  # m: detections farther than this are not used
    initial_heading: float = math.radians(36.0)
    association: AssociationConfig = AssociationConfig()


@dataclass(frozen=True)
class MRCLAMConfig:
    """Filter settings for MRCLAM, chosen on Dataset 6 (robots 1-5, known association; BENCHMARKS.md).

    * The logged odometry is the commanded velocity: the robots follow it about 0.2 s later
      (``odometry_lag``; the lag that best explains the Vicon turn rate) at 0.92 of the speed and
      0.97 of the turn rate (``speed_scale``, ``turn_scale``: least squares of the Vicon increments
      over 5 s windows give 0.88-0.94 and 0.93-0.97; 0.97 by the grid of BENCHMARKS.md. Over 0.1 s
      windows the turn scale comes out 0.76-0.86, which is the noise of the commands, not the robot).
    * Process noise as densities (white noise on v and omega, so it does not depend on the odometry
      rate): 0.04 m/sqrt(s) on the distance, 0.02 rad/sqrt(s) on the heading even at rest, plus
      0.2 sqrt(s) times |omega| (turning on the spot drifts most). No per-step or pose random walk.
    * Range 0.7 m (far above the 0.13 m scatter of a reading: 1.4-9.8 % of the ranges are more than
      0.4 m short and range errors are correlated from one reading to the next), bearing 0.02 rad.
    * Known association still gates each reading at chi2(2, 0.99): a few readings carry the barcode of
      another landmark (off by 126-177 deg in bearing).
    """

    speed_std: float = 0.0  # m/s, per odometry step
    turn_rate_std: float = 0.0  # rad/s, per odometry step
    pose_rate_std: tuple[float, float, float] = (0.0, 0.0, 0.0)  # an additive pose random walk per sqrt(s)
    noise: MeasurementNoise = MeasurementNoise(range_std=0.7, bearing_std=0.02)
    association: AssociationConfig = AssociationConfig(
        gate_probability=0.99,
        new_landmark_probability=0.999999,
        confirm_count=3,
        confirm_window=10.0,
        search_radius=3.0,
    )
    odometry_lag: float = param(
        "odometry_lag",
        "the odometry (commanded velocities) is applied this much later",
        units="s",
        lo=-5.0,
        hi=5.0,
        lo_inclusive=True,
        default=0.2,
    )
    speed_scale: float = param(
        "speed_scale", "the robot's speed over the logged (commanded) speed", lo=0.0, hi=10.0, default=0.92
    )
    turn_scale: float = param(
        "turn_scale", "the robot's turn rate over the logged (commanded) turn rate", lo=0.0, hi=10.0, default=0.97
    )
    speed_noise: float = param(
        "speed_noise",
        "speed noise density: the distance error one second of driving adds (white noise on v)",
        units="m/sqrt(s)",
        lo=0.0,
        hi=100.0,
        lo_inclusive=True,
        default=0.04,
    )
    turn_noise: float = param(
        "turn_noise",
        "turn-rate noise density: the heading error one second adds, moving or not (white noise on omega)",
        units="rad/sqrt(s)",
        lo=0.0,
        hi=100.0,
        lo_inclusive=True,
        default=0.02,
    )
    turn_noise_per_turn: float = param(
        "turn_noise_per_turn",
        "turn-rate noise density per unit of turn rate (heading noise that grows with |omega|, on the spot too)",
        units="sqrt(s)",
        lo=0.0,
        hi=100.0,
        lo_inclusive=True,
        default=0.2,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


#: Unknown association: the same process model; a range of 0.5 m, a 95 % gate and no new landmark
#: within 1 m of a mapped one. The MRCLAM landmarks stand in clusters of two or three 0.15-0.25 m apart
#: (clusters 2 m and more apart), which a reading at 3-6 m cannot tell apart: the filter maps one
#: landmark per cluster, and the 1 m separation keeps a cluster's other members (and a short reading
#: of it) from entering the map as landmarks of their own. A reading whose gate holds two landmarks
#: more than 1 m apart (two clusters: the heading is too uncertain, typically after a turn without
#: readings) is rejected; one outside every gate and more than 2 m from every landmark is a candidate
#: for a new one even when its Mahalanobis distance is below the new-landmark threshold (the pose can be
#: too uncertain for any distance to be large).
#: Chosen on Dataset 6 (robots 1-5, mean path RMS; BENCHMARKS.md): 0.712 m with 0.3 m and no
#: separation, 0.620 m with the separation alone, 0.386 m so.
MRCLAM_UNKNOWN = MRCLAMConfig(
    noise=MeasurementNoise(range_std=0.5, bearing_std=0.02),
    association=AssociationConfig(
        gate_probability=0.95,
        new_landmark_probability=1 - 1e-6,
        confirm_count=3,
        confirm_window=10.0,
        search_radius=3.0,
        new_landmark_separation=1.0,
        new_landmark_distance=2.0,
        ambiguity_separation=1.0,
    ),
)

#: Localisation on the surveyed map (``--mode localize``): the known-association settings.
MRCLAM_LOCALIZE = MRCLAMConfig()
#: Localisation with unknown association: the unknown-association settings with a range of 0.3 m (the
#: surveyed map holds every landmark of a cluster, which the tighter gate tells apart better). A new
#: landmark never enters that map, so the separation and the new-landmark distance have no effect there.
#: The ambiguity rule does (a reading whose gate holds two clusters is rejected), for scans of one
#: feature only: in a scan of two or more, the ambiguous readings are left to JCBB, which on the surveyed
#: map pairs them only with the landmark the scan's other readings agree with. Robots 1-5 of Dataset 6,
#: mean path RMS: 0.828 m without the rule (robots 3 and 5 lose the map), 0.319 m with it in every scan
#: (robot 4 0.26 -> 0.69 m: 23 readings of one 4 s stretch rejected while its heading was 0.4 rad off,
#: then wrong pairings), 0.229 m so (BENCHMARKS.md). In SLAM the joint test is weaker (the landmarks are
#: uncertain too) and the same change costs 0.386 -> 0.642 m, so MRCLAM_UNKNOWN keeps the rule everywhere.
MRCLAM_LOCALIZE_UNKNOWN = replace(
    MRCLAM_UNKNOWN,
    noise=MeasurementNoise(range_std=0.3, bearing_std=0.02),
    association=replace(MRCLAM_UNKNOWN.association, ambiguity_joint_features=2),
)


@dataclass
class SlamRun:
    """What a dataset run produced."""

    dataset: str
    t: np.ndarray  # (K,) times of the recorded poses
    poses: np.ndarray  # (K, 3) estimate
    dead_reckoning: np.ndarray  # (K, 3)
    landmarks: np.ndarray  # (N, d)
    landmark_covs: np.ndarray  # (N, d, d)
    labels: list
    pose_covs: np.ndarray  # (E, 3, 3) at ``cov_t``
    cov_t: np.ndarray
    reference_t: np.ndarray
    reference: np.ndarray  # (G, 2) GPS or ground truth
    metrics: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    alignment: dict = field(default_factory=dict)
    seconds: float = 0.0
    reference_landmarks: dict = field(default_factory=dict)
    backend: str = "ekf"
    mode: str = "slam"
    online: np.ndarray | None = None  # (K, 3) the smoother's estimate at each record's time (isam2)
    time_origin: float = 0.0  # the dataset's own time of t = 0 (s; MRCLAM: Unix time of the first odometry)
    kernel: dict = field(default_factory=dict)  # the EKF: which parts ran in the filter's C kernel (EKFSlam.kernel_use)


def rigid_align(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``Rm`` and translation ``tv`` minimising sum |Rm src_i + tv - dst_i|^2 (no scale)."""
    mu_s = src.mean(axis=0)
    mu_d = dst.mean(axis=0)
    C = (dst - mu_d).T @ (src - mu_s)
    U, _, Vt = np.linalg.svd(C)
    D = np.diag([1.0, np.sign(np.linalg.det(U @ Vt))])
    Rm = U @ D @ Vt
    return Rm, mu_d - Rm @ mu_s


def gps_jumps(gps: np.ndarray, window: int = 5, threshold: float = 10.0) -> np.ndarray:
    """Fixes farther than ``threshold`` m from the median of their ``window`` neighbours on each side.

    The Victoria Park GPS "was failing" (info.txt): isolated fixes jump tens of metres and back. At the
    vehicle's speed (< 10 m/s) and the GPS rate (about 3 fixes per second) the true path cannot
    leave the median of its neighbours by 10 m.
    """
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ParameterError("window", window, "an integer >= 1 (fixes on each side)")
    n = gps.shape[0]
    out = np.zeros(n, dtype=bool)
    w = window
    if n > 2 * w:  # the fixes with a whole window on each side at once: (n - 2w, 2w) neighbours per axis
        win = np.lib.stride_tricks.sliding_window_view(gps, 2 * w + 1, axis=0)  # (n - 2w, 2, 2w + 1)
        nb = np.concatenate([win[:, :, :w], win[:, :, w + 1 :]], axis=2)
        med = np.median(nb, axis=2)
        out[w : n - w] = np.hypot(*(gps[w : n - w] - med).T) > threshold
        edge = [*range(w), *range(n - w, n)]
    else:
        edge = range(n)
    for i in edge:
        lo, hi = max(0, i - w), min(n, i + w + 1)
        nb = np.concatenate([gps[lo:i], gps[i + 1 : hi]])
        if len(nb):
            out[i] = float(np.hypot(*(gps[i] - np.median(nb, axis=0)))) > threshold
    return out


def interp_xy(t: np.ndarray, poses: np.ndarray, tq: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(tq, t, poses[:, 0]), np.interp(tq, t, poses[:, 1])])


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))) if len(a) else math.nan


def filter_loop(
    ekf: EKFSlam,
    odo_t: np.ndarray,
    controls: np.ndarray,
    motion,
    M: np.ndarray,
    Q_rate: np.ndarray,
    scan_t: np.ndarray,
    scans: list[np.ndarray],
    R_of,
    labels: list | None = None,
    cov_every: int = 200,
):
    """Run predictions on every odometry interval and updates at every scan; returns the records ``(poses
    (K, 3), dead reckoning (K, 3), cov_t, pose covariances, scans used)``.

    ``odo_t`` (K,) the odometry times, ``controls`` (at least K - 1, 2+) the controls of each interval,
    ``motion(pose, u0, u1, dt) -> (pose', G, V)``, ``M`` the control noise (2 x 2, or ``M(u0, u1, dt)``),
    ``Q_rate`` the pose noise per second, ``cov_every`` a record of the pose covariance every so many
    intervals. Where ``motion`` is a :class:`pgr.library.estimation.motion.StepModel`, ``M`` a matrix and the times
    sorted, the odometry between two scans runs in the filter's C kernel (the same bits; it sets the
    EKF's state as :meth:`EKFSlam.predict` does, without calling it); ``ekf.kernel_use`` says which parts
    ran there.

    BLAS runs on one thread here: the filter's matrices are a few hundred rows, where waking a second
    thread costs more than it gives (Victoria Park: 30 s with two threads, 20 s with one).
    """
    odo_t = np.asarray(odo_t, dtype=float).reshape(-1)
    controls = np.asarray(controls, dtype=float)
    if isinstance(cov_every, bool) or not isinstance(cov_every, int | np.integer) or cov_every < 1:
        raise ParameterError("cov_every", cov_every, "an integer >= 1")
    K = odo_t.size
    if controls.ndim != 2 or controls.shape[1] < 2 or controls.shape[0] < K - 1:
        raise ParameterError("controls", controls.shape, f"({max(K - 1, 0)} or more, 2) for {K} odometry records")
    if not (np.all(np.isfinite(odo_t)) and np.all(np.isfinite(controls[: max(K - 1, 0), :2]))):
        raise ParameterError("odometry", "non-finite times or controls", "finite numbers (drop bad records first)")
    if not callable(M) and not np.all(np.isfinite(np.asarray(M, dtype=float))):
        raise ParameterError("M", "non-finite values", "a finite control noise")
    if not np.all(np.isfinite(np.asarray(Q_rate, dtype=float))):
        raise ParameterError("Q_rate", "non-finite values", "a finite pose noise per second")
    import scipy.linalg.blas  # noqa: F401  (loaded before the limit: its BLAS would otherwise keep a spinning thread)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _filter_loop(ekf, odo_t, controls, motion, M, Q_rate, scan_t, scans, R_of, labels, cov_every)


def _odometry_in_python(motion, Mc, Qr, odo_t) -> str:
    """Why the filter loop's odometry cannot run in the filter's C kernel ("Python: ..."), or ""."""
    if not isinstance(motion, StepModel):
        return "Python: the motion model is not a StepModel"
    if not isinstance(Mc, StepNoise) and (callable(Mc) or np.shape(Mc) != (2, 2)):
        return "Python: the control noise is neither a 2 x 2 matrix nor a StepNoise"
    if np.any(Qr) and Qr.shape != (3, 3):
        return "Python: the pose noise is not a 3 x 3 matrix"
    if not np.all(np.diff(odo_t) >= 0.0):
        return "Python: the odometry times are not sorted"
    return ""


def _filter_loop(ekf, odo_t, controls, motion, M, Q_rate, scan_t, scans, R_of, labels, cov_every):
    # plain floats in the loop: a NumPy scalar or a 3-element array per odometry step costs more than
    # the arithmetic (the motion model may return tuples: the ``*_step`` models of .motion)
    K = odo_t.size
    odo = odo_t.tolist()
    ctl = controls[:, :2].tolist()
    st = scan_t.tolist()
    Mc = M if callable(M) else np.asarray(M, dtype=float).tolist()
    Qr = np.asarray(Q_rate, dtype=float)
    Ql = Qr.tolist() if np.any(Qr) else None

    def Q_of(dt: float):
        return None if Ql is None else [[q * dt for q in r] for r in Ql]

    x = ekf.pose
    # the records, row k + 1 for interval k
    poses = np.empty((max(K, 1), 3))
    dr = np.empty((max(K, 1), 3))
    poses[0] = x
    dr[0] = x
    dr_pose = tuple(x.tolist())
    t_last = odo[0]
    s = 0
    S = len(st)
    while s < S and st[s] < t_last:  # scans before the first control: at the initial pose
        z = scans[s]
        if len(z):
            ekf.update(z, R_of(z), labels=None if labels is None else labels[s], t=st[s])
        s += 1
    cov_t = np.empty(max(K - 1, 0) // cov_every + 1)
    covs = np.empty((cov_t.size, 3, 3))
    cov_t[0] = t_last
    covs[0] = ekf.pose_cov
    ncov = 1
    # the odometry between two scans in the filter's C kernel, where the model is one it knows
    fast = None
    why = _odometry_in_python(motion, Mc, Qr, odo_t)
    if not why:
        fast = _kernel.odometry_runs(
            motion,
            np.array(odo, dtype=np.float64),
            np.array(ctl, dtype=np.float64).reshape(-1, 2),
            Mc if isinstance(Mc, StepNoise) else np.asarray(Mc, dtype=np.float64),
            None if Ql is None else Qr,
            poses,
            dr,
            cov_t,
            covs,
            cov_every,
        )
        why = "" if fast is not None else f"Python: {_kernel.available()[1]}"
    ok, reason = _kernel.available()
    ekf.kernel_use = {
        "scans": "C" if ok and ekf.d == 2 else ("NumPy: " + (reason if not ok else "landmarks with a signature")),
        "odometry": "C" if fast is not None else why,
    }
    scans_used = 0
    k = 0
    while k < K - 1:
        if fast is not None:
            # intervals k .. end - 1 hold no scan (interval k from where the last scan left it), interval end holds
            # the next one: the kernel runs the former and the prediction to that scan, the scans are taken below,
            # the rest of interval end is the next run's first
            end = K - 1 if s >= S else min(max(k, bisect.bisect_right(odo, st[s]) - 1), K - 1)
            t_last, dr_pose, ncov = fast.run(ekf, k, end, st[s] if end < K - 1 else None, t_last, dr_pose, ncov)
            k = end
            if k >= K - 1:
                break
        u0, u1 = ctl[k]
        t_next = odo[k + 1]
        s0 = s
        while s < S and st[s] < t_next:
            ts = st[s]
            dt = ts - t_last
            if dt > 0:
                new, G, V = motion(ekf.pose, u0, u1, dt)
                ekf.predict(new, G, V, control_noise(Mc, u0, u1, dt), Q_of(dt))
                t_last = ts
            z = scans[s]
            if len(z):
                ekf.update(z, R_of(z), labels=None if labels is None else labels[s], t=ts)
                scans_used += 1
            s += 1
        if fast is not None and s > s0:
            continue
        dt = t_next - t_last
        x = ekf.pose
        if dt > 0:
            new, G, V = motion(x, u0, u1, dt)
            ekf.predict(new, G, V, control_noise(Mc, u0, u1, dt), Q_of(dt))
            t_last = t_next
        h = float(x[2])
        if not -math.pi < h <= math.pi:
            x[2] = wrap(h)
        dr_pose = motion(dr_pose, u0, u1, t_next - odo[k])[0]
        poses[k + 1] = x
        dr[k + 1] = dr_pose
        if (k + 1) % cov_every == 0:
            cov_t[ncov] = t_next
            covs[ncov] = ekf.pose_cov
            ncov += 1
        k += 1
    return poses, dr, cov_t[:ncov], covs[:ncov], scans_used


def landmark_arrays(ekf: EKFSlam):
    n = ekf.n_landmarks
    covs = np.array([ekf.landmark_cov(j) for j in range(n)]) if n else np.empty((0, ekf.d, ekf.d))
    return ekf.landmarks().copy(), covs


@dataclass
class Estimate:
    """What a back end produced over a dataset (the records :class:`SlamRun` is made of)."""

    poses: np.ndarray
    dead_reckoning: np.ndarray
    cov_t: np.ndarray
    pose_covs: np.ndarray
    scans_used: int
    landmarks: np.ndarray
    landmark_covs: np.ndarray
    labels: list
    counts: dict
    online: np.ndarray | None = None
    calibration: dict = field(default_factory=dict)  # the smoother's self-calibration: name -> (estimate, std)
    kernel: dict = field(default_factory=dict)  # the EKF: which parts ran in the filter's C kernel (EKFSlam.kernel_use)


def _smoothed(r) -> Estimate:
    """The :class:`Estimate` of a smoother's result (:class:`pgr.library.estimation.smoothing.SmootherResult`)."""
    return Estimate(
        r.poses,
        r.dead_reckoning,
        r.cov_t,
        r.pose_covs,
        r.scans_used,
        r.landmarks,
        r.landmark_covs,
        r.labels,
        r.counts,
        r.online,
        r.calibration,
    )


def estimate(
    backend: str,
    x0,
    P0,
    association: AssociationConfig,
    odo_t: np.ndarray,
    controls: np.ndarray,
    motion,
    M: np.ndarray,
    Q_rate: np.ndarray,
    scan_t: np.ndarray,
    scans: list[np.ndarray],
    R_of,
    labels: list | None = None,
    known_map: dict | None = None,
    smoother=None,
    step=None,
) -> Estimate:
    """Run ``backend`` (``ekf`` or ``isam2``) over the odometry and the scans with the same noise.

    ``known_map`` (label -> position) holds a surveyed map: the EKF gets it with zero variance, the
    smoother with a tight prior, and neither adds landmarks (localisation). ``step`` is ``motion`` in
    floats (tuples; the ``*_step`` models of :mod:`.motion`), for the EKF's loop.
    """
    if backend not in BACKENDS:
        raise ParameterError("backend", backend, " / ".join(f'"{b}"' for b in BACKENDS))
    if backend == "isam2":
        from pgr.library.estimation.smoothing import smoother_loop

        r = smoother_loop(
            x0, P0, odo_t, controls, motion, M, Q_rate, scan_t, scans, R_of, labels, smoother, association, known_map
        )
        return _smoothed(r)
    ekf = EKFSlam(x0, P0, signature=False, association=association)
    if known_map is not None:
        for lab, xy in known_map.items():
            ekf.add_landmark(xy, None, lab)
        ekf.grow_map = False
    poses, dr, cov_t, covs, used = filter_loop(
        ekf, odo_t, controls, step or motion, M, Q_rate, scan_t, scans, R_of, labels
    )
    lms, lcovs = landmark_arrays(ekf)
    return Estimate(
        poses, dr, cov_t, covs, used, lms, lcovs, list(ekf.labels), dict(ekf.counts), kernel=dict(ekf.kernel_use)
    )


def run_victoria_park(
    data: VictoriaPark,
    cfg: VictoriaParkConfig | None = None,
    until: float | None = None,
    backend: str = "ekf",
    smoother=None,
) -> SlamRun:
    """SLAM over the Victoria Park run (unknown association: trees have no identity) with ``backend``
    ``ekf`` or ``isam2`` (``smoother``: its :class:`pgr.library.estimation.smoothing.SmootherConfig`).

    ``until`` (s from the first odometry record) stops early; by default the whole run.
    """
    cfg = cfg or VictoriaParkConfig()
    if backend not in BACKENDS:
        raise ParameterError("backend", backend, " / ".join(f'"{b}"' for b in BACKENDS))
    if backend == "isam2" and cfg.signature:
        raise ParameterError("signature", True, "False with the isam2 back end (its landmarks are points)")
    if backend == "isam2" and smoother is None:
        from pgr.library.estimation.smoothing import SmootherConfig

        smoother = SmootherConfig(**VICTORIA_PARK_SMOOTHER)
    if until is not None:
        from dataclasses import replace as _replace

        t_end = data.odometry_time[0] + float(until)
        k = int(np.searchsorted(data.odometry_time, t_end, side="right"))
        s = int(np.searchsorted(data.scan_time, t_end, side="right"))
        if k < 2:
            raise ParameterError("until", until, "> 0 s and at least two odometry records")
        data = _replace(
            data,
            odometry_time=data.odometry_time[:k],
            speed=data.speed[:k],
            steering=data.steering[:k],
            scan_time=data.scan_time[:s],
            scans=data.scans[:s],
        )
    start = _time.perf_counter()
    x0 = np.array([data.gps[0, 0], data.gps[0, 1], cfg.initial_heading])
    veh = VICTORIA_PARK_VEHICLE

    def motion(pose, ve, steer, dt):
        return victoria_park_motion(pose, ve, steer, dt, veh["wheelbase"], veh["a"], veh["b"], veh["encoder_offset"])

    # the same model in floats, for the filter loop (which runs it in the filter's C kernel where it is built)
    step = StepModel("victoria_park", veh["wheelbase"], veh["a"], veh["b"], veh["encoder_offset"])

    M = np.diag([cfg.speed_std**2, cfg.steer_std**2])
    Q_rate = np.diag(np.square(cfg.pose_rate_std))
    R = cfg.noise.matrix(cfg.signature)
    cols = [0, 1, 2] if cfg.signature else [0, 1]
    far = 0
    scans = []
    for z in data.scans:
        keep = z[:, 0] <= cfg.max_range
        far += int((~keep).sum())
        scans.append(z[keep][:, cols])
    controls = np.column_stack([data.speed, data.steering])
    P0 = np.diag([1e-6, 1e-6, 1e-6])
    if backend == "ekf":
        ekf = EKFSlam(x0, P0, signature=cfg.signature, association=cfg.association)
        poses, dr, cov_t, covs, used = filter_loop(
            ekf, data.odometry_time, controls, step, M, Q_rate, data.scan_time, scans, lambda z: R
        )
        lms, lcovs = landmark_arrays(ekf)
        res = Estimate(
            poses, dr, cov_t, covs, used, lms, lcovs, list(ekf.labels), dict(ekf.counts), kernel=dict(ekf.kernel_use)
        )
    else:
        res = estimate(
            backend,
            x0,
            P0,
            cfg.association,
            data.odometry_time,
            controls,
            motion,
            M,
            Q_rate,
            data.scan_time,
            scans,
            lambda z: R,
            smoother=smoother,
        )
    seconds = _time.perf_counter() - start
    poses, dr, lms, lcovs = res.poses, res.dead_reckoning, res.landmarks, res.landmark_covs
    # metrics against GPS within the run's time span
    t = data.odometry_time
    inside = (data.gps_time >= t[0]) & (data.gps_time <= t[-1])
    all_t, all_gps = data.gps_time[inside], data.gps[inside]
    jump = gps_jumps(all_gps)
    gt_t, gps = all_t[~jump], all_gps[~jump]
    est = interp_xy(t, poses, gt_t)
    drx = interp_xy(t, dr, gt_t)
    Rm, tv = rigid_align(est, gps)
    Rd, td = rigid_align(drx, gps)
    est_al = est @ Rm.T + tv
    dr_al = drx @ Rd.T + td
    err = np.linalg.norm(est_al - gps, axis=1)
    est_all = interp_xy(t, poses, all_t) @ Rm.T + tv
    metrics = {
        "position_rmse_m": rmse(est_al, gps),
        "dead_reckoning_rmse_m": rmse(dr_al, gps),
        "position_rmse_all_fixes_m": rmse(est_all, all_gps),
        "gps_jumps_rejected": int(jump.sum()),
        "position_rmse_anchored_m": rmse(est, gps),
        "dead_reckoning_rmse_anchored_m": rmse(drx, gps),
        "position_error_median_m": float(np.median(err)),
        "position_error_p95_m": float(np.percentile(err, 95)),
        "gps_fixes": int(gps.shape[0]),
        "alignment_rotation_deg": math.degrees(math.atan2(Rm[1, 0], Rm[0, 0])),
        "alignment_translation_m": [float(tv[0]), float(tv[1])],
    }
    metrics["improvement_over_dead_reckoning"] = metrics["dead_reckoning_rmse_m"] / metrics["position_rmse_m"]
    if res.calibration:  # the smoother's self-calibration (SmootherConfig *_std > 0)
        metrics["calibration"] = {k: {"estimate": v, "std": e} for k, (v, e) in res.calibration.items()}
    if res.online is not None:  # the smoother's estimate as the data arrived, aligned by its own fit
        onl = interp_xy(t, res.online, gt_t)
        Ro, to = rigid_align(onl, gps)
        metrics["position_rmse_online_m"] = rmse(onl @ Ro.T + to, gps)
    counts = dict(res.counts)
    counts.update(data.skipped)
    counts["detections_beyond_max_range"] = far
    counts["scans"] = int(data.scan_time.size)
    counts["scans_with_features"] = res.scans_used
    return SlamRun(
        "victoria-park",
        t,
        poses,
        dr,
        lms,
        lcovs,
        res.labels,
        res.pose_covs,
        res.cov_t,
        gt_t,
        gps,
        metrics,
        counts,
        {
            "method": "rigid 2-D least squares of the path onto the GPS fixes",
            "rotation": Rm.tolist(),
            "translation": tv.tolist(),
        },
        seconds,
        backend=backend,
        kernel=res.kernel,
        online=res.online,
    )


def _match_landmarks(est: np.ndarray, ref: dict[int, np.ndarray], max_dist: float = 1.0):
    from scipy.optimize import linear_sum_assignment

    keys = sorted(ref)
    R = np.array([ref[k] for k in keys])
    if len(est) == 0:
        return [], np.empty(0)
    D = np.linalg.norm(est[:, None, :2] - R[None, :, :], axis=2)
    ri, ci = linear_sum_assignment(D)
    ok = D[ri, ci] <= max_dist
    return [(int(i), keys[j]) for i, j in zip(ri[ok], ci[ok], strict=True)], D[ri[ok], ci[ok]]


def run_mrclam(
    data: MRCLAMRobot,
    association: str = "known",
    cfg: MRCLAMConfig | None = None,
    backend: str = "ekf",
    mode: str = "slam",
    smoother=None,
) -> SlamRun:
    """SLAM (or, ``mode="localize"``, localisation on the surveyed map) of one MRCLAM robot with
    ``association`` ``known`` (barcodes) or ``unknown``, by ``backend`` ``ekf`` or ``isam2``.

    The logged odometry (the commanded velocities) is conditioned first, for the estimate and for dead
    reckoning alike: applied ``cfg.odometry_lag`` s later and scaled by ``speed_scale`` and ``turn_scale``.
    """
    if association not in ("known", "unknown"):
        raise ParameterError("association", association, "known / unknown")
    if backend not in BACKENDS:
        raise ParameterError("backend", backend, " / ".join(f'"{b}"' for b in BACKENDS))
    if mode not in MODES:
        raise ParameterError("mode", mode, " / ".join(f'"{m}"' for m in MODES))
    if cfg is None:
        cfg = {
            ("slam", "known"): MRCLAMConfig(),
            ("slam", "unknown"): MRCLAM_UNKNOWN,
            ("localize", "known"): MRCLAM_LOCALIZE,
            ("localize", "unknown"): MRCLAM_LOCALIZE_UNKNOWN,
        }[(mode, association)]
    start = _time.perf_counter()
    inp = _mrclam_inputs(data, cfg, association)
    res = estimate(
        backend,
        inp.x0,
        inp.P0,
        cfg.association,
        inp.odo_t,
        inp.controls,
        unicycle_motion,
        inp.M,
        inp.Q_rate,
        inp.scan_t,
        inp.scans,
        inp.R_of,
        inp.labels,
        inp.known_map if mode == "localize" else None,
        smoother,
        StepModel("unicycle"),
    )
    seconds = _time.perf_counter() - start
    return _mrclam_run(data, cfg, association, backend, mode, inp, res, seconds)


@dataclass(frozen=True)
class _MRCLAMInputs:
    """One MRCLAM robot's records as the back ends take them (the odometry conditioned by MRCLAMConfig)."""

    odo_t: np.ndarray
    controls: np.ndarray
    x0: np.ndarray
    P0: np.ndarray
    M: object
    Q_rate: np.ndarray
    R_of: object
    scan_t: np.ndarray
    scans: list
    labels: list | None
    known_map: dict


def _mrclam_inputs(data: MRCLAMRobot, cfg: MRCLAMConfig, association: str) -> _MRCLAMInputs:
    """The conditioned odometry, the start pose (Vicon at the first odometry time: the only ground truth
    the estimate sees), the noise and the scans (the readings of one time stamp) of one robot."""
    gt = data.groundtruth
    odo = data.odometry.copy()
    odo[:, 0] += cfg.odometry_lag
    odo[:, 1] *= cfg.speed_scale
    odo[:, 2] *= cfg.turn_scale
    t0 = float(odo[0, 0])
    x0 = np.array(
        [
            np.interp(t0, gt[:, 0], gt[:, 1]),
            np.interp(t0, gt[:, 0], gt[:, 2]),
            float(wrap(np.interp(t0, gt[:, 0], np.unwrap(gt[:, 3])))),
        ]
    )
    M_step = np.diag([cfg.speed_std**2, cfg.turn_rate_std**2])
    sv2, sw2, kw2 = cfg.speed_noise**2, cfg.turn_noise**2, cfg.turn_noise_per_turn**2

    M = StepNoise(M_step.tolist(), (sv2, sw2, kw2))  # per step, plus densities (whatever the odometry rate)

    Q_rate = np.diag(np.square(cfg.pose_rate_std))
    R = cfg.noise.matrix(False)
    # group the measurements of one time stamp into one scan
    m = data.measurements
    if m.size:
        brk = np.flatnonzero(np.diff(m[:, 0]) > 1e-6) + 1
        groups = np.split(np.arange(m.shape[0]), brk)
    else:
        groups = []
    scan_t = np.array([m[g[0], 0] for g in groups])
    scans = [m[g][:, 2:4].copy() for g in groups]
    labels = [[int(s) for s in m[g, 1]] for g in groups] if association == "known" else None
    known_map = {int(k): np.asarray(v, dtype=float) for k, v in sorted(data.landmarks.items())}
    return _MRCLAMInputs(
        odo[:, 0],
        odo[:, 1:3],
        x0,
        np.diag([1e-6, 1e-6, 1e-6]),
        M,
        Q_rate,
        lambda z: R,
        scan_t,
        scans,
        labels,
        known_map,
    )


def _mrclam_run(data, cfg, association, backend, mode, inp: _MRCLAMInputs, res: Estimate, seconds: float) -> SlamRun:
    """The SlamRun of one robot: its estimate against its Vicon path and the surveyed landmarks."""
    gt = data.groundtruth
    scans = inp.scans
    poses, dr, lms = res.poses, res.dead_reckoning, res.landmarks
    t = inp.odo_t
    inside = (gt[:, 0] >= t[0]) & (gt[:, 0] <= t[-1])
    gt_t, gxy = gt[inside, 0], gt[inside, 1:3]
    est = interp_xy(t, poses, gt_t)
    drx = interp_xy(t, dr, gt_t)
    est_th = np.interp(gt_t, t, np.unwrap(poses[:, 2]))
    head_err = wrap(est_th - gt[inside, 3])
    if association == "known" or mode == "localize":
        pairs = [(j, int(lab)) for j, lab in enumerate(res.labels) if int(lab) in data.landmarks]
        dists = np.array([np.linalg.norm(lms[j, :2] - data.landmarks[s]) for j, s in pairs])
    else:
        pairs, dists = _match_landmarks(lms, data.landmarks)
    metrics = {
        "position_rmse_m": rmse(est, gxy),
        "dead_reckoning_rmse_m": rmse(drx, gxy),
        "heading_rmse_rad": float(np.sqrt(np.mean(head_err**2))) if head_err.size else math.nan,
        "landmark_rmse_m": float(np.sqrt(np.mean(dists**2))) if len(dists) else math.nan,
        "landmarks_matched": len(pairs),
        "spurious_landmarks": int(lms.shape[0] - len(pairs)),
        "groundtruth_samples": int(gxy.shape[0]),
    }
    if res.online is not None:
        metrics["position_rmse_online_m"] = rmse(interp_xy(t, res.online, gt_t), gxy)
    if res.calibration:  # the smoother's self-calibration (SmootherConfig *_std > 0)
        metrics["calibration"] = {k: {"estimate": v, "std": e} for k, (v, e) in res.calibration.items()}
    # what is left after the best rigid 2-D fit of the path onto the ground truth: the part of the error
    # that is not a rotation and shift of the whole map (which nothing after the start can observe)
    if len(gxy) >= 2:
        Rf, tf = rigid_align(est, gxy)
        metrics["position_rmse_rigid_fit_m"] = rmse(est @ Rf.T + tf, gxy)
        metrics["rigid_fit_rotation_deg"] = math.degrees(math.atan2(Rf[1, 0], Rf[0, 0]))
    counts = dict(res.counts)
    counts.update(data.skipped)
    counts["scans"] = len(scans)
    counts["scans_with_features"] = res.scans_used
    name = f"mrclam-robot{data.robot}-{association}" + ("-localize" if mode == "localize" else "")
    return SlamRun(
        name,
        t,
        poses,
        dr,
        lms,
        res.landmark_covs,
        res.labels,
        res.pose_covs,
        res.cov_t,
        gt_t,
        gxy,
        metrics,
        counts,
        {
            "method": "none: the estimate starts at the Vicon pose, so the map frame is the ground-truth frame",
            "odometry": {
                "lag_s": cfg.odometry_lag,
                "speed_scale": cfg.speed_scale,
                "turn_scale": cfg.turn_scale,
            },
        },
        seconds,
        {int(k): v.tolist() for k, v in data.landmarks.items()},
        backend=backend,
        mode=mode,
        online=res.online,
        time_origin=data.t0,
        kernel=res.kernel,
    )


@dataclass
class TeamRun:
    """What :func:`run_mrclam_team` produced: one :class:`SlamRun` per robot (each with the shared map)."""

    robots: list[int]
    runs: list[SlamRun]
    metrics: dict = field(default_factory=dict)
    seconds: float = 0.0
    cpu_seconds: float = 0.0


def run_mrclam_team(
    data,
    robots: list[int] | None = None,
    cfg: MRCLAMConfig | None = None,
    smoother=None,
) -> TeamRun:
    """SLAM of several robots of one MRCLAM dataset in one iSAM2 (known association, the landmarks shared).

    Each robot is conditioned, started (its Vicon pose at its first odometry time) and measured exactly
    as by :func:`run_mrclam`; their records are fed in time order to one smoother
    (:func:`pgr.library.estimation.smoothing.team_smoother_loop`). ``data``: the robots (a list of
    :class:`MRCLAMRobot`, distinct, of one dataset), or an MRCLAM dataset folder, of which ``robots``
    (default: all) are read.
    """
    from pgr.library.datasets.loaders import load_mrclam, mrclam_robots
    from pgr.library.estimation.smoothing import RobotStream, team_smoother_loop

    if isinstance(data, str | Path):
        ks = mrclam_robots(data) if robots is None else list(robots)
        data = [load_mrclam(data, k) for k in (ks or [1])]  # no robot there: load_mrclam's one line
    elif robots is not None:
        raise ParameterError("robots", robots, "None when the robots are given as data (MRCLAMRobot list)")
    data = list(data)
    if not data:
        raise ParameterError("robots", "none", "at least one MRCLAM robot")
    if any(not isinstance(d, MRCLAMRobot) for d in data):
        raise ParameterError("data", "not MRCLAMRobot", "robots read by pgr.library.datasets.loaders.load_mrclam")
    ids = [d.robot for d in data]
    if len(set(ids)) != len(ids):
        raise ParameterError("robots", ids, "distinct robots")
    t0s = [d.t0 for d in data]  # each robot's times are seconds from its own first odometry record
    if max(t0s) - min(t0s) > 3600.0:
        raise ParameterError("robots", ids, "robots of one dataset (their start times differ by over an hour)")
    cfg = cfg or MRCLAMConfig()
    start, cpu = _time.perf_counter(), _time.process_time()
    # one time axis: the dataset's (Unix) time less the earliest robot's origin
    origin = min(d.t0 for d in data)
    inps = [_mrclam_inputs(d, cfg, "known") for d in data]
    streams = []
    for d, inp in zip(data, inps, strict=True):
        shift = d.t0 - origin
        streams.append(
            RobotStream(
                inp.x0,
                inp.P0,
                inp.odo_t + shift,
                inp.controls,
                unicycle_motion,
                inp.M,
                inp.Q_rate,
                inp.scan_t + shift,
                inp.scans,
                inp.R_of,
                inp.labels,
            )
        )
    results = team_smoother_loop(streams, smoother, cfg.association)
    seconds = _time.perf_counter() - start
    cpu_seconds = _time.process_time() - cpu
    runs = []
    for d, inp, r in zip(data, inps, results, strict=True):
        run = _mrclam_run(d, cfg, "known", "isam2", "slam", inp, _smoothed(r), seconds)
        run.dataset = f"mrclam-team-robot{d.robot}-known"
        runs.append(run)
    per = [run.metrics["position_rmse_m"] for run in runs]
    metrics = {
        "robots": ids,
        "position_rmse_m": per,
        "position_rmse_mean_m": float(np.mean(per)),
        "position_rmse_online_m": [run.metrics["position_rmse_online_m"] for run in runs],
        "position_rmse_rigid_fit_m": [run.metrics.get("position_rmse_rigid_fit_m", math.nan) for run in runs],
        "heading_rmse_rad": [run.metrics["heading_rmse_rad"] for run in runs],
        "landmark_rmse_m": runs[0].metrics["landmark_rmse_m"],
        "landmarks_matched": runs[0].metrics["landmarks_matched"],
        "seconds": seconds,
        "cpu_seconds": cpu_seconds,
    }
    return TeamRun(ids, runs, metrics, seconds, cpu_seconds)
