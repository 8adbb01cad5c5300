"""ROS 2 bags read as a SLAM dataset (pgr.library.datasets.rosbag): what a bag that is not one gives."""

from __future__ import annotations

import pytest

pytest.importorskip("rosbags")

from pgr.app.cli import main  # noqa: E402
from pgr.app.config.scenario import builtin_scenario_path  # noqa: E402
from pgr.library.datasets.loaders import DatasetError  # noqa: E402
from pgr.library.datasets.rosbag import BagError, load_rosbag, read_bag  # noqa: E402


def test_a_bag_that_is_not_a_slam_dataset_is_one_clear_error(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        load_rosbag(tmp_path / "nope")
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "metadata.yaml").write_text("not: a bag\n")
    with pytest.raises(BagError, match="not a readable ROS 2 bag"):
        read_bag(tmp_path / "folder")
    # a bag without scans: pgr run fig2-4 exported (odometry and tf only)
    assert main(["run", str(builtin_scenario_path("fig2-4")), "--out", str(tmp_path / "r"), "--no-figure"]) == 0
    assert main(["export", str(tmp_path / "r"), "--out", str(tmp_path / "b")]) == 0
    with pytest.raises(BagError, match=r"no messages on /scan \(topics: .*/odom"):
        load_rosbag(tmp_path / "b")
    with pytest.raises(BagError, match="no messages on /wheels"):
        load_rosbag(tmp_path / "b", scan_topic="/odom", odom_topic="/wheels")
    assert issubclass(BagError, DatasetError)
