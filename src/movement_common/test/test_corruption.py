import numpy as np
import pytest

from movement_common.corruption import add_white_noise, broken_pen, parse_condition, signal_power


def _letter(n=150):
    s = np.linspace(0, 1, n)
    return np.column_stack([np.sin(3 * s), s ** 2])


@pytest.mark.parametrize('seed', range(5))
def test_broken_pen_removes_two_five_percent_portions(seed):
    x = _letter(150)
    y, deleted = broken_pen(x, np.random.default_rng(seed))
    assert y.shape == x.shape
    assert deleted.sum() == 2 * round(0.05 * 150)
    runs = np.flatnonzero(np.diff(np.r_[0, deleted.astype(int), 0]) == 1)
    assert 1 <= len(runs) <= 2  # two portions (adjacent ones merge into one run of 10 %)
    # the kept points, in order, are what gets stretched back to the original length
    kept = x[~deleted]
    np.testing.assert_allclose(y[0], kept[0])
    np.testing.assert_allclose(y[-1], kept[-1])
    assert not np.allclose(y, x)


def test_broken_pen_is_reproducible_for_a_seed():
    x = _letter()
    a = broken_pen(x, np.random.default_rng(3))[0]
    b = broken_pen(x, np.random.default_rng(3))[0]
    c = broken_pen(x, np.random.default_rng(4))[0]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize('snr', [35.0, 20.0, 10.0, 1.0])
def test_noise_has_the_requested_snr(snr):
    x = np.tile(_letter(150), (200, 1))  # long signal: the measured power converges
    noisy = add_white_noise(x, snr, np.random.default_rng(0))
    measured = 10 * np.log10(signal_power(x) / signal_power(noisy - x))
    np.testing.assert_allclose(measured, snr, atol=0.1)


def test_parse_condition():
    assert parse_condition('original').name == 'original'
    assert parse_condition('broken-pen').broken_pen
    assert parse_condition('snr:20').snr_db == 20.0
    both = parse_condition('broken-pen+snr:5')
    assert both.broken_pen and both.snr_db == 5.0 and both.name == 'broken-pen+snr:5'
    with pytest.raises(ValueError, match='unknown condition'):
        parse_condition('gaussian')
    with pytest.raises(ValueError, match='not a number'):
        parse_condition('snr:loud')
