"""``autocomplete3d ros``: the assistant as a rospy node between the pilot and the vehicle.

Inputs (topic names from the preset, see :mod:`autocomplete3d.ros.presets`, each overridable
by a private parameter such as ``_state_odom:=/odom``): the pilot's command (``Twist``, body
FLU, or ``Joy`` with :class:`~autocomplete3d.ros.convert.JoyMapping`), the vehicle's state
(``Odometry``, or MAVROS's ``PoseStamped`` + ``TwistStamped``), and accept / reject
(``std_msgs/Bool`` or the Joy buttons). MAVROS converts ENU <-> NED (and FLU <-> FRD) on its
side; this node speaks world ENU and body FLU only.

Every ``1 / rate`` s a timer steps the :class:`~autocomplete3d.assistant.Assistant` on the
latest vehicle state, at that state's **header time** (nothing in the pipeline reads a clock),
with the pilot's latest command if one arrived since the last step (``None`` otherwise: the
assistant's own input-loss failsafe then hovers after ``input_timeout_s`` of state time). It
publishes the command every tick, so MAVROS gets the continuous setpoint stream PX4's OFFBOARD
mode needs (a tick whose state has not advanced repeats the last command). While the assistant
passes the pilot's command through unchanged (MANUAL or SUGGESTING, no blend), a new pilot
message is forwarded at once, so manual flight has no added tick of delay; anything the
assistant changes (a blend, the autopilot, hover) waits for the next step.

The node's clock (``rospy.get_time``) is used only by its watchdog: no vehicle state for
``state_timeout_s`` -> hover (a warning says which topic is silent), and for the state topic's
heartbeat (>= 1 Hz, and on every change). Fits run in the assistant's background thread
(``synchronous=False``), so no tick waits for one.

Outputs: the command; ``/autocomplete3d/state`` (latched JSON,
:func:`~autocomplete3d.ros.convert.state_json`); the suggestion's preview and the completion
being flown as latched LINE_STRIP markers in the world frame. The session is recorded as a
ROS 1 bag (``rosbag``): ``/autocomplete3d/odom`` (``Odometry``, the state stepped on, twist
in the body), ``/autocomplete3d/pilot`` (``Twist``, the pilot's command, body FLU),
``/autocomplete3d/cmd`` (``Twist``, the command sent, body FLU) and ``/autocomplete3d/state``
(``String``), each at the pipeline's time.

SIGINT / SIGTERM: the node commands hover once, closes the recording and exits 0.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import threading
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import numpy as np

from autocomplete3d.ros.convert import (
    COMPLETION_RGBA,
    SUGGESTION_RGBA,
    Command,
    JoyMapping,
    VehicleState,
    body_twist_from_state,
    command_from_joy,
    command_from_twist,
    delete_marker,
    joy_answers,
    line_strip_marker,
    quaternion_from_yaw,
    state_from_odometry,
    state_from_pose_velocity,
    state_json,
    twist_from_command,
)
from autocomplete3d.ros.env import import_ros
from autocomplete3d.ros.presets import CommandFrame, NodePreset, Topics, preset
from autocomplete3d.ui.status import StatusTracker

__all__ = ["NodeConfig", "AssistantNode", "BagRecorder", "run", "master_reachable"]

logger = logging.getLogger("autocomplete3d.ros")

#: What the master must list for each input topic the node reads.
INPUT_TYPES: dict[str, str] = {
    "pilot_twist": "geometry_msgs/Twist",
    "pilot_joy": "sensor_msgs/Joy",
    "state_odom": "nav_msgs/Odometry",
    "state_pose": "geometry_msgs/PoseStamped",
    "state_velocity": "geometry_msgs/TwistStamped",
    "accept": "std_msgs/Bool",
}

#: How often the node looks again at the master's topic types, s (node clock).
TYPE_CHECK_INTERVAL_S = 2.0


@dataclass(frozen=True)
class NodeConfig:
    """Settings of the node (SI units).

    Parameters
    ----------
    preset : the setup (topics, vehicle limits, slowest rate).
    topics : the topics, the preset's with any overrides.
    rate_hz : step and command rate, Hz (at least the preset's ``min_rate_hz``).
    state_timeout_s : no vehicle state for this long (node clock) -> hover, s.
    input_timeout_s : the assistant's pilot-input timeout (state time), s.
    joy : the Joy mapping.
    record_path : the bag to write, or ``None``.
    """

    preset: NodePreset
    topics: Topics
    rate_hz: float = 50.0
    state_timeout_s: float = 0.5
    input_timeout_s: float = 0.5
    joy: JoyMapping = JoyMapping()
    record_path: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate_hz", check_rate(self.preset, self.rate_hz))
        for name in ("state_timeout_s", "input_timeout_s"):
            v = float(getattr(self, name))
            if not (v == v and 0.0 < v < 1e6):
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)


def check_rate(ps: NodePreset, rate_hz: float) -> float:
    """``rate_hz`` as a float if the preset accepts it; ValueError naming the range otherwise."""
    r = float(rate_hz)
    if not (ps.min_rate_hz <= r <= 1000.0):  # also false for NaN
        raise ValueError(f"--rate must be in [{ps.min_rate_hz:g}, 1000] Hz for the "
                         f"{ps.name.value} preset, got {rate_hz!r}")
    return r


class BagRecorder:
    """The session as a ROS 1 bag (see the module docstring for its topics)."""

    def __init__(self, ros: Any, path: str | Path, topics: Topics) -> None:
        self._ros = ros
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._bag = ros.rosbag.Bag(str(self.path), "w")
        self._topics = topics
        self._lock = threading.Lock()
        self.messages = 0

    def _write(self, topic: str, msg: Any, t: float) -> None:
        with self._lock:
            if self._bag is None:
                return
            self._bag.write(topic, msg, t=self._ros.rospy.Time.from_sec(max(t, 0.0)))
            self.messages += 1

    def step(self, t: float, state: VehicleState, pilot: Command | None, cmd: Command) -> None:
        """One step: the state at ``t`` s, the pilot's command (if any) and the command sent."""
        g, n = self._ros.geometry_msgs, self._ros.nav_msgs
        odom = n.Odometry()
        odom.header.stamp = self._ros.rospy.Time.from_sec(max(t, 0.0))
        odom.header.frame_id = self._topics.world_frame
        odom.child_frame_id = self._topics.body_frame
        p = odom.pose.pose
        p.position.x, p.position.y, p.position.z = (float(x) for x in state.position)
        (p.orientation.x, p.orientation.y, p.orientation.z,
         p.orientation.w) = quaternion_from_yaw(state.yaw)
        vb = body_twist_from_state(state)
        tw = odom.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z = (float(x) for x in vb)
        tw.angular.z = float(state.yaw_rate)
        self._write("/autocomplete3d/odom", odom, t)
        if pilot is not None:
            self._write("/autocomplete3d/pilot", twist_from_command(pilot, g.Twist), t)
        self._write("/autocomplete3d/cmd", twist_from_command(cmd, g.Twist), t)

    def state(self, t: float, text: str) -> None:
        """A state JSON published at ``t`` s."""
        self._write("/autocomplete3d/state", self._ros.std_msgs.String(data=text), t)

    def close(self) -> None:
        with self._lock:
            if self._bag is not None:
                self._bag.close()
                self._bag = None


class AssistantNode:
    """The node's subscriptions, timer and publications round one :class:`Assistant`.

    Built after ``rospy.init_node``; :meth:`close` stops it (hover once, recording closed).
    """

    def __init__(self, ros: Any, config: NodeConfig, assistant: Any,
                 recorder: BagRecorder | None = None) -> None:
        self.ros = ros
        self.config = config
        self.assistant = assistant
        self.status = StatusTracker.for_pipeline(assistant)  # the fly page's HUD lines
        self.recorder = recorder
        self.params = config.preset.vehicle
        tp = config.topics
        rospy, g = ros.rospy, ros.geometry_msgs
        self._lock = threading.Lock()      # inputs
        self._pub_lock = threading.Lock()  # order of command publications
        self._state: VehicleState | None = None
        self._state_rx: float | None = None  # node clock at the last state message
        self._pose: Any = None
        self._velocity: Any = None
        self._pilot: Command | None = None
        self._pilot_seq = 0
        self._forwarded_seq = 0
        self._passthrough = False
        self._accept = self._reject = False
        self._joy_buttons: list[int] | None = None
        self._t_last: float | None = None
        self._last_cmd = Command.hover()
        self._held = Command.hover()
        self._last_yaw = 0.0
        self._out: Any = None
        self._stale_since: float | None = None
        self._state_key: Any = None
        self._state_pub_at = -1e18
        self._last_event: Any = None
        self._shown_suggestion: Any = None
        self._shown_completion: Any = None
        self._type_check_at = -1e18
        self._type_errors: set[str] = set()
        self.dropped: dict[str, int] = {}
        self.steps = 0
        self._t0 = rospy.get_time()
        self._closed = False

        self.pub_cmd = rospy.Publisher(tp.command, g.Twist, queue_size=10)
        self.pub_state = rospy.Publisher(tp.state, ros.std_msgs.String, queue_size=10, latch=True)
        self.pub_suggestion = rospy.Publisher(tp.suggestion, ros.visualization_msgs.Marker,
                                              queue_size=2, latch=True)
        self.pub_completion = rospy.Publisher(tp.completion, ros.visualization_msgs.Marker,
                                              queue_size=2, latch=True)
        self._subs = []
        sub = self._subs.append
        if tp.pilot_twist:
            sub(rospy.Subscriber(tp.pilot_twist, g.Twist, self._on_twist, queue_size=10,
                                 tcp_nodelay=True))
        if tp.pilot_joy:
            sub(rospy.Subscriber(tp.pilot_joy, ros.sensor_msgs.Joy, self._on_joy, queue_size=10,
                                 tcp_nodelay=True))
        if tp.state_odom:
            sub(rospy.Subscriber(tp.state_odom, ros.nav_msgs.Odometry, self._on_odom,
                                 queue_size=5, tcp_nodelay=True))
        else:
            sub(rospy.Subscriber(tp.state_pose, g.PoseStamped, self._on_pose, queue_size=5,
                                 tcp_nodelay=True))
            sub(rospy.Subscriber(tp.state_velocity, g.TwistStamped, self._on_velocity,
                                 queue_size=5, tcp_nodelay=True))
        sub(rospy.Subscriber(tp.accept, ros.std_msgs.Bool, self._on_accept, queue_size=5))
        self._publish_markers(None, None, 0.0)
        self._publish_state(0.0, force=True)
        self._timer = rospy.Timer(rospy.Duration(1.0 / config.rate_hz), self._tick)

    # ------------------------------------------------------------------ inputs
    def _drop(self, topic: str, exc: Exception) -> None:
        n = self.dropped.get(topic, 0) + 1
        self.dropped[topic] = n
        if n == 1 or n % 100 == 0:
            self.ros.rospy.logwarn("dropped a bad message on %s (%d so far): %s", topic, n, exc)

    def _on_pilot(self, cmd: Command) -> None:
        with self._lock:
            self._pilot = cmd
            self._pilot_seq += 1
            seq = self._pilot_seq
            forward = self._passthrough
            yaw = self._last_yaw
        if forward:  # the assistant passes the pilot through: no need to wait for a tick
            with self._pub_lock:
                self._send(cmd, yaw)
                self._forwarded_seq = seq

    def _on_twist(self, msg: Any) -> None:
        try:
            cmd = command_from_twist(msg)
        except ValueError as exc:
            self._drop(self.config.topics.pilot_twist, exc)
            return
        self._on_pilot(cmd)

    def _on_joy(self, msg: Any) -> None:
        try:
            cmd = command_from_joy(msg.axes, self.config.joy, self.params)
        except ValueError as exc:
            self._drop(self.config.topics.pilot_joy, exc)
            return
        with self._lock:
            accept, reject = joy_answers(self._joy_buttons, msg.buttons, self.config.joy)
            self._joy_buttons = list(msg.buttons)
            self._accept |= accept
            self._reject |= reject
        self._on_pilot(cmd)

    def _on_accept(self, msg: Any) -> None:
        with self._lock:
            if msg.data:
                self._accept = True
            else:
                self._reject = True

    def _set_state(self, state: VehicleState) -> None:
        with self._lock:
            self._state = state
            self._state_rx = self.ros.rospy.get_time()

    def _on_odom(self, msg: Any) -> None:
        try:
            state = state_from_odometry(msg)
        except ValueError as exc:
            self._drop(self.config.topics.state_odom, exc)
            return
        self._set_state(state)

    def _on_pose(self, msg: Any) -> None:
        self._pose = msg
        if self._velocity is not None:
            try:
                state = state_from_pose_velocity(msg, self._velocity)
            except ValueError as exc:
                self._drop(self.config.topics.state_pose, exc)
                return
            self._set_state(state)

    def _on_velocity(self, msg: Any) -> None:
        self._velocity = msg

    # ------------------------------------------------------------------ outputs
    def _send(self, cmd: Command, yaw: float) -> None:
        world = self.config.topics.command_frame is CommandFrame.WORLD
        self.pub_cmd.publish(twist_from_command(cmd, self.ros.geometry_msgs.Twist,
                                                yaw if world else None))

    def _publish_markers(self, suggestion: Any, completion: Any, t: float) -> None:
        ros, tp = self.ros, self.config.topics
        m, pt = ros.visualization_msgs.Marker, ros.geometry_msgs.Point
        stamp = ros.rospy.Time.from_sec(max(t, 0.0))
        for pub, ns, path, shown, rgba in (
                (self.pub_suggestion, "autocomplete3d/suggestion",
                 None if suggestion is None else suggestion.preview, self._shown_suggestion,
                 SUGGESTION_RGBA),
                (self.pub_completion, "autocomplete3d/completion", completion,
                 self._shown_completion, COMPLETION_RGBA)):
            if path is shown and t > 0.0:
                continue
            if path is None or len(path) < 2:
                pub.publish(delete_marker(m, frame_id=tp.world_frame, stamp=stamp, ns=ns))
            else:
                pub.publish(line_strip_marker(path, m, pt, frame_id=tp.world_frame, stamp=stamp,
                                              ns=ns, rgba=rgba))
        self._shown_suggestion = None if suggestion is None else suggestion.preview
        self._shown_completion = completion

    def _publish_state(self, t: float, force: bool = False, hover_reason: str | None = None
                       ) -> None:
        out = self._out
        st = "manual" if out is None else out.state
        sug = None if out is None else out.suggestion
        hud = self.status.status(t)
        key = (str(st), None if sug is None else (str(sug.shape), id(sug.preview)),
               hover_reason, id(self._last_event), hud.headline, hud.notice)
        now = self.ros.rospy.get_time()
        if not force and key == self._state_key and now - self._state_pub_at < 0.5:
            return
        text = state_json(t, st, sug, event=self._last_event, hover_reason=hover_reason,
                          status=hud)
        self.pub_state.publish(self.ros.std_msgs.String(data=text))
        self._state_key, self._state_pub_at = key, now
        if self.recorder is not None:
            self.recorder.state(t, text)

    # ------------------------------------------------------------------ the tick
    def _check_types(self, now: float, at_start: bool = False) -> None:
        """Compare the master's types of the input topics with what the node reads."""
        if not at_start and now - self._type_check_at < TYPE_CHECK_INTERVAL_S:
            return
        self._type_check_at = now
        try:
            published = dict(self.ros.rospy.get_published_topics())
        except Exception as exc:  # noqa: BLE001 - the master going away is reported, not fatal
            self.ros.rospy.logwarn("cannot list the master's topics: %s", exc)
            return
        for problem in type_problems(self.config.topics, published):
            if at_start:
                raise ValueError(problem)
            if problem not in self._type_errors:
                self._type_errors.add(problem)
                self.ros.rospy.logerr(problem)

    def _state_topics(self) -> str:
        tp = self.config.topics
        if tp.state_odom:
            return f"{tp.state_odom} (nav_msgs/Odometry)"
        return (f"{tp.state_pose} (geometry_msgs/PoseStamped) and {tp.state_velocity} "
                f"(geometry_msgs/TwistStamped)")

    def _tick(self, _event: Any = None) -> None:
        if self._closed:
            return
        try:
            self._tick_inner()
        except Exception as exc:  # noqa: BLE001 - one bad tick must not end the node
            self.ros.rospy.logerr("tick failed: %s: %s", type(exc).__name__, exc)
            with self._pub_lock:
                self._send(Command.hover(), self._last_yaw)

    def _tick_inner(self) -> None:
        rospy = self.ros.rospy
        now = rospy.get_time()
        self._check_types(now)
        with self._lock:
            state, rx = self._state, self._state_rx
            since = now - (self._t0 if rx is None else rx)
            stale = state is None or since > self.config.state_timeout_s
            if stale:
                self._passthrough = False
            fresh = not stale and (self._t_last is None or state.t > self._t_last)
            if fresh:
                pilot, seq = self._pilot, self._pilot_seq
                accept, reject = self._accept, self._reject
                self._pilot = None
                self._accept = self._reject = False
        if stale:
            if since > self.config.state_timeout_s:
                reason = (f"no vehicle state on {self._state_topics()} for {since:.1f} s")
                if self._stale_since is None:
                    self._stale_since = now
                    pubs = self._state_publishers()
                    rospy.logwarn("%s (publishers: %s): commanding hover", reason,
                                  pubs or "none")
                with self._pub_lock:
                    self._last_cmd = Command.hover()
                    self._send(self._last_cmd, self._last_yaw)
                self._publish_state(self._t_last or 0.0, hover_reason=reason)
            return
        if self._stale_since is not None:
            rospy.loginfo("vehicle state is back after %.1f s", now - self._stale_since)
            self._stale_since = None
        if not fresh:  # no newer state: repeat the command (a continuous setpoint stream)
            with self._pub_lock:
                self._send(self._last_cmd, self._last_yaw)
            return
        out = self.assistant.step(state.t, pilot, state, accept=accept, reject=reject)
        self.steps += 1
        self._t_last = state.t
        self._out = out
        self.status.step(state.t, out, state.position, float(np.linalg.norm(state.velocity)))
        if pilot is not None:
            self._held = pilot  # the assistant holds the last pilot command likewise
        through = (str(out.state) in ("manual", "suggesting") and out.command == self._held)
        with self._lock:
            self._passthrough = through
            self._last_yaw = state.yaw
        with self._pub_lock:
            self._last_cmd = out.command
            if not (through and self._forwarded_seq > seq):  # else a newer pilot msg is out
                self._send(out.command, state.yaw)
        for ev in out.events:
            self._last_event = ev
            rospy.loginfo("t=%.2f %s: %s -> %s: %s", ev.t, ev.kind, ev.state_from,
                          ev.state_to, ev.reason)
        self._publish_markers(out.suggestion, out.completion, state.t)
        self._publish_state(state.t)
        if self.recorder is not None:
            self.recorder.step(state.t, state, pilot, out.command)

    def _state_publishers(self) -> str:
        tp = self.config.topics
        names = [tp.state_odom] if tp.state_odom else [tp.state_pose, tp.state_velocity]
        try:
            pubs = dict(self.ros.rospy.get_published_topics())
        except Exception:  # noqa: BLE001
            return "unknown"
        return ", ".join(f"{n} as {pubs[n]}" for n in names if n in pubs)

    def close(self) -> None:
        """Stop ticking, command hover once, unsubscribe, close the recording."""
        if self._closed:
            return
        self._closed = True
        self._timer.shutdown()
        for s in self._subs:
            s.unregister()
        with self._pub_lock:
            self._send(Command.hover(), self._last_yaw)
        if self.recorder is not None:
            self.recorder.close()
        close = getattr(self.assistant, "close", None)
        if close is not None:
            close()


def type_problems(topics: Topics, published: dict[str, str]) -> list[str]:
    """Sentences for each input topic the master lists with another type than the node
    reads (``published``: topic -> type)."""
    out = []
    for f in fields(topics):
        want = INPUT_TYPES.get(f.name)
        name = getattr(topics, f.name)
        if want and name and name in published and published[name] != want:
            out.append(f"topic {name} is published as {published[name]}, but the node reads "
                       f"it as {want} ({f.name}); point _{f.name}:=TOPIC at a {want} topic")
    return out


def master_reachable(uri: str | None, timeout_s: float = 3.0) -> str:
    """The master's URI if a TCP connection to it opens within ``timeout_s``; ValueError
    saying what to do otherwise (rospy itself would wait for the master forever)."""
    if not uri:
        raise ValueError("ROS_MASTER_URI is not set: start roscore and export "
                         "ROS_MASTER_URI=http://HOST:11311")
    u = urlparse(uri)
    if not u.hostname or not u.port:
        raise ValueError(f"ROS_MASTER_URI={uri!r} is not http://HOST:PORT")
    try:
        with socket.create_connection((u.hostname, u.port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise ValueError(f"no ROS master at ROS_MASTER_URI={uri} ({exc}): start roscore") from None
    return uri


def _params(rospy: Any, cls: Any, base: Any, prefix: str = "") -> Any:
    """``base`` with the fields the node's private parameters set (``~<prefix><field>``)."""
    values = {}
    for f in fields(cls):
        name = f"~{prefix}{f.name}"
        if rospy.has_param(name):
            values[f.name] = rospy.get_param(name)
    return replace(base, **values) if values else base


def _scene(path: str | None) -> Any:
    if path is None:
        return None
    from autocomplete3d.sim.world import Scene

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ValueError(f"--scene {path}: {exc.strerror or exc}") from None
    try:
        return Scene.from_json(text)
    except ValueError as exc:
        raise ValueError(f"--scene {path}: {exc}") from None


def run(preset_name: str = "tum_simulator", rate_hz: float = 50.0, scene: str | None = None,
        model: str | None = None, record: str | None = None,
        ros_args: tuple[str, ...] = ()) -> int:
    """Run the node until SIGINT / SIGTERM or the ROS shutdown; 0 on a clean exit.

    Raises ValueError (the CLI's one-line error, exit 2) when ROS is not installed, no master
    answers, a parameter or topic is wrong, or the scene file cannot be used.
    """
    ps = preset(preset_name)
    check_rate(ps, rate_hz)
    scene_obj = _scene(scene)
    ros = import_ros(with_rosbag=record is not None)
    master_reachable(os.environ.get("ROS_MASTER_URI"))
    rospy = ros.rospy
    rospy.init_node("autocomplete3d", argv=["autocomplete3d", *ros_args], disable_signals=True)
    topics = ps.topics.overridden({f.name: rospy.get_param(f"~{f.name}")
                                   for f in fields(Topics) if rospy.has_param(f"~{f.name}")})
    joy = _params(rospy, JoyMapping, JoyMapping(), "joy_")
    config = NodeConfig(preset=ps, topics=topics, rate_hz=rate_hz,
                        state_timeout_s=rospy.get_param("~state_timeout_s", 0.5),
                        input_timeout_s=rospy.get_param("~input_timeout_s", 0.5), joy=joy,
                        record_path=record)
    probe = type_problems(topics, dict(rospy.get_published_topics()))
    if probe:
        raise ValueError(probe[0])

    from autocomplete3d.assistant import Assistant, AssistantConfig

    recogniser = None
    if model is not None:
        from autocomplete3d.classify.classifier import MotionClassifier
        from autocomplete3d.recognise import Recogniser

        recogniser = Recogniser(MotionClassifier.load(model))
    assistant = Assistant(ps.vehicle, scene=scene_obj, recogniser=recogniser,
                          config=AssistantConfig(synchronous=False,
                                                 input_timeout_s=config.input_timeout_s))
    if scene_obj is None or not scene_obj.primitives:
        rospy.logwarn("no --scene: no obstacle is known, so completions are offered without a "
                      "clearance check against known obstacles (only against the obstacle "
                      "estimated from the fit, and the altitude floor)")
    recorder = BagRecorder(ros, record, topics) if record is not None else None
    stop = threading.Event()

    def _stop(signum: int, _frame: Any) -> None:
        stop.set()

    old = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    node = AssistantNode(ros, config, assistant, recorder)
    src = topics.pilot_twist or topics.pilot_joy
    rospy.loginfo("autocomplete3d %s node: pilot %s, state %s, command %s (%s frame) at %g Hz"
                  "%s", ps.name.value, " + ".join(x for x in (topics.pilot_twist,
                                                                topics.pilot_joy) if x) or src,
                  node._state_topics(), topics.command, topics.command_frame.value,
                  config.rate_hz, f", recording {record}" if record else "")
    try:
        while not stop.wait(0.2):
            if rospy.is_shutdown():
                break
    finally:
        node.close()
        rospy.signal_shutdown("autocomplete3d ros: stopped")
        for s, h in old.items():
            signal.signal(s, h)
    rospy.loginfo("stopped after %d steps%s", node.steps,
                  f"; recorded {recorder.messages} messages in {record}" if recorder else "")
    return 0


def default_record_path(preset_name: str, directory: str = "recordings") -> str:
    """``recordings/ros-<preset>-<local date and time>.bag`` (the name's only clock read)."""
    return str(Path(directory) / f"ros-{preset_name}-{time.strftime('%Y%m%d-%H%M%S')}.bag")
