"""Open-set calibration: the threshold follows the held-out training letters, and round-trips as an array."""

from __future__ import annotations

import math

import numpy as np
import pytest

from movement_common import open_set


def _held_out(n: int = 40, classes: int = 4, seed: int = 0):
    rng = np.random.default_rng(seed)
    true = np.arange(n) % classes
    logits = rng.normal(-10.0, 1.0, (n, classes))
    logits[np.arange(n), true] = rng.normal(2.0, 0.5, n)  # each letter fits its own class far better
    return logits, true


def test_threshold_is_kappa_times_the_held_out_letters_q90_above_their_median():
    logits, true = _held_out()
    cal = open_set.calibrate(logits, true, kappa=3.0)
    own = logits[np.arange(len(true)), true]
    assert cal.reference == pytest.approx(np.median(own))
    assert cal.q90 == pytest.approx(np.quantile(cal.reference - own, 0.9))
    assert cal.threshold == pytest.approx(3.0 * cal.q90)
    assert cal.known_rejected == 0.0
    # Without their own class every letter's best logit is about 12 below the reference: all novel.
    assert cal.held_out_class_rejected == 1.0
    assert cal.novelty(own[:1]) == pytest.approx(cal.reference - own[0])
    assert not cal.is_novel(cal.novelty(np.array([cal.reference])))
    assert cal.is_novel(cal.novelty(np.array([cal.reference - cal.threshold - 0.1])))
    assert not cal.is_novel(math.nan)


def test_a_repeatable_training_set_does_not_make_the_threshold_zero():
    logits = np.tile([[1.0, -5.0]], (10, 1))
    cal = open_set.calibrate(logits, np.zeros(10, dtype=int), kappa=2.0)
    assert cal.threshold == pytest.approx(2.0 * open_set.MIN_SPREAD)


def test_too_little_or_broken_data_gives_no_calibration():
    logits, true = _held_out(4)
    assert open_set.calibrate(logits, true) is None
    logits, true = _held_out()
    logits[0, 0] = np.nan
    assert open_set.calibrate(logits, true) is None


def test_array_round_trip_and_bad_arrays():
    cal = open_set.calibrate(*_held_out())
    again = open_set.OpenSetCalibration.from_array(cal.to_array())
    assert again == cal
    with pytest.raises(ValueError):
        open_set.OpenSetCalibration.from_array(np.array([np.nan, 1.0]))
    with pytest.raises(ValueError):
        open_set.OpenSetCalibration.from_array(np.array([1.0]))


def test_white_noise_variance_is_recovered_on_a_smooth_trajectory_with_corners():
    rng = np.random.default_rng(3)
    u = np.linspace(0.0, 1.0, 400)
    smooth = np.column_stack([np.abs(u - 0.5), np.sin(2 * np.pi * u)])  # a corner in x
    est = open_set.white_noise_variance(smooth + rng.normal(0.0, [0.01, 0.03], smooth.shape))
    np.testing.assert_allclose(est, [0.01 ** 2, 0.03 ** 2], rtol=0.25)
    assert np.all(open_set.white_noise_variance(smooth) < 1e-6)
