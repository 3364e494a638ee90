"""``motion_detector_group``: several cameras' detectors in one process, each still a node of its own.

Real DDS on loopback: the test publishes a writing hand on ``cam_a/skeleton`` and a body standing still on
``cam_b/skeleton`` and listens to the shared ``motion/samples`` and ``motion/segments``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')

sys.path.insert(0, str(Path(__file__).parent / 'graph_helpers'))


def _group(procs, args: list[str], log: Path) -> subprocess.Popen:
    return procs.popen([sys.executable, '-m', 'motion_detector.group', *args], stdout=open(log, 'w'),
                       stderr=subprocess.STDOUT)


def test_a_camera_name_that_is_no_ros_name_stops_the_group_at_start_with_one_line(tmp_path, procs):
    log = tmp_path / 'group.log'
    proc = _group(procs, ['cam_a', 'living room'], log)
    assert proc.wait(timeout=60) == 78   # EX_CONFIG (runner.START_FAILURE)
    text = log.read_text()
    assert 'camera names must be ROS name tokens' in text and "'living room'" in text
    assert 'Traceback' not in text
    proc = _group(procs, [], log)
    assert proc.wait(timeout=60) == 78   # EX_CONFIG (runner.START_FAILURE)
    assert 'usage: motion_detector_group CAMERA' in log.read_text()


def test_each_camera_gets_its_own_node_inputs_and_movements_and_idle_samples_are_thinned(tmp_path, procs, ros_env):
    import numpy as np
    from rclpy.executors import SingleThreadedExecutor
    from skeletons import REST, body, skeleton, writing_hands
    from std_msgs.msg import UInt64

    from movement_interfaces.msg import MotionSample, MovementSegment, Skeleton
    from movement_ros import qos

    log = tmp_path / 'group.log'
    params = tmp_path / 'house.yaml'
    # The common section reaches every camera's node; a camera's own section wins over it.
    params.write_text('/**/motion_detector:\n  ros__parameters:\n    input_qos: replay\n    body_timeout_s: 30.0\n'
                      '    idle_sample_period_s: 0.5\n'
                      '/**/motion_detector_cam_b:\n  ros__parameters:\n    idle_sample_period_s: 2.0\n',
                      encoding='utf-8')
    proc = _group(procs, ['cam_a', 'cam_b', '--ros-args', '--params-file', str(params)], log)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('group_probe', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    samples: list[MotionSample] = []
    segments: list[MovementSegment] = []
    counts: dict[str, int] = {}
    try:
        pubs = {c: node.create_publisher(Skeleton, f'{c}/skeleton', qos.SKELETON_REPLAY) for c in ('cam_a', 'cam_b')}
        node.create_subscription(MotionSample, 'motion/samples', samples.append, qos.SAMPLES)
        node.create_subscription(MovementSegment, 'motion/segments', segments.append, qos.SEGMENT)
        for c in ('cam_a', 'cam_b'):
            node.create_subscription(UInt64, f'motion_detector_{c}/frames_received',
                                     lambda m, c=c: counts.__setitem__(c, int(m.data)), qos.LATCHED)

        def spin_until(cond, seconds: float) -> bool:
            end = time.monotonic() + seconds
            while time.monotonic() < end and not cond():
                executor.spin_once(timeout_sec=0.05)
            return cond()

        def connected() -> bool:
            return (all(p.get_subscription_count() == 1 for p in pubs.values())
                    and node.count_publishers('motion/samples') == 2 and node.count_publishers('motion/segments') == 2)

        assert spin_until(connected, 60.0), (log.read_text(), proc.poll())
        hands = writing_hands()
        for k, hand in enumerate(hands):
            t = 100.0 + k / 30.0
            pubs['cam_a'].publish(skeleton(t, body(hand)))
            pubs['cam_b'].publish(skeleton(t, body(np.asarray(REST), x0=0.5), body_id=3))
            executor.spin_once(timeout_sec=0.003)
        n = len(hands)
        assert spin_until(lambda: counts.get('cam_a') == n and counts.get('cam_b') == n and segments, 30.0), counts
        spin_until(lambda: False, 1.0)   # the last samples
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        procs.stop(proc, timeout=30)
    text = log.read_text()
    assert '[motion_detector_cam_a]' in text and '[motion_detector_cam_b]' in text, text
    assert 'cam_a/skeleton' in text and 'cam_b/skeleton' in text
    assert [s.camera for s in segments] == ['cam_a']
    seg = segments[0]
    assert seg.body_id.endswith('1') and len(seg.positions) > 40
    # Where the writer stood, in the camera's own frame (the person frame is the segment's): hip and shoulder
    # centre of the standing skeleton 2 m in front, whatever the output frame.
    bp = seg.body_position
    assert abs(bp.x) < 1e-6 and abs(bp.y - 0.225) < 1e-6 and abs(bp.z - 2.0) < 1e-6, bp
    by_cam = {c: [s for s in samples if s.camera == c] for c in ('cam_a', 'cam_b')}
    # The standing body: idle throughout, one sample per 2 s (its own section) of its ~6.7 s, not one per frame.
    idle = by_cam['cam_b']
    assert idle and all(s.state == MotionSample.IDLE for s in idle)
    assert 3 <= len(idle) <= 4, len(idle)
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in idle]
    assert min(np.diff(stamps)) >= 2.0 - 1e-6
    # The writer: every frame of the movement, then the idle edge that closes it, then one a second.
    writer = by_cam['cam_a']
    states = [s.state for s in writer]
    first, last = states.index(MotionSample.ACTIVE), len(states) - 1 - states[::-1].index(MotionSample.ACTIVE)
    # Before it, the 2 s of rest at one sample per 0.5 s (the common section, not the node's default of 1 s).
    assert 4 <= first <= 5, states[:first]
    active = writer[first:last + 1]
    assert all(s.state == MotionSample.ACTIVE for s in active) and len(active) > 40
    t_active = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in active]
    assert max(np.diff(t_active)) < 1.5 / 30.0   # no frame of the movement left out
    edge = writer[last + 1]
    assert edge.state == MotionSample.IDLE and edge.movement_id == active[-1].movement_id == 1
    edge_t = edge.header.stamp.sec + edge.header.stamp.nanosec * 1e-9
    assert abs(edge_t - t_active[-1] - 1 / 30.0) < 1e-3   # the very next frame
    assert len(writer) < len(hands) / 2
