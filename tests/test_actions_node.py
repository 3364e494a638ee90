"""The motion detector node in the actions profile: the profile parameter gives the defaults, explicit ones win."""

import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip('rclpy')
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture
def ros(ros_env):
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    yield
    rclpy.shutdown()


def test_the_node_in_the_actions_profile_tags_each_action_of_either_hand(ros):
    from test_actions import _synth_actions

    from motion_detector.node import MotionDetectorNode
    from movement_common.layouts import KINECT_V2
    from movement_ros.conversions import s_to_stamp

    letters = MotionDetectorNode('letters_detector')
    assert letters.cfg.signal == 'hand' and letters.cfg.pen_depth_m == 0.3
    node = MotionDetectorNode('actions_detector', defaults={'profile': 'actions', 'merge_gap_s': 0.4})
    try:
        assert node.cfg.signal == 'body' and node.cfg.pen_depth_m == 0 and node.cfg.window_s == 0.6
        assert node.cfg.merge_gap_s == 0.4  # set explicitly: wins over the profile's 0.3
        t, pos, conf, truth = _synth_actions()
        for det in (letters, node):
            for k in range(t.size):
                det.process('cam', 1, s_to_stamp(float(t[k])), pos[k], conf[k], list(KINECT_V2.joints),
                            KINECT_V2.name)
        assert node.n_movements == len(truth)
        for (_body, s, e), (ts, te) in zip(node.detected, truth, strict=True):
            assert abs(s - ts) <= 0.5 and abs(e - te) <= 0.5
        assert letters.n_movements < len(truth)
    finally:
        node.destroy_node()
        letters.destroy_node()


def _feed(node, t, pos, conf, stop: int, start: int = 0) -> None:
    from movement_common.layouts import KINECT_V2
    from movement_ros.conversions import s_to_stamp

    for k in range(start, stop):
        node.process('cam', 1, s_to_stamp(float(t[k])), pos[k], conf[k], list(KINECT_V2.joints), KINECT_V2.name)


@pytest.mark.parametrize('profile', ['actions', 'letters'])
def test_a_movement_in_progress_when_the_stream_stops_is_closed_and_published(ros, profile):
    """The end of a replay or a camera gone quiet (no frame for longer than max_bridge_s, steady time), the node
    shutting down, a looping bag: the movement in progress is published, not lost."""
    import time

    from rclpy.executors import SingleThreadedExecutor
    from test_actions import _synth_actions

    from motion_detector.node import MotionDetectorNode
    from movement_interfaces.msg import MovementSegment
    from movement_ros import qos

    t, pos, conf, truth = _synth_actions()
    if profile == 'letters':  # the right hand writes in front of the shoulders: the letters' pen is down
        from movement_common.layouts import KINECT_V2

        pos[:, KINECT_V2.index('HandRight'), 2] -= 0.45
    # The stream stops three quarters into the second action, the hand on its way down.
    stop = int(np.searchsorted(t, truth[1][0] + 0.75 * (truth[1][1] - truth[1][0])))
    node = MotionDetectorNode('stopping_detector', defaults={'profile': profile})
    listener = rclpy.create_node('segment_listener')
    got: list[MovementSegment] = []
    listener.create_subscription(MovementSegment, 'motion/segments', got.append, qos.SEGMENT)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(listener)
    try:
        _feed(node, t, pos, conf, stop)
        before = node.n_movements
        assert node.bodies.find('1_1').in_movement
        end = time.monotonic() + 10.0
        while node.n_movements == before and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)  # silence: no frame for longer than max_bridge_s
        assert node.n_movements == before + 1
        start, stop_s = node.detected[-1][1:]
        assert abs(start - truth[1][0]) <= 0.5 and t[stop - 1] - 0.5 <= stop_s <= t[stop - 1]
        end = time.monotonic() + 5.0
        while len(got) < node.n_movements and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        assert len(got) == node.n_movements  # published on motion/segments, the closed one too
        # A looping bag: the clock jumps back in a movement; then the node shuts down in another.
        _feed(node, t, pos, conf, stop)
        n = node.n_movements
        _feed(node, t, pos, conf, 1)
        assert node.n_movements == n + 1  # closed at the clock jump
        _feed(node, t, pos, conf, stop, start=1)
        n = node.n_movements
        assert node.bodies.find('1_1').in_movement
        node.close()
        assert node.n_movements == n + 1  # closed at shutdown
    finally:
        ex.shutdown()
        listener.destroy_node()
        node.destroy_node()
