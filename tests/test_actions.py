"""Detection profiles and the actions profile: letters unchanged, every action of real people found, importers."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from motion_detector.actions import (
    ActionSegmenter,
    ActivitySignal,
    activity_many,
    detect_stream,
    person_activity,
    person_points,
)
from motion_detector.bodies import BodyTracks
from motion_detector.detection import PROFILES, DetectorConfig, profile_config, profile_settings
from motion_detector.kinds import arm_raise
from motion_detector.skeleton_input import read_frame
from movement_common.bags import SkeletonBagReader
from movement_common.layouts import KINECT_V1, KINECT_V2
from movement_common.tags import read_tags
from movement_synthesis.testing import standing_v2_pose
from movrec.cli import main
from movrec.real_formats import (
    MSR_JOINTS,
    read_joint_map,
    read_mocap_csv,
    read_msr_action3d,
    read_utkinect,
    read_utkinect_labels,
)
from movrec.tagging import autotagger as autotag

ROOT = Path(__file__).resolve().parents[1]
REAL = Path('/work/shared/real-recordings')
needs_real = pytest.mark.skipif(not (REAL / 'BerkeleyMHAD.config.json').is_file(),
                                reason=f'the real recordings are not on this machine ({REAL})')


def _arrays(frames):
    t = np.array([f.stamp_s for f in frames])
    pos = np.stack([f.common() for f in frames])
    conf = np.stack([f.confidence for f in frames])
    return t, pos, conf


# --- profiles ----------------------------------------------------------------------------------------------

def test_the_letters_profile_is_the_detector_as_it_was_and_actions_differs():
    assert profile_settings('letters') == vars(DetectorConfig())
    actions = profile_config('actions')
    assert actions.signal == 'body' and actions.pen_depth_m == 0 and not actions.plane_only
    assert set(PROFILES) == {'letters', 'actions'}


@pytest.mark.parametrize('name, over, why', [
    ('writing', {}, 'unknown detection profile'),
    ('actions', {'treshold': 0.1}, 'unknown detector parameter'),
    ('actions', {'threshold': 'high'}, 'is not a float'),
    ('actions', {'auto_threshold': 1}, 'is not a bool'),
    ('actions', {'signal': 'feet'}, 'signal must be one of'),
    ('letters', {'min_duration_s': 20.0}, 'must not exceed'),
])
def test_bad_profiles_and_parameters_are_refused_with_the_reason(name, over, why):
    with pytest.raises(ValueError, match=why):
        profile_settings(name, over)


# --- the activity and the segmenter ------------------------------------------------------------------------

def test_activity_is_the_largest_joint_displacement_per_second_and_jitter_cancels():
    rng = np.random.default_rng(0)
    t = np.arange(300) / 30.0
    pts = 0.004 * rng.standard_normal((300, 3, 3))  # 4 mm jitter on three joints
    pts[150:180, 1, 0] += np.linspace(0, 0.5, 30)   # one joint moves 0.5 m in 1 s
    pts[180:, 1, 0] += 0.5
    a = activity_many(t, pts, 0.3, 0.6)
    per_frame_speed = np.linalg.norm(np.diff(pts, axis=0), axis=2).max(axis=1) * 30
    assert np.median(per_frame_speed[20:140]) > 0.2  # what a frame-to-frame speed would see of the jitter
    assert np.all(a[20:140] < 0.1) and np.all(a[165:180] > 0.4)
    sig = ActivitySignal(0.3, 0.6)
    online = np.array([sig.push(float(ti), p) for ti, p in zip(t, pts, strict=True)])
    assert np.array_equal(online, a)


@pytest.mark.parametrize('block', [7, 64, 10_000])
def test_the_activity_a_block_at_a_time_is_that_of_the_whole_recording(block):
    # person_activity never holds the recording's (N, K, 3) person points; a block's activity looks back into the
    # frames before it. Blocks shorter than the look-back (7 frames), a gap longer than a block, untracked torsos
    # and joints, a body that walks: the same activity and hand as activity_many over the whole person_points.
    rng = np.random.default_rng(3)
    n = 900
    t = np.cumsum(np.where(rng.random(n) < 0.02, 0.9, 1 / 30))  # now and then a gap longer than max_gap_s
    torso = standing_v2_pose()[[KINECT_V2.index(j) for j in ('ShoulderLeft', 'ShoulderRight', 'SpineBase',
                                                               'SpineShoulder')]]
    torso = torso + 0.01 * rng.standard_normal((n, 4, 3))
    torso[300:500, :, 0] += np.linspace(0.0, 2.0, 200)[:, None]  # walks 2 m
    torso_ok = rng.random(n) > 0.05
    points = 0.3 * rng.standard_normal((n, 6, 3)).cumsum(axis=0) / 30
    points[rng.random((n, 6)) < 0.05] = np.nan
    hand = points[:, 0] + 0.1
    whole = person_points(t, np.concatenate([points, hand[:, None]], axis=1), torso, torso_ok, 1.0, block)
    want = activity_many(t, whole[:, :-1], 0.6, 0.6)
    got, hand_p, raised = person_activity(t, points, hand, torso, torso_ok, 1.0, 0.6, 0.6, block)
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(raised, arm_raise(whole[:, :-1]), equal_nan=True)
    assert np.array_equal(hand_p, whole[:, -1], equal_nan=True)
    ref = person_points(t, points, torso, torso_ok, 1.0, block=n)  # one block: equal to rounding
    assert np.nanmax(np.abs(whole[:, :-1] - ref)) < 1e-12


def _synth_actions():
    """A Kinect v2 body standing still with three arm movements (left, right, both) and a still torso."""
    rng = np.random.default_rng(1)
    n = 30 * 40
    t = 100.0 + np.arange(n) / 30.0
    base = standing_v2_pose()
    pos = base + 0.003 * rng.standard_normal((n, KINECT_V2.n_joints, 3))
    truth = []
    for start, joints in ((8.0, ['HandLeft']), (18.0, ['HandRight']), (28.0, ['HandLeft', 'HandRight'])):
        k0, k1 = int(start * 30), int((start + 1.5) * 30)
        lift = 0.5 * (1 - np.cos(np.linspace(0, 2 * np.pi, k1 - k0)))  # up to the mouth and back
        for j in joints:
            pos[k0:k1, KINECT_V2.index(j), 1] += 0.45 * lift
        truth.append((t[k0], t[k1 - 1]))
    return t, pos, np.full((n, KINECT_V2.n_joints), 2, np.uint8), truth


def test_actions_of_either_hand_are_found_with_their_boundaries_where_letters_finds_none():
    t, pos, conf, truth = _synth_actions()
    got = detect_stream(KINECT_V2, pos, conf, None, t, profile_config('actions')).spans
    assert len(got) == len(truth)
    for (s, e), (ts, te) in zip(got, truth, strict=True):
        assert abs(s - ts) <= 0.5 and abs(e - te) <= 0.5
    assert len(detect_stream(KINECT_V2, pos, conf, None, t, profile_config('letters')).spans) < len(truth)


def test_the_vectorised_actions_detection_equals_the_per_frame_one_and_the_node_s_bodies():
    t, pos, conf, _truth = _synth_actions()
    pos[400:405] = np.nan  # untracked frames
    conf[400:405] = 0
    cfg = profile_config('actions')
    fast = detect_stream(KINECT_V2, pos, conf, None, t, cfg)
    slow = detect_stream(KINECT_V2, pos, conf, None, t, cfg, per_frame=True)
    assert np.allclose(fast.spans, slow.spans, atol=1e-9) and len(fast.spans) == 3
    for a, b in zip(fast.segments, slow.segments, strict=True):
        assert np.allclose(a.x, b.x, atol=1e-9)
    # The node's per-body state (motion_detector.bodies) with the same frames.
    tracks = BodyTracks(lambda: ActionSegmenter(cfg), 1.0, 10.0, 4)
    ends = []
    for k in range(t.size):
        state, _ = tracks.get('cam', 1, 0.0)
        frame = read_frame(np.nan_to_num(pos[k]), conf[k], list(KINECT_V2.joints), KINECT_V2.name)
        ends += [(e.segment.start, e.segment.end) for e in state.step(float(t[k]), frame) if e.kind == 'end']
    ends += [(e.segment.start, e.segment.end) for e in state.segmenter.finish() if e.kind == 'end']
    assert np.allclose(ends, fast.spans, atol=1e-6)
    assert state.frame.frozen is False


def test_a_movement_in_progress_when_the_stream_begins_starts_at_its_first_frame():
    """A clip cut in the action (MSR Action3D's) or a body coming into view moving: its activity is measured only
    from ``window_s`` on, yet the movement starts at the first frame, offline and in the node alike; a movement
    that begins later in the stream keeps its own start."""
    t, pos, conf, truth = _synth_actions()
    cut = int(8.5 * 30)  # the stream begins 0.5 s into the first action (the left hand's, 8.0-9.5 s)
    t, pos, conf = t[cut:], pos[cut:], conf[cut:]
    cfg = profile_config('actions')
    fast = detect_stream(KINECT_V2, pos, conf, None, t, cfg)
    slow = detect_stream(KINECT_V2, pos, conf, None, t, cfg, per_frame=True)
    assert len(fast.spans) == 3 and fast.spans[0][0] == t[0]
    assert np.allclose(fast.spans, slow.spans, atol=1e-9)
    assert abs(fast.spans[1][0] - truth[1][0]) <= 0.5  # the next action is not moved
    tracks = BodyTracks(lambda: ActionSegmenter(cfg), 1.0, 10.0, 4)  # the node's per-body state
    ends = []
    for k in range(t.size):
        state, _ = tracks.get('cam', 1, 0.0)
        frame = read_frame(pos[k], conf[k], list(KINECT_V2.joints), KINECT_V2.name)
        ends += [(e.segment.start, e.segment.end) for e in state.step(float(t[k]), frame) if e.kind == 'end']
    ends += [(e.segment.start, e.segment.end) for e in state.segmenter.finish() if e.kind == 'end']
    assert np.allclose(ends, fast.spans, atol=1e-6)


def test_the_actions_profile_still_tags_every_letter_of_a_bundled_bag():
    from movrec.matching import match_tags

    with SkeletonBagReader(ROOT / 'bags' / 'lasa_short') as reader:
        frames = list(reader.frames())
    truth = read_tags(ROOT / 'bags' / 'lasa_short' / 'tags.xml')
    t, pos, conf = _arrays(frames)
    spans = detect_stream(frames[0].layout, pos, conf, None, t, profile_config('actions')).spans
    for tg in truth:
        assert any(min(e, tg.end_s) - max(s, tg.start_s) > 0 for s, e in spans), tg
    letters = detect_stream(frames[0].layout, pos, conf, None, t, profile_config('letters')).spans
    matched = match_tags(letters, truth)
    f1 = 2 * len(matched) / (len(letters) + len(truth))
    assert f1 >= 0.95


# --- importers on small inputs -----------------------------------------------------------------------------

def _utk_line(frame, dx=0.0):
    xyz = np.tile([0.1, 0.2, 2.0], (20, 1))
    xyz[:, 0] += np.arange(20) * 0.01 + dx
    return ' '.join([str(frame)] + [f'{v:.6f}' for v in xyz.ravel()]) + ' \n'


def test_utkinect_files_become_kinect_v1_frames_at_30_hz_with_their_actions(tmp_path):
    (tmp_path / 'joints_s01_e01.txt').write_text(
        _utk_line(30) + _utk_line(30, 0.5) + _utk_line(34) + _utk_line(40) + _utk_line(90))
    (tmp_path / 'actionLabel.txt').write_text('s01_e01\nwalk: 30 40\ncarry:  NaN NaN\nthrow: 60 90 \ns02_e01\n')
    labels = read_utkinect_labels(tmp_path / 'actionLabel.txt')
    assert labels == {'s01_e01': [('walk', 30, 40), ('throw', 60, 90)], 's02_e01': []}
    rec = read_utkinect(tmp_path / 'joints_s01_e01.txt', labels)
    assert rec.frames[0].layout is KINECT_V1 and [f.stamp_ns for f in rec.frames] == [
        1_000_000_000, 1_133_333_333, 1_333_333_333, 3_000_000_000]
    assert rec.frames[0].positions[0, 0] == pytest.approx(0.1)  # the first skeleton of frame 30, not the second
    assert [(tg.label, tg.start_s, tg.end_s) for tg in rec.tags] == [('walk', 1.0, 40 / 30), ('throw', 2.0, 3.0)]
    assert 'skipped' in rec.notes[0]


@pytest.mark.parametrize('text, why', [
    ('30 1 2 3\n', r'joints_s01_e01.txt:1: 4 values; expected 61'),
    (_utk_line(30) + _utk_line(20), r':2: frame number 20 after 30'),
    (_utk_line(30).replace('0.100000', 'x', 1), r":1: 'x' is not a number"),
    ('', 'no skeleton lines'),
])
def test_bad_utkinect_files_say_which_line(tmp_path, text, why):
    from movement_common.bags import BagError

    (tmp_path / 'joints_s01_e01.txt').write_text(text)
    with pytest.raises(BagError, match=why):
        read_utkinect(tmp_path / 'joints_s01_e01.txt')


def _mocap(tmp_path, rows=40):
    cfg = {'Joints': {n: {'x-column': 1 + 3 * k, 'y-column': 2 + 3 * k, 'z-column': 3 + 3 * k}
                      for k, n in enumerate(['LeftShoulder', 'RightShoulder', 'BaseSpine', 'TopSpine', 'RightHand',
                                             'Head'])}}
    (tmp_path / 'map.json').write_text(json.dumps(cfg))
    pts = np.array([[-20, 140, 0], [20, 140, 0], [0, 90, 0], [0, 140, 0], [25, 90, 0], [0, 160, 0]], float)
    lines = ['time,' + ','.join(f'j{k}.{a}' for k in range(6) for a in 'xyz')]
    for i in range(rows):
        lines.append(f'{i / 120:.5f},' + ','.join(f'{v:.3f}' for v in pts.ravel()))
    (tmp_path / 'jump_pos.csv').write_text('\n'.join(lines) + '\n')
    return tmp_path / 'jump_pos.csv', tmp_path / 'map.json'


def test_a_mocap_csv_becomes_kinect_v2_frames_in_metres_at_the_asked_rate(tmp_path):
    csv_path, map_path = _mocap(tmp_path)
    rec = read_mocap_csv(csv_path, read_joint_map(map_path), 'cm', rate_hz=30.0)
    assert rec.name == 'jump' and len(rec.frames) == 10 and rec.frames[0].layout is KINECT_V2
    f = rec.frames[0]
    assert f.positions[KINECT_V2.index('ShoulderRight')].tolist() == pytest.approx([0.2, 1.4, 0.0])
    assert f.confidence[KINECT_V2.index('HandRight')] == 2 and f.confidence[KINECT_V2.index('ThumbLeft')] == 0
    assert [(tg.label, tg.start_s) for tg in rec.tags] == [('jump', 0.0)] and not rec.notes
    assert read_mocap_csv(csv_path, read_joint_map(map_path), 'in').notes  # shoulders 1 m apart: the unit?


def test_import_commands_write_one_failed_line_per_bad_file_and_go_on(tmp_path, capsys):
    csv_path, map_path = _mocap(tmp_path)
    bad = tmp_path / 'bad_pos.csv'
    bad.write_text('time,a.x\n0.0,1\n')
    code = main(['import-mocap-csv', str(bad), str(csv_path), str(tmp_path / 'missing.csv'), '--config',
                 str(map_path), '--out', str(tmp_path / 'bags'), '--annotations', 'truth'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len([e for e in err if e.startswith('failed: ')]) == 2
    jump = tmp_path / 'bags' / 'jump'
    assert (jump / 'truth.xml').is_file() and not (jump / 'tags.xml').exists()
    utk = tmp_path / 'utk'
    utk.mkdir()
    (utk / 'joints_s01_e01.txt').write_text(''.join(_utk_line(30 + 4 * k, 0.01 * k) for k in range(30)))
    (utk / 'joints_s01_e02.txt').write_text('garbage\n')
    (utk / 'actionLabel.txt').write_text('s01_e01\nwave: 40 100\n')
    code = main(['import-utkinect', str(utk), '--out', str(tmp_path / 'ub')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and 'joints_s01_e02.txt:1' in err[0]
    assert [tg.label for tg in read_tags(tmp_path / 'ub' / 's01_e01' / 'tags.xml')] == ['wave']


def _msr_clip(frames: int) -> str:
    """An MSR Action3D skeleton3D text: 20 lines ``x y z c`` a frame, joint k at x = 0.01 k, the right hand
    (MSR's 13th joint) moving 2 cm a frame."""
    lines = []
    for f in range(frames):
        for k in range(20):
            x = 0.01 * k + (0.02 * f if k == 12 else 0.0)
            lines.append(f'{x:.6f} {0.1 * k:.6f} 2.500000 {k % 2}.000000')
    return '\n'.join(lines) + '\n'


def test_msr_action3d_clips_become_kinect_v1_frames_at_15_hz_one_action_each(tmp_path):
    clip = tmp_path / 'a05_s02_e01_skeleton3D.txt'
    clip.write_text(_msr_clip(16))
    rec = read_msr_action3d(clip)
    assert rec.name == 'a05_s02_e01' and len(rec.frames) == 16 and rec.frames[0].layout is KINECT_V1
    assert [f.stamp_ns for f in rec.frames[:3]] == [0, 66_666_667, 133_333_333]
    f = rec.frames[1]
    for k, joint in enumerate(MSR_JOINTS):  # MSR's joint order, as the Kinect v1 joints
        assert f.positions[KINECT_V1.index(joint)].tolist() == pytest.approx(
            [0.01 * k + (0.02 if joint == 'HandRight' else 0.0), 0.1 * k, 2.5])
    assert np.all(f.confidence == 2)  # the 4th column is no tracking state
    assert [(tg.label, tg.start_s, tg.end_s) for tg in rec.tags] == [('forward_punch', 0.0, 1.0)]


@pytest.mark.parametrize('text, why', [
    ('1 2 3\n', r'a01_s01_e01_skeleton3D.txt:1: 3 values; expected 4'),
    (_msr_clip(2).replace('0.100000', 'nan?', 1), r":2: 'nan\?' is not a number"),
    ('\n'.join(['0 0 0 0'] * 40) + '\n', 'every coordinate is 0'),
    ('\n'.join(['1 2 3 0'] * 30) + '\n', '30 joint lines, not a whole number'),
    ('', 'no joint lines'),
])
def test_bad_msr_action3d_files_say_why(tmp_path, text, why):
    from movement_common.bags import BagError

    (tmp_path / 'a01_s01_e01_skeleton3D.txt').write_text(text)
    with pytest.raises(BagError, match=why):
        read_msr_action3d(tmp_path / 'a01_s01_e01_skeleton3D.txt')


def test_import_msr_action3d_writes_a_bag_per_clip_and_one_failed_line_per_bad_one(tmp_path, capsys):
    src = tmp_path / 'msr'
    src.mkdir()
    (src / 'a01_s01_e01_skeleton3D.txt').write_text(_msr_clip(30))
    (src / 'a02_s01_e01_skeleton3D.txt').write_text('garbage\n')
    code = main(['import-msr-action3d', str(src), '--out', str(tmp_path / 'bags'), '--annotations', 'truth'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and 'a02_s01_e01_skeleton3D.txt:1' in err[0]
    bag = tmp_path / 'bags' / 'a01_s01_e01'
    assert [tg.label for tg in read_tags(bag / 'truth.xml')] == ['high_arm_wave'] and not (bag / 'tags.xml').exists()


# --- autotag with profiles ---------------------------------------------------------------------------------

def test_autotag_stores_the_profile_and_the_params_file_and_reports_them(tmp_path, capsys):
    bag = tmp_path / 'lasa_short'
    shutil.copytree(ROOT / 'bags' / 'lasa_short', bag)
    (bag / 'tags.xml').unlink()
    (bag / 'tags.csv').unlink()
    params = tmp_path / 'p.yaml'
    params.write_text('motion_detector:\n  ros__parameters:\n    merge_gap_s: 0.2\n    layout: auto\n')
    assert main(['autotag', str(bag), '--jobs', '1', '--quiet', '--out', str(tmp_path), '--params', str(params)]) == 0
    side = autotag.read_sidecar(bag)['settings']
    assert side['profile'] == 'actions' and side['detector']['merge_gap_s'] == 0.2
    assert side['detector']['signal'] == 'body'
    report = (tmp_path / 'autotag_report.md').read_text()
    assert 'profile **actions**' in report and 'merge_gap_s = 0.2' in report
    assert 'profile actions: merge_gap_s=0.2' in capsys.readouterr().out
    # The tag editor opens it with autotag's profile and stored result.
    from movrec.tagging.editor.session import EditorSession

    assert EditorSession(bag).profile == 'actions'
    params.write_text('merge_gap: 0.2\n')
    assert main(['autotag', str(bag), '--jobs', '1', '--quiet', '--params', str(params)]) == 2
    assert 'unknown detector parameter(s) merge_gap' in capsys.readouterr().err


# --- real people -------------------------------------------------------------------------------------------

@needs_real
def test_every_real_recording_s_action_gets_a_tag_of_its_own(tmp_path):
    """Berkeley MHAD (optical), SFU and CMU (Vicon) people: one action per file, each one tag with actions."""
    out = tmp_path / 'real'
    for pattern, cfg, unit in (('skl_s01_a01_r0*_pos.csv.gz', 'BerkeleyMHAD', 'cm'),
                               ('0005_*_pos.csv.gz', 'SFU-Mocap', 'in'), ('01_01_pos.csv.gz', 'CMU-Mocap', 'cm')):
        files = sorted(str(p) for p in REAL.glob(pattern))
        assert main(['import-mocap-csv', *files, '--config', str(REAL / f'{cfg}.config.json'), '--unit', unit,
                     '--out', str(out / cfg), '--annotations', 'truth']) == 0
    from movrec.lab.real_eval import evaluate

    for profile, expect in (('actions', True), ('letters', False)):
        assert main(['autotag', str(out), '--jobs', '1', '--quiet', '--force', '--profile', profile]) == 0
        sets = evaluate([str(out)])['sets']
        own = sum(s['own'] for s in sets.values())
        n = sum(s['actions'] for s in sets.values())
        assert n == 8
        assert (own == n) is expect, (profile, sets)
