"""The ROS4HRI bridge over DDS: /humans/bodies/tracked lists the bodies the detector sees, each with its
position topic and body_<id> frame; a body that leaves is dropped; after a detector restart (which reuses its own
body ids) every body gets a new id, none reused."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests' / 'graph_helpers'))
NS = '/hri_test'


def _start(procs, module: str, log: Path, *args: str) -> subprocess.Popen:
    return procs.popen([sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={NS}', *args],
                       stdout=open(log, 'a'), stderr=subprocess.STDOUT)


def test_the_bridge_lists_the_bodies_the_detector_sees_and_never_reuses_an_id(tmp_path, procs, ros_env):
    import rclpy
    from geometry_msgs.msg import PointStamped
    from hri_msgs.msg import IdsList
    from rclpy.node import Node
    from skeletons import REST, body, skeleton
    from tf2_msgs.msg import TFMessage

    from movement_interfaces.msg import Skeleton
    from movement_ros import qos

    det_log, bridge_log = tmp_path / 'detector.log', tmp_path / 'bridge.log'
    detector_args = ('-p', 'input_qos:=sensor', '-p', 'body_timeout_s:=0.5')
    detector = _start(procs, 'motion_detector.node', det_log, *detector_args)
    bridge = _start(procs, 'movement_ros.hri_bridge', bridge_log, '-p', 'body_timeout_s:=0.6')
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = Node('hri_tester', namespace=NS)
    tracked: list[list[str]] = []
    frames: set[str] = set()
    positions: dict[str, int] = {}
    try:
        node.create_subscription(IdsList, '/humans/bodies/tracked', lambda m: tracked.append(list(m.ids)),
                                 qos.RECOGNITION)
        node.create_subscription(TFMessage, '/tf', lambda m: frames.update(
            t.child_frame_id for t in m.transforms if t.child_frame_id.startswith('body_')
            and not t.child_frame_id.endswith('_skeleton_frame')), qos.TF)
        pub = node.create_publisher(Skeleton, 'skeleton', qos.SENSOR)

        def spin(seconds, until=None):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.02)
                if until is not None and until():
                    return True
            return until is None

        def stream(seconds, bodies, until=None):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                for b in bodies:
                    pub.publish(skeleton(time.time(), body(REST, x0=0.7 * b - 1.0), body_id=b))
                if spin(1 / 30, until):
                    return True
            return until is None

        def watch_positions(ids):
            for i in ids:
                if i not in positions:
                    positions[i] = 0
                    node.create_subscription(PointStamped, f'/humans/bodies/{i}/position',
                                             lambda m, i=i: positions.__setitem__(i, positions[i] + 1), qos.MARKERS)

        assert spin(30, lambda: pub.get_subscription_count() > 0 and tracked), bridge_log.read_text()
        # Event waits with room for a loaded machine (each returns as soon as its event is seen): beside two CPU
        # hogs the new position subscriptions took more than 5 s to match.
        assert stream(30, (1, 2), lambda: tracked and len(tracked[-1]) == 2), (tracked[-3:], det_log.read_text())
        first = set(tracked[-1])
        watch_positions(first)
        assert stream(30, (1, 2), lambda: all(positions.values()) and {f'body_{i}' for i in first} <= frames), \
            (positions, sorted(frames), bridge_log.read_text())
        assert stream(20, (1,), lambda: len(tracked[-1]) == 1), (tracked[-3:], bridge_log.read_text())  # 2 left
        kept = set(tracked[-1])
        assert kept < first
        os.killpg(detector.pid, signal.SIGKILL)                         # a detector restart: ids 1_1 ... again
        detector.wait(timeout=10)
        detector = _start(procs, 'motion_detector.node', det_log, *detector_args)
        assert stream(30, (1, 2), lambda: len(tracked[-1]) == 2 and not set(tracked[-1]) & first), \
            (tracked[-5:], bridge_log.read_text())
        every = set().union(*map(set, tracked))
        assert len(every) == 4, (tracked[-10:], bridge_log.read_text())  # 2 bodies, 2 runs: 4 ids, none reused
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for p in (detector, bridge):
            procs.stop(p, timeout=15)
