"""Reading an exported bag back with decoders that did not write it.

The bags are written with ``rosbags``; here they are read with the ``mcap`` library and its ROS 2
decoder (``mcap-ros2-support``, its own CDR decoder and its own zstd: ``zstandard``), the rosbag2
metadata with PyYAML, and one message's bytes by hand with :mod:`struct`, and the decoded values are
compared with the run folder's CSV files, so that neither library is trusted alone.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")
yaml = pytest.importorskip("yaml")

#: the message types of the topics (the contract of the export)
TYPES = {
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


def read_csv(path: Path) -> dict[str, np.ndarray]:
    head = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, i] for i, h in enumerate(head)}


def yaw_of(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def compose(a, b):
    """The 2-D transform a * b (x, y, yaw)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


def angle_diff(a: float, b: float) -> float:
    return math.remainder(a - b, 2 * math.pi)


def read_bag(bag: Path) -> dict:
    """Everything an independent reader sees: metadata.yaml, the MCAP summary and every message."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1, files
    msgs: dict[str, list] = {}
    raw: dict[str, list] = {}
    with open(files[0], "rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        summary = reader.get_summary()
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            msgs.setdefault(channel.topic, []).append((message.log_time, decoded))
            raw.setdefault(channel.topic, []).append(message.data)
    return {"meta": meta, "summary": summary, "msgs": msgs, "raw": raw}


def _qos_of(meta: dict, topic: str) -> list[dict]:
    for entry in meta["topics_with_message_count"]:
        if entry["topic_metadata"]["name"] == topic:
            text = entry["topic_metadata"]["offered_qos_profiles"]
            return yaml.safe_load(text) if text else []
    raise AssertionError(f"{topic} not in metadata.yaml")


def check_container(b: dict, expected_counts: dict[str, int]) -> None:
    """Topics, types, counts (metadata.yaml, the MCAP statistics and the messages), zstd chunks, the
    QoS offered for /tf_static and /landmarks, monotonic stamps, header stamps equal to the log times."""
    meta, summary, msgs = b["meta"], b["summary"], b["msgs"]
    assert meta["storage_identifier"] == "mcap"
    chunks = summary.chunk_indexes
    assert chunks and {c.compression for c in chunks} == {"zstd"}
    assert sum(c.compressed_size for c in chunks) < sum(c.uncompressed_size for c in chunks)
    channels = {ch.topic: ch for ch in summary.channels.values()}
    assert set(channels) == set(expected_counts), sorted(channels)
    stats = summary.statistics.channel_message_counts
    meta_counts = {e["topic_metadata"]["name"]: e["message_count"] for e in meta["topics_with_message_count"]}
    for topic, n in expected_counts.items():
        ch = channels[topic]
        assert summary.schemas[ch.schema_id].name == TYPES[topic], topic
        assert ch.message_encoding == "cdr"
        assert stats[ch.id] == n == len(msgs[topic]) == meta_counts[topic], topic
        times = np.array([t for t, _ in msgs[topic]], dtype=np.int64)
        assert np.all(np.diff(times) >= 0), f"{topic}: log times go back"
        for t, m in msgs[topic]:
            header = getattr(m, "header", None)
            if header is not None:
                assert header.stamp.sec * 1_000_000_000 + header.stamp.nanosec == t, topic
        # the QoS in the MCAP channel is the one of metadata.yaml
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"]) == _qos_of(meta, topic)
    for topic in ("/tf_static", "/landmarks"):
        if topic in expected_counts:
            (q,) = _qos_of(meta, topic)
            # rmw enums: durability 1 = transient_local, reliability 1 = reliable, history 1 = keep_last
            assert (q["durability"], q["reliability"], q["history"], q["depth"]) == (1, 1, 1, 1), (topic, q)
    for topic in set(expected_counts) - {"/tf_static", "/landmarks"}:
        (q,) = _qos_of(meta, topic)
        assert (q["durability"], q["reliability"]) == (2, 1), (topic, q)


def check_tf_tree(b: dict, extra_children=()) -> dict:
    """The tree map -> odom -> base_link -> laser (plus ``extra_children`` of map): every child has one
    parent, the same at every stamp. Returns parent of child."""
    parent: dict[str, str] = {}
    for topic in ("/tf", "/tf_static"):
        for _, m in b["msgs"][topic]:
            for tr in m.transforms:
                assert parent.setdefault(tr.child_frame_id, tr.header.frame_id) == tr.header.frame_id
    want = {"odom": "map", "base_link": "odom", "laser": "base_link", **{c: "map" for c in extra_children}}
    assert parent == want, parent
    (static,) = b["msgs"]["/tf_static"]
    assert [tr.child_frame_id for tr in static[1].transforms] == ["laser"]
    return parent


def tf_poses(b: dict) -> dict[str, np.ndarray]:
    """child -> (K, 3) poses from /tf, one row per message."""
    out: dict[str, list] = {}
    for _, m in b["msgs"]["/tf"]:
        for tr in m.transforms:
            p = tr.transform.translation
            out.setdefault(tr.child_frame_id, []).append((p.x, p.y, yaw_of(tr.transform.rotation)))
    return {k: np.array(v) for k, v in out.items()}


def check_twist_stamped_bytes(raw: bytes, stamp_ns: int, frame: str, vx: float, wz: float) -> None:
    """One /cmd_vel message decoded by hand (CDR little endian): neither rosbags nor mcap_ros2."""
    assert raw[:4] == b"\x00\x01\x00\x00"  # CDR_LE encapsulation
    body = raw[4:]
    sec, nsec, n = struct.unpack_from("<iII", body, 0)
    assert sec * 1_000_000_000 + nsec == stamp_ns
    assert body[12 : 12 + n] == frame.encode() + b"\x00"
    off = 12 + n
    off += (-off) % 8
    lin = struct.unpack_from("<3d", body, off)
    ang = struct.unpack_from("<3d", body, off + 24)
    assert len(body) == off + 48
    assert lin == pytest.approx((vx, 0.0, 0.0), abs=1e-12) and ang == pytest.approx((0.0, 0.0, wz), abs=1e-12)


def check_trajectory_bag(bag: Path, run: Path, is_car: bool, estimate: bool, scans: bool) -> dict:
    """Every check of a bag exported from a ``pgr run`` or ``pgr mission`` folder, against its CSV."""
    c = read_csv(run / "trajectory.csv")
    K = c["t"].size
    counts = {"/odom": K, "/tf": K, "/tf_static": 1, "/cmd_vel": K, "/cmd_vel_unstamped": K}
    if estimate:
        counts.update({"/odometry/filtered": K, "/ground_truth": K})
    if is_car:
        counts["/ackermann_cmd"] = K
    if scans:
        z = np.load(run / "scans.npz")
        counts["/scan"] = int(z["t"].size)
    b = read_bag(bag)
    if estimate:
        counts["/landmarks"] = len(b["msgs"].get("/landmarks", []))
        assert counts["/landmarks"] >= 2  # from the start, and again as the map grew
    check_container(b, counts)
    check_tf_tree(b, ("base_link_ground_truth",) if estimate else ())
    msgs = b["msgs"]
    stamps = np.array([t for t, _ in msgs["/odom"]])
    assert np.array_equal(stamps, np.round(c["t"] * 1e9).astype(np.int64))  # simulated: seconds from 0
    tf = tf_poses(b)
    truth = np.column_stack([c["x"], c["y"], c["theta"]])
    odom = np.array(
        [(m.pose.pose.position.x, m.pose.pose.position.y, yaw_of(m.pose.pose.orientation)) for _, m in msgs["/odom"]]
    )
    for _, m in msgs["/odom"][:: max(1, K // 50)]:
        assert (m.header.frame_id, m.child_frame_id) == ("odom", "base_link")
    np.testing.assert_allclose(tf["base_link"][:, :2], odom[:, :2], atol=1e-12)
    if estimate:
        est = np.column_stack([c["est_x"], c["est_y"], c["est_theta"]])
        # map -> odom -> base_link is the filter's estimate
        for i in range(0, K, max(1, K // 200)):
            p = compose(tf["odom"][i], tf["base_link"][i])
            assert p[:2] == pytest.approx(tuple(est[i, :2]), abs=1e-9)
            assert angle_diff(p[2], est[i, 2]) == pytest.approx(0.0, abs=1e-9)
        assert np.abs(tf["odom"][0]).max() < 1e-12  # odom starts on map
        # odom is the dead reckoning of the measured odometry: its speed is the recorded odo_v
        dt = np.diff(c["t"])
        moved = np.hypot(np.diff(odom[:, 0]), np.diff(odom[:, 1]))
        v, w = c["odo_v"][:-1], c["odo_w"][:-1]
        chord = np.abs(v) * dt * np.sinc(w * dt / (2 * np.pi))  # the chord of each odometry arc
        np.testing.assert_allclose(moved, chord, atol=1e-9)
        np.testing.assert_allclose(np.diff(np.unwrap(odom[:, 2])), w * dt, atol=1e-9)
        tw = np.array([m.twist.twist.linear.x for _, m in msgs["/odom"]])
        np.testing.assert_allclose(tw, c["odo_v"], atol=1e-12)
        filt = msgs["/odometry/filtered"]
        gt = msgs["/ground_truth"]
        for i in range(0, K, max(1, K // 100)):
            f, g = filt[i][1], gt[i][1]
            assert (f.header.frame_id, f.child_frame_id) == ("map", "base_link")
            assert (g.header.frame_id, g.child_frame_id) == ("map", "base_link_ground_truth")
            assert f.pose.pose.position.x == pytest.approx(est[i, 0], abs=1e-12)
            assert g.pose.pose.position.y == pytest.approx(truth[i, 1], abs=1e-12)
            assert angle_diff(yaw_of(g.pose.pose.orientation), truth[i, 2]) == pytest.approx(0.0, abs=1e-9)
            cov = np.array(f.pose.covariance).reshape(6, 6)
            assert np.allclose(cov, cov.T)
            assert cov[5, 5] == pytest.approx(c["std_theta"][i] ** 2, rel=1e-9, abs=1e-18)  # the yaw variance
            assert np.all(cov[2:5, :] == 0) and np.all(cov[:, 2:5] == 0)  # z, roll, pitch: planar
            assert np.linalg.eigvalsh(cov[np.ix_((0, 1, 5), (0, 1, 5))]).min() > -1e-15
            if i > 0:
                assert cov[0, 0] > 0 and cov[1, 1] > 0
        gt_tf = tf["base_link_ground_truth"]
        np.testing.assert_allclose(gt_tf[:, :2], truth[:, :2], atol=1e-12)
        # the map: a DELETEALL first, then one cylinder per landmark, the first at the first stamp
        lms = msgs["/landmarks"]
        assert lms[0][0] == stamps[0]
        for _, m in lms:
            assert m.markers[0].action == 3 and all(mk.action == 0 and mk.type == 3 for mk in m.markers[1:])
        sizes = [len(m.markers) - 1 for _, m in lms]
        assert sizes[-1] > sizes[0]
    else:
        np.testing.assert_allclose(odom[:, :2], truth[:, :2], atol=1e-12)
        assert np.abs(tf["odom"]).max() == 0.0  # no filter: map and odom coincide
    # commands: TwistStamped in base_link, beside the plain Twist, the same values; one by hand
    u1 = c["u1"]
    cmd = msgs["/cmd_vel"]
    for i in range(0, K, max(1, K // 100)):
        assert cmd[i][1].header.frame_id == "base_link"
        assert cmd[i][1].twist.linear.x == pytest.approx(u1[i], abs=1e-12)
        assert msgs["/cmd_vel_unstamped"][i][1].linear.x == cmd[i][1].twist.linear.x
    i = K // 2
    check_twist_stamped_bytes(b["raw"]["/cmd_vel"][i], int(stamps[i]), "base_link", u1[i], cmd[i][1].twist.angular.z)
    if is_car:
        ack = msgs["/ackermann_cmd"]
        assert ack[i][1].drive.steering_angle == pytest.approx(c["u2"][i], abs=1e-6)
        wz = u1[i] * math.tan(c["u2"][i]) / 0.256
        assert cmd[i][1].twist.angular.z == pytest.approx(wz, rel=1e-9, abs=1e-12)
    if scans:
        sc = msgs["/scan"][len(msgs["/scan"]) // 2][1]
        assert sc.header.frame_id == "laser" and len(sc.ranges) == z["ranges"].shape[1]
        assert sc.angle_min == pytest.approx(float(z["angle_min"]), abs=1e-6)
    return b
