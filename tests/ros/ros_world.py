"""A test helper process: the embedded simulator and a simulated pilot as ROS nodes' peers.

One rospy node ``test_world`` that

* flies :class:`~autocomplete3d.sim.vehicle.Quadrotor` in real time at ``--vehicle-hz``,
  under the last command on the preset's command topic (body FLU for tum_simulator, world
  ENU for MAVROS), and publishes its state as the preset says (``Odometry``; or
  ``PoseStamped`` + ``TwistStamped``), stamped with the simulator's time (starting at
  ``--t0``, not the wall clock);
* flies a :class:`~autocomplete3d.sim.pilots.SimulatedPilot` round a cylinder, publishing its
  stick as the pilot's ``Twist`` (tum_simulator) or ``Joy`` (MAVROS) at ``--pilot-hz``;
* prints what it sees as JSON lines on stdout: ``{"ev": "cmd"}`` for every command received,
  ``{"ev": "state"}`` for every ``/autocomplete3d/state`` message, ``{"ev": "marker"}`` for
  every marker, ``{"ev": "veh"}`` every tenth vehicle step (time, position, the pilot's
  progress round the cylinder in rad) and ``{"ev": "ready"}`` once publishing.

It obeys lines on stdin: ``accept`` / ``reject`` (the Bool topic, or the Joy button for
MAVROS; accepting also hands the vehicle over, as a pilot lets go of the sticks),
``stick VX VY VZ WZ SECONDS`` (hold that command, then fly the orbit again), ``fly`` (take
the vehicle back), ``silent`` (stop publishing the pilot's messages), ``wrong TOPIC`` (publish
a ``std_msgs/String`` on TOPIC) and ``quit``. With ``--observe-only`` it flies nothing and
only prints. When the assistant's state leaves AUTOPILOT the
pilot takes the vehicle back, as :class:`~autocomplete3d.sim.assisted.AssistedPilot` does.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from dataclasses import replace

import numpy as np

from autocomplete3d.ros.convert import (
    Command,
    command_from_twist,
    command_from_world_velocity,
    quaternion_from_yaw,
)
from autocomplete3d.ros.env import import_ros
from autocomplete3d.ros.presets import CommandFrame, preset
from autocomplete3d.sim.orbits import OrbitTask
from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot
from autocomplete3d.sim.runner import start_state_for
from autocomplete3d.sim.vehicle import Quadrotor, body_from_world
from autocomplete3d.sim.world import Cylinder, Pose, Scene

CYLINDER = Cylinder(radius=1.0, height=4.0, pose=Pose(position=np.zeros(3), rotation=np.eye(3)))


def scene() -> Scene:
    """The scene the world flies in (also written for ``--scene`` by the tests)."""
    return Scene((CYLINDER,))


class World:
    def __init__(self, args: argparse.Namespace) -> None:
        self.ros = ros = import_ros()
        self.args = args
        self.preset = preset(args.preset)
        self.tp = self.preset.topics
        self.params = self.preset.vehicle
        rospy = ros.rospy
        rospy.init_node("test_world", disable_signals=True)
        self.lock = threading.Lock()
        self.out_lock = threading.Lock()
        task = OrbitTask(primitive=CYLINDER, direction=1, vertical=0, standoff_m=1.5,
                         start_angle_rad=-math.pi / 2, start_height_m=1.5, climb_per_rev_m=0.0,
                         revolutions=4.0)
        pp = replace(PilotParams.preset("skilled"), cruise_speed_mps=args.cruise,
                     sample_rate_hz=args.pilot_hz)
        self.quad = Quadrotor(self.params, scene=scene(), seed=args.seed)
        self.state = start_state_for(task, pp, self.quad)
        self.state = replace_t(self.state, args.t0)
        self.pilot = SimulatedPilot(pp, task, self.params, seed=args.seed + 1)
        self.cmd = Command.hover()
        self.silent = False
        self.forced: tuple[Command, float] | None = None  # (command, until sim time)
        self.press: int | None = None  # Joy button held for a few samples
        self.press_left = 0
        self.assistant_state: str | None = None
        self.stop = threading.Event()
        g = ros.geometry_msgs
        self.joy = args.preset == "mavros"
        if args.observe_only:
            pass
        elif self.tp.state_odom:
            self.pub_odom = rospy.Publisher(self.tp.state_odom, ros.nav_msgs.Odometry,
                                            queue_size=5)
        else:
            self.pub_pose = rospy.Publisher(self.tp.state_pose, g.PoseStamped, queue_size=5)
            self.pub_vel = rospy.Publisher(self.tp.state_velocity, g.TwistStamped, queue_size=5)
        if args.observe_only:
            pass
        elif self.joy:
            self.pub_pilot = rospy.Publisher(self.tp.pilot_joy, ros.sensor_msgs.Joy,
                                             queue_size=10)
        else:
            self.pub_pilot = rospy.Publisher(self.tp.pilot_twist, g.Twist, queue_size=10)
        self.pub_accept = rospy.Publisher(self.tp.accept, ros.std_msgs.Bool, queue_size=5)
        self.wrong: list = []
        rospy.Subscriber(self.tp.command, g.Twist, self.on_cmd, queue_size=10, tcp_nodelay=True)
        rospy.Subscriber(self.tp.state, ros.std_msgs.String, self.on_state, queue_size=50)
        for name in (self.tp.suggestion, self.tp.completion):
            rospy.Subscriber(name, ros.visualization_msgs.Marker, self.on_marker,
                             callback_args=name, queue_size=10)

    def emit(self, **d) -> None:
        with self.out_lock:
            sys.stdout.write(json.dumps(d) + "\n")
            sys.stdout.flush()

    # ------------------------------------------------------------------ subscriptions
    def on_cmd(self, msg) -> None:
        c = command_from_twist(msg)
        with self.lock:
            if self.tp.command_frame is CommandFrame.WORLD:
                c = command_from_world_velocity([c.vx, c.vy, c.vz], self.state.yaw, c.yaw_rate)
            self.cmd = c
            t = self.state.t
        self.emit(ev="cmd", t=t, c=[msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z])

    def on_state(self, msg) -> None:
        d = json.loads(msg.data)
        with self.lock:
            prev, self.assistant_state = self.assistant_state, d["state"]
            if prev == "AUTOPILOT" and d["state"] != "AUTOPILOT" and not self.pilot.engaged:
                self.pilot.take_back()
        self.emit(ev="state", d=d)

    def on_marker(self, msg, topic) -> None:
        self.emit(ev="marker", topic=topic, action=msg.action, type=msg.type,
                  n=len(msg.points), frame=msg.header.frame_id,
                  p0=[msg.points[0].x, msg.points[0].y, msg.points[0].z] if msg.points else None)

    # ------------------------------------------------------------------ commands on stdin
    def read_stdin(self) -> None:
        for line in sys.stdin:
            words = line.split()
            if not words:
                continue
            what = words[0]
            with self.lock:
                if what in ("accept", "reject"):
                    if self.joy:
                        self.press = (self.preset_joy_button(what))
                        self.press_left = 3
                    else:
                        self.pub_accept.publish(self.ros.std_msgs.Bool(data=what == "accept"))
                    if what == "accept":
                        self.pilot.hand_over()
                elif what == "stick":
                    vx, vy, vz, wz, secs = (float(w) for w in words[1:6])
                    self.forced = (Command(vx=vx, vy=vy, vz=vz, yaw_rate=wz),
                                   self.state.t + secs)
                elif what == "fly":
                    self.pilot.take_back()
                elif what == "silent":
                    self.silent = True
                elif what == "wrong":
                    pub = self.ros.rospy.Publisher(words[1], self.ros.std_msgs.String,
                                                   queue_size=1, latch=True)
                    pub.publish(self.ros.std_msgs.String(data="not a state"))
                    self.wrong.append(pub)
                elif what == "quit":
                    self.stop.set()
            self.emit(ev="ack", what=what)
        self.stop.set()

    @staticmethod
    def preset_joy_button(what: str) -> int:
        from autocomplete3d.ros.convert import JoyMapping

        m = JoyMapping()
        return m.button_accept if what == "accept" else m.button_reject

    # ------------------------------------------------------------------ the loop
    def publish_state(self, s) -> None:
        ros = self.ros
        stamp = ros.rospy.Time.from_sec(s.t)
        q = quaternion_from_yaw(s.yaw)
        if self.tp.state_odom:
            m = ros.nav_msgs.Odometry()
            m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, "world", "base_link"
            pose, tw = m.pose.pose, m.twist.twist
            v = body_from_world(s.velocity, s.yaw)  # REP-105: twist in the child frame
        else:
            pm, vm = ros.geometry_msgs.PoseStamped(), ros.geometry_msgs.TwistStamped()
            pm.header.stamp, pm.header.frame_id = stamp, "map"
            vm.header.stamp, vm.header.frame_id = stamp, "map"
            pose, tw = pm.pose, vm.twist
            v = s.velocity  # MAVROS velocity_local: linear in the local ENU frame
        pose.position.x, pose.position.y, pose.position.z = (float(x) for x in s.position)
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q
        tw.linear.x, tw.linear.y, tw.linear.z = (float(x) for x in v)
        tw.angular.z = float(s.yaw_rate)
        if self.tp.state_odom:
            self.pub_odom.publish(m)
        else:
            self.pub_vel.publish(vm)
            self.pub_pose.publish(pm)

    def publish_pilot(self, cmd: Command, stick: np.ndarray) -> None:
        ros = self.ros
        if self.joy:
            m = ros.sensor_msgs.Joy()
            m.header.stamp = ros.rospy.Time.from_sec(self.state.t)
            axes = [0.0] * 8
            axes[4], axes[3], axes[1], axes[0] = (float(x) for x in stick)
            m.axes = axes
            buttons = [0] * 11
            if self.press is not None and self.press_left > 0:
                buttons[self.press] = 1
                self.press_left -= 1
            m.buttons = buttons
            self.pub_pilot.publish(m)
        else:
            self.pub_pilot.publish(
                ros.geometry_msgs.Twist(linear=ros.geometry_msgs.Vector3(cmd.vx, cmd.vy, cmd.vz),
                                        angular=ros.geometry_msgs.Vector3(0.0, 0.0,
                                                                          cmd.yaw_rate)))

    def pilot_sample(self) -> None:
        s = self.state
        out = self.pilot.step(s.t, s)
        cmd = Command.hover() if out is None else out
        if self.forced is not None:
            if s.t < self.forced[1]:
                cmd = self.forced[0]
            else:
                self.forced = None
                self.pilot.take_back()
        p = self.params
        stick = np.array([cmd.vx / p.max_horizontal_speed_mps, cmd.vy / p.max_horizontal_speed_mps,
                          cmd.vz / p.max_vertical_speed_mps, cmd.yaw_rate / p.max_yaw_rate_radps])
        if not self.silent:
            self.publish_pilot(cmd, stick)

    def run(self) -> None:
        threading.Thread(target=self.read_stdin, daemon=True).start()
        dt = 1.0 / self.args.vehicle_hz
        every = max(1, round(self.args.vehicle_hz / self.args.pilot_hz))
        k = 0
        start = time.monotonic()
        self.emit(ev="ready")
        if self.args.observe_only:
            self.stop.wait()
        while not self.stop.is_set():
            with self.lock:
                if k % every == 0:
                    self.pilot_sample()
                cmd = self.cmd
            new = self.quad.step(self.state, cmd, dt)
            with self.lock:
                self.state = new
                self.publish_state(new)
                progress = self.pilot.progress_rad
            if k % 10 == 0:
                self.emit(ev="veh", t=new.t, p=[round(float(x), 3) for x in new.position],
                          progress=progress, collided=new.collided)
            k += 1
            delay = start + k * dt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.5:  # far behind (a loaded machine): do not race to catch up
                start -= delay
        self.ros.rospy.signal_shutdown("quit")


def replace_t(state, t0: float):
    """``state`` at time ``t0`` s (the simulator's clock starts there)."""
    return replace(state, t=t0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="tum_simulator")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--vehicle-hz", type=float, default=100.0)
    ap.add_argument("--pilot-hz", type=float, default=50.0)
    ap.add_argument("--cruise", type=float, default=1.5)
    ap.add_argument("--t0", type=float, default=1000.0)
    ap.add_argument("--observe-only", action="store_true",
                    help="no vehicle and no pilot: only print what the node publishes")
    World(ap.parse_args()).run()


if __name__ == "__main__":
    main()
