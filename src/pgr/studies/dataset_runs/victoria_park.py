"""SLAM over the ACFR Victoria Park run: the filter's settings, the GPS's jumps, the run and its errors.

Victoria Park has no ground truth, only GPS in a local east-north frame, and the initial heading is not
recorded. The filter starts at the first GPS fix with heading 36 deg (the usual choice); the errors are then
taken after the **rigid 2-D alignment** (rotation and translation, no scale; least squares over the GPS fixes
in the run, Umeyama 1991) of the estimated path onto the fixes. GPS jumps (:func:`gps_jumps`: a fix 10 m from
the median of its neighbours) are left out and counted; the error over all fixes is reported beside
(``position_rmse_all_fixes_m``). Dead reckoning is aligned the same way, by its own best fit. The errors in the
start frame without any fit are reported beside them (``*_anchored_m``).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from pgr.library.datasets.loaders import VictoriaPark
from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.loop import check_backend, estimate
from pgr.library.estimation.measurement import MeasurementNoise
from pgr.library.estimation.motion import VICTORIA_PARK_VEHICLE, StepModel
from pgr.library.estimation.result import Estimate
from pgr.studies.dataset_runs.slam_run import START_POSE_VARIANCE, SlamRun, interp_xy, rigid_align, rmse

__all__ = ["VictoriaParkConfig", "VICTORIA_PARK_SMOOTHER", "gps_jumps", "run_victoria_park"]

#: The iSAM2 settings of :func:`run_victoria_park` (``SmootherConfig`` fields): an update every 20 scans (about
#: 4 s of driving; for time), and the smoother's factors weighted by the noise the robot's own residuals show
#: (variance-component estimation). VictoriaParkConfig's noise, which the EKF and the association use, is
#: several times the noise its residuals show, unevenly between the components. Iterated from it (each
#: component's standard deviation times the robust scale of its whitened residuals, 1.4826 MAD, over the root of
#: its mean redundancy number) to its fixed point (the last step within 1 % of 1), the factors' standard
#: deviations are these multiples of the model's: range x 0.117 (0.059 m), bearing x 0.079 (0.16 deg; the
#: association keeps 0.5 m and 2 deg), and per axis of each pose-to-pose factor (its frame) x 0.21 along track,
#: x 0.61 across, x 0.23 in heading. No GPS is used to choose them (the path's error against GPS is read only
#: afterwards). With these tighter factors iSAM2's partial relinearisation leaves the graph short of its
#: optimum, so the final estimate is the whole graph solved by Levenberg-Marquardt from iSAM2's estimate
#: (``final_batch``).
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

#: the Victoria Park vehicle's model (:data:`pgr.library.estimation.motion.VICTORIA_PARK_VEHICLE`), in floats:
#: the EKF's loop runs it in its C kernel
VICTORIA_PARK_MODEL = StepModel("victoria_park", **VICTORIA_PARK_VEHICLE)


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


def _until(data: VictoriaPark, until: float) -> VictoriaPark:
    """The run's first ``until`` s (from the first odometry record)."""
    t_end = data.odometry_time[0] + float(until)
    k = int(np.searchsorted(data.odometry_time, t_end, side="right"))
    s = int(np.searchsorted(data.scan_time, t_end, side="right"))
    if k < 2:
        raise ParameterError("until", until, "> 0 s and at least two odometry records")
    return replace(
        data,
        odometry_time=data.odometry_time[:k],
        speed=data.speed[:k],
        steering=data.steering[:k],
        scan_time=data.scan_time[:s],
        scans=data.scans[:s],
    )


def _inputs(data: VictoriaPark, cfg: VictoriaParkConfig) -> tuple[SlamInputs, int]:
    """The run as the back ends take it (the detections beyond ``max_range`` dropped), and how many were."""
    cols = [0, 1, 2] if cfg.signature else [0, 1]
    far = 0
    scans = []
    for z in data.scans:
        keep = z[:, 0] <= cfg.max_range
        far += int((~keep).sum())
        scans.append(z[keep][:, cols])
    inputs = SlamInputs(
        x0=np.array([data.gps[0, 0], data.gps[0, 1], cfg.initial_heading]),
        P0=np.diag(START_POSE_VARIANCE),
        odo_t=data.odometry_time,
        controls=np.column_stack([data.speed, data.steering]),
        motion=VICTORIA_PARK_MODEL,
        M=np.diag([cfg.speed_std**2, cfg.steer_std**2]),
        Q_rate=np.diag(np.square(cfg.pose_rate_std)),
        scan_t=data.scan_time,
        scans=scans,
        R_of=cfg.noise.matrix(cfg.signature),
    )
    return inputs, far


def _against_gps(data: VictoriaPark, res: Estimate) -> tuple[dict, dict, np.ndarray, np.ndarray]:
    """The errors against GPS within the run's time span (the fixes that jump left out): the metrics, the
    alignment, and the fixes used (times, positions)."""
    t, poses, dr = res.t, res.poses, res.dead_reckoning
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
    alignment = {
        "method": "rigid 2-D least squares of the path onto the GPS fixes",
        "rotation": Rm.tolist(),
        "translation": tv.tolist(),
    }
    return metrics, alignment, gt_t, gps


def run_victoria_park(
    data: VictoriaPark,
    cfg: VictoriaParkConfig | None = None,
    until: float | None = None,
    backend: str = "ekf",
    smoother=None,
) -> SlamRun:
    """SLAM over the Victoria Park run (unknown association: trees have no identity) with ``backend``
    ``ekf`` or ``isam2`` (``smoother``: its :class:`pgr.library.estimation.smoothing.SmootherConfig`, by
    default :data:`VICTORIA_PARK_SMOOTHER`).

    ``until`` (s from the first odometry record) stops early; by default the whole run.
    """
    cfg = cfg or VictoriaParkConfig()
    check_backend(backend)
    if backend == "isam2" and cfg.signature:
        raise ParameterError("signature", True, "False with the isam2 back end (its landmarks are points)")
    if backend == "isam2" and smoother is None:
        from pgr.library.estimation.smoothing import SmootherConfig

        smoother = SmootherConfig(**VICTORIA_PARK_SMOOTHER)
    if until is not None:
        data = _until(data, until)
    start = _time.perf_counter()
    inputs, far = _inputs(data, cfg)
    res = estimate(backend, inputs, cfg.association, smoother=smoother, signature=cfg.signature)
    seconds = _time.perf_counter() - start
    metrics, alignment, gt_t, gps = _against_gps(data, res)
    counts = {
        **data.skipped,
        "detections_beyond_max_range": far,
        "scans": int(data.scan_time.size),
        "scans_with_features": res.scans_used,
    }
    return SlamRun.from_estimate(
        res,
        counts=counts,
        dataset="victoria-park",
        reference_t=gt_t,
        reference=gps,
        reference_label="GPS",
        metrics=metrics,
        alignment=alignment,
        seconds=seconds,
    )
