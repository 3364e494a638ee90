"""Publish every kind of bad input to a running motion_detector and recognizer, then a good movement.

The house's bad inputs too (issue 9): Azure Kinect markers of a body with missing joints, a second
camera reporting the same body id (then falling silent), and a body id that jumps: the good movement
comes from the body's new id.

Started by tests/test_graph_faults.py through the ``procs`` fixture (a process group that dies with the test);
the ROS domain and DDS settings come from the environment (``ros_env``).
Prints ``fed <kind>`` per scenario so the test can tell what was sent.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from skeletons import LAY, REST, body, skeleton, writing_hands
from visualization_msgs.msg import Marker, MarkerArray

from movement_interfaces.msg import MovementSegment, Skeleton
from movement_ros import qos
from movement_ros.conversions import arrays_to_segment, s_to_stamp

T0 = 1_000.0


def path(t: np.ndarray, x: np.ndarray) -> MovementSegment:
    return arrays_to_segment(t, x, 'body_1_1_skeleton_frame', body_id='1_1', movement_id=1)


def markers(t: float, bodies: dict[int, int]) -> MarkerArray:
    """An Azure Kinect driver MarkerArray: body -> number of joint markers (32 is complete)."""
    out = MarkerArray()
    for b, n in bodies.items():
        for j in range(n):
            m = Marker(id=b * 100 + j, type=Marker.SPHERE, action=Marker.ADD)
            m.header.stamp = s_to_stamp(t)
            m.header.frame_id = 'depth_camera_link'
            m.pose.position.x, m.pose.position.y, m.pose.position.z = 0.01 * j, -0.5 + 0.03 * j, 2.0
            m.pose.orientation.w = 1.0
            out.markers.append(m)
    return out


def main() -> int:
    rclpy.init()
    node = Node('bad_input_feeder')
    pub = node.create_publisher(Skeleton, 'skeleton', qos.SKELETON)
    seg = node.create_publisher(MovementSegment, 'motion/segments', qos.SEGMENT)
    mk = node.create_publisher(MarkerArray, 'body_tracking_data', qos.SKELETON_REPLAY)
    deadline = time.monotonic() + 20
    while (min(pub.get_subscription_count(), seg.get_subscription_count(), mk.get_subscription_count()) < 1
           and time.monotonic() < deadline):
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.3)
    rest = REST
    t = T0

    def send(msg, label=None, n=1):
        for _ in range(n):
            pub.publish(msg)
        if label:
            print(f'fed {label}', flush=True)
        time.sleep(0.003)

    for _ in range(30):  # a few good frames first
        t += 1 / 30
        send(skeleton(t, body(rest)))
    bad = body(rest)
    bad[LAY.index('HandRight')] = (np.nan, 0.0, 2.0)
    for _ in range(3):
        t += 1 / 30
        send(skeleton(t, bad), 'nan')
    bad = body(rest)
    bad[LAY.index('HandRight')] = (np.inf, 0.0, 2.0)
    t += 1 / 30
    send(skeleton(t, bad), 'inf')
    for _ in range(2):
        t += 1 / 30
        send(skeleton(t, np.zeros((0, 3)), conf=[], names=[]), 'empty')
    t += 1 / 30
    send(skeleton(t, body(rest)[:15], conf=[2] * 15, names=list(LAY.joints[:15])), 'joint count')
    conf = [2] * LAY.n_joints
    conf[LAY.index('HandRight')] = 0
    t += 1 / 30
    send(skeleton(t, body(rest), conf=conf), 'hand not tracked')
    names = list(LAY.joints)
    names[LAY.index('HandRight')] = 'SomethingElse'
    t += 1 / 30
    send(skeleton(t, body(rest), names=names), 'missing hand joint')
    t += 1 / 30
    send(skeleton(t, body(rest)))
    send(skeleton(t, body(rest)), 'duplicate')
    send(skeleton(t - 0.1, body(rest)), 'out of order')
    t -= 30.0
    send(skeleton(t, body(rest)), 'clock jump')
    # Segments the recognizer cannot use.
    seg.publish(path(np.array([1.0, 1.01]), np.zeros((2, 3))))
    print('fed short segment', flush=True)
    tt = np.linspace(2.0, 3.0, 30)
    seg.publish(path(tt, np.zeros((30, 3))))
    print('fed zero-extent segment', flush=True)
    seg.publish(path(tt, np.full((30, 3), np.nan)))
    print('fed nan segment', flush=True)
    seg.publish(MovementSegment())
    print('fed empty segment', flush=True)
    # The house: markers of a body with a missing joint (and a complete one beside it).
    mk.publish(markers(t, {7: 31, 8: 32}))
    print('fed missing joints', flush=True)
    # A second camera reporting the same body id for a while, then falling silent.
    for _ in range(10):
        t += 1 / 30
        send(skeleton(t, body(rest)))
        send(skeleton(t, body(rest, x0=0.5), frame_id='second_camera'))
    print('fed same id on two cameras', flush=True)
    # The body id jumps (1 -> 3); the good movement comes from the new id, with the old ones gone.
    time.sleep(1.5)
    print('fed silent camera', flush=True)
    # Then a good movement through the detector: rise into the writing plane, a circle, lower.
    for hand in writing_hands():
        t += 1 / 30
        send(skeleton(t, body(hand), body_id=3))
    print('fed good movement', flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
