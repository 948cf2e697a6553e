"""``autocomplete3d ros`` against a real roscore: the simulator as the vehicle node, a simulated
pilot orbiting a cylinder, the node in between (both presets), and its failure modes."""

from __future__ import annotations

import math
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import HERE, Proc, python, stop_group
from ros_world import scene

from autocomplete3d.ros.presets import preset

#: Long enough for a loaded machine; each wait ends when its event arrives.
T_SUGGEST_S = 45.0
T_EVENT_S = 25.0


def start_world(env: dict, tmp: Path, preset_name: str, *extra: str) -> Proc:
    w = Proc([python(), str(HERE / "ros_world.py"), "--preset", preset_name, *extra], env,
             stderr_path=tmp / f"world-{preset_name}.err")
    w.wait_for(lambda d: d["ev"] == "ready", 30.0, "the world helper to start")
    return w


def start_node(env: dict, tmp: Path, *args: str) -> tuple[subprocess.Popen, Path]:
    log = tmp / "node.log"
    with open(log, "w") as f:
        proc = subprocess.Popen([python(), "-m", "autocomplete3d", "ros", *args], env=env,
                                stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
    return proc, log


def interrupt(proc: subprocess.Popen, timeout_s: float = 15.0) -> int:
    """SIGINT as Ctrl-C sends it; the exit code (fails if it does not exit in time)."""
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        stop_group(proc)
        raise AssertionError(f"the node did not exit within {timeout_s:.0f} s of SIGINT") from None


def is_state(name: str):
    return lambda d: d["ev"] == "state" and d["d"]["state"] == name


def accept_until_autopilot(world: Proc, offered: bool = False) -> dict:
    """Accept each suggestion until the assistant flies one (an accepted completion may be
    refused on accepting; the assistant then offers again). ``offered``: one is on offer."""
    while True:
        if not offered:
            world.wait_for(is_state("SUGGESTING"), T_SUGGEST_S, "a suggestion")
        offered = False
        world.send("accept")
        d = world.wait_for(lambda d: d["ev"] == "state" and d["d"]["state"] != "SUGGESTING",
                           T_EVENT_S, "the answer to accept")
        if d["d"]["state"] == "AUTOPILOT":
            return d
        world.send("fly")


def speed(c: list[float]) -> float:
    return math.hypot(c[0], c[1])


@pytest.mark.parametrize("preset_name", ["tum_simulator", "mavros"])
def test_assisted_orbit_through_ros(roscore, ros, tmp_path, preset_name):
    """Suggestion marker -> accept -> the autopilot's commands reach the vehicle and complete
    the orbit; a second offer accepted, then a stick takes over; silence -> hover; SIGINT ->
    exit 0; the session's bag reads back with rosbags."""
    tp = preset(preset_name).topics
    scene_args: tuple[str, ...] = ()
    if preset_name == "mavros":  # the obstacle known: the clearance check runs against it
        (tmp_path / "scene.json").write_text(scene().to_json())
        scene_args = ("--scene", str(tmp_path / "scene.json"))
    world = start_world(roscore, tmp_path, preset_name)
    bag = tmp_path / "session.bag"
    node, log = start_node(roscore, tmp_path, "--preset", preset_name, "--rate", "50",
                           "--record", str(bag), *scene_args)
    try:
        # 1. The pilot orbits; the assistant suggests; the marker shows the preview.
        world.wait_for(lambda d: d["ev"] == "cmd", T_EVENT_S, "the node's first command")
        k = world.mark()
        sug = world.wait_for(is_state("SUGGESTING"), T_SUGGEST_S, "the state SUGGESTING")
        m = world.wait_for(lambda d: d["ev"] == "marker" and d["topic"] == tp.suggestion
                           and d["action"] == 0, T_EVENT_S, "the suggestion marker", since=k)
        assert m["type"] == 4 and m["n"] >= 2 and m["frame"] == tp.world_frame
        # 2. Accept: the pilot lets go of the sticks and the autopilot flies.
        k = world.mark()
        start = accept_until_autopilot(world, offered=True)
        assert start["d"]["suggestion"] is None and not start["d"]["hover"]
        s = sug["d"]["suggestion"]
        assert s["shape"] in ("cylinder", "cone", "box") and 0.0 <= s["probability"] <= 1.0
        hud = sug["d"]["status"]  # the fly page's HUD lines, the same words
        assert hud["state"] == "suggesting" and hud["offer_shape"] == s["shape"]
        assert s["shape"] in hud["headline"] and 0.5 <= hud["confidence"] <= 1.0
        world.wait_for(lambda d: d["ev"] == "marker" and d["topic"] == tp.completion
                       and d["action"] == 0 and d["n"] >= 2, T_EVENT_S, "the completion marker",
                       since=k)
        world.wait_for(lambda d: d["ev"] == "cmd" and speed(d["c"]) > 0.5, T_EVENT_S,
                       "the autopilot's command on the vehicle's topic (the pilot's is zero)")
        done = world.wait_for(lambda d: d["ev"] == "state" and d["d"]["state"] != "AUTOPILOT",
                              T_SUGGEST_S, "the end of the completion")
        k = world.mark()
        assert done["d"]["event"]["kind"] == "completed", done
        assert done["d"]["status"]["notice_kind"] == "completed", done
        veh = [d for d in world.seen if d["ev"] == "veh"]
        assert veh[-1]["progress"] > 0.9 * 2 * math.pi  # the orbit round the cylinder is closed
        assert not any(d["collided"] for d in veh)
        world.wait_for(lambda d: d["ev"] == "marker" and d["topic"] == tp.completion
                       and d["action"] == 2, T_EVENT_S, "the completion marker removed",
                       since=k - 5)

        # 3. The pilot flies on; the next offer is accepted, then a stick takes over.
        accept_until_autopilot(world)
        for _ in range(10):  # 0.2 s of autopilot: the centred stick has been seen (armed)
            world.wait_for(lambda d: d["ev"] == "cmd", T_EVENT_S, "an autopilot command")
        world.send("stick 0 -1.5 0 0 3")
        took = world.wait_for(lambda d: d["ev"] == "state" and d["d"]["state"] != "AUTOPILOT",
                              T_EVENT_S, "the takeover")
        assert took["d"]["event"]["kind"] == "takeover", took
        if tp.command_frame.value == "body":  # the blend ends on the pilot's own stick
            world.wait_for(lambda d: d["ev"] == "cmd" and abs(d["c"][1] + 1.5) < 1e-6,
                           T_EVENT_S, "the pilot's command passed through")
        else:
            world.wait_for(lambda d: d["ev"] == "cmd" and abs(speed(d["c"]) - 1.5) < 1e-6,
                           T_EVENT_S, "the pilot's command passed through (world frame)")

        # 4. The pilot goes silent: hover.
        world.send("silent")
        world.wait_for(lambda d: d["ev"] == "state" and d["d"]["hover"], T_EVENT_S,
                       "the input-loss hover")
        world.wait_for(lambda d: d["ev"] == "cmd" and not any(d["c"]), T_EVENT_S,
                       "a zero command")
        assert interrupt(node) == 0
    finally:
        if node.poll() is None:
            stop_group(node)
        world.stop()
    text = log.read_text()
    assert text.count("no --scene") == (0 if scene_args else 1), text[-3000:]
    assert "Traceback" not in text, text[-3000:]

    # 5. The recording: a ROS 1 bag with the odometry, the pilot's and the sent commands.
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        kinds = {c.topic: c.msgtype for c in reader.connections}
        assert kinds["/autocomplete3d/odom"] == "nav_msgs/msg/Odometry"
        assert kinds["/autocomplete3d/cmd"] == "geometry_msgs/msg/Twist"
        assert kinds["/autocomplete3d/pilot"] == "geometry_msgs/msg/Twist"
        odom = [c for c in reader.connections if c.topic == "/autocomplete3d/odom"]
        rows = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(odom)]
    ts = np.array([t for t, _ in rows]) * 1e-9
    assert len(rows) > 500 and np.all(np.diff(ts) > 0) and ts[0] >= 1000.0  # header time
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in rows])
    np.testing.assert_allclose(stamps, ts, atol=1e-6)
    xy = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in rows])
    turned = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    assert turned[-1] - turned[0] > 2 * math.pi  # more than one orbit round the cylinder
    # ... and it is a flight log that predict and complete read (the twist turned to the world)
    from autocomplete3d.logs import read_position_log, read_velocity_log

    vel = read_velocity_log(bag, topic="/autocomplete3d/odom")
    pos = read_position_log(bag, topic="/autocomplete3d/odom")
    assert len(vel.t) == len(rows) and len(pos.t) == len(rows)
    np.testing.assert_allclose(pos.values[:, :2], xy, atol=1e-9)
    moved = np.diff(pos.values, axis=0) / np.diff(pos.t)[:, None]  # world velocity from poses
    fast = np.linalg.norm(moved[:, :2], axis=1) > 0.5
    cos = np.sum(moved[fast, :2] * vel.values[1:][fast, :2], axis=1) / (
        np.linalg.norm(moved[fast, :2], axis=1) * np.linalg.norm(vel.values[1:][fast, :2],
                                                                  axis=1))
    assert np.median(cos) > 0.95  # the logged twist, rotated, points where the vehicle went


def test_no_vehicle_state_hovers_with_a_warning(roscore, tmp_path):
    """No vehicle: the node warns which topic is silent, commands hover, exits on SIGINT."""
    world = start_world(roscore, tmp_path, "tum_simulator", "--observe-only")
    node, log = start_node(roscore, tmp_path, "--no-record")
    try:
        world.wait_for(lambda d: d["ev"] == "cmd" and not any(d["c"]), T_EVENT_S,
                       "a hover command")
        d = world.wait_for(lambda d: d["ev"] == "state" and d["d"]["hover"], T_EVENT_S,
                           "the state saying why it hovers")
        assert "no vehicle state on /ground_truth/state" in d["d"]["hover_reason"]
        assert interrupt(node) == 0
    finally:
        if node.poll() is None:
            stop_group(node)
        world.stop()
    assert "no vehicle state on /ground_truth/state (nav_msgs/Odometry)" in log.read_text()


def test_a_state_topic_of_another_type_is_a_clear_error(roscore, tmp_path):
    world = start_world(roscore, tmp_path, "tum_simulator", "--observe-only")
    try:
        world.send("wrong /wrong_state")
        world.wait_for(lambda d: d["ev"] == "ack" and d["what"] == "wrong", T_EVENT_S, "ack")
        node, log = start_node(roscore, tmp_path, "--no-record", "_state_odom:=/wrong_state",
                               "__name:=ac3d_wrong_state")  # private params stay on the master
        try:
            rc = node.wait(60.0)
        finally:
            if node.poll() is None:
                stop_group(node)
    finally:
        world.stop()
    lines = log.read_text().strip().splitlines()
    assert rc == 2
    assert lines[-1] == ("autocomplete3d: error: topic /wrong_state is published as "
                         "std_msgs/String, but the node reads it as nav_msgs/Odometry "
                         "(state_odom); point _state_odom:=TOPIC at a nav_msgs/Odometry topic")


def test_bad_topic_name_and_rate_are_clear_errors(roscore, tmp_path):
    node, log = start_node(roscore, tmp_path, "--no-record", "_command:=not a topic!",
                           "__name:=ac3d_bad_name")
    assert node.wait(60.0) == 2
    assert "topic command is not a legal ROS name: 'not a topic!'" in log.read_text()
    node, log = start_node(roscore, tmp_path, "--no-record", "--preset", "mavros", "--rate", "5")
    assert node.wait(60.0) == 2
    assert "--rate must be in [20, 1000] Hz for the mavros preset" in log.read_text()
