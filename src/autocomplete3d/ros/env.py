"""Finding ROS 1 (rospy and the message packages) from the project's venv.

Debian installs rospy and the message modules for its own Python 3.11 in
``/usr/lib/python3/dist-packages``; the venv's Python is 3.11 too, so they import once that
folder is on ``sys.path``. It is appended (after the venv's paths, so the venv's NumPy and
friends win) only when ``import rospy`` fails, and only by :func:`import_ros`.
"""

from __future__ import annotations

import importlib
import sys
from types import SimpleNamespace

__all__ = ["ROS_APT_PACKAGES", "ROS_PYTHON_DIRS", "RosUnavailable", "import_ros"]

#: The Debian (bookworm) packages the node needs.
ROS_APT_PACKAGES: tuple[str, ...] = (
    "ros-core", "python3-rospy", "python3-geometry-msgs", "python3-sensor-msgs",
    "python3-nav-msgs", "python3-visualization-msgs", "python3-std-msgs", "python3-rosbag",
)

#: Where Debian's ROS Python modules live; tried when ``import rospy`` fails.
ROS_PYTHON_DIRS: tuple[str, ...] = ("/usr/lib/python3/dist-packages",)

_MODULES = {
    "rospy": "rospy",
    "rosgraph": "rosgraph",
    "geometry_msgs": "geometry_msgs.msg",
    "nav_msgs": "nav_msgs.msg",
    "sensor_msgs": "sensor_msgs.msg",
    "std_msgs": "std_msgs.msg",
    "visualization_msgs": "visualization_msgs.msg",
}


class RosUnavailable(ValueError):
    """ROS 1 is not installed (a ValueError, so the CLI prints its one line and exits 2)."""


def _install_hint(missing: str) -> str:
    return (f"ROS 1 is not installed ({missing}): install it from Debian with "
            f"'apt-get install -y {' '.join(ROS_APT_PACKAGES)}'")


def import_ros(with_rosbag: bool = False) -> SimpleNamespace:
    """rospy, rosgraph and the message modules (``ns.rospy``, ``ns.geometry_msgs`` = its
    ``.msg`` module, ...; ``ns.rosbag`` with ``with_rosbag``).

    Raises :class:`RosUnavailable` naming the Debian packages to install when any is missing.
    """
    names = dict(_MODULES)
    if with_rosbag:
        names["rosbag"] = "rosbag"
    try:
        importlib.import_module("rospy")
    except ImportError:
        for d in ROS_PYTHON_DIRS:
            if d not in sys.path:
                sys.path.append(d)
    out = {}
    for key, mod in names.items():
        try:
            out[key] = importlib.import_module(mod)
        except ImportError as exc:
            raise RosUnavailable(_install_hint(f"cannot import {mod}: {exc}")) from None
    return SimpleNamespace(**out)
