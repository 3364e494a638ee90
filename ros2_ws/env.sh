# Environment for every process of this workspace that starts ROS 2 (source it; do not run it).
# DDS stays on loopback: ROS_LOCALHOST_ONLY is ignored by ROS 2 Kilted, the discovery range is not.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# No fixed ROS_DOMAIN_ID: when it is unset, `movrec launch`/`demo`/`replay-eval` and the test suite each take a
# free domain from MOVREC_DOMAIN_POOL (default 30-101) and hold it locked while they run
# (movement_ros/domains.py), so two checkouts, CI jobs or a demo beside the tests never meet. Set it to choose.
# Logs of ROS processes in a temporary directory unless the caller chose one.
if [ -z "${ROS_LOG_DIR:-}" ]; then
  ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/movrec-roslog.XXXXXX")"
  export ROS_LOG_DIR
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
