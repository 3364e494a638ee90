"""Synthesised recordings for tests, benchmarks and ``movrec make-bag``: skeletons writing letters in the air,
house scenes, everyday non-letter movements, shapes outside the vocabulary and test fixtures.

ROS-free and not part of a robot's runtime: the nodes never import it, and editing it does not retrain the
default models (``ros2_ws/setup.sh`` hashes only the recognition code).
"""
