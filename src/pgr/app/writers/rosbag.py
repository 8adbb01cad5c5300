"""ROS 2 bags (MCAP storage) of pgr runs, written and read with the ``rosbags`` library (the ``ros``
extra: ``pip install 'pgr-regulator[ros]'``).

``export_run(RUN_DIR, BAG_DIR)`` turns the output folder of ``pgr run``, ``pgr mission`` or
``pgr slam`` into a bag that Foxglove opens and ``ros2 bag play --clock`` replays as recorded, with
standard messages and the frames of REP 105 (``map -> odom -> base_link -> laser``):

========================  ==========================================  ==========================================
topic                     type                                        content
========================  ==========================================  ==========================================
``/odom``                 nav_msgs/msg/Odometry                       odometry in ``odom`` (child ``base_link``):
                                                                      the dead reckoning of the measured
                                                                      odometry (speed, turn rate; the twist),
                                                                      the simulated pose in runs without a
                                                                      filter, the dataset's dead reckoning in
                                                                      ``pgr slam`` folders
``/odometry/filtered``    nav_msgs/msg/Odometry                       the filter's estimate in ``map`` (child
                                                                      ``base_link``) with its pose covariance
                                                                      (runs with an estimate, ``pgr slam``)
``/ground_truth``         nav_msgs/msg/Odometry                       the simulated true pose in ``map``, child
                                                                      ``base_link_ground_truth``
``/dead_reckoning``       nav_msgs/msg/Odometry                       ``pgr slam``: the dead reckoning drawn in
                                                                      ``map``, child ``base_link_dead_reckoning``
``/tf``                   tf2_msgs/msg/TFMessage                      ``map -> odom`` (the filter's correction:
                                                                      estimate x dead reckoning^-1; identity
                                                                      without a filter), ``odom -> base_link``,
                                                                      ``map -> base_link_ground_truth``
``/tf_static``            tf2_msgs/msg/TFMessage                      ``base_link -> laser`` (the laser mount),
                                                                      offered transient-local (latched)
``/scan``                 sensor_msgs/msg/LaserScan                   every recorded scan (``scans.npz``)
``/cmd_vel``              geometry_msgs/msg/TwistStamped              (u1, turn rate) in ``base_link``, stamped
                                                                      as Nav2 publishes it
                                                                      (``enable_stamped_cmd_vel``)
``/cmd_vel_unstamped``    geometry_msgs/msg/Twist                     the same command unstamped, for older
                                                                      consumers
``/ackermann_cmd``        ackermann_msgs/msg/AckermannDriveStamped    speed u1 and steering angle u2: car runs
``/landmarks``            visualization_msgs/msg/MarkerArray          the map: at the first stamp and again
                                                                      whenever it changed (a DELETEALL, then a
                                                                      cylinder per landmark); latched
========================  ==========================================  ==========================================

Every topic offers an explicit QoS profile in the bag (the ``offered_qos_profiles`` that ``ros2 bag
play`` reuses): reliable and volatile, except ``/tf_static`` and ``/landmarks``, which are
transient-local with depth 1, so that tf2 and RViz (which subscribe to ``/tf_static`` transient-local)
receive them. MCAP chunks are zstd-compressed.

Times: simulated runs keep their seconds from 0; ``pgr slam`` folders keep the dataset's own times
(``path.csv``'s ``t`` plus ``summary.json``'s ``time_origin_s``: MRCLAM's Unix times, Victoria
Park's seconds as in ``aa3_dr.mat``). The odometry of ``pgr slam`` folders holds the covariance of
the latest pose covariance the filter kept (``pose_cov.csv``, every 200 odometry records).

Bags are read back by :func:`pgr.library.datasets.rosbag.read_bag` (a dataset reader, with the message types
this module writes: :func:`pgr.library.datasets.rosbag.typestore`); ``pgr slam rosbag`` runs SLAM on one
(:func:`pgr.studies.dataset_runs.slam_from_bag`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pgr.library.datasets.rosbag import BagError, read_bag, typestore

__all__ = ["export_run", "read_bag", "BagError", "TOPICS", "LATCHED_TOPICS"]

#: every topic an export may write, with its message type
TOPICS = {
    "/odom": "nav_msgs/msg/Odometry",
    "/odometry/filtered": "nav_msgs/msg/Odometry",
    "/ground_truth": "nav_msgs/msg/Odometry",
    "/dead_reckoning": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/cmd_vel": "geometry_msgs/msg/TwistStamped",
    "/cmd_vel_unstamped": "geometry_msgs/msg/Twist",
    "/ackermann_cmd": "ackermann_msgs/msg/AckermannDriveStamped",
    "/landmarks": "visualization_msgs/msg/MarkerArray",
}
#: the topics offered transient-local (latched), depth 1
LATCHED_TOPICS = ("/tf_static", "/landmarks")
#: the child frames of the poses that are not the robot's own
GROUND_TRUTH_FRAME = "base_link_ground_truth"
DEAD_RECKONING_FRAME = "base_link_dead_reckoning"
#: the rosbag2 metadata version written (Iron/Jazzy read it; QoS as integers, as Humble writes them)
BAG_VERSION = 8


def _qos(latched: bool):
    """The QoS profile a topic is offered with: reliable, keep-last; transient-local with depth 1
    (what a latched publisher such as tf2's static broadcaster offers) or volatile with depth 10."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    infinite = QosTime(9223372036, 854775807)  # RMW_DURATION_INFINITE, as ros2 bag record writes it
    return Qos(
        QosHistory.KEEP_LAST,
        1 if latched else 10,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        infinite,
        infinite,
        QosLiveliness.AUTOMATIC,
        infinite,
        False,
    )


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _stamp(ts, t_ns: int):
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def _header(ts, t_ns: int, frame: str):
    return ts.types["std_msgs/msg/Header"](stamp=_stamp(ts, t_ns), frame_id=frame)


def _quat(ts, yaw: float):
    return ts.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def pose_covariance_6x6(cov3) -> np.ndarray:
    """The 36 entries (row-major; x, y, z, roll, pitch, yaw) of a planar pose covariance (x, y, theta)."""
    C = np.asarray(cov3, dtype=float).reshape(3, 3)
    out = np.zeros((6, 6))
    idx = (0, 1, 5)
    out[np.ix_(idx, idx)] = C
    return out.reshape(36)


def _twist(ts, v: float, w: float):
    T = ts.types
    return T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=float(v), y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(w)),
    )


def _odom(ts, t_ns, pose, v=0.0, w=0.0, cov3=None, frame="odom", child="base_link"):
    T = ts.types
    x, y, yaw = (float(p) for p in pose)
    msg_pose = T["geometry_msgs/msg/PoseWithCovariance"](
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=_quat(ts, yaw)
        ),
        covariance=np.zeros(36) if cov3 is None else pose_covariance_6x6(cov3),
    )
    twist = T["geometry_msgs/msg/TwistWithCovariance"](twist=_twist(ts, v, w), covariance=np.zeros(36))
    return T["nav_msgs/msg/Odometry"](header=_header(ts, t_ns, frame), child_frame_id=child, pose=msg_pose, twist=twist)


def _transform(ts, t_ns, pose, parent, child):
    T = ts.types
    x, y, yaw = (float(p) for p in pose)
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, t_ns, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0), rotation=_quat(ts, yaw)
        ),
    )


def _tf(ts, transforms):
    return ts.types["tf2_msgs/msg/TFMessage"](transforms=list(transforms))


def map_to_odom(estimate, odometry) -> np.ndarray:
    """The ``map -> odom`` transforms (x, y, yaw) that put the odometry poses (in ``odom``) onto the
    estimate (in ``map``): estimate x odometry^-1, row by row."""
    e = np.asarray(estimate, dtype=float).reshape(-1, 3)
    o = np.asarray(odometry, dtype=float).reshape(-1, 3)
    yaw = e[:, 2] - o[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    tx = e[:, 0] - (c * o[:, 0] - s * o[:, 1])
    ty = e[:, 1] - (s * o[:, 0] + c * o[:, 1])
    return np.column_stack([tx, ty, np.arctan2(np.sin(yaw), np.cos(yaw))])


def dead_reckoning(t, v, w, start) -> np.ndarray:
    """The poses of the measured odometry integrated from ``start`` (the exact arc of each interval:
    ``v[i]``, ``w[i]`` held from ``t[i]`` to ``t[i + 1]``)."""
    from pgr.library.models import arc_step

    t = np.asarray(t, dtype=float)
    out = np.empty((t.size, 3))
    x, y, th = (float(p) for p in start)
    for i in range(t.size):
        out[i] = x, y, th
        if i + 1 < t.size:
            x, y, th = arc_step(x, y, th, float(v[i]), float(w[i]), float(t[i + 1] - t[i]))
    return out


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path) as f:
        head = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(head):
        raise BagError(f"{path}: {data.shape[1]} columns but {len(head)} names in the header")
    return {h: data[:, i] for i, h in enumerate(head)}


def _read_summary(run: Path) -> dict:
    if not (run / "summary.json").is_file():
        raise BagError(f"{run}: not a pgr output folder (no summary.json)")
    try:
        return json.loads((run / "summary.json").read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BagError(f"{run / 'summary.json'}: not valid JSON ({exc})") from None


def _estimate_covs(c: dict, mount) -> np.ndarray:
    """(K, 3, 3): the filter's covariance of the rear-axle pose (the EKF's is of the sensor pose)."""
    from pgr.library.estimation.laser import vehicle_pose_cov

    n = c["t"].size
    zero = np.zeros(n)
    P = np.empty((n, 3, 3))
    P[:, 0, 0], P[:, 1, 1], P[:, 2, 2] = c["std_x"] ** 2, c["std_y"] ** 2, c["std_theta"] ** 2
    P[:, 0, 1] = P[:, 1, 0] = c.get("cov_xy", zero)
    P[:, 0, 2] = P[:, 2, 0] = c.get("cov_xtheta", zero)
    P[:, 1, 2] = P[:, 2, 1] = c.get("cov_ytheta", zero)
    return np.array([vehicle_pose_cov(P[i], float(c["est_theta"][i]), mount) for i in range(n)])


def _put_trajectory(put, ts, c: dict, is_car: bool, L: float, mount) -> np.ndarray:
    """/odom, /odometry/filtered and /ground_truth (runs with an estimate), /tf, /cmd_vel,
    /cmd_vel_unstamped, /ackermann_cmd of ``trajectory.csv``; returns the stamps (ns)."""
    T = ts.types
    t = c["t"]
    stamps = np.array([_ns(v) for v in t], dtype=np.int64)
    u1 = c["u1"] if "u1" in c else np.zeros(t.size)
    u2 = c["u2"] if "u2" in c else np.zeros(t.size)
    wz = u1 * np.tan(u2) / L if is_car else u2
    # the odometry the robot measured where the run recorded it, else the command
    ov = c["odo_v"] if "odo_v" in c else u1
    ow = c["odo_w"] if "odo_w" in c else wz
    truth = np.column_stack([c["x"], c["y"], c["theta"]])
    has_est = "est_x" in c
    if has_est:
        est = np.column_stack([c["est_x"], c["est_y"], c["est_theta"]])
        odo = dead_reckoning(t, ov, ow, est[0])  # odom coincides with map at the start
        m2o = map_to_odom(est, odo)
        covs = _estimate_covs(c, mount)
    else:
        odo, m2o = truth, np.zeros((t.size, 3))
    for i in range(t.size):
        k = int(stamps[i])
        put("/odom", k, _odom(ts, k, odo[i], ov[i], ow[i]))
        transforms = [_transform(ts, k, m2o[i], "map", "odom"), _transform(ts, k, odo[i], "odom", "base_link")]
        if has_est:
            put("/odometry/filtered", k, _odom(ts, k, est[i], ov[i], ow[i], covs[i], frame="map"))
            put("/ground_truth", k, _odom(ts, k, truth[i], u1[i], wz[i], frame="map", child=GROUND_TRUTH_FRAME))
            transforms.append(_transform(ts, k, truth[i], "map", GROUND_TRUTH_FRAME))
        put("/tf", k, _tf(ts, transforms))
        twist = _twist(ts, u1[i], wz[i])
        put("/cmd_vel", k, T["geometry_msgs/msg/TwistStamped"](header=_header(ts, k, "base_link"), twist=twist))
        put("/cmd_vel_unstamped", k, twist)
        if is_car:
            drive = T["ackermann_msgs/msg/AckermannDrive"](
                steering_angle=float(u2[i]), steering_angle_velocity=0.0, speed=float(u1[i]), acceleration=0.0, jerk=0.0
            )
            put(
                "/ackermann_cmd",
                k,
                T["ackermann_msgs/msg/AckermannDriveStamped"](header=_header(ts, k, "base_link"), drive=drive),
            )
    return stamps


def _held_covs(run: Path, t: np.ndarray) -> np.ndarray | None:
    """The filter's pose covariance at each time ``t`` of ``path.csv``: the latest one ``pose_cov.csv``
    kept at or before it (None without the file)."""
    if not (run / "pose_cov.csv").is_file():
        return None
    pc = _read_csv(run / "pose_cov.csv")
    if pc["t"].size == 0:
        return None
    P = np.empty((pc["t"].size, 3, 3))
    for (a, b), name in zip(
        ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), ("xx", "xy", "xphi", "yy", "yphi", "phiphi"), strict=True
    ):
        P[:, a, b] = P[:, b, a] = pc[name]
    j = np.clip(np.searchsorted(pc["t"], t, side="right") - 1, 0, pc["t"].size - 1)
    return P[j]


def _put_slam_path(put, ts, c: dict, origin_ns: int, covs) -> np.ndarray:
    """/odometry/filtered, /odom, /dead_reckoning and /tf of a ``pgr slam`` folder's ``path.csv``;
    returns the stamps (ns): the dataset's own times."""
    t = c["t"]
    stamps = np.array([origin_ns + _ns(v) for v in t], dtype=np.int64)
    est = np.column_stack([c["x"], c["y"], c["phi"]])
    dr = np.column_stack([c["dr_x"], c["dr_y"], c["dr_phi"]])
    m2o = map_to_odom(est, dr)
    for i in range(t.size):
        k = int(stamps[i])
        put("/odometry/filtered", k, _odom(ts, k, est[i], cov3=None if covs is None else covs[i], frame="map"))
        put("/odom", k, _odom(ts, k, dr[i]))
        put("/dead_reckoning", k, _odom(ts, k, dr[i], frame="map", child=DEAD_RECKONING_FRAME))
        put(
            "/tf", k, _tf(ts, [_transform(ts, k, m2o[i], "map", "odom"), _transform(ts, k, dr[i], "odom", "base_link")])
        )
    return stamps


def _put_scans(put, ts, z: dict) -> None:
    """/scan (sensor_msgs/LaserScan) of ``scans.npz``."""
    T = ts.types
    for k in range(z["t"].size):
        stamp = _ns(z["t"][k])
        msg = T["sensor_msgs/msg/LaserScan"](
            header=_header(ts, stamp, "laser"),
            angle_min=float(z["angle_min"]),
            angle_max=float(z["angle_max"]),
            angle_increment=float(z["angle_increment"]),
            time_increment=0.0,
            scan_time=float(z["scan_time"]),
            range_min=float(z["range_min"]),
            range_max=float(z["range_max"]),
            ranges=z["ranges"][k].astype(np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )
        put("/scan", stamp, msg)


def _marker(ts, t_ns: int, j: int, mx: float, my: float, diameter: float, action: int = 0):
    """A visualization_msgs/Marker cylinder for landmark ``j`` (``action=3``: DELETEALL)."""
    T = ts.types
    return T["visualization_msgs/msg/Marker"](
        header=_header(ts, t_ns, "map"),
        ns="pgr_map",
        id=j,
        type=3,
        action=action,
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=mx, y=my, z=0.2), orientation=_quat(ts, 0.0)
        ),
        scale=T["geometry_msgs/msg/Vector3"](x=diameter, y=diameter, z=0.4),
        color=T["std_msgs/msg/ColorRGBA"](r=0.3, g=0.7, b=0.3, a=1.0),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=T["sensor_msgs/msg/CompressedImage"](
            header=_header(ts, t_ns, ""), format="", data=np.zeros(0, dtype=np.uint8)
        ),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
        mesh_use_embedded_materials=False,
    )


def _put_landmarks(put, ts, maps: list[tuple[int, np.ndarray]], diameter: float) -> None:
    """/landmarks: one MarkerArray per map (a DELETEALL, then a cylinder per landmark)."""
    MarkerArray = ts.types["visualization_msgs/msg/MarkerArray"]
    for k, lm in maps:
        markers = [_marker(ts, k, 0, 0.0, 0.0, diameter, action=3)]
        markers += [_marker(ts, k, j, float(mx), float(my), diameter) for j, (mx, my) in enumerate(lm[:, :2])]
        put("/landmarks", k, MarkerArray(markers=markers))


def _map_history(z: dict | None, first_ns: int) -> list[tuple[int, np.ndarray]] | None:
    """The maps of ``scans.npz`` (``map_t``, ``map_count``, ``map_xy``), the first at ``first_ns``."""
    if z is None or "map_t" not in z or z["map_t"].size == 0:
        return None
    ends = np.cumsum(z["map_count"])
    xy = z["map_xy"].reshape(-1, 2)
    return [(max(first_ns, _ns(t)), xy[e - n : e]) for t, n, e in zip(z["map_t"], z["map_count"], ends, strict=True)]


def export_run(run_dir, bag_dir) -> dict:
    """Write the run in ``run_dir`` as a ROS 2 bag (MCAP, zstd chunks) in ``bag_dir``; returns the
    message counts."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    run = Path(run_dir)
    summary = _read_summary(run)
    bag = Path(bag_dir)
    if bag.exists():
        raise BagError(f"{bag}: exists; rosbag2 writes a new folder (remove it or choose another)")
    has_traj, has_path = (run / "trajectory.csv").is_file(), (run / "path.csv").is_file()
    if not (has_traj or has_path):
        raise BagError(f"{run}: neither trajectory.csv nor path.csv: nothing to export")
    ts = typestore()
    counts: dict[str, int] = {}
    robot = summary.get("robot") or {}
    is_car = robot.get("model", "car" if "mission" in summary else "") == "car"
    L = float(robot.get("wheelbase") or 0.256)
    est = summary.get("estimation") or {}
    mount = tuple(est["laser"].get("mount", (0.0, 0.0, 0.0))) if "laser" in est else (0.0, 0.0, 0.0)
    scans = None
    if (run / "scans.npz").is_file():
        with np.load(run / "scans.npz") as zf:  # read each array once (npz members decompress on access)
            scans = {k: zf[k] for k in zf.files}
        if "mount" in scans:
            mount = tuple(float(v) for v in scans["mount"])
    w = Writer(bag, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)  # zstd-compressed MCAP chunks
    with w:
        conns: dict[str, object] = {}

        def put(topic: str, t_ns: int, msg) -> None:
            msgtype = TOPICS[topic]
            if topic not in conns:
                conns[topic] = w.add_connection(
                    topic, msgtype, typestore=ts, offered_qos_profiles=[_qos(topic in LATCHED_TOPICS)]
                )
            w.write(conns[topic], int(t_ns), ts.serialize_cdr(msg, msgtype))
            counts[topic] = counts.get(topic, 0) + 1

        if has_traj:
            c = _read_csv(run / "trajectory.csv")
            stamps = _put_trajectory(put, ts, c, is_car, L, mount)
            diameter = 0.115
        else:  # pgr slam: the dataset's own times
            c = _read_csv(run / "path.csv")
            origin = _ns(summary.get("time_origin_s") or 0.0)
            stamps = _put_slam_path(put, ts, c, origin, _held_covs(run, c["t"]))
            diameter = 0.3
        first = int(stamps[0]) if stamps.size else 0
        put("/tf_static", first, _tf(ts, [_transform(ts, first, mount, "base_link", "laser")]))
        if scans is not None and "ranges" in scans:
            _put_scans(put, ts, scans)
        maps = _map_history(scans, first)
        if maps is None:  # no history: the final map, from the start
            lm = _landmarks(run, summary)
            maps = [(first, np.asarray(lm, dtype=float).reshape(-1, 2))] if lm else []
        _put_landmarks(put, ts, maps, diameter)
    return counts


def _landmarks(run: Path, summary: dict):
    if (run / "map.csv").is_file():
        import csv

        with open(run / "map.csv", encoding="utf-8", newline="") as fh:
            rows = [r for r in csv.reader(fh)][1:]
        try:
            return [(float(r[1]), float(r[2])) for r in rows if r]
        except (ValueError, IndexError):
            raise BagError(f"{run / 'map.csv'}: not a map written by pgr (label, x, y, ...)") from None
    est = summary.get("estimation") or {}
    if "map" in est:
        return [(float(m[0]), float(m[1])) for m in est["map"]]
    return None
