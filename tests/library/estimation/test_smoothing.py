"""The iSAM2 back end (pgr.library.estimation.smoothing) against an independent least-squares solution, its
robust and gated readings, localisation on a given map, unknown association, and the CLI contract."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace

import numpy as np
import pytest

from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.motion import unicycle_motion
from pgr.library.estimation.result import Estimate
from pgr.library.geometry.pose import wrap

gtsam = pytest.importorskip("gtsam")

from pgr.library.estimation.smoothing import SmootherConfig, SmoothingUnavailable, require_gtsam, smoother_loop  # noqa: E402
from support import ROOT  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
MR = DATA / "mrclam" / "MRCLAM_Dataset6"


def _true_path(n: int, dt: float, v: float, w: float, x0):
    """Poses of a unicycle under constant (v, w), n records dt apart (the exact arc)."""
    out = [np.asarray(x0, dtype=float)]
    for _ in range(n - 1):
        x, y, th = out[-1]
        if abs(w) < 1e-12:
            nxt = [x + v * dt * math.cos(th), y + v * dt * math.sin(th), th]
        else:
            nxt = [
                x + v / w * (math.sin(th + w * dt) - math.sin(th)),
                y - v / w * (math.cos(th + w * dt) - math.cos(th)),
                th + w * dt,
            ]
        out.append(np.array(nxt))
    return np.array(out)


def _observe(pose, lm):
    d = lm - pose[:2]
    return np.array([math.hypot(*d), float(wrap(math.atan2(d[1], d[0]) - pose[2]))])


def _problem(seed: int = 1, n: int = 41, every: int = 8):
    """A unicycle on an arc with noisy odometry and readings of four landmarks every ``every`` records."""
    rng = np.random.default_rng(seed)
    dt, v, w = 0.1, 1.0, 0.6
    x0 = np.array([0.0, 0.0, 0.1])
    truth = _true_path(n, dt, v, w, x0)
    odo_t = np.arange(n) * dt
    controls = np.column_stack([v + rng.normal(0, 0.05, n), w + rng.normal(0, 0.02, n)])
    lms = np.array([[2.0, 3.0], [4.0, -1.5], [1.0, -2.0], [3.5, 4.5]])
    scan_k = list(range(every, n - 1, every))
    scans, labels = [], []
    for k in scan_k:
        z = np.array([_observe(truth[k], m) for m in lms])
        z[:, 0] += rng.normal(0, 0.05, len(lms))
        z[:, 1] += rng.normal(0, 0.01, len(lms))
        scans.append(z)
        labels.append([10, 11, 12, 13])
    return x0, odo_t, controls, odo_t[scan_k], scans, labels, scan_k, lms, truth


M = np.diag([0.05**2, 0.02**2])  # per odometry step
Q = np.diag([1e-4, 1e-2, 1e-4])  # anisotropic pose noise per second
R = np.diag([0.05**2, 0.01**2])  # range, bearing: the order the smoother must swap for GTSAM
P0 = np.diag([1e-6, 1e-6, 1e-6])


def _inputs(x0, odo_t, controls, scan_t, scans, labels) -> SlamInputs:
    return SlamInputs(
        x0=x0,
        P0=P0,
        odo_t=odo_t,
        controls=controls,
        motion=unicycle_motion,
        M=M,
        Q_rate=Q,
        scan_t=scan_t,
        scans=scans,
        R_of=lambda z: R,
        labels=labels,
    )


def _least_squares(x0, odo_t, controls, scan_t, scans, labels):
    """The same problem solved independently: SciPy least squares on residuals written here.

    Nodes: the start, every scan, the last record. Between two nodes the odometry is integrated from
    the identity with the motion model and its covariance propagated (what a BetweenFactor holds);
    the residual is (R_i^T (p_j - p_i), th_j - th_i) - delta in node i's frame, whitened by that
    covariance. Range-bearing residuals are whitened by R. No robust kernel.
    """
    from scipy.optimize import least_squares

    node_k = [0] + [int(round(t / 0.1)) for t in scan_t] + [len(odo_t) - 1]
    deltas, covs = [], []
    for a, b in zip(node_k[:-1], node_k[1:], strict=True):
        d, C = np.zeros(3), np.zeros((3, 3))
        for k in range(a, b):
            dtk = odo_t[k + 1] - odo_t[k]
            d, G, V = unicycle_motion(d, controls[k, 0], controls[k, 1], dtk)
            C = G @ C @ G.T + V @ M @ V.T + Q * dtk
        deltas.append(d)
        covs.append(np.linalg.cholesky(np.linalg.inv(C)).T)  # W with W^T W = C^-1
    Wp = np.linalg.cholesky(np.linalg.inv(P0)).T
    Wz = np.linalg.cholesky(np.linalg.inv(R)).T
    names = sorted({lab for ls in labels for lab in ls})
    nn, nl = len(node_k), len(names)

    def res(theta):
        X = theta[: 3 * nn].reshape(nn, 3)
        L = theta[3 * nn :].reshape(nl, 2)
        out = [Wp @ np.array([X[0, 0] - x0[0], X[0, 1] - x0[1], wrap(X[0, 2] - x0[2])])]
        for i in range(nn - 1):
            c, s = math.cos(X[i, 2]), math.sin(X[i, 2])
            dx, dy = X[i + 1, :2] - X[i, :2]
            rel = np.array([c * dx + s * dy, -s * dx + c * dy, X[i + 1, 2] - X[i, 2]])
            e = rel - deltas[i]
            e[2] = wrap(e[2])
            out.append(covs[i] @ e)
        for si, (z, ls) in enumerate(zip(scans, labels, strict=True)):
            for zi, lab in zip(z, ls, strict=True):
                e = zi - _observe(X[si + 1], L[names.index(lab)])
                e[1] = wrap(e[1])
                out.append(Wz @ e)
        return np.concatenate(out)

    # start from dead reckoning and the first sightings
    X = [np.asarray(x0, dtype=float)]
    for d in deltas:
        c, s = math.cos(X[-1][2]), math.sin(X[-1][2])
        X.append(X[-1] + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]]))
    L = np.array(
        [
            X[1][:2]
            + scans[0][labels[0].index(lab), 0]
            * np.array(
                [
                    math.cos(X[1][2] + scans[0][labels[0].index(lab), 1]),
                    math.sin(X[1][2] + scans[0][labels[0].index(lab), 1]),
                ]
            )
            for lab in names
        ]
    )
    sol = least_squares(res, np.concatenate([np.ravel(X), np.ravel(L)]), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return sol.x[: 3 * nn].reshape(nn, 3), sol.x[3 * nn :].reshape(nl, 2), node_k, names


def test_isam2_matches_an_independent_least_squares_solution():
    x0, odo_t, controls, scan_t, scans, labels, scan_k, lms, truth = _problem()
    cfg = SmootherConfig(
        robust="none", relinearize_threshold=0.0, final_iterations=10, node_interval=1e3, odometry_floor=0.0
    )
    r = smoother_loop(_inputs(x0, odo_t, controls, scan_t, scans, labels), cfg)
    assert r.success and r.backend == "isam2" and r.outcome == "finished" and isinstance(r, Estimate)
    fig = r.plot()  # the plotter of its base class, Estimate
    assert "online estimate" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    X, L, node_k, names = _least_squares(x0, odo_t, controls, scan_t, scans, labels)
    assert r.labels == names and len(r.node_t) == len(node_k)
    # the landmarks and the poses at the nodes (records at scan times are nodes)
    assert np.max(np.abs(r.landmarks - L)) < 2e-4
    got = r.poses[node_k]
    assert np.max(np.abs(got[:, :2] - X[:, :2])) < 2e-4
    assert np.max(np.abs(wrap(got[:, 2] - X[:, 2]))) < 2e-4
    # and the problem is not trivial: the readings moved the path away from dead reckoning
    assert np.max(np.linalg.norm(r.dead_reckoning[node_k, :2] - X[:, :2], axis=1)) > 20 * 2e-4
    # the smoothed landmarks are close to the truth; the online estimate differs from the smoothed one
    assert np.max(np.linalg.norm(r.landmarks - lms, axis=1)) < 0.15
    assert np.max(np.abs(r.online[node_k[1:-1]] - r.poses[node_k[1:-1]])) > 1e-4


def test_final_batch_solves_the_graph_that_a_lazy_isam2_left_unconverged():
    """An iSAM2 that never relinearises (threshold 10) and gets no extra updates stops short of the
    least-squares solution; with ``final_batch`` the smoothed path and map are that solution (the same
    independent solution as above), and the covariances come from the batch solution's marginals."""
    x0, odo_t, controls, scan_t, scans, labels, scan_k, lms, truth = _problem()
    X, L, node_k, names = _least_squares(x0, odo_t, controls, scan_t, scans, labels)
    kw = dict(robust="none", relinearize_threshold=10.0, final_iterations=0, node_interval=1e3, odometry_floor=0.0)
    run = _inputs(x0, odo_t, controls, scan_t, scans, labels)
    lazy = smoother_loop(run, SmootherConfig(**kw))
    batch = smoother_loop(run, SmootherConfig(**kw, final_batch=True))
    assert np.max(np.abs(lazy.landmarks - L)) > 3e-4  # left unconverged (7e-4)
    assert np.max(np.abs(batch.landmarks - L)) < 5e-5  # 1.4e-5
    got = batch.poses[node_k]
    assert np.max(np.abs(got[:, :2] - X[:, :2])) < 1e-4 and np.max(np.abs(wrap(got[:, 2] - X[:, 2]))) < 1e-4
    np.testing.assert_array_equal(batch.online, lazy.online)  # the online estimate is iSAM2's, as it ran
    # the covariances are the batch solution's marginals: the same iSAM2 ran in both, so its own differ
    assert not np.allclose(batch.landmark_covs, lazy.landmark_covs, rtol=1e-6, atol=0.0)
    assert batch.counts["final_batch_iterations"] >= 1 and "final_batch_iterations" not in lazy.counts
    for C in list(batch.landmark_covs) + list(batch.pose_covs):
        assert np.all(np.isfinite(C)) and np.allclose(C, np.asarray(C).T) and np.all(np.linalg.eigvalsh(C) > 0)


def test_a_misread_is_gated_and_a_robust_kernel_bounds_an_ungated_one():
    x0, odo_t, controls, scan_t, scans, labels, scan_k, lms, truth = _problem(seed=2)
    bad = [z.copy() for z in scans]
    bad[2][1, 1] = wrap(bad[2][1, 1] + math.radians(150))  # a barcode misread: landmark 11, 150 deg off
    base = SmootherConfig(robust="none", final_iterations=5, node_interval=1e3)
    clean = smoother_loop(_inputs(x0, odo_t, controls, scan_t, scans, labels), base)
    gated = smoother_loop(_inputs(x0, odo_t, controls, scan_t, bad, labels), base)
    assert gated.counts["rejected"] == 1 and clean.counts["rejected"] == 0
    assert np.max(np.abs(gated.landmarks - clean.landmarks)) < 0.02
    plain = replace(base, gate=False)
    cauchy = replace(base, gate=False, robust="cauchy", robust_k=2.5)
    ls = smoother_loop(_inputs(x0, odo_t, controls, scan_t, bad, labels), plain)
    rb = smoother_loop(_inputs(x0, odo_t, controls, scan_t, bad, labels), cauchy)
    err_ls = np.max(np.linalg.norm(ls.landmarks - lms, axis=1))
    err_rb = np.max(np.linalg.norm(rb.landmarks - lms, axis=1))
    assert err_rb < 0.2 < err_ls


def test_localisation_holds_the_map_and_unknown_association_finds_each_landmark_once():
    x0, odo_t, controls, scan_t, scans, labels, scan_k, lms, truth = _problem(seed=3)
    known = {10 + j: lms[j] for j in range(len(lms))}
    cfg = SmootherConfig(final_iterations=5, node_interval=1e3)
    loc = smoother_loop(_inputs(x0, odo_t, controls, scan_t, scans, labels), cfg, known_map=known)
    assert loc.labels == [10, 11, 12, 13] and np.max(np.abs(loc.landmarks - lms)) < 1e-3
    assert np.max(np.linalg.norm(loc.poses[scan_k, :2] - truth[scan_k, :2], axis=1)) < 0.1
    assoc = AssociationConfig(confirm_count=2, confirm_window=5.0)
    for how in ("ekf", "marginals"):
        unk = smoother_loop(
            _inputs(x0, odo_t, controls, scan_t, scans, None), replace(cfg, unknown_association=how), assoc
        )
        assert unk.landmarks.shape == (4, 2), how
        d = np.linalg.norm(unk.landmarks[:, None, :] - lms[None, :, :], axis=2)
        assert np.all(d.min(axis=1) < 0.15) and len(set(d.argmin(axis=1))) == 4, how


def test_missing_gtsam_is_one_line(monkeypatch, tmp_path, capsys):
    from pgr.app.cli import main

    monkeypatch.setitem(sys.modules, "gtsam", None)  # import gtsam now raises ImportError
    with pytest.raises(SmoothingUnavailable, match="pip install"):
        require_gtsam()
    assert main(["slam", "mrclam", str(tmp_path), "--robot", "1", "--out", str(tmp_path / "o"), "--backend", "isam2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "GTSAM" in err[0]


def test_bad_settings_are_one_clear_error():
    from pgr.library.errors import ParameterError

    with pytest.raises(ParameterError, match="robust"):
        SmootherConfig(robust="tukey")
    with pytest.raises(ParameterError, match="node_interval"):
        SmootherConfig(node_interval=-1.0)


@pytest.mark.slow
@pytest.mark.skipif(not (MR / "Barcodes.dat").is_file(), reason="MRCLAM Dataset 6 not present")
def test_mrclam_slice_isam2_summary_has_the_ekf_fields(tmp_path):
    """The first 150 s of robot 3: both back ends, the same summary fields (plus ``backend``)."""
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.library.datasets.loaders import load_mrclam
    from pgr.studies.dataset_runs import run_mrclam

    d = load_mrclam(MR, 3)
    d = replace(
        d,
        odometry=d.odometry[d.odometry[:, 0] <= 150.0],
        measurements=d.measurements[d.measurements[:, 0] <= 150.0],
    )
    out = {}
    for backend in ("ekf", "isam2"):
        run = run_mrclam(d, "known", backend=backend)
        (tmp_path / backend).mkdir()
        out[backend] = write_slam_outputs(run, tmp_path / backend)
        assert json.loads((tmp_path / backend / "summary.json").read_text())["backend"] == backend
    assert set(out["ekf"]) <= set(out["isam2"])
    assert out["isam2"]["position_rmse_m"] < 0.25 and out["isam2"]["landmark_rmse_m"] < 0.3
    assert out["isam2"]["position_rmse_m"] < out["isam2"]["dead_reckoning_rmse_m"] / 3
    head = (tmp_path / "isam2" / "path.csv").read_text().splitlines()[0]
    assert head.startswith("t,x,y,phi,dr_x,dr_y,dr_phi")
