#!/usr/bin/env bash
# colcon build of ros2_ws (the packages ros2_ws/src links to) against the venv or the
# sourced native ROS 2. Called by `make` only when a package source changed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
command -v cmake >/dev/null 2>&1 || {
  echo "helix: CMake is not installed, and building helix_msgs needs CMake 3.8 or newer: install it (Debian: apt-get install cmake)." >&2
  exit 1
}
# shellcheck source=../env.sh
HELIX_SKIP_OVERLAY=1 source "$root/env.sh"
cd "$root/ros2_ws"
start=$(date +%s)
mkdir -p log
build_log=log/last_build_output.txt
colcon --log-base log build --event-handlers console_cohesion- summary+ \
  --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$(command -v python)" \
  > "$build_log" 2>&1 || { tail -40 "$build_log" >&2; exit 1; }
touch install/.helix-built
echo "helix: workspace built in $(( $(date +%s) - start )) s"
