# Environment for every process of this workspace that starts ROS 2 (source it; do not run it).
# DDS stays on loopback: ROS_LOCALHOST_ONLY is ignored by ROS 2 Kilted, the discovery range is not.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# A fixed domain for this project, so its tests never meet another graph; override to run several at once.
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-57}"
# Logs of ROS processes in a temporary directory unless the caller chose one.
if [ -z "${ROS_LOG_DIR:-}" ]; then
  ROS_LOG_DIR="$(mktemp -d "${TMPDIR:-/tmp}/movrec-roslog.XXXXXX")"
  export ROS_LOG_DIR
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
