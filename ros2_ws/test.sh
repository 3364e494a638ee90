#!/usr/bin/env bash
# README command 2: set up if needed, then run the tests.
#   bash ros2_ws/test.sh            every test (unit, command line, ROS graphs) on MOVREC_TEST_JOBS xdist workers
#                                   (default 3; each worker and each graph test takes a ROS domain of its own)
#   bash ros2_ws/test.sh --quick    unit tests and fast command-line tests only (-m "not ros and not slow")
# Extra arguments go to pytest, e.g. `bash ros2_ws/test.sh -k dmp` or a file (`tests/test_graph_e2e.py`: only
# that; without paths pytest.ini's testpaths, src and tests); `-n 0` runs in one process.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/ros2_ws/setup.sh"
# shellcheck source=ros2_ws/env.sh
source "$ROOT/ros2_ws/env.sh"
cd "$ROOT"
layer=()
if [ "${1:-}" = "--quick" ]; then
  shift
  layer=(-m "not ros and not slow")
fi
# loadfile: a module's tests stay on one worker, so a graph shared by them (a module fixture) runs once.
exec "$ROOT/.venv/bin/python" -m pytest -q -p no:cacheprovider -n "${MOVREC_TEST_JOBS:-3}" --dist loadfile \
  "${layer[@]}" "$@"
