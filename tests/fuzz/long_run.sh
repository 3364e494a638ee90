#!/usr/bin/env bash
# The long fuzz run (issue 13): 5 000 cases per property (>= 20 000 per target) of every fuzz target, timed,
# in chunks of 1 000 cases of seeds 1-5; see long_run.py.
# Usage: bash tests/fuzz/long_run.sh [--jobs N] [--out FILE.json] [TARGET ...]   (an hour or more on 2 cores)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bash "$ROOT/ros2_ws/setup.sh"
# shellcheck source=ros2_ws/env.sh
source "$ROOT/ros2_ws/env.sh"
exec "$ROOT/.venv/bin/python" "$ROOT/tests/fuzz/long_run.py" "$@"
