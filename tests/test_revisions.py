"""A movement that went on after its end was published: the recognizer node gives a final per revision.

Real DDS on loopback: the test publishes one movement's MovementSegment twice, the second time extended with
``revision`` 1 (as the motion detector does when the hand moves on within ``merge_gap_s``), and listens to the
DMP recognizer's ``~/recognition``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')

sys.path.insert(0, str(Path(__file__).parent / 'graph_helpers'))


def _letter(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The first LASA test letter in metres (0.4 m tall) at 30 Hz, its first ``n`` frames (all for n <= 0)."""
    from movement_common.datasets import load_lasa_split

    sample = load_lasa_split('test')[0]
    xy = np.asarray(sample.x, float)[:, :2]
    xy = (xy - xy.min(axis=0)) / np.ptp(xy[:, 1]) * 0.4
    t = np.linspace(0.0, 4.0, len(xy))
    tq = np.arange(0.0, 4.0, 1 / 30.0)
    x = np.column_stack([np.interp(tq, t, xy[:, 0]), np.interp(tq, t, xy[:, 1]), np.full(tq.size, -0.4)])
    return (tq[:n], x[:n]) if n > 0 else (tq, x)


def test_each_revision_of_a_movement_gets_its_own_final(tmp_path, procs, ros_env):
    from probe import probe_node

    from movement_interfaces.msg import MotionSample, MovementSegment, Recognition
    from movement_ros import qos
    from movement_ros.conversions import arrays_to_segment

    log = tmp_path / 'dmp.log'
    proc = procs.popen([sys.executable, '-m', 'movement_ros.recognizer_node', 'dmp',
                        'dmp_recognizer.recognizer:DmpRecognizer'], stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    finals: list[Recognition] = []
    try:
        with probe_node('revision_probe', int(ros_env['ROS_DOMAIN_ID'])) as (node, spin_until):
            seg_pub = node.create_publisher(MovementSegment, 'motion/segments', qos.SEGMENT)
            sample_pub = node.create_publisher(MotionSample, 'motion/samples', qos.SAMPLES)
            node.create_subscription(Recognition, 'dmp_recognizer/recognition',
                                     lambda m: finals.append(m) if not m.partial else None, qos.RECOGNITION)
            assert spin_until(lambda: seg_pub.get_subscription_count() == 1
                              and sample_pub.get_subscription_count() == 1
                              and node.count_publishers('dmp_recognizer/recognition') == 1, 60.0), log.read_text()
            spin_until(lambda: False, 1.0)   # our subscription to its recognition topic settles
            t_part, x_part = _letter(60)      # published at a pause half-way through the letter
            t_all, x_all = _letter(0)         # ... then the hand went on: the same movement, extended
            for rev, (t, x) in enumerate(((t_part, x_part), (t_all, x_all))):
                seg_pub.publish(arrays_to_segment(100.0 + t, x, 'body_1_1_skeleton_frame', '', '1_1', 1,
                                                  decided_s=100.0 + t[-1] + 0.2, revision=rev))
                assert spin_until(lambda rev=rev: len(finals) == rev + 1, 30.0), log.read_text()
    finally:
        procs.stop(proc, timeout=30)
    assert [f.revision for f in finals] == [0, 1]
    assert all(f.movement_id == 1 and f.body_id == '1_1' for f in finals)
    first, second = (f.movement_end.sec + 1e-9 * f.movement_end.nanosec for f in finals)
    assert second - first > 1.5   # the extended movement, recognized whole
