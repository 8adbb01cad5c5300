"""EKF-SLAM: Jacobians against numerical differentiation, the O(N^2) update against the dense
reference, consistency (NEES), data association, and never a NaN."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pgr.library.errors import ParameterError
from pgr.library.estimation import AssociationConfig, EKFSlam, MeasurementNoise
from pgr.library.estimation.association import associate, chi2_quantile, individual_d2
from pgr.library.estimation.measurement import inverse_measurement, predict_measurement
from pgr.library.estimation.motion import car_motion, unicycle_motion, victoria_park_motion
from pgr.library.estimation.reference import dense_predict, dense_update
from pgr.library.geometry.pose import wrap


def num_jac(f, x, eps=1e-6):
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(f(x))
    J = np.empty((f0.size, x.size))
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        d = np.asarray(f(x + e)) - np.asarray(f(x - e))
        J[:, i] = d.reshape(-1) / (2 * eps)
    return J


POSE = np.array([1.3, -0.7, 0.9])


@pytest.mark.parametrize(
    "motion, u, kw",
    [
        (car_motion, (1.2, 0.3), {"wheelbase": 0.256, "a": 0.1}),
        (car_motion, (-0.8, -0.5), {"wheelbase": 2.83, "a": 3.78, "b": 0.5}),
        (victoria_park_motion, (2.5, 0.2), {}),
        (victoria_park_motion, (3.0, -0.45), {}),
        (unicycle_motion, (0.4, 0.7), {"a": 0.05, "b": -0.02}),
        (car_motion, (1.2, 0.3), {"wheelbase": 0.256, "a": 0.1, "b": 0.03, "midpoint": True}),
        (unicycle_motion, (0.4, 0.7), {"a": 0.05, "midpoint": True}),
    ],
)
def test_motion_jacobians_match_numerical(motion, u, kw):
    dt = 0.05
    new, G, V = motion(POSE, u[0], u[1], dt, **kw)
    Gn = num_jac(lambda p: motion(p, u[0], u[1], dt, **kw)[0], POSE)
    Vn = num_jac(lambda q: motion(POSE, q[0], q[1], dt, **kw)[0], np.array(u, dtype=float))
    np.testing.assert_allclose(G, Gn, atol=1e-8)
    np.testing.assert_allclose(V, Vn, atol=1e-7)


def test_car_motion_is_6_10_term_by_term():
    v, al, dt, L, a = 0.7, 0.25, 0.1, 0.256, 0.12
    x, y, ph = POSE
    new, G, _ = car_motion(POSE, v, al, dt, L, a)
    exp = [
        x + dt * v * math.cos(ph) - dt * v / L * math.tan(al) * a * math.sin(ph),
        y + dt * v * math.sin(ph) + dt * v / L * math.tan(al) * a * math.cos(ph),
        ph + dt * v / L * math.tan(al),
    ]
    np.testing.assert_allclose(new, exp, rtol=0, atol=1e-15)
    # (6-15)
    assert G[0, 2] == pytest.approx(-dt * v * math.sin(ph) - dt * v / L * math.tan(al) * a * math.cos(ph))
    assert G[1, 2] == pytest.approx(dt * v * math.cos(ph) - dt * v / L * math.tan(al) * a * math.sin(ph))


@pytest.mark.parametrize("signature", [False, True])
def test_measurement_jacobian_matches_numerical(signature):
    lm = np.array([3.1, 1.4, 0.115]) if signature else np.array([3.1, 1.4])
    d = lm.size

    def h_of(state):
        return predict_measurement(state[:3], state[3:][None, :], signature)[0][0]

    z, Hr, Hl = predict_measurement(POSE, lm[None, :], signature)
    J = num_jac(h_of, np.concatenate([POSE, lm]))
    np.testing.assert_allclose(np.concatenate([Hr[0], Hl[0]], axis=1), J, atol=1e-8)
    assert J.shape == (d, 3 + d)


def test_printed_6_21_bearing_row_has_sign_slips():
    """(6-21) prints [-dy/q, -dx/q, -1, dy/q, dx/q]; the numerical derivative disagrees."""
    lm = np.array([3.1, 1.4])
    dx, dy = lm - POSE[:2]
    q = dx * dx + dy * dy
    printed = np.array([-dy / q, -dx / q, -1.0, dy / q, dx / q])
    J = num_jac(lambda s: predict_measurement(s[:3], s[3:][None, :], False)[0][0], np.concatenate([POSE, lm]))
    assert not np.allclose(printed, J[1], atol=1e-3)
    np.testing.assert_allclose(J[1], [dy / q, -dx / q, -1.0, -dy / q, dx / q], atol=1e-8)


@pytest.mark.parametrize("signature", [False, True])
def test_landmark_initialisation_round_trip_and_jacobians(signature):
    z = np.array([2.3, -0.6, 0.12]) if signature else np.array([2.3, -0.6])
    lm, Gr, Gz = inverse_measurement(POSE, z, signature)
    back = predict_measurement(POSE, lm[None, :], signature)[0][0]
    np.testing.assert_allclose(back, z, atol=1e-12)
    np.testing.assert_allclose(Gr, num_jac(lambda p: inverse_measurement(p, z, signature)[0], POSE), atol=1e-8)
    np.testing.assert_allclose(Gz, num_jac(lambda q: inverse_measurement(POSE, q, signature)[0], z), atol=1e-8)


def _random_filter(rng, n_lm, signature):
    ekf = EKFSlam(POSE, np.diag([0.01, 0.02, 0.003]), signature=signature)
    R = MeasurementNoise(0.05, 0.02, 0.01).matrix(signature)
    for _ in range(n_lm):
        r, b = rng.uniform(1, 6), rng.uniform(-2, 2)
        z = [r, b, 0.115] if signature else [r, b]
        ekf.update(np.array([z]), R, labels=[len(ekf.labels)])
        new, G, V = car_motion(ekf.pose, 0.5, rng.uniform(-0.4, 0.4), 0.1, 0.256, 0.1)
        ekf.predict(new, G, V, np.diag([0.01, 0.01]))
    return ekf, R


@pytest.mark.parametrize("signature", [False, True])
def test_joint_update_equals_dense_joseph_form(signature):
    rng = np.random.default_rng(3)
    ekf, R = _random_filter(rng, 12, signature)
    m = ekf.d
    x0, P0 = ekf.mean.copy(), ekf.cov.copy()
    lms = ekf.landmarks()
    js = [2, 7, 11, 4]
    zt = predict_measurement(ekf.pose, lms[js], signature)[0] + rng.normal(scale=0.03, size=(4, m))
    Rk = np.broadcast_to(R, (4, m, m))
    pairs = list(enumerate(js))
    xd, Pd = dense_update(x0, P0, pairs, zt, Rk, signature)
    ekf._joint_update(pairs, zt, Rk)
    np.testing.assert_allclose(ekf.mean, xd, atol=1e-12)
    np.testing.assert_allclose(ekf.cov, Pd, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(ekf.cov) > -1e-12)


def test_prediction_equals_dense():
    rng = np.random.default_rng(4)
    ekf, _ = _random_filter(rng, 8, False)
    x0, P0 = ekf.mean.copy(), ekf.cov.copy()
    new, G, V = car_motion(ekf.pose, 0.9, 0.3, 0.1, 0.256, 0.1)
    M = np.diag([0.02, 0.01])
    Q = np.diag([1e-4, 1e-4, 1e-5])
    xd, Pd = dense_predict(x0, P0, new, G, V, M, Q)
    ekf.predict(new, G, V, M, Q)
    np.testing.assert_allclose(ekf.mean, xd, atol=1e-14)
    np.testing.assert_allclose(ekf.cov, Pd, atol=1e-14)


def _simulate(seed, association, steps=1000):
    from pgr.studies.consistency import simulate_landmark_run

    return simulate_landmark_run(seed, association, steps)


@pytest.mark.slow
def test_filter_is_consistent_nees():
    """Average pose NEES over 12 Monte-Carlo runs lies in the two-sided 99 % chi-square band."""
    runs = [_simulate(s, "known")[0] for s in range(12)]
    N = np.array(runs)
    mean_over_runs = N.mean(axis=0)[100:]  # after the first landmarks are in
    from scipy.stats import chi2

    lo, hi = chi2.ppf([0.005, 0.995], 3 * 12) / 12
    inside = np.mean((mean_over_runs > lo) & (mean_over_runs < hi))
    assert inside > 0.9, inside
    assert 2.4 < mean_over_runs.mean() < 3.6


def test_unknown_association_builds_the_same_map():
    nees, ekf, L = _simulate(1, "unknown")
    ekf.check()  # finite and symmetric after hundreds of O(N^2) updates
    est = ekf.landmarks()
    # every mapped landmark is near a true one, one each
    d = np.linalg.norm(est[:, None, :] - L[None, :, :], axis=2)
    assert np.all(d.min(axis=1) < 0.3)
    assert len(set(d.argmin(axis=1))) == est.shape[0]
    assert nees.mean() < 6.0


def test_jcbb_beats_nearest_neighbour_on_a_shifted_scan():
    """Landmarks 1 m apart in a row, the pose uncertain along it and the robot really 0.6 m further:
    five features are individually nearest to the wrong (next) landmark and greedy NN takes those;
    JCBB finds the hypothesis that pairs all six."""
    lm = np.array([[float(i), 3.0] for i in range(6)])
    out = {}
    for method in ("nn", "jcbb"):
        ekf = EKFSlam((0.0, 0.0, 0.0), np.diag([0.3**2, 0.01**2, 1e-8]), association=AssociationConfig(method=method))
        R = MeasurementNoise(0.02, 0.005).matrix(False)
        for j, p in enumerate(lm):
            z = predict_measurement(np.zeros(3), p[None, :], False)[0]
            ekf.update(z, np.diag([1e-10, 1e-12]), labels=[j])
        ekf._P[:3, :3] = np.diag([0.3**2, 0.01**2, 1e-8])
        ekf._P[:3, 3:] = 0.0
        ekf._P[3:, :3] = 0.0
        true_pose = np.array([0.6, 0.0, 0.0])
        z = predict_measurement(true_pose, lm, False)[0]
        res = associate(ekf, z, np.broadcast_to(R, (6, 2, 2)), ekf.association)
        out[method] = res.pairs
    assert out["jcbb"] == [(i, i) for i in range(6)]
    assert out["nn"] == [(i, i - 1) for i in range(1, 6)]


def test_new_landmark_only_after_confirmation_and_spurious_rejected():
    cfg = AssociationConfig(confirm_count=2, confirm_window=1.0)
    ekf = EKFSlam((0, 0, 0), np.eye(3) * 1e-6, association=cfg)
    R = MeasurementNoise(0.02, 0.01).matrix(False)
    ekf.update(np.array([[2.0, 0.5]]), R, t=0.0)
    assert ekf.n_landmarks == 0  # one sighting: a candidate
    ekf.update(np.array([[3.0, -1.0]]), R, t=0.1)  # a one-off spurious feature elsewhere
    rep = ekf.update(np.array([[2.0, 0.5]]), R, t=0.2)
    assert ekf.n_landmarks == 1 and rep.new == [0]
    # the one-off expires and never enters the map
    ekf.update(np.empty((0, 2)), R, t=5.0)
    ekf.update(np.array([[3.0, -1.0]]), R, t=5.1)
    assert ekf.n_landmarks == 1
    # a feature close to the landmark but outside the gate is rejected, not added
    rep = ekf.update(np.array([[2.0, 0.5 + 5 * 0.01 * 1.2]]), R, t=5.2)
    assert rep.rejected == [0] and ekf.n_landmarks == 1


def test_new_landmark_separation_keeps_a_feature_near_a_mapped_landmark_out_of_the_map():
    """A second landmark 0.6 m behind a mapped one (the reading far outside the gate and past the new-landmark
    threshold): without the rule it enters the map after its sightings, with a 1 m separation it is rejected;
    a feature 3 m from every mapped landmark still becomes one."""
    R = MeasurementNoise(0.02, 0.01).matrix(False)
    counts = {}
    for sep in (0.0, 1.0):
        cfg = AssociationConfig(confirm_count=2, confirm_window=1.0, new_landmark_separation=sep)
        ekf = EKFSlam((0, 0, 0), np.eye(3) * 1e-6, association=cfg)
        ekf.update(np.array([[2.0, 0.5]]), R, t=0.0)
        ekf.update(np.array([[2.0, 0.5]]), R, t=0.1)
        assert ekf.n_landmarks == 1
        for i in range(3):
            rep = ekf.update(np.array([[2.0, 0.5], [2.6, 0.5]]), R, t=0.2 + 0.1 * i)
            if sep > 0:
                assert rep.rejected == [1] and rep.associated == [(0, 0)]
        counts[sep] = ekf.n_landmarks
        for i in range(2):
            ekf.update(np.array([[2.0, -1.0]]), R, t=1.0 + 0.1 * i)  # 2.9 m from the mapped landmark
        assert ekf.n_landmarks == counts[sep] + 1
    assert counts == {0.0: 2, 1.0: 1}


def test_new_landmark_separation_is_validated():
    assert AssociationConfig().new_landmark_separation == 0.0
    with pytest.raises(ParameterError, match="new_landmark_separation"):
        AssociationConfig(new_landmark_separation=-0.1)
    with pytest.raises(ParameterError, match="new_landmark_separation"):
        AssociationConfig(new_landmark_separation=math.inf)


def _two_landmark_ekf(sep: float, second) -> EKFSlam:
    """A pose whose heading is uncertain (0.15 rad) and two landmarks held fixed, (5, 0) and ``second``."""
    ekf = EKFSlam((0, 0, 0), np.diag([1e-4, 1e-4, 0.15**2]), association=AssociationConfig(ambiguity_separation=sep))
    ekf.add_landmark((5.0, 0.0))
    ekf.add_landmark(second)
    return ekf


def test_ambiguity_separation_rejects_a_feature_whose_gate_holds_two_distant_landmarks():
    """Landmarks at (5, 0) and (5, 2), 0.38 rad apart in bearing, and a heading known to 0.15 rad: a
    reading half-way between is compatible with both. Without the rule it pairs with the nearer and turns
    the heading; with a 1 m ambiguity separation it is rejected and the pose stays. A reading compatible
    with one landmark only still pairs, and so does one whose gate holds two landmarks 0.2 m apart."""
    R = MeasurementNoise(0.3, 0.02).matrix(False)
    z_mid = np.array([[5.2, 0.17]])
    ekf = _two_landmark_ekf(0.0, (5.0, 2.0))
    rep = ekf.update(z_mid, R)
    assert rep.associated == [(0, 0)] and abs(ekf.pose[2]) > 0.05
    ekf = _two_landmark_ekf(1.0, (5.0, 2.0))
    rep = ekf.update(z_mid, R)
    assert rep.associated == [] and rep.rejected == [0] and rep.new == [] and rep.tentative == []
    assert np.array_equal(ekf.pose, np.zeros(3))
    rep = ekf.update(np.array([[5.45, 0.45]]), R)  # near (5, 2), outside the gate of (5, 0)
    assert rep.associated == [(0, 1)]
    ekf = _two_landmark_ekf(1.0, (5.0, 0.2))  # one cluster: both in the gate, 0.2 m apart
    rep = ekf.update(np.array([[5.0, 0.02]]), R)
    assert rep.associated == [(0, 0)] and rep.rejected == []


def test_ambiguity_joint_features_leaves_an_ambiguous_feature_to_jcbb_in_a_scan_that_pins_the_pose():
    """Landmarks at (5, 0), (5, 2) and (0, 5) held fixed, a heading known to 0.15 rad. A reading of (5, 0)
    is compatible with (5, 2) too: alone, the ambiguity rule rejects it. With a reading of (0, 5) in the
    same scan, which pins the heading, JCBB pairs it with (5, 0) when ``ambiguity_joint_features`` is 2;
    when it is 0 it stays rejected, and a scan of one feature is rejected either way."""
    R = MeasurementNoise(0.3, 0.02).matrix(False)
    z_a = np.array([5.0, 0.02])  # (5, 0) seen 0.02 rad to the left
    z_b = np.array([5.0, math.pi / 2])  # (0, 5)
    for n in (0, 2):
        cfg = AssociationConfig(ambiguity_separation=1.0, ambiguity_joint_features=n)
        ekf = EKFSlam((0, 0, 0), np.diag([1e-4, 1e-4, 0.15**2]), association=cfg)
        for lm in ((5.0, 0.0), (5.0, 2.0), (0.0, 5.0)):
            ekf.add_landmark(lm)
        d2 = individual_d2(ekf, z_a[None], R[None], np.array([0, 1]))[0]
        assert np.all(d2 < chi2_quantile(2, cfg.gate_probability))  # both in its gate: ambiguous
        alone = copy.deepcopy(ekf).update(z_a[None], R)
        assert alone.associated == [] and alone.rejected == [0]
        starved = copy.deepcopy(ekf)  # JCBB out of nodes: the nearest-neighbour fallback leaves it out
        starved.association = replace(cfg, max_nodes=1)
        rep = ekf.update(np.array([z_a, z_b]), R)
        assert sorted(rep.associated) == ([(0, 0), (1, 2)] if n == 2 else [(1, 2)])
        assert rep.rejected == ([] if n == 2 else [0])
        rep = starved.update(np.array([z_a, z_b]), R)
        assert rep.associated == [(1, 2)] and rep.rejected == [0]
    assert AssociationConfig().ambiguity_joint_features == 0
    for bad in (-1, 1.5, True, "2", None, 10**5):
        with pytest.raises(ParameterError, match="ambiguity_joint_features"):
            AssociationConfig(ambiguity_joint_features=bad)
    with pytest.raises(ParameterError, match="ambiguity_joint_features"):
        AssociationConfig(method="nn", ambiguity_joint_features=2)  # no joint test to leave them to


def test_new_landmark_distance_admits_a_distant_feature_the_mahalanobis_test_would_reject():
    """A pose known only to 0.3 m and 0.1 rad, one landmark at (5, 0) held fixed, a feature 2.4 m from it:
    outside its gate but below the new-landmark threshold, so rejected; with a 2 m new-landmark distance it is
    a candidate and enters the map after its two sightings. A feature outside the gate but 1.9 m from the
    landmark is still rejected."""
    R = MeasurementNoise(0.3, 0.02).matrix(False)
    z_far = np.array([[5.546, 0.448]])  # at (5.0, 2.4)
    z_near = np.array([[5.349, 0.363]])  # at (5.0, 1.9)
    for dist in (0.0, 2.0):
        cfg = AssociationConfig(confirm_count=2, confirm_window=1.0, new_landmark_distance=dist)
        ekf = EKFSlam((0, 0, 0), np.diag([0.3**2, 0.3**2, 0.1**2]), association=cfg)
        ekf.add_landmark((5.0, 0.0))
        for z in (z_far, z_near):
            d2 = float(individual_d2(ekf, z, R[None], np.array([0]))[0, 0])
            assert chi2_quantile(2, cfg.gate_probability) < d2 < chi2_quantile(2, cfg.new_landmark_probability)
        rep = ekf.update(z_near, R, t=0.0)
        assert rep.rejected == [0]
        ekf.update(z_far, R, t=0.1)
        rep = ekf.update(z_far, R, t=0.2)
        assert ekf.n_landmarks == (2 if dist > 0 else 1)
        assert rep.new == ([0] if dist > 0 else []) and rep.rejected == ([] if dist > 0 else [0])
    ekf.check()
    assert np.all(np.linalg.eigvalsh(ekf.cov) > -1e-12)  # the fixed landmark: zero variance


def test_new_landmark_distance_leaves_a_feature_inside_a_gate_rejected():
    """Two features inside the gate of one uncertain landmark (3 m sd), both more than 2 m from its mean: one
    pairs with it, the other (one-to-one) is left unpaired. Inside a gate it stays rejected, distance rule or
    not: the rule admits only features outside every gate."""
    R = MeasurementNoise(0.3, 0.02).matrix(False)
    z = np.array([[7.5, 0.0], [7.7, 0.05]])  # at (7.5, 0) and about (7.69, 0.38): 2.5-2.7 m from (5, 0)
    for dist in (0.0, 2.0):
        cfg = AssociationConfig(new_landmark_distance=dist, method="nn")
        ekf = EKFSlam((0, 0, 0), np.diag([1e-4, 1e-4, 1e-6]), association=cfg)
        ekf.add_landmark((5.0, 0.0), cov=np.eye(2) * 9.0)
        d2 = individual_d2(ekf, z, np.repeat(R[None], 2, axis=0), np.array([0]))[:, 0]
        assert np.all(d2 < chi2_quantile(2, cfg.gate_probability))
        rep = ekf.update(z, R, t=0.0)
        assert len(rep.associated) == 1 and len(rep.rejected) == 1 and not rep.tentative and not rep.new


def test_ambiguity_separation_is_validated():
    assert AssociationConfig().ambiguity_separation == 0.0
    assert AssociationConfig().new_landmark_distance == 0.0
    for name in ("ambiguity_separation", "new_landmark_distance"):
        for bad in (-1.0, math.nan, math.inf, 101.0, "1", True, None):
            with pytest.raises(ParameterError, match=name):
                AssociationConfig(**{name: bad})
        assert getattr(AssociationConfig(**{name: 100.0}), name) == 100.0


def test_known_association_gates_outliers():
    ekf = EKFSlam((0, 0, 0), np.eye(3) * 1e-6)
    R = MeasurementNoise(0.05, 0.01).matrix(False)
    ekf.update(np.array([[2.0, 0.5]]), R, labels=["a"])
    rep = ekf.update(np.array([[2.0 + 1.0, 0.5]]), R, labels=["a"])  # 20 sigma off
    assert rep.rejected == [0]
    rep = ekf.update(np.array([[2.03, 0.5]]), R, labels=["a"])
    assert rep.associated == [(0, 0)]


def test_bad_features_are_clear_errors():
    ekf = EKFSlam()
    R = np.eye(2) * 0.01
    with pytest.raises(ParameterError, match="z"):
        ekf.update(np.array([[1.0, math.nan]]), R)
    with pytest.raises(ParameterError, match="columns"):
        ekf.update(np.array([[1.0, 0.2, 0.3]]), R)
    with pytest.raises(ParameterError, match="pose"):
        EKFSlam((0, math.inf, 0))
    with pytest.raises(ParameterError, match="method"):
        AssociationConfig(method="hungarian")
    assert ekf.update(np.empty((0, 2)), R).associated == []


def test_chi2_quantile():
    assert chi2_quantile(2, 0.99) == pytest.approx(9.2103, abs=1e-4)
    assert chi2_quantile(3, 0.95) == pytest.approx(7.8147, abs=1e-4)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1e4, 1e4),
    st.floats(-1e4, 1e4),
    st.floats(-10, 10),
    st.floats(1e-3, 1e3),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 1e3),
    st.floats(-1.5, 1.5),
)
def test_filter_never_returns_nan(x, y, th, r, b, v, steer):
    ekf = EKFSlam((x, y, th), np.eye(3) * 1e-4)
    R = MeasurementNoise(0.05, 0.02).matrix(False)
    ekf.update(np.array([[r, b]]), R, labels=[0])
    new, G, V = car_motion(ekf.pose, v, steer, 0.1, 0.256, 0.1)
    ekf.predict(new, G, V, np.diag([0.01, 0.01]))
    ekf.update(np.array([[r * 1.01, wrap(b + 0.01)]]), R, labels=[0])
    ekf.update(np.array([[r, b]]), R)
    assert np.all(np.isfinite(ekf.mean)) and np.all(np.isfinite(ekf.cov))


@pytest.mark.parametrize("model", ["car", "generic"])
def test_pending_predictions_equal_dense_ones(model):
    """Predictions are kept as the pose block and the product of their G's until the map is needed:
    after several of them (the motion models' G, or any G) Sigma equals the dense step-by-step one."""
    rng = np.random.default_rng(5)
    ekf, R = _random_filter(rng, 6, False)
    x, P = ekf.mean.copy(), ekf.cov.copy()
    for _ in range(7):
        new, G, V = car_motion(ekf.pose, 0.9, rng.uniform(-0.4, 0.4), 0.1, 0.256, 0.1)
        if model == "generic":
            G = G + rng.normal(scale=0.05, size=(3, 3))
        M = np.array([[0.02, 0.003], [0.003, 0.01]])
        Q = np.diag([1e-4, 2e-4, 1e-5])
        x, P = dense_predict(x, P, new, G, V, M, Q)
        ekf.predict(new, G, V, M, Q)
        np.testing.assert_allclose(ekf.pose_cov, P[:3, :3], atol=1e-14)
    C = ekf.cov
    np.testing.assert_allclose(C, P, atol=1e-13)
    assert np.array_equal(C, C.T)  # one triangle is kept: symmetric by construction
    for j in range(ekf.n_landmarks):
        np.testing.assert_allclose(ekf.landmark_cov(j), P[3 + 2 * j : 5 + 2 * j, 3 + 2 * j : 5 + 2 * j], atol=1e-14)


def test_motion_steps_are_the_arrays_in_floats():
    """The filter loops use the float form of each motion model (``*_step``): the very same numbers."""
    from pgr.library.estimation.motion import car_step, unicycle_step, victoria_park_step

    rng = np.random.default_rng(6)
    for _ in range(50):
        p = rng.normal(size=3)
        v, s, dt = rng.normal(), rng.uniform(-0.5, 0.5), rng.uniform(0.01, 0.3)
        pairs = [
            (car_motion(p, v, s, dt, 2.83, 3.78, 0.5, True), car_step(p, v, s, dt, 2.83, 3.78, 0.5, True)),
            (victoria_park_motion(p, v, s, dt), victoria_park_step(p, v, s, dt)),
            (unicycle_motion(p, v, s, dt, 0.1, -0.2), unicycle_step(p, v, s, dt, 0.1, -0.2)),
        ]
        for arrays, floats in pairs:
            for a, f in zip(arrays, floats, strict=True):
                assert np.array_equal(a, np.array(f))


def test_gating_closed_form_equals_the_general_one():
    """Point landmarks are gated with a closed form of S = H Sigma H^T + R; it equals the general solve."""
    from pgr.library.estimation.association import _innovation_cov, individual_d2, joint_d2

    rng = np.random.default_rng(8)
    ekf, _ = _random_filter(rng, 9, False)
    cand = np.array([0, 3, 4, 8])
    zh, Hr, Hl = ekf.predicted(cand)
    z = zh[:3] + rng.normal(scale=[0.3, 0.2], size=(3, 2))
    R = np.array([[[0.02, 0.001], [0.001, 0.01]]] * 3)
    S = _innovation_cov(ekf, Hr, Hl, cand)[None] + R[:, None]
    nu = z[:, None] - zh[None]
    nu[..., 1] = wrap(nu[..., 1])
    ref = np.einsum("knm,knm->kn", nu, np.linalg.solve(S, nu[..., None])[..., 0])
    np.testing.assert_allclose(individual_d2(ekf, z, R, cand), ref, rtol=1e-10)
    # the joint distance: the small joint block of Sigma, or the terms the update keeps, agree
    pairs = [(0, 0), (1, 3), (2, 4)]
    assert joint_d2(ekf, pairs, z, R) == pytest.approx(joint_d2(ekf, pairs, z, R, keep=True), rel=1e-10)
    # the kept terms belong to the state they were computed on: a prediction makes new ones
    before = ekf.joint_terms(pairs, z, R)
    new, G, V = car_motion(ekf.pose, 0.5, 0.1, 0.1, 0.256, 0.1)
    ekf.predict(new, G, V, np.diag([0.01, 0.01]))
    assert ekf.joint_terms(pairs, z, R) is not before


def test_an_ekf_from_a_given_belief():
    """``EKFSlam.from_state`` (the smoother's marginals for the association): the same distances as an
    EKF that reached that belief; a covariance of the wrong size is one clear error."""
    from pgr.library.estimation.association import individual_d2

    rng = np.random.default_rng(9)
    ekf, _ = _random_filter(rng, 5, False)
    view = EKFSlam.from_state(ekf.mean.copy(), ekf.cov)
    z = ekf.predicted(np.arange(5))[0] + 0.05
    R = np.array([np.diag([0.01, 0.001])] * 5)
    np.testing.assert_allclose(individual_d2(view, z, R, np.arange(5)), individual_d2(ekf, z, R, np.arange(5)))
    with pytest.raises(ParameterError, match="cov"):
        EKFSlam.from_state(ekf.mean, np.eye(4))
