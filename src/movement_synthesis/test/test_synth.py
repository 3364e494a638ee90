"""The synthesiser: deterministic, human-sized letters at the demo's speed, reachable, tags on the writing frames."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from movement_common.bags import INFERRED, NOT_TRACKED, TRACKED
from movement_common.datasets import load_lasa
from movement_common.layouts import KINECT_V1
from movement_synthesis.synth import Person, SynthConfig, synthesize

QUIET = SynthConfig(sway_m=0.0, body_jitter_m=0.0, arm_jitter_m=0.0, hand_jitter_m=0.0, inferred_start_p=0.0,
                    untracked_start_p=0.0, drop_p=0.0)


@pytest.fixture(scope='module')
def demos():
    return load_lasa(demos=[4], shapes=['GShape', 'Sine', 'LShape', 'Multi_Models_1', 'WShape', 'heee'])


def _arrays(rec):
    pos = np.array([f.common() for f in rec.frames])
    conf = np.array([f.confidence for f in rec.frames])
    t = np.array([f.stamp_s for f in rec.frames])
    return pos, conf, t


def test_deterministic_for_a_seed(demos):
    a, b, c = (synthesize(demos, seed=s) for s in (5, 5, 6))
    assert a.tags == b.tags and len(a.frames) == len(b.frames)
    assert all(np.array_equal(x.positions, y.positions) and np.array_equal(x.confidence, y.confidence)
               and x.stamp_ns == y.stamp_ns for x, y in zip(a.frames, b.frames, strict=True))
    assert a.tags != c.tags


def test_30_hz_with_a_few_dropped_frames(demos):
    rec = synthesize(demos * 3, seed=1)
    stamps = np.array([f.stamp_ns for f in rec.frames])
    steps = np.diff(stamps) / (1e9 / 30)
    assert np.allclose(steps, np.round(steps), atol=1e-6) and np.round(steps).min() == 1
    dropped = rec.n_frames_total - len(rec.frames)
    assert 0 < dropped < 0.02 * rec.n_frames_total


def test_tags_cover_exactly_the_writing_frames(demos):
    rec = synthesize(demos, seed=2, config=QUIET)
    pos, _, t = _arrays(rec)
    hand = pos[:, KINECT_V1.index('HandRight')]
    plane_z = hand[np.argmin(hand[:, 2]), 2]
    on_plane = np.abs(hand[:, 2] - plane_z) < 1e-6  # the letter is written in one vertical plane
    in_tag = np.zeros(len(t), dtype=bool)
    for tag in rec.tags:
        in_tag |= (t >= tag.start_s - 1e-6) & (t <= tag.end_s + 1e-6)
    assert np.array_equal(on_plane, in_tag)
    assert [tag.label for tag in rec.tags] == [rec.sources[k].split(':')[1] for k in range(len(rec.tags))]


def test_letter_size_speed_and_reach(demos):
    rec = synthesize(demos, seed=3, config=QUIET)
    pos, _, t = _arrays(rec)
    lay = KINECT_V1
    hand, shoulder = pos[:, lay.index('HandRight')], pos[:, lay.index('ShoulderRight')]
    by_source = {s.source: s for s in demos}
    for tag in rec.tags:
        m = (t >= tag.start_s - 1e-6) & (t <= tag.end_s + 1e-6)
        width, height = np.ptp(hand[m, 0]), np.ptp(hand[m, 1])
        demo = by_source[tag.source]
        demo_w, demo_h = np.ptp(demo.x, axis=0)
        if demo_h > 0.6 * demo_w:  # not a flat shape: human letter height
            assert 0.3 <= height <= 0.6, tag
        assert width <= 0.56
        # The demonstration's own timing: same duration (to one frame).
        assert abs(tag.duration_s - (demo.t[-1] - demo.t[0])) <= 1 / 30 + 1e-6
        # In front of the person (towards the camera) and below the head.
        assert np.all(hand[m, 2] < shoulder[m, 2] - 0.25)
    reach = np.linalg.norm(hand - shoulder, axis=1)
    assert reach.max() <= Person().reach_m + 1e-6
    # Upper arm and forearm keep their lengths (two-link IK).
    elbow, wrist = pos[:, lay.index('ElbowRight')], pos[:, lay.index('WristRight')]
    assert np.allclose(np.linalg.norm(elbow - shoulder, axis=1), Person().upper_arm_m, atol=1e-5)
    assert np.allclose(np.linalg.norm(wrist - elbow, axis=1), Person().forearm_m, atol=1e-5)


def test_rest_and_pauses_between_letters(demos):
    rec = synthesize(demos, seed=4)
    gaps = [b.start_s - a.end_s for a, b in zip(rec.tags, rec.tags[1:], strict=False)]
    assert min(gaps) >= 1.0 + 2 * 0.7 - 0.1 and max(gaps) <= 3.0 + 2 * 1.1 + 0.1
    assert rec.tags[0].start_s - rec.start_ns * 1e-9 > 1.5


def test_sensor_imperfections(demos):
    noisy = synthesize(demos * 4, seed=7)
    quiet = synthesize(demos * 4, seed=7, config=dataclasses.replace(
        SynthConfig(), body_jitter_m=0.0, arm_jitter_m=0.0, hand_jitter_m=0.0))
    p_noisy, conf, _ = _arrays(noisy)
    p_quiet, _, _ = _arrays(quiet)
    lay = KINECT_V1
    tracked = conf[:, lay.index('HandRight')] == TRACKED
    diff = p_noisy - p_quiet
    hand_std = diff[tracked, lay.index('HandRight')].std()
    torso_std = diff[:, lay.index('Spine')].std()
    assert 0.003 < hand_std < 0.03 and torso_std < hand_std / 2  # Kinect-like jitter, larger on the hands
    states = np.bincount(conf[:, lay.index('HandRight')], minlength=3)
    assert states[INFERRED] > 0 and states[NOT_TRACKED] > 0 and states[TRACKED] > 0.95 * len(conf)
    untracked = conf[:, lay.index('HandRight')] == NOT_TRACKED
    assert np.all(p_noisy[untracked, lay.index('HandRight')] == 0.0)
    assert np.all(conf[:, lay.index('Head')] == TRACKED)
    # Body sway: the head moves by centimetres, the feet hardly.
    head = p_quiet[:, lay.index('Head')]
    foot = p_quiet[:, lay.index('FootLeft')]
    assert 0.005 < np.ptp(head[:, 0]) < 0.05 and np.ptp(foot[:, 0]) < 0.002
    # Float32 as the SDKs deliver.
    assert np.array_equal(noisy.frames[0].positions, noisy.frames[0].positions.astype(np.float32))


def test_bad_input():
    from movement_common.trajectory import Sample

    with pytest.raises(ValueError, match='no trajectories'):
        synthesize([])
    still = Sample('dot', np.array([0.0, 1.0]), np.zeros((2, 2)), source='x.csv')
    with pytest.raises(ValueError, match=r'x\.csv: the trajectory does not move'):
        synthesize([still])
