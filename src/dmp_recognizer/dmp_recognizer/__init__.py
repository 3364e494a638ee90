"""Dynamic Movement Primitive library and DMP-based movement recognizer (ROS-free core and ROS 2 node)."""
