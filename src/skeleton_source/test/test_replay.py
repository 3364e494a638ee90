"""The replay schedule: bag order, start offset, loops and the bag-time to wall-time mapping."""

import dataclasses
from pathlib import Path

import pytest

from skeleton_source.replay import Pacer, check_bags, schedule

BAG = Path(__file__).resolve().parents[3] / 'bags' / 'lasa_short'


def test_pacer_scales_bag_time_and_restarts_at_jumps_back():
    p = Pacer(10.0)
    assert p.due(100.0, 5.0) == 5.0
    assert p.due(101.0, 5.0) == pytest.approx(5.1)
    assert p.due(50.0, 7.0) == 7.0  # loop: bag time went back
    with pytest.raises(ValueError):
        Pacer(0.0)


@pytest.mark.skipif(not BAG.is_dir(), reason='bundled bag missing')
def test_schedule_offset_and_loop():
    first = next(schedule([BAG]))
    offset = next(schedule([BAG], start_offset_s=5.0))
    assert offset.bag_time_s - first.bag_time_s == pytest.approx(5.0, abs=0.05)
    it = schedule([BAG], start_offset_s=80.0, loop=True, max_loops=2)
    items = list(it)
    assert {i.loop for i in items} == {0, 1}
    assert check_bags([BAG])[0] > 60


def test_missing_bag_is_refused():
    from movement_common.bags import BagError

    with pytest.raises(BagError):
        check_bags(['/nonexistent/bag'])
    with pytest.raises(BagError):
        check_bags([])


@pytest.mark.skipif(not BAG.is_dir(), reason='bundled bag missing')
def test_schedule_duration_plays_a_slice():
    items = list(schedule([BAG], start_offset_s=5.0, duration_s=10.0))
    assert items[0].offset_s == pytest.approx(0.0, abs=0.05)
    assert items[-1].offset_s == pytest.approx(10.0, abs=0.05)
    assert 280 <= len(items) <= 302  # 30 Hz, about 0.4 % of the frames dropped by the simulated sensor


def test_pacer_delay_shifts_later_frames():
    p = Pacer(10.0)
    assert p.due(100.0, 5.0) == 5.0
    p.delay(0.5)  # held back half a second for a lagging detector
    assert p.due(101.0, 9.0) == pytest.approx(5.6)


@pytest.mark.slow
@pytest.mark.skipif(not BAG.is_dir(), reason='bundled bag missing')
def test_together_merges_bags_by_time_on_one_clock():
    """Two cameras' bags play at once: frames interleave in time order, each keeps its bag index."""
    one = list(schedule([BAG], duration_s=5.0))
    both = list(schedule([BAG, BAG], duration_s=5.0, together=True))
    assert len(both) == 2 * len(one)
    times = [i.bag_time_s for i in both]
    assert times == sorted(times)
    assert {i.bag_index for i in both[:4]} == {0, 1}   # interleaved from the start, not one bag after the other
    assert [i.bag_time_s for i in both if i.bag_index == 1] == [i.bag_time_s for i in one]
    looped = list(schedule([BAG, BAG], start_offset_s=84.0, loop=True, max_loops=2, together=True))
    assert {i.loop for i in looped} == {0, 1}
    assert all(i.offset_s >= 0 for i in looped)


def test_lateness_counts_how_late_frames_went_out():
    from skeleton_source.replay import Lateness

    late = Lateness(max_ms=100)
    assert late.summary() == {'late_ms_p50': None, 'late_ms_p99': None, 'late_ms_max': 0.0}
    for s in [0.0002] * 98 + [0.030, 0.500]:        # 98 on time, one 30 ms late, one beyond the bins
        late.add(s)
    late.add(-0.001)                                 # early (the wait overshot nothing): on time
    assert late.percentile(50) == 1.0 and late.percentile(99) == 31.0
    assert late.summary()['late_ms_max'] == 500.0 and late.percentile(100) == 500.0


def test_restamp_replaces_only_the_header_stamp_of_a_skeletons_bytes():
    from movement_common.bags import SkeletonBagReader, serialize_skeleton
    from skeleton_source.replay import restamp_cdr

    with SkeletonBagReader(BAG) as reader:
        frame = next(iter(reader.frames()))
    raw = frame.raw or serialize_skeleton(frame)
    out = restamp_cdr(raw, 1_797_600_000_123_456_789)
    again = dataclasses.replace(frame, stamp_ns=1_797_600_000_123_456_789)
    assert out == serialize_skeleton(again) and len(out) == len(raw)
    with pytest.raises(ValueError):
        restamp_cdr(b'\x00\x00\x00\x00' + raw[4:], 0)       # big-endian CDR
