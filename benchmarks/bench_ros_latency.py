"""Latency the ``autocomplete3d ros`` node adds between the pilot's message and the vehicle
command, side by side with a plain relay node (subscribe, publish) in the same run.

A roscore on a free port; this process is the pilot (``Twist`` on ``/pilot/cmd_vel`` at
``--rate-hz``, each with a distinct ``linear.x``) and the vehicle (a hovering ``Odometry`` on
``/ground_truth/state`` at 100 Hz; it timestamps each command on ``/cmd_vel`` as it arrives).
The latency of a message is the time from its publication to the first command carrying its
value. The relay runs first, then the node (tum_simulator preset, manual flight).

    PYTHONPATH=src python benchmarks/bench_ros_latency.py [--n 600] [--rate-hz 50]
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import xmlrpc.client
from pathlib import Path

import numpy as np

from autocomplete3d.ros.env import import_ros
from autocomplete3d.ros.presets import preset

SRC = Path(__file__).resolve().parents[1] / "src"

RELAY = """
from autocomplete3d.ros.env import import_ros
ros = import_ros()
rospy, Twist = ros.rospy, ros.geometry_msgs.Twist
rospy.init_node('relay')
pub = rospy.Publisher('/cmd_vel', Twist, queue_size=10)
rospy.Subscriber('/pilot/cmd_vel', Twist, pub.publish, queue_size=10, tcp_nodelay=True)
print('ready', flush=True)
rospy.spin()
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_master(uri: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            xmlrpc.client.ServerProxy(uri).getSystemState("/bench")
            return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"no master at {uri}")


class Bench:
    def __init__(self, ros) -> None:
        self.ros = ros
        g = ros.geometry_msgs
        tp = preset("tum_simulator").topics
        self.pub = ros.rospy.Publisher(tp.pilot_twist, g.Twist, queue_size=10)
        self.odom = ros.rospy.Publisher(tp.state_odom, ros.nav_msgs.Odometry, queue_size=5)
        self.sent: dict[float, float] = {}
        self.got: dict[float, float] = {}
        self.lock = threading.Lock()
        ros.rospy.Subscriber(tp.command, g.Twist, self.on_cmd, queue_size=100, tcp_nodelay=True)
        self.stop = threading.Event()
        threading.Thread(target=self.vehicle, daemon=True).start()

    def on_cmd(self, msg) -> None:
        now = time.perf_counter()
        with self.lock:
            if msg.linear.x in self.sent and msg.linear.x not in self.got:
                self.got[msg.linear.x] = now

    def vehicle(self) -> None:
        ros, k = self.ros, 0
        while not self.stop.is_set():
            m = ros.nav_msgs.Odometry()
            m.header.stamp = ros.rospy.Time.from_sec(100.0 + k * 0.01)
            m.pose.pose.position.z = 1.5
            m.pose.pose.orientation.w = 1.0
            self.odom.publish(m)
            k += 1
            time.sleep(0.01)

    def connected(self, timeout_s: float = 30.0) -> None:
        """Until the peer subscribes to the pilot topic and publishes the command topic."""
        deadline = time.monotonic() + timeout_s
        while self.pub.get_num_connections() < 1 or not self.got_any():
            if time.monotonic() > deadline:
                raise RuntimeError("the node under test did not connect")
            self.send(0.123456)
            time.sleep(0.05)

    def got_any(self) -> bool:
        with self.lock:
            return bool(self.got)

    def send(self, value: float) -> None:
        g = self.ros.geometry_msgs
        with self.lock:
            self.sent[value] = time.perf_counter()
        self.pub.publish(g.Twist(linear=g.Vector3(value, 0.0, 0.0)))

    def run(self, n: int, rate_hz: float, base: float) -> np.ndarray:
        for i in range(n):
            self.send(base + 1e-6 * i)
            time.sleep(1.0 / rate_hz)
        time.sleep(0.2)
        with self.lock:
            lat = [self.got[v] - self.sent[v] for v in (base + 1e-6 * i for i in range(n))
                   if v in self.got]
        return np.array(lat[n // 10:]) * 1e3  # the first tenth warms up


def start(args: list[str], env: dict, wait_line: str | None = None) -> subprocess.Popen:
    p = subprocess.Popen(args, env=env, stdout=subprocess.PIPE if wait_line else subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    if wait_line:
        for line in p.stdout:
            if wait_line in line:
                break
        p.stdout.close()
    return p


def stop(p: subprocess.Popen) -> None:
    os.killpg(p.pid, signal.SIGINT)
    try:
        p.wait(15)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=600, help="pilot messages per configuration")
    ap.add_argument("--rate-hz", type=float, default=50.0)
    args = ap.parse_args()
    ros = import_ros()
    port = free_port()
    home = Path(f"/tmp/bench_ros_{port}")
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOME=str(home), PYTHONPATH=str(SRC), PYTHONUNBUFFERED="1")
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME")})
    core = start(["roscore", "-p", str(port)], env)
    try:
        wait_master(env["ROS_MASTER_URI"])
        ros.rospy.init_node("bench", disable_signals=True)
        bench = Bench(ros)
        rows = []
        for name, cmd, ready in (
                ("plain relay (rospy)", [sys.executable, "-c", RELAY], "ready"),
                ("autocomplete3d ros", [sys.executable, "-m", "autocomplete3d", "ros",
                                        "--no-record"], None)):
            p = start(cmd, env, ready)
            try:
                bench.connected()
                lat = bench.run(args.n, args.rate_hz, base=0.3 + 0.1 * len(rows))
            finally:
                stop(p)
            rows.append((name, lat))
        bench.stop.set()
    finally:
        stop(core)
    print(f"pilot message -> vehicle command, {args.n} messages at {args.rate_hz:g} Hz each "
          f"(first tenth dropped), ms")
    print(f"{'':24s} {'n':>5s} {'p50':>7s} {'p90':>7s} {'p99':>7s}")
    for name, lat in rows:
        print(f"{name:24s} {len(lat):5d} " + " ".join(f"{np.percentile(lat, q):7.3f}"
                                                       for q in (50, 90, 99)))
    (_, a), (_, b) = rows
    print(f"{'added by the node':24s} {'':5s} {np.percentile(b, 50) - np.percentile(a, 50):7.3f}"
          f" {np.percentile(b, 90) - np.percentile(a, 90):7.3f}   (target <= 2 ms p50)")


if __name__ == "__main__":
    main()
