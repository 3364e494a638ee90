"""``movrec demo``'s collector pairs each final Recognition with its movement whatever the order of the recorder's
lines: a final can come before its segment (two publishers, no order between them), a revision's final before that
revision's segment, and a restarted detector reuses (camera, body, movement) keys; house_fusion's LETTER for one
revision can come after the next revision's segment (or before its own). Nothing may be counted lost that was
recognized or sent, nor given to the wrong movement or revision."""

from __future__ import annotations

import json
from pathlib import Path

from movement_common.tags import Tag
from movrec.commands.demo import Collector

RECOGNIZERS = ['dmp', 'hmm']


def segment(movement: int, start: float, end: float, revision: int = 0, recv: float = 0.0) -> dict:
    return {'kind': 'segment', 'camera': '', 'body_id': '1_1', 'movement_id': movement, 'revision': revision,
            'start': start, 'end': end, 'n': int(30 * (end - start)), 'decided': end + 0.2, 'recv': recv}


def final(name: str, movement: int, start: float, end: float, label: str, revision: int = 0,
          recv: float = 0.0) -> dict:
    return {'kind': 'recognition', 'recognizer': name, 'label': label, 'camera': '', 'body_id': '1_1',
            'movement_id': movement, 'revision': revision, 'confidence': 0.9, 'partial': False, 'start': start,
            'end': end, 'processing_ms': 5.0, 'recv': recv}


def collect(lines: list[dict], tmp_path: Path) -> Collector:
    path = tmp_path / 'recognitions.jsonl'
    path.write_text(''.join(json.dumps(r) + '\n' for r in lines), encoding='utf-8')
    col = Collector(path, [], RECOGNIZERS, 0.0, lambda s: None)
    col.poll()
    return col


def labels(col: Collector) -> list[dict[str, str]]:
    return [{r: m.results[r]['label'] for r in m.results} for m in col.movements]


def test_a_final_before_its_segment_is_kept(tmp_path):
    col = collect([segment(1, 0.0, 2.0), final('dmp', 1, 0.0, 2.0, 'A'), final('hmm', 2, 3.0, 5.0, 'B'),
                   segment(2, 3.0, 5.0), final('dmp', 2, 3.0, 5.0, 'B'), final('hmm', 1, 0.0, 2.0, 'A')], tmp_path)
    assert labels(col) == [{'dmp': 'A', 'hmm': 'A'}, {'hmm': 'B', 'dmp': 'B'}]
    assert col.answered() and col.n_early == 1 and not col.early


def test_a_revision_final_before_the_revision_segment_is_not_wiped_by_it(tmp_path):
    col = collect([segment(1, 0.0, 2.0), final('dmp', 1, 0.0, 2.0, 'unknown'), final('hmm', 1, 0.0, 2.0, 'unknown'),
                   final('hmm', 1, 0.0, 3.5, 'S', revision=1),   # the movement went on; hmm answers first
                   segment(1, 0.0, 3.5, revision=1), final('dmp', 1, 0.0, 3.5, 'S', revision=1),
                   final('dmp', 1, 0.0, 2.0, 'late', revision=0)], tmp_path)  # an old revision's final, late
    assert labels(col) == [{'hmm': 'S', 'dmp': 'S'}]
    assert col.movements[0].revision == 1


def test_a_restarted_detector_reusing_keys_gets_new_movements(tmp_path):
    """Before the kill: movements 1 and 2 (2 revised); after the respawn the new detector's 1 and 2 again."""
    old = [segment(1, 0.0, 2.0), final('dmp', 1, 0.0, 2.0, 'A'), final('hmm', 1, 0.0, 2.0, 'A'),
           segment(2, 4.0, 6.0), segment(2, 4.0, 7.0, revision=1),
           final('dmp', 2, 4.0, 7.0, 'B', revision=1), final('hmm', 2, 4.0, 7.0, 'B', revision=1)]
    new = [final('dmp', 1, 20.0, 22.0, 'C'),   # before the recorder has the new detector's segment 1
           segment(1, 20.0, 22.0), final('hmm', 1, 20.0, 22.0, 'C'),
           segment(2, 25.0, 27.0), final('dmp', 2, 25.0, 27.0, 'D')]
    col = collect(old + new, tmp_path)
    assert labels(col) == [{'dmp': 'A', 'hmm': 'A'}, {'dmp': 'B', 'hmm': 'B'}, {'dmp': 'C', 'hmm': 'C'},
                           {'dmp': 'D'}]
    assert not col.answered()   # hmm still owes the newest movement: the graph drains on
    col.handle(final('hmm', 2, 25.0, 27.0, 'D'))
    assert col.answered()


def test_a_movement_a_recognizer_missed_is_not_waited_for_once_it_answered_a_later_one(tmp_path):
    col = collect([segment(1, 0.0, 2.0), final('dmp', 1, 0.0, 2.0, 'A'),   # hmm was down: lost
                   segment(2, 4.0, 6.0), final('dmp', 2, 4.0, 6.0, 'B'), final('hmm', 2, 4.0, 6.0, 'B')], tmp_path)
    assert col.answered() and 'hmm' not in col.movements[0].results


def letter(movement: int, label: str, revision: int, recv: float) -> dict:
    return {'kind': 'letter_event', 'event_kind': 0, 'event_id': f'e-{movement}', 'label': label, 'camera': '',
            'body_id': '1_1', 'room': '', 'revision': revision, 'start': 0.0, 'end': 2.0,
            'evidence': [['', '1_1', movement, r] for r in RECOGNIZERS], 'recv': recv}


def test_a_letter_decided_on_a_revision_that_the_next_one_overtook_is_counted_with_its_own_figures(tmp_path):
    """At rate 10 a revision follows 10 ms after the first segment: the LETTER fusion decided on revision 0 reaches
    the recorder after revision 1's segment. It is the robot's letter all the same (the demo used to drop it: the
    movement's finals had been reset by the revision), timed from revision 0's segment and finals."""
    tags = [Tag('A', 0.0, 1.9)]
    lines = [segment(1, 0.0, 2.0, recv=100.0), final('dmp', 1, 0.0, 2.0, 'A', recv=100.004),
             segment(1, 0.0, 2.2, revision=1, recv=100.010),
             final('hmm', 1, 0.0, 2.0, 'A', recv=100.012),            # revision 0's, after revision 1's segment
             letter(1, 'A', 0, recv=100.013),
             final('dmp', 1, 0.0, 2.2, 'A', revision=1, recv=100.015), final('hmm', 1, 0.0, 2.2, 'A', revision=1,
                                                                               recv=100.020)]
    path = tmp_path / 'recognitions.jsonl'
    path.write_text(''.join(json.dumps(r) + '\n' for r in lines), encoding='utf-8')
    col = Collector(path, tags, RECOGNIZERS, 0.0, lambda s: None)
    col.poll()
    assert labels(col) == [{'dmp': 'A', 'hmm': 'A'}] and col.movements[0].revision == 1
    [ev] = col.letter_events
    assert ev['label'] == ev['true'] == 'A'
    assert abs(ev['decision_ms'] - 300.0) < 1e-6                     # revision 0's decision (2.0 + 0.2 - 1.9)
    assert abs(ev['recognition_ms'] - 12.0) < 1e-6 and abs(ev['fusion_ms'] - 1.0) < 1e-6


def test_a_letter_before_its_revisions_segment_waits_for_it(tmp_path):
    tags = [Tag('A', 0.0, 1.9)]
    lines = [segment(1, 0.0, 2.0, recv=100.0), final('dmp', 1, 0.0, 2.2, 'A', revision=1, recv=100.014),
             final('hmm', 1, 0.0, 2.2, 'A', revision=1, recv=100.015), letter(1, 'A', 1, recv=100.016),
             segment(1, 0.0, 2.2, revision=1, recv=100.017)]
    path = tmp_path / 'recognitions.jsonl'
    path.write_text(''.join(json.dumps(r) + '\n' for r in lines), encoding='utf-8')
    col = Collector(path, tags, RECOGNIZERS, 0.0, lambda s: None)
    col.poll()
    [ev] = col.letter_events
    assert ev['label'] == 'A' and abs(ev['decision_ms'] - 500.0) < 1e-6   # revision 1's decision (2.2 + 0.2 - 1.9)
