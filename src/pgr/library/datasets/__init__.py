"""Readers of the real datasets (Victoria Park, MRCLAM), read as shipped: their folder is an argument,
never copied (:mod:`.loaders`).

ROS 2 bags of laser scans and odometry are read as a dataset too (:mod:`.rosbag`, the ``ros`` extra).
"""
