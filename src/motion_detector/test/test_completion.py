"""The end decided from the running recognition: a movement held complete ends sooner, one held incomplete waits.

The judge here is scripted (complete from a given sensor time on), so each rule of the segmenter is tested on its
own; tests/test_completion_judge.py checks the real judge (the HMM's end-state probability) on LASA letters."""

import numpy as np

from motion_detector.detection import DetectorConfig, MotionSegmenter

from .test_detection import _far_letter_then_lowered, _recording


class CompleteFrom:
    """A judge that holds the movement complete once a point at or after ``t_complete`` was added."""

    def __init__(self, t_complete: float):
        self.t_complete = t_complete
        self.last_t = -np.inf
        self.starts = 0

    def start(self) -> None:
        self.starts += 1
        self.last_t = -np.inf

    def add(self, t: float, p: np.ndarray) -> None:
        assert p.shape == (2,)  # the writing plane's coordinates, as the recognizers get them
        self.last_t = t

    def probability(self) -> float | None:
        return 1.0 if self.last_t >= self.t_complete else 0.0


def _ends(t, x, judge=None, config=None):
    seg = MotionSegmenter(config or DetectorConfig(), judge)
    events = [e for ti, xi in zip(t, x, strict=True) for e in seg.push(ti, xi)]
    return [e for e in events if e.kind == 'end'], events


def test_a_still_hand_after_a_letter_held_complete_is_published_after_complete_hold_s():
    """A writer who rests after the letter: end_hold_s (0.3 s) of stillness without a judgement, complete_hold_s
    (0.1 s) once the running recognition holds the letter complete; the same segment either way."""
    t, x = _recording([(2.0, 3.5)], 7.0)
    slow, _ = _ends(t, x)
    fast, _ = _ends(t, x, CompleteFrom(3.3))
    assert len(slow) == len(fast) == 1
    assert fast[0].segment.decided <= slow[0].segment.decided - 0.15, (fast[0].segment.decided, slow[0].segment.decided)
    assert abs(fast[0].segment.end - slow[0].segment.end) < 1e-9
    assert abs(fast[0].segment.start - slow[0].segment.start) < 1e-9


def test_a_pause_inside_a_letter_held_incomplete_still_waits_end_hold_s():
    """The judge saying "not yet" leaves the long hold: a 0.4 s pause inside the letter is not published."""
    t, x = _recording([(2.0, 3.5), (3.9, 5.0)], 9.0)
    ends, _ = _ends(t, x, CompleteFrom(4.9))
    assert [e.revision for e in ends] == [0]
    assert abs(ends[0].segment.end - 5.0) <= 0.2


def test_an_arm_lowered_at_once_after_a_complete_letter_ends_it_before_the_pen_lifts():
    """No pause between the letter and the arm's lowering: without a judgement the end waits for the pen's lift;
    held complete, it is published where the hand was slowest as soon as the hand is complete_leave_m from there,
    and the pen's lift then changes nothing (no revision)."""
    for depth in (0.35, 0.55):
        t, x, _, t_end = _far_letter_then_lowered(depth)
        late, _ = _ends(t, x)
        early, events = _ends(t, x, CompleteFrom(t_end - 0.2))
        assert len(late) == 1 and len(early) == 1, [(e.segment.end, e.revision) for e in early]
        decided, waited = early[0].segment.decided, late[0].segment.decided
        assert decided <= waited - 0.1, (depth, decided - t_end, waited - t_end)
        assert decided - t_end <= 0.3 and abs(early[0].segment.end - t_end) <= 0.1
        assert not early[0].final and events[-1].kind != 'resume'


def test_a_letter_held_complete_too_soon_is_revised_whole_when_the_hand_writes_on():
    """A judge that is wrong (complete in the middle of a pause inside the letter) costs a revision, never a
    letter cut short: the movement is re-published whole."""
    t, x = _recording([(2.0, 3.5), (3.9, 5.0)], 9.0)
    ends, _ = _ends(t, x, CompleteFrom(3.4))
    assert [e.revision for e in ends][:2] == [0, 1]
    assert ends[0].segment.end < 3.7 and abs(ends[-1].segment.end - 5.0) <= 0.2
    assert abs(ends[-1].segment.start - ends[0].segment.start) < 1e-9


def test_complete_at_zero_or_no_judge_is_the_detector_without_one():
    t, x, _, _ = _far_letter_then_lowered(0.35)
    plain, _ = _ends(t, x)
    off, _ = _ends(t, x, CompleteFrom(0.0), DetectorConfig(complete_at=0.0))
    assert [(e.t, e.segment.end) for e in plain] == [(e.t, e.segment.end) for e in off]
