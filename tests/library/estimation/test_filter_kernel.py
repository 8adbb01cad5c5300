"""The filter's C kernel (``pgr.library.estimation.kernel``, ``ekf.c``) against its NumPy twins: the readings and
the individual distances bit for bit, the joint terms to rounding, and a whole run with unknown
association (JCBB) the same with and without it."""

from __future__ import annotations

import numpy as np
import pytest

from pgr.library.estimation import EKFSlam, MeasurementNoise
from pgr.library.estimation import association as A
from pgr.library.estimation import kernel as K
from pgr.library.estimation.ekf_slam import StepNoise
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.loop import filter_loop
from pgr.library.estimation.measurement import predict_measurement
from pgr.library.estimation.motion import StepModel, car_motion
from pgr.studies.consistency import simulate_landmark_run
from support import ROOT

#: NumPy runs its own SVML arctan2 on AVX-512 machines (elsewhere libm's, as ekf.c does)
_NUMPY_SVML_ATAN2 = bool(getattr(np._core._multiarray_umath, "__cpu_features__", {}).get("AVX512_SKX", False))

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
            assert g.shape == r.shape
        assert np.array_equal(got[0][:, 0], ref[0][:, 0]) and np.array_equal(got[1], ref[1])
        assert np.array_equal(got[2], ref[2])
        if _NUMPY_SVML_ATAN2:  # NumPy's own arctan2 (AVX-512): within an ulp of libm's, the subtraction after it exact
            assert np.max(np.abs(got[0][:, 1] - ref[0][:, 1])) <= 2 * np.spacing(np.pi)
        else:
            assert np.array_equal(got[0][:, 1], ref[0][:, 1])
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
    # S not positive definite: no factor, an infinite distance (the joint test fails), from the kernel as from LAPACK
    bad = Rk.copy()
    bad[3] = [[-1e3, 0.0], [0.0, 1e-4]]
    for enabled in (True, False):
        monkeypatch.setattr(K, "ENABLED", enabled)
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


@pytest.mark.slow
def test_victoria_park_is_the_same_without_the_kernel(monkeypatch):
    """The first 200 s of the real run (JCBB over a growing map of trees): the same decisions, the same path."""
    import os
    from pathlib import Path

    from pgr.library.datasets.loaders import load_victoria_park
    from pgr.studies.dataset_runs import run_victoria_park

    root = Path(os.environ.get("PGR_DATA_DIR", ROOT.parent / "shared" / "data"))
    if not (root / "victoria_park").is_dir():
        pytest.skip("the Victoria Park dataset is not here ($PGR_DATA_DIR)")
    d = load_victoria_park(root / "victoria_park")
    run = run_victoria_park(d, until=200.0)
    monkeypatch.setattr(K, "ENABLED", False)
    ref = run_victoria_park(d, until=200.0)
    assert run.counts == ref.counts and run.counts["associated"] > 3000
    np.testing.assert_allclose(run.poses, ref.poses, rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.landmarks, ref.landmarks, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "model",
    [
        StepModel("victoria_park", 2.83, 3.78, 0.5, 0.76),
        StepModel("car", 0.256, 0.1, 0.03, midpoint=True),
        StepModel("unicycle", a=0.05, b=-0.02, midpoint=True),
        StepModel("unicycle"),
    ],
    ids=lambda m: f"{m.kind}{'-midpoint' if m.midpoint else ''}",
)
@pytest.mark.parametrize("rate_noise", [False, True], ids=["noise-matrix", "noise-density"])
def test_the_odometry_between_scans_has_the_bits_of_the_python_loop(model, rate_noise, monkeypatch):
    """The filter loop with a model the kernel knows (the odometry between scans in ekf.c) and with the same
    model as a plain function (every step in Python floats): the same bits everywhere, through the updates."""
    rng = np.random.default_rng(21)
    K_ = 1500
    odo = np.cumsum(rng.uniform(0.01, 0.04, K_))
    odo[300:303] = odo[300]  # repeated stamps: no prediction there
    u1 = rng.uniform(-0.4, 0.4, K_) if model.kind != "unicycle" else rng.uniform(-0.8, 0.8, K_)
    controls = np.column_stack([rng.uniform(0.5, 2.0, K_), u1])
    scan_t = np.sort(rng.uniform(odo[0] - 0.05, odo[-1], 90))
    scan_t[40:43] = scan_t[40]  # three scans at one time, between the same two odometry records
    R = np.diag([0.05**2, 0.02**2])
    scans, labels = [], []
    for _ in scan_t:
        js = rng.choice(12, size=3, replace=False)
        scans.append(np.column_stack([rng.uniform(2, 10, 3), rng.uniform(-1.5, 1.5, 3)]))
        labels.append([int(j) for j in js])
    M = np.diag([0.1**2, 0.02**2])
    if rate_noise:  # a floor plus densities (MRCLAM's): computed per step
        M = StepNoise(((0.1**2, 1e-5), (2e-5, 0.02**2)), (1e-3, 2e-4, 5e-4))
    Q = np.diag([1e-4, 2e-4, 1e-5])
    Q[0, 1] = Q[1, 0] = 2e-5
    runs_in_kernel = []
    real = K.OdometryRuns.run
    monkeypatch.setattr(
        K.OdometryRuns,
        "run",
        lambda self, ekf, k0, k1, *a: runs_in_kernel.append(k1 - k0) or real(self, ekf, k0, k1, *a),
    )
    out = {}
    x0, P0 = (1.0, -2.0, 3.1), np.diag([1e-4, 1e-4, 1e-5])
    for name, motion in (("kernel", model), ("python", lambda p, a, b, dt: model(p, a, b, dt))):
        ekf = EKFSlam(x0, P0)
        inputs = SlamInputs(
            x0=x0,
            P0=P0,
            odo_t=odo,
            controls=controls,
            motion=motion,
            M=M,
            Q_rate=Q,
            scan_t=scan_t,
            scans=scans,
            R_of=lambda z: R,
            labels=labels,
        )
        res = filter_loop(ekf, inputs, cov_every=37)
        rec = (res.poses, res.dead_reckoning, res.cov_t, res.pose_covs, res.scans_used, res.landmarks)
        out[name] = (*rec, res.landmark_covs, ekf.mean, ekf.cov, dict(ekf.counts))
        want = "C" if name == "kernel" else "Python: the motion model is not a StepModel"
        assert res.kernel == ekf.kernel_use and res.kernel["odometry"] == want
    for a, b in zip(out["kernel"], out["python"], strict=True):
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape and np.array_equal(a, b)
        else:
            assert a == b
    assert out["kernel"][-1]["predictions"] > K_ and out["kernel"][0].shape == (K_, 3)
    assert len(runs_in_kernel) > 50 and sum(runs_in_kernel) > K_ - 100  # the kernel ran all but the scans' intervals


def test_a_filter_from_a_fortran_ordered_belief_gates_as_numpy_does(monkeypatch):
    """The kernels read Sigma's lower triangle in C order: a belief given in Fortran order (a smoother's marginals,
    say) gates the same."""
    rng = np.random.default_rng(14)
    ekf, R = _filter(rng, 6)
    # only the lower triangle counts: a belief whose upper triangle differs tells the two layouts apart
    cov = ekf.cov + np.triu(np.full(ekf.cov.shape, 1e-3), 1)
    mean, cov = ekf.mean, np.asfortranarray(cov)
    other = EKFSlam.from_state(mean, cov)
    cand = np.arange(6)
    zh, _, Hl = other.predicted(cand)
    z = zh[:3] + 0.05
    Rk = np.repeat(R[None], 3, axis=0)
    got = A.individual_d2(other, z, Rk, cand)
    pairs = [(0, 0), (1, 1), (2, 2)]
    jd = A.joint_d2(other, pairs, z, Rk)
    monkeypatch.setattr(K, "ENABLED", False)
    np.testing.assert_allclose(got, A.individual_d2(other, z, Rk, cand), rtol=1e-12)
    assert jd == pytest.approx(A.joint_d2(other, pairs, z, Rk), rel=1e-10)


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"kind": "tricycle"}, "kind"),
        ({"kind": ["car"]}, "kind"),
        ({"kind": "car", "wheelbase": 0.0}, "wheelbase"),
        ({"kind": "car", "wheelbase": True}, "wheelbase"),
        ({"kind": "car", "a": float("nan")}, "a"),
        ({"kind": "unicycle", "b": "0.1"}, "b"),
        ({"kind": "car", "wheelbase": 10**400}, "wheelbase"),
        ({"kind": "unicycle", "midpoint": "False"}, "midpoint"),
        ({"kind": "victoria_park", "wheelbase": 2.83, "midpoint": True}, "midpoint"),
    ],
)
def test_a_bad_step_model_is_a_clear_error(kw, key):
    from pgr.library.errors import ParameterError

    with pytest.raises(ParameterError, match=key):
        StepModel(**kw)


def test_a_step_model_takes_numpy_numbers_as_floats():
    m = StepModel("car", np.float32(0.25), np.int64(0), midpoint=True)
    assert type(m.wheelbase) is float and m.wheelbase == 0.25 and m.a == 0.0 and m.midpoint is True


def _inputs(**change) -> SlamInputs:
    args = {
        "x0": (0.0, 0.0, 0.0),
        "P0": np.diag([1e-4] * 3),
        "odo_t": np.arange(10.0) * 0.1,
        "controls": np.ones((10, 2)),
        "motion": StepModel("unicycle"),
        "M": np.diag([0.01, 0.01]),
        "Q_rate": np.zeros((3, 3)),
        "scan_t": np.empty(0),
        "scans": [],
        "R_of": np.diag([0.01, 0.01]),
    }
    args.update(change)
    return SlamInputs(**args)


@pytest.mark.parametrize(
    "change, key",
    [
        ({"controls": np.ones((3, 2))}, "controls"),
        ({"controls": np.ones((10, 1))}, "controls"),
        ({"odo_t": np.r_[np.arange(9.0), np.nan]}, "odometry"),
        ({"odo_t": np.empty(0)}, "odo_t"),
        ({"M": np.diag([np.inf, 1.0])}, "M"),
        ({"Q_rate": np.eye(2)}, "Q_rate"),
        ({"Q_rate": np.diag([np.nan, 1.0, 1.0])}, "Q_rate"),
        ({"motion": "unicycle"}, "motion"),
        ({"scan_t": np.zeros(2)}, "scans"),
        ({"scan_t": [np.nan], "scans": [np.zeros((0, 2))]}, "scan_t"),
        ({"scan_t": [0.0], "scans": [np.zeros((0, 2))], "labels": [[], []]}, "labels"),
        ({"R_of": np.diag([np.inf, 1.0])}, "R_of"),
        ({"R_of": "noise"}, "R_of"),
        ({"x0": (0.0, np.nan, 0.0)}, "pose"),
        ({"P0": -np.eye(3)}, "pose_cov"),
        ({"P0": np.eye(2)}, "pose_cov"),
    ],
)
def test_the_slam_inputs_refuse_what_the_loops_would_misread(change, key):
    """Sizes and values the Python loop would trip on late (or the kernel read out of bounds) are clear errors,
    when the record is made."""
    from pgr.library.errors import ParameterError

    with pytest.raises(ParameterError, match=key):
        _inputs(**change)


@pytest.mark.parametrize("bad", [0, 2.5, True])
def test_the_filter_loop_refuses_a_bad_cov_every(bad):
    from pgr.library.errors import ParameterError

    with pytest.raises(ParameterError, match="cov_every"):
        filter_loop(EKFSlam((0.0, 0.0, 0.0), np.diag([1e-4] * 3)), _inputs(), cov_every=bad)


def test_a_cov_every_beyond_the_run_records_only_the_start():
    ekf = EKFSlam((0.0, 0.0, 0.0), np.diag([1e-4] * 3))
    out = filter_loop(ekf, _inputs(), cov_every=2**70)
    assert out.cov_t.shape == (1,) and out.pose_covs.shape == (1, 3, 3) and ekf.kernel_use["odometry"] == "C"


@pytest.mark.slow
@pytest.mark.parametrize("first", ["batch", "filter"])
def test_the_batch_kernel_and_the_filters_load_side_by_side(first, tmp_path):
    """Both libraries are loaded through /proc/self/fd/N: the second must not get the first's (the dynamic
    loader knows a library by that name), in a fresh process and either order."""
    import os
    import subprocess
    import sys

    from pgr.library.simulation.kernel import kernel_available

    if not kernel_available()[0]:
        pytest.skip("no batch kernel here")
    code = (
        "from pgr.library.simulation.kernel import kernel_available, load_kernel\n"
        "from pgr.library.estimation import kernel as K\n"
        f"order = {['batch', 'filter'] if first == 'batch' else ['filter', 'batch']!r}\n"
        "for o in order:\n"
        "    print(o, (kernel_available() if o == 'batch' else K.available())[0])\n"
        "import numpy as np\n"
        "print(load_kernel().pgr_kernel_lanes() > 0, K.point_readings((0, 0, 0), np.ones((1, 2)), [0]) is not None)\n"
    )
    env = {**os.environ, "PGR_CACHE_DIR": str(tmp_path)}
    for _ in range(2):  # built in this process, then loaded from the cache
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0 and r.stderr == "", r.stderr
        assert r.stdout.split() == [
            *(w for o in (first, "filter" if first == "batch" else "batch") for w in (o, "True")),
            "True",
            "True",
        ]
