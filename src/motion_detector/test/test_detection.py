"""The Autotag-style segmenter finds strokes between rests, with merging, durations and bridged gaps."""

import numpy as np
import pytest

from motion_detector.detection import DetectorConfig, MotionSegmenter, detect_segments

FPS = 30.0


def _recording(moves: list[tuple[float, float]], total: float, noise: float = 0.002, seed: int = 0):
    """A still hand with jitter that draws a circle during each (start, end)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, total, 1 / FPS)
    x = np.zeros((t.size, 3))
    x[:, 2] = -0.4  # in the writing plane, in front of the shoulders (pen down)
    for a, b in moves:
        inside = (t >= a) & (t <= b)
        phase = (t[inside] - a) / (b - a)
        # smooth start and stop like LASA letters (velocity 0 at both ends)
        s = 0.5 - 0.5 * np.cos(np.pi * phase)
        x[inside, 0] = 0.15 * np.sin(2 * np.pi * s)
        x[inside, 1] = 0.15 * (1 - np.cos(2 * np.pi * s))
    return t, x + rng.normal(0, noise, x.shape)


def _match(found, truth, tol=0.3):
    return sum(any(abs(s.start - a) <= tol and abs(s.end - b) <= tol for s in found) for a, b in truth)


def test_finds_each_movement_with_boundaries_within_tolerance():
    truth = [(2.0, 3.5), (6.0, 7.2), (10.0, 12.0)]
    t, x = _recording(truth, 14.0)
    segments, drops = detect_segments(t, x)
    assert len(segments) == 3, [(s.start, s.end) for s in segments]
    assert _match(segments, truth) == 3
    assert not [d for d in drops if 'untracked' in d.reason]


def test_still_hand_gives_nothing():
    t, x = _recording([], 20.0, noise=0.002)
    assert detect_segments(t, x)[0] == []
    t, x = _recording([], 20.0, noise=0.01)
    x[:, 2] += 0.3  # hand at rest beside the body: pen up, however noisy
    assert detect_segments(t, x)[0] == []


def test_short_pause_is_merged_and_blip_dropped():
    cfg = DetectorConfig(merge_gap_s=0.6, min_duration_s=0.5)
    t, x = _recording([(2.0, 3.0), (3.3, 4.3), (7.0, 7.12)], 10.0)
    segments, drops = detect_segments(t, x, cfg)
    assert len(segments) == 1 and segments[0].start < 2.3 and segments[0].end > 4.0
    assert any('shorter' in d.reason for d in drops)


def test_long_movement_is_cut_at_max_duration():
    t, x = _recording([(1.0, 9.0)], 11.0)
    segments, _ = detect_segments(t, x, DetectorConfig(max_duration_s=3.0, auto_threshold=False))
    assert segments and segments[0].cut and segments[0].end - segments[0].start <= 3.0 + 2 * 0.3


def test_short_untracked_gap_is_bridged_long_gap_drops():
    truth = [(2.0, 3.5)]
    t, x = _recording(truth, 6.0)
    x_gap = x.copy()
    x_gap[(t > 2.6) & (t < 2.8)] = np.nan
    segments, _ = detect_segments(t, x_gap)
    assert len(segments) == 1 and segments[0].n_bridged > 0 and np.all(np.isfinite(segments[0].x))
    x_long = x.copy()
    x_long[(t > 2.3) & (t < 3.2)] = np.nan
    segments, drops = detect_segments(t, x_long)
    assert any('untracked' in d.reason for d in drops)
    assert all(s.start > 3.0 for s in segments)  # nothing spans the long gap


def test_auto_threshold_follows_noise_floor():
    quiet, noisy = MotionSegmenter(), MotionSegmenter()
    for seg, noise in ((quiet, 0.001), (noisy, 0.01)):
        t, x = _recording([], 6.0, noise=noise)
        for ti, xi in zip(t, x, strict=True):
            seg.push(ti, xi)
    assert noisy.on_threshold > quiet.on_threshold


def test_raising_and_lowering_the_arm_are_not_part_of_the_letter():
    """Rest at the side, rise into the writing plane, write, lower: only the writing is the movement."""
    rng = np.random.default_rng(3)
    rest, start = np.array([0.07, -0.58, -0.10]), np.array([0.0, 0.0, -0.35])
    parts, n = [np.repeat(rest[None], 45, 0)], 45

    def min_jerk(a, b, k):
        s = np.arange(1, k + 1) / (k + 1)
        s = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
        return a + s[:, None] * (b - a)

    rise = min_jerk(rest, start, 27)
    phase = np.linspace(0, 1, 90)
    s = 0.5 - 0.5 * np.cos(np.pi * phase)
    letter = start + np.column_stack([0.2 * np.sin(2 * np.pi * s), 0.2 * (1 - np.cos(2 * np.pi * s)) / 2,
                                      np.zeros(90)])
    lower = min_jerk(letter[-1], rest, 27)
    parts += [rise, letter, lower, np.repeat(rest[None], 60, 0)]
    x = np.concatenate(parts)
    x += rng.normal(0, 0.005, x.shape)
    t = np.arange(len(x)) / FPS
    t_start, t_end = t[n + len(rise)], t[n + len(rise) + len(letter) - 1]
    segments, _ = detect_segments(t, x)
    assert len(segments) == 1
    assert abs(segments[0].start - t_start) <= 0.2 and abs(segments[0].end - t_end) <= 0.2


def test_time_must_increase():
    seg = MotionSegmenter()
    seg.push(1.0, np.zeros(3))
    with pytest.raises(ValueError):
        seg.push(1.0, np.zeros(3))


def test_a_hand_held_forward_while_idle_does_not_raise_the_noise_floor():
    """A walk-in (the person frame lags: the hand seems far forward and fast) must not blind the detector."""
    from motion_detector.detection import DetectorConfig, MotionSegmenter

    rng = np.random.default_rng(0)
    seg = MotionSegmenter(DetectorConfig())
    rate, t = 30.0, 0.0
    events = []
    # 3 s of a fast, forward "hand" (pen down, 1 m/s drift in x, reversing): not a letter, just motion
    for k in range(90):
        t = k / rate
        x = 0.5 * np.sin(2 * np.pi * t / 3.0)
        events += seg.push(t, np.array([x, 0.0, -0.6]) + rng.normal(0, 0.003, 3))
    # 20 s at rest (pen up), jitter only
    for k in range(90, 690):
        t = k / rate
        events += seg.push(t, np.array([0.25, -0.55, -0.1]) + rng.normal(0, 0.003, 3))
    assert seg.on_threshold < 0.1
    # a letter-like stroke at 0.3 m/s in front is detected
    before = sum(e.kind == 'end' for e in events)
    for k in range(690, 840):
        t = k / rate
        s = (k - 690) / rate
        events += seg.push(t, np.array([0.3 * np.sin(s), 0.3 * np.cos(s), -0.4]) + rng.normal(0, 0.003, 3))
    for k in range(840, 960):
        events += seg.push(k / rate, np.array([0.25, -0.55, -0.1]) + rng.normal(0, 0.003, 3))
    assert sum(e.kind == 'end' for e in events) == before + 1


def test_frames_bunched_by_a_stalling_driver_are_no_movement():
    """A driver that stalls 0.22 s and catches up sends frames 4-8 ms apart: the jitter of a still hand over a few
    milliseconds is no speed (a mean of frame-to-frame velocities read it as 0.2-0.3 m/s and started movements)."""
    t, x = _recording([], 30.0, noise=0.003)   # a still hand held forward (pen down), jitter only
    t_bunched = stall_and_catch_up_s(t, seed=1)
    assert np.min(np.diff(t_bunched)) < 0.009 and np.max(np.diff(t_bunched)) > 0.2
    peaks, movements = [], []
    for times in (t, t_bunched):
        seg = MotionSegmenter()
        signal, ends = [], []
        for ti, xi in zip(times, x, strict=True):
            ends += [e for e in seg.push(ti, xi) if e.kind == 'end']
            signal.append(seg.ungated)
        peaks.append(max(signal[60:]))   # after the first 2 s (fixed threshold until a noise floor is known)
        movements.append(len(ends))
    assert movements == [0, 0]
    assert peaks[1] < 1.3 * peaks[0] < 0.1, peaks


def test_bunched_frames_leave_the_letters_as_they_were():
    truth = [(3.0, 5.0), (9.0, 11.5), (15.0, 16.5), (21.0, 23.0)]
    t, x = _recording(truth, 26.0)
    t_bunched = stall_and_catch_up_s(t, seed=4)
    clean, _ = detect_segments(t, x)
    assert len(clean) == len(truth) and _match(clean, truth) == len(truth)
    # The same frames (stamped later by up to the stall) are the same movements.
    on_bunched = [(t_bunched[np.searchsorted(t, s.start)], t_bunched[np.searchsorted(t, s.end)]) for s in clean]
    segments, _ = detect_segments(t_bunched, x)
    assert len(segments) == len(truth) and _match(segments, on_bunched) == len(truth)
    # ... and the recognizers get the path with the sensor's timing: the bunched frames spread over the stall.
    stalled = [s for s in segments if np.min(np.diff(t_bunched[(t_bunched >= s.start) & (t_bunched <= s.end)]))
               < 0.5 / FPS]
    assert stalled and all(np.min(np.diff(s.t)) > 0.5 / FPS for s in segments)


def stall_and_catch_up_s(t: np.ndarray, seed: int) -> np.ndarray:
    from movement_synthesis.synth import stall_and_catch_up

    return stall_and_catch_up(np.round(t * 1e9).astype(np.int64), np.random.default_rng(seed)) * 1e-9


def test_a_movement_is_published_as_soon_as_the_hand_is_still_and_revised_when_it_goes_on():
    """The end goes out once the hand has been still end_hold_s (0.3 s: about 0.35-0.5 s after it stopped), not
    after merge_gap_s; a pause longer than that but shorter than merge_gap_s followed by more of the movement
    re-publishes it extended (revision 1), offline the full merge."""
    t, x = _recording([(2.0, 3.5), (4.2, 5.3)], 9.0)
    seg = MotionSegmenter(DetectorConfig(merge_gap_s=1.0))
    ends = [e for ti, xi in zip(t, x, strict=True) for e in seg.push(ti, xi) if e.kind == 'end']
    assert [e.revision for e in ends] == [0, 1]
    first, second = ends
    assert abs(first.segment.end - 3.5) <= 0.2 and first.t - 3.5 <= 0.55 and not first.final
    assert abs(second.segment.start - first.segment.start) < 1e-9 and abs(second.segment.end - 5.3) <= 0.2
    assert second.t - 5.3 <= 0.55
    segments, _ = detect_segments(t, x, DetectorConfig(merge_gap_s=1.0))
    assert len(segments) == 1 and abs(segments[0].end - second.segment.end) < 1e-9


def test_a_pause_longer_than_the_merge_gap_gives_two_movements_without_revisions():
    t, x = _recording([(2.0, 3.5), (5.0, 6.5)], 9.0)
    seg = MotionSegmenter(DetectorConfig(merge_gap_s=1.0))
    events = [e for ti, xi in zip(t, x, strict=True) for e in seg.push(ti, xi)]
    ends = [e for e in events if e.kind == 'end']
    assert [e.revision for e in ends] == [0, 0]
    assert [e.kind for e in events if e.kind in ('start', 'resume', 'close')] == ['start', 'close', 'start', 'close']


def _min_jerk(a, b, k):
    s = np.arange(1, k + 1) / (k + 1)
    s = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    return a + s[:, None] * (b - a)


def _far_letter_then_lowered(depth: float, seed: int = 5):
    """Rest, rise into a writing plane ``depth`` in front of the shoulders, a 3 s letter, the arm lowered at once
    (0.9 s, minimum jerk), rest; 5 mm jitter and single-frame depth outliers of 6 cm inside the letter (a Kinect's).
    Returns t, x and the letter's start and end."""
    rng = np.random.default_rng(seed)
    rest, start = np.array([0.07, -0.58, -0.10]), np.array([0.0, 0.0, -depth])
    rise = _min_jerk(rest, start, 27)
    s = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0, 1, 90))
    letter = start + np.column_stack([0.2 * np.sin(2 * np.pi * s), 0.3 * np.sin(np.pi * s), np.zeros(90)])
    lower = _min_jerk(letter[-1], rest, 27)
    x = np.concatenate([np.repeat(rest[None], 60, 0), rise, letter, lower, np.repeat(rest[None], 60, 0)])
    x += rng.normal(0, 0.005, x.shape)
    a = 60 + len(rise)
    x[a + 5:a + len(letter) - 5:7, 2] += 0.06   # outliers towards the body, one frame each
    t = np.arange(len(x)) / FPS
    return t, x, t[a], t[a + len(letter) - 1]


@pytest.mark.parametrize('depth', [0.35, 0.55])
def test_an_arm_lowered_after_the_letter_ends_it_where_the_letter_ends(depth):
    """When the pen lifts, the end is set back to where the hand left the letter's own writing depth, so the
    lowering is not in the segment whatever the depth a person writes at: with the absolute virtual pen (0.3 m)
    alone, 0.27 s of the lowering was in it at 0.55 m."""
    t, x, t_start, t_end = _far_letter_then_lowered(depth)
    seg = MotionSegmenter()
    ends = [e for ti, xi in zip(t, x, strict=True) for e in seg.push(ti, xi) if e.kind == 'end']
    assert len(ends) == 1, [(e.segment.start, e.segment.end, e.revision) for e in ends]
    end = ends[0]
    assert end.segment.start < t_start + 0.2
    assert abs(end.segment.end - t_end) <= 0.1, (end.segment.end, t_end)
    assert end.segment.decided - t_end <= 0.6, (end.segment.decided, t_end)


def test_a_pause_inside_the_writing_plane_is_not_published_as_the_end():
    """A writer who pauses 0.4 s inside a letter (pen down, hand still) and goes on: the letter is published once,
    whole, not at the pause and then revised (a robot acts on the first letter it is told)."""
    t, x = _recording([(2.0, 3.5), (3.9, 5.0)], 9.0)
    seg = MotionSegmenter()
    ends = [e for ti, xi in zip(t, x, strict=True) for e in seg.push(ti, xi) if e.kind == 'end']
    assert [e.revision for e in ends] == [0], [(e.segment.start, e.segment.end, e.revision) for e in ends]
    assert abs(ends[0].segment.end - 5.0) <= 0.2 and abs(ends[0].segment.start - 2.0) <= 0.2


def test_noise_window_arrays_keep_the_pairs_a_deque_would():
    """The noise floor's window (arrays, dropped from the front) holds what a deque of pairs held, across growth."""
    from collections import deque

    from motion_detector.detection import TimedValues

    rng = np.random.default_rng(3)
    win, ref = TimedValues(), deque()
    t = 0.0
    for _ in range(3000):
        t += float(rng.uniform(0.01, 0.06))
        v = float(rng.random())
        win.append(t, v)
        ref.append((t, v))
        while ref and ref[0][0] < t - 5.0:
            ref.popleft()
        win.drop_before(t - 5.0)
        assert len(win) == len(ref)
    assert win.times().tolist() == [a for a, _ in ref] and win.values().tolist() == [b for _, b in ref]
    again = TimedValues(win.times(), win.values())
    assert again.values().tolist() == win.values().tolist()


@pytest.mark.parametrize('n', [1, 2, 3, 7, 600, 601])
def test_bounds_of_the_noise_floor_decide_as_the_percentile_does(n):
    """A start decided from the order statistics around the percentile is the one the percentile gives, also at
    thresholds exactly at the floor's (where a bound must leave it to the percentile)."""
    from motion_detector.detection import NOISE_PERCENTILE, _above_floor_bounds

    seg = MotionSegmenter(DetectorConfig(noise_factor=4.0, min_threshold=0.12, max_threshold=0.25))
    rng = np.random.default_rng(n)
    undecided = 0
    for _ in range(300):
        window = rng.uniform(0.0, 0.08, n)
        floor = float(np.percentile(window, NOISE_PERCENTILE))
        on = seg.auto_threshold_of(floor)
        for f in (on, np.nextafter(on, 1.0), np.nextafter(on, 0.0), float(rng.uniform(0.1, 0.3))):
            got = _above_floor_bounds(float(f), window, seg.auto_threshold_of)
            undecided += got is None
            assert got is None or got == (f > on)
    assert undecided < 4 * 300  # most are decided by the bounds


@pytest.mark.parametrize('q', [0.0, 20.0, 50.0, 73.0, 100.0])
def test_the_noise_percentile_is_numpys_bit_for_bit(q):
    from motion_detector.detection import noise_percentile

    rng = np.random.default_rng(5)
    for n in [1, 2, 3, 5, 600, 601, 997]:
        for values in (rng.random(n), rng.integers(0, 4, n).astype(float), np.full(n, 0.1), rng.exponential(1, n)):
            assert noise_percentile(values, q) == float(np.percentile(values, q)), (n, q)


class _Afresh(MotionSegmenter):
    """The segmenter computing every drop afresh (what it did before drops were given again once final)."""

    def _segment(self, cut=False):
        return self._segment_of_history(cut)


def _counting(seg):
    """``seg`` with the number of times it computed a segment or drop from its history, in ``seg.computed``."""
    seg.computed = 0
    compute = seg._segment_of_history

    def counted(cut=False):
        seg.computed += 1
        return compute(cut)

    seg._segment_of_history = counted
    return seg


def _events(events):
    return [(e.kind, e.t, e.reason, e.span, e.revision, None if e.segment is None else
             (e.segment.t.tolist(), e.segment.x.tolist())) for e in events]


@pytest.mark.parametrize('cfg', [DetectorConfig(), DetectorConfig(pen_depth_m=0.0),
                                 DetectorConfig(merge_gap_s=2.0, refine_s=0.5, pad_s=0.1)])
def test_a_final_drop_given_again_is_the_drop_computed_afresh(cfg):
    """Twitches too short to keep, each followed by the wait for what may follow (merge_gap_s), some untracked
    frames and a letter: frame by frame the same events as computing every drop again, from fewer computations."""
    moves = [(1.0 + 1.7 * k, 1.0 + 1.7 * k + 0.15 + 0.05 * (k % 4)) for k in range(12)] + [(23.0, 24.5)]
    t, x = _recording(moves, 27.0, noise=0.003, seed=4)
    lost = np.random.default_rng(2).random(t.size) < 0.05
    given, afresh = _counting(MotionSegmenter(cfg)), _counting(_Afresh(cfg))
    for ti, xi, gone in zip(t, x, lost, strict=True):
        got, want = given.push(float(ti), None if gone else xi), afresh.push(float(ti), None if gone else xi)
        assert _events(got) == _events(want)
    assert _events(given.finish()) == _events(afresh.finish())
    assert afresh.computed > given.computed > 0
