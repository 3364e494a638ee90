"""Online recognition of one movement in progress: where the partials start (the velocity minimum between the
arm's approach and the letter), what reaches the recognizer's stream, bad points, the buffered fallback."""

import numpy as np
import pytest

from movement_common.online import letter_start


def approach_then_letter(rest_s: float = 0.0):
    """30 Hz: 0.2 s of approach decelerating to the letter's first point at t = 0.2 (+ rest), then a stroke."""
    t = np.arange(0, 1.5, 1 / 30)
    x = np.zeros((len(t), 3))
    t_start = 0.2 + rest_s
    a = t < 0.2
    x[a, 1] = -0.5 * (0.2 - t[a]) ** 2 * 5  # decelerating towards (0, 0)
    w = t >= t_start
    x[w, 0] = 0.3 * (1 - np.cos(np.pi * (t[w] - t_start) / 1.3)) / 2
    return t, x, t_start


def test_the_partial_starts_at_the_end_of_the_approach():
    t, x, t_start = approach_then_letter()
    k = letter_start(t, x)
    assert abs(t[k] - t_start) <= 0.07


def test_a_still_hand_before_the_stroke_gives_the_instant_before_it_moves():
    t, x, t_start = approach_then_letter(rest_s=0.1)
    k = letter_start(t, x)
    assert t_start - 0.1 <= t[k] <= t_start + 0.05


def test_too_little_seen_or_off_starts_at_the_first_sample():
    t, x, _ = approach_then_letter()
    assert letter_start(t[:3], x[:3]) == 0
    assert letter_start(t, x, search_s=0.0) == 0
    assert letter_start(t[:4], x[:4]) == 0  # no window fully seen yet


# -- OnlineMovement ------------------------------------------------------------------------------------

class _Spy:
    """A stand-in recognizer: records the points its stream gets and how often it is read out."""

    n_dims = 2
    class_names = ('a', 'b')

    def __init__(self):
        self.fed: list[tuple[float, tuple]] = []
        self.readouts = 0

    def online_stream(self):
        spy = self

        class Stream:
            def add(self, t, p):
                spy.fed.append((t, tuple(p)))

            def scores(self):
                spy.readouts += 1
                return np.array([0.7, 0.3])

        return Stream()

    def decide(self, scores, processing_time_s=0.0):
        from movement_common.recognizer import Recognizer

        return Recognizer.decide(self, scores, processing_time_s)

    reject_below = 0.0
    open_set = None  # no open-set calibration, as a model from before it
    use_open_set = True


def test_points_reach_the_stream_from_the_letter_start_once_it_is_decided():
    from movement_common.online import OnlineMovement

    t, x, t_start = approach_then_letter()
    spy = _Spy()
    session = OnlineMovement(spy, trim_s=0.3, min_points=3)
    for ti, xi in zip(t, x, strict=True):
        session.add(ti, xi)
        if ti < t[0] + 0.4 - 1e-9:
            assert not spy.fed and session.partial() is None  # start not decided yet
    assert abs(session.letter_start_time - t_start) <= 0.07
    assert [f[0] for f in spy.fed] == [ti for ti in t if ti >= session.letter_start_time]
    assert all(len(p) == 2 for _, p in spy.fed)  # the model's coordinates only
    rec = session.partial()
    assert rec.label == 'a' and spy.readouts == 1


def test_bad_points_are_refused_and_leave_the_movement_as_it_was():
    from movement_common.online import OnlineMovement

    spy = _Spy()
    session = OnlineMovement(spy, min_points=2, min_duration_s=0.05)
    session.add(0.0, (0.0, 0.0, 0.0))
    session.add(0.1, (0.1, 0.0, 0.0))
    for t, p in ((0.1, (0.2, 0.0, 0.0)), (0.05, (0.2, 0.0, 0.0)), (0.2, (np.nan, 0.0, 0.0)), (np.inf, (0, 0, 0))):
        with pytest.raises(ValueError):
            session.add(t, p)
    assert session.n_points == 2 and len(spy.fed) == 2
    assert session.partial() is not None


def test_the_buffered_fallback_recognizes_the_prefix_and_the_final_is_offline_recognize():
    from movement_common.baselines import DtwNearestNeighbour
    from movement_common.datasets import load_lasa
    from movement_common.online import BufferedStream, OnlineMovement

    train = load_lasa((1, 2), ['Angle', 'Sshape'])
    rec = DtwNearestNeighbour().fit_samples(train)
    s = load_lasa((4,), ['Sshape'])[0]
    session = OnlineMovement(rec)
    assert isinstance(session.stream, BufferedStream)
    for t, x in zip(s.t[:600], s.x[:600], strict=True):
        session.add(t, x)
    np.testing.assert_array_equal(session.partial().scores, rec.recognize(s.t[:600], s.x[:600], partial=True).scores)
    assert session.final(s.t, s.x).label == rec.recognize(s.t, s.x).label == 'Sshape'


def test_check_segment_says_which_bound_rejected_a_segment():
    from movement_common.recognizer import SegmentRejected, check_segment
    from movement_common.trajectory import TrajectoryError

    t = np.linspace(0.0, 1.0, 20)
    with pytest.raises(SegmentRejected) as short:
        check_segment(t[:2], np.zeros((2, 2)))
    with pytest.raises(SegmentRejected) as flat:
        check_segment(t, np.zeros((20, 2)))
    assert (short.value.kind, flat.value.kind) == ('short segment', 'zero-extent segment')
    assert isinstance(flat.value, TrajectoryError)  # callers catching TrajectoryError still do
