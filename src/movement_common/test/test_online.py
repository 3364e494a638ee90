"""Where a partial recognition starts: at the velocity minimum between the arm's approach and the letter."""

import numpy as np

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
