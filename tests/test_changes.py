"""Change points inside continuous activity (the actions profile): a walk that runs into waving is two actions."""

import sys
from pathlib import Path

import numpy as np

from motion_detector.actions import detect_stream
from motion_detector.changes import Splitter, fill_gaps, split_points
from motion_detector.detection import Event, Segment, keep_revision, profile_config
from movement_common.layouts import KINECT_V2
from movement_synthesis.testing import standing_v2_pose

sys.path.insert(0, str(Path(__file__).parent))
from action_paths import assert_same_per_frame_vectorised_and_in_the_node_s_bodies


def _levels(rate: float, seed: int = 0):
    """4 s at 0.1 then 3 s at 0.6 (m/s), with 0.05 m/s of noise, at ``rate`` Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 7.0, 1 / rate)
    x = np.where(t < 4.0, 0.1, 0.6) + 0.05 * rng.standard_normal(t.size)
    return t, x[:, None]


def test_a_change_of_mean_is_one_split_at_the_change_whatever_the_frame_rate():
    for rate in (8.0, 30.0, 120.0):
        t, x = _levels(rate)
        cuts = split_points(t, x, penalty=0.2, min_len_s=0.5)
        assert len(cuts) == 1 and abs(t[cuts[0]] - 4.0) <= 0.15, (rate, [t[k] for k in cuts])


def test_no_change_no_split_and_pieces_are_never_shorter_than_the_minimum():
    rng = np.random.default_rng(3)
    for rate in (8.0, 30.0, 120.0):
        t = np.arange(0, 20.0, 1 / rate)
        x = 0.4 + 0.1 * rng.standard_normal((t.size, 3))  # one kind of movement throughout
        assert split_points(t, x, penalty=0.2, min_len_s=0.5) == []
    t, x = _levels(30.0)
    assert split_points(t, x, penalty=0.2, min_len_s=3.5) == []  # a split would leave a piece under 3.5 s
    assert split_points(t, x, penalty=0.0, min_len_s=0.5) == []  # penalty 0: splitting is off


def test_untracked_rows_of_the_stream_take_the_last_tracked_value():
    x = np.array([[np.nan, 1.0], [2.0, np.nan], [np.nan, np.nan], [4.0, 5.0]])
    assert np.array_equal(fill_gaps(x), [[2.0, 1.0], [2.0, 1.0], [2.0, 1.0], [4.0, 5.0]])
    assert np.array_equal(fill_gaps(np.full((2, 1), np.nan)), [[0.0], [0.0]])


def _walk_then_wave():
    """A Kinect v2 body: still 5 s, walks 6 s sideways (0.7 m/s, arms swinging), and without a pause raises the
    right hand and waves for 6 s; then lowers it and stands still 5 s. Returns t, positions, confidence, the
    switch time and the recording's active span."""
    rng = np.random.default_rng(2)
    rate = 30.0
    t = 50.0 + np.arange(int(22 * rate)) / rate
    s = t - t[0]
    base = standing_v2_pose()
    pos = np.repeat(base[None], t.size, axis=0)
    walking = (s >= 5) & (s < 11)
    pos[:, :, 0] += (0.7 * np.clip(s - 5, 0, 6))[:, None]  # the whole body moves 4.2 m
    swing = 0.12 * np.sin(2 * np.pi * 0.9 * (s - 5)) * walking
    pos[:, KINECT_V2.index('HandLeft'), 2] += swing
    pos[:, KINECT_V2.index('HandRight'), 2] -= swing
    waving = (s >= 11) & (s < 17)
    up = np.clip(np.minimum(s - 11, 17 - s) / 0.4, 0, 1) * waving
    hr, er = KINECT_V2.index('HandRight'), KINECT_V2.index('ElbowRight')
    pos[:, hr, 1] += 0.75 * up
    pos[:, er, 1] += 0.3 * up
    pos[:, hr, 0] += 0.25 * np.sin(2 * np.pi * 1.0 * (s - 11)) * up
    pos += 0.003 * rng.standard_normal(pos.shape)
    return t, pos, np.full(pos.shape[:2], 2, np.uint8), t[0] + 11.0, (t[0] + 5.0, t[0] + 17.0)


def test_a_walk_running_into_waving_is_two_actions_split_where_the_kind_changes():
    t, pos, conf, switch, (begin, end) = _walk_then_wave()
    spans = detect_stream(KINECT_V2, pos, conf, None, t, profile_config('actions')).spans
    assert len(spans) == 2, spans
    (s0, e0), (s1, e1) = spans
    # The end lags by up to the activity's window (0.6 s): the hand's displacement over the last 0.6 s.
    assert abs(s0 - begin) <= 0.5 and 0 <= e1 - end <= 0.65
    assert e0 == s1 and abs(e0 - switch) <= 0.5
    # Without the split (the detector before it), the two are one movement.
    merged = detect_stream(KINECT_V2, pos, conf, None, t, profile_config('actions', {'split_penalty': 0.0})).spans
    assert len(merged) == 1


def test_split_movements_are_the_same_per_frame_vectorised_and_in_the_node_s_bodies():
    t, pos, conf, _switch, _span = _walk_then_wave()
    pos[300:304] = np.nan  # untracked frames in the wave
    conf[300:304] = 0
    assert_same_per_frame_vectorised_and_in_the_node_s_bodies(t, pos, conf, profile_config('actions'), 2)


def test_a_revision_re_splits_only_the_last_published_piece_so_published_pieces_never_change():
    t = np.arange(0, 12.0, 1 / 30)
    kind = np.where(t < 3.0, 0.1, np.where(t < 8.0, 0.9, 0.2))[:, None] * np.ones((1, 3))

    def stream(lo, hi):
        sel = (t >= lo - 1e-9) & (t <= hi + 1e-9)
        return t[sel], kind[sel]

    def piece(a, b):
        return Event('end', b, segment=Segment(np.array([a, b]), np.zeros((2, 3))), span=(a, b))

    def end(a, b, revision, final):
        return Event('end', b, segment=Segment(np.array([a, b]), np.zeros((2, 3))), revision=revision, final=final)

    sp = Splitter(penalty=0.5, min_len_s=0.5)
    first = sp.split(end(0.0, 6.0, 0, False), stream, piece)  # published when the body paused at 6 s
    assert [(round(e.segment.start, 2), round(e.segment.end, 2), e.revision, e.final) for e in first] == [
        (0.0, 3.0, 0, True), (3.0, 6.0, 0, False)]
    again = sp.split(end(0.0, 11.0, 1, True), stream, piece)  # it went on: the whole movement, revision 1
    assert [(round(e.segment.start, 2), round(e.segment.end, 2), e.revision, e.final) for e in again] == [
        (3.0, 8.0, 1, True), (8.0, 11.0, 0, True)]
    kept: list = []
    for e in first + again:
        keep_revision(kept, e.segment, e.revision)
    assert [(round(s.start, 2), round(s.end, 2)) for s in kept] == [(0.0, 3.0), (3.0, 8.0), (8.0, 11.0)]
    assert sp.split(Event('close', 12.0), stream, piece)[0].kind == 'close'  # other events pass through
