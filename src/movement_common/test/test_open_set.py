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
    np.testing.assert_array_equal(again.to_array(), cal.to_array())   # NaN (no closure test) kept as NaN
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


def test_closure_is_start_to_end_over_the_largest_extent():
    a = np.linspace(0.0, 2 * np.pi, 100)
    assert open_set.closure(np.column_stack([np.cos(a), np.sin(a)])) < 0.002   # the ends: line fits on a curve
    line = np.column_stack([np.linspace(0, 3, 50), np.zeros(50)])
    assert open_set.closure(line) == pytest.approx(1.0, rel=0.05)   # extent between the 2nd and 98th percentiles
    assert open_set.closure(5.0 * line + 7.0) == pytest.approx(open_set.closure(line))   # scale- and translation-free
    assert math.isnan(open_set.closure(np.zeros((4, 2)))) and math.isnan(open_set.closure(np.zeros((2, 2))))
    # noise at the ends does not open a closed stroke
    rng = np.random.default_rng(0)
    noisy = np.column_stack([np.cos(a), np.sin(a)]) + rng.normal(0.0, 0.03, (100, 2))
    assert open_set.closure(noisy) < 0.1


def test_the_closure_bound_follows_the_training_letters_and_round_trips():
    logits, true = _held_out()
    closures = np.linspace(0.3, 1.0, len(true))
    cal = open_set.calibrate(logits, true, closures=closures)
    assert cal.min_closure == pytest.approx(open_set.CLOSURE_FACTOR * 0.3)
    a = np.linspace(0.0, 2 * np.pi, 60)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    assert cal.is_closed(ring) and not cal.is_closed(ring[:30])   # a half circle is open
    assert cal.is_novel(math.inf)   # what a recognizer gives a closed final
    assert open_set.OpenSetCalibration.from_array(cal.to_array()) == cal   # every value finite: plain equality
    # A vocabulary with a closed letter: the bound is near 0, a ring is not refused for being closed.
    gap = np.column_stack([np.cos(0.97 * a), np.sin(0.97 * a)])   # a ring left 3 % open, as people draw one
    assert cal.is_closed(gap)
    with_o = open_set.calibrate(logits, true, closures=np.r_[0.001, closures[1:]])
    assert not with_o.is_closed(gap)
    # Model files before the closure test (five values) and calibrations without closures: no closure test.
    old = open_set.OpenSetCalibration.from_array(cal.to_array()[:5])
    assert math.isnan(old.min_closure) and not old.is_closed(ring)
    assert not open_set.calibrate(logits, true).is_closed(ring)


def test_noise_that_brings_a_letters_ends_together_does_not_make_it_closed(monkeypatch):
    cal = open_set.OpenSetCalibration(0.0, 1.0, min_closure=0.15)
    a = np.linspace(0.0, 1.9 * np.pi, 150)   # open by a little more than the bound (closure about 0.16)
    arc = np.column_stack([np.cos(a), np.sin(a)])
    assert not cal.is_closed(arc) and 0.15 < open_set.closure(arc) < 0.2
    noisy = [arc + np.random.default_rng(k).normal(0.0, 0.05, arc.shape) for k in range(20)]
    assert not any(cal.is_closed(x) for x in noisy)
    monkeypatch.setattr(open_set, 'CLOSURE_NOISE_Z', 0.0)   # the closure alone would call some of them closed
    assert any(cal.is_closed(x) for x in noisy)
