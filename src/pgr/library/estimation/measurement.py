"""The measurement model of the EKF-SLAM (6-18)-(6-22): range, bearing and signature of a pipe.

``predict_measurement`` is h(X, j) (6-18) with its Jacobian split into the pose and landmark blocks
(6-20)-(6-21), corrected (the printed bearing row has sign slips; tests compare with central
differences); ``inverse_measurement`` is (6-22), a landmark from a pose and a feature. Bearings are
measured from the heading, counter-clockwise, wrapped to (-pi, pi] (see :mod:`pgr.library.estimation.ekf_slam`).
``residual`` is the innovation ``z - h(X, j)`` with its bearing wrapped: the one place a bearing
difference is formed (the gate, the joint test, the update and the dense reference all call it; ``ekf.c``'s
``pgr_point_d2`` is its C copy, pinned by ``tests/library/estimation/test_filter_kernel.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library.geometry.pose import wrap
from pgr.library.params import Param, param_of, validate_fields

__all__ = [
    "MeasurementNoise",
    "RANGE_STD",
    "BEARING_STD",
    "SIGNATURE_STD",
    "predict_measurement",
    "measurement_jacobians",
    "inverse_measurement",
    "stacked_jacobian",
    "residual",
]


RANGE_STD = Param("range_std", "standard deviation of a feature's range", units="m", lo=0.0, hi=1e3)
BEARING_STD = Param("bearing_std", "standard deviation of a feature's bearing", units="rad", lo=0.0, hi=math.pi)
SIGNATURE_STD = Param("signature_std", "standard deviation of a feature's signature", units="m", lo=0.0, hi=1e3)


@dataclass(frozen=True)
class MeasurementNoise:
    """Standard deviations of a range-bearing(-signature) feature (6-18)."""

    range_std: float = param_of(RANGE_STD, default=0.05)
    bearing_std: float = param_of(BEARING_STD, default=math.radians(1.0))
    signature_std: float = param_of(SIGNATURE_STD, default=0.02)

    def __post_init__(self) -> None:
        validate_fields(self)

    def matrix(self, signature: bool) -> np.ndarray:
        d = [self.range_std**2, self.bearing_std**2]
        if signature:
            d.append(self.signature_std**2)
        return np.diag(d)


def predict_measurement(pose, landmarks: np.ndarray, signature: bool):
    """h(X, j) (6-18) for landmarks ``(k, 2|3)``: returns ``(z_hat (k, m), Hr (k, m, 3), Hl (k, m, d))``."""
    lm = np.atleast_2d(np.asarray(landmarks, dtype=float))
    px, py, ph = float(pose[0]), float(pose[1]), float(pose[2])
    k = lm.shape[0]
    m = 3 if signature else 2
    D = lm[:, :2] - (px, py)  # (dx, dy)
    q = np.maximum(D[:, 0] * D[:, 0] + D[:, 1] * D[:, 1], 1e-12)
    r = np.sqrt(q)
    z = np.empty((k, m))
    z[:, 0] = r
    z[:, 1] = wrap(np.arctan2(D[:, 1], D[:, 0]) - ph)
    Hl = np.zeros((k, m, m))
    Hl[:, 0, :2] = D / r[:, None]  # (dx / r, dy / r)
    Dq = D / q[:, None]
    Hl[:, 1, 0] = -Dq[:, 1]  # -dy / q
    Hl[:, 1, 1] = Dq[:, 0]  # dx / q
    Hr = np.empty((k, m, 3))
    Hr[:, :, :2] = -Hl[:, :, :2]
    Hr[:, :, 2] = 0.0
    Hr[:, 1, 2] = -1.0
    if signature:
        z[:, 2] = lm[:, 2]
        Hl[:, 2, 2] = 1.0
    return z, Hr, Hl


def residual(z, z_hat) -> np.ndarray:
    """The innovation ``z - z_hat`` of range-bearing(-signature) readings (..., m), the bearing (column 1)
    wrapped to (-pi, pi]: a measurement model's residual hook (filterpy's ``residual_z``), so that no caller
    subtracts two bearings itself. Broadcasts over the leading axes; returns a new array."""
    nu = np.subtract(z, z_hat)
    nu[..., 1] = wrap(nu[..., 1])
    return nu


def stacked_jacobian(Hr: np.ndarray, Hl: np.ndarray) -> np.ndarray:
    """The joint Jacobian of k readings (``Hr`` (k, m, 3), ``Hl`` (k, m, d)) restricted to its non-zero
    columns, the pose and the k landmarks in order: (k m, 3 + k d), block-diagonal in the landmarks."""
    k, m, d = Hl.shape
    H = np.zeros((k, m, 3 + k * d))
    H[:, :, :3] = Hr
    H[:, :, 3:].reshape(k, m, k, d)[np.arange(k), :, np.arange(k), :] = Hl
    return H.reshape(k * m, 3 + k * d)


def measurement_jacobians(pose, landmark, signature: bool) -> tuple[np.ndarray, np.ndarray]:
    """The blocks (Hr, Hl) of (6-20)-(6-21), corrected, for one landmark."""
    _, Hr, Hl = predict_measurement(pose, np.asarray(landmark, dtype=float)[None, :], signature)
    return Hr[0], Hl[0]


def inverse_measurement(pose, z: np.ndarray, signature: bool):
    """(6-22): landmark from the pose and one feature, with its Jacobians (Gr wrt pose, Gz wrt z)."""
    r, b = float(z[0]), float(z[1])
    ang = b + float(pose[2])
    c, s = math.cos(ang), math.sin(ang)
    d = 3 if signature else 2
    lm = np.empty(d)
    lm[0] = pose[0] + r * c
    lm[1] = pose[1] + r * s
    Gr = np.zeros((d, 3))
    Gr[0, 0] = 1.0
    Gr[1, 1] = 1.0
    Gr[0, 2] = -r * s
    Gr[1, 2] = r * c
    Gz = np.zeros((d, d))
    Gz[0, 0] = c
    Gz[0, 1] = -r * s
    Gz[1, 0] = s
    Gz[1, 1] = r * c
    if signature:
        lm[2] = z[2]
        Gz[2, 2] = 1.0
    return lm, Gr, Gz
