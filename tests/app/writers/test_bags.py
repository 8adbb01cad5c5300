"""ROS 2 bags that play as recorded: every export read back with an independent decoder.

``bagcheck`` reads the bags with ``mcap`` + ``mcap-ros2-support`` (not ``rosbags``, which wrote them),
the metadata with PyYAML and one message by hand, and compares with the run folders' CSV files.
The example mission's bag is checked the same way in ``test_mission.py``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("rosbags")
import bagcheck  # noqa: E402
from pgr.app.cli import main  # noqa: E402
from pgr.app.config.scenario import builtin_scenario_path  # noqa: E402


@pytest.fixture(scope="module")
def closed_loop_bag(tmp_path_factory):
    """Fig. 6.11's closed loop (EKF-SLAM in the loop, a car with a laser 0.2 m ahead), its first 25 s."""
    d = tmp_path_factory.mktemp("closed")
    text = builtin_scenario_path("fig6-11-closed-loop").read_text().replace("duration = 400.0", "duration = 25.0")
    assert "duration = 25.0" in text
    (d / "s.toml").write_text(text)
    assert main(["run", str(d / "s.toml"), "--out", str(d / "run"), "--no-figure"]) == 0
    assert main(["export", str(d / "run"), "--out", str(d / "bag")]) == 0
    return d / "run", d / "bag"


def test_closed_loop_bag_reads_back_independently(closed_loop_bag):
    run, bag = closed_loop_bag
    b = bagcheck.check_trajectory_bag(bag, run, is_car=True, estimate=True, scans=True)
    # the laser mount of the scenario on /tf_static
    tr = b["msgs"]["/tf_static"][0][1].transforms[0]
    assert (tr.header.frame_id, tr.child_frame_id, tr.transform.translation.x) == ("base_link", "laser", 0.2)
    assert b["msgs"]["/tf_static"][0][0] == 0


def test_covariance_of_the_rear_axle_from_the_sensor_pose(closed_loop_bag):
    """/odometry/filtered carries the EKF's 3x3 covariance moved from the laser (0.2 m ahead) to
    base_link: J P J^T with J = [[1, 0, s a], [0, 1, -c a], [0, 0, 1]], computed here from the CSV."""
    run, bag = closed_loop_bag
    c = bagcheck.read_csv(run / "trajectory.csv")
    b = bagcheck.read_bag(bag)
    a = 0.2
    for i in (10, len(c["t"]) // 2, len(c["t"]) - 1):
        P = np.array(
            [
                [c["std_x"][i] ** 2, c["cov_xy"][i], c["cov_xtheta"][i]],
                [c["cov_xy"][i], c["std_y"][i] ** 2, c["cov_ytheta"][i]],
                [c["cov_xtheta"][i], c["cov_ytheta"][i], c["std_theta"][i] ** 2],
            ]
        )
        th = c["est_theta"][i]
        J = np.array([[1, 0, math.sin(th) * a], [0, 1, -math.cos(th) * a], [0, 0, 1]])
        want = J @ P @ J.T
        cov = np.array(b["msgs"]["/odometry/filtered"][i][1].pose.covariance).reshape(6, 6)
        np.testing.assert_allclose(cov[np.ix_((0, 1, 5), (0, 1, 5))], want, rtol=1e-9, atol=1e-18)
        assert np.linalg.eigvalsh(want).min() > 0
        assert abs(cov[0, 1]) > 0  # the cross terms are there, not only the diagonal


@pytest.mark.slow
def test_plain_run_bag_reads_back_independently(tmp_path):
    assert main(["run", str(builtin_scenario_path("fig2-4")), "--out", str(tmp_path / "r"), "--no-figure"]) == 0
    assert main(["export", str(tmp_path / "r"), "--out", str(tmp_path / "b")]) == 0
    robot = json.loads((tmp_path / "r" / "summary.json").read_text())["robot"]
    bagcheck.check_trajectory_bag(
        tmp_path / "b", tmp_path / "r", is_car=robot["model"] == "car", estimate=False, scans=False
    )


def _slam_folder(out, origin: float):
    """A pgr slam output folder written by pgr's own writer from a SlamRun made here."""
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.studies.dataset_runs import SlamRun

    rng = np.random.default_rng(3)
    K = 401
    t = np.linspace(0.0, 40.0, K) + 21.94 * (origin == 0.0)  # Victoria Park-like times do not start at 0
    th = 0.05 * (t - t[0])
    poses = np.column_stack([np.cos(th) * 5, np.sin(th) * 5, th + math.pi / 2])
    dr = poses + np.column_stack([0.01 * (t - t[0]), -0.004 * (t - t[0]), 0.002 * (t - t[0])])
    dr[0] = poses[0]
    cov_t = t[::50]
    A = rng.standard_normal((cov_t.size, 3, 3)) * 0.05
    covs = A @ A.transpose(0, 2, 1) + np.eye(3) * 1e-4
    lms = np.array([[1.0, 2.0], [-3.0, 0.5], [4.0, 4.0]])
    run = SlamRun(
        dataset="mrclam-robot1-known",
        t=t,
        poses=poses,
        dead_reckoning=dr,
        landmarks=lms,
        landmark_covs=np.repeat(np.eye(2)[None] * 0.01, 3, axis=0),
        labels=[11, 12, 13],
        pose_covs=covs,
        cov_t=cov_t,
        reference_t=t,
        reference=poses[:, :2],
        metrics={"position_rmse_m": 0.1, "dead_reckoning_rmse_m": 0.3},
        counts={"predictions": K - 1},
        alignment={"method": "none"},
        seconds=1.0,
        time_origin=origin,
    )
    with output_folder(out) as o:
        write_slam_outputs(run, o)
    return run


@pytest.mark.parametrize("origin", [1248272272.841, 0.0], ids=["mrclam-unix-time", "victoria-park-own-time"])
def test_slam_folder_bag_keeps_the_dataset_times_and_covariances(tmp_path, origin):
    run = _slam_folder(tmp_path / "s", origin)
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["time_origin_s"] == origin
    assert main(["export", str(tmp_path / "s"), "--out", str(tmp_path / "b")]) == 0
    b = bagcheck.read_bag(tmp_path / "b")
    K = run.t.size
    counts = {"/odom": K, "/odometry/filtered": K, "/dead_reckoning": K, "/tf": K, "/tf_static": 1, "/landmarks": 1}
    bagcheck.check_container(b, counts)
    bagcheck.check_tf_tree(b)
    msgs = b["msgs"]
    # the dataset's own times (path.csv keeps 6 decimals): MRCLAM's Unix time, Victoria Park's seconds
    want = np.round((origin + np.round(run.t, 6)) * 1e9)
    got = np.array([t for t, _ in msgs["/odometry/filtered"]], dtype=float)
    np.testing.assert_allclose(got, want, rtol=0, atol=2e3)  # 2 us: float64 at 1.2e9 s
    assert got[0] / 1e9 == pytest.approx(origin + run.t[0], abs=1e-5)
    assert msgs["/tf_static"][0][0] == msgs["/odom"][0][0] == msgs["/landmarks"][0][0]
    tf = bagcheck.tf_poses(b)
    for i in range(0, K, 37):
        f = msgs["/odometry/filtered"][i][1]
        assert (f.header.frame_id, f.child_frame_id) == ("map", "base_link")
        p = bagcheck.compose(tf["odom"][i], tf["base_link"][i])  # map -> odom -> base_link = the estimate
        assert p[:2] == pytest.approx(tuple(run.poses[i, :2]), abs=2e-6)
        o = msgs["/odom"][i][1]
        assert (o.header.frame_id, o.child_frame_id) == ("odom", "base_link")
        assert o.pose.pose.position.x == pytest.approx(run.dead_reckoning[i, 0], abs=1e-6)
        d = msgs["/dead_reckoning"][i][1]
        assert (d.header.frame_id, d.child_frame_id) == ("map", "base_link_dead_reckoning")
        # the covariance of the latest pose covariance kept at or before this time
        j = int(np.searchsorted(run.cov_t, run.t[i], side="right") - 1)
        cov = np.array(f.pose.covariance).reshape(6, 6)
        np.testing.assert_allclose(cov[np.ix_((0, 1, 5), (0, 1, 5))], run.pose_covs[j], rtol=1e-6, atol=1e-12)
    (m,) = msgs["/landmarks"]
    xy = [(mk.pose.position.x, mk.pose.position.y) for mk in m[1].markers[1:]]
    assert m[1].markers[0].action == 3 and xy == [tuple(v) for v in run.landmarks]


def test_exported_bag_offline_slam_reads_the_new_frames(closed_loop_bag, tmp_path):
    """pgr slam rosbag on the export: /odom's twist (the measured odometry) and its first pose (odom
    starts on map) give the filter its input; /ground_truth is the reference."""
    _, bag = closed_loop_bag
    assert main(["slam", "rosbag", str(bag), "--out", str(tmp_path / "s"), "--no-figure"]) == 0
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert s["reference"] == "/ground_truth" and s["position_rmse_m"] < 0.2
    assert s["time_origin_s"] == 0.0


@pytest.mark.slow
def test_an_exported_bag_reads_as_a_slam_dataset(closed_loop_bag, tmp_path):
    """pgr.library.datasets.rosbag reads the export back as a dataset: the odometry, the laser 0.2 m ahead
    (/tf_static), every scan, the ground truth's laser point; SLAM on it is a SlamRun of the result family."""
    import matplotlib.pyplot as plt

    from pgr.library.datasets.rosbag import load_rosbag
    from pgr.studies.dataset_runs import SlamRun, slam_from_bag

    run, bag = closed_loop_bag
    c = bagcheck.read_csv(run / "trajectory.csv")
    b = load_rosbag(bag)
    assert b.odometry_time.size == len(c["t"]) and b.controls.shape == (len(c["t"]), 2)
    assert b.laser.mount == (0.2, 0.0, 0.0) and b.reference_topic == "/ground_truth"
    assert b.scans_total == len(b.ranges) == b.scan_time.size > 0 and b.skipped == {"scans_bad": 0}
    # the reference is the truth's laser point: 0.2 m ahead of the rear axle along the heading
    i = len(c["t"]) // 2
    j = int(np.argmin(np.abs(b.reference_time - c["t"][i])))
    want = (c["x"][i] + 0.2 * math.cos(c["theta"][i]), c["y"][i] + 0.2 * math.sin(c["theta"][i]))
    assert b.reference[j] == pytest.approx(want, abs=1e-6)
    r = slam_from_bag(bag)
    assert isinstance(r, SlamRun) and r.success and r.reference_label == "/ground_truth"
    assert r.message.startswith("rosbag (ekf): position RMS error") and "/ground_truth" in r.message
    d = json.loads(json.dumps(r.to_dict()))
    assert d["success"] is True and d["counts"]["scans"] == b.scans_total and "poses" not in d
    fig = r.plot()
    assert "/ground_truth" in fig.axes[1].get_ylabel()
    plt.close(fig)
    assert main(["slam", "rosbag", str(bag), "--out", str(tmp_path / "s")]) == 0
    assert (tmp_path / "s" / "slam.png").stat().st_size > 20_000


def test_a_slam_run_is_keyword_built_and_draws_itself(tmp_path):
    import matplotlib.pyplot as plt

    from pgr.studies.dataset_runs import SlamRun

    run = _slam_folder(tmp_path / "s", 0.0)
    assert run.success and run.outcome == "finished" and run.reference_label == "reference"
    with pytest.raises(TypeError):
        SlamRun("mrclam", run.t)
    fig = run.plot(reference_label="Vicon")
    assert fig.axes[1].get_ylabel() == "position error against Vicon (m)"
    plt.close(fig)
