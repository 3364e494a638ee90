"""The one percentile rule of reports and logs: numpy's interpolation over measured values, None when none."""

import math

import numpy as np
import pytest

from movement_common.stats import percentile, percentiles


def test_interpolates_between_ranks_as_numpy_does():
    values = [10.0, 20.0, 30.0, 40.0]
    assert percentile(values, 50) == 25.0
    assert percentile(values, 99) == pytest.approx(39.7)
    assert percentile(np.array(values), 0) == 10.0 and percentile(values, 100) == 40.0


def test_rounds_only_when_asked():
    values = [1.0, 2.0, 2.0, 7.123456]
    raw = percentile(values, 99)
    assert raw == pytest.approx(float(np.percentile(values, 99))) and raw != round(raw, 2)
    assert percentile(values, 99, 2) == round(raw, 2)
    assert percentile(values, 99, 1) == round(raw, 1)


def test_empty_or_unmeasured_values_give_none_and_are_left_out():
    assert percentile([], 50) is None
    assert percentile([None, math.nan, math.inf], 50) is None
    assert percentile([None, 4.0, math.nan, 2.0], 50) == 3.0


def test_percentiles_name_each_quantile():
    values = list(range(101))
    assert percentiles(values) == {'p50': 50.0, 'p99': 99.0}
    assert percentiles(values, (50, 95, 99.5), digits=1) == {'p50': 50.0, 'p95': 95.0, 'p99.5': 99.5}
    assert percentiles([], (50, 95)) == {'p50': None, 'p95': None}
