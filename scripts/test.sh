#!/usr/bin/env bash
# Set up everything the test suite needs and run it: the venv at .venv/ with the package and
# its test extras, Debian's chromium for the browser tests and Debian's ROS 1 for the ROS node's
# tests (each installed when missing), ruff, then pytest. Idempotent: a second run reuses .venv/.
set -euo pipefail
cd "$(dirname "$0")/.."

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test,train,ui,study,crosscheck]'

SUDO=""
[ "$(id -u)" = 0 ] || SUDO="sudo"
APT_UPDATED=""
apt_install() {  # apt_install WHY PACKAGE...
  local why="$1"; shift
  echo "installing Debian $* for $why" >&2
  [ -n "$APT_UPDATED" ] || { $SUDO apt-get update -qq; APT_UPDATED=1; }
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "$@" >/dev/null
}

[ -x /usr/bin/chromium ] || apt_install "the browser tests" chromium

# ROS 1 (rospy, roscore, the message packages, rosbag) for tests/ros; the list is
# autocomplete3d.ros.env.ROS_APT_PACKAGES.
ROS_PACKAGES=(ros-core python3-rospy python3-geometry-msgs python3-sensor-msgs python3-nav-msgs
              python3-visualization-msgs python3-std-msgs python3-rosbag)
missing=()
for pkg in "${ROS_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
[ ${#missing[@]} -eq 0 ] || apt_install "the ROS node's tests" "${missing[@]}"

.venv/bin/ruff check src tests benchmarks
AUTOCOMPLETE3D_FORBID_SKIPS=1 HYPOTHESIS_PROFILE=ci .venv/bin/python -m pytest -q -p no:cacheprovider "$@"
