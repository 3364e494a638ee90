"""The person frame makes a letter independent of where the person stands and how they are turned."""

import numpy as np

from motion_detector.person_frame import PersonFrame, person_axes


def _rot_y(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _torso(rot: np.ndarray, origin: np.ndarray) -> dict[str, np.ndarray]:
    local = {'ls': np.array([-0.2, 0.0, 0.0]), 'rs': np.array([0.2, 0.0, 0.0]),
             'sb': np.array([0.0, -0.5, 0.0]), 'st': np.array([0.0, 0.02, 0.0])}
    return {k: origin + rot @ v for k, v in local.items()}


def test_facing_person_has_camera_axes():
    j = _torso(np.eye(3), np.array([0.0, 0.3, 2.0]))
    np.testing.assert_allclose(person_axes(j['ls'], j['rs'], j['sb'], j['st']), np.eye(3), atol=1e-9)


def test_letter_reads_the_same_when_turned_and_moved():
    letter = np.column_stack([np.linspace(-0.1, 0.1, 20), np.sin(np.linspace(0, 3, 20)) * 0.1, np.zeros(20)])
    out = []
    for deg, origin in ((0, [0, 0.2, 1.5]), (35, [0.8, 0.1, 3.5]), (-50, [-1.0, 0.4, 2.2])):
        rot, o = _rot_y(deg), np.asarray(origin, float)
        j = _torso(rot, o)
        frame = PersonFrame(tau_s=0.0)
        assert frame.update(0.0, j['ls'], j['rs'], j['sb'], j['st'])
        hand_cam = o + letter @ rot.T + np.array([0.1, 0.0, -0.3]) @ rot.T
        out.append(frame.to_person(hand_cam))
    for other in out[1:]:
        np.testing.assert_allclose(other, out[0], atol=1e-9)


def test_degenerate_torso_is_refused_and_frame_keeps_last():
    frame = PersonFrame(tau_s=0.0)
    j = _torso(np.eye(3), np.zeros(3))
    frame.update(0.0, j['ls'], j['rs'], j['sb'], j['st'])
    assert not frame.update(0.1, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    assert not frame.update(0.2, np.full(3, np.nan), j['rs'], j['sb'], j['st'])
    np.testing.assert_allclose(frame.rotation, np.eye(3), atol=1e-9)


def test_frozen_frame_does_not_move():
    frame = PersonFrame(tau_s=0.0)
    j = _torso(np.eye(3), np.zeros(3))
    frame.update(0.0, j['ls'], j['rs'], j['sb'], j['st'])
    frame.frozen = True
    j2 = _torso(_rot_y(40), np.ones(3))
    frame.update(1.0, j2['ls'], j2['rs'], j2['sb'], j2['st'])
    np.testing.assert_allclose(frame.rotation, np.eye(3), atol=1e-9)


def test_a_body_that_walks_is_followed_at_once_jitter_is_smoothed():
    import pytest

    from motion_detector.person_frame import MAX_LAG_M, PersonFrame

    frame = PersonFrame(tau_s=1.0)
    torso = [np.array(p, float) for p in ((-0.18, 1.4, 2.0), (0.18, 1.4, 2.0), (0.0, 1.0, 2.0), (0.0, 1.45, 2.0))]
    frame.update(0.0, *torso)
    frame.update(0.033, *[p + np.array([0.01, 0, 0]) for p in torso])          # jitter: smoothed
    assert 0 < frame.origin[0] < 0.005
    step = 0.3                                                       # walked: followed
    for k in range(2, 5):
        frame.update(0.033 * k, *[p + np.array([step * (k - 1), 0, 0]) for p in torso])
    assert frame.origin[0] == pytest.approx(3 * step - MAX_LAG_M)
    hand = frame.origin + np.array([0.2, -0.3, -0.35])
    assert np.allclose(frame.to_person(hand[None])[0], [0.2, -0.3, -0.35], atol=1e-9)
    assert MAX_LAG_M < 0.05


def test_the_pose_on_tf_maps_person_points_where_to_camera_puts_them():
    """What /tf carries for body_<id>_skeleton_frame: rotation @ p + translation equals to_camera(p) in the
    camera's own axes (Kinect: the common ones; Azure Kinect: optical, x and y flipped), a proper rotation."""
    from movement_common.layouts import LAYOUTS

    frame = PersonFrame(tau_s=0.0)
    assert frame.pose_in_camera() is None
    # A person 2 m away, turned 30 degrees, leaning a little.
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    across, up = np.array([0.4 * c, 0.02, 0.4 * s]), np.array([0.0, 0.5, 0.05])
    mid = np.array([0.3, 0.4, 2.0])
    assert frame.update(0.0, mid - across / 2, mid + across / 2, mid - up, mid)
    points = np.array([[0.1, 0.2, -0.3], [0.0, 0.0, 0.0], [-0.25, 0.1, 0.05]])
    for layout in ('kinect_v1', 'azure_kinect'):
        signs = LAYOUTS[layout].axis_signs
        translation, rotation = frame.pose_in_camera(signs)
        assert np.allclose(points @ rotation.T + translation, LAYOUTS[layout].from_common(frame.to_camera(points)))
        assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.isclose(np.linalg.det(rotation), 1.0)
