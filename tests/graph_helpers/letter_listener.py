"""A robot-side consumer for tests: print every label on ``recognized_letter`` as ``letter <label>``.

Started by the tests through the ``procs`` fixture (a process group that dies with the test); the ROS domain and
DDS settings come from the environment (``ros_env``). Subscribes reliable and volatile,
which matches a volatile or a transient-local publisher; ends on SIGINT/SIGTERM.
"""

from __future__ import annotations

import signal
import sys

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String


def main() -> int:
    rclpy.init()
    node = Node('letter_listener')
    node.create_subscription(String, 'recognized_letter',
                             lambda msg: print(f'letter {msg.data}', flush=True),
                             QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    print('listening', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
