"""SLAM of the UTIAS MRCLAM robots: the filter's settings, one robot's run and a team's in one smoother.

The filter starts at the Vicon pose at the first odometry time, so the map frame *is* the ground-truth frame
and no fit is made. Landmark errors compare each mapped landmark with its surveyed position (by label with
known association; by a one-to-one assignment within 1 m with unknown association, the unmatched ones counted
as spurious).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pgr.library.datasets.loaders import MRCLAMRobot
from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.ekf_slam import StepNoise
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.loop import check_backend, estimate
from pgr.library.estimation.measurement import MeasurementNoise
from pgr.library.estimation.motion import StepModel
from pgr.library.estimation.result import Estimate
from pgr.library.geometry.pose import wrap
from pgr.library.params import param, validate_fields
from pgr.studies.dataset_runs.slam_run import START_POSE_VARIANCE, SlamRun, TeamRun, interp_xy, rigid_align, rmse

__all__ = [
    "MRCLAMConfig",
    "MRCLAM_UNKNOWN",
    "MRCLAM_LOCALIZE",
    "MRCLAM_LOCALIZE_UNKNOWN",
    "MODES",
    "run_mrclam",
    "run_mrclam_team",
]

#: ``slam``: map and path; ``localize``: the surveyed map given, only the pose estimated
MODES = ("slam", "localize")
#: the robots' model: a unicycle driven by (v, omega), the sensor at the body's centre
UNICYCLE = StepModel("unicycle")


@dataclass(frozen=True)
class MRCLAMConfig:
    """Filter settings for MRCLAM, chosen on Dataset 6 (robots 1-5, known association).

    * The logged odometry is the commanded velocity: the robots follow it about 0.2 s later
      (``odometry_lag``; the lag that best explains the Vicon turn rate) at 0.92 of the speed and
      0.97 of the turn rate (``speed_scale``, ``turn_scale``: least squares of the Vicon increments
      over 5 s windows give 0.88-0.94 and 0.93-0.97; 0.97 by a grid over the five robots. Over 0.1 s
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
#: Chosen on Dataset 6 (robots 1-5, mean path RMS): 0.712 m with 0.3 m and no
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
#: then wrong pairings), 0.229 m so. In SLAM the joint test is weaker (the landmarks are
#: uncertain too) and the same change costs 0.386 -> 0.642 m, so MRCLAM_UNKNOWN keeps the rule everywhere.
MRCLAM_LOCALIZE_UNKNOWN = replace(
    MRCLAM_UNKNOWN,
    noise=MeasurementNoise(range_std=0.3, bearing_std=0.02),
    association=replace(MRCLAM_UNKNOWN.association, ambiguity_joint_features=2),
)


def _config(mode: str, association: str) -> MRCLAMConfig:
    """The settings of a mode and association (the four above)."""
    return {
        ("slam", "known"): MRCLAMConfig(),
        ("slam", "unknown"): MRCLAM_UNKNOWN,
        ("localize", "known"): MRCLAM_LOCALIZE,
        ("localize", "unknown"): MRCLAM_LOCALIZE_UNKNOWN,
    }[(mode, association)]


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
    check_backend(backend)
    if mode not in MODES:
        raise ParameterError("mode", mode, " / ".join(f'"{m}"' for m in MODES))
    cfg = cfg or _config(mode, association)
    start = _time.perf_counter()
    inputs, known_map = _mrclam_inputs(data, cfg, association)
    res = estimate(
        backend, inputs, cfg.association, known_map=known_map if mode == "localize" else None, smoother=smoother
    )
    seconds = _time.perf_counter() - start
    name = f"mrclam-robot{data.robot}-{association}" + ("-localize" if mode == "localize" else "")
    return _mrclam_run(data, cfg, association, mode, inputs, res, seconds, name)


def _mrclam_inputs(data: MRCLAMRobot, cfg: MRCLAMConfig, association: str) -> tuple[SlamInputs, dict]:
    """One robot's records as the back ends take them: the conditioned odometry, the start pose (Vicon at the
    first odometry time: the only ground truth the estimate sees), the noise and the scans (the readings of one
    time stamp), with the labels for known association; and the surveyed map (label -> position)."""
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
    # group the measurements of one time stamp into one scan
    m = data.measurements
    groups = np.split(np.arange(m.shape[0]), np.flatnonzero(np.diff(m[:, 0]) > 1e-6) + 1) if m.size else []
    inputs = SlamInputs(
        x0=x0,
        P0=np.diag(START_POSE_VARIANCE),
        odo_t=odo[:, 0],
        controls=odo[:, 1:3],
        motion=UNICYCLE,
        M=StepNoise(M_step.tolist(), (sv2, sw2, kw2)),  # per step, plus densities (whatever the odometry rate)
        Q_rate=np.diag(np.square(cfg.pose_rate_std)),
        scan_t=np.array([m[g[0], 0] for g in groups]),
        scans=[m[g][:, 2:4].copy() for g in groups],
        R_of=cfg.noise.matrix(False),
        labels=[[int(s) for s in m[g, 1]] for g in groups] if association == "known" else None,
    )
    known_map = {int(k): np.asarray(v, dtype=float) for k, v in sorted(data.landmarks.items())}
    return inputs, known_map


def _match_landmarks(est: np.ndarray, ref: dict[int, np.ndarray], max_dist: float = 1.0):
    """A one-to-one assignment of the mapped landmarks to the surveyed ones within ``max_dist`` m: the pairs
    (index, label) and their distances."""
    from scipy.optimize import linear_sum_assignment

    keys = sorted(ref)
    R = np.array([ref[k] for k in keys])
    if len(est) == 0:
        return [], np.empty(0)
    D = np.linalg.norm(est[:, None, :2] - R[None, :, :], axis=2)
    ri, ci = linear_sum_assignment(D)
    ok = D[ri, ci] <= max_dist
    return [(int(i), keys[j]) for i, j in zip(ri[ok], ci[ok], strict=True)], D[ri[ok], ci[ok]]


def _against_vicon(data: MRCLAMRobot, association: str, mode: str, t: np.ndarray, res: Estimate):
    """The errors of one robot's estimate (at the records ``t``) against its Vicon path and the surveyed
    landmarks: the metrics and the Vicon samples used (times, positions)."""
    gt = data.groundtruth
    poses, dr, lms = res.poses, res.dead_reckoning, res.landmarks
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
    return metrics, gt_t, gxy


def _mrclam_run(data, cfg, association, mode, inputs: SlamInputs, res: Estimate, seconds: float, name: str):
    """The SlamRun of one robot (``inputs``: its records on its own time axis)."""
    t = inputs.odo_t
    metrics, gt_t, gxy = _against_vicon(data, association, mode, t, res)
    counts = {**data.skipped, "scans": len(inputs.scans), "scans_with_features": res.scans_used}
    return SlamRun.from_estimate(
        res,
        counts=counts,
        dataset=name,
        mode=mode,
        t=t,
        reference_t=gt_t,
        reference=gxy,
        reference_label="Vicon ground truth",
        metrics=metrics,
        alignment={
            "method": "none: the estimate starts at the Vicon pose, so the map frame is the ground-truth frame",
            "odometry": {
                "lag_s": cfg.odometry_lag,
                "speed_scale": cfg.speed_scale,
                "turn_scale": cfg.turn_scale,
            },
        },
        seconds=seconds,
        reference_landmarks={int(k): v.tolist() for k, v in data.landmarks.items()},
        time_origin=data.t0,
    )


def _team_data(data, robots) -> list[MRCLAMRobot]:
    """The team's robots: ``data`` (MRCLAMRobot list) as given, or the robots ``robots`` (default all) of the
    dataset folder ``data``; checked to be distinct robots of one dataset."""
    from pgr.library.datasets.loaders import load_mrclam, mrclam_robots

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
    return data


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
    from pgr.library.estimation.smoothing import team_smoother_loop

    data = _team_data(data, robots)
    ids = [d.robot for d in data]
    cfg = cfg or MRCLAMConfig()
    start, cpu = _time.perf_counter(), _time.process_time()
    # one time axis: the dataset's (Unix) time less the earliest robot's origin
    origin = min(d.t0 for d in data)
    inps = [_mrclam_inputs(d, cfg, "known")[0] for d in data]
    streams = [
        replace(inp, odo_t=inp.odo_t + (d.t0 - origin), scan_t=inp.scan_t + (d.t0 - origin))
        for d, inp in zip(data, inps, strict=True)
    ]
    results = team_smoother_loop(streams, smoother, cfg.association)
    seconds = _time.perf_counter() - start
    cpu_seconds = _time.process_time() - cpu
    runs = [
        _mrclam_run(d, cfg, "known", "slam", inp, r, seconds, f"mrclam-team-robot{d.robot}-known")
        for d, inp, r in zip(data, inps, results, strict=True)
    ]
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
    return TeamRun(robots=ids, runs=runs, metrics=metrics, seconds=seconds, cpu_seconds=cpu_seconds)
