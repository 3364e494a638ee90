"""Publish every kind of bad input to a running motion_detector and recognizer, then a good movement.

Run under ``timeout -s KILL`` by tests/test_graph_faults.py; DDS settings come from the environment.
Prints ``fed <kind>`` per scenario so the test can tell what was sent.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node

from movement_common.layouts import KINECT_V1
from movement_interfaces.msg import Skeleton
from movement_ros import qos
from movement_ros.conversions import s_to_stamp

LAY = KINECT_V1
T0 = 1_000.0


def body(hand: np.ndarray) -> np.ndarray:
    """A standing kinect_v1 skeleton (camera = common axes) 2 m away with the right hand at ``hand``."""
    p = np.zeros((LAY.n_joints, 3))
    p[:, 2] = 2.0
    p[LAY.index('HipCenter')] = (0.0, 0.0, 2.0)
    p[LAY.index('ShoulderCenter')] = (0.0, 0.45, 2.0)
    p[LAY.index('ShoulderLeft')] = (-0.18, 0.43, 2.0)
    p[LAY.index('ShoulderRight')] = (0.18, 0.43, 2.0)
    p[LAY.index('HandRight')] = hand
    return p


def skeleton(t: float, pos: np.ndarray, conf=None, layout='kinect_v1', names=None) -> Skeleton:
    m = Skeleton()
    m.header.stamp = s_to_stamp(t)
    m.header.frame_id = 'kinect_v1_link'
    m.body_id = 1
    m.layout = layout
    m.joint_names = list(LAY.joints) if names is None else names
    m.positions = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in pos]
    m.confidence = [2] * len(pos) if conf is None else conf
    return m


def path(t: np.ndarray, x: np.ndarray) -> Path:
    msg = Path()
    msg.header.frame_id = 'person'
    for ti, xi in zip(t, x, strict=True):
        ps = PoseStamped()
        ps.header.stamp = s_to_stamp(ti)
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in xi)
        msg.poses.append(ps)
    return msg


def main() -> int:
    rclpy.init()
    node = Node('bad_input_feeder')
    pub = node.create_publisher(Skeleton, 'skeleton', qos.SKELETON)
    seg = node.create_publisher(Path, 'motion/segment', qos.SEGMENT)
    deadline = time.monotonic() + 20
    while (pub.get_subscription_count() < 1 or seg.get_subscription_count() < 1) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.3)
    rest = np.array([0.25, -0.1, 1.9])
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
    seg.publish(Path())
    print('fed empty segment', flush=True)
    # Then a good movement through the detector: rise into the writing plane, a circle, lower.
    for _ in range(60):
        t += 1 / 30
        send(skeleton(t, body(rest)))
    plane = np.array([0.2, 0.4, 1.6])
    for k in range(20):
        t += 1 / 30
        send(skeleton(t, body(rest + (plane - rest) * (k + 1) / 20)))
    for k in range(60):
        t += 1 / 30
        a = np.pi * (1 - np.cos(np.pi * k / 59))
        send(skeleton(t, body(plane + 0.15 * np.array([np.sin(a), 1 - np.cos(a), 0.0]))))
    for k in range(20):
        t += 1 / 30
        send(skeleton(t, body(plane + (rest - plane) * (k + 1) / 20)))
    for _ in range(60):
        t += 1 / 30
        send(skeleton(t, body(rest)))
    print('fed good movement', flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
