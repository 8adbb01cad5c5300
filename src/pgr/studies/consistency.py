"""Consistency of the EKF-SLAM on simulation: pose NEES over Monte-Carlo runs.

A unicycle drives a circle (1 m/s, 0.2 rad/s) among 25 random landmarks in a 20 m square; the
odometry has noise 0.1 m/s and 0.05 rad/s, range-bearing readings 0.1 m and 0.01 rad, every fifth
step, within 8 m and +-2 rad. For a consistent filter the pose NEES averages 3.
"""

from __future__ import annotations

import numpy as np

from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.ekf_slam import EKFSlam
from pgr.library.estimation.measurement import MeasurementNoise, predict_measurement
from pgr.library.estimation.motion import unicycle_motion

__all__ = ["simulate_landmark_run"]


def simulate_landmark_run(seed: int, association: str = "known", steps: int = 1000, dt: float = 0.05):
    """One Monte-Carlo run: returns ``(pose NEES per step, the filter, the true landmarks)``."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-10, 10, (25, 2))
    x = np.array([0.0, -5.0, 0.0])
    ekf = EKFSlam(x.copy(), np.eye(3) * 1e-9, association=AssociationConfig())
    sv, sw = 0.1, 0.05
    R = MeasurementNoise(0.1, 0.01).matrix(False)
    M = np.diag([sv**2, sw**2])
    nees = np.empty(steps)
    for k in range(steps):
        x = unicycle_motion(x, 1.0, 0.2, dt)[0]
        new, G, V = unicycle_motion(ekf.pose, 1.0 + rng.normal() * sv, 0.2 + rng.normal() * sw, dt)
        ekf.predict(new, G, V, M)
        if k % 5 == 0:
            z = predict_measurement(x, L, False)[0]
            vis = (z[:, 0] < 8) & (np.abs(z[:, 1]) < 2)
            zz = z[vis] + rng.normal(size=(int(vis.sum()), 2)) * [0.1, 0.01]
            labels = list(np.flatnonzero(vis)) if association == "known" else None
            ekf.update(zz, R, labels=labels, t=k * dt)
        nees[k] = ekf.pose_nees(x)
    return nees, ekf, L
