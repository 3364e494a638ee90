"""ROS-free: how replay-eval matches what the graph published to the tags, and the figures it computes."""

import numpy as np
import pytest

from movement_common.tags import Tag
from movrec.lab import replay_analysis as rv

TAGS = [Tag('A', 10.0, 12.0), Tag('B', 20.0, 24.0), Tag('C', 30.0, 31.0)]
T = {'wall0': 1000.0, 'bag0': 0.0, 'rate': 10.0}  # sensor time s <-> wall 1000 + s / 10


def wall(sensor_s: float) -> float:
    return 1000.0 + sensor_s / 10.0


def test_match_by_overlap_is_one_to_one_largest_overlap_first():
    m = rv.match_by_overlap([(9.5, 12.1), (11.9, 13.0), (40.0, 41.0), (19.0, 25.0)], TAGS)
    assert m == {0: 0, 3: 1}  # the second interval overlaps A less; the third overlaps nothing
    assert rv.match_by_overlap([], TAGS) == {}


def data() -> rv.RunData:
    """A: right, B: wrong, C: missed; one insertion; partials for A (right from half way) and B."""
    segs = [rv.Segment(10.1, 12.1, wall(13.2), 13.1, np.zeros((5, 2))),
            rv.Segment(20.0, 24.2, wall(25.0), 25.0, np.zeros((5, 2))),
            rv.Segment(50.0, 52.0, wall(53.0), 53.0)]
    recs = [rv.Rec('dmp', 'A', 0.9, 10.1, 12.1, wall(13.2) + 0.02),
            rv.Rec('dmp', 'A', 0.9, 20.0, 24.2, wall(25.0) + 0.05),
            rv.Rec('dmp', 'X', 0.5, 50.0, 52.0, wall(53.0) + 0.01)]
    for k in range(1, 11):  # A partials: k/10 of the movement seen; wrong below one half
        recs.append(rv.Rec('dmp', 'A' if k >= 5 else 'Z', 0.5, 10.0, 10.0 + 0.2 * k, 0.0, partial=True))
    recs.append(rv.Rec('dmp', 'B', 0.5, 20.0, 21.0, 0.0, partial=True))  # B right at a quarter, then no more
    recs.append(rv.Rec('dmp', 'A', 0.5, 20.0, 23.0, 0.0, partial=True))
    return rv.RunData(segs, recs, {**T, 'published': 100}, {'received': 97})


def test_analyse_run_and_metrics():
    run = rv.analyse_run(data(), TAGS, ['dmp'])
    assert [lt.pred.get('dmp') for lt in run.letters] == ['A', 'A', None]
    st = rv.recognizer_metrics([run], 'dmp')
    assert (st['accuracy'], st['n'], st['correct'], st['misses'], st['insertions']) == (pytest.approx(1 / 3), 3,
                                                                                          1, 1, 1)
    lo, hi = st['accuracy_ci95']
    assert lo < 1 / 3 < hi
    # Latency: decision delay (sensor) + segment -> final (wall): A 1100 + 20 ms, B 1000 + 50 ms.
    assert run.letters[0].latency_ms['dmp'] == pytest.approx(1120.0, abs=1)
    assert run.letters[1].latency_ms['dmp'] == pytest.approx(1050.0, abs=1)
    assert st['latency_ms']['p50'] == pytest.approx(1085.0, abs=1)
    # First correct partial: A after 1.0 s seen (k = 5), B after 1.0 s.
    assert run.letters[0].first_correct_ms['dmp'] == pytest.approx(1000.0)
    assert st['first_correct_partial_n'] == 2
    curve = st['early_curve']
    assert curve['0.1'] == 0.0  # no right partial yet (B has none at all)
    assert curve['0.3'] == 0.5  # B's quarter partial is right, A's still wrong
    assert curve['0.5'] == 1.0  # A right from half way, B still on its quarter partial
    assert curve['1.0'] == 0.5  # B's newest partial (three quarters) is wrong
    assert st['per_class']['A']['recall'] == 1.0 and st['per_class']['A']['precision'] == 0.5
    assert data().dropped_frames == 3


def test_segmentation_metrics_and_boundary_errors():
    run = rv.analyse_run(data(), TAGS, ['dmp'])
    d = rv.detector_metrics([run])
    # A and B within 0.3 s; C missed; the segment at 50 s extra: P = R = 2/3.
    assert d['segmentation_precision'] == pytest.approx(2 / 3) and d['segmentation_recall'] == pytest.approx(2 / 3)
    assert d['segmentation_f1'] == pytest.approx(2 / 3)
    assert d['onset_error_ms']['mean_abs'] == pytest.approx(50.0)   # +100, 0
    assert d['offset_error_ms']['median'] == pytest.approx(150.0)   # +100, +200


def test_agreement_between_recognizers():
    dat = data()
    dat.recognitions += [rv.Rec('hmm', 'A', 0.9, 10.1, 12.1, 0.0), rv.Rec('hmm', 'B', 0.9, 20.0, 24.2, 0.0),
                         rv.Rec('hmm', 'C', 0.9, 30.0, 31.0, 0.0)]
    run = rv.analyse_run(dat, TAGS, ['dmp', 'hmm'])
    ag = rv.agreement([run], 'dmp', 'hmm')
    assert ag['n'] == 2 and ag['agreement'] == 0.5
    assert ag['right_wrong'] == {'both_right': 1, 'dmp_only': 0, 'hmm_only': 1, 'both_wrong': 0}
    pooled = rv.pooled_metrics([run], ['dmp', 'hmm'])
    assert pooled['recognizers']['hmm']['accuracy'] == 1.0 and pooled['recognizers']['hmm']['misses'] == 0


# --- movements that are not letters (issue 9) ------------------------------------------------------------

EVERYDAY = [Tag('A', 10.0, 12.0), Tag('_other:wave', 14.0, 16.0), Tag('B', 20.0, 24.0),
            Tag('_other:reach', 26.0, 27.0), Tag('_other:drink', 30.0, 33.0)]


def test_letter_outcomes_count_false_letters_apart_from_insertions():
    outputs = [(10.0, 12.0, 'A'),              # letter recognized
               (14.1, 15.0, 'C'), (15.1, 15.9, 'B'),   # a wave split in two, both called letters: 2 false letters
               (20.0, 24.0, 'unknown'),        # a letter rejected
               (26.0, 27.0, 'unknown'),        # a reach rejected
               (40.0, 41.0, 'A')]              # nothing there: a detector insertion
    o = rv.letter_outcomes(outputs, EVERYDAY, duration_s=1800.0)
    assert (o['letters'], o['letters_recognized'], o['letters_rejected']) == (2, 1, 1)
    assert (o['non_letters'], o['non_letters_rejected'], o['false_letters'], o['insertions']) == (3, 2, 2, 1)
    assert o['false_letters_per_non_letter'] == pytest.approx(2 / 3)
    assert o['false_letters_per_hour'] == pytest.approx(4.0)


def test_analyse_run_keeps_non_letters_out_of_the_letters_and_the_insertions():
    recs = [rv.Rec('dmp', 'A', 0.9, 10.0, 12.0, 1.0), rv.Rec('dmp', 'B', 0.3, 14.0, 16.0, 2.0),
            rv.Rec('dmp', 'B', 0.9, 20.0, 24.0, 3.0), rv.Rec('dmp', 'X', 0.5, 50.0, 52.0, 4.0)]
    run = rv.analyse_run(rv.RunData([], recs), EVERYDAY, ['dmp'], duration_s=3600.0)
    assert [lt.tag.label for lt in run.letters] == ['A', 'B']
    assert run.insertions['dmp'] == 1                       # only the one where nothing was tagged
    o = run.outcomes['dmp']
    assert (o['false_letters'], o['non_letters_rejected'], o['letters_recognized']) == (1, 2, 2)
    pooled = rv.pooled_metrics([run], ['dmp'])
    assert pooled['letters_and_non_letters']['dmp']['false_letters_per_hour'] == pytest.approx(1.0)
    assert pooled['recognizers']['dmp']['accuracy'] == 1.0
