"""The odometry between two pose nodes: preintegrated with pgr's motion model (:class:`Preintegrator`), and
the pose-to-pose error when a self-calibration of the controls is estimated (:func:`calibrated_between_error`)."""

from __future__ import annotations

import math

import numpy as np

from pgr.library.estimation.ekf_slam import control_noise
from pgr.library.estimation.smoothing.config import require_gtsam
from pgr.library.geometry.pose import wrap

__all__ = ["Preintegrator", "calibrated_between_error"]


class Preintegrator:
    """The odometry since the last node, in that node's frame, with its covariance: from the identity,
    ``delta <- g(delta, u, dt)`` and ``Sigma <- G Sigma G^T + V M V^T + Q dt`` (the EKF's prediction).
    ``motion`` returns arrays (:func:`pgr.library.estimation.motion.as_arrays`)."""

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
