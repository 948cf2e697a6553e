"""The node's pure parts without a master: frames, the Joy mapping, markers, the state JSON,
the presets; built on the real (Debian) message classes, which need no master."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autocomplete3d.assistant import Event, EventKind, Suggestion
from autocomplete3d.ros.convert import (
    TUM_SIMULATOR,
    Command,
    JoyMapping,
    command_from_joy,
    command_from_twist,
    delete_marker,
    joy_answers,
    line_strip_marker,
    quaternion_from_yaw,
    rotation_from_quaternion,
    state_from_odometry,
    state_from_pose_velocity,
    state_json,
    twist_from_command,
    yaw_from_quaternion,
)
from autocomplete3d.ros.node import NodeConfig, check_rate, master_reachable, type_problems
from autocomplete3d.ros.presets import PRESETS, CommandFrame, Preset, Topics, preset
from autocomplete3d.sim.vehicle import world_from_body
from autocomplete3d.types import Shape


def odometry(ros, t, position, quat, lin, ang):
    m = ros.nav_msgs.Odometry()
    m.header.stamp = ros.rospy.Time.from_sec(t)
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = position
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = quat
    tw = m.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = lin
    tw.angular.x, tw.angular.y, tw.angular.z = ang
    return m


@pytest.mark.parametrize("yaw", np.linspace(-3.1, 3.1, 9))
def test_yaw_quaternion_round_trip_and_rotation(yaw):
    q = quaternion_from_yaw(yaw)
    assert yaw_from_quaternion(q) == pytest.approx(yaw, abs=1e-12)
    r = rotation_from_quaternion(q)
    v = np.array([0.3, -1.2, 0.5])
    np.testing.assert_allclose(r @ v, world_from_body(v, yaw), atol=1e-12)
    # a quaternion's sign and scale do not matter
    assert yaw_from_quaternion(-3.0 * np.array(q)) == pytest.approx(yaw, abs=1e-12)


def test_zero_or_nan_quaternion_is_a_value_error():
    for q in ([0, 0, 0, 0], [np.nan, 0, 0, 1], [1, 2, 3]):
        with pytest.raises(ValueError, match="quaternion"):
            rotation_from_quaternion(q)


def test_odometry_twist_is_in_the_body_frame(ros):
    """REP-105: the twist is in child_frame_id; heading north, forward is world +y."""
    q = quaternion_from_yaw(math.pi / 2)
    s = state_from_odometry(odometry(ros, 12.25, (1.0, 2.0, 3.0), q, (1.0, 0.5, 0.2),
                                     (0.0, 0.0, 0.3)))
    assert s.t == pytest.approx(12.25)
    np.testing.assert_allclose(s.position, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(s.velocity, [-0.5, 1.0, 0.2], atol=1e-12)
    assert s.yaw == pytest.approx(math.pi / 2) and s.yaw_rate == pytest.approx(0.3)


def test_odometry_of_a_tilted_body_uses_the_whole_rotation(ros):
    """Pitched nose-down 30 deg: forward body speed has a downward world component."""
    rot = Rotation.from_euler("ZYX", [0.4, math.radians(30), 0.0])
    q = rot.as_quat()
    s = state_from_odometry(odometry(ros, 1.0, (0, 0, 2), q, (2.0, 0.0, 0.0), (0, 0, 0)))
    np.testing.assert_allclose(s.velocity, rot.apply([2.0, 0.0, 0.0]), atol=1e-12)
    assert s.velocity[2] == pytest.approx(-1.0)
    assert s.yaw == pytest.approx(0.4)


def test_mavros_velocity_local_is_already_in_the_world(ros):
    g = ros.geometry_msgs
    pose, vel = g.PoseStamped(), g.TwistStamped()
    pose.header.stamp = ros.rospy.Time.from_sec(5.5)
    pose.pose.orientation.z, pose.pose.orientation.w = quaternion_from_yaw(2.0)[2:]
    vel.twist.linear.x, vel.twist.linear.y = 0.7, -0.1
    s = state_from_pose_velocity(pose, vel)
    np.testing.assert_allclose(s.velocity, [0.7, -0.1, 0.0])
    assert s.t == pytest.approx(5.5) and s.yaw == pytest.approx(2.0)


def test_command_twist_round_trips_in_body_and_world_frames(ros):
    c = Command(vx=1.0, vy=-0.5, vz=0.25, yaw_rate=0.4)
    body = twist_from_command(c, ros.geometry_msgs.Twist)
    assert command_from_twist(body) == c
    world = twist_from_command(c, ros.geometry_msgs.Twist, yaw=math.pi / 2)
    np.testing.assert_allclose([world.linear.x, world.linear.y, world.linear.z],
                               [0.5, 1.0, 0.25], atol=1e-12)
    assert world.angular.z == 0.4
    bad = ros.geometry_msgs.Twist()
    bad.linear.x = math.nan
    with pytest.raises(ValueError, match="vx"):
        command_from_twist(bad)


def test_joy_mapping_scales_each_axis_by_the_vehicle_limits():
    p = TUM_SIMULATOR
    axes = [0.5, -1.0, 0.0, 0.25, 1.0, 0.0]  # yaw, up, -, left, forward
    c = command_from_joy(axes, JoyMapping(), p)
    assert c == Command(vx=p.max_horizontal_speed_mps, vy=0.25 * p.max_horizontal_speed_mps,
                        vz=-p.max_vertical_speed_mps, yaw_rate=0.5 * p.max_yaw_rate_radps)
    flipped = command_from_joy(axes, JoyMapping(scale_forward=-1.0), p)
    assert flipped.vx == -p.max_horizontal_speed_mps
    clipped = command_from_joy([0, 0, 0, 0, 3.0], JoyMapping(), p)
    assert clipped.vx == p.max_horizontal_speed_mps
    with pytest.raises(ValueError, match="has 3 axes; the mapping reads axis 4"):
        command_from_joy([0, 0, 0], JoyMapping(), p)
    with pytest.raises(ValueError, match="axis 1 is not finite"):
        command_from_joy([0, math.nan, 0, 0, 0], JoyMapping(), p)


def test_joy_buttons_answer_on_the_press_not_while_held():
    m = JoyMapping()
    assert joy_answers(None, [1, 0], m) == (True, False)
    assert joy_answers([1, 0], [1, 0], m) == (False, False)
    assert joy_answers([1, 0], [0, 1], m) == (False, True)
    assert joy_answers([0, 0], [0], m) == (False, False)  # a short button list reads as up
    with pytest.raises(ValueError, match="must differ"):
        JoyMapping(button_accept=2, button_reject=2)
    with pytest.raises(ValueError, match="axis_up must be an integer >= 0"):
        JoyMapping(axis_up=-1)


def test_line_strip_marker_carries_the_path_in_the_world_frame(ros):
    vm, g = ros.visualization_msgs, ros.geometry_msgs
    path = np.column_stack([np.cos(np.linspace(0, 3, 20)), np.sin(np.linspace(0, 3, 20)),
                            np.linspace(1, 2, 20)])
    m = line_strip_marker(path, vm.Marker, g.Point, frame_id="map",
                          stamp=ros.rospy.Time.from_sec(3.0), ns="s")
    assert m.type == vm.Marker.LINE_STRIP and m.action == vm.Marker.ADD
    assert m.header.frame_id == "map" and m.header.stamp.to_sec() == 3.0
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in m.points], path)
    assert m.scale.x > 0 and m.color.a > 0 and m.pose.orientation.w == 1.0
    d = delete_marker(vm.Marker, frame_id="map", stamp=ros.rospy.Time(), ns="s")
    assert d.action == vm.Marker.DELETE and d.ns == "s"
    for bad in (path[:1], path[:, :2], np.full((3, 3), np.nan)):
        with pytest.raises(ValueError, match="marker path"):
            line_strip_marker(bad, vm.Marker, g.Point, frame_id="map", stamp=None, ns="s")


def test_state_json_reports_the_three_states_and_the_suggestion():
    sug = Suggestion(shape=Shape.CONE, probabilities={"cylinder": 0.1, "cone": 0.85, "box": 0.05},
                     preview=np.zeros((2, 3)), display_angle_deg=0, display_axis=np.eye(3)[0],
                     reliable=True, reason="")
    d = json.loads(state_json(3.5, "suggesting", sug))
    assert d["state"] == "SUGGESTING" and d["t"] == 3.5 and not d["hover"]
    assert d["suggestion"]["shape"] == "cone" and d["suggestion"]["probability"] == 0.85
    ev = Event(t=4.0, kind=EventKind.INPUT_LOST, state_from="manual", state_to="hover",
               reason="no pilot input")
    h = json.loads(state_json(4.0, "hover", None, event=ev))
    assert h["state"] == "MANUAL" and h["hover"] and h["suggestion"] is None
    assert h["event"]["kind"] == "input_lost" and h["assistant_state"] == "hover"
    s = json.loads(state_json(5.0, "autopilot", hover_reason="no vehicle state"))
    assert s["state"] == "AUTOPILOT" and s["hover"] and s["hover_reason"] == "no vehicle state"


def test_presets_and_their_overrides():
    tum = preset("tum_simulator").topics
    assert (tum.pilot_twist, tum.state_odom, tum.command, tum.accept, tum.state) == (
        "/pilot/cmd_vel", "/ground_truth/state", "/cmd_vel", "/autocomplete3d/accept",
        "/autocomplete3d/state")
    assert tum.command_frame is CommandFrame.BODY and not tum.pilot_joy
    mav = PRESETS[Preset.MAVROS]
    assert mav.topics.command == "/mavros/setpoint_velocity/cmd_vel_unstamped"
    assert mav.topics.command_frame is CommandFrame.WORLD and mav.min_rate_hz == 20.0
    assert tum.overridden({"state_odom": "/odom"}).state_odom == "/odom"
    with pytest.raises(ValueError, match=r"unknown topic parameter\(s\) \['odom'\]"):
        tum.overridden({"odom": "/x"})
    with pytest.raises(ValueError, match="not a legal ROS name: 'a b'"):
        Topics(command="a b")
    with pytest.raises(ValueError, match="no vehicle state"):
        Topics(state_odom="")
    with pytest.raises(ValueError, match="no pilot input"):
        Topics(pilot_twist="")
    with pytest.raises(ValueError, match="unknown preset 'px4'"):
        preset("px4")
    with pytest.raises(ValueError, match=r"--rate must be in \[20, 1000\] Hz for the mavros"):
        NodeConfig(preset=mav, topics=mav.topics, rate_hz=10.0)
    assert check_rate(preset("tum_simulator"), 5) == 5.0
    with pytest.raises(ValueError, match="--rate"):
        check_rate(preset("tum_simulator"), math.nan)


def test_type_problems_name_the_topic_and_the_fix():
    tum = preset("tum_simulator").topics
    assert type_problems(tum, {"/ground_truth/state": "nav_msgs/Odometry"}) == []
    (p,) = type_problems(tum, {"/pilot/cmd_vel": "geometry_msgs/TwistStamped"})
    assert p.startswith("topic /pilot/cmd_vel is published as geometry_msgs/TwistStamped, but "
                        "the node reads it as geometry_msgs/Twist (pilot_twist)")


def test_master_reachable_fails_fast_with_what_to_do():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # bound, not listening: the connection is refused
        with pytest.raises(ValueError, match=f"no ROS master at ROS_MASTER_URI=http://127.0.0.1:"
                                             f"{port}"):
            master_reachable(f"http://127.0.0.1:{port}", timeout_s=2.0)
    with pytest.raises(ValueError, match="ROS_MASTER_URI is not set"):
        master_reachable(None)
    with pytest.raises(ValueError, match="is not http://HOST:PORT"):
        master_reachable("localhost")
