#!/usr/bin/env bash
# Generate a ROS 2 interface package (ament_cmake + rosidl) and install it into the venv, as /opt/ros does:
#   bash ros2_ws/build_interfaces.sh PACKAGE_SOURCE_DIR
# Used by ros2_ws/setup.sh (movement_interfaces, and the tf2_msgs / hri_msgs messages this project publishes,
# which are not on PyPI) and by tests/graph_helpers/prepare_launch_ros.sh. The message wheels' exported CMake
# files name the wheel build machine's Python; they are pointed at the venv's first (idempotent).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PY="$VENV/bin/python"
SRC="$(cd "$1" && pwd)"
NAME="$(basename "$SRC")"

PYINC=$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
NPINC=$("$PY" -c 'import numpy; print(numpy.get_include())')
# (|| true: once patched nothing matches, and grep's status 1 must not fail the pipeline under pipefail)
{ grep -rl --include='*.cmake' '/opt/python/cp311-cp311/' "$VENV/share" 2>/dev/null || true; } | while read -r f; do
  sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#$PYINC#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPINC#g" "$f"
done
BUILD="$VENV/build/$NAME"
rm -rf "$BUILD"
mkdir -p "$BUILD"
export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
cmake -S "$SRC" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$PY" -DBUILD_TESTING=OFF >"$BUILD/configure.log" 2>&1 \
  || { tail -30 "$BUILD/configure.log" >&2; exit 1; }
cmake --build "$BUILD" -j2 >"$BUILD/build.log" 2>&1 || { tail -30 "$BUILD/build.log" >&2; exit 1; }
cmake --install "$BUILD" >"$BUILD/install.log" 2>&1 || { tail -30 "$BUILD/install.log" >&2; exit 1; }
"$PY" -c "import $NAME.msg" 2>/dev/null || "$PY" -c "import $NAME.srv" \
  || { echo "$NAME does not import after the build" >&2; exit 1; }
