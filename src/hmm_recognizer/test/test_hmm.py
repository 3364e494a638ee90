"""Tests of the HMM recognizer core on a handful of LASA shapes (each a few seconds)."""

from __future__ import annotations

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM

from hmm_recognizer import features
from hmm_recognizer import recognizer as hmm_module
from hmm_recognizer.recognizer import HmmRecognizer
from movement_common.corruption import parse_condition
from movement_common.datasets import load_lasa
from movement_common.metrics import early_curve, evaluate
from movement_common.trajectory import preprocess_sample

SHAPES = ['Angle', 'CShape', 'GShape', 'Sshape', 'WShape']


@pytest.fixture(scope='module')
def data():
    return load_lasa((1, 2, 3), SHAPES), load_lasa((4, 5, 6, 7), SHAPES)


@pytest.fixture(scope='module', params=['thesis', 'default'])
def fitted(request, data):
    return HmmRecognizer(request.param).fit_samples(data[0])


def _queries(samples):
    xs = [preprocess_sample(s) for s in samples[:6]]
    rng = np.random.default_rng(1)
    return [*xs, xs[0] + 0.2 * rng.standard_normal(xs[0].shape), np.zeros((150, 2)),
            np.full((150, 2), 1e12), np.zeros((4, 2))]


def test_scores_are_a_distribution_and_finite(fitted, data):
    for x in _queries(data[1]):
        s = fitted.class_scores(x)
        assert s.shape == (len(SHAPES),)
        assert np.all(np.isfinite(s))
        assert np.all((s >= 0) & (s <= 1))
        assert s.sum() == pytest.approx(1.0, abs=1e-9)


def test_save_load_gives_identical_scores(fitted, data, tmp_path):
    path = tmp_path / 'hmm.npz'
    fitted.save(path)
    loaded = HmmRecognizer.load(path)
    assert loaded.config_name == fitted.config_name
    for x in _queries(data[1]):
        np.testing.assert_array_equal(loaded.class_scores(x), fitted.class_scores(x))
        np.testing.assert_array_equal(loaded.partial_class_scores(x), fitted.partial_class_scores(x))
    with np.load(path, allow_pickle=False) as archive:
        assert all(archive[name].dtype != object for name in archive.files)


def test_accuracy_well_above_chance(fitted, data):
    floor = {'thesis': 0.6, 'default': 0.9}[fitted.config_name]
    assert evaluate(fitted, data[1]).accuracy >= floor


def test_early_recognition_knows_beginnings_better_than_whole_letter_models(data):
    """Half a letter: the online models (forward variables advanced point by point) and, without them, the models
    of the classes' beginnings (the prefix preprocessed on its own) both beat the whole-letter models alone."""
    train, test = data
    online = HmmRecognizer('default').fit_samples(train)
    with_heads = HmmRecognizer('default', online=None).fit_samples(train)
    without = HmmRecognizer('default', prefix_fractions=[], online=None).fit_samples(train)
    assert len(with_heads.get_arrays()['prefix_class']) == 5 * len(SHAPES)
    assert len(without.get_arrays()['prefix_class']) == 0
    assert 'online_means' in online.get_arrays() and 'online_means' not in with_heads.get_arrays()
    half_online = early_curve(online, test, fractions=(0.5,))['0.5']
    half_with = early_curve(with_heads, test, fractions=(0.5,))['0.5']
    half_without = early_curve(without, test, fractions=(0.5,))['0.5']
    assert half_with >= 0.7 and half_with >= half_without + 0.1, (half_with, half_without)
    assert half_online >= 0.7 and half_online >= half_without + 0.1, (half_online, half_without)
    # whole letters are still recognized by the whole-letter models alone
    assert evaluate(with_heads, test).pred == evaluate(without, test).pred == evaluate(online, test).pred


def test_thesis_configuration_is_the_thesis_model(data):
    rec = HmmRecognizer('thesis')
    assert rec.config['n_states'] == 5
    assert rec.config['covariance_type'] == 'full'
    assert rec.config['topology'] == 'ergodic'
    rec.fit_samples(data[0])
    arrays = rec.get_arrays()
    assert arrays['covars'].shape == (len(SHAPES), 5, 2, 2)
    assert arrays['transmat'].shape == (len(SHAPES), 5, 5)
    np.testing.assert_allclose(arrays['transmat'].sum(axis=2), 1.0)
    assert rec.n_learned_parameters() == 55  # thesis Table 1


def test_forward_pass_matches_hmmlearn(data, monkeypatch):
    rec = HmmRecognizer('thesis').fit_samples(data[0])
    x = preprocess_sample(data[1][0])
    ours = rec.log_likelihoods(x)
    for c in range(len(SHAPES)):
        model = GaussianHMM(5, covariance_type='full')
        model.startprob_, model.transmat_ = rec._startprob[c], rec._transmat[c]
        model.means_, model.covars_ = rec._means[c], rec._covars[c]
        assert ours[c] == pytest.approx(model.score(x), rel=1e-9)
    monkeypatch.setattr(hmm_module, '_hmmc', None)  # the pure NumPy recursion gives the same
    np.testing.assert_allclose(rec.log_likelihoods(x), ours, rtol=1e-9)


@pytest.mark.filterwarnings('ignore::RuntimeWarning')
def test_degenerate_classes_are_fitted_and_reported(data):
    good = [preprocess_sample(s) for s in data[0][:6]]
    labels = [s.label for s in data[0][:6]]
    constant = [np.zeros((150, 2))] * 2
    short = [np.array([[0.0, 0.0], [0.5, 0.2], [1.0, 1.0]])]
    for config in ('thesis', 'default'):
        rec = HmmRecognizer(config).fit(good + constant + short, [*labels, 'flat', 'flat', 'tiny'])
        summary = rec.summary
        assert summary['n_classes'] == 4
        # EM cannot fit 5+ states to 3 frames: retried, then the regularised initial model, and said so.
        assert summary['retries'] > 0 and summary['fallback_classes'] == ['tiny']
        assert summary['short_sequences'] == 1
        for x in (good[0], constant[0], short[0]):
            s = rec.class_scores(x)
            assert np.all(np.isfinite(s)) and s.sum() == pytest.approx(1.0)
        assert rec.classify(constant[0]).label == 'flat'


def test_noise_estimate_recovers_white_noise(data):
    x = preprocess_sample(data[0][0])
    rng = np.random.default_rng(0)
    est = features.estimate_noise_var(x + 0.05 * rng.standard_normal(x.shape))
    np.testing.assert_allclose(np.sqrt(est), 0.05, rtol=0.2)
    assert np.all(features.estimate_noise_var(x) < 0.01 ** 2)


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError):
        HmmRecognizer('nonsense')
    with pytest.raises(ValueError):
        HmmRecognizer('default', n_stats=3)
    assert HmmRecognizer('default').kind == 'hmm'


def test_confidence_is_high_on_clean_letters_and_falls_with_noise(data):
    train, test = data
    rec = HmmRecognizer('default', prefix_fractions=[]).fit_samples(train)
    clean = np.mean([s.max() for s in evaluate(rec, test).scores])
    noisy = np.mean([s.max() for s in evaluate(rec, test, parse_condition('snr:1')).scores])
    assert 0.85 <= clean < 0.999 and noisy < clean - 0.1, (clean, noisy)
