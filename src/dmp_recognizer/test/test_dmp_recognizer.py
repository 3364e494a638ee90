import numpy as np
import pytest

from dmp_recognizer.recognizer import DmpRecognizer, minmax_scale
from movement_common.corruption import parse_condition
from movement_common.datasets import load_lasa
from movement_common.metrics import evaluate
from movement_common.model_io import ModelFileError, save_model

SHAPES = ['GShape', 'Sine', 'Zshape', 'WShape', 'Angle', 'Spoon']


@pytest.fixture(scope='module')
def data():
    samples = load_lasa(shapes=SHAPES)
    return [s for s in samples if s.meta['demo'] <= 3], [s for s in samples if s.meta['demo'] > 3]


@pytest.mark.parametrize('config', ['thesis', 'default'])
def test_scores_are_a_distribution(data, config):
    train, test = data
    rec = DmpRecognizer(config).fit_samples(train)
    for s in test[:6]:
        r = rec.recognize(s.t, s.x)
        assert r.scores.shape == (len(SHAPES),)
        assert abs(r.scores.sum() - 1.0) < 1e-9 and np.all(r.scores >= 0) and np.all(r.scores <= 1)
        assert r.confidence == r.scores.max()


def test_default_recognizes_held_out_demos_even_with_noise(data):
    train, test = data
    rec = DmpRecognizer('default').fit_samples(train)
    assert evaluate(rec, test, parse_condition('original')).accuracy >= 0.95
    assert evaluate(rec, test, parse_condition('snr:5'), seed=1).accuracy >= 0.9


def test_save_load_round_trip_gives_identical_scores(tmp_path, data):
    train, test = data
    rec = DmpRecognizer('default').fit_samples(train)
    rec.save(tmp_path / 'dmp.npz')
    loaded = DmpRecognizer.load(tmp_path / 'dmp.npz')
    for s in test[:4]:
        np.testing.assert_array_equal(rec.recognize(s.t, s.x).scores, loaded.recognize(s.t, s.x).scores)
    model = loaded.to_model_file()
    model.arrays['template_class'] = model.arrays['template_class'][:3]
    save_model(tmp_path / 'broken.npz', model)
    with pytest.raises(ModelFileError, match='inconsistent dmp model'):
        DmpRecognizer.load(tmp_path / 'broken.npz')


def test_reject_below_answers_unknown(data):
    train, _ = data
    rec = DmpRecognizer('default', reject_below=0.999999).fit_samples(train)
    t = np.linspace(0, 1, 50)
    scribble = np.column_stack([np.sin(40 * t), np.cos(33 * t)])
    r = rec.recognize(t, scribble)
    assert r.label == 'unknown' and r.best_label in SHAPES


def test_thesis_configuration_is_section_4_3_1():
    c = DmpRecognizer('thesis').config
    assert (c['K'], c['D'], c['n_basis'], c['width'], c['spacing']) == (53000.0, 401.0, 27, 3.5, 'phase')
    assert (c['fit'], c['weight_scaling'], c['distance'], c['template']) == ('lwr', 'minmax', 'l1', 'mean_trajectory')
    assert DmpRecognizer('thesis').n_learned_parameters() == 54  # thesis table 1: 27 Gaussians x 2


def test_minmax_scale_handles_flat_and_huge_weights():
    w = np.array([[1e14, 3.0], [-1e14, 3.0], [0.0, 3.0]])
    s = minmax_scale(w)
    np.testing.assert_allclose(s[:, 0], [1.0, 0.0, 0.5])
    assert np.all(s[:, 1] == 0.0)


def test_unknown_options_are_refused():
    with pytest.raises(ValueError, match='unknown dmp option'):
        DmpRecognizer('default', gaussians=3)
    with pytest.raises(ValueError, match='unknown dmp configuration'):
        DmpRecognizer('best')


def test_early_recognition_knows_beginnings_better_than_whole_letters(data):
    """Half a letter compared with beginnings of letters, not with whole letters."""
    train, test = data
    rec = DmpRecognizer('default').fit_samples(train)
    partial = whole = 0
    for s in test:
        half = s.t <= s.t[0] + 0.6 * (s.t[-1] - s.t[0])
        partial += rec.recognize(s.t[half], s.x[half], partial=True).label == s.label
        whole += rec.recognize(s.t[half], s.x[half]).label == s.label
    assert partial >= 0.75 * len(test)
    assert partial > whole


def test_confidence_is_high_on_clean_letters_and_falls_with_noise(data):
    train, test = data
    rec = DmpRecognizer('default').fit_samples(train)
    clean = np.mean([s.max() for s in evaluate(rec, test).scores])
    noisy = np.mean([s.max() for s in evaluate(rec, test, parse_condition('snr:1')).scores])
    assert 0.85 <= clean < 0.999 and noisy < clean - 0.1, (clean, noisy)


def _flat_or_steep(seed: int, per_class: int = 5) -> list:
    """Two classes that begin with the same stroke, only steeper for one (rising 10 % or 100 % of its
    length), and end in different curls: scaled to range 1 per coordinate, their beginnings are identical
    (noise-free, so that the flat one's noise, magnified tenfold, does not tell them apart either)."""
    from movement_common.trajectory import Sample

    rng = np.random.default_rng(seed)
    out = []
    for label, rise in (('flat', 0.1), ('steep', 1.0)):
        for _ in range(per_class):
            t = np.linspace(0.0, rng.uniform(1.5, 2.5), 200)
            u = t / t[-1]
            first = np.minimum(u / 0.6, 1.0)
            x = np.column_stack([first, rise * first]) * rng.uniform(0.9, 1.1)
            curl = np.clip((u - 0.6) / 0.4, 0.0, None)
            x += np.column_stack([0.3 * np.sin(np.pi * curl), 0.3 * (1 - np.cos(np.pi * curl))])
            out.append(Sample(label, t, x, f'{label}:{len(out)}'))
    return out


def test_beginnings_keep_their_proportions(tmp_path):
    """Early recognition tells a flat beginning from a steep one (the default's prefix_scale='joint'); with
    every coordinate of the beginning scaled to range 1 (the former prefixes) both look the same. The
    beginnings' own scale survives the model file."""
    train, test = _flat_or_steep(0), _flat_or_steep(1)
    rec = DmpRecognizer('default').fit_samples(train)

    def half(s):
        keep = s.t <= s.t[0] + 0.4 * (s.t[-1] - s.t[0])
        return s.t[keep], s.x[keep]

    assert all(rec.recognize(*half(s), partial=True).label == s.label for s in test)
    ranged = DmpRecognizer('default', prefix_scale='range').fit_samples(train)
    assert sum(ranged.recognize(*half(s), partial=True).label == s.label for s in test) <= 0.6 * len(test)
    rec.save(tmp_path / 'dmp.npz')
    loaded = DmpRecognizer.load(tmp_path / 'dmp.npz')
    np.testing.assert_array_equal(loaded.recognize(*half(test[0]), partial=True).scores,
                                  rec.recognize(*half(test[0]), partial=True).scores)
