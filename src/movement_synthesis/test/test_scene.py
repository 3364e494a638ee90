"""House scenes: several people and cameras, transient body ids, extrinsics, everyday non-letter movements."""

from __future__ import annotations

import numpy as np
import pytest

from movement_common.datasets import load_lasa
from movement_common.tags import is_letter_label
from movement_synthesis.everyday import KINDS, PRESETS, movement_path
from movement_synthesis.scene import (
    TWO_CAMERAS,
    Actor,
    Camera,
    people_scene,
    synthesize_scene,
    tag_source_fields,
    two_camera_scene,
)
from movement_synthesis.synth import Person, SynthConfig

QUIET = SynthConfig(sway_m=0.0, body_jitter_m=0.0, arm_jitter_m=0.0, hand_jitter_m=0.0, inferred_start_p=0.0,
                    untracked_start_p=0.0, drop_p=0.0)


@pytest.fixture(scope='module')
def letters():
    return load_lasa(demos=[4], shapes=['GShape', 'Sine', 'LShape', 'WShape'])


def test_every_kind_starts_and_ends_at_rest_within_reach_and_differs_by_seed():
    for kind in KINDS:
        a = movement_path(kind, np.random.default_rng(1), PRESETS['tune'], 30.0)
        b = movement_path(kind, np.random.default_rng(1), PRESETS['tune'], 30.0)
        c = movement_path(kind, np.random.default_rng(2), PRESETS['test'], 30.0)
        assert np.array_equal(a, b) and not (a.shape == c.shape and np.allclose(a, c)), kind
        assert np.linalg.norm(a, axis=1).max() <= Person().reach_m, kind      # the arm can do it
        assert np.allclose(a[-1], [0.07, -0.58, -0.10]), kind
        assert np.ptp(a, axis=0).max() > 0.1, kind            # it is a movement
    with pytest.raises(ValueError, match='unknown everyday'):
        movement_path('juggle', np.random.default_rng(0), PRESETS['tune'], 30.0)


def test_scene_is_deterministic_and_seed_dependent(letters):
    a, b, c = (people_scene(letters, seed=s) for s in (3, 3, 4))
    for cam in a.recordings:
        fa, fb = a.recordings[cam].frames, b.recordings[cam].frames
        assert len(fa) == len(fb) and a.recordings[cam].tags == b.recordings[cam].tags
        assert all(x.body_id == y.body_id and x.stamp_ns == y.stamp_ns and np.array_equal(x.positions, y.positions)
                   for x, y in zip(fa, fb, strict=True))
    assert a.recordings[''].tags != c.recordings[''].tags


def test_people_scene_writer_is_not_the_first_body_and_tags_name_bodies(letters):
    sc = people_scene(letters, seed=1)
    bodies = sc.bodies['']
    assert bodies[1][0] == 'bystander' and bodies[2][0] == 'writer' and len(bodies) == 4
    tags = sc.recordings[''].tags
    by_body = {int(tag_source_fields(t.source)['body']) for t in tags if is_letter_label(t.label)}
    assert by_body == {2, 3}                                   # two writers, neither is body 1
    assert any(not is_letter_label(t.label) for t in tags)
    # the two writers write at the same time
    w1 = [t for t in tags if tag_source_fields(t.source)['actor'] == 'writer']
    w2 = [t for t in tags if tag_source_fields(t.source)['actor'] == 'second_writer']
    assert any(min(x.end_s, y.end_s) > max(x.start_s, y.start_s) for x in w1 for y in w2)


def test_walking_out_and_back_in_gets_a_new_body_id(letters):
    cam = Camera('c')
    a = Actor('ann', actions=tuple(letters[:1]), enter_s=0.5, leave_after_s=0.5)
    back = Actor('ann_again', actions=tuple(letters[1:2]), enter_s=30.0)
    sc = synthesize_scene([a, back], [cam], seed=0, config=QUIET)
    ids = sc.bodies['c']
    assert sorted(v[0] for v in ids.values()) == ['ann', 'ann_again'] and len(set(ids)) == 2
    frames = sc.recordings['c'].frames
    first = [f.stamp_ns for f in frames if f.body_id == min(ids)]
    assert first[-1] < min(f.stamp_ns for f in frames if f.body_id == max(ids))


def test_two_cameras_see_the_same_house_points_through_their_extrinsics(letters):
    cams = (Camera('a', 0, 0, 0.9, 0.0), Camera('b', 0.9, -1.6, 1.1, 62.0, pitch_deg=6.0))
    sc = synthesize_scene([Actor('w', 2.0, 0.0, 195.0, tuple(letters[:1]))], cams, seed=0, config=QUIET)
    fa = {f.stamp_ns: f for f in sc.recordings['a'].frames}
    fb = {f.stamp_ns: f for f in sc.recordings['b'].frames}
    common = sorted(set(fa) & set(fb))
    assert len(common) > 100
    for s in common[::50]:
        ha = cams[0].to_house(fa[s].common())
        hb = cams[1].to_house(fb[s].common())
        assert np.abs(ha - hb).max() < 1e-5                       # float32 rounding only
    # each camera its own frame; the quaternion is a unit rotation
    assert {f.frame_id for f in sc.recordings['b'].frames} == {'b_kinect_v1_skeleton_frame'}
    q = np.array(cams[1].extrinsics()['rotation_xyzw'])
    assert abs(np.linalg.norm(q) - 1) < 1e-6


def test_a_body_outside_a_cameras_view_is_seen_by_the_other_one_only(letters):
    cams = (Camera('a', 0, 0, 0.9, 0.0), Camera('away', 0, 0, 0.9, 180.0))
    sc_cams = synthesize_scene([Actor('w', 2.0, 0.0, 180.0, tuple(letters[:1])),
                                Actor('x', -2.0, 0.0, 0.0, ())], cams, seed=0)
    assert [v[0] for v in sc_cams.bodies['a'].values()] == ['w']
    assert [v[0] for v in sc_cams.bodies['away'].values()] == ['x']
    assert sc_cams.recordings['away'].tags == []


def test_two_camera_scene_tags_match_across_cameras(letters):
    sc = two_camera_scene(letters, seed=2)
    ta, tb = (sc.recordings[c.name].tags for c in TWO_CAMERAS)
    assert [t.label for t in ta] == [t.label for t in tb] and len(ta) == len(letters)
    assert all(abs(x.start_s - y.start_s) < 0.02 for x, y in zip(ta, tb, strict=True))  # the cameras' phase


def test_scene_refuses_bad_setups(letters):
    with pytest.raises(ValueError):
        synthesize_scene([], [Camera('a')])
    with pytest.raises(ValueError, match='unique'):
        synthesize_scene([Actor('a')], [Camera('x'), Camera('x')])
    with pytest.raises(ValueError, match='sees nobody'):
        synthesize_scene([Actor('a')], [Camera('back', yaw_deg=180.0)])


@pytest.mark.parametrize('seed', [3, 4])
def test_shared_view_scene_two_writers_apart_every_letter_on_every_camera(letters, seed):
    from movement_synthesis.scene import shared_view_scene

    sc = shared_view_scene(letters, seed=seed)
    names = [c.name for c in sc.cameras]
    assert names == ['cam_front', 'cam_right', 'cam_left']
    assert all(sc.house.shares_view(a, b) for a in names for b in names if a != b)
    a, b = sc.actors
    assert np.hypot(a.x_m - b.x_m, a.y_m - b.y_m) > 2 * sc.house.merge_distance_m   # two people, never one
    for cam in names:                                   # each camera sees both writers write every letter
        tags = sc.recordings[cam].tags
        assert sorted(t.label for t in tags) == sorted(s.label for s in letters)
        assert {tag_source_fields(t.source)['actor'] for t in tags} == {'writer_a', 'writer_b'}
    yaws = [c.yaw_deg for c in sc.cameras]
    assert yaws != [c.yaw_deg for c in shared_view_scene(letters, seed=seed + 10).cameras]   # seeded angles
