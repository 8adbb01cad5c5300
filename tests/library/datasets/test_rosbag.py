"""ROS 2 bags read as a SLAM dataset (pgr.library.datasets.rosbag): what a bag that is not one gives."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rosbags")

from pgr.app.cli import main  # noqa: E402
from pgr.library.datasets.loaders import DatasetError  # noqa: E402
from pgr.library.datasets.rosbag import BagError, load_rosbag, read_bag  # noqa: E402


def _slam_folder(out) -> None:
    """A small pgr slam output folder, written by pgr's own writer."""
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.studies.dataset_runs import SlamRun

    t = np.linspace(0.0, 2.0, 21)
    poses = np.column_stack([t, 0.1 * t, np.zeros_like(t)])
    run = SlamRun(
        dataset="mrclam-robot1-known",
        t=t,
        poses=poses,
        dead_reckoning=poses,
        landmarks=np.array([[1.0, 1.0]]),
        landmark_covs=np.eye(2)[None] * 0.01,
        labels=[11],
        pose_covs=np.eye(3)[None] * 1e-4,
        cov_t=t[:1],
        reference_t=t,
        reference=poses[:, :2],
        metrics={"position_rmse_m": 0.0, "dead_reckoning_rmse_m": 0.0},
    )
    with output_folder(out) as o:
        write_slam_outputs(run, o)


def test_a_bag_that_is_not_a_slam_dataset_is_one_clear_error(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        load_rosbag(tmp_path / "nope")
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "metadata.yaml").write_text("not: a bag\n")
    with pytest.raises(BagError, match="not a readable ROS 2 bag"):
        read_bag(tmp_path / "folder")
    # a bag without scans: a pgr slam folder exported (odometry, tf and the map only)
    _slam_folder(tmp_path / "r")
    assert main(["export", str(tmp_path / "r"), "--out", str(tmp_path / "b")]) == 0
    with pytest.raises(BagError, match=r"no messages on /scan \(topics: .*/odom"):
        load_rosbag(tmp_path / "b")
    with pytest.raises(BagError, match="no messages on /wheels"):
        load_rosbag(tmp_path / "b", scan_topic="/odom", odom_topic="/wheels")
    assert issubclass(BagError, DatasetError)
