#!/usr/bin/env bash
# Make the real ros2/launch and ros2/launch_ros (Jazzy) importable for tests/test_launch_ros_real.py, without
# committing them: they are not on PyPI. Give the bare git directories of github:ros2/launch, ros2/launch_ros
# and ros2/rcl_interfaces (e.g. fetched mirrors) and an output folder outside the repository:
#   bash tests/graph_helpers/prepare_launch_ros.sh /tmp/launch-jazzy LAUNCH.git LAUNCH_ROS.git RCL_INTERFACES.git
# It exports the jazzy branch of each into the folder, builds composition_interfaces (launch_ros imports it)
# into .venv as ros2_ws/build_interfaces.sh builds this project's messages, and prints the variable to set:
#   export MOVREC_LAUNCH_ROS_PATH=/tmp/launch-jazzy/launch/launch:/tmp/launch-jazzy/launch_ros/launch_ros
# launch also needs osrf-pycommon (in ros2_ws/requirements.txt, so in .venv).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="$1"; shift
[ $# -eq 3 ] || { echo "usage: $0 OUT LAUNCH_GIT LAUNCH_ROS_GIT RCL_INTERFACES_GIT" >&2; exit 2; }
case "$(cd "$(dirname "$OUT")" && pwd)/" in "$ROOT"/*) echo "$OUT: keep it outside the repository" >&2; exit 2;; esac
mkdir -p "$OUT"
for pair in "launch:$1" "launch_ros:$2" "rcl_interfaces:$3"; do
  name="${pair%%:*}" git_dir="${pair#*:}"
  rm -rf "${OUT:?}/$name" && mkdir -p "$OUT/$name"
  git --git-dir="$git_dir" archive jazzy | tar -x -C "$OUT/$name"
  echo "$name: jazzy $(git --git-dir="$git_dir" rev-parse --short jazzy) ($(git --git-dir="$git_dir" describe --tags jazzy 2>/dev/null || echo untagged))" >&2
done
if ! "$ROOT/.venv/bin/python" -c 'import composition_interfaces.srv' 2>/dev/null; then
  bash "$ROOT/ros2_ws/build_interfaces.sh" "$OUT/rcl_interfaces/composition_interfaces"
fi
echo "export MOVREC_LAUNCH_ROS_PATH=$OUT/launch/launch:$OUT/launch_ros/launch_ros"
