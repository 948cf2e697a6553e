"""Flight logs as users have them: PX4 ULog, ROS 1 and ROS 2 bags, MCAP, the project's own logs.

Every reader returns a :class:`Track`: times from the topic's first sample and, in the world
frame ENU (z up), the positions and/or the velocities the file holds. :func:`velocities_of`
and :func:`positions_of` give the one the file lacks by differentiating or integrating the
other, so ``predict`` (velocities) and ``complete`` (positions) read any of them.

- PX4 ULog (``pyulog``): the topic ``vehicle_local_position`` (``x, y, z, vx, vy, vz``,
  ``timestamp`` in us; NED, turned to ENU as ``x_enu = y_ned, y_enu = x_ned,
  z_enu = -z_ned``); samples whose ``*_valid`` flags are false are left out.
- ROS 1 bags, ROS 2 bags (a directory with ``metadata.yaml``, or its ``.db3`` / ``.mcap``
  storage file) and ROS 2 MCAP files (``rosbags``): ``nav_msgs/Odometry`` (pose and twist;
  the twist is in ``child_frame_id``, the body, and is rotated to the world by the pose's
  orientation), ``geometry_msgs/PoseStamped`` (positions), ``geometry_msgs/TwistStamped`` and
  ``geometry_msgs/Twist`` (velocities, taken as world-frame ENU, as MAVROS's
  ``local_position/velocity_local``). Times from the header stamps (the bag's receive times
  where a message has no header or its stamp is unset).
- The project's flight logs (:mod:`autocomplete3d.flightlog`), MCAP or JSON Lines: the
  vehicle's ``position`` and ``velocity`` of its ``sample`` records.

The format comes from the file's first bytes, never from its name. ``topic`` picks the topic
where a file holds several; without it the rule is: ULog, the only instance of
``vehicle_local_position``; bags, the only ``Odometry`` topic, else the only ``PoseStamped``,
else the only ``TwistStamped``, else the only ``Twist``; the project's logs, ``/sample``.
Anything else is a :class:`~autocomplete3d.logs.LogError` naming the candidates. Samples are
put in time order and a repeated time is kept once.
"""

from __future__ import annotations

import contextlib
import enum
import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autocomplete3d.logs import LogError

ULOG_MAGIC = b"ULog\x01\x12\x35"
ROSBAG1_MAGIC = b"#ROSBAG V2.0"
MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
FLIGHTLOG_PREFIX = b'{"type":"header"'

ULOG_DEFAULT_TOPIC = "vehicle_local_position"
FLIGHTLOG_TOPIC = "/sample"

ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
TWIST = "geometry_msgs/msg/Twist"
#: The ROS message types read, richest first: the order of the default topic rule.
ROS_TYPES = (ODOMETRY, POSE_STAMPED, TWIST_STAMPED, TWIST)


class LogFormat(enum.Enum):
    """The kinds of log file, told apart by their first bytes."""

    CSV = "CSV"
    ULOG = "PX4 ULog"
    ROSBAG1 = "ROS 1 bag"
    ROSBAG2 = "ROS 2 bag"
    MCAP = "MCAP"
    FLIGHTLOG = "flight log (JSON Lines)"


@dataclass(frozen=True)
class Track:
    """What a log holds on one topic, in the world frame ENU.

    Parameters
    ----------
    t : (n,) s from the topic's first sample, strictly increasing.
    position : (n, 3) m, or None where the topic has no positions; NaN rows where a sample
        has none.
    velocity : (n, 3) m/s, likewise.
    source : the format and topic it came from (for messages).
    """

    t: np.ndarray
    position: np.ndarray | None
    velocity: np.ndarray | None
    source: str


def detect_format(path: str | Path) -> LogFormat:
    """The format of ``path`` from its first bytes (CSV when nothing else matches, and for a
    path that is missing or unreadable: the CSV reader names that problem)."""
    p = Path(path)
    if p.is_dir():
        return LogFormat.ROSBAG2 if (p / "metadata.yaml").is_file() else LogFormat.CSV
    try:
        with p.open("rb") as f:
            head = f.read(16)
    except OSError:
        return LogFormat.CSV
    if head.startswith(ULOG_MAGIC):
        return LogFormat.ULOG
    if head.startswith(ROSBAG1_MAGIC):
        return LogFormat.ROSBAG1
    if head.startswith(MCAP_MAGIC):
        return LogFormat.MCAP
    if head.startswith(SQLITE_MAGIC):
        return LogFormat.ROSBAG2
    if head.startswith(FLIGHTLOG_PREFIX):
        return LogFormat.FLIGHTLOG
    return LogFormat.CSV


def read_track(path: str | Path, topic: str | None = None) -> Track:
    """The :class:`Track` of ``topic`` (or the default topic) in a non-CSV log file."""
    fmt = detect_format(path)
    readers: dict[LogFormat, Callable[[Path, str | None], Track]] = {
        LogFormat.ULOG: _read_ulog, LogFormat.ROSBAG1: _read_rosbag1,
        LogFormat.ROSBAG2: _read_rosbag2, LogFormat.MCAP: _read_mcap,
        LogFormat.FLIGHTLOG: _read_flightlog_jsonl,
    }
    if fmt not in readers:
        raise LogError(f"{path}: not a ULog, bag or MCAP file")
    try:
        return readers[fmt](Path(path), topic)
    except LogError:
        raise
    except Exception as exc:  # a corrupt file: the parsers raise many kinds; one line each
        detail = " ".join(str(exc).split())
        why = f"{exc.__class__.__name__}: {detail}" if detail else exc.__class__.__name__
        raise LogError(f"{path}: not a readable {fmt.value} file ({why})") from None


def velocities_of(track: Track) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) and velocities (n, 3) m/s: the logged ones, or else the positions'
    derivative (second-order central differences, ``numpy.gradient``)."""
    if track.velocity is not None:
        t, v = _finite(track.t, track.velocity)
        if len(t):
            return t, v
    t, p = _finite(track.t, track.position)
    if len(t) < 2:
        return t, np.zeros((len(t), 3))
    return t, np.gradient(p, t, axis=0)


def positions_of(track: Track) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) and positions (n, 3) m: the logged ones, or else the velocities integrated
    by the trapezoidal rule from the origin (positions relative to the first sample)."""
    if track.position is not None:
        t, p = _finite(track.t, track.position)
        if len(t):
            return t, p
    t, v = _finite(track.t, track.velocity)
    steps = 0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None]
    return t, np.vstack([np.zeros((min(len(t), 1), 3)), np.cumsum(steps, axis=0)])


# ---------------------------------------------------------------------------------- helpers
def _finite(t: np.ndarray, values: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    if values is None:
        return t[:0], np.zeros((0, 3))
    keep = np.all(np.isfinite(values), axis=1)
    return t[keep], values[keep]


def _track(stamps_ns: np.ndarray, position: np.ndarray | None, velocity: np.ndarray | None,
           source: str, path: Path) -> Track:
    """A :class:`Track` from integer stamps (ns): time-ordered, repeated stamps kept once,
    times from the first sample (in integers first: epoch stamps do not fit a float's
    nanoseconds)."""
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    if len(stamps_ns) == 0:
        raise LogError(f"{path}: no samples on {source}")
    order = np.argsort(stamps_ns, kind="stable")
    stamps_ns = stamps_ns[order]
    keep = np.concatenate([[True], np.diff(stamps_ns) > 0])
    idx = order[keep]
    t = (stamps_ns[keep] - stamps_ns[0]).astype(float) * 1e-9
    def pick(values: np.ndarray | None) -> np.ndarray | None:
        return None if values is None else np.asarray(values, dtype=float)[idx]

    return Track(t=t, position=pick(position), velocity=pick(velocity), source=source)


def _choose(path: Path, candidates: list[str], what: str) -> str:
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise LogError(f"{path}: no {what}")
    raise LogError(f"{path}: several {what}: {', '.join(candidates)}; pass --topic")


# ------------------------------------------------------------------------------------ ULog
def _read_ulog(path: Path, topic: str | None) -> Track:
    from pyulog import ULog

    name, _, instance = (topic or ULOG_DEFAULT_TOPIC).partition(":")
    if instance and not instance.isdigit():
        raise LogError(f"{path}: topic {topic!r}: the instance after ':' must be a number")
    with contextlib.redirect_stdout(io.StringIO()):  # pyulog prints its warnings
        ulog = ULog(str(path), message_name_filter_list=[name])
    found = {d.multi_id: d for d in ulog.data_list if d.name == name}
    if not found:
        usable = sorted(n for n, f in ulog.message_formats.items()
                        if {"x", "y", "z"} <= _field_names(f)
                        or {"vx", "vy", "vz"} <= _field_names(f))
        raise LogError(f"{path}: no data on topic {name!r}; topics with x,y,z or vx,vy,vz: "
                       f"{', '.join(usable) or 'none'}")
    if instance:
        if int(instance) not in found:
            raise LogError(f"{path}: topic {name!r} has no instance {instance}; it has "
                           f"{', '.join(f'{name}:{k}' for k in sorted(found))}")
        data = found[int(instance)]
    else:
        key = _choose(path, [f"{name}:{k}" for k in sorted(found)], f"instances of {name!r}")
        data = found[int(key.rpartition(":")[2])]
    d = data.data
    source = f"ULog topic {name}:{data.multi_id}"

    def ned_to_enu(keys: tuple[str, str, str], flags: tuple[str, ...]) -> np.ndarray | None:
        if not all(k in d for k in keys):
            return None
        north, east, down = (np.asarray(d[k], dtype=float) for k in keys)
        out = np.column_stack([east, north, -down])
        for flag in flags:
            if flag in d:
                out[np.asarray(d[flag]) == 0] = np.nan
        return out

    position = ned_to_enu(("x", "y", "z"), ("xy_valid", "z_valid"))
    velocity = ned_to_enu(("vx", "vy", "vz"), ("v_xy_valid", "v_z_valid"))
    if position is None and velocity is None:
        raise LogError(f"{path}: {source} has neither x,y,z nor vx,vy,vz")
    stamps_ns = np.asarray(d["timestamp"], dtype=np.int64) * 1000
    return _track(stamps_ns, position, velocity, source, path)


def _field_names(fmt) -> set[str]:
    return {field[2] for field in fmt.fields}  # (type, array size, name)


# ------------------------------------------------------------------------------------- ROS
def _ros_message(msg, msgtype: str) -> tuple[int, np.ndarray, np.ndarray]:
    """(header stamp ns, position, velocity) of one message; NaN where the type has none."""
    nan = np.full(3, np.nan)
    if msgtype == TWIST:
        return 0, nan, _vec(msg.linear)
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    if msgtype == TWIST_STAMPED:
        return stamp, nan, _vec(msg.twist.linear)
    if msgtype == POSE_STAMPED:
        return stamp, _vec(msg.pose.position), nan
    pose = msg.pose.pose
    v = _vec(msg.twist.twist.linear)
    if msg.child_frame_id != msg.header.frame_id:  # the twist is in the body frame
        q = pose.orientation
        quat = np.array([q.x, q.y, q.z, q.w])
        if np.linalg.norm(quat) > 0:
            from scipy.spatial.transform import Rotation

            v = Rotation.from_quat(quat).apply(v)
        else:
            v = nan  # no orientation: the body-frame twist cannot be placed
    return stamp, _vec(pose.position), v


def _vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _ros_topic(path: Path, topics: dict[str, str], topic: str | None) -> str:
    """The topic to read from ``{topic: msgtype}`` by the module's rule."""
    usable = {k: v for k, v in topics.items() if v in ROS_TYPES}
    listing = ", ".join(f"{k} ({v})" for k, v in sorted(usable.items())) or "none"
    if topic is not None:
        if topic not in topics:
            raise LogError(f"{path}: no topic {topic!r}; usable topics: {listing}")
        if topic not in usable:
            raise LogError(f"{path}: topic {topic!r} is {topics[topic]}, not one of "
                           f"{', '.join(ROS_TYPES)}; usable topics: {listing}")
        return topic
    for msgtype in ROS_TYPES:
        of_type = sorted(k for k, v in usable.items() if v == msgtype)
        if of_type:
            return _choose(path, of_type, f"{msgtype} topics")
    raise LogError(f"{path}: no topic of type {', '.join(ROS_TYPES)} (topics: "
                   f"{', '.join(sorted(topics)) or 'none'})")


def _ros_track(path: Path, label: str, topic: str, msgtype: str, messages) -> Track:
    """A :class:`Track` from ``(bag time ns, message)`` pairs of one topic."""
    rows = [(t_ns, *_ros_message(msg, msgtype)) for t_ns, msg in messages]
    if not rows:
        raise LogError(f"{path}: no messages on topic {topic!r}")
    bag_ns = np.array([r[0] for r in rows], dtype=np.int64)
    header_ns = np.array([r[1] for r in rows], dtype=np.int64)
    stamps = header_ns if np.all(header_ns > 0) else bag_ns
    position = None if msgtype in (TWIST, TWIST_STAMPED) else np.array([r[2] for r in rows])
    velocity = None if msgtype == POSE_STAMPED else np.array([r[3] for r in rows])
    return _track(stamps, position, velocity, f"{label} topic {topic} ({msgtype})", path)


def _read_rosbag1(path: Path, topic: str | None) -> Track:
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        name = _ros_topic(path, topics, topic)
        conns = [c for c in reader.connections if c.topic == name]
        msgs = ((t, store.deserialize_ros1(raw, c.msgtype))
                for c, t, raw in reader.messages(connections=conns))
        return _ros_track(path, "ROS 1 bag", name, topics[name], msgs)


def _read_rosbag2(path: Path, topic: str | None) -> Track:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    if not path.is_dir() and path.suffix != ".db3":
        raise LogError(f"{path}: an SQLite file; a ROS 2 bag's storage file must end in .db3")
    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        name = _ros_topic(path, topics, topic)
        conns = [c for c in reader.connections if c.topic == name]
        msgs = ((t, store.deserialize_cdr(raw, c.msgtype))
                for c, t, raw in reader.messages(connections=conns))
        return _ros_track(path, "ROS 2 bag", name, topics[name], msgs)


# ------------------------------------------------------------------------------------ MCAP
def _read_mcap(path: Path, topic: str | None) -> Track:
    """An MCAP file: the project's flight log (JSON channels) or ROS 2 (CDR channels)."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            raise LogError(f"{path}: MCAP file without a summary (not closed properly?)")
        channels = summary.channels.values()
        if any(c.message_encoding == "json" and c.topic == FLIGHTLOG_TOPIC for c in channels):
            return _mcap_flightlog(path, reader, topic)
        schemas = summary.schemas
        topics = {c.topic: schemas[c.schema_id].name for c in channels
                  if c.message_encoding == "cdr" and c.schema_id in schemas}
        name = _ros_topic(path, topics, topic)
        return _mcap_ros2(path, reader, name, topics[name])


def _mcap_flightlog(path: Path, reader, topic: str | None) -> Track:
    if topic not in (None, FLIGHTLOG_TOPIC):
        raise LogError(f"{path}: a flight log's samples are on {FLIGHTLOG_TOPIC!r}, "
                       f"not {topic!r}")
    records = (json.loads(m.data) for _, _, m in reader.iter_messages(topics=[FLIGHTLOG_TOPIC]))
    return _flightlog_track(path, records, "flight log (MCAP)")


def _mcap_ros2(path: Path, reader, topic: str, msgtype: str) -> Track:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    msgs = ((m.log_time, store.deserialize_cdr(m.data, msgtype))
            for _, _, m in reader.iter_messages(topics=[topic]))
    return _ros_track(path, "ROS 2 MCAP", topic, msgtype, msgs)


def _read_flightlog_jsonl(path: Path, topic: str | None) -> Track:
    from autocomplete3d.flightlog import read_flightlog

    if topic not in (None, FLIGHTLOG_TOPIC):
        raise LogError(f"{path}: a flight log's samples are on {FLIGHTLOG_TOPIC!r}, "
                       f"not {topic!r}")
    records = (r for r in read_flightlog(path) if r.get("type") == "sample")
    return _flightlog_track(path, records, "flight log")


def _flightlog_track(path: Path, records, label: str) -> Track:
    rows = [(r["t"], r["position"], r["velocity"]) for r in records]
    if not rows:
        raise LogError(f"{path}: no sample records in the {label}")

    def column(i: int) -> np.ndarray:
        return np.array([[np.nan if v is None else v for v in r[i]] for r in rows], dtype=float)

    stamps_ns = np.round(np.array([r[0] for r in rows], dtype=float) * 1e9).astype(np.int64)
    return _track(stamps_ns, column(1), column(2), f"{label} {FLIGHTLOG_TOPIC}", path)
