"""The replay's back-pressure rules, each on a fake clock (no DDS): hold when ahead, release on the count, timeout
and then no new hold until the count moves, a count that goes back (a restarted detector), the end wait, and the
time held shifting the pacing."""

from __future__ import annotations

import pytest

from skeleton_source.lag_governor import LagGovernor
from skeleton_source.replay import Pacer


class FakeClock:
    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def governor(limit: int = 10, timeout_s: float = 5.0, end_quiet_s: float = 3.0) -> tuple[LagGovernor, FakeClock]:
    clock = FakeClock()
    return LagGovernor(limit, timeout_s, end_quiet_s, clock=clock), clock


def test_no_hold_before_the_detector_reports_nor_within_the_limit_nor_when_disabled():
    gov, _ = governor(limit=10)
    assert not gov.hold(1000).hold             # the detector has not reported: nothing to wait for
    gov.report(0, 10)
    assert not gov.hold(10).hold               # 10 ahead: at the limit, not past it
    off = LagGovernor(0, 5.0, 3.0, clock=FakeClock())
    off.report(0, 500)
    assert not off.enabled and not off.hold(500).hold and not off.end(500).hold
    assert gov.n_holds == 0 and gov.held_s == 0.0


def test_holds_when_ahead_and_goes_on_once_the_count_comes_back_within_the_limit():
    gov, clock = governor(limit=10)
    gov.report(0, 0)
    v = gov.hold(11)
    assert v.hold and v.behind == 11 and v.for_s == 5.0
    clock.t += 1.0
    v = gov.hold(11)
    assert v.hold and v.for_s == pytest.approx(4.0)
    gov.report(1, 11)                           # 10 behind now: within the limit
    clock.t += 0.5
    v = gov.hold(11)
    assert not v.hold and not v.timed_out and v.held_s == pytest.approx(1.5) and v.behind == 10
    assert gov.n_holds == 1 and gov.held_s == pytest.approx(1.5)
    assert gov.behind(11) == 10


def test_a_timeout_goes_on_and_no_new_hold_comes_until_the_count_moves():
    gov, clock = governor(limit=10, timeout_s=5.0)
    gov.report(0, 0)
    assert gov.hold(20).hold
    clock.t += 5.0
    assert gov.hold(20).hold                    # exactly the timeout: still holding
    clock.t += 0.1
    v = gov.hold(20)
    assert not v.hold and v.timed_out and v.behind == 20 and v.held_s == pytest.approx(5.1)
    assert gov.stalled and gov.behind(20) == 0  # the lag is counted afresh from here
    # The same count again (a latched repeat): still no hold, however far ahead the replay gets.
    gov.report(0, 40)
    assert not gov.hold(40).hold and not gov.hold(1000).hold
    assert gov.n_holds == 1
    # The detector counts again: holds resume, its lag counted from the frame where the hold timed out.
    gov.report(5, 40)
    assert not gov.stalled and gov.behind(40) == 15
    assert gov.hold(40).hold


def test_a_count_that_goes_back_is_a_restarted_detector_and_its_lag_starts_afresh():
    gov, _ = governor(limit=10)
    assert not gov.report(100, 105)
    assert gov.behind(105) == 5
    # The detector restarted while 30 more frames went out: they are lost, not queued, so nothing to wait for.
    assert gov.report(0, 135)
    assert gov.behind(135) == 0 and not gov.hold(135).hold
    gov.report(3, 140)
    assert gov.behind(140) == 2
    assert gov.hold(151).hold                  # 11 ahead of the new run's count


def test_time_held_accumulates_and_shifts_the_pacing():
    gov, clock = governor(limit=10)
    pacer = Pacer(10.0)
    assert pacer.due(0.0, clock.t) == 100.0
    gov.report(0, 0)
    for k, wait in enumerate((2.0, 0.5)):
        sent = 11 + 11 * k
        assert gov.hold(sent).hold
        clock.t += wait
        gov.report(sent - 10, sent)
        v = gov.hold(sent)
        assert not v.hold and v.held_s == pytest.approx(wait)
        pacer.delay(v.held_s)                   # as the node does with every released hold
    assert gov.n_holds == 2 and gov.held_s == pytest.approx(2.5)
    # Bag time 1 s at rate 10 was due at 100.1; 2.5 s held later, at 102.6.
    assert pacer.due(1.0, clock.t) == pytest.approx(102.6)


def test_the_end_waits_until_every_frame_is_counted():
    gov, clock = governor(limit=10, timeout_s=30.0)
    gov.report(90, 95)
    assert gov.end(100).hold
    clock.t += 1.0
    gov.report(100, 100)
    v = gov.end(100)
    assert not v.hold and not v.timed_out and v.held_s == pytest.approx(1.0) and gov.end_wait_s == pytest.approx(1.0)


def test_the_end_gives_up_when_the_count_stops_moving_or_at_the_timeout():
    gov, clock = governor(limit=10, timeout_s=30.0, end_quiet_s=3.0)
    gov.report(50, 60)
    assert gov.end(100).hold
    clock.t += 2.0
    gov.report(60, 100)                         # it moved: the quiet time starts again
    clock.t += 2.5
    assert gov.end(100).hold                    # 2.5 s since it moved
    clock.t += 0.6
    v = gov.end(100)
    assert not v.hold and v.timed_out and v.behind == 40 and v.held_s == pytest.approx(5.1)
    # The timeout bounds a count that keeps moving but never arrives.
    slow, clock = governor(limit=10, timeout_s=4.0, end_quiet_s=3.0)
    slow.report(0, 100)
    assert slow.end(100).hold
    for n in range(1, 5):
        clock.t += 1.0
        slow.report(n, 100)
        assert slow.end(100).hold
    clock.t += 0.5
    assert slow.end(100).timed_out


def test_the_end_does_not_wait_for_a_detector_that_never_reported_or_stalled():
    gov, clock = governor(limit=10, timeout_s=1.0)
    assert not gov.end(100).hold
    gov.report(0, 0)
    gov.hold(20)
    clock.t += 1.5
    assert gov.hold(20).timed_out
    assert not gov.end(40).hold and gov.end_wait_s == 0.0


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        LagGovernor(-1, 5.0, 3.0)
    with pytest.raises(ValueError):
        LagGovernor(10, 0.0, 3.0)
    with pytest.raises(ValueError):
        LagGovernor(10, 5.0, 0.0)
