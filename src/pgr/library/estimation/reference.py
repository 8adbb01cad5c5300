"""Dense reference implementations (the slow, obvious twins of :mod:`pgr.library.estimation.ekf_slam`).

Full-size Jacobians and textbook matrix products: ``F_x`` (6-12), ``G = I + F_x^T g F_x`` (6-16),
``H = h F_xj`` (6-20) and the Joseph form ``(I - K H) Sigma (I - K H)^T + K Q K^T`` with N x N
products. Tests compare the O(N^2) filter with these; the benchmark times both in the same run.
"""

from __future__ import annotations

import numpy as np

from pgr.library.estimation.measurement import predict_measurement, residual
from pgr.library.geometry.pose import wrap

__all__ = ["dense_predict", "dense_update"]


def dense_predict(mean, cov, new_pose, G3, V, M, Q_add=None):
    n = mean.size
    Fx = np.zeros((3, n))
    Fx[:, :3] = np.eye(3)
    G = np.eye(n) + Fx.T @ (G3 - np.eye(3)) @ Fx
    Q = V @ M @ V.T + (Q_add if Q_add is not None else 0.0)
    x = mean.copy()
    x[:3] = new_pose
    return x, G @ cov @ G.T + Fx.T @ Q @ Fx


def dense_update(mean, cov, pairs, z, R, signature: bool):
    """Joint update with full-size H (k m x n) and the N x N Joseph form."""
    d = 3 if signature else 2
    m = z.shape[1]
    n = mean.size
    lms = mean[3:].reshape(-1, d)
    H = np.zeros((len(pairs) * m, n))
    nu = np.zeros(len(pairs) * m)
    Rb = np.zeros((len(pairs) * m, len(pairs) * m))
    for a, (i, j) in enumerate(pairs):
        zh, Hr, Hl = predict_measurement(mean[:3], lms[j][None, :], signature)
        Fxj = np.zeros((3 + d, n))
        Fxj[:3, :3] = np.eye(3)
        Fxj[3:, 3 + d * j : 3 + d * j + d] = np.eye(d)
        H[a * m : (a + 1) * m] = np.concatenate([Hr[0], Hl[0]], axis=1) @ Fxj
        nu[a * m : (a + 1) * m] = residual(z[i], zh[0])
        Rb[a * m : (a + 1) * m, a * m : (a + 1) * m] = R[i]
    S = H @ cov @ H.T + Rb
    K = cov @ H.T @ np.linalg.inv(S)
    x = mean + K @ nu
    x[2] = wrap(x[2])
    IKH = np.eye(n) - K @ H
    return x, IKH @ cov @ IKH.T + K @ Rb @ K.T
