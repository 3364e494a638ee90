#!/usr/bin/env bash
# README command 2: set up if needed, then run every test (unit tests of each package and end-to-end tests).
# Extra arguments go to pytest, e.g. `bash ros2_ws/test.sh -k dmp`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/ros2_ws/setup.sh"
# shellcheck source=ros2_ws/env.sh
source "$ROOT/ros2_ws/env.sh"
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider src tests "$@"
