"""Gaussian hidden Markov model movement recognizer (ROS-free core on hmmlearn, and ROS 2 node)."""
