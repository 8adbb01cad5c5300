"""Input and output at the edge: run summaries, CSV and scans (:mod:`.outputs`), SLAM outputs
(:mod:`.slam_outputs`), ROS 2 bags in MCAP (:mod:`.rosbag`). The numerics never import this package."""
