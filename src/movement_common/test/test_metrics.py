import numpy as np

from movement_common.baselines import DtwNearestNeighbour
from movement_common.corruption import parse_condition
from movement_common.datasets import load_lasa
from movement_common.metrics import confusion_matrix, evaluate, per_class_metrics, wilson_interval


def test_confusion_and_per_class():
    m = confusion_matrix(['a', 'a', 'b', 'b'], ['a', 'b', 'b', 'unknown'], ['a', 'b'])
    assert m.tolist() == [[1, 1, 0], [0, 1, 1]]
    pc = per_class_metrics(m, ['a', 'b'])
    assert pc['a']['precision'] == 1.0 and pc['a']['recall'] == 0.5
    assert pc['b']['precision'] == 0.5 and pc['b']['recall'] == 0.5


def test_wilson_interval_contains_the_estimate():
    lo, hi = wilson_interval(90, 100)
    assert lo < 0.9 < hi and 0.8 < lo and hi < 0.96
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_dtw_reference_recognizes_lasa_and_scores_sum_to_one():
    samples = load_lasa(shapes=['GShape', 'Sine', 'Zshape', 'WShape'])
    train = [s for s in samples if s.meta['demo'] <= 3]
    test = [s for s in samples if s.meta['demo'] > 3]
    rec = DtwNearestNeighbour().fit_samples(train)
    result = evaluate(rec, test, parse_condition('snr:20'), seed=0)
    assert result.accuracy >= 0.9
    for s in result.scores:
        assert abs(s.sum() - 1.0) < 1e-9 and np.all((s >= 0) & (s <= 1))
    record = result.to_dict()
    assert record['n'] == 16 and len(record['records']) == 16
