"""The vectorised whole-recording detection gives the node's segments: bundled bags and the segmenter's corners."""

from pathlib import Path

import numpy as np
import pytest

from motion_detector.batch import detect_per_frame, detect_recording
from motion_detector.detection import IDLE, DetectorConfig, MotionSegmenter
from motion_detector.person_frame import (
    MAX_LAG_M,
    PersonFrame,
    smooth_exponentially,
    smooth_origin_bounded,
    to_person_many,
)
from motion_detector.skeleton_input import hand_and_torso
from movement_common.bags import read_body_streams

BAGS = Path(__file__).resolve().parents[3] / 'bags'


def _spans(det):
    return [(s.start, s.end) for s in det.segments], [(d.span, d.reason) for d in det.drops]


@pytest.mark.parametrize('bag', ['lasa_short', pytest.param('lasa_train', marks=pytest.mark.slow),
                                 pytest.param('lasa_demo', marks=pytest.mark.slow)])
def test_vectorised_detection_equals_the_node_loop_on_the_bundled_bags(bag):
    (stream,) = read_body_streams(BAGS / bag)
    hand, torso, ok = hand_and_torso(stream.layout, stream.common(), stream.confidence)
    t = stream.t_ns * 1e-9
    slow = detect_per_frame(t, hand, torso, ok)
    fast = detect_recording(t, hand, torso, ok)
    assert len(slow.segments) >= 10
    assert _spans(fast) == _spans(slow)
    for a, b in zip(fast.segments, slow.segments, strict=True):
        assert np.array_equal(a.t, b.t) and a.n_bridged == b.n_bridged
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.hand_person, slow.hand_person, rtol=0, atol=1e-9)


def _hand(moves, total, seed=0, noise=0.003, fps=30.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0, total, 1 / fps) + 1.372e9
    x = np.zeros((t.size, 3))
    x[:, 2] = -0.4
    for a, b in moves:
        inside = (t - t[0] >= a) & (t - t[0] <= b)
        s = 0.5 - 0.5 * np.cos(np.pi * (t[inside] - t[0] - a) / (b - a))
        x[inside, 0] = 0.15 * np.sin(2 * np.pi * s)
        x[inside, 1] = 0.15 * (1 - np.cos(2 * np.pi * s))
    return t, x + rng.normal(0, noise, x.shape)


def _both(t, x, cfg, block):
    """Events of push() alone and of advance_idle() + push(), as the batch path drives the segmenter."""
    ref, seg = MotionSegmenter(cfg), MotionSegmenter(cfg)
    want, got = [], []
    for ti, xi in zip(t, x, strict=True):
        want += ref.push(float(ti), None if np.isnan(xi[0]) else xi)
    want += ref.finish()
    k = 0
    while k < t.size:
        if seg.state == IDLE:
            k += seg.advance_idle(t[k:k + block], x[k:k + block])
            if k >= t.size:
                break
        got += seg.push(float(t[k]), None if np.isnan(x[k, 0]) else x[k])
        k += 1
    got += seg.finish()
    key = [(e.kind, e.t, e.span, e.reason, None if e.segment is None else (e.segment.start, e.segment.end))
           for e in want]
    return key, [(e.kind, e.t, e.span, e.reason, None if e.segment is None else (e.segment.start, e.segment.end))
                 for e in got]


CASES = {
    'default': DetectorConfig(),
    'fixed threshold': DetectorConfig(auto_threshold=False),
    'no pen': DetectorConfig(pen_depth_m=0.0),
    'cut and refractory': DetectorConfig(max_duration_s=1.0, min_duration_s=0.2),
    'depth ratio, pad, lag': DetectorConfig(max_depth_ratio=0.5, pad_s=0.2, lag_fraction=0.5),
    'no refinement, short noise window': DetectorConfig(refine_s=0.0, noise_window_s=3.0),
}


@pytest.mark.parametrize('name', list(CASES))
@pytest.mark.parametrize('block', [7, 64, 5000])
def test_advance_idle_then_push_gives_the_events_of_push_alone(name, block):
    t, x = _hand([(3.0, 4.5), (6.0, 9.5), (12.0, 12.3), (15.0, 17.0), (25.0, 26.5)], 30.0, seed=block)
    x[200:204] = np.nan           # untracked, bridged
    x[480:520] = np.nan           # untracked too long, inside a movement
    x[700:703] = np.nan           # untracked while idle
    x[760:, 2] += 0.35            # pen up at the end: nothing more
    want, got = _both(t, x, CASES[name], block)
    assert any(k == 'end' for k, *_ in want)
    assert got == want


def test_dropped_frames_and_a_long_gap_keep_the_same_events():
    t, x = _hand([(2.0, 3.5), (9.0, 11.0)], 14.0, seed=3)
    keep = np.random.default_rng(1).random(t.size) > 0.05
    keep[100:130] = False  # 1 s without frames while idle: the velocity window starts afresh
    want, got = _both(t[keep], x[keep], DetectorConfig(), 50)
    assert got == want and any(k == "end" for k, *_ in want)


def test_exponential_smoothing_equals_the_loop_with_restarts():
    rng = np.random.default_rng(0)
    a = rng.uniform(0.01, 0.2, 500)
    a[[0, 130, 131, 400]] = 1.0
    x = rng.normal(size=(500, 3))
    y0 = np.array([1.0, 2.0, 3.0])
    want, prev = np.empty_like(x), y0
    for k in range(500):
        prev = x[k] if a[k] >= 1.0 else (1 - a[k]) * prev + a[k] * x[k]
        want[k] = prev
    np.testing.assert_allclose(smooth_exponentially(a, x, y0), want, rtol=1e-12, atol=1e-12)


def test_update_many_is_update_per_frame():
    rng = np.random.default_rng(2)
    n = 300
    t = 100.0 + np.cumsum(rng.uniform(0.02, 0.05, n))
    base = np.array([[-0.18, 0.5, 2.0], [0.18, 0.5, 2.0], [0.0, 0.0, 2.0], [0.0, 0.45, 2.0]])
    torso = base[None] + rng.normal(0, 0.01, (n, 4, 3))
    ok = rng.random(n) > 0.1
    torso[5, 1] = torso[5, 0]  # degenerate: no update
    hand = rng.normal(0, 0.2, (n, 3)) + np.array([0.2, 0.3, 1.6])
    ref, fast = PersonFrame(0.7), PersonFrame(0.7)
    want = []
    for k in range(n):
        if ok[k]:
            ref.update(t[k], *torso[k])
        want.append(ref.to_person(hand[k][None])[0])
    got = to_person_many(hand, *fast.update_many(t, torso, ok))
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.rotation, ref.rotation, atol=1e-12)


@pytest.mark.parametrize('m', [0, 1, 6, 250, 333, 599, 600])
def test_keep_first_is_update_many_of_the_first_frames(m):
    """After a block through update_many, keep_first(m) leaves the frame exactly (bit for bit) as update_many of
    the block's first m frames would: the state offline detection continues from where a movement starts."""
    rng = np.random.default_rng(5)
    n = 600
    t = 10.0 + np.cumsum(rng.uniform(0.02, 0.05, n))
    base = np.array([[-0.18, 0.5, 2.0], [0.18, 0.5, 2.0], [0.0, 0.0, 2.0], [0.0, 0.45, 2.0]])
    offset = np.zeros((n, 3))
    offset[200:400, 0] = np.linspace(0.0, 2.0, 200)                  # a walk: the origin's bound acts
    offset[400:, 0] = 2.0
    torso = base[None] + offset[:, None, :] + rng.normal(0, 0.01, (n, 4, 3))
    ok = rng.random(n) > 0.1
    ok[:3] = False                                                    # no frame yet at the very start
    torso[5, 1] = torso[5, 0]                                         # degenerate: no update
    start = PersonFrame(0.8)
    start.update_many(t[:50] - 5.0, torso[:50], ok[:50])              # a frame from before the block
    whole, part = PersonFrame(0.8), PersonFrame(0.8)
    whole.set_state(start.get_state())
    part.set_state(start.get_state())
    whole.update_many(t, torso, ok)
    whole.keep_first(m)
    part.update_many(t[:m], torso[:m], ok[:m])
    for a, b in zip(whole.get_state(), part.get_state(), strict=True):
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b


def test_keep_first_of_a_frame_without_a_torso_yet():
    frame = PersonFrame(1.0)
    t = np.arange(10) / 30.0
    torso = np.tile(np.array([[-0.18, 0.5, 2.0], [0.18, 0.5, 2.0], [0.0, 0.0, 2.0], [0.0, 0.45, 2.0]]), (10, 1, 1))
    frame.update_many(t, torso, np.ones(10, bool))
    frame.keep_first(0)
    assert not frame.ready and frame._t is None
    frame.update_many(t, torso, np.ones(10, bool))
    frame.keep_first(4)
    assert frame.ready and frame._t == t[3]


def test_update_many_follows_a_walk_as_the_loop_does():
    """Stand, walk across the room (the origin's lag bound acts on every frame), stand again, vanish: the
    block-wise bounded smoother gives the loop's frames, and a standing stretch after a walk is vectorised."""
    rng = np.random.default_rng(7)
    n = 1500
    t = np.arange(n) / 30.0
    t[900:] += 5.0                                                   # a gap: the next frame restarts the EMA
    base = np.array([[-0.18, 0.5, 2.0], [0.18, 0.5, 2.0], [0.0, 0.0, 2.0], [0.0, 0.45, 2.0]])
    offset = np.zeros((n, 3))
    offset[300:600, 0] = np.linspace(0.0, 3.0, 300)                  # 1 m/s for 10 s
    offset[600:, 0] = 3.0
    torso = base[None] + offset[:, None, :] + rng.normal(0, 0.005, (n, 4, 3))
    ok = rng.random(n) > 0.05
    hand = base[1] + offset + np.array([0.2, -0.2, -0.3])
    ref, fast = PersonFrame(1.0), PersonFrame(1.0)
    want = []
    for k in range(n):
        if ok[k]:
            ref.update(t[k], *torso[k])
        want.append(ref.to_person(hand[k][None])[0])
    first, second = fast.update_many(t[:700], torso[:700], ok[:700]), fast.update_many(t[700:], torso[700:], ok[700:])
    got = np.vstack([to_person_many(hand[:700], *first), to_person_many(hand[700:], *second)])
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.origin, ref.origin, atol=1e-9)
    lag = np.linalg.norm(0.5 * (torso[:700, 0] + torso[:700, 1]) - first[1], axis=1)
    walking = lag[320:600][ok[320:600]]                             # frames that updated the frame
    assert walking.max() <= MAX_LAG_M + 1e-12 and walking.min() > 0.5 * MAX_LAG_M  # the bound acted


def test_bounded_origin_is_the_linear_smoother_where_nobody_walks():
    rng = np.random.default_rng(3)
    x = np.array([0.0, 0.5, 2.0]) + rng.normal(0, 0.004, (2000, 3))
    a = np.full(2000, 0.05)
    np.testing.assert_allclose(smooth_origin_bounded(a, x, x[0]), smooth_exponentially(a, x, x[0]), atol=1e-12)


def test_bounded_origin_with_long_runs_catches_a_walk_deep_inside_one():
    """After minutes of standing the array runs are thousands of frames long (they double up to MAX_RUN); a walk
    that begins deep inside such a run is still followed frame by frame, and the runs start short again."""
    from motion_detector.person_frame import MAX_LAG_M, MAX_RUN

    rng = np.random.default_rng(11)
    n = 3 * MAX_RUN
    x = np.array([0.0, 0.5, 2.0]) + rng.normal(0, 0.004, (n, 3))
    walk = slice(MAX_RUN + 1234, MAX_RUN + 1534)
    x[walk, 0] += np.linspace(0.0, 3.0, 300)
    x[walk.stop:, 0] += 3.0
    x[2 * MAX_RUN + 77:2 * MAX_RUN + 200, 2] -= np.linspace(0.0, 1.0, 123)   # a second walk, later
    x[2 * MAX_RUN + 200:, 2] -= 1.0
    a = np.full(n, 0.033)
    want = np.empty_like(x)
    prev = x[0]
    for k in range(n):  # the frame-by-frame bounded smoother of PersonFrame.update
        o = (1 - a[k]) * prev + a[k] * x[k]
        lag = x[k] - o
        dist = float(np.linalg.norm(lag))
        if dist > MAX_LAG_M:
            o = x[k] - lag * (MAX_LAG_M / dist)
        want[k] = prev = o
    got = smooth_origin_bounded(a, x, x[0])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert np.abs(got[walk.stop - 1, 0] - x[walk.stop - 1, 0]) > 0.5 * MAX_LAG_M  # the bound acted there
