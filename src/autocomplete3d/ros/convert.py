"""Pure conversions between ROS 1 messages and the assistant's values (no master, no rospy).

Frames follow REP-103 / REP-105: the world is ENU (x east, y north, z up); the body is FLU
(x forward, y left, z up). A ``nav_msgs/Odometry`` carries its pose in ``header.frame_id``
(the world) and its twist in ``child_frame_id`` (the body), so the world velocity is the
orientation times the twist. The assistant's :class:`Command` is a body velocity in the
vehicle's heading frame (rotated from the world by yaw only, as the AR.Drone's ``cmd_vel``).

Functions that build messages take the message classes as arguments, so this module imports
no ROS package; :mod:`autocomplete3d.ros.node` passes them in.

The vehicle types are imported here, and only here, in this package.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from autocomplete3d.vehicle import (
    TUM_SIMULATOR,
    Command,
    VehicleParams,
    VehicleState,
    body_from_world,
    command_from_world_velocity,
    world_from_body,
)

__all__ = [
    "Command", "VehicleParams", "VehicleState", "TUM_SIMULATOR", "command_from_world_velocity",
    "JoyMapping", "rotation_from_quaternion", "yaw_from_quaternion", "quaternion_from_yaw",
    "state_from_pose_twist", "state_from_odometry", "state_from_pose_velocity",
    "command_from_twist", "twist_from_command", "command_from_joy", "joy_answers",
    "line_strip_marker", "delete_marker", "state_json", "ROS_STATE_NAMES",
]

#: The state the node reports for each assistant state: the input-loss failsafe (hover) is
#: reported as MANUAL (the pilot has the vehicle back as soon as input returns), with
#: ``"hover": true`` beside it.
ROS_STATE_NAMES: dict[str, str] = {"manual": "MANUAL", "suggesting": "SUGGESTING",
                                   "autopilot": "AUTOPILOT", "hover": "MANUAL"}


def _xyz(v: Any) -> np.ndarray:
    return np.array([float(v.x), float(v.y), float(v.z)])


def _quat(q: Any) -> np.ndarray:
    return np.array([float(q.x), float(q.y), float(q.z), float(q.w)])


def rotation_from_quaternion(q_xyzw: Sequence[float]) -> np.ndarray:
    """(3, 3) world_from_body rotation of a quaternion ``(x, y, z, w)`` (normalised here);
    ValueError for a zero or non-finite one."""
    q = np.asarray(q_xyzw, dtype=float)
    n = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
    if not (math.isfinite(n) and n > 1e-9):
        raise ValueError(f"orientation must be a finite non-zero quaternion (x, y, z, w), "
                         f"got {q.tolist()}")
    return Rotation.from_quat(q / n).as_matrix()


def yaw_from_quaternion(q_xyzw: Sequence[float]) -> float:
    """Heading (rad, anticlockwise from world x) of the body x axis of a quaternion."""
    r = rotation_from_quaternion(q_xyzw)
    return math.atan2(r[1, 0], r[0, 0])


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` rad about world z."""
    h = 0.5 * float(yaw)
    return (0.0, 0.0, math.sin(h), math.cos(h))


def state_from_pose_twist(t: float, position: Sequence[float], q_xyzw: Sequence[float],
                          linear: Sequence[float], angular: Sequence[float], *,
                          twist_in_body: bool) -> VehicleState:
    """The :class:`VehicleState` at ``t`` s from a pose (world ENU, m) and a twist (m/s,
    rad/s): in the body (``twist_in_body``, as Odometry's) or with linear velocity in the
    world (MAVROS ``velocity_local``). The angular velocity is the body's either way; its world
    z component is the yaw rate."""
    r = rotation_from_quaternion(q_xyzw)
    lin = np.asarray(linear, dtype=float)
    v_world = r @ lin if twist_in_body else lin
    w_world = r @ np.asarray(angular, dtype=float)
    return VehicleState(t=float(t), position=np.asarray(position, dtype=float),
                        velocity=v_world, yaw=math.atan2(r[1, 0], r[0, 0]),
                        yaw_rate=float(w_world[2]))


def _stamp(header: Any) -> float:
    s = header.stamp
    return float(s.secs) + 1e-9 * float(s.nsecs)


def state_from_odometry(msg: Any) -> VehicleState:
    """A ``nav_msgs/Odometry`` (pose in the world, twist in ``child_frame_id``, the body)."""
    p = msg.pose.pose
    tw = msg.twist.twist
    return state_from_pose_twist(_stamp(msg.header), _xyz(p.position), _quat(p.orientation),
                                 _xyz(tw.linear), _xyz(tw.angular), twist_in_body=True)


def state_from_pose_velocity(pose: Any, velocity: Any) -> VehicleState:
    """A ``geometry_msgs/PoseStamped`` with a ``TwistStamped`` whose linear velocity is in the
    world (MAVROS ``local_position/pose`` + ``velocity_local``); time from the pose."""
    p = pose.pose
    tw = velocity.twist
    return state_from_pose_twist(_stamp(pose.header), _xyz(p.position), _quat(p.orientation),
                                 _xyz(tw.linear), _xyz(tw.angular), twist_in_body=False)


def command_from_twist(msg: Any) -> Command:
    """A body FLU ``geometry_msgs/Twist`` (m/s; ``angular.z`` rad/s) as a :class:`Command`;
    ValueError for a non-finite value."""
    return Command(vx=float(msg.linear.x), vy=float(msg.linear.y), vz=float(msg.linear.z),
                   yaw_rate=float(msg.angular.z))


def twist_from_command(cmd: Command, twist_cls: Any, yaw: float | None = None) -> Any:
    """The ``Twist`` of a command: body FLU (``yaw`` None), or its world ENU velocity at
    heading ``yaw`` rad (MAVROS setpoints); ``angular.z`` is the yaw rate either way."""
    msg = twist_cls()
    v = (np.array([cmd.vx, cmd.vy, cmd.vz]) if yaw is None
         else world_from_body([cmd.vx, cmd.vy, cmd.vz], float(yaw)))
    msg.linear.x, msg.linear.y, msg.linear.z = (float(x) for x in v)
    msg.angular.z = float(cmd.yaw_rate)
    return msg


def body_twist_from_state(state: VehicleState) -> np.ndarray:
    """(3,) the state's world velocity in its heading frame (m/s)."""
    return body_from_world(state.velocity, state.yaw)


@dataclass(frozen=True)
class JoyMapping:
    """Which ``sensor_msgs/Joy`` axes and buttons fly the vehicle.

    The default is a gamepad in Mode 2 as the ROS ``joy`` driver reports an Xbox-style pad
    (it gives up and left as positive, so no sign changes): the left stick's horizontal axis
    (0) is the yaw rate (left turns left), its vertical axis (1) the climb rate, the right
    stick's horizontal axis (3) the sideways velocity (left is +y) and its vertical axis (4)
    the forward velocity. A deflection of 1 asks for the vehicle's limit. Button 0 (A)
    accepts the suggestion on offer, button 1 (B) rejects it, each on being pressed (not
    while held). ``scale_*`` multiply an axis (-1 flips it). The driver's own ``deadzone``
    parameter does the dead zone.
    """

    axis_forward: int = 4
    axis_left: int = 3
    axis_up: int = 1
    axis_yaw: int = 0
    scale_forward: float = 1.0
    scale_left: float = 1.0
    scale_up: float = 1.0
    scale_yaw: float = 1.0
    button_accept: int = 0
    button_reject: int = 1

    def __post_init__(self) -> None:
        for name in ("axis_forward", "axis_left", "axis_up", "axis_yaw", "button_accept",
                     "button_reject"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("scale_forward", "scale_left", "scale_up", "scale_yaw"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if self.button_accept == self.button_reject:
            raise ValueError(f"button_accept and button_reject must differ, both are "
                             f"{self.button_accept}")


def command_from_joy(axes: Sequence[float], mapping: JoyMapping, params: VehicleParams
                     ) -> Command:
    """The :class:`Command` of a Joy message's ``axes`` (each in [-1, 1], clipped) under
    ``mapping``, scaled by the vehicle's limits. ValueError if an axis the mapping uses is
    missing or not finite."""
    a = np.asarray(axes, dtype=float).reshape(-1)

    def axis(i: int, scale: float) -> float:
        if i >= len(a):
            raise ValueError(f"Joy message has {len(a)} axes; the mapping reads axis {i}")
        v = float(a[i])
        if not math.isfinite(v):
            raise ValueError(f"Joy axis {i} is not finite: {v!r}")
        return min(max(scale * v, -1.0), 1.0)

    m, p = mapping, params
    return Command(vx=axis(m.axis_forward, m.scale_forward) * p.max_horizontal_speed_mps,
                   vy=axis(m.axis_left, m.scale_left) * p.max_horizontal_speed_mps,
                   vz=axis(m.axis_up, m.scale_up) * p.max_vertical_speed_mps,
                   yaw_rate=axis(m.axis_yaw, m.scale_yaw) * p.max_yaw_rate_radps)


def joy_answers(previous: Sequence[int] | None, buttons: Sequence[int], mapping: JoyMapping
                ) -> tuple[bool, bool]:
    """``(accept, reject)``: whether the accept / reject button went down between the
    ``previous`` buttons (``None``: none seen yet, so nothing is pressed) and ``buttons``."""
    def down(b: Sequence[int] | None, i: int) -> bool:
        return b is not None and i < len(b) and bool(b[i])

    return (down(buttons, mapping.button_accept) and not down(previous, mapping.button_accept),
            down(buttons, mapping.button_reject) and not down(previous, mapping.button_reject))


#: RGBA of the markers: the suggestion amber, the completion green.
SUGGESTION_RGBA = (1.0, 0.7, 0.1, 0.9)
COMPLETION_RGBA = (0.1, 0.9, 0.3, 1.0)


def line_strip_marker(path: Any, marker_cls: Any, point_cls: Any, *, frame_id: str,
                      stamp: Any, ns: str, marker_id: int = 0,
                      rgba: tuple[float, float, float, float] = SUGGESTION_RGBA,
                      width_m: float = 0.05) -> Any:
    """A ``visualization_msgs/Marker`` LINE_STRIP through ``path`` (m, 3) m in ``frame_id``
    (the world); ValueError for a path that is not (m >= 2, 3) and finite."""
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"a marker path must be finite with shape (m >= 2, 3), got {p.shape}")
    m = marker_cls()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns, m.id = ns, int(marker_id)
    m.type, m.action = marker_cls.LINE_STRIP, marker_cls.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = float(width_m)
    m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in rgba)
    m.points = [point_cls(x=float(x), y=float(y), z=float(z)) for x, y, z in p]
    return m


def delete_marker(marker_cls: Any, *, frame_id: str, stamp: Any, ns: str,
                  marker_id: int = 0) -> Any:
    """The Marker that removes marker ``ns``/``marker_id``."""
    m = marker_cls()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns, m.id = ns, int(marker_id)
    m.type, m.action = marker_cls.LINE_STRIP, marker_cls.DELETE
    m.pose.orientation.w = 1.0
    return m


def state_json(t: float, assistant_state: str, suggestion: Any = None, *,
               event: Any = None, hover_reason: str | None = None, status: Any = None) -> str:
    """The JSON of ``/autocomplete3d/state``: ``state`` (MANUAL / SUGGESTING / AUTOPILOT),
    ``suggestion`` (``{"shape", "probability", "probabilities", "reliable"}`` or null),
    ``t`` (s, the pipeline's time), ``assistant_state`` (also ``hover``), ``hover`` (whether the
    vehicle is told to hover, and ``hover_reason``), the latest ``event`` (kind, reason, t)
    and, given a :class:`~autocomplete3d.ui.status.HudStatus`, ``status``: the fly page's HUD
    lines in words (headline, detail, notice, the offer's triggering confidence)."""
    name = str(getattr(assistant_state, "value", assistant_state))
    sug = None
    if suggestion is not None:
        shape = str(getattr(suggestion.shape, "value", suggestion.shape))
        probs = {str(k): round(float(v), 4) for k, v in suggestion.probabilities.items()}
        sug = {"shape": shape, "probability": probs.get(shape), "probabilities": probs,
               "reliable": bool(suggestion.reliable)}
    hover = name == "hover" or hover_reason is not None
    d: dict[str, Any] = {"state": ROS_STATE_NAMES.get(name, name.upper()), "suggestion": sug,
                         "t": round(float(t), 4), "assistant_state": name, "hover": hover}
    if hover:
        d["hover_reason"] = hover_reason or "no pilot input"
    if event is not None:
        d["event"] = {"kind": str(getattr(event.kind, "value", event.kind)),
                      "reason": event.reason, "t": round(float(event.t), 4)}
    if status is not None:
        d["status"] = {k: (round(v, 4) if isinstance(v, float) else v)
                       for k, v in asdict(status).items()}
    return json.dumps(d)
