"""The filter's C kernel (``pgr.estimation.kernel``, ``ekf.c``) against its NumPy twins: the readings and
the individual distances bit for bit, the joint terms to rounding, and a whole run with unknown
association (JCBB) the same with and without it."""

from __future__ import annotations

import numpy as np
import pytest

from pgr.estimation import EKFSlam, MeasurementNoise
from pgr.estimation import association as A
from pgr.estimation import kernel as K
from pgr.estimation.consistency import simulate_landmark_run
from pgr.estimation.measurement import predict_measurement
from pgr.estimation.motion import car_motion

pytestmark = pytest.mark.skipif(not K.available()[0], reason=f"the filter's C kernel: {K.available()[1]}")


def _filter(rng, n_lm: int) -> tuple[EKFSlam, np.ndarray]:
    ekf = EKFSlam((1.3, -0.7, 3.0), np.diag([0.01, 0.02, 0.003]))
    R = MeasurementNoise(0.05, 0.02).matrix(False)
    for _ in range(n_lm):
        ekf.update(np.array([[rng.uniform(1, 6), rng.uniform(-3, 3)]]), R, labels=[len(ekf.labels)])
        new, G, V = car_motion(ekf.pose, 0.5, rng.uniform(-0.4, 0.4), 0.1, 0.256, 0.1)
        ekf.predict(new, G, V, np.diag([0.01, 0.01]))
    return ekf, R


def test_the_readings_have_the_bits_of_predict_measurement():
    rng = np.random.default_rng(11)
    lm = rng.uniform(-20, 20, size=(40, 2))
    for pose in [(0.3, -1.2, 3.1), (5.0, 2.0, -3.14159), (-4.0, 7.5, 0.0), (1e3, -1e3, 2.5)]:
        lm[7] = pose[:2]  # a landmark at the pose: the range is clamped (q >= 1e-12)
        idx = rng.permutation(40)[:25]
        got = K.point_readings(pose, lm, idx)
        ref = predict_measurement(np.array(pose), lm[idx], False)
        for g, r in zip(got, ref, strict=True):
            assert g.shape == r.shape and np.array_equal(g, r)
    empty = K.point_readings((0.0, 0.0, 0.0), lm, np.array([], dtype=np.int64))
    assert [a.shape for a in empty] == [(0, 2), (0, 2, 3), (0, 2, 2)]


def test_the_individual_distances_have_the_bits_of_the_numpy_closed_form(monkeypatch):
    rng = np.random.default_rng(12)
    ekf, R = _filter(rng, 14)
    cand = np.array([0, 2, 3, 5, 8, 9, 13])
    zh, _, Hl = ekf.predicted(cand)
    z = zh[[1, 4, 6, 0]] + rng.normal(scale=[0.3, 0.4], size=(4, 2))
    z[2, 1] = 3.1  # bearings whose innovation leaves (-pi, pi]
    z[3, 1] = -3.1
    Rk = np.repeat(R[None], 4, axis=0)
    Rk[1] = [[-50.0, 0.0], [0.0, 1e-4]]  # S not positive for this feature: its distances are inf
    got = A._point_d2(ekf, z, Rk, cand, zh, Hl)
    monkeypatch.setattr(K, "ENABLED", False)
    ref = A._point_d2(ekf, z, Rk, cand, zh, Hl)
    assert np.isinf(ref[1]).all() and np.isfinite(ref[[0, 2, 3]]).all()
    assert np.array_equal(got, ref)


def test_the_joint_terms_agree_with_blas_and_lapack(monkeypatch):
    rng = np.random.default_rng(13)
    ekf, R = _filter(rng, 12)
    lj = [2, 7, 11, 4, 0]
    zh = predict_measurement(ekf.pose, ekf.landmarks()[lj], False)[0]
    z = zh + rng.normal(scale=[0.05, 0.03], size=(5, 2))
    Rk = np.repeat(R[None], 5, axis=0)
    pairs = list(enumerate(lj))
    got = ekf.joint_terms(pairs, z, Rk)
    trial = A.joint_d2(ekf, pairs[:3], z, Rk)
    monkeypatch.setattr(K, "ENABLED", False)
    ekf._joint = None
    ref = ekf.joint_terms(pairs, z, Rk)
    for name in ("nu", "B", "S", "L", "w"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=1e-12, atol=1e-15, err_msg=name)
    assert got.nis == pytest.approx(ref.nis, rel=1e-12) and got.nis > 0.0
    assert trial == pytest.approx(A.joint_d2(ekf, pairs[:3], z, Rk), rel=1e-12)
    monkeypatch.setattr(K, "ENABLED", True)
    # S not positive definite: no factor, an infinite distance (the joint test fails), from the kernel as from LAPACK
    bad = Rk.copy()
    bad[3] = [[-1e3, 0.0], [0.0, 1e-4]]
    ekf._joint = None
    jt = ekf.joint_terms(pairs, z, bad)
    assert jt.L is None and jt.w is None and jt.nis == np.inf
    assert A.joint_d2(ekf, pairs, z, bad) == np.inf


def test_a_run_with_unknown_association_is_the_same_without_the_kernel(monkeypatch):
    nees, ekf, _ = simulate_landmark_run(2, "unknown", 600)
    monkeypatch.setattr(K, "ENABLED", False)
    nees_np, ekf_np, _ = simulate_landmark_run(2, "unknown", 600)
    assert ekf.counts == ekf_np.counts and ekf.labels == ekf_np.labels
    assert ekf.counts["associated"] > 500 and ekf.n_landmarks > 5
    np.testing.assert_allclose(ekf.mean, ekf_np.mean, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ekf.cov, ekf_np.cov, rtol=0, atol=1e-12)
    np.testing.assert_allclose(nees, nees_np, rtol=1e-6)


def test_the_kernel_can_be_switched_off(monkeypatch):
    monkeypatch.setattr(K, "ENABLED", False)
    assert K.available() == (False, "switched off (PGR_FILTER_KERNEL=0)")
    assert K.point_readings((0.0, 0.0, 0.0), np.zeros((1, 2)), [0]) is None


def test_victoria_park_is_the_same_without_the_kernel(monkeypatch):
    """The first 200 s of the real run (JCBB over a growing map of trees): the same decisions, the same path."""
    import os
    from pathlib import Path

    from pgr.estimation.datasets import load_victoria_park
    from pgr.estimation.runs import run_victoria_park

    root = Path(os.environ.get("PGR_DATA_DIR", Path(__file__).resolve().parents[1].parent / "shared" / "data"))
    if not (root / "victoria_park").is_dir():
        pytest.skip("the Victoria Park dataset is not here ($PGR_DATA_DIR)")
    d = load_victoria_park(root / "victoria_park")
    run = run_victoria_park(d, until=200.0)
    monkeypatch.setattr(K, "ENABLED", False)
    ref = run_victoria_park(d, until=200.0)
    assert run.counts == ref.counts and run.counts["associated"] > 3000
    np.testing.assert_allclose(run.poses, ref.poses, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.landmarks, ref.landmarks, rtol=0, atol=1e-9)
