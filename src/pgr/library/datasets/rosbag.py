"""ROS 2 bags read as a SLAM dataset: the odometry, the laser scans, the laser's mount and a reference path.

A bag holds ``nav_msgs/Odometry`` (``/odom``: the pose in ``odom`` and the twist, the measured speed and turn
rate), ``sensor_msgs/LaserScan`` (``/scan``), the ``base_link -> laser`` transform on ``/tf_static`` and,
optionally, a ground truth (``/ground_truth``, ``nav_msgs/Odometry`` in ``map``). :func:`load_rosbag` reads it
into a :class:`RosBag` (the ``pgr export`` bags of :mod:`pgr.app.writers.rosbag` are such bags):

* the odometry: its times, controls ``(v, omega)`` (the twist) and positions, and its first pose;
* the laser (:class:`pgr.library.estimation.laser.LaserParams`) from the first scan (the beam count from its
  ranges: the float32 angle fields round) with the mount of ``/tf_static`` (zero without one), and the ranges
  of every scan with the first one's beam count (the others are skipped and counted, ``skipped``);
* the reference the path is compared with: the laser point of the ground truth's poses (the filter tracks the
  laser), else the odometry's positions (``reference_topic`` says which).

Bags are read with the ``rosbags`` library (the ``ros`` extra, ``pip install 'pgr-regulator[ros]'``),
imported only when a bag is read. Every failure a user can cause (no such folder, not a bag, a topic missing,
scans that are not planar laser scans) is a :class:`BagError` naming the bag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pgr.library.datasets.loaders import DatasetError
from pgr.library.errors import require_extra
from pgr.library.estimation.laser import LaserParams

__all__ = ["BagError", "RosBag", "load_rosbag", "read_bag", "typestore", "yaw_of"]

_ACKERMANN = """
float32 steering_angle
float32 steering_angle_velocity
float32 speed
float32 acceleration
float32 jerk
"""
_ACKERMANN_STAMPED = """
std_msgs/Header header
ackermann_msgs/AckermannDrive drive
"""


class BagError(DatasetError):
    """A bag is missing, unreadable or does not hold what is asked of it."""


def typestore():
    """The message types of the bags pgr reads and writes: ROS 2 Humble's, with ``ackermann_msgs``."""
    require_extra("rosbags", "ros", "reading or writing a ROS 2 bag")
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    types.update(get_types_from_msg(_ACKERMANN, "ackermann_msgs/msg/AckermannDrive"))
    types.update(get_types_from_msg(_ACKERMANN_STAMPED, "ackermann_msgs/msg/AckermannDriveStamped"))
    ts.register(types)
    return ts


def read_bag(bag_dir) -> dict[str, list]:
    """All messages of a bag: topic -> list of (time s, message)."""
    p = Path(bag_dir)
    if not p.exists():
        raise BagError(f"{p}: no such bag")
    ts = typestore()
    from rosbags.rosbag2 import Reader

    out: dict[str, list] = {}
    try:
        with Reader(p) as r:
            for conn, stamp, raw in r.messages():
                try:
                    msg = ts.deserialize_cdr(raw, conn.msgtype)
                except KeyError:
                    continue  # a message type this typestore does not know
                out.setdefault(conn.topic, []).append((stamp * 1e-9, msg))
    except BagError:
        raise
    except Exception as exc:  # rosbags raises its own errors for foreign folders and broken files
        raise BagError(f"{p}: not a readable ROS 2 bag ({type(exc).__name__}: {exc})") from None
    return out


def yaw_of(q) -> float:
    """The yaw of a planar orientation quaternion (``geometry_msgs/Quaternion``)."""
    return 2.0 * math.atan2(q.z, q.w)


@dataclass
class RosBag:
    """A bag as a SLAM dataset (see the module docstring): the odometry (``odometry_time`` (K,), ``controls``
    (K, 2) v and omega, ``odometry_xy`` (K, 2) and the first pose ``start_pose``, base_link in odom), the
    ``laser`` with its mount, the scans kept (``scan_time`` (S,), ``ranges``: S arrays of the laser's beam
    count) of ``scans_total``, and the reference (``reference_time``, ``reference`` (G, 2), from
    ``reference_topic``)."""

    odometry_time: np.ndarray
    controls: np.ndarray
    odometry_xy: np.ndarray
    start_pose: tuple[float, float, float]
    laser: LaserParams
    scan_time: np.ndarray
    ranges: list[np.ndarray]
    scans_total: int
    reference_time: np.ndarray
    reference: np.ndarray
    reference_topic: str
    skipped: dict[str, int] = field(default_factory=dict)
    source: str = ""


def _laser_mount(msgs) -> tuple[float, float, float]:
    """The base_link -> laser transform of /tf_static (zero without one)."""
    mount = (0.0, 0.0, 0.0)
    for _, tfm in msgs.get("/tf_static", []):
        for tr in tfm.transforms:
            if tr.child_frame_id == "laser":
                mount = (tr.transform.translation.x, tr.transform.translation.y, yaw_of(tr.transform.rotation))
    return mount


def _laser(bag_dir, scan_topic: str, first, mount) -> LaserParams:
    """The laser of the bag's first scan (the beam count from the ranges: the float32 angle fields round)."""
    n_first = len(first.ranges)
    if n_first < 2 or not first.angle_increment > 0:
        raise BagError(
            f"{bag_dir}: {scan_topic} holds scans of {n_first} beams with angle_increment "
            f"{first.angle_increment}: not a planar laser scan"
        )
    return LaserParams(
        fov=float(first.angle_increment) * (n_first - 1) * (1.0 + 1e-9),
        step=float(first.angle_increment),
        range_min=float(first.range_min),
        range_max=float(first.range_max),
        scan_period=max(first.scan_time, 1e-3),
        mount=mount,
    )


def _reference(msgs, truth_topic: str, odo_t, odo_xy, mount) -> tuple[np.ndarray, np.ndarray, str]:
    """(times, positions, topic) the path is compared with: the truth's laser point, else the odometry."""
    if truth_topic not in msgs:
        return odo_t, odo_xy, ""
    gt = msgs[truth_topic]
    rt = np.array([t for t, _ in gt])
    ref = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in gt])
    # the filter tracks the laser; compare the laser point of the truth
    yaw = np.array([yaw_of(m.pose.pose.orientation) for _, m in gt])
    c, s = np.cos(yaw), np.sin(yaw)
    return rt, ref + np.column_stack([c * mount[0] - s * mount[1], s * mount[0] + c * mount[1]]), truth_topic


def load_rosbag(
    bag_dir, scan_topic: str = "/scan", odom_topic: str = "/odom", truth_topic: str = "/ground_truth"
) -> RosBag:
    """Read a bag of ``sensor_msgs/LaserScan`` on ``scan_topic`` and ``nav_msgs/Odometry`` on ``odom_topic``
    (and, if there, a ground truth on ``truth_topic``) as a :class:`RosBag`."""
    msgs = read_bag(bag_dir)
    for topic in (scan_topic, odom_topic):
        if topic not in msgs:
            raise BagError(f"{bag_dir}: no messages on {topic} (topics: {', '.join(sorted(msgs)) or 'none'})")
    odo = msgs[odom_topic]
    odo_t = np.array([t for t, _ in odo])
    controls = np.array([[m.twist.twist.linear.x, m.twist.twist.angular.z] for _, m in odo])
    odo_xy = np.column_stack([[m.pose.pose.position.x for _, m in odo], [m.pose.pose.position.y for _, m in odo]])
    m0 = odo[0][1].pose.pose
    mount = _laser_mount(msgs)
    lp = _laser(bag_dir, scan_topic, msgs[scan_topic][0][1], mount)
    scan_t, ranges = [], []
    for t, m in msgs[scan_topic]:
        r = np.asarray(m.ranges, dtype=float)
        if r.size == lp.n_beams:
            scan_t.append(t)
            ranges.append(r)
    bad = len(msgs[scan_topic]) - len(ranges)
    if not ranges:
        raise BagError(f"{bag_dir}: none of the {bad} scans on {scan_topic} has {lp.n_beams} beams like the first")
    rt, ref, topic = _reference(msgs, truth_topic, odo_t, odo_xy, mount)
    return RosBag(
        odometry_time=odo_t,
        controls=controls,
        odometry_xy=odo_xy,
        start_pose=(m0.position.x, m0.position.y, yaw_of(m0.orientation)),
        laser=lp,
        scan_time=np.asarray(scan_t, dtype=float),
        ranges=ranges,
        scans_total=len(msgs[scan_topic]),
        reference_time=rt,
        reference=ref,
        reference_topic=topic or odom_topic,
        skipped={"scans_bad": bad},
        source=str(bag_dir),
    )
