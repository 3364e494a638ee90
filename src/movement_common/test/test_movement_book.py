"""The recognizer's movement book without DDS: buffers per body and movement, held and closed movements,
revisions, out-of-order and untracked samples, idle and crowding eviction, and a restarted detector."""

from __future__ import annotations

import math

import pytest

from movement_common.movement_book import MovementBook


class Points:
    """The points a buffer was fed, refusing a time not after the last (as OnlineMovement does)."""

    def __init__(self) -> None:
        self.t: list[float] = []

    def add(self, t: float, p) -> None:
        if self.t and t <= self.t[-1]:
            raise ValueError('not after the last point')
        self.t.append(t)


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


HAND = (0.1, 0.2, 0.3)


def feed(book: MovementBook, key, t0: float, n: int, dt: float = 0.1):
    """n ACTIVE samples of one movement from t0; the last result."""
    result = None
    for i in range(n):
        result = book.sample(key, True, t0 + i * dt, HAND)
    return result


def test_each_body_and_movement_gets_its_own_buffer():
    book = MovementBook(Points)
    a = feed(book, ('', '1_1', 1), 0.0, 3).buffer
    b = feed(book, ('', '2_2', 1), 0.0, 2).buffer
    c = feed(book, ('kitchen', '1_1', 1), 0.0, 4).buffer
    assert len({id(a), id(b), id(c)}) == 3 and len(book) == 3
    assert (len(a.movement.t), len(b.movement.t), len(c.movement.t)) == (3, 2, 4)


def test_idle_closes_the_movements_up_to_its_number_and_a_new_number_closes_older_ones():
    book = MovementBook(Points)
    feed(book, ('', '1_1', 1), 0.0, 3)
    feed(book, ('', '2_2', 4), 0.0, 3)
    assert book.sample(('', '1_1', 1), False, 0.5, HAND).buffer is None
    assert set(book.open) == {('', '2_2', 4)}
    feed(book, ('', '2_2', 5), 1.0, 2)  # its end sample was lost: movement 4 must not stay open
    assert set(book.open) == {('', '2_2', 5)}


def test_samples_queued_behind_the_segment_open_nothing_and_a_revision_continues_the_buffer():
    book = MovementBook(Points)
    key = ('', '1_1', 1)
    buf = feed(book, key, 0.0, 5).buffer
    book.segment(key)
    assert len(book) == 0 and key in book.held
    book.sample(key, False, 0.6, HAND)
    # The movement goes on (the detector will re-publish it with revision 1): the same buffer, extended.
    again = feed(book, key, 0.8, 3).buffer
    assert again is buf and len(buf.movement.t) == 8
    # A movement whose buffer is gone (held evicted) but whose segment came: its late samples open nothing.
    book.segment(key)
    book.held.clear()
    assert book.sample(key, True, 2.0, HAND).buffer is None and len(book) == 0


def test_out_of_order_and_untracked_samples_add_no_point():
    book = MovementBook(Points)
    key = ('', '1_1', 1)
    buf = feed(book, key, 0.0, 3).buffer
    late = book.sample(key, True, 0.1, HAND)
    assert late.buffer is None and late.fault[0] == 'hand stamp out of order'
    assert book.sample(key, True, 0.5, (math.nan, 0.0, 0.0)).buffer is None
    assert buf.movement.t == [0.0, 0.1, 0.2]


def test_too_many_open_movements_drop_the_longest_untouched_by_the_clock():
    clock = Clock()
    book = MovementBook(Points, max_open=2, clock=clock)
    feed(book, ('', '1_1', 1), 0.0, 2)
    clock.now = 1.0
    feed(book, ('', '2_2', 1), 0.0, 2)
    clock.now = 2.0
    feed(book, ('', '1_1', 1), 0.5, 1)  # touched again: 2_2 is now the longest untouched
    clock.now = 3.0
    result = feed(book, ('', '3_3', 1), 0.0, 1)
    assert result.dropped == [('', '2_2', 1)]
    assert set(book.open) == {('', '1_1', 1), ('', '3_3', 1)}


def test_held_and_closed_records_stay_bounded():
    book = MovementBook(Points, max_open=2)
    for body in range(20):
        key = ('', f'{body}_1', 1)
        feed(book, key, 0.0, 2)
        book.segment(key)
    assert len(book.held) == 2 and len(book.closed) == 8 and len(book.newest) == 8
    assert list(book.held) == [('', '18_1', 1), ('', '19_1', 1)]  # the newest kept


@pytest.mark.parametrize('first_idle', [True, False])
def test_a_restarted_detector_numbering_from_zero_again_starts_the_body_afresh(first_idle):
    """A respawned detector reuses body id 1_1 and counts from 0: its movements 1 and 2 are new movements, not the
    old, recognized 1 and 2 (no partials) nor a continuation of an old held buffer (an old letter's points)."""
    book = MovementBook(Points)
    for number in (1, 2, 3):
        key = ('', '1_1', number)
        feed(book, key, 10.0 * number, 5)
        book.segment(key)
        book.sample(key, False, 10.0 * number + 1.0, HAND)
    feed(book, ('', '1_1', 4), 40.0, 3)  # in progress when the detector was killed
    if first_idle:
        assert book.sample(('', '1_1', 0), False, 60.0, HAND).restarted  # the new detector's first idle sample
    for number in (1, 2, 3):
        key = ('', '1_1', number)
        result = feed(book, key, 60.0 + 10.0 * number, 4)
        assert result.buffer is not None, number  # partials for every new movement
        assert result.buffer.movement.t[0] == pytest.approx(60.0 + 10.0 * number)  # no old points in it
        assert len(result.buffer.movement.t) == 4
        book.segment(key)
        book.sample(key, False, 60.0 + 10.0 * number + 1.0, HAND)
    # One restart, seen at the first sample of the new detector (idle 0, else active 1 below the old 4); the
    # old movement 4 (its end sample never came) is gone.
    assert book.n_restarts == 1
    assert ('', '1_1', 4) not in book.open and ('', '1_1', 4) not in book.held
    assert book.closed[('', '1_1')] == 3


def test_a_restart_forgets_only_that_body():
    book = MovementBook(Points)
    feed(book, ('', '1_1', 3), 0.0, 2)
    feed(book, ('kitchen', '1_1', 3), 0.0, 2)
    assert book.sample(('', '1_1', 0), False, 5.0, HAND).restarted
    assert set(book.open) == {('kitchen', '1_1', 3)}


def test_max_open_must_be_positive():
    with pytest.raises(ValueError, match='max_open'):
        MovementBook(Points, max_open=0)
