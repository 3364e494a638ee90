"""The motion detector node with its completion judge (completion_model): the graph's default HMM is loaded, each
movement's first MovementSegment goes out sooner than without it, with the same movements; a model that cannot
be loaded is one warning and the node detects as without a judge."""

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

SHAPES = ('Angle', 'CShape', 'Khamesh', 'Sine', 'Worm')


@pytest.fixture
def ros(ros_env):
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    yield
    rclpy.shutdown()


def _first_publications(node, frames) -> dict[int, float]:
    """Each movement's first MovementSegment as published on motion/segments: movement id -> decided (stamp)."""
    from movement_ros.conversions import s_to_stamp, stamp_to_s

    first: dict[int, float] = {}
    publish = node.segment_pub.publish

    def spy(msg):
        first.setdefault(int(msg.movement_id), stamp_to_s(msg.header.stamp))
        publish(msg)

    node.segment_pub.publish = spy
    for f in frames:
        node.process(f.frame_id, f.body_id, s_to_stamp(f.stamp_ns * 1e-9), f.positions, f.confidence,
                     list(f.layout.joints), f.layout.name)
    node.close()
    return first


def test_the_node_judges_completion_with_the_default_hmm_and_publishes_sooner(ros, tmp_path):
    from motion_detector.node import MotionDetectorNode
    from movement_common.datasets import load_lasa
    from movement_synthesis.synth import synthesize

    synth = synthesize(load_lasa(demos=[6], shapes=SHAPES), seed=4)
    ends = sorted(tag.end_s for tag in synth.tags)
    judged = MotionDetectorNode('judged_detector')
    plain = MotionDetectorNode('plain_detector', defaults={'completion_model': ''})
    broken = tmp_path / 'broken.npz'
    broken.write_bytes(b'not a model')
    fallback = MotionDetectorNode('fallback_detector', defaults={'completion_model': str(broken)})
    try:
        assert judged.completion_model is not None and plain.completion_model is None
        twin = MotionDetectorNode('twin_detector')  # a group's detectors share one loaded model
        assert twin.completion_model is judged.completion_model
        twin.destroy_node()
        assert fallback.completion_model is None  # logged, and the node goes on without a judge
        soon = _first_publications(judged, synth.frames)
        late = _first_publications(plain, synth.frames)
        assert _first_publications(fallback, synth.frames) == late
    finally:
        for node in (judged, plain, fallback):
            node.destroy_node()
    assert len(soon) == len(late) == len(ends) == judged.n_movements == plain.n_movements
    gained = np.array([late[k] - soon[k] for k in sorted(late)])
    assert np.median(gained) >= 0.1 and gained.min() >= -1e-9, np.round(gained, 3)
    waited = np.array([late[k] for k in sorted(late)]) - ends
    assert np.median(waited) >= 0.25  # without a judge: the pen's lift, 0.27-0.43 s after the letter


def test_a_completion_model_that_appears_later_is_taken_when_a_body_appears(ros, tmp_path):
    """A first start: the HMM recognizer is still training the default model when the detector starts."""
    import shutil

    from motion_detector.node import MotionDetectorNode
    from movement_ros.model_paths import default_model_path

    later = tmp_path / 'hmm_later.npz'
    node = MotionDetectorNode('waiting_detector', defaults={'completion_model': str(later)})
    try:
        assert node.completion_model is None
        assert node.new_segmenter().completion is None
        shutil.copyfile(default_model_path('hmm'), later)
        assert node.new_segmenter().completion is not None and node.completion_model is not None
    finally:
        node.destroy_node()
