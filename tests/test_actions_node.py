"""The motion detector node in the actions profile: the profile parameter gives the defaults, explicit ones win."""

import sys
from pathlib import Path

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
