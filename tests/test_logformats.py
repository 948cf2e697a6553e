"""Log import: a known circle written as ULog, ROS 1 bag, ROS 2 bag, MCAP and the project's
flight log reads back as the same samples in ENU; bad topics and corrupt files are one-line
errors; ``predict`` and ``complete`` read them with ``--topic``."""

from __future__ import annotations

import json
import struct
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autocomplete3d.flightlog import FlightLogWriter
from autocomplete3d.logformats import LogFormat, detect_format, read_track
from autocomplete3d.logs import LogError, read_position_log, read_velocity_log

RADIUS_M = 3.0
CENTRE_M = np.array([1.0, -2.0, 4.0])
OMEGA_RAD_S = 0.5
CLIMB_M_S = 0.2
EPOCH_NS = 1_700_000_000_123_456_789  # a ROS stamp: does not fit a float's nanoseconds


def circle(n: int = 200, rate_hz: float = 20.0):
    """A climbing circle, anticlockwise seen from above: times (s), positions, velocities."""
    t = np.arange(n) / rate_hz
    a = OMEGA_RAD_S * t
    p = CENTRE_M + np.column_stack([RADIUS_M * np.cos(a), RADIUS_M * np.sin(a), CLIMB_M_S * t])
    v = np.column_stack([-RADIUS_M * OMEGA_RAD_S * np.sin(a), RADIUS_M * OMEGA_RAD_S * np.cos(a),
                         np.full(n, CLIMB_M_S)])
    return t, p, v


# ------------------------------------------------------------------------------------ ULog
# pyulog writes ULog only from a parsed file (``ULog.write_ulog``), so the fixture writes the
# binary format itself, after https://docs.px4.io/main/en/dev_log/ulog_file_format.html:
# a 16-byte header (magic, version 1, start time in us), then messages of
# ``uint16 size, uint8 type, payload``: 'F' formats ("name:type field;..."), and in the data
# section 'A' (add logged: uint8 multi_id, uint16 msg_id, name) and 'D' (uint16 msg_id, the
# fields packed little-endian in the format's order).
LOCAL_POSITION_FIELDS = (("uint64_t", "timestamp"), ("float", "x"), ("float", "y"),
                         ("float", "z"), ("float", "vx"), ("float", "vy"), ("float", "vz"),
                         ("bool", "xy_valid"), ("bool", "z_valid"), ("bool", "v_xy_valid"),
                         ("bool", "v_z_valid"))
PACK = {"uint64_t": "Q", "float": "f", "bool": "?", "uint8_t": "B"}


def ulog_message(kind: str, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def write_ulog(path, topics: dict[tuple[str, int], list[tuple]], fields=LOCAL_POSITION_FIELDS):
    """A ULog with one format and ``{(name, multi_id): [row of field values, ...]}``."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))
    names = {name for name, _ in topics}
    for name in sorted(names):
        text = f"{name}:" + "".join(f"{ty} {fn};" for ty, fn in fields)
        out += ulog_message("F", text.encode())
    rows = []
    for msg_id, ((name, multi_id), samples) in enumerate(sorted(topics.items())):
        out += ulog_message("A", struct.pack("<BH", multi_id, msg_id) + name.encode())
        rows += [(s[0], msg_id, s) for s in samples]
    fmt = "<" + "".join(PACK[ty] for ty, _ in fields)
    for _, msg_id, s in sorted(rows):
        out += ulog_message("D", struct.pack("<H", msg_id) + struct.pack(fmt, *s))
    path.write_bytes(bytes(out))
    return path


def local_position_rows(t, p, v, t0_us: int = 5_000_000, valid=None):
    """vehicle_local_position rows of ENU ``p``, ``v``: NED (x north, y east, z down)."""
    valid = np.ones(len(t), dtype=bool) if valid is None else valid
    return [(t0_us + int(round(ti * 1e6)), pi[1], pi[0], -pi[2], vi[1], vi[0], -vi[2],
             bool(ok), bool(ok), bool(ok), bool(ok))
            for ti, pi, vi, ok in zip(t, p, v, valid, strict=True)]


def test_ulog_circle_reads_back_in_enu(tmp_path):
    t, p, v = circle()
    valid = np.ones(len(t), dtype=bool)
    valid[:5] = False  # before the estimator converged: left out
    path = write_ulog(tmp_path / "flight.ulg", {
        ("vehicle_local_position", 0): local_position_rows(t, p, v, valid=valid)})
    assert detect_format(path) is LogFormat.ULOG
    log = read_velocity_log(path)
    np.testing.assert_allclose(log.t, t[5:], atol=1e-9)  # from the topic's first sample
    np.testing.assert_allclose(log.values, v[5:], atol=1e-5)
    pos = read_position_log(path)
    np.testing.assert_allclose(pos.values, p[5:], atol=1e-5)
    assert log.columns == ("t", "vx", "vy", "vz") and pos.columns == ("t", "x", "y", "z")


def test_ulog_instances_and_topics(tmp_path):
    t, p, v = circle(50)
    path = write_ulog(tmp_path / "two.ulg", {
        ("vehicle_local_position", 0): local_position_rows(t, p, v),
        ("vehicle_local_position", 1): local_position_rows(t, p + 10.0, v),
        ("vehicle_local_position_groundtruth", 0): local_position_rows(t, p - 1.0, v)})
    with pytest.raises(LogError, match="several instances of 'vehicle_local_position': "
                       "vehicle_local_position:0, vehicle_local_position:1; pass --topic"):
        read_position_log(path)
    np.testing.assert_allclose(read_position_log(path, "vehicle_local_position:1").values,
                               p + 10.0, atol=1e-5)
    np.testing.assert_allclose(read_position_log(path, "vehicle_local_position_groundtruth")
                               .values, p - 1.0, atol=1e-5)
    with pytest.raises(LogError, match="has no instance 3; it has vehicle_local_position:0"):
        read_position_log(path, "vehicle_local_position:3")
    with pytest.raises(LogError) as info:
        read_position_log(path, "vehicle_gps_position")
    assert ("no data on topic 'vehicle_gps_position'; topics with x,y,z or vx,vy,vz: "
            "vehicle_local_position, vehicle_local_position_groundtruth") in str(info.value)


def test_ulog_velocities_only_are_integrated(tmp_path):
    t, p, v = circle()
    fields = (("uint64_t", "timestamp"), ("float", "vx"), ("float", "vy"), ("float", "vz"))
    rows = [(int(round(ti * 1e6)) + 1000, vi[1], vi[0], -vi[2]) for ti, vi in zip(t, v, strict=True)]
    path = write_ulog(tmp_path / "v.ulg", {("vehicle_local_position", 0): rows}, fields)
    pos = read_position_log(path)
    np.testing.assert_allclose(pos.values, p - p[0], atol=0.01)  # trapezoid error ~ h^2


# ------------------------------------------------------------------------------------- ROS
def ros_messages(store, t, p, v, frame="map", child="base_link", stamp_ns=EPOCH_NS):
    """Odometry (twist in the body, which yaws along the path), PoseStamped, TwistStamped."""
    ty = store.types
    yaw = np.arctan2(v[:, 1], v[:, 0])
    out = {"odom": [], "pose": [], "twist": []}
    for ti, pi, vi, yi in zip(t, p, v, yaw, strict=True):
        ns = stamp_ns + int(round(ti * 1e9))
        header_args = {"stamp": ty["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                    nanosec=ns % 10**9),
                       "frame_id": frame}
        if "seq" in ty["std_msgs/msg/Header"].__dataclass_fields__:
            header_args["seq"] = 0
        header = ty["std_msgs/msg/Header"](**header_args)
        qx, qy, qz, qw = Rotation.from_euler("z", yi).as_quat()
        pose = ty["geometry_msgs/msg/Pose"](
            position=ty["geometry_msgs/msg/Point"](x=pi[0], y=pi[1], z=pi[2]),
            orientation=ty["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))
        body_v = Rotation.from_euler("z", yi).inv().apply(vi)
        vec = ty["geometry_msgs/msg/Vector3"]
        twist_body = ty["geometry_msgs/msg/Twist"](linear=vec(x=body_v[0], y=body_v[1],
                                                              z=body_v[2]),
                                                   angular=vec(x=0.0, y=0.0, z=OMEGA_RAD_S))
        twist_world = ty["geometry_msgs/msg/Twist"](linear=vec(x=vi[0], y=vi[1], z=vi[2]),
                                                    angular=vec(x=0.0, y=0.0, z=0.0))
        out["odom"].append((ns, ty["nav_msgs/msg/Odometry"](
            header=header, child_frame_id=child,
            pose=ty["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=ty["geometry_msgs/msg/TwistWithCovariance"](twist=twist_body,
                                                              covariance=np.zeros(36)))))
        out["pose"].append((ns, ty["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)))
        out["twist"].append((ns, ty["geometry_msgs/msg/TwistStamped"](header=header,
                                                                      twist=twist_world)))
    return out


MSGTYPES = {"odom": "nav_msgs/msg/Odometry", "pose": "geometry_msgs/msg/PoseStamped",
            "twist": "geometry_msgs/msg/TwistStamped"}


def write_bag1(path, topics: dict[str, str], t, p, v):
    """A ROS 1 bag with ``{topic: kind}`` (kinds of :func:`ros_messages`)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    msgs = ros_messages(store, t, p, v)
    with Writer(path) as writer:
        for topic, kind in topics.items():
            conn = writer.add_connection(topic, MSGTYPES[kind], typestore=store)
            for ns, msg in msgs[kind]:
                writer.write(conn, ns + 1000, store.serialize_ros1(msg, MSGTYPES[kind]))
    return path


def write_bag2(path, topics: dict[str, str], t, p, v, storage: str = "sqlite3"):
    """A ROS 2 bag directory (SQLite or MCAP storage) with ``{topic: kind}``."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    msgs = ros_messages(store, t, p, v)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for topic, kind in topics.items():
            conn = writer.add_connection(topic, MSGTYPES[kind], typestore=store)
            for ns, msg in msgs[kind]:
                writer.write(conn, ns + 1000, store.serialize_cdr(msg, MSGTYPES[kind]))
    return path


def test_ros1_bag_odometry_twist_is_rotated_to_the_world(tmp_path):
    t, p, v = circle()
    path = write_bag1(tmp_path / "flight.bag", {"/ground_truth/state": "odom",
                                                "/mocap/pose": "pose"}, t, p, v)
    assert detect_format(path) is LogFormat.ROSBAG1
    log = read_velocity_log(path)  # the only Odometry topic
    np.testing.assert_allclose(log.t, t, atol=1e-9)
    np.testing.assert_allclose(log.values, v, atol=1e-9)
    np.testing.assert_allclose(read_position_log(path).values, p, atol=1e-12)
    # The pose topic: velocities from the positions' derivative (2nd order inside, 1st at ends).
    derived = read_velocity_log(path, topic="/mocap/pose").values
    np.testing.assert_allclose(derived[1:-1], v[1:-1], atol=0.01)


def test_ros1_bag_without_a_clear_topic(tmp_path):
    t, p, v = circle(20)
    path = write_bag1(tmp_path / "two.bag", {"/a/odom": "odom", "/b/odom": "odom"}, t, p, v)
    with pytest.raises(LogError) as info:
        read_velocity_log(path)
    assert str(info.value) == (f"{path}: several nav_msgs/msg/Odometry topics: /a/odom, "
                               "/b/odom; pass --topic")
    with pytest.raises(LogError, match=r"no topic '/c/odom'; usable topics: /a/odom \(nav_msgs"):
        read_velocity_log(path, topic="/c/odom")
    np.testing.assert_allclose(read_position_log(path, topic="/b/odom").values, p)


def test_ros2_bag_directory_and_mcap_storage(tmp_path):
    t, p, v = circle()
    bag = write_bag2(tmp_path / "bag_sqlite", {"/drone/pose": "pose"}, t, p, v)
    assert detect_format(bag) is LogFormat.ROSBAG2
    np.testing.assert_allclose(read_position_log(bag).values, p, atol=1e-12)
    np.testing.assert_allclose(read_position_log(bag).t, t, atol=1e-9)
    db3 = next(bag.glob("*.db3"))
    np.testing.assert_allclose(read_position_log(db3).values, p, atol=1e-12)

    mbag = write_bag2(tmp_path / "bag_mcap", {"/mavros/local_position/velocity_local": "twist",
                                              "/odom": "odom"}, t, p, v, storage="mcap")
    mcap_file = next(mbag.glob("*.mcap"))
    assert detect_format(mcap_file) is LogFormat.MCAP
    for source in (mbag, mcap_file):  # the bag directory, and its storage file on its own
        np.testing.assert_allclose(read_velocity_log(source).values, v, atol=1e-9)  # /odom
        twist = read_position_log(source, topic="/mavros/local_position/velocity_local")
        np.testing.assert_allclose(twist.values, p - p[0], atol=0.01)


# ------------------------------------------------------------------------ project's own logs
def test_project_flightlog_mcap_and_jsonl(tmp_path):
    t, p, v = circle()
    jsonl, mcap = tmp_path / "flight.jsonl", tmp_path / "flight.mcap"
    with FlightLogWriter(jsonl, {"seed": 0}, mcap_path=mcap, decimals=6) as log:
        for i, ti in enumerate(t):
            log.write("sample", {"t": ti, "position": p[i], "velocity": v[i], "state": "manual"})
            if i % 50 == 0:
                log.write("event", {"t": ti, "kind": "x"})
    assert detect_format(mcap) is LogFormat.MCAP and detect_format(jsonl) is LogFormat.FLIGHTLOG
    for path in (mcap, jsonl):
        vel, pos = read_velocity_log(path), read_position_log(path)
        np.testing.assert_allclose(vel.t, t, atol=1e-9)
        np.testing.assert_allclose(vel.values, v, atol=1e-6)
        np.testing.assert_allclose(pos.values, p, atol=1e-6)
        with pytest.raises(LogError, match="samples are on '/sample', not '/event'"):
            read_track(path, "/event")


# ------------------------------------------------------------------------------ bad files
def test_corrupt_files_are_one_line_errors(tmp_path):
    t, p, v = circle(50)
    good = {"ulg": write_ulog(tmp_path / "g.ulg", {
                ("vehicle_local_position", 0): local_position_rows(t, p, v)}),
            "bag": write_bag1(tmp_path / "g.bag", {"/odom": "odom"}, t, p, v)}
    cases = {
        "ulog_header_only.ulg": b"ULog\x01\x12\x35\x01",
        "bag_garbage.bag": b"#ROSBAG V2.0\n" + bytes(range(256)) * 4,
        "bag_truncated.bag": good["bag"].read_bytes()[:300],
        "mcap_garbage.mcap": b"\x89MCAP0\r\n" + b"\x00" * 64,
        "mcap_truncated.mcap": b"\x89MCAP0\r\n" + bytes(range(200)),
    }
    for name, data in cases.items():
        path = tmp_path / name
        path.write_bytes(data)
        for read in (read_velocity_log, read_position_log):
            with pytest.raises(LogError) as info:
                read(path)
            message = str(info.value)
            assert message.startswith(f"{path}: ") and "\n" not in message, (name, message)
    # A ULog cut in its data section keeps the samples before the cut (pyulog's rule).
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(good["ulg"].read_bytes()[:-500])
    assert 2 <= len(read_velocity_log(cut)) < 50


def test_too_few_samples_and_no_usable_topic(tmp_path):
    t, p, v = circle(1)
    one = write_ulog(tmp_path / "one.ulg", {("vehicle_local_position", 0):
                                            local_position_rows(t, p, v)})
    with pytest.raises(LogError, match="1 usable sample.s. on ULog topic vehicle_local_position:0"):
        read_velocity_log(one)
    t, p, v = circle(10)
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "imu.bag"
    with Writer(path) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        writer.write(conn, 1, store.serialize_ros1(store.types["std_msgs/msg/String"](data="x"),
                                                   "std_msgs/msg/String"))
    with pytest.raises(LogError, match=r"no topic of type nav_msgs/msg/Odometry.*\(topics: /chatter\)"):
        read_velocity_log(path)
    with pytest.raises(LogError, match="topic '/chatter' is std_msgs/msg/String, not one of"):
        read_velocity_log(path, topic="/chatter")


# -------------------------------------------------------------------------------------- CLI
def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "autocomplete3d", *args], capture_output=True,
                          text=True, timeout=300)


def test_predict_and_complete_read_ulog_and_bags(tmp_path):
    t, p, v = circle(400)  # 20 s, 1.6 revolutions
    ulg = write_ulog(tmp_path / "c.ulg", {
        ("vehicle_local_position", 0): local_position_rows(t, p, v),
        ("vehicle_local_position", 1): local_position_rows(t, p, v)})
    bag = write_bag1(tmp_path / "c.bag", {"/odom": "odom"}, t, p, v)
    out = run_cli("predict", "--json", "--workers", "1", "--topic", "vehicle_local_position:0",
                  str(ulg), str(bag))
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    assert [r["file"] for r in lines] == [str(ulg), str(bag)]
    assert "error" not in lines[0] and set(lines[0]["probabilities"]) == {"cylinder", "cone",
                                                                          "box"}
    assert lines[1]["error"] == (f"{bag}: no topic 'vehicle_local_position:0'; usable topics: "
                                 "/odom (nav_msgs/msg/Odometry)")
    assert out.returncode == 1

    out = run_cli("complete", "--json", "--shape", "cylinder", str(bag))
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert abs(r["params"]["radius_m"] - RADIUS_M) < 0.05
    np.testing.assert_allclose(r["translation"][:2], CENTRE_M[:2], atol=0.05)

    out = run_cli("predict", "--json", str(ulg))
    assert "several instances of 'vehicle_local_position'" in json.loads(out.stdout)["error"]
