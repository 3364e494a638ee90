"""A recognizer stand-in for the replay's ready gate: ``probe/ready`` (latched Bool) false, true after 3 s.

Subscribes to ``skeleton`` as the detector does and prints, as JSON, the wall time it turned ready and the
wall time the first skeleton arrived. Run by tests/test_graph_interfaces.py in a process group of its own.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.node import Node
from std_msgs.msg import Bool

from movement_interfaces.msg import Skeleton
from movement_ros import qos


def main() -> int:
    rclpy.init()
    node = Node('ready_gate')
    ready = node.create_publisher(Bool, 'probe/ready', qos.LATCHED)
    ready.publish(Bool(data=False))
    first: list[float] = []
    node.create_subscription(Skeleton, 'skeleton', lambda m: first or first.append(time.time()), qos.SKELETON_REPLAY)
    start = time.monotonic()
    ready_at = None
    while time.monotonic() - start < 30 and not first:
        rclpy.spin_once(node, timeout_sec=0.02)
        if ready_at is None and time.monotonic() - start > 3.0:
            ready.publish(Bool(data=True))
            ready_at = time.time()
    print(json.dumps({'ready_at': ready_at, 'first_frame_at': first[0] if first else None}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
