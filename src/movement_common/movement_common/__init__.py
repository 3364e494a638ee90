"""ROS-free core shared by the movement recognition packages."""
