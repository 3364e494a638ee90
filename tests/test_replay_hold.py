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


@pytest.fixture
def detector_stand_in(ros_env):
    """A node in the test's domain that plays the detector's side of the flow control: (node, executor)."""
    from rclpy.executors import SingleThreadedExecutor

    if not BAG.is_dir():
        pytest.skip('needs bags/lasa_short')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('detector_stand_in', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def test_a_detector_count_that_never_moves_holds_the_replay_once_not_every_frame(tmp_path, procs, detector_stand_in):
    from std_msgs.msg import UInt64

    from movement_ros import qos

    node, executor = detector_stand_in
    log = tmp_path / 'source.log'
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
    text = log.read_text()
    assert code == 0, text[-2000:]  # None: still holding after 100 s
    # One hold of 1 s, then the 2 587 frames at rate 20 (about 4.3 s): before, every frame past the 61st held 1 s.
    assert text.count('going on without holding until it counts again') == 1, text[-2000:]


def test_the_replay_ends_only_once_the_detector_has_counted_every_frame(tmp_path, procs, detector_stand_in):
    """A graph stops at the source's end: with frames still in the detector's queue it would lose its last movement.
    Here a detector counts every frame but reports the last ones only after a pause: the source must wait."""
    from std_msgs.msg import UInt64

    from movement_interfaces.msg import Skeleton
    from movement_ros import qos

    node, executor = detector_stand_in
    log = tmp_path / 'source.log'
    received = [0]
    reported = [0]
    last_frame = [time.monotonic()]

    def on_frame(_msg) -> None:
        received[0] += 1
        last_frame[0] = time.monotonic()
        if received[0] % 100 == 0:     # mid-replay reports, as a busy detector's; the last ones come late
            report(received[0])

    def report(n: int) -> None:
        reported[0] = n
        count_pub.publish(UInt64(data=n))

    count_pub = node.create_publisher(UInt64, 'motion_detector/frames_received', qos.LATCHED)
    node.create_subscription(Skeleton, 'skeleton', on_frame, qos.SKELETON_REPLAY)
    report(0)
    started = time.monotonic()
    proc = procs.popen([sys.executable, '-m', 'skeleton_source.node', '--ros-args', '-p', f'bags:=["{BAG}"]',
                        '-p', 'rate:=10.0', '-p', 'max_lag_frames:=300', '-p', 'wait_for_subscribers:=1',
                        '-p', 'end_delay_s:=0.0', '-p', 'markers_topic:=""'],
                       stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    at_exit = None
    while time.monotonic() - started < 100:
        executor.spin_once(timeout_sec=0.01)
        if proc.poll() is not None:
            at_exit = reported[0]
            break
        # The replay's frames have stopped coming for a second: report them all now.
        if received[0] and reported[0] != received[0] and time.monotonic() - last_frame[0] > 1.0:
            report(received[0])
    code = proc.poll()
    text = log.read_text()
    assert code == 0, text[-2000:]
    # It ended after the full count, not with the last 87 frames unreported (before: at once after the last frame).
    # (The flow control, max_lag_frames, keeps a slow stand-in from losing frames on a loaded machine.)
    assert at_exit == received[0] == 2587, (at_exit, received[0], text[-2000:])
    assert 'fewer than were sent' not in text, text[-2000:]
