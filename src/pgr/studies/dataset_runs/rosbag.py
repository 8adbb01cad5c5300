"""SLAM offline on a ROS 2 bag (``pgr slam rosbag``): circle features from the laser scans, unicycle motion
from the odometry's twist, unknown association (JCBB), measured against the bag's ground truth.

The bag is read by :func:`pgr.library.datasets.rosbag.load_rosbag`. The filter starts at the laser's pose at
the first odometry pose (``odom`` coincides with ``map`` at the start), so no fit is made.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from pgr.library.datasets.rosbag import RosBag, load_rosbag
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.features import CircleExtractor, extract_circles
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.laser import heading_bearings, sensor_pose
from pgr.library.estimation.loop import check_backend, estimate
from pgr.library.estimation.measurement import MeasurementNoise
from pgr.library.estimation.motion import StepModel
from pgr.studies.dataset_runs.slam_run import SlamRun, interp_xy, rmse

__all__ = ["slam_from_bag", "bag_inputs", "BAG_NOISE_FLOOR"]

#: the noise floor added to each feature's own covariance (range m, bearing rad)
BAG_NOISE_FLOOR = MeasurementNoise(0.01, math.radians(0.5))


def bag_inputs(bag: RosBag) -> SlamInputs:
    """The bag as the back ends take it: the features of each scan (range, bearing from the heading, wrapped) with their
    covariances plus :data:`BAG_NOISE_FLOOR`, unicycle motion of the laser point from the twist (midpoint
    steps), a tight start at the laser's first pose."""
    lp, mount = bag.laser, bag.laser.mount
    ex = CircleExtractor(known_radius=None)
    floor = BAG_NOISE_FLOOR.matrix(False)
    scans, covs = [], []
    for r in bag.ranges:
        f = extract_circles(r, lp, ex)
        z = f.z()[:, :2].copy()
        z[:, 1] = heading_bearings(z[:, 1], mount[2])
        scans.append(z)
        covs.append(f.covs()[:, :2, :2] + floor[None])
    return SlamInputs(
        x0=sensor_pose(bag.start_pose, lp),
        P0=np.eye(3) * 1e-8,
        odo_t=bag.odometry_time,
        controls=bag.controls,
        motion=StepModel("unicycle", a=mount[0], b=mount[1], midpoint=True),
        M=np.diag([0.01**2, math.radians(1.0) ** 2]),
        Q_rate=np.eye(3) * 0.002**2,
        scan_t=bag.scan_time,
        scans=scans,
        R_of=covs,
    )


def slam_from_bag(
    bag_dir,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    truth_topic: str = "/ground_truth",
    backend: str = "ekf",
) -> SlamRun:
    """Run pgr's EKF-SLAM (or ``backend="isam2"``, the smoother) offline on a bag of LaserScan and Odometry
    messages (see the module docstring); returns a :class:`SlamRun`."""
    check_backend(backend)
    bag = load_rosbag(bag_dir, scan_topic, odom_topic, truth_topic)
    start = _time.perf_counter()
    inputs = bag_inputs(bag)
    res = estimate(backend, inputs, AssociationConfig())
    seconds = _time.perf_counter() - start
    ot, rt, ref = bag.odometry_time, bag.reference_time, bag.reference
    metrics = {
        "position_rmse_m": rmse(interp_xy(ot, res.poses, rt), ref),
        "dead_reckoning_rmse_m": rmse(interp_xy(ot, res.dead_reckoning, rt), ref),
        "reference": bag.reference_topic,
    }
    if res.online is not None:
        metrics["position_rmse_online_m"] = rmse(interp_xy(ot, res.online, rt), ref)
    counts = {"scans": bag.scans_total, "scans_with_features": res.scans_used, **bag.skipped}
    return SlamRun.from_estimate(
        res,
        counts=counts,
        dataset="rosbag",
        reference_t=rt,
        reference=ref,
        reference_label=bag.reference_topic,
        metrics=metrics,
        alignment={"method": "none: the filter starts at the first odometry pose"},
        seconds=seconds,
    )
