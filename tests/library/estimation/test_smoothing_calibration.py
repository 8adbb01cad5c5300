"""Self-calibration of the iSAM2 back end: the calibrated pose-to-pose factor's error and Jacobians,
and a synthetic run whose odometry has a known scale and bias error that the smoother recovers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgr.library.estimation.motion import unicycle_motion
from pgr.library.geometry.pose import wrap

gtsam = pytest.importorskip("gtsam")

from pgr.library.estimation.inputs import SlamInputs  # noqa: E402
from pgr.library.estimation.smoothing import SmootherConfig, calibrated_between_error, smoother_loop  # noqa: E402


def _retract(x, dx):
    """X Exp(dx): GTSAM's retraction of a Pose2."""
    p = gtsam.Pose2(*x).retract(np.asarray(dx, dtype=float))
    return np.array([p.x(), p.y(), p.theta()])


def test_error_is_gtsams_between_error_and_jacobians_match_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(20):
        xi = rng.normal(0, 2, 3)
        xj = rng.normal(0, 2, 3)
        delta0 = rng.normal(0, 1, 3)
        J = rng.normal(0, 1, (3, 2))
        c = rng.normal(0, 0.1, 2)
        H: list = []
        e = calibrated_between_error(xi, xj, c, delta0, J, H)
        d = delta0 + J @ c
        f = gtsam.BetweenFactorPose2(1, 2, gtsam.Pose2(*d), gtsam.noiseModel.Unit.Create(3))
        v = gtsam.Values()
        v.insert(1, gtsam.Pose2(*xi))
        v.insert(2, gtsam.Pose2(*xj))
        np.testing.assert_allclose(e, f.unwhitenedError(v), atol=1e-10)
        h = 1e-6
        for k, (which, dim) in enumerate(((0, 3), (1, 3), (2, 2))):
            num = np.zeros((3, dim))
            for a in range(dim):
                step = np.zeros(dim)
                step[a] = h
                args_p = [xi, xj, c]
                args_m = [xi, xj, c]
                if which < 2:
                    args_p[which] = _retract(args_p[which], step)
                    args_m[which] = _retract(args_m[which], -step)
                else:
                    args_p[2] = c + step
                    args_m[2] = c - step
                ep = calibrated_between_error(*args_p, delta0, J)
                em = calibrated_between_error(*args_m, delta0, J)
                diff = ep - em
                diff[2] = wrap(diff[2])
                num[:, a] = diff / (2 * h)
            np.testing.assert_allclose(H[k], num, atol=1e-6, err_msg=f"Jacobian {k}")


def test_calibration_columns_follow_the_estimated_corrections():
    cfg = SmootherConfig(speed_scale_std=0.05, turn_bias_std=0.01)
    assert cfg.calibration_names == ("speed_scale", "turn_bias")
    np.testing.assert_allclose(cfg.calibration_columns(2.0, 0.5), [[2.0, 0.0], [0.0, 1.0]])
    assert SmootherConfig().calibration_stds == ()


def _scenario(seed: int = 5):
    """A unicycle on a loop among 12 landmarks whose odometry reads 1/0.9 of the turn rate and a
    turn-rate bias of -0.03 rad/s (speed exact)."""
    rng = np.random.default_rng(seed)
    dt, n = 0.1, 1200
    t = np.arange(n) * dt
    v_true = np.full(n, 1.0)
    w_true = 0.25 + 0.2 * np.sin(0.05 * t)
    x = [np.array([0.0, 0.0, 0.0])]
    for k in range(n - 1):
        x.append(unicycle_motion(x[-1], v_true[k], w_true[k], dt)[0])
    truth = np.array(x)
    lms = np.array(
        [
            [r * math.cos(a), r * math.sin(a) + 4.0]
            for r in (2.0, 7.0)
            for a in np.linspace(0, 2 * math.pi, 6, endpoint=False)
        ]
    )
    # logged: u1 with u1 (1 + c_w) + b_w = w_true: c_w = -0.1, b_w = +0.03 (the log reads w_true / 0.9 - 0.03 / 0.9)
    w_log = (w_true - 0.03) / 0.9
    controls = np.column_stack([v_true + rng.normal(0, 0.01, n), w_log + rng.normal(0, 0.005, n)])
    scan_k = list(range(5, n - 1, 5))
    scans, labels = [], []
    for k in scan_k:
        d = lms - truth[k, :2]
        r = np.hypot(d[:, 0], d[:, 1])
        b = wrap(np.arctan2(d[:, 1], d[:, 0]) - truth[k, 2])
        seen = r < 6.0
        z = np.column_stack([r[seen] + rng.normal(0, 0.05, seen.sum()), b[seen] + rng.normal(0, 0.01, seen.sum())])
        scans.append(z)
        labels.append([int(i) for i in np.flatnonzero(seen)])
    return t, controls, t[scan_k], scans, labels, truth


def test_a_known_turn_scale_and_bias_are_recovered():
    t, controls, scan_t, scans, labels, truth = _scenario()
    M = np.diag([0.01**2, 0.005**2])
    Q = np.diag([1e-6, 1e-6, 1e-6])
    R = np.diag([0.05**2, 0.01**2])
    P0 = np.diag([1e-6, 1e-6, 1e-6])
    common = SlamInputs(
        x0=truth[0],
        P0=P0,
        odo_t=t,
        controls=controls,
        motion=unicycle_motion,
        M=M,
        Q_rate=Q,
        scan_t=scan_t,
        scans=scans,
        R_of=R,
        labels=labels,
    )
    plain = smoother_loop(common, cfg=SmootherConfig())
    cal = smoother_loop(common, cfg=SmootherConfig(turn_scale_std=0.2, turn_bias_std=0.1))
    assert plain.calibration == {}
    c_w, sd_w = cal.calibration["turn_scale"]
    b_w, sd_b = cal.calibration["turn_bias"]
    assert abs(c_w - -0.1) < 0.02 and abs(b_w - 0.03) < 0.005, cal.calibration
    assert 0 < sd_w < 0.05 and 0 < sd_b < 0.01
    err_plain = np.sqrt(np.mean(np.sum((plain.poses[:, :2] - truth[:, :2]) ** 2, axis=1)))
    err_cal = np.sqrt(np.mean(np.sum((cal.poses[:, :2] - truth[:, :2]) ** 2, axis=1)))
    assert err_cal < 0.5 * err_plain, (err_cal, err_plain)
    assert np.all(np.isfinite(cal.online))
