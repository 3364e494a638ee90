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


def test_early_curve_classifies_beginnings_as_partial():
    from movement_common.metrics import early_curve
    from movement_common.recognizer import Recognizer

    seen = []

    class Spy(DtwNearestNeighbour):
        def classify(self, x, partial=False):
            seen.append((len(x), partial, float(np.ptp(x[:, 0]))))
            return Recognizer.classify(self, x, partial)

    train = load_lasa((1, 2, 3), ['Angle', 'Sshape'])
    test = load_lasa((4,), ['Angle', 'Sshape'])
    rec = Spy().fit_samples(train)
    curve = early_curve(rec, test, fractions=(0.3, 1.0))
    assert len(seen) == 2 * len(test) and all(partial and n == 150 for n, partial, _ in seen)
    assert all(abs(ptp - 1.0) < 1e-9 for _, _, ptp in seen)  # the 30 % heads are rescaled like whole movements
    assert set(curve) == {'0.3', '1'}
    assert curve['1'] == evaluate(rec, test).accuracy == 1.0


def test_fit_temperature_follows_the_held_out_errors():
    from movement_common.calibration import fit_temperature
    from movement_common.recognizer import softmax

    rng = np.random.default_rng(0)
    n, c = 200, 10
    true = rng.integers(0, c, n)
    logits = rng.normal(0.0, 1.0, (n, c))
    logits[np.arange(n), true] += 4.0  # all right, by a margin
    t_right = fit_temperature(logits, true)
    conf = np.array([softmax(z / t_right).max() for z in logits])
    assert 0.9 < conf.mean() < 1.0 - 1e-3  # confident, but not certain: 200 right answers prove no more
    wrong = true.copy()
    wrong[:40] = (true[:40] + 1) % c  # a fifth of the held-out answers wrong
    t_wrong = fit_temperature(logits, wrong)
    assert t_wrong > 2 * t_right
    conf = np.array([softmax(z / t_wrong).max() for z in logits])
    assert 0.6 < conf.mean() < 0.9  # near the 80 % accuracy, far below the confidence when all were right
