"""Skeleton layouts: SDK joint orders, right hand, axis conventions; a letter reads the same from every layout."""

from __future__ import annotations

import numpy as np
import pytest

from movement_common.layouts import AZURE_KINECT, KINECT_V1, KINECT_V2, LAYOUTS, get_layout, layout_for_joint_count
from movement_common.trajectory import Sample
from movement_synthesis.synth import CANON, CANON_OF, SynthConfig, synthesize


def test_joint_counts_and_sdk_order():
    assert (KINECT_V1.n_joints, KINECT_V2.n_joints, AZURE_KINECT.n_joints) == (20, 25, 32)
    # NUI_SKELETON_POSITION_HAND_RIGHT = 11, JointType_HandRight = 11, K4ABT_JOINT_HAND_RIGHT = 15
    assert KINECT_V1.index('HandRight') == 11 and KINECT_V1.index('FootRight') == 19
    assert KINECT_V2.index('HandRight') == 11 and KINECT_V2.index('SpineShoulder') == 20
    assert KINECT_V2.index('ThumbRight') == 24
    assert AZURE_KINECT.index('HAND_RIGHT') == 15 and AZURE_KINECT.index('HEAD') == 26
    assert AZURE_KINECT.index('EAR_RIGHT') == 31
    for lay in LAYOUTS.values():
        assert len(set(lay.joints)) == lay.n_joints
        for joint in (lay.right_hand, lay.left_shoulder, lay.right_shoulder, lay.spine_base, lay.spine_top):
            lay.index(joint)
        assert layout_for_joint_count(lay.n_joints) is lay
        assert get_layout(lay.name) is lay
    assert layout_for_joint_count(21) is None
    with pytest.raises(KeyError, match='unknown skeleton layout'):
        get_layout('kinect_v3')


def test_axis_conventions():
    p = np.array([[0.1, 0.2, 2.0]])
    assert np.allclose(KINECT_V1.to_common(p), p) and np.allclose(KINECT_V2.to_common(p), p)
    # Azure depth camera: x right and y down as the camera looks -> flip both into Kinect skeleton space.
    assert np.allclose(AZURE_KINECT.to_common(p), [[-0.1, -0.2, 2.0]])
    for lay in LAYOUTS.values():
        assert np.allclose(lay.from_common(lay.to_common(p)), p)
        # Both conventions are right-handed: the determinant of the axis flip is +1.
        assert np.prod(lay.axis_signs) == 1.0


def test_every_layout_joint_has_a_simulated_joint():
    for lay in LAYOUTS.values():
        mapping = CANON_OF[lay.name]
        assert set(mapping) == set(lay.joints)
        assert set(mapping.values()) <= set(CANON)


def _letter_l() -> Sample:
    """An "L" as the writer sees it: down the left side, then right along the bottom (x right, y up)."""
    t = np.linspace(0.0, 2.0, 61)
    s = t / 2.0
    x = np.where(s < 0.5, 0.0, (s - 0.5) * 2 * 30.0)
    y = np.where(s < 0.5, 50.0 - s * 2 * 50.0, 0.0)
    return Sample('L', t, np.column_stack([x, y]), source='test:L')


QUIET = SynthConfig(sway_m=0.0, body_jitter_m=0.0, arm_jitter_m=0.0, hand_jitter_m=0.0, inferred_start_p=0.0,
                    untracked_start_p=0.0, drop_p=0.0, centre_jitter_m=0.0)


@pytest.mark.parametrize('layout', list(LAYOUTS.values()), ids=list(LAYOUTS))
def test_a_letter_comes_out_the_same_way_round_from_every_layout(layout):
    sample = _letter_l()
    reference = synthesize([sample], layout=KINECT_V1, seed=3, config=QUIET)
    rec = synthesize([sample], layout=layout, seed=3, config=QUIET)
    tag = rec.tags[0]
    hand = np.array([f.right_hand()[0] for f in rec.frames if tag.contains(f.stamp_s)])
    ref = np.array([f.right_hand()[0] for f in reference.frames if tag.contains(f.stamp_s)])
    assert np.allclose(hand, ref, atol=1e-6)  # float32 rounding only
    # Not mirrored, not upside down: the common x follows the letter's x, y its y (one frame per sample here).
    assert len(hand) == len(sample.x)
    for k in range(2):
        assert np.corrcoef(hand[:, k], sample.x[:, k])[0, 1] > 0.99
    # The camera-frame data are in the layout's own convention, stated literally here (not via axis_signs):
    # Kinect v1/v2 x points to the sensor's left (the person's right), y up; Azure x to the camera's right, y down.
    frame = rec.frames[0]
    right, left = frame.joint(layout.right_shoulder, common=False), frame.joint(layout.left_shoulder, common=False)
    head = frame.joint('Head' if 'Head' in layout.joints else 'HEAD', common=False)
    base = frame.joint(layout.spine_base, common=False)
    if layout is AZURE_KINECT:
        assert right[0] < left[0] and head[1] < base[1] - 0.5
    else:
        assert right[0] > left[0] and head[1] > base[1] + 0.5
    assert 1.8 < base[2] < 2.2  # about 2 m in front of the camera


def test_every_layout_has_a_connected_skeleton_of_bones():
    from movement_common.layouts import LAYOUTS

    for layout in LAYOUTS.values():
        bones = layout.bones()
        reached, frontier = set(), {layout.index(layout.spine_base)}
        while frontier:  # walk the bones from the spine base
            reached |= frontier
            frontier = {b for a, b in bones if a in reached} | {a for a, b in bones if b in reached}
            frontier -= reached
        assert len(bones) == len(reached) - 1  # a tree: connected, no joint drawn twice
        for joint in (layout.right_hand, layout.left_shoulder, layout.right_shoulder, layout.spine_top):
            assert layout.index(joint) in reached


def test_skeleton_space_to_rep103_axes():
    from movement_common.layouts import AZURE_KINECT, body_frame_id, camera_frame_id, skeleton_to_rep103

    # Camera: skeleton-space z (towards the person) is REP-103 forward, x (the sensor's left) is left, y is up.
    cam = skeleton_to_rep103(np.array([[0.0, 0.0, 2.0], [0.3, 0.0, 0.0], [0.0, 0.5, 0.0]]))
    np.testing.assert_allclose(cam, [[2.0, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.5]])
    # Person frame: out of the back (+z) is backwards, the person's right (+x) is -left, up is up.
    body = skeleton_to_rep103(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), person=True)
    np.testing.assert_allclose(body, [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
    for r in (skeleton_to_rep103(np.eye(3)), skeleton_to_rep103(np.eye(3), person=True)):
        assert np.isclose(np.linalg.det(r), 1.0)  # proper rotations: right-handed frames both
    assert not any(lay.frame_id.endswith('_link') for lay in (KINECT_V1, KINECT_V2))
    assert camera_frame_id('kitchen', KINECT_V2) == 'kitchen_skeleton_frame'
    assert camera_frame_id('', AZURE_KINECT) == 'depth_camera_link'
    assert body_frame_id('2_1', 'kitchen') == 'kitchen_body_2_1_skeleton_frame'
