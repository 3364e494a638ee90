"""Input health judged per period: levels follow their causes and clear with them."""

from __future__ import annotations

from movement_common.stream_health import OK, STALE, WARN, GapCounter, InputHealth, StreamHealth

P = 1 / 30


def _health() -> StreamHealth:
    return StreamHealth([InputHealth('skeleton', stale_after_s=2.0, count_gaps=True),
                         InputHealth('segments', max_lag_s=None)], started=0.0)


def _feed(h: StreamHealth, wall0: float, n: int, lag: float = 0.01, t0: float = 100.0, skip: int = 0) -> float:
    """n frames at 30 Hz from wall0 (clock = wall + 100), stamps ``lag`` behind; every ``skip``-th frame lost."""
    for k in range(n):
        if skip and k % skip == skip - 1:
            continue
        wall = wall0 + k * P
        h.seen('skeleton', wall, t0 + wall, t0 + wall - lag, 'cam')
    return wall0 + n * P


def test_a_lag_warns_in_its_period_and_clears_after_it():
    h = _health()
    w = _feed(h, 0.0, 30, lag=5.01)
    level, causes, _ = h.judge(w)
    assert level == WARN and causes == ['skeleton lag 5.01 s']
    w = _feed(h, w, 30)
    assert h.judge(w)[:2] == (OK, [])


def test_silence_is_stale_for_a_stream_and_not_for_an_event_input():
    h = _health()
    assert h.judge(1.0)[0] == OK                       # 1 s after the start: not yet
    level, causes, _ = h.judge(2.5)
    assert level == STALE and causes == ['no skeleton since the start (2 s)']
    w = _feed(h, 3.0, 30, lag=5.0)
    h.seen('segments', w, 200.0, 150.0)               # a movement's end, long ago: no lag judged
    assert h.judge(w)[1] == ['skeleton lag 5.00 s']
    level, causes, _ = h.judge(w + 3.0)
    assert level == STALE and causes == ['no skeleton for 3 s']   # and the lag of the last period is gone


def test_future_stamps_are_flagged_not_taken_for_a_small_lag():
    h = _health()
    w = _feed(h, 0.0, 10, lag=-3600.0)
    level, causes, values = h.judge(w)
    assert level == WARN and causes == ['10 skeleton stamps up to 3600.0 s in the future']
    assert values['skeleton future stamps'] == 10 and values['skeleton late stamps'] == 0


def test_dropped_frames_are_counted_from_the_stamps_per_camera():
    h = _health()
    w = _feed(h, 0.0, 60)
    assert h.judge(w)[0] == OK
    w = _feed(h, w, 60, skip=3)                        # every third frame lost: 20 of 60, the last one ...
    level, causes, values = h.judge(w)
    assert level == WARN and causes == ['19 skeleton frames dropped'] and values['skeleton dropped frames'] == 19
    assert abs(float(values['skeleton sensor period (s)']) - P) < 1e-3
    w = _feed(h, w, 30)                                # ... seen when the next frame comes
    level, causes, values = h.judge(w)
    assert causes == ['1 skeleton frames dropped'] and values['skeleton dropped frames'] == 20


def test_a_gap_longer_than_max_gap_is_silence_and_bodies_of_one_frame_are_one_frame():
    g = GapCounter(max_gap_s=1.0)
    for k in range(20):
        g.add(k * P)
        g.add(k * P)                                   # a second body in the same frame
    assert g.dropped == 0 and abs(g.period_s - P) < 1e-9
    assert g.add(19 * P + 5.0) == 0                    # nobody in view for 5 s
    assert g.add(19 * P + 5.0 + 4 * P) == 3
    assert g.add(3600.0) == 0 and g.add(10.0) == 0    # an hour ahead, then back: a new time base ...
    assert g.add(10.0 + 3 * P) == 2                    # ... whose gaps count again


def test_no_stamp_is_judged_before_the_clock_runs():
    h = _health()
    h.seen('skeleton', 0.1, 0.0, 1e9, 'cam')           # sim time before the first /clock
    level, _, values = h.judge(0.5)
    assert level == OK and values['stamps not checked (clock at zero)'] == 1
