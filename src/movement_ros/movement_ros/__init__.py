"""ROS helpers shared by the nodes of the movement recognition graph."""
