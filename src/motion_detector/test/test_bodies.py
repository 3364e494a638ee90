"""Every body on its own (ROS-free): states per camera frame and sensor id, expiry, clean reappearance."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from motion_detector.bodies import CLOCK_JUMP, DUPLICATE, OUT_OF_ORDER, BodyState, BodyTracks
from motion_detector.detection import DetectorConfig, MotionSegmenter
from motion_detector.skeleton_input import read_frame
from movement_common.layouts import KINECT_V1
from movement_synthesis.testing import standing_skeleton

LAY = KINECT_V1


def _tracks(timeout_s: float = 1.0, max_bodies: int = 16) -> BodyTracks:
    return BodyTracks(lambda: MotionSegmenter(DetectorConfig()), 1.0, timeout_s, max_bodies)


def _frame(hand):
    return read_frame(standing_skeleton(hand), np.full(LAY.n_joints, 2, np.uint8), list(LAY.joints), 'kinect_v1')


def test_same_sensor_id_on_two_cameras_are_two_bodies():
    tracks = _tracks()
    a, _ = tracks.get('cam_a', 1, 0.0)
    b, _ = tracks.get('cam_b', 1, 0.0)
    assert a is not b and a.body_id != b.body_id and len(tracks) == 2
    assert tracks.get('cam_a', 1, 0.1)[0] is a


def test_a_body_unseen_expires_and_comes_back_clean_with_a_new_id():
    tracks = _tracks(timeout_s=1.0)
    a, _ = tracks.get('cam', 1, 0.0)
    a.movement_id = 3
    other, _ = tracks.get('cam', 2, 0.0)
    tracks.get('cam', 2, 0.9)
    assert [s.body_id for s in tracks.expire(1.5)] == [a.body_id]  # body 2 was seen at 0.9 s
    again, _ = tracks.get('cam', 1, 2.0)
    assert again is not a and again.body_id != a.body_id and again.movement_id == 0 and again.last_t is None
    assert tracks.find(other.body_id) is other


def test_a_clock_that_jumps_back_expires_nothing_at_once():
    tracks = _tracks(timeout_s=1.0)
    tracks.get('cam', 1, 100.0)
    assert tracks.expire(5.0) == [] and len(tracks) == 1
    assert len(tracks.expire(6.5)) == 1


def test_too_many_bodies_evicts_the_longest_unseen():
    tracks = _tracks(max_bodies=2)
    first, _ = tracks.get('cam', 1, 0.0)
    tracks.get('cam', 2, 1.0)
    _, evicted = tracks.get('cam', 3, 2.0)
    assert evicted == [first] and len(tracks) == 2


def test_stamps_per_body_and_movement_numbers():
    tracks = _tracks()
    s, _ = tracks.get('cam', 1, 0.0)
    rest, plane = np.array([0.25, -0.1, 1.9]), np.array([0.2, 0.4, 1.6])
    hands = [rest] * 60 + [rest + (plane - rest) * (k + 1) / 20 for k in range(20)]
    hands += [plane + 0.15 * np.array([np.sin(a), 1 - np.cos(a), 0]) for a in np.linspace(0, 2 * np.pi, 60)]
    hands += [plane + (rest - plane) * (k + 1) / 20 for k in range(20)] + [rest] * 60
    kinds = []
    for k, hand in enumerate(hands):
        t = 10.0 + k / 30
        assert s.check_stamp(t, 1.0) is None
        kinds += [e.kind for e in s.step(t, _frame(hand))]
    assert kinds.count('start') == 1 and kinds.count('end') == 1 and s.movement_id == 1 and len(s.detected) == 1
    last = s.last_t
    assert s.check_stamp(last, 1.0) == DUPLICATE and s.check_stamp(last - 0.1, 1.0) == OUT_OF_ORDER
    assert s.check_stamp(last - 30.0, 1.0) == CLOCK_JUMP and s.last_t is None  # restarted, same body


def test_idle_samples_once_a_period_but_every_movement_frame_and_the_edge_after_it():
    segmenter = SimpleNamespace(in_movement=False)   # stands for the segmenter's verdict per frame
    state = BodyState('', 1, 'body_1', segmenter, None, 0.0)
    sent = []

    def frame(t: float, moving: bool) -> None:
        segmenter.in_movement = moving
        if state.sample_due(t, 1.0):
            state.sampled(t, moving)
            sent.append((round(t, 3), moving))

    for k in range(90):          # 3 s idle: the first frame, then one a second
        frame(k / 30, False)
    for k in range(90, 120):     # 1 s of a movement: every frame
        frame(k / 30, True)
    for k in range(120, 150):    # idle again: the edge at once, then a second later
        frame(k / 30, False)
    frame(200.0, False)
    frame(5.0, False)            # the clock went back (a looping bag): a sample at once
    idle_before = [t for t, m in sent if not m and t < 3]
    assert idle_before == [0.0, 1.0, 2.0]
    assert [t for t, m in sent if m] == [round(k / 30, 3) for k in range(90, 120)]
    assert [t for t, m in sent if not m and t >= 3] == [4.0, 200.0, 5.0]
    state.sampled_active = None
    assert all(state.sample_due(t, 0.0) for t in (0.0, 0.01))   # 0: every frame


def test_the_body_position_is_the_torso_over_the_movement():
    """Where the person stood (MovementSegment.body_position): the spine mid averaged over the movement's frames,
    in the camera's coordinates; NaN before any movement."""
    tracks = _tracks()
    s, _ = tracks.get('cam', 1, 0.0)
    assert np.all(np.isnan(s.body_position()))
    rest, plane = np.array([0.25, -0.1, 1.9]), np.array([0.2, 0.4, 1.6])
    hands = [rest] * 60 + [rest + (plane - rest) * (k + 1) / 20 for k in range(20)]
    hands += [plane + 0.15 * np.array([np.sin(a), 1 - np.cos(a), 0]) for a in np.linspace(0, 2 * np.pi, 60)]
    hands += [plane + (rest - plane) * (k + 1) / 20 for k in range(20)] + [rest] * 60
    ended = None
    for k, hand in enumerate(hands):
        x0 = 0.5 if k >= 60 else 0.0                 # the person stepped sideways before writing
        frame = read_frame(standing_skeleton(hand - [x0, 0, 0], x0), np.full(LAY.n_joints, 2, np.uint8),
                           list(LAY.joints), 'kinect_v1')
        if any(e.kind == 'end' for e in s.step(10.0 + k / 30, frame)):
            ended = s.body_position()
    assert ended is not None
    np.testing.assert_allclose(ended, [0.5, 0.225, 2.0], atol=1e-9)   # hip centre (0) and shoulder centre (0.45)
