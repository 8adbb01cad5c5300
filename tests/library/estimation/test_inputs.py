"""The SLAM inputs as one record (pgr.library.estimation.inputs): the validations every estimator calls,
the forms of the scans' noise, and the bearing residual of the measurement model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgr.library.errors import ParameterError
from pgr.library.estimation.ekf_slam import EKFSlam
from pgr.library.estimation.inputs import SlamInputs, check_belief, check_covariance, check_features, check_labels
from pgr.library.estimation.measurement import residual
from pgr.library.estimation.motion import StepModel, as_arrays, unicycle_motion, unicycle_step


def _inputs(**change) -> SlamInputs:
    args = {
        "x0": (0.0, 0.0, 0.0),
        "P0": None,
        "odo_t": np.arange(5.0),
        "controls": np.ones((5, 2)),
        "motion": StepModel("unicycle"),
        "M": np.diag([0.01, 0.01]),
        "Q_rate": np.zeros((3, 3)),
        "scan_t": [0.5, 1.5, 2.5],
        "scans": [np.array([[2.0, 0.1]]), np.zeros((0, 2)), np.array([[3.0, -0.2], [1.0, 3.1]])],
        "R_of": np.diag([0.01, 0.001]),
    }
    args.update(change)
    return SlamInputs(**args)


def test_the_record_is_frozen_keyword_built_and_keeps_float_arrays():
    inp = _inputs(odo_t=[0, 1, 2, 3, 4], controls=[[1, 0]] * 5)
    assert inp.odo_t.dtype == np.float64 and inp.controls.dtype == np.float64 and inp.P0.shape == (3, 3)
    assert inp.n_records == 5 and inp.t0 == 0.0 and inp.step_model is inp.motion
    with pytest.raises(AttributeError):
        inp.odo_t = np.zeros(5)  # frozen
    with pytest.raises(TypeError):
        SlamInputs((0.0, 0.0, 0.0), None)  # keywords only


def test_the_scans_noise_in_each_form():
    R = np.diag([0.01, 0.001])
    per = [np.full((1, 2, 2), 1.0), np.zeros((0, 2, 2)), np.full((2, 2, 2), 3.0)]
    assert np.array_equal(_inputs(R_of=R).scan_noise(2), R)
    assert _inputs(R_of=lambda z: np.full((len(z), 2, 2), len(z))).scan_noise(2)[0, 0, 0] == 2
    assert _inputs(R_of=per).scan_noise(2)[1, 1, 1] == 3.0 and _inputs(R_of=per).scan_noise(1).shape == (0, 2, 2)
    with pytest.raises(ParameterError, match="R_of"):
        _inputs(R_of=per[:2])  # not one per scan


def test_the_motion_as_arrays_has_the_numbers_of_the_float_model():
    pose = np.array([1.0, -2.0, 0.3])
    for m in (StepModel("unicycle", a=0.2, b=-0.1, midpoint=True), unicycle_step):
        got = as_arrays(m)(pose, 0.7, 0.4, 0.05)
        want = m(pose, 0.7, 0.4, 0.05)
        assert all(isinstance(g, np.ndarray) and np.array_equal(g, np.array(w)) for g, w in zip(got, want, strict=True))
    assert all(
        np.array_equal(a, b)
        for a, b in zip(
            as_arrays(StepModel("unicycle"))(pose, 1, 0.2, 0.1), unicycle_motion(pose, 1, 0.2, 0.1), strict=True
        )
    )


def test_one_belief_check_for_the_filter_the_record_and_the_smoother():
    p, P = check_belief([1, 2, 3], [[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    assert p.tolist() == [1.0, 2.0, 3.0] and np.array_equal(P, P.T) and P[0, 1] == 0.1
    for pose, cov, key in [
        ((0.0, 0.0), None, "pose"),
        ((0.0, math.inf, 0.0), None, "pose"),
        ("abc", None, "pose"),
        ((0.0, 0.0, 0.0), np.eye(2), "pose_cov"),
        ((0.0, 0.0, 0.0), -np.eye(3), "pose_cov"),
        ((0.0, 0.0, 0.0), np.diag([1.0, np.nan, 1.0]), "pose_cov"),
    ]:
        with pytest.raises(ParameterError, match=key):
            check_belief(pose, cov)
        with pytest.raises(ParameterError, match=key):
            EKFSlam(pose, cov)
        with pytest.raises(ParameterError, match=key):
            _inputs(x0=pose, P0=cov)
    with pytest.raises(ParameterError, match="cov"):
        check_covariance("cov", [[1.0, 0.0], [0.0, -1.0]], 2)


def test_one_check_of_a_scans_features_and_labels():
    z, R = check_features([[1.0, 0.5]], np.eye(2), 2)
    assert z.shape == (1, 2) and R.shape == (1, 2, 2)
    assert [a.shape for a in check_features(np.zeros((0, 2)), np.eye(2), 2)] == [(0, 2), (0, 2, 2)]
    for zz, RR, key in [
        ([[1.0, 0.5, 0.2]], np.eye(2), "z"),
        ([[1.0, np.nan]], np.eye(2), "z"),
        ([[1.0, 0.5]], np.eye(3), "R"),
        ([[1.0, 0.5]], np.ones((2, 2, 2)), "R"),
    ]:
        with pytest.raises(ParameterError, match=key):
            check_features(zz, RR, 2)
    assert check_labels((4, 5), 2) == [4, 5]
    with pytest.raises(ParameterError, match="labels"):
        check_labels([4], 2)


def test_the_bearing_residual_is_wrapped_and_the_range_is_not():
    z = np.array([[2.0, 3.1], [1.0, -3.1], [4.0, 0.2]])
    zh = np.array([[1.5, -3.1], [1.0, 3.1], [4.5, 0.1]])
    nu = residual(z, zh)
    assert nu[:, 0].tolist() == [0.5, 0.0, -0.5]
    assert np.allclose(nu[:, 1], [6.2 - 2 * math.pi, -6.2 + 2 * math.pi, 0.1]) and np.all(np.abs(nu[:, 1]) <= math.pi)
    # broadcast over leading axes (features x candidates), a signature column untouched
    zs = np.array([[2.0, 3.1, 7.0]])
    zhs = np.array([[1.0, -3.1, 9.0], [2.0, 0.0, 1.0]])
    out = residual(zs[:, None, :], zhs[None, :, :])
    assert out.shape == (1, 2, 3) and out[0, 0, 2] == -2.0 and abs(out[0, 0, 1] - (6.2 - 2 * math.pi)) < 1e-12
