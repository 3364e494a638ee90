"""House fusion and the letter gate: one letter per real movement, non-letters rejected, bad inputs survived."""

from __future__ import annotations

import numpy as np
import pytest

from movement_common.fusion import (
    OPEN_GATE,
    Evidence,
    GateConfig,
    HouseFusion,
    LetterGate,
    View,
    fuse_offline,
    shape_of,
)

CLASSES = ('A', 'B', 'C')


def ev(rec: str, cam: str, body: str, mid: int, scores, start: float = 10.0, end: float = 14.0) -> Evidence:
    s = dict(zip(CLASSES, scores, strict=True))
    label = max(s, key=s.get)
    return Evidence(rec, cam, body, mid, label, s[label], s, start, end)


def letter(cam: str, body: str, mid: int, start: float = 10.0, end: float = 14.0, c: float = 0.95) -> list[Evidence]:
    rest = (1 - c) / 2
    return [ev(r, cam, body, mid, (c, rest, rest), start, end) for r in ('dmp', 'hmm')]


def test_two_cameras_seeing_one_letter_give_one_decision_with_both_views():
    out = fuse_offline(letter('front', 'b1', 1) + letter('side', 'b7', 3, 10.05, 14.1))
    assert len(out) == 1 and out[0].accepted and out[0].label == 'A'
    assert sorted(v[0] for v in out[0].views) == ['front', 'side'] and len(out[0].evidence) == 4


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
    (d,) = fuse_offline([ev('dmp', 'c', 'b', 1, (0.3, 0.35, 0.35)), ev('hmm', 'c', 'b', 1, (0.2, 0.5, 0.3))])
    assert not d.accepted and 'confidence' in d.reason


def test_disagreement_rejects_even_when_confident_on_average():
    evs = [ev('dmp', 'c', 'b', 1, (0.98, 0.01, 0.01)), ev('hmm', 'c', 'b', 1, (0.4, 0.59, 0.01))]
    (d,) = fuse_offline(evs, config=GateConfig(min_confidence=0.5, min_each=0.0))
    assert d.label == 'A' and not d.accepted and 'hmm says B' in d.reason
    (d,) = fuse_offline(evs, config=GateConfig(min_confidence=0.5, min_each=0.0, require_agreement=False))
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


def test_streaming_waits_for_both_recognizers_and_for_the_hold():
    f = HouseFusion(hold_s=0.5, view_timeout_s=5.0)
    a, b = letter('front', 'b1', 1)
    f.add(a, now=0.0)
    assert f.poll(1.0) == []            # the HMM has not answered
    f.add(b, now=1.0)
    assert f.poll(1.2) == []            # another camera may still come
    (d,) = f.poll(1.6)
    assert d.accepted and f.pending == 0


def test_a_silent_recognizer_or_camera_does_not_block_the_others():
    f = HouseFusion(hold_s=0.2, view_timeout_s=2.0)
    f.add(letter('front', 'b1', 1)[0], now=0.0)          # the HMM of this camera never answers
    f.add_shape('side', 'b2', 1, shape_of(np.linspace(0, 3, 30), np.tile([0.0, 0.0, -0.35], (30, 1))))
    assert f.poll(1.0) == []
    (d,) = f.poll(2.5)
    assert d.label == 'A' and len(d.evidence) == 1


def test_late_and_duplicate_answers_are_counted_not_new_letters():
    f = HouseFusion(hold_s=0.0)
    a, b = letter('front', 'b1', 1)
    f.add(a, 0.0)
    assert 'second answer' in f.add(a, 0.0) and f.n_duplicate == 1
    f.add(b, 0.0)
    assert len(f.poll(1.0)) == 1
    assert 'late' in f.add(b, 2.0) and f.n_late == 1 and f.poll(3.0) == []


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError):
        GateConfig(min_confidence=1.5)
    with pytest.raises(ValueError):
        GateConfig(min_iou=0.0)
    with pytest.raises(ValueError):
        LetterGate().judge([])


def test_two_people_on_two_cameras_writing_different_letters_at_once():
    front = letter('front', 'b1', 1)
    side = [ev(r, 'side', 'b1', 1, (0.03, 0.95, 0.02), 10.1, 14.0) for r in ('dmp', 'hmm')]   # same body id!
    (merged,) = fuse_offline(front + side)                       # default: by time alone, one movement
    assert len(merged.views) == 2
    apart = fuse_offline(front + side, config=GateConfig(merge_same_label_only=True))
    assert sorted(d.label for d in apart) == ['A', 'B'] and all(d.accepted for d in apart)
    assert sorted(d.camera for d in apart) == ['front', 'side']


def _unknown(e: Evidence) -> Evidence:
    """The same answer labelled unknown by its recognizer (open set: scores kept)."""
    return Evidence(e.recognizer, e.camera, e.body_id, e.movement_id, 'unknown', e.confidence, e.scores,
                    e.start_s, e.end_s)


def test_a_movement_a_recognizer_calls_unknown_is_no_letter_though_its_scores_agree():
    dmp, hmm = letter('front', 'b1', 1, c=0.97)
    out = fuse_offline([_unknown(dmp), hmm])
    assert len(out) == 1 and not out[0].accepted
    assert 'unknown' in out[0].reason and out[0].label == 'A'
    assert fuse_offline([dmp, hmm])[0].accepted


def test_open_set_all_needs_every_recognizer_unknown_and_off_ignores_it():
    dmp, hmm = letter('front', 'b1', 1, c=0.97)
    every = GateConfig(open_set='all')
    assert fuse_offline([_unknown(dmp), hmm], config=every)[0].accepted
    assert not fuse_offline([_unknown(dmp), _unknown(hmm)], config=every)[0].accepted
    assert fuse_offline([_unknown(dmp), _unknown(hmm)], config=GateConfig(open_set='off'))[0].accepted
    assert fuse_offline([_unknown(dmp), _unknown(hmm)], config=OPEN_GATE)[0].accepted
    with pytest.raises(ValueError):
        GateConfig(open_set='some')
