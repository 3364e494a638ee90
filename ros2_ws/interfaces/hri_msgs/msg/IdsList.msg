# The ROS4HRI ids (REP-155) currently tracked, e.g. on /humans/bodies/tracked.
std_msgs/Header header
string[] ids
