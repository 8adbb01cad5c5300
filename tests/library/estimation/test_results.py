"""A back end's result in the result family (pgr.library.estimation.result.Estimate): keyword-built, with
success, message, outcome, named arrays, to_dict() and a plot() drawn by the plotting layer."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.loop import BACKENDS, check_backend, estimate
from pgr.library.estimation.measurement import predict_measurement
from pgr.library.estimation.motion import StepModel, unicycle_step
from pgr.library.estimation.result import Estimate
from pgr.library.results import Result


def _circle_run(n: int = 200, dt: float = 0.05) -> SlamInputs:
    """A unicycle on a circle among six landmarks, a scan every 5 records with known labels."""
    rng = np.random.default_rng(4)
    lms = rng.uniform(-6, 6, (6, 2))
    x, poses = np.array([0.0, -3.0, 0.0]), []
    for _ in range(n):
        poses.append(x)
        x = np.array(unicycle_step(x, 1.0, 0.33, dt)[0])
    scan_k = list(range(2, n - 1, 5))
    scans = [predict_measurement(poses[k], lms, False)[0] + rng.normal(0, [0.02, 0.005], (6, 2)) for k in scan_k]
    return SlamInputs(
        x0=poses[0],
        P0=np.diag([1e-6] * 3),
        odo_t=np.arange(n) * dt,
        controls=np.tile([1.0, 0.33], (n, 1)),
        motion=StepModel("unicycle"),
        M=np.diag([0.05**2, 0.02**2]),
        Q_rate=np.zeros((3, 3)),
        scan_t=np.array(scan_k) * dt,
        scans=scans,
        R_of=np.diag([0.02**2, 0.005**2]),
        labels=[list(range(6))] * len(scans),
    )


def test_the_ekf_returns_a_result_of_the_family():
    inp = _circle_run()
    res = estimate("ekf", inp, AssociationConfig())
    assert isinstance(res, Estimate) and isinstance(res, Result)
    assert res.success and res.outcome == "finished" and res.backend == "ekf"
    assert res.message == f"ekf: 200 odometry records, {res.scans_used} scans with features, 6 landmarks"
    assert res.t is inp.odo_t and res.poses.shape == (200, 3) and res.labels == list(range(6))
    assert {"t", "poses", "dead_reckoning", "landmarks", "landmark_covs", "pose_covs", "cov_t"} <= set(res.arrays())
    d = res.to_dict()
    assert d["success"] is True and d["outcome"] == "finished" and "poses" not in d
    assert json.loads(json.dumps(d))["counts"]["predictions"] == res.counts["predictions"]
    assert len(res.to_dict(arrays=True)["poses"]) == 200
    with pytest.raises(TypeError):
        Estimate("ekf", inp.odo_t)  # keywords only


def test_a_non_finite_estimate_is_no_success():
    inp = _circle_run(20)
    res = estimate("ekf", inp)
    bad = Estimate(**{**{f: getattr(res, f) for f in ("backend", "t", "dead_reckoning", "cov_t", "pose_covs")},
                     "poses": np.full((20, 3), np.nan), "scans_used": 0, "landmarks": res.landmarks,
                     "landmark_covs": res.landmark_covs, "labels": res.labels})  # fmt: skip
    assert not bad.success and bad.outcome == "non-finite" and "not finite" in bad.message


def test_plot_draws_the_path_and_the_map():
    from matplotlib.figure import Figure

    fig = estimate("ekf", _circle_run()).plot()
    assert isinstance(fig, Figure) and "6 landmarks" in fig.axes[0].get_title()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_the_back_end_is_named_once():
    assert BACKENDS == ("ekf", "isam2") and check_backend("isam2") == "isam2"
    with pytest.raises(ParameterError, match='"ekf" / "isam2"'):
        estimate("ukf", _circle_run(20))
    with pytest.raises(ParameterError, match="signature"):
        estimate("isam2", _circle_run(20), signature=True)
