#!/usr/bin/env bash
# README command 1: set up if needed, then run the main job. Extra arguments go to `movrec demo`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/ros2_ws/setup.sh"
# shellcheck source=ros2_ws/env.sh
source "$ROOT/ros2_ws/env.sh"
cd "$ROOT"
exec "$ROOT/.venv/bin/movrec" demo "$@"
