"""The smoother's residuals against its noise models (pgr.library.estimation.smoothing.factor_residuals,
robust_scale, redundancy) on a synthetic graph, and the factor-only noise scales of SmootherConfig."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgr.library.errors import ParameterError

gtsam = pytest.importorskip("gtsam")

from pgr.library.estimation.smoothing import SmootherConfig, factor_residuals, redundancy, robust_scale  # noqa: E402


def _graph(seed: int, n: int, so, sr, lms, model=1.0):
    """A pose chain of ``n`` steps with odometry noise ``so`` (dx, dy, dtheta) and range-bearing readings
    of ``lms`` from every pose with noise ``sr`` (range, bearing), smoothed by iSAM2; the noise models
    are ``model`` (odometry, readings) times the noise that made the data."""
    mo, mr = (model, model) if np.isscalar(model) else (np.asarray(model[0]), np.asarray(model[1]))
    rng = np.random.default_rng(seed)
    X = lambda i: gtsam.symbol("x", i)  # noqa: E731
    L = lambda j: gtsam.symbol("l", j)  # noqa: E731
    g = gtsam.NonlinearFactorGraph()
    v = gtsam.Values()
    g.add(gtsam.PriorFactorPose2(X(0), gtsam.Pose2(0, 0, 0), gtsam.noiseModel.Isotropic.Sigma(3, 1e-4)))
    truth = [gtsam.Pose2(0, 0, 0)]
    for i in range(n):
        step = gtsam.Pose2(0.5, 0.0, 0.1)
        truth.append(truth[-1].compose(step))
        meas = step.retract(rng.normal(0, so))
        g.add(gtsam.BetweenFactorPose2(X(i), X(i + 1), meas, gtsam.noiseModel.Diagonal.Sigmas(mo * np.asarray(so))))
    for i, p in enumerate(truth):
        v.insert(X(i), p)
        for j, lm in enumerate(lms):
            q = gtsam.Point2(*lm)
            b = p.bearing(q).theta() + rng.normal(0, sr[1])
            r = p.range(q) + rng.normal(0, sr[0])
            noise = gtsam.noiseModel.Diagonal.Sigmas((mr * np.asarray(sr))[::-1])  # GTSAM's (bearing, range)
            g.add(gtsam.BearingRangeFactor2D(X(i), L(j), gtsam.Rot2(b), r, noise))
    for j, lm in enumerate(lms):
        v.insert(L(j), gtsam.Point2(*lm))
    isam = gtsam.ISAM2()
    isam.update(g, v)
    isam.update()
    return isam, g, isam.calculateEstimate()


LMS = [np.array([3.0, 4.0]), np.array([6.0, -2.0]), np.array([1.0, -5.0])]


def test_redundancy_sums_to_the_degrees_of_freedom():
    isam, g, est = _graph(3, 30, (0.05, 0.02, 0.01), (0.1, 0.01), LMS)
    res = factor_residuals(g, est)
    assert res["odometry"].error.shape == (30, 3) and res["range_bearing"].error.shape == (93, 2)
    assert res["range_bearing"].components == ("range", "bearing")
    np.testing.assert_allclose(res["range_bearing"].sigma, np.tile([0.1, 0.01], (93, 1)))
    r_o = redundancy(isam, g, est, res["odometry"].index)
    r_b = redundancy(isam, g, est, res["range_bearing"].index)
    assert np.all((r_o > 0) & (r_o <= 1)) and np.all((r_b > 0) & (r_b <= 1))
    # readings less unknowns: 90 odometry + 186 range-bearing + 3 of the prior (it holds almost none of the
    # redundancy, but its readings count) - (93 + 6) unknowns
    assert r_o.sum() + r_b.sum() == pytest.approx(90 + 186 - 93 - 6 + 3, abs=1e-3)


@pytest.mark.slow
def test_variance_components_recover_the_noise_that_made_the_data():
    # the models 3x too loose on the odometry, 2x too tight on the readings: iterated, the corrected
    # step finds the noise that made the data; the residuals alone (no redundancy) do not
    so, sr = np.array([0.05, 0.02, 0.01]), np.array([0.1, 0.01])
    lms = LMS + [np.array([70.0, 30.0]), np.array([120.0, -20.0])]
    mo, mr = np.full(3, 3.0), np.full(2, 0.5)
    for _ in range(8):
        isam, g, est = _graph(7, 300, so, sr, lms, (mo, mr))
        res = factor_residuals(g, est)
        step = []
        for kind in ("odometry", "range_bearing"):
            r = redundancy(isam, g, est, res[kind].index).mean(axis=0)
            naive = robust_scale(res[kind].whitened)
            corrected = robust_scale(res[kind].whitened, r)
            step.append(corrected)
            if kind == "odometry":
                naive_o = naive * mo  # the odometry's noise by its residuals alone, in units of the truth
        mo, mr = mo * step[0], mr * step[1]
    np.testing.assert_allclose(step[0], 1.0, atol=0.05)
    np.testing.assert_allclose(step[1], 1.0, atol=0.05)
    np.testing.assert_allclose(mo, 1.0, atol=0.2)
    np.testing.assert_allclose(mr, 1.0, atol=0.15)
    assert np.all(naive_o[:2] < 0.7)  # along and across track: the residuals alone are far too small


def test_robust_scale_checks_its_input():
    with pytest.raises(ParameterError):
        robust_scale(np.zeros((0, 2)))
    with pytest.raises(ParameterError):
        robust_scale(np.array([[1.0, math.nan]]))
    with pytest.raises(ParameterError):
        robust_scale(np.ones((3, 2)), [0.5, 0.0])
    assert robust_scale(np.array([[1.0], [-1.0], [3.0]]))[0] == pytest.approx(2 * 1.4826)


def test_factor_noise_scales_are_validated_and_default_to_the_readings_noise():
    cfg = SmootherConfig()
    assert (cfg.range_scale, cfg.bearing_scale) == (1.0, 1.0)
    assert (cfg.odometry_scale_x, cfg.odometry_scale_y, cfg.odometry_scale_heading) == (1.0, 1.0, 1.0)
    for name in ("range_scale", "bearing_scale", "odometry_scale_x", "odometry_scale_y", "odometry_scale_heading"):
        for bad in (0.0, 1e-300, 9.9e-4, -1.0, 1001.0, math.nan, math.inf, "1", None):
            with pytest.raises(ParameterError, match=name):
                SmootherConfig(**{name: bad})
        assert getattr(SmootherConfig(**{name: 1e-3}), name) == 1e-3


def _drive(cfg):
    """A unicycle on a circle among three landmarks for 60 odometry intervals, a scan every 5 with known
    labels, smoothed by ISAM2Slam with ``cfg``; returns its graph and estimate."""
    from pgr.library.estimation.inputs import SlamInputs
    from pgr.library.estimation.motion import unicycle_motion
    from pgr.library.estimation.smoothing import ISAM2Slam

    lms = np.array([[3.0, 4.0], [6.0, -2.0], [1.0, -5.0]])
    M = np.diag([0.05**2, 0.02**2])
    Q = np.diag([1e-4, 4e-4, 9e-4])  # unequal on every axis, so that a scale on the wrong one shows
    R = np.array([[0.1**2, 0.0], [0.0, 0.02**2]])
    start = SlamInputs(
        x0=np.zeros(3),
        P0=np.diag([1e-6] * 3),
        odo_t=[0.0],
        controls=np.empty((0, 2)),
        motion=unicycle_motion,
        M=M,
        Q_rate=Q,
        scan_t=[],
        scans=[],
        R_of=R,
    )  # the belief, the motion model and its noise; the odometry and the scans are fed below
    slam = ISAM2Slam(start, cfg=cfg)
    pose, dt = np.zeros(3), 0.1
    for k in range(60):
        slam.advance(1.0, 0.3, dt)
        pose = unicycle_motion(pose, 1.0, 0.3, dt)[0]
        if k % 5 == 4:
            d = lms - pose[:2]
            z = np.column_stack([np.hypot(d[:, 0], d[:, 1]), np.arctan2(d[:, 1], d[:, 0]) - pose[2]])
            slam.scan(z, R, (k + 1) * dt, labels=[0, 1, 2])
    slam.finish(6.0)
    return slam.isam.getFactorsUnsafe(), slam.isam.calculateEstimate()


def test_factor_noise_scales_reach_the_factors_axis_by_axis():
    scales = {
        "range_scale": 0.5,
        "bearing_scale": 0.25,
        "odometry_scale_x": 2.0,
        "odometry_scale_y": 3.0,
        "odometry_scale_heading": 0.125,
    }
    plain = factor_residuals(*_drive(SmootherConfig()))
    scaled = factor_residuals(*_drive(SmootherConfig(**scales)))
    f2 = SmootherConfig().odometry_floor ** 2  # added to each axis after the scale
    for kind, want, floor in (("range_bearing", [0.5, 0.25], 0.0), ("odometry", [2.0, 3.0, 0.125], f2)):
        a, b = plain[kind], scaled[kind]
        assert len(a.sigma) == len(b.sigma) > 5, kind
        ratio = np.sqrt((b.sigma**2 - floor) / (a.sigma**2 - floor))
        np.testing.assert_allclose(ratio, np.broadcast_to(want, a.sigma.shape), rtol=1e-9, err_msg=kind)
