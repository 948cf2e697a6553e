"""ROS stays optional: nothing outside ``autocomplete3d.ros`` imports it, the CLI works
without it, and ``autocomplete3d ros`` without it says in one line how to install it."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

from ros_helpers import SRC

ROS_MODULES = {"rospy", "rosgraph", "rosbag", "genpy", "roslib", "geometry_msgs", "nav_msgs",
               "sensor_msgs", "std_msgs", "visualization_msgs"}


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """(module, line, at module level) of each import in a source file."""
    tree = ast.parse(path.read_text())
    top = {id(n) for n in tree.body}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno, id(node) in top) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.append((node.module, node.lineno, id(node) in top))
    return out


def test_only_the_ros_package_imports_ros():
    pkg = SRC / "autocomplete3d"
    bad = []
    for path in pkg.rglob("*.py"):
        rel = path.relative_to(pkg)
        if rel.parts[0] == "ros":
            continue
        for mod, line, top in _imports(path):
            if mod.split(".")[0] in ROS_MODULES:
                bad.append(f"{rel}:{line} imports {mod}")
            if mod.startswith("autocomplete3d.ros") and (top or rel.name != "cli.py"):
                bad.append(f"{rel}:{line} imports {mod}")
    assert bad == []
    for path in (pkg / "ros").glob("*.py"):  # and inside it, only env.py, and never on import
        for mod, line, top in _imports(path):
            assert not (top and mod.split(".")[0] in ROS_MODULES), f"{path.name}:{line} {mod}"


def _run(code: str, **env: str) -> subprocess.CompletedProcess:
    e = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    e.update(PYTHONPATH=str(SRC), **env)
    return subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, text=True,
                          timeout=120)


def test_the_cli_and_the_ros_package_import_without_rospy():
    r = _run("import sys\n"
             "from autocomplete3d.cli import build_parser\n"
             "build_parser().format_help()\n"
             "import autocomplete3d.ros.node, autocomplete3d.ros.presets\n"
             "print(sorted(m for m in sys.modules if m.split('.')[0] in "
             f"{sorted(ROS_MODULES)!r}))")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_without_ros_the_command_says_how_to_install_it():
    r = _run("import sys\n"
             "import autocomplete3d.ros.env as env\n"
             "env.ROS_PYTHON_DIRS = ()  # as on a machine without Debian's ROS\n"
             "from autocomplete3d.cli import main\n"
             "sys.exit(main(['ros', '--no-record']))")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("autocomplete3d: error: ROS 1 is not installed (cannot import "
                               "rospy")
    assert "apt-get install -y ros-core python3-rospy" in lines[0]
