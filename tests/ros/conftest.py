"""Fixtures of the ROS tests: Debian's rospy, and a real roscore on a free port."""

from __future__ import annotations

import os
import subprocess

import pytest
from ros_helpers import SRC, free_port, stop_group, wait_for_master

from autocomplete3d.ros.env import import_ros

#: Generous: the machine may be loaded; the wait ends as soon as the master answers.
MASTER_TIMEOUT_S = 30.0


@pytest.fixture(scope="session")
def ros():
    """rospy and the message modules (Debian's; the test command installs them)."""
    return import_ros(with_rosbag=True)


@pytest.fixture(scope="module")
def roscore(tmp_path_factory):
    """A roscore on a free port; yields the environment for processes that use it."""
    home = tmp_path_factory.mktemp("roshome")
    for attempt in range(3):  # another process may take the free port before roscore does
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOME=str(home),
               ROS_IP="127.0.0.1", ROS_LOG_DIR=str(home / "log"),
                   PYTHONPATH=os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]),
                   PYTHONUNBUFFERED="1")
        env.pop("ROS_HOSTNAME", None)
        log = open(home / f"roscore-{attempt}.log", "w")  # noqa: SIM115 - closed below
        proc = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        try:
            wait_for_master(env["ROS_MASTER_URI"], proc, MASTER_TIMEOUT_S)
        except RuntimeError:
            stop_group(proc)
            log.close()
            if attempt == 2:
                raise
            continue
        break
    try:
        yield env
    finally:
        stop_group(proc)
        log.close()
