"""House fusion and the letter gate: one letter per real movement, non-letters rejected, bad inputs survived."""

from __future__ import annotations

import numpy as np
import pytest

from movement_common.fusion import (
    CORRECTION,
    LETTER,
    MOVEMENT_ENDED,
    NO_ANSWER,
    OPEN_GATE,
    RETRACTION,
    Evidence,
    GateConfig,
    HouseFusion,
    LetterGate,
    SegmentInfo,
    View,
    final_letters,
    fuse_offline,
    shape_of,
)
from movement_common.house import HouseModel, make_camera

CLASSES = ('A', 'B', 'C')


def ev(rec: str, cam: str, body: str, mid: int, scores, start: float = 10.0, end: float = 14.0,
       revision: int = 0) -> Evidence:
    s = dict(zip(CLASSES, scores, strict=True))
    label = max(s, key=s.get)
    return Evidence(rec, cam, body, mid, label, s[label], s, start, end, revision)


def letter(cam: str, body: str, mid: int, start: float = 10.0, end: float = 14.0, c: float = 0.95,
           k: int = 0, revision: int = 0) -> list[Evidence]:
    scores = [(1 - c) / 2] * 3
    scores[k] = c
    return [ev(r, cam, body, mid, scores, start, end, revision) for r in ('dmp', 'hmm')]


def judged(events):
    """The judgements among fusion's events (sent or not), without the MOVEMENT_ENDED ones."""
    return [e for e in events if e.kind != MOVEMENT_ENDED]


#: A living room seen by two cameras (front at the origin looking along +x, side at (2, -2) looking along +y)
#: and a kitchen far away, seen by a third camera.
HOUSE = HouseModel({'front': make_camera('front', (0, 0, 1), (0, 0, 0), 'living'),
                    'side': make_camera('side', (2, -2, 1), (0, 0, 90), 'living'),
                    'kitchen': make_camera('kitchen', (20, 0, 1), (0, 0, 180), 'kitchen')},
                   frozenset({frozenset(('front', 'side'))}), 0.5)


def seg(cam: str, body: str, mid: int, at_house=(2.0, 0.0, 1.0), start: float = 10.0, end: float = 14.0,
        revision: int = 0) -> SegmentInfo:
    """A segment of a body standing at ``at_house``, its body position in the camera's own frame."""
    p = HOUSE.cameras[cam].from_house(np.array(at_house, float)) if cam in HOUSE.cameras else (0.0, 0.0, 2.0)
    return SegmentInfo(cam, body, mid, start, end, revision, None, tuple(float(v) for v in p))


def test_two_cameras_sharing_a_view_of_one_writer_give_one_letter_with_both_views():
    out = fuse_offline(letter('front', 'b1', 1) + letter('side', 'b7', 3, 10.05, 14.1), house=HOUSE,
                       segments=[seg('front', 'b1', 1), seg('side', 'b7', 3, (2.2, 0.1, 1.0), 10.05, 14.1)])
    (d,) = final_letters(out)
    assert d.label == 'A' and d.room == 'living' and np.allclose(d.position, (2.1, 0.05, 1.0))
    assert sorted(v[0] for v in d.views) == ['front', 'side'] and len(d.evidence) == 4
    assert [e.kind for e in out].count(MOVEMENT_ENDED) == 1 and [e.kind for e in out].count(LETTER) == 1


def test_without_a_house_file_every_camera_is_its_own_room_and_nothing_is_merged():
    out = fuse_offline(letter('front', 'b1', 1) + letter('side', 'b7', 3, 10.05, 14.1),
                       segments=[seg('front', 'b1', 1), seg('side', 'b7', 3, (2.2, 0.1, 1.0), 10.05, 14.1)])
    letters = final_letters(out)
    assert sorted((d.camera, d.room) for d in letters) == [('front', 'front'), ('side', 'side')]
    assert all(d.position is None for d in letters)


def test_two_people_far_apart_seen_by_cameras_sharing_a_view_are_two_letters():
    out = fuse_offline(letter('front', 'b1', 1) + letter('side', 'b7', 3, 10.05, 14.1, k=1), house=HOUSE,
                       segments=[seg('front', 'b1', 1), seg('side', 'b7', 3, (2.0, 1.5, 1.0), 10.05, 14.1)])
    assert sorted((d.camera, d.label) for d in final_letters(out)) == [('front', 'A'), ('side', 'B')]


def test_thirteen_rooms_writing_at_once_with_one_body_id_are_thirteen_letters_each_in_its_room():
    """Each room's tracker calls its writer body 1; all write at overlapping times; nobody shares a view."""
    cams = {f'room_{k}': make_camera(f'room_{k}', (10.0 * k, 0, 1), (0, 0, 0), f'room {k}') for k in range(13)}
    house = HouseModel(cams, frozenset(), 0.6)
    evidence, segments = [], []
    for k, name in enumerate(cams):
        start = 10.0 + 0.1 * k
        evidence += letter(name, '1_1', 1, start, start + 3.0, k=k % 3)
        p = cams[name].from_house(np.array([10.0 * k + 2.0, 0.0, 1.0]))
        segments.append(SegmentInfo(name, '1_1', 1, start, start + 3.0, 0, None, tuple(p)))
    letters = final_letters(fuse_offline(evidence, house=house, segments=segments))
    assert len(letters) == 13
    assert sorted(d.room for d in letters) == sorted(f'room {k}' for k in range(13))
    assert [d.label for d in sorted(letters, key=lambda d: int(d.camera[5:]))] == [CLASSES[k % 3] for k in range(13)]
    assert len({d.event_id for d in letters}) == 13


def test_the_same_body_id_in_two_rooms_at_the_same_time_is_never_merged_even_without_positions():
    out = fuse_offline(letter('front', '1_1', 1) + letter('kitchen', '1_1', 1, k=1), house=HOUSE)
    assert sorted(d.label for d in final_letters(out)) == ['A', 'B']


def test_two_bodies_of_one_camera_at_the_same_time_are_two_letters():
    out = fuse_offline(letter('front', 'b1', 1) + letter('front', 'b2', 1, 10.2, 14.2))
    assert len(out) == 2 and all(d.accepted for d in out)
    assert {d.body_id for d in out} == {'b1', 'b2'}


def test_the_same_body_id_on_two_cameras_is_not_confused_when_the_times_differ():
    out = fuse_offline(letter('front', 'b1', 1, 10, 14) + letter('side', 'b1', 1, 30, 34))
    assert len(out) == 2 and [d.camera for d in out] == ['front', 'side']


def test_successive_letters_of_one_body_stay_apart():
    out = fuse_offline(letter('front', 'b1', 1, 10, 14) + letter('front', 'b1', 2, 14.5, 18))
    assert len(out) == 2


def test_low_confidence_is_rejected_and_says_why():
    (d,) = judged(fuse_offline([ev('dmp', 'c', 'b', 1, (0.3, 0.35, 0.35)), ev('hmm', 'c', 'b', 1, (0.2, 0.5, 0.3))]))
    assert not d.accepted and 'confidence' in d.reason


def test_disagreement_rejects_even_when_confident_on_average():
    evs = [ev('dmp', 'c', 'b', 1, (0.98, 0.01, 0.01)), ev('hmm', 'c', 'b', 1, (0.4, 0.59, 0.01))]
    (d,) = judged(fuse_offline(evs, config=GateConfig(min_confidence=0.5, min_each=0.0)))
    assert d.label == 'A' and not d.accepted and 'hmm says B' in d.reason
    (d,) = judged(fuse_offline(evs, config=GateConfig(min_confidence=0.5, min_each=0.0, require_agreement=False)))
    assert d.accepted


def test_shape_tests_reject_a_reach_that_the_recognizers_liked():
    t = np.linspace(0, 2, 60)
    reach = np.column_stack([0.02 * t, 0.05 * t, -0.3 - 0.25 * t])     # straight forward: depth, no letter
    written = np.column_stack([0.2 * np.sin(3 * t), 0.2 * np.cos(3 * t), np.full_like(t, -0.35)])
    view = View('c', 'b', 1, {e.recognizer: e for e in letter('c', 'b', 1)})
    view.shape = shape_of(t, reach)
    assert not LetterGate().judge([view]).accepted
    view.shape = shape_of(t, written)
    assert LetterGate().judge([view]).accepted
    assert LetterGate(OPEN_GATE).judge([View('c', 'b', 1, view.evidence, shape_of(t, reach))]).accepted


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError):
        GateConfig(min_confidence=1.5)
    with pytest.raises(ValueError):
        GateConfig(min_iou=0.0)
    with pytest.raises(ValueError):
        LetterGate().judge([])


def test_the_letter_goes_out_when_the_last_final_is_in_and_movement_ended_at_the_segment():
    f = HouseFusion()
    a, b = letter('front', 'b1', 1)
    f.add_segment(seg('front', 'b1', 1), now=0.0)
    (ended,) = f.poll(0.0)
    assert ended.kind == MOVEMENT_ENDED and ended.camera == 'front' and ended.event_id and ended.label == ''
    f.add(a, now=0.004)
    assert f.poll(0.004) == []                     # the HMM is alive and not late yet
    f.add(b, now=0.006)
    (d,) = f.poll(0.006)                           # no hold: decided on the last final itself
    assert d.kind == LETTER and d.event_id == ended.event_id and d.decided_at == 0.006 and f.pending == 0


def test_a_dead_recognizer_costs_at_most_a_tenth_of_a_second_then_nothing():
    f = HouseFusion()
    f.add_segment(seg('front', 'b1', 1), 0.0)
    f.add(letter('front', 'b1', 1)[0], 0.003)      # the HMM never answers
    assert judged(f.poll(0.05)) == []
    (d,) = judged(f.poll(0.1))
    assert d.kind == LETTER and d.label == 'A' and len(d.evidence) == 1 and f.n_missed['hmm'] == 1
    f.add_segment(seg('front', 'b1', 2, start=20, end=23), 30.0)
    f.add(letter('front', 'b1', 2, 20, 23)[0], 30.003)
    assert judged(f.poll(30.05)) == []              # one miss may be a movement it skipped: waited for again
    assert len(judged(f.poll(30.1))) == 1
    f.add_segment(seg('front', 'b1', 4, start=25, end=28), 35.0)
    f.add(letter('front', 'b1', 4, 25, 28)[0], 35.003)
    (d,) = judged(f.poll(35.003))                   # it missed its last two answers: nobody waits for it now
    assert d.kind == LETTER
    f.set_present('dmp', False)                     # no publisher left: not waited for either
    f.heard('hmm')
    f.add_segment(seg('front', 'b1', 3, start=40, end=43), 50.0)
    f.add(letter('front', 'b1', 3, 40, 43)[1], 50.002)
    assert [e.kind for e in judged(f.poll(50.002))] == [LETTER]


def test_the_wait_for_a_recognizer_follows_its_own_answer_times():
    f = HouseFusion()
    for k in range(5):
        f.add_segment(seg('front', 'b1', k + 1, start=10 * k, end=10 * k + 3), 10.0 * k)
        for e in letter('front', 'b1', k + 1, 10 * k, 10 * k + 3):
            f.add(e, 10.0 * k + 0.004)
        f.poll(10.0 * k + 0.004)
    assert f.answer_wait_s('hmm') == pytest.approx(0.03)    # 3 x 4 ms, at least 30 ms
    f.add_segment(seg('front', 'b1', 9, start=90, end=93), 100.0)
    f.add(letter('front', 'b1', 9, 90, 93)[0], 100.004)
    assert judged(f.poll(100.02)) == [] and len(judged(f.poll(100.031))) == 1


def test_an_open_movement_of_a_nearby_body_on_a_camera_sharing_the_view_holds_the_decision():
    f = HouseFusion(house=HOUSE, open_wait_s=0.3)
    f.add_activity('side', 'b7', 3, True, 13.9)         # the side camera still sees the movement going on
    f.add_activity('kitchen', 'b2', 1, True, 13.9)      # the kitchen does not share the view: irrelevant
    f.add_segment(seg('front', 'b1', 1), 14.0)
    for e in letter('front', 'b1', 1):
        f.add(e, 14.005)
    assert judged(f.poll(14.005)) == []
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.05, 14.1), 14.1)
    for e in letter('side', 'b7', 3, 10.05, 14.1):
        f.add(e, 14.105)
    (d,) = judged(f.poll(14.105))
    assert d.kind == LETTER and len(d.views) == 2
    # Bounded: a camera whose movement stays open does not hold the letter longer than open_wait_s.
    f.add_activity('side', 'b7', 4, True, 22.9)
    f.add_segment(seg('front', 'b1', 2, start=20, end=23), 23.0)
    for e in letter('front', 'b1', 2, 20, 23):
        f.add(e, 23.005)
    assert judged(f.poll(23.005)) == [] and judged(f.poll(23.2)) == []
    assert [e.kind for e in judged(f.poll(23.31))] == [LETTER]
    # A movement whose samples stopped (its detector died) holds nobody back.
    f.add_activity('side', 'b7', 5, True, 30.0)
    f.add_segment(seg('front', 'b1', 3, start=29, end=31.5), 31.5)
    for e in letter('front', 'b1', 3, 29, 31.5):
        f.add(e, 31.505)
    assert [e.kind for e in judged(f.poll(31.505))] == [LETTER]


def test_a_view_whose_answers_came_before_its_segment_still_joins_the_other_camera():
    f = HouseFusion(house=HOUSE)
    f.add_segment(seg('front', 'b1', 1), 14.0)
    side = letter('side', 'b7', 3, 10.05, 14.1)
    f.add(side[0], 14.002)                          # the side camera's DMP answer before the side segment
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.05, 14.1), 14.003)
    for e in [*letter('front', 'b1', 1), side[1]]:
        f.add(e, 14.005)
    (d,) = judged(f.poll(14.005))
    assert d.kind == LETTER and len(d.views) == 2 and len(d.evidence) == 4


def test_a_later_view_of_another_camera_joins_the_decided_letter_not_a_second_one():
    f = HouseFusion(house=HOUSE)
    f.add_segment(seg('front', 'b1', 1), 14.0)
    for e in letter('front', 'b1', 1):
        f.add(e, 14.005)
    events = f.poll(14.005)
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.05, 14.1), 15.0)
    for e in letter('side', 'b7', 3, 10.05, 14.1):
        f.add(e, 15.005)
    events += f.poll(15.005)
    assert [e.kind for e in events] == [MOVEMENT_ENDED, LETTER, -1]      # judged again, unchanged: nothing sent
    assert len(events[-1].views) == 2


def test_a_higher_revision_replaces_the_evidence_and_a_changed_letter_is_corrected_or_retracted():
    f = HouseFusion()
    f.add_segment(seg('front', 'b1', 1, end=13.0), 13.0)
    for e in letter('front', 'b1', 1, 10, 13):
        f.add(e, 13.005)
    first = judged(f.poll(13.005))[0]
    assert first.kind == LETTER and first.label == 'A' and first.revision == 0
    f.add_segment(seg('front', 'b1', 1, end=14.0, revision=1), 14.0)       # the movement went on
    assert 'revision 0' in f.add(letter('front', 'b1', 1, 10, 13)[1], 14.001) and f.n_late == 1
    for e in letter('front', 'b1', 1, 10, 14, k=1, revision=1):
        f.add(e, 14.005)
    (corr,) = judged(f.poll(14.005))
    assert corr.kind == CORRECTION and corr.label == 'B' and corr.event_id == first.event_id and corr.revision == 1
    f.add_segment(seg('front', 'b1', 1, end=15.0, revision=2), 15.0)
    for e in letter('front', 'b1', 1, 10, 15, c=0.34, revision=2):       # now nobody is sure: no letter
        f.add(e, 15.005)
    (ret,) = judged(f.poll(15.005))
    assert ret.kind == RETRACTION and ret.label == 'B' and ret.event_id == first.event_id
    assert final_letters([first, corr, ret]) == []


def test_late_and_duplicate_answers_are_counted_not_new_letters():
    f = HouseFusion(keep_s=1.0)
    a, b = letter('front', 'b1', 1)
    f.add(a, 0.0)
    assert 'second answer' in f.add(a, 0.0) and f.n_duplicate == 1
    f.add(b, 0.0)
    assert len(judged(f.poll(0.0))) == 1
    assert judged(f.poll(2.0)) == []                     # forgotten after keep_s
    assert 'late' in f.add(b, 2.0) and f.n_late == 1 and f.poll(3.0) == []


def test_with_segments_expected_answers_that_came_first_wait_for_where_the_body_stood():
    """DDS gives no order between the detector's topic and the recognizers': a view answered before its segment
    arrived waits for it (at most the answer timeout), so it can still join the other camera's view."""
    def run(expect: bool):
        f = HouseFusion(house=HOUSE, expect_segments=expect)
        for e in letter('front', 'b1', 1):
            f.add(e, 14.001)
        out = judged(f.poll(14.002))
        f.add_segment(seg('front', 'b1', 1), 14.003)
        f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.05, 14.1), 14.003)
        for e in letter('side', 'b7', 3, 10.05, 14.1):
            f.add(e, 14.005)
        return out + judged(f.poll(14.005))
    (d,) = run(True)
    assert d.kind == LETTER and len(d.views) == 2
    early = run(False)
    assert early[0].kind == LETTER and len(early[0].views) == 1          # sent before the segments said where
    f = HouseFusion(expect_segments=True)
    for e in letter('front', 'b1', 1):
        f.add(e, 0.0)
    assert judged(f.poll(0.05)) == [] and len(judged(f.poll(0.1))) == 1     # a segment that never comes: bounded


def test_a_letter_sent_before_its_segment_showed_it_was_another_cameras_movement_is_retracted():
    f = HouseFusion(house=HOUSE, expect_segments=True)
    f.add_segment(seg('front', 'b1', 1), 14.0)
    for e in [*letter('front', 'b1', 1), *letter('side', 'b7', 3, 10.05, 14.1)]:
        f.add(e, 14.005)
    events = judged(f.poll(14.2))          # the side segment is late beyond the wait: two letters went out
    assert [e.kind for e in events] == [LETTER, LETTER]
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.05, 14.1), 14.3)
    later = judged(f.poll(14.3))
    side = next(e for e in events if e.camera == 'side')
    assert (later[0].kind, later[0].event_id) == (RETRACTION, side.event_id)
    assert len(final_letters(events + later)) == 1 and len(later[-1].views) == 2


def _unknown(e: Evidence) -> Evidence:
    """The same answer labelled unknown by its recognizer (open set: scores kept)."""
    return Evidence(e.recognizer, e.camera, e.body_id, e.movement_id, 'unknown', e.confidence, e.scores,
                    e.start_s, e.end_s)


def test_a_movement_a_recognizer_calls_unknown_is_no_letter_though_its_scores_agree():
    dmp, hmm = letter('front', 'b1', 1, c=0.97)
    out = judged(fuse_offline([_unknown(dmp), hmm]))
    assert len(out) == 1 and not out[0].accepted
    assert 'unknown' in out[0].reason and out[0].label == 'A'
    assert judged(fuse_offline([dmp, hmm]))[0].accepted


def test_open_set_all_needs_every_recognizer_unknown_and_off_ignores_it():
    dmp, hmm = letter('front', 'b1', 1, c=0.97)
    every = GateConfig(open_set='all')
    assert judged(fuse_offline([_unknown(dmp), hmm], config=every))[0].accepted
    assert not judged(fuse_offline([_unknown(dmp), _unknown(hmm)], config=every))[0].accepted
    assert judged(fuse_offline([_unknown(dmp), _unknown(hmm)], config=GateConfig(open_set='off')))[0].accepted
    assert judged(fuse_offline([_unknown(dmp), _unknown(hmm)], config=OPEN_GATE))[0].accepted
    with pytest.raises(ValueError):
        GateConfig(open_set='some')


def test_a_letter_one_camera_cut_in_two_is_one_letter_with_the_other_cameras_view():
    """The side camera's detector cut one stroke in two (pieces 10-12 s and 13.3-14.7 s, IoUs with the front's
    10-14.6 s of 0.43 and 0.27); each piece looks like another class. A robot gets one LETTER (a CORRECTION at
    most), never a second LETTER for the second piece, and one MOVEMENT_ENDED."""
    f = HouseFusion(house=HOUSE, open_wait_s=0.3)
    events = []
    f.add_activity('front', 'b1', 1, True, 11.9)             # the front camera still sees the movement going on
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.0, 12.0), 12.0)
    for e in letter('side', 'b7', 3, 10.0, 12.0, k=1):
        f.add(e, 12.005)
    events += f.poll(12.005) + f.poll(12.4)                  # bounded wait for the open front movement
    f.add_activity('front', 'b1', 1, True, 14.5)
    f.add_activity('side', 'b7', 4, True, 14.5)
    f.add_segment(seg('front', 'b1', 1, (2.0, 0.0, 1.0), 10.0, 14.6), 14.6)
    for e in letter('front', 'b1', 1, 10.0, 14.6):
        f.add(e, 14.605)
    events += f.poll(14.605)
    f.add_segment(seg('side', 'b7', 4, (2.1, 0.0, 1.0), 13.3, 14.7), 14.7)
    for e in letter('side', 'b7', 4, 13.3, 14.7, k=2):
        f.add(e, 14.705)
    events += f.poll(14.705) + f.poll(20.0)
    kinds = [e.kind for e in events]
    assert kinds.count(LETTER) == 1 and kinds.count(MOVEMENT_ENDED) == 1 and kinds.count(CORRECTION) <= 1
    (kept,) = final_letters(events)
    assert kept.label == 'A' and len(kept.views) == 3
    # Offline, in sensor order, the same: one letter, the front's.
    offline = [*letter('side', 'b7', 3, 10.0, 12.0, k=1), *letter('front', 'b1', 1, 10.0, 14.6),
               *letter('side', 'b7', 4, 13.3, 14.7, k=2)]
    segments = [seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.0, 12.0), seg('front', 'b1', 1, (2.0, 0.0, 1.0), 10.0, 14.6),
                seg('side', 'b7', 4, (2.1, 0.0, 1.0), 13.3, 14.7)]
    (kept,) = final_letters(fuse_offline(offline, house=HOUSE, segments=segments))
    assert kept.label == 'A'


def test_pieces_of_one_camera_join_only_for_the_same_body_and_never_without_another_cameras_view():
    """Two bodies of one camera are two people even inside another camera's movement; without a second camera
    spanning them, one camera's successive movements stay two (the detector's cut is all there is)."""
    front = letter('front', 'b1', 1, 10.0, 14.6)
    side_a = letter('side', 'b7', 3, 10.0, 12.0, k=1)
    side_b = letter('side', 'b8', 1, 12.5, 14.5, k=2)        # another body id (a tracker's re-acquisition?) nearby
    segments = [seg('front', 'b1', 1, (2.0, 0.0, 1.0), 10.0, 14.6), seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.0, 12.0),
                seg('side', 'b8', 1, (2.2, 0.35, 1.0), 12.5, 14.5)]
    writer, other = sorted(final_letters(fuse_offline([*front, *side_a, *side_b], house=HOUSE, segments=segments)),
                           key=lambda d: d.label)
    assert (writer.label, sorted(writer.views)) == ('A', [('front', 'b1', 1), ('side', 'b7', 3)])
    assert (other.label, other.views) == ('C', [('side', 'b8', 1)])
    alone = [*letter('side', 'b7', 3, 10.0, 12.0, k=1), *letter('side', 'b7', 4, 13.3, 14.7, k=2)]
    segments = [seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.0, 12.0), seg('side', 'b7', 4, (2.1, 0.0, 1.0), 13.3, 14.7)]
    assert [d.label for d in final_letters(fuse_offline(alone, house=HOUSE, segments=segments))] == ['B', 'C']


def test_both_pieces_of_a_cut_movement_before_the_view_spanning_them_are_one_letter():
    """Both of the side camera's pieces arrive before the front camera's view that spans them (each piece its own
    group at first): that view joins them into one movement; the robot keeps its first LETTER's event id and gets
    a CORRECTION at most, never a second LETTER."""
    f = HouseFusion(house=HOUSE, open_wait_s=0.3)
    events = []
    f.add_activity('front', 'b1', 1, True, 11.9)
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.0, 12.0), 12.0)
    for e in letter('side', 'b7', 3, 10.0, 12.0, k=1):
        f.add(e, 12.005)
    events += f.poll(12.005) + f.poll(12.4)                  # the first piece alone, after the bounded wait
    f.add_activity('front', 'b1', 1, True, 14.65)
    f.add_segment(seg('side', 'b7', 4, (2.1, 0.0, 1.0), 13.3, 14.7), 14.7)
    for e in letter('side', 'b7', 4, 13.3, 14.7, k=2):
        f.add(e, 14.705)
    events += f.poll(14.705)                                 # waits: the front camera's movement is still open
    f.add_segment(seg('front', 'b1', 1, (2.0, 0.0, 1.0), 10.0, 14.72), 14.72)
    for e in letter('front', 'b1', 1, 10.0, 14.72):
        f.add(e, 14.725)
    events += f.poll(14.725) + f.poll(20.0)
    kinds = [e.kind for e in events]
    first = next(e for e in events if e.kind == LETTER)
    assert kinds.count(LETTER) == 1 and kinds.count(CORRECTION) <= 1
    (kept,) = final_letters(events)
    assert kept.label == 'A' and kept.event_id == first.event_id and len(kept.views) == 3 and f.pending == 0


def test_waits_of_a_two_camera_letter_stay_bounded_a_dead_recognizer_and_a_next_movement():
    """A two-camera letter whose HMM is dead goes out 0.1 s after its last view came, not later; one whose writer
    starts a next movement on one of its cameras (maybe the rest of a cut stroke) waits at most open_wait_s."""
    f = HouseFusion(house=HOUSE, open_wait_s=0.3)
    f.add_segment(seg('front', 'b1', 1), 14.0)
    f.add(letter('front', 'b1', 1)[0], 14.003)
    f.add_segment(seg('side', 'b7', 3, (2.1, 0.0, 1.0), 10.05, 14.05), 14.05)
    f.add(letter('side', 'b7', 3, 10.05, 14.05)[0], 14.053)
    assert judged(f.poll(14.149)) == []
    (d,) = judged(f.poll(14.151))
    assert d.kind == LETTER and len(d.views) == 2 and f.n_missed['hmm'] == 2
    f.heard('hmm')
    f.add_segment(seg('front', 'b1', 2, start=20, end=24), 24.0)
    f.add_segment(seg('side', 'b7', 4, (2.1, 0.0, 1.0), 20.0, 24.0), 24.0)
    f.add_activity('side', 'b7', 5, True, 24.01)                  # the writer moves again, seen from the side
    for e in [*letter('front', 'b1', 2, 20, 24), *letter('side', 'b7', 4, 20, 24)]:
        f.add(e, 24.02)
    assert judged(f.poll(24.02)) == [] and judged(f.poll(24.3)) == []
    assert [e.kind for e in judged(f.poll(24.32))] == [LETTER]


# -- revisions faster than answers (the demo at rate 10: a revision 0.1 s of sensor time = 10 ms after the first
#    segment, before that segment's finals) -------------------------------------------------------------------
def test_answers_overtaken_by_the_next_revision_still_make_the_letter_when_its_own_never_come():
    """Revision 1's segment comes before revision 0's answers; revision 1's answers never come (the recognizers
    restarted, or missed it): revision 0's answers are the movement's letter, not dropped as late."""
    f = HouseFusion(expect_segments=True, answer_timeout_s=0.09)
    f.add_segment(seg('front', 'b1', 1, end=13.0), 0.0)
    f.add_segment(seg('front', 'b1', 1, end=13.1, revision=1), 0.010)
    assert [f.add(e, t) for e, t in zip(letter('front', 'b1', 1, 10, 13), (0.012, 0.018), strict=True)] == ['', '']
    assert judged(f.poll(0.05)) == []                 # revision 1's answers are waited for first
    (d,) = judged(f.poll(0.101))
    assert d.kind == LETTER and d.label == 'A' and d.revision == 0 and {e.revision for e in d.evidence} == {0}
    assert f.n_superseded == 2 and f.n_late == 0
    assert judged(f.poll(200.0)) == [] and f.pending == 0


def test_the_newest_revisions_answers_decide_when_they_come_and_the_superseded_ones_are_not_mixed_in():
    f = HouseFusion(expect_segments=True, answer_timeout_s=0.09)
    f.add_segment(seg('front', 'b1', 1, end=13.0), 0.0)
    f.add_segment(seg('front', 'b1', 1, end=13.1, revision=1), 0.010)
    for e, t in zip(letter('front', 'b1', 1, 10, 13), (0.012, 0.018), strict=True):   # revision 0: A
        assert f.add(e, t) == ''                      # kept (superseded), not bad input
    assert judged(f.poll(0.02)) == [] and f.n_superseded == 2
    dmp1, hmm1 = letter('front', 'b1', 1, 10, 13.1, k=1, revision=1)                  # revision 1: B
    f.add(dmp1, 0.025)
    assert judged(f.poll(0.025)) == []                # hmm's revision 1 answer is still owed
    f.add(hmm1, 0.04)
    (d,) = judged(f.poll(0.04))
    assert d.kind == LETTER and d.label == 'B' and d.revision == 1 and {e.revision for e in d.evidence} == {1}
    # A superseded answer later still (an older revision than the kept ones' newest) changes nothing.
    assert 'revision 0' in f.add(letter('front', 'b1', 1, 10, 13)[0], 0.05) and judged(f.poll(0.05)) == []


def test_a_letter_sent_on_revision_0_is_not_sent_again_and_its_revision_without_answers_is_forgotten():
    f = HouseFusion(expect_segments=True, answer_timeout_s=0.09, keep_s=1.0)
    f.add_segment(seg('front', 'b1', 1, end=13.0), 0.0)
    for e in letter('front', 'b1', 1, 10, 13):
        f.add(e, 0.01)
    (first,) = judged(f.poll(0.01))
    f.add_segment(seg('front', 'b1', 1, end=13.1, revision=1), 0.1)   # no answer for revision 1 ever comes
    events = judged(f.poll(0.15) + f.poll(0.3))
    assert first.kind == LETTER and [e.kind for e in events] == [-1] and events[0].label == 'A'  # unchanged
    assert f.poll(5.0) == [] and f.pending == 0 and not f._groups   # decided, so forgotten after keep_s


def test_a_movement_no_recognizer_answers_is_decided_and_forgotten_and_a_late_answer_still_counts():
    f = HouseFusion(expect_segments=True, answer_timeout_s=0.09, keep_s=1.0)
    f.add_segment(seg('front', 'b1', 1), 0.0)
    (gone,) = judged(f.poll(0.2))
    assert gone.kind == -1 and gone.reason == NO_ANSWER and f.pending == 0 and f.n_unanswered == 1
    assert f.n_missed == {'dmp': 0, 'hmm': 0}           # a skipped movement makes nobody dead
    for e in letter('front', 'b1', 1):                   # slower than every wait, within keep_s
        f.add(e, 0.5)
    assert [e.kind for e in judged(f.poll(0.5))] == [LETTER]
    f.add_segment(seg('front', 'b1', 2, start=20, end=24), 0.6)
    assert judged(f.poll(10.0, flush=True))[-1].reason == NO_ANSWER   # flush: no 'nothing to judge'


def rate10_order(seed: int, n: int = 60, lost_every: int = 7):
    """A demo-like event order at rate 10 (wall seconds): each movement has 1-3 revisions 10 ms apart (0.1 s of
    sensor time), each recognizer answers every revision in order after 3-40 ms of work (a queue: never before its
    previous answer), and every ``lost_every``-th movement's newest revision gets no answer from one recognizer or
    from both. Letters' labels change with the revision (the first may be judged on part of the shape).

    Returns the inputs (time, kind, item) and per movement the label a robot must end with."""
    rng = np.random.default_rng(seed)
    inputs, want = [], {}
    free = {'dmp': 0.0, 'hmm': 0.0}
    for m in range(1, n + 1):
        t0 = 3.0 * m
        revisions = int(rng.integers(1, 4))
        labels = [int(rng.integers(0, 3)) for _ in range(revisions)]
        lost = set() if m % lost_every else ({'dmp', 'hmm'} if m % 2 else {'hmm'})
        for r in range(revisions):
            at = t0 + 0.01 * r
            inputs.append((at, 0, seg('front', 'b1', m, start=10.0 * m, end=10.0 * m + 2 + 0.1 * r, revision=r)))
            for e in letter('front', 'b1', m, 10.0 * m, 10.0 * m + 2 + 0.1 * r, k=labels[r], revision=r):
                free[e.recognizer] = max(free[e.recognizer], at) + float(rng.uniform(0.003, 0.04))
                if r == revisions - 1 and e.recognizer in lost:
                    continue
                inputs.append((free[e.recognizer], 1, e))
        # Lost answers: the newest revision answered by a recognizer is what counts (both lost: the one before).
        answered = revisions - 1 if lost != {'dmp', 'hmm'} else revisions - 2
        want[m] = CLASSES[labels[answered]] if answered >= 0 else None
    return sorted(inputs, key=lambda x: (x[0], x[1])), want


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_revisions_faster_than_answers_lose_no_letter_and_send_none_twice(seed):
    """The demo's order at rate 10 (revisions overtaking their answers), fed to fusion as the node does (poll after
    every input and every 10 ms): each movement gets one LETTER, the robot ends with the newest answered
    revision's label (corrections rule), nothing is pending after the answers' time."""
    inputs, want = rate10_order(seed)
    f = HouseFusion(expect_segments=True, answer_timeout_s=0.09, id_prefix='r10')
    events, clock = [], 0.0
    for now, kind, item in inputs:
        while clock + 0.01 < now:
            clock += 0.01
            events += f.poll(clock)
        (f.add_segment if kind == 0 else f.add)(item, now)
        events += f.poll(now)
    events += f.poll(inputs[-1][0] + 1.0)
    assert f.pending == 0
    letters = [e for e in events if e.kind == LETTER]
    per_movement = [e.views[0][2] for e in letters]
    assert sorted(per_movement) == sorted(m for m, label in want.items() if label is not None)   # once each
    kept = {d.views[0][2]: d.label for d in final_letters(events)}
    assert kept == {m: label for m, label in want.items() if label is not None}
