"""The replay's hold for a detector that stopped counting: one ``lag_timeout_s``, then on at pace (real DDS)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip('rclpy')

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'


def test_a_detector_count_that_never_moves_holds_the_replay_once_not_every_frame(tmp_path, monkeypatch):
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import UInt64

    from movement_ros import qos

    if not BAG.is_dir():
        pytest.skip('needs bags/lasa_short')
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = os.environ.get('ROS_DOMAIN_ID', '57')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(domain))
    node = rclpy.create_node('stuck_detector', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    log = tmp_path / 'source.log'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=domain,
               ROS_LOG_DIR=str(tmp_path / 'log'))
    try:
        # A detector that counted 0 frames and then stopped (a dead publisher's last latched value).
        node.create_publisher(UInt64, 'motion_detector/frames_received', qos.LATCHED).publish(UInt64(data=0))
        started = time.monotonic()
        proc = subprocess.Popen(['timeout', '-s', 'KILL', '120', sys.executable, '-m', 'skeleton_source.node',
                                 '--ros-args', '-p', f'bags:=["{BAG}"]', '-p', 'rate:=20.0', '-p', 'max_lag_frames:=60',
                                 '-p', 'lag_timeout_s:=1.0', '-p', 'end_delay_s:=0.0', '-p', 'markers_topic:=""'],
                                env=env, stdout=open(log, 'w'), stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        while proc.poll() is None and time.monotonic() - started < 120:
            executor.spin_once(timeout_sec=0.05)
        code = proc.wait(timeout=10)
        wall = time.monotonic() - started
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    text = log.read_text()
    assert code == 0, text[-2000:]
    # One hold of 1 s, then the 2 587 frames at rate 20 (about 4.3 s): before, every frame past the 61st held 1 s.
    assert text.count('going on without holding until it counts again') == 1, text[-2000:]
    assert wall < 60, wall
