"""ROS 2 bags (MCAP storage) of pgr runs, written and read with the ``rosbags`` library.

``export_run(RUN_DIR, BAG_DIR)`` turns the output folder of ``pgr run``, ``pgr mission`` or
``pgr slam`` into a bag that Foxglove opens and ``ros2 bag play`` replays, with standard messages:

==================  ====================================  ==================================================
topic               type                                  content
==================  ====================================  ==================================================
``/odom``           nav_msgs/msg/Odometry                 the pose the robot believes (the EKF estimate
                                                          where there is one, else the simulated pose),
                                                          twist = the measured odometry (speed, turn
                                                          rate) where recorded, else the command
``/ground_truth``   nav_msgs/msg/Odometry                 the simulated true pose (runs with an estimate)
``/dead_reckoning`` nav_msgs/msg/Odometry                 dead reckoning (``pgr slam`` runs)
``/tf``             tf2_msgs/msg/TFMessage                ``map`` -> ``base_link`` from ``/odom``
``/tf_static``      tf2_msgs/msg/TFMessage                ``base_link`` -> ``laser`` (the laser mount)
``/scan``           sensor_msgs/msg/LaserScan             every recorded scan (``scans.npz``)
``/cmd_vel``        geometry_msgs/msg/Twist               (u1, turn rate): every robot
``/ackermann_cmd``  ackermann_msgs/msg/AckermannDriveStamped  speed u1 and steering angle u2: car runs
``/landmarks``      visualization_msgs/msg/MarkerArray    the map (``pgr slam`` and estimator runs), once
==================  ====================================  ==================================================

Times are the run's seconds from 0. ``slam_from_bag`` goes the other way: it runs pgr's EKF-SLAM
(circle features from the scans, unicycle motion from the odometry twist, JCBB) offline on a bag
with ``sensor_msgs/LaserScan`` and ``nav_msgs/Odometry``.
"""

from __future__ import annotations

import json
import math
import time as _time
from pathlib import Path

import numpy as np

from ..errors import PgrError

__all__ = ["export_run", "read_bag", "slam_from_bag", "BagError"]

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


class BagError(PgrError):
    pass


def _typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    types.update(get_types_from_msg(_ACKERMANN, "ackermann_msgs/msg/AckermannDrive"))
    types.update(get_types_from_msg(_ACKERMANN_STAMPED, "ackermann_msgs/msg/AckermannDriveStamped"))
    ts.register(types)
    return ts


def _stamp(ts, t: float):
    Time = ts.types["builtin_interfaces/msg/Time"]
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def _header(ts, t: float, frame: str):
    return ts.types["std_msgs/msg/Header"](stamp=_stamp(ts, t), frame_id=frame)


def _quat(ts, yaw: float):
    return ts.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def _odom(ts, t, x, y, yaw, v=0.0, w=0.0, cov_xy=None, frame="map", child="base_link"):
    T = ts.types
    pose_cov = np.zeros(36)
    if cov_xy is not None:
        pose_cov[0], pose_cov[7], pose_cov[35] = cov_xy
    pose = T["geometry_msgs/msg/PoseWithCovariance"](
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=_quat(ts, yaw)
        ),
        covariance=pose_cov,
    )
    twist = T["geometry_msgs/msg/TwistWithCovariance"](
        twist=T["geometry_msgs/msg/Twist"](
            linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w),
        ),
        covariance=np.zeros(36),
    )
    return T["nav_msgs/msg/Odometry"](header=_header(ts, t, frame), child_frame_id=child, pose=pose, twist=twist)


def _tf(ts, t, x, y, yaw, parent, child):
    T = ts.types
    tr = T["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, t, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0), rotation=_quat(ts, yaw)
        ),
    )
    return T["tf2_msgs/msg/TFMessage"](transforms=[tr])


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


def _put_trajectory(put, ts, c: dict, is_car: bool, L: float) -> None:
    """/odom, /ground_truth (runs with an estimate), /tf, /cmd_vel, /ackermann_cmd of ``trajectory.csv``."""
    T = ts.types
    t = c["t"]
    has_est = "est_x" in c
    for i in range(t.size):
        u1 = float(c["u1"][i]) if "u1" in c else 0.0
        u2 = float(c["u2"][i]) if "u2" in c else 0.0
        wz = u1 * math.tan(u2) / L if is_car else u2
        # /odom carries the odometry the robot measured where the run recorded it
        ov = float(c["odo_v"][i]) if "odo_v" in c else u1
        ow = float(c["odo_w"][i]) if "odo_w" in c else wz
        truth = (float(c["x"][i]), float(c["y"][i]), float(c["theta"][i]))
        if has_est:
            pose = (float(c["est_x"][i]), float(c["est_y"][i]), float(c["est_theta"][i]))
            cov = (float(c["std_x"][i]) ** 2, float(c["std_y"][i]) ** 2, float(c["std_theta"][i]) ** 2)
            put("/odom", "nav_msgs/msg/Odometry", t[i], _odom(ts, t[i], *pose, ov, ow, cov))
            put("/ground_truth", "nav_msgs/msg/Odometry", t[i], _odom(ts, t[i], *truth, u1, wz))
        else:
            pose = truth
            put("/odom", "nav_msgs/msg/Odometry", t[i], _odom(ts, t[i], *pose, ov, ow))
        put("/tf", "tf2_msgs/msg/TFMessage", t[i], _tf(ts, t[i], *pose, "map", "base_link"))
        twist = T["geometry_msgs/msg/Twist"](
            linear=T["geometry_msgs/msg/Vector3"](x=u1, y=0.0, z=0.0),
            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=wz),
        )
        put("/cmd_vel", "geometry_msgs/msg/Twist", t[i], twist)
        if is_car:
            drive = T["ackermann_msgs/msg/AckermannDrive"](
                steering_angle=u2, steering_angle_velocity=0.0, speed=u1, acceleration=0.0, jerk=0.0
            )
            msg = T["ackermann_msgs/msg/AckermannDriveStamped"](header=_header(ts, t[i], "base_link"), drive=drive)
            put("/ackermann_cmd", "ackermann_msgs/msg/AckermannDriveStamped", t[i], msg)


def _put_slam_path(put, ts, c: dict) -> np.ndarray:
    """/odom, /dead_reckoning and /tf of a ``pgr slam`` folder's ``path.csv``; returns the times."""
    t = c["t"] - c["t"][0]
    for i in range(t.size):
        pose = (float(c["x"][i]), float(c["y"][i]), float(c["phi"][i]))
        put("/odom", "nav_msgs/msg/Odometry", t[i], _odom(ts, t[i], *pose))
        dr = (float(c["dr_x"][i]), float(c["dr_y"][i]), float(c["dr_phi"][i]))
        put("/dead_reckoning", "nav_msgs/msg/Odometry", t[i], _odom(ts, t[i], *dr))
        put("/tf", "tf2_msgs/msg/TFMessage", t[i], _tf(ts, t[i], *pose, "map", "base_link"))
    return t


def _put_scans(put, ts, path: Path) -> None:
    """/scan (sensor_msgs/LaserScan) of ``scans.npz``."""
    with np.load(path) as zf:  # read each array once (npz members decompress on access)
        z = {k: zf[k] for k in zf.files}
    T = ts.types
    for k in range(z["t"].size):
        msg = T["sensor_msgs/msg/LaserScan"](
            header=_header(ts, float(z["t"][k]), "laser"),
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
        put("/scan", "sensor_msgs/msg/LaserScan", float(z["t"][k]), msg)


def _marker(ts, j: int, mx: float, my: float, tend: float):
    """A visualization_msgs/Marker cylinder for landmark ``j``."""
    T = ts.types
    return T["visualization_msgs/msg/Marker"](
        header=_header(ts, tend, "map"),
        ns="pgr_map",
        id=j,
        type=3,
        action=0,
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=mx, y=my, z=0.2), orientation=_quat(ts, 0.0)
        ),
        scale=T["geometry_msgs/msg/Vector3"](x=0.115, y=0.115, z=0.4),
        color=T["std_msgs/msg/ColorRGBA"](r=0.3, g=0.7, b=0.3, a=1.0),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=T["sensor_msgs/msg/CompressedImage"](
            header=_header(ts, tend, ""), format="", data=np.zeros(0, dtype=np.uint8)
        ),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
        mesh_use_embedded_materials=False,
    )


def export_run(run_dir, bag_dir) -> dict:
    """Write the run in ``run_dir`` as a ROS 2 bag (MCAP) in ``bag_dir``; returns the message counts."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    run = Path(run_dir)
    summary = _read_summary(run)
    bag = Path(bag_dir)
    if bag.exists():
        raise BagError(f"{bag}: exists; rosbag2 writes a new folder (remove it or choose another)")
    ts = _typestore()
    counts: dict[str, int] = {}
    robot = summary.get("robot") or {}
    is_car = robot.get("model", "car" if "mission" in summary else "") == "car"
    L = float(robot.get("wheelbase") or 0.256)
    est = summary.get("estimation") or {}
    mount = tuple(est["laser"].get("mount", (0.0, 0.0, 0.0))) if "laser" in est else (0.0, 0.0, 0.0)
    with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conns: dict[str, object] = {}

        def put(topic: str, msgtype: str, t: float, msg) -> None:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            w.write(conns[topic], int(round(t * 1e9)), ts.serialize_cdr(msg, msgtype))
            counts[topic] = counts.get(topic, 0) + 1

        if (run / "trajectory.csv").is_file():
            c = _read_csv(run / "trajectory.csv")
            t = c["t"]
            _put_trajectory(put, ts, c, is_car, L)
        elif (run / "path.csv").is_file():  # pgr slam
            t = _put_slam_path(put, ts, _read_csv(run / "path.csv"))
        else:
            raise BagError(f"{run}: neither trajectory.csv nor path.csv: nothing to export")
        put("/tf_static", "tf2_msgs/msg/TFMessage", 0.0, _tf(ts, 0.0, *mount, "base_link", "laser"))
        if (run / "scans.npz").is_file():
            _put_scans(put, ts, run / "scans.npz")
        lm = _landmarks(run, summary)
        if lm is not None and len(lm):
            tend = float(t[-1]) if len(t) else 0.0
            markers = [_marker(ts, j, mx, my, tend) for j, (mx, my) in enumerate(lm)]
            put(
                "/landmarks",
                "visualization_msgs/msg/MarkerArray",
                tend,
                ts.types["visualization_msgs/msg/MarkerArray"](markers=markers),
            )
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


def read_bag(bag_dir) -> dict[str, list]:
    """All messages of a bag: topic -> list of (time s, message)."""
    from rosbags.rosbag2 import Reader

    p = Path(bag_dir)
    if not p.exists():
        raise BagError(f"{p}: no such bag")
    ts = _typestore()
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


def _yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def _laser_mount(msgs) -> tuple[float, float, float]:
    """The base_link -> laser transform of /tf_static (zero without one)."""
    mount = (0.0, 0.0, 0.0)
    for _, tfm in msgs.get("/tf_static", []):
        for tr in tfm.transforms:
            if tr.child_frame_id == "laser":
                mount = (tr.transform.translation.x, tr.transform.translation.y, _yaw(tr.transform.rotation))
    return mount


def _bag_laser(bag_dir, scan_topic: str, first):
    """The laser of the bag's first scan (the beam count from the ranges: the float32 angle fields round)."""
    from ..estimation.laser import LaserParams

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
    )


def _bag_features(bag_dir, scan_topic: str, scans_in, lp, mount):
    """(times, features (range, bearing from the heading), their covariances by id, bad scans)."""
    from ..estimation.features import CircleExtractor, extract_circles
    from ..estimation.measurement import MeasurementNoise

    ex = CircleExtractor(known_radius=None)
    floor = MeasurementNoise(0.01, math.radians(0.5)).matrix(False)
    scan_t, scans, covs = [], [], {}
    bad = 0
    for t, m in scans_in:
        r = np.asarray(m.ranges, dtype=float)
        if r.size != lp.n_beams:
            bad += 1
            continue
        f = extract_circles(r, lp, ex)
        z = f.z()[:, :2].copy()
        z[:, 1] += mount[2]
        scan_t.append(t)
        scans.append(z)
        covs[id(z)] = f.covs()[:, :2, :2] + floor[None]
    if not scans:
        raise BagError(f"{bag_dir}: none of the {bad} scans on {scan_topic} has {lp.n_beams} beams like the first")
    return scan_t, scans, covs, bad


def _bag_reference(msgs, truth_topic: str, odo, ot, mount):
    """(times, positions) the path is compared with: the truth's laser point, else the odometry."""
    if truth_topic not in msgs:
        xy = np.column_stack([[m.pose.pose.position.x for _, m in odo], [m.pose.pose.position.y for _, m in odo]])
        return ot, xy
    gt = msgs[truth_topic]
    rt = np.array([t for t, _ in gt])
    ref = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in gt])
    # the filter tracks the laser; compare the laser point of the truth
    yaw = np.array([_yaw(m.pose.pose.orientation) for _, m in gt])
    c, s = np.cos(yaw), np.sin(yaw)
    return rt, ref + np.column_stack([c * mount[0] - s * mount[1], s * mount[0] + c * mount[1]])


def slam_from_bag(
    bag_dir,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    truth_topic: str = "/ground_truth",
    backend: str = "ekf",
):
    """Run pgr's EKF-SLAM (or ``backend="isam2"``, the smoother) offline on a bag of LaserScan and
    Odometry messages; returns a SlamRun."""
    from ..estimation.association import AssociationConfig
    from ..estimation.motion import unicycle_motion
    from ..estimation.runs import SlamRun, estimate, interp_xy, rmse

    msgs = read_bag(bag_dir)
    for topic in (scan_topic, odom_topic):
        if topic not in msgs:
            raise BagError(f"{bag_dir}: no messages on {topic} (topics: {', '.join(sorted(msgs)) or 'none'})")
    start = _time.perf_counter()
    odo = msgs[odom_topic]
    ot = np.array([t for t, _ in odo])
    controls = np.array([[m.twist.twist.linear.x, m.twist.twist.angular.z] for _, m in odo])
    m0 = odo[0][1].pose.pose
    yaw0 = _yaw(m0.orientation)
    mount = _laser_mount(msgs)
    c, s = math.cos(yaw0), math.sin(yaw0)
    x0 = (m0.position.x + c * mount[0] - s * mount[1], m0.position.y + s * mount[0] + c * mount[1], yaw0 + mount[2])
    lp = _bag_laser(bag_dir, scan_topic, msgs[scan_topic][0][1])
    scan_t, scans, covs, bad = _bag_features(bag_dir, scan_topic, msgs[scan_topic], lp, mount)

    def motion(pose, v, w, dt):
        return unicycle_motion(pose, v, w, dt, mount[0], mount[1], midpoint=True)

    M = np.diag([0.01**2, math.radians(1.0) ** 2])
    Q = np.eye(3) * 0.002**2
    res = estimate(
        backend,
        x0,
        np.eye(3) * 1e-8,
        AssociationConfig(),
        ot,
        controls,
        motion,
        M,
        Q,
        np.asarray(scan_t),
        scans,
        lambda z: covs[id(z)],
    )
    poses, dr = res.poses, res.dead_reckoning
    seconds = _time.perf_counter() - start
    rt, ref = _bag_reference(msgs, truth_topic, odo, ot, mount)
    metrics = {
        "position_rmse_m": rmse(interp_xy(ot, poses, rt), ref),
        "dead_reckoning_rmse_m": rmse(interp_xy(ot, dr, rt), ref),
        "reference": truth_topic if truth_topic in msgs else odom_topic,
    }
    if res.online is not None:
        metrics["position_rmse_online_m"] = rmse(interp_xy(ot, res.online, rt), ref)
    counts = dict(res.counts)
    counts.update({"scans": len(msgs[scan_topic]), "scans_with_features": res.scans_used, "scans_bad": bad})
    alignment = {"method": "none: the filter starts at the first odometry pose"}
    return SlamRun(
        "rosbag",
        ot,
        poses,
        dr,
        res.landmarks,
        res.landmark_covs,
        res.labels,
        res.pose_covs,
        res.cov_t,
        rt,
        ref,
        metrics,
        counts,
        alignment,
        seconds,
        backend=backend,
        online=res.online,
    )
