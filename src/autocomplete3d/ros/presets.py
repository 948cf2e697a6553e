"""The topics of each vehicle setup, as a frozen value; ROS private parameters override them.

Two presets:

* ``tum_simulator`` (the thesis's AR.Drone in Gazebo): the pilot's ``geometry_msgs/Twist`` on
  ``/pilot/cmd_vel`` (body FLU), the vehicle's ``nav_msgs/Odometry`` on
  ``/ground_truth/state`` (pose in the world, twist in ``child_frame_id``, the body), and the
  command out on ``/cmd_vel`` (``Twist``, body FLU).
* ``mavros`` (PX4 or ArduPilot through MAVROS): the pilot's ``sensor_msgs/Joy`` on ``/joy`` or
  a ``Twist`` on ``/pilot/cmd_vel``, the vehicle's ``/mavros/local_position/pose``
  (``PoseStamped``) and ``/mavros/local_position/velocity_local`` (``TwistStamped``, linear
  velocity in the local ENU frame), and the command out on
  ``/mavros/setpoint_velocity/cmd_vel_unstamped`` (``Twist``: ENU velocity and yaw rate; with
  MAVROS's default ``mav_frame`` LOCAL_NED it converts ENU to NED itself), streamed at the
  node's rate, which must be at least 20 Hz (PX4 leaves OFFBOARD when setpoints stop).

MAVROS does every ENU <-> NED (and FLU <-> FRD) conversion; this node speaks REP-103 only
(world ENU, body FLU). Both presets share ``/autocomplete3d/accept`` (``std_msgs/Bool``: true
accepts, false rejects), ``/autocomplete3d/state`` (``std_msgs/String``, latched JSON) and the
``visualization_msgs/Marker`` topics ``/autocomplete3d/suggestion`` and
``/autocomplete3d/completion``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields, replace
from enum import StrEnum
from typing import Any

from autocomplete3d.ros.convert import TUM_SIMULATOR, VehicleParams

__all__ = ["CommandFrame", "Topics", "Preset", "NodePreset", "PRESETS", "MAVROS_VEHICLE",
           "preset"]

#: A legal ROS 1 graph name (global, relative or private), or "" for "not used".
_NAME = re.compile(r"^(~|/)?([A-Za-z][A-Za-z0-9_]*)(/[A-Za-z][A-Za-z0-9_]*)*$")


class CommandFrame(StrEnum):
    """The frame of the vehicle command's ``Twist``."""

    BODY = "body"    # body FLU: linear in the vehicle's heading frame (AR.Drone cmd_vel)
    WORLD = "world"  # world ENU linear velocity, angular.z the yaw rate (MAVROS setpoints)


@dataclass(frozen=True)
class Topics:
    """Topic names of the node ("" = not subscribed); each field is also the name of the ROS
    private parameter that overrides it (``_state_odom:=/odom`` on the command line).

    Parameters
    ----------
    pilot_twist : in, ``geometry_msgs/Twist``, the pilot's command, body FLU (m/s, rad/s).
    pilot_joy : in, ``sensor_msgs/Joy``, the pilot's sticks and buttons (see ``JoyMapping``).
    state_odom : in, ``nav_msgs/Odometry``: pose in the world, twist in the body.
    state_pose, state_velocity : in, ``geometry_msgs/PoseStamped`` and ``TwistStamped``
        (linear in the world), used together when ``state_odom`` is "".
    command : out, ``geometry_msgs/Twist`` in ``command_frame``.
    command_frame : :class:`CommandFrame` of ``command``.
    accept : in, ``std_msgs/Bool``: true accepts the suggestion on offer, false rejects it.
    state : out, ``std_msgs/String``, latched JSON of the assistant's state.
    suggestion, completion : out, ``visualization_msgs/Marker`` LINE_STRIP, latched.
    world_frame : ``frame_id`` of the markers and of the recorded odometry.
    body_frame : ``child_frame_id`` of the recorded odometry.
    """

    pilot_twist: str = "/pilot/cmd_vel"
    pilot_joy: str = ""
    state_odom: str = "/ground_truth/state"
    state_pose: str = ""
    state_velocity: str = ""
    command: str = "/cmd_vel"
    command_frame: CommandFrame = CommandFrame.BODY
    accept: str = "/autocomplete3d/accept"
    state: str = "/autocomplete3d/state"
    suggestion: str = "/autocomplete3d/suggestion"
    completion: str = "/autocomplete3d/completion"
    world_frame: str = "world"
    body_frame: str = "base_link"

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "command_frame", CommandFrame(self.command_frame))
        except ValueError:
            raise ValueError(f"command_frame must be one of {[f.value for f in CommandFrame]}, "
                             f"got {self.command_frame!r}") from None
        for f in fields(self):
            if f.name == "command_frame":
                continue
            v = getattr(self, f.name)
            if not isinstance(v, str):
                raise ValueError(f"topic {f.name} must be a string, got {v!r}")
            if v and not _NAME.match(v):
                raise ValueError(f"topic {f.name} is not a legal ROS name: {v!r}")
        for f in ("command", "accept", "state", "suggestion", "completion", "world_frame",
                  "body_frame"):
            if not getattr(self, f):
                raise ValueError(f"topic {f} must not be empty")
        if not (self.pilot_twist or self.pilot_joy):
            raise ValueError("no pilot input: set pilot_twist or pilot_joy")
        if not self.state_odom and not (self.state_pose and self.state_velocity):
            raise ValueError("no vehicle state: set state_odom, or state_pose and "
                             "state_velocity")

    def overridden(self, values: dict[str, Any]) -> Topics:
        """These topics with some replaced (``{field: name}``); an unknown field is an error."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"unknown topic parameter(s) {unknown}; known: {sorted(names)}")
        return replace(self, **{k: (v if k == "command_frame" else str(v))
                                for k, v in values.items()})


class Preset(StrEnum):
    """The setups ``autocomplete3d ros --preset`` knows."""

    TUM_SIMULATOR = "tum_simulator"
    MAVROS = "mavros"


#: A PX4 / ArduPilot multicopter flown through MAVROS, limited to what an assisted orbit
#: needs (PX4's own limits are far higher: MPC_XY_VEL_MAX 12 m/s). The response constants
#: only matter to the simulator, which the integration test flies in their place.
MAVROS_VEHICLE = VehicleParams(
    name="px4_mavros",
    max_horizontal_speed_mps=2.0,
    max_vertical_speed_mps=1.0,
    max_yaw_rate_radps=1.0,
    max_tilt_rad=math.radians(25.0),
    horizontal_time_constant_s=0.3,
    vertical_time_constant_s=0.3,
    yaw_time_constant_s=0.2,
    drag_per_s=0.3,
    radius_m=0.4,
    tilt_time_constant_s=0.08,
)


@dataclass(frozen=True)
class NodePreset:
    """A setup: its topics, the vehicle's limits (stick scaling, autopilot, airframe radius)
    and the slowest command rate it accepts, Hz."""

    name: Preset
    topics: Topics
    vehicle: VehicleParams
    min_rate_hz: float = 1.0


PRESETS: dict[Preset, NodePreset] = {
    Preset.TUM_SIMULATOR: NodePreset(Preset.TUM_SIMULATOR, Topics(), TUM_SIMULATOR),
    Preset.MAVROS: NodePreset(
        Preset.MAVROS,
        Topics(pilot_twist="/pilot/cmd_vel", pilot_joy="/joy", state_odom="",
               state_pose="/mavros/local_position/pose",
               state_velocity="/mavros/local_position/velocity_local",
               command="/mavros/setpoint_velocity/cmd_vel_unstamped",
               command_frame=CommandFrame.WORLD, world_frame="map"),
        MAVROS_VEHICLE, min_rate_hz=20.0),
}


def preset(name: str | Preset) -> NodePreset:
    """The preset called ``name``; ValueError naming the known ones otherwise."""
    try:
        return PRESETS[Preset(name)]
    except ValueError:
        raise ValueError(f"unknown preset {name!r}; known: {[p.value for p in Preset]}") from None
