"""Replays recorded depth-camera skeleton streams from rosbag2 bags, publishing skeletons and /clock."""
