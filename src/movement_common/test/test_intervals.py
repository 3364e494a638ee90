from __future__ import annotations

from movement_common.intervals import most_overlapping, overlap


def test_overlap_is_the_shared_length_and_never_negative():
    assert overlap(0.0, 2.0, 1.0, 5.0) == 1.0
    assert overlap(1.0, 5.0, 0.0, 2.0) == 1.0
    assert overlap(0.0, 1.0, 1.0, 2.0) == 0.0  # touching is not overlapping
    assert overlap(0.0, 1.0, 3.0, 4.0) == 0.0
    assert overlap(0.0, 10.0, 2.0, 3.0) == 1.0


def test_most_overlapping_picks_the_largest_overlap_the_first_of_equals_or_none():
    spans = [(0.0, 1.0), (1.5, 4.0), (3.0, 6.0), (10.0, 11.0)]
    assert most_overlapping(2.0, 5.0, spans) == 1  # 2.0 with (1.5, 4.0), 2.0 with (3.0, 6.0): the first
    assert most_overlapping(3.5, 6.0, spans) == 2
    assert most_overlapping(7.0, 9.0, spans) is None
    assert most_overlapping(0.0, 1.0, []) is None
