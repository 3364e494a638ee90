"""The replay's hold for a detector that stopped counting: one ``lag_timeout_s``, then on at pace (real DDS)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'


def test_a_detector_count_that_never_moves_holds_the_replay_once_not_every_frame(tmp_path, procs, ros_env):
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import UInt64

    from movement_ros import qos

    if not BAG.is_dir():
        pytest.skip('needs bags/lasa_short')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('stuck_detector', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    log = tmp_path / 'source.log'
    try:
        # A detector that counted 0 frames and then stopped (a dead publisher's last latched value).
        node.create_publisher(UInt64, 'motion_detector/frames_received', qos.LATCHED).publish(UInt64(data=0))
        started = time.monotonic()
        proc = procs.popen([sys.executable, '-m', 'skeleton_source.node', '--ros-args', '-p', f'bags:=["{BAG}"]',
                            '-p', 'rate:=20.0', '-p', 'max_lag_frames:=60', '-p', 'lag_timeout_s:=1.0',
                            '-p', 'end_delay_s:=0.0', '-p', 'markers_topic:=""'],
                           stdout=open(log, 'w'), stderr=subprocess.STDOUT)
        # A generous limit, not a timing: holding every frame past the 61st for 1 s would take 2 500 s.
        while proc.poll() is None and time.monotonic() - started < 100:
            executor.spin_once(timeout_sec=0.05)
        code = proc.poll()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    text = log.read_text()
    assert code == 0, text[-2000:]  # None: still holding after 100 s
    # One hold of 1 s, then the 2 587 frames at rate 20 (about 4.3 s): before, every frame past the 61st held 1 s.
    assert text.count('going on without holding until it counts again') == 1, text[-2000:]
