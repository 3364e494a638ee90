"""Tests of the HMM recognizer core on a handful of LASA shapes (each a few seconds)."""

from __future__ import annotations

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM
from scipy.stats import multivariate_normal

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


@pytest.mark.slow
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
    assert rec.config.n_states == 5
    assert rec.config.covariance_type == 'full'
    assert rec.config.topology == 'ergodic'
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
        learned = rec.state.classes.model(c)
        model.startprob_, model.transmat_ = learned.start, learned.trans
        model.means_, model.covars_ = learned.means, learned.covars
        assert ours[c] == pytest.approx(model.score(x), rel=1e-9)
    monkeypatch.setattr(hmm_module, '_hmmc', None)  # the pure NumPy recursion gives the same
    np.testing.assert_allclose(rec.log_likelihoods(x), ours, rtol=1e-9)


@pytest.mark.slow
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


@pytest.mark.slow
def test_confidence_is_high_on_clean_letters_and_falls_with_noise(data):
    train, test = data
    rec = HmmRecognizer('default', prefix_fractions=[]).fit_samples(train)
    clean = np.mean([s.max() for s in evaluate(rec, test).scores])
    noisy = np.mean([s.max() for s in evaluate(rec, test, parse_condition('snr:1')).scores])
    assert 0.85 <= clean < 0.999 and noisy < clean - 0.1, (clean, noisy)


class _ReferenceHMM(GaussianHMM):
    """hmmlearn's log-domain forward pass over emissions that SciPy computes state by state (each covariance plus
    the noise-compensation diagonal, mixed with the outlier background): a scoring independent of the
    recognizer's stacked, banded, scaled one."""

    def __init__(self, model: tuple, added: np.ndarray, background: tuple, eps: float):
        start, trans, means, covs = model
        super().__init__(len(start), covariance_type='full', implementation='log')
        self.startprob_, self.transmat_, self.means_, self.covars_ = start, trans, means, covs + np.diag(added)
        self.background, self.eps = background, eps

    def _compute_log_likelihood(self, X: np.ndarray) -> np.ndarray:
        ll = np.column_stack([multivariate_normal(m, c).logpdf(X) for m, c in zip(self.means_, self.covars_)])
        if self.eps > 0:
            bg = multivariate_normal(*self.background).logpdf(X)[:, None]
            ll = np.logaddexp(np.log1p(-self.eps) + ll, np.log(self.eps) + bg)
        return ll


def _reference_loglik(rec: HmmRecognizer, x: np.ndarray, stack) -> np.ndarray:
    """Total log-likelihood of preprocessed ``x`` under each model of ``stack``, by :class:`_ReferenceHMM`."""
    f = rec._features(x)
    added = rec._added_variance(x)
    added = np.zeros(f.shape[1]) if added is None else added
    eps = rec.config.outlier_prob
    return np.array([_ReferenceHMM((stack.start[c], stack.trans[c], stack.means[c], stack.covs[c]), added,
                                   rec.state.background, eps).score(f) for c in range(len(stack.start))])


def _letters(data) -> dict[str, list[np.ndarray]]:
    """Test letters as they are, with white noise (the noise compensation at work), and reversed or rotated by a
    third (no state's forward mass is where the emissions are: what strains a scaled forward pass)."""
    clean = [preprocess_sample(s) for s in data[1]]
    rng = np.random.default_rng(3)
    return {'clean': clean, 'noisy': [x + 0.05 * rng.standard_normal(x.shape) for x in clean[::4]],
            'odd': [x[::-1] for x in clean[::4]] + [np.roll(x, 50, axis=0) for x in clean[::4]]}


def _assert_scores_match_reference(rec: HmmRecognizer, xs: list[np.ndarray], stacks: list) -> None:
    for x in xs:
        for stack in stacks:
            ours = rec._frame_loglik(x, stack) * len(x)
            ref = _reference_loglik(rec, x, stack)
            np.testing.assert_allclose(ours, ref, rtol=1e-9)
            assert np.argmax(ours) == np.argmax(ref)
        np.testing.assert_array_equal(rec.log_likelihoods(x), rec._frame_loglik(x, rec._stack) * len(x))


@pytest.mark.parametrize('options', [
    {'prefix_fractions': [0.5]},  # the default: noise compensation, outlier background, banded scaled pass
    {'topology': 'ergodic', 'n_states': 5, 'prefix_fractions': []},  # wide transitions: hmmlearn's compiled pass
])
@pytest.mark.slow
def test_stacked_scoring_matches_hmmlearn_per_model(data, options, monkeypatch):
    """The one-pass scoring of all models (whole-letter and beginning ones) gives each model's log-likelihood as
    hmmlearn scores it alone, hence the same labels, on clean, noisy, reversed and rotated letters."""
    rec = HmmRecognizer('default', online=None, temperature=1.0, **options).fit_samples(data[0])
    letters = _letters(data)
    assert all(np.max(rec._added_variance(x)) > 0 for x in letters['noisy'])
    stacks = [rec._stack] + ([rec._partial_stack] if options['prefix_fractions'] else [])
    _assert_scores_match_reference(rec, [x for xs in letters.values() for x in xs], stacks)
    if options.get('topology') == 'ergodic':  # without hmmlearn's compiled pass the banded one takes every diagonal
        assert len(rec._stack.offsets) > hmm_module._BANDED_MAX_DIAGONALS
        monkeypatch.setattr(hmm_module, '_hmmc', None)
        _assert_scores_match_reference(rec, letters['clean'][::3] + letters['odd'], [rec._stack])


@pytest.mark.slow
def test_models_whose_scaled_pass_underflows_are_redone_in_the_log_domain(data, monkeypatch):
    """Without the outlier background (emission ratios unbounded) many models' normalisers fall below 1e-100 on
    noisy, reversed and rotated letters: those models are redone in the log domain, and every score is still
    hmmlearn's to 1e-9 (the per-frame check of before missed some, whose scores were off by up to 13 %); with the
    limit at 1 every model is redone, and the scores are the same."""
    rec = HmmRecognizer('default', online=None, temperature=1.0, outlier_prob=0.0, prefix_fractions=[])
    rec.fit_samples(data[0])
    letters = _letters(data)
    redone = []
    log_forward = hmm_module._forward_log
    monkeypatch.setattr(hmm_module, '_forward_log', lambda start, *rest: (redone.append(len(start)),
                                                                          log_forward(start, *rest))[1])
    xs = letters['clean'][::3] + letters['odd'] + letters['noisy']
    _assert_scores_match_reference(rec, xs, [rec._stack])
    assert redone, 'no model was redone in the log domain'
    redone.clear()
    monkeypatch.setattr(hmm_module, '_SCALE_LIMIT', 1.0)
    _assert_scores_match_reference(rec, xs, [rec._stack])
    assert set(redone) == {len(rec.class_names)}  # every pass redid every model


def test_scaled_pass_with_end_states_matches_the_log_domain_pass(data):
    """Sequences forced to end in the last states: the banded scaled pass equals the exact log-domain one."""
    rec = HmmRecognizer('default', online=None, temperature=1.0, prefix_fractions=[], end_states=2)
    rec.fit_samples(data[0])
    xs = [preprocess_sample(s) for s in data[1][::2]]
    scaled = np.array([rec.log_likelihoods(x) for x in xs])
    rec.config = rec.config.replace(forward='log')
    exact = np.array([rec.log_likelihoods(x) for x in xs])
    np.testing.assert_allclose(scaled, exact, rtol=1e-9)
    rec.config = rec.config.replace(end_states=0)
    assert not np.allclose(np.array([rec.log_likelihoods(x) for x in xs]), exact, rtol=1e-6)
