"""ROS-free parts of the shared helpers: fault counting and segment checks."""

import numpy as np
import pytest

from movement_common.trajectory import TrajectoryError
from movement_ros.faults import FaultLog
from movement_ros.recognizer_node import check_segment


def test_each_fault_kind_is_logged_once_then_counted():
    lines = []
    log = FaultLog(lines.append)
    for _ in range(5):
        log.report('nan', 'x is NaN')
    log.report('empty')
    assert len(lines) == 2 and 'nan' in lines[0]
    log.summary()
    assert 'nan x5' in lines[-1] and 'empty' not in lines[-1]  # logged once already, unchanged
    n = len(lines)
    log.summary()
    assert len(lines) == n  # nothing new, nothing logged
    log.summary(final=True)
    assert 'totals' in lines[-1]


def test_check_segment_sorts_dedupes_and_refuses_unusable():
    t = np.array([0.0, 0.1, 0.1, 0.3, 0.2, 0.4, 0.5, 0.6, 0.7, 0.8])
    x = np.column_stack([t, t ** 2])
    t2, _ = check_segment(t, x, min_points=5, min_duration_s=0.2, min_extent_m=0.01)
    assert np.all(np.diff(t2) > 0) and len(t2) == 9
    with pytest.raises(TrajectoryError, match='short'):
        check_segment(t[:3], x[:3], 5, 0.2, 0.01)
    with pytest.raises(TrajectoryError, match='zero-extent'):
        check_segment(np.linspace(0, 1, 20), np.zeros((20, 2)), 5, 0.2, 0.01)
    with pytest.raises(TrajectoryError, match='short'):
        check_segment(np.linspace(0, 1, 20), np.full((20, 2), np.nan), 5, 0.2, 0.01)


def test_movement_segment_round_trip_keeps_times_and_who():
    import numpy as np

    from movement_ros.conversions import arrays_to_segment, segment_to_arrays, stamp_to_s

    t = 1372636800.0 + np.arange(40) / 30
    x = np.column_stack([np.sin(t), np.cos(t), np.zeros_like(t)])
    msg = arrays_to_segment(t, x, 'body_2_1_skeleton_frame', 'kitchen', '2_1', 3, decided_s=t[-1] + 0.4)
    t2, x2 = segment_to_arrays(msg)
    np.testing.assert_allclose(t2, t, atol=2e-9)
    np.testing.assert_allclose(x2, x)
    assert (msg.camera, msg.body_id, msg.movement_id) == ('kitchen', '2_1', 3)
    assert abs(stamp_to_s(msg.header.stamp) - (t[-1] + 0.4)) < 1e-6
