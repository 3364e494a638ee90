import numpy as np
import pytest

from movement_common.trajectory import TrajectoryError, normalize_positions, preprocess


def test_preprocess_resamples_scales_and_translates():
    t = np.cumsum(np.r_[0.0, np.random.default_rng(0).uniform(0.01, 0.05, 299)])  # non-uniform times
    x = np.column_stack([3.0 + 2.0 * np.cos(t), -1.0 + 0.5 * np.sin(2 * t)])
    tp, xp = preprocess(t, x)
    assert xp.shape == (150, 2)
    np.testing.assert_allclose(tp, np.linspace(0, 10, 150))
    np.testing.assert_allclose(xp[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.ptp(xp, axis=0), 1.0)
    # equal-time resampling: the midpoint in time is the interpolated value at the mid time
    mid = 0.5 * (t[0] + t[-1])
    expected = (np.interp(mid, t, x[:, 0]) - x[0, 0]) / np.ptp(np.interp(np.linspace(t[0], t[-1], 150), t, x[:, 0]))
    assert abs(np.interp(5.0, tp, xp[:, 0]) - expected) < 2e-3


def test_flat_dimension_stays_flat():
    x = np.column_stack([np.linspace(0, 1, 50), np.full(50, 7.0), 7.0 + 1e-12 * np.arange(50)])
    xp = normalize_positions(x)
    np.testing.assert_allclose(np.ptp(xp[:, 0]), 1.0)
    assert np.all(xp[:, 1] == 0.0)
    assert np.max(np.abs(xp[:, 2])) < 1e-9  # rounding-noise range is not blown up to 1


@pytest.mark.parametrize('t, x, message', [
    ([0.0], [[1.0, 2.0]], 'at least 2'),
    ([0.0, 0.0, 1.0], [[0, 0], [1, 1], [2, 2]], 'strictly increasing'),
    ([0.0, 1.0, 2.0], [[0, 0], [np.nan, 1], [2, 2]], 'non-finite'),
    ([0.0, 1.0], [[0, 0], [1, 1], [2, 2]], 'do not match'),
])
def test_bad_trajectories_are_refused(t, x, message):
    with pytest.raises(TrajectoryError, match=message):
        preprocess(np.array(t), np.array(x, dtype=float))


def test_head_is_the_beginning_preprocessed_as_a_whole_movement():
    from movement_common.trajectory import head

    t = np.linspace(0.0, 10.0, 150)
    x = preprocess(t, np.column_stack([t, np.sin(t)]))[1]
    h = head(x, 0.5)
    assert h.shape == x.shape
    np.testing.assert_allclose(h[0], 0.0)
    np.testing.assert_allclose(np.ptp(h, axis=0), 1.0)
    # the first half of x, stretched over the whole time axis: its midpoint is x at a quarter
    np.testing.assert_allclose(h[:, 0], np.linspace(0.0, 1.0, 150), atol=1e-9)
    np.testing.assert_allclose(head(x, 1.0), x, atol=1e-12)


def test_smoothing_removes_sensor_jitter_in_seconds_of_the_input():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 3.0, 1 / 30)  # a Kinect hand stream
    clean = np.column_stack([np.cos(t), np.sin(2 * t)])
    noisy = clean + 0.01 * rng.standard_normal(clean.shape)
    ref = preprocess(t, clean)[1]
    raw_err = np.abs(preprocess(t, noisy)[1] - ref).mean()
    smooth_err = np.abs(preprocess(t, noisy, smooth_s=0.05)[1] - ref).mean()
    assert smooth_err < 0.75 * raw_err
    # the same smoothing in seconds whatever the sampling: the slow letter itself is kept
    assert np.abs(preprocess(t, clean, smooth_s=0.05)[1] - ref).max() < 0.01
    np.testing.assert_array_equal(preprocess(t, noisy, smooth_s=0.0)[1], preprocess(t, noisy)[1])


def test_smoothing_keeps_the_ends_of_a_moving_hand():
    from movement_common.trajectory import smooth_gaussian

    x = np.arange(20.0)[:, None] * np.array([[1.0, -2.0]])
    np.testing.assert_allclose(smooth_gaussian(x, 3.0), x, atol=1e-9)


def test_window_speed_is_displacement_over_the_window_and_ignores_bunched_frames():
    from movement_common.trajectory import window_speed

    t = np.array([0.0, 0.1, 0.2, 0.2, 0.3, 0.4])  # a frame twice at 0.2 s (bunched delivery)
    x = np.stack([t, np.zeros_like(t)], axis=1)  # 1 m/s along x
    np.testing.assert_allclose(window_speed(t, x, 0.25), 1.0)
    alone = window_speed(np.array([0.0, 1.0]), np.zeros((2, 2)), 0.2, undefined=np.inf)
    assert np.all(np.isinf(alone))  # each window holds one instant: no speed


def test_arc_resampling_spaces_the_points_along_the_path_whatever_the_speed():
    """A slow start and a fast end (a person's own speed profile): in time the points bunch where the hand was
    slow; along the path they are equally spaced, and two speed profiles of one shape give the same points."""
    t = np.linspace(0.0, 2.0, 200)
    shape = lambda u: np.column_stack([np.cos(np.pi * u), np.sin(np.pi * u)])  # noqa: E731 - a half circle
    slow_start, even = shape((t / 2.0) ** 3), shape(t / 2.0)
    _, timed = preprocess(t, slow_start, n_points=50, translate='none', scale='none')
    steps = np.linalg.norm(np.diff(timed, axis=0), axis=1)
    assert steps.max() > 10 * steps.min()
    _, a = preprocess(t, slow_start, n_points=50, translate='none', scale='none', resample='arc')
    _, b = preprocess(t, even, n_points=50, translate='none', scale='none', resample='arc')
    steps = np.linalg.norm(np.diff(a, axis=0), axis=1)
    assert steps.max() < 1.05 * steps.min()
    assert np.abs(a - b).max() < 0.01
    still = preprocess(t, np.ones((200, 2)), n_points=50, translate='none', scale='none', resample='arc')[1]
    assert np.all(still == 1.0)   # no path: left as it is
    with pytest.raises(ValueError, match='resample'):
        preprocess(t, even, resample='distance')
