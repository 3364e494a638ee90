import numpy as np
import pytest

from dmp_recognizer.recognizer import DmpRecognizer, minmax_scale, prefix_length_weights
from movement_common.corruption import parse_condition
from movement_common.datasets import load_lasa
from movement_common.metrics import early_curve, evaluate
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


def _long_or_short(seed: int, per_class: int) -> list:
    """Two classes that begin with the same straight stroke: 'long' keeps to it for 70 % of its time, 'short'
    for 30 %, and then each turns up. Half of a 'long' letter is straight, as the first 30 % of a 'short' one."""
    from movement_common.trajectory import Sample

    rng = np.random.default_rng(seed)
    out = []
    for label, turn in (('long', 0.7), ('short', 0.3)):
        for _ in range(per_class):
            t = np.linspace(0.0, rng.uniform(1.5, 2.5), 200)
            u = t / t[-1]
            up = np.clip((u - turn) / (1 - turn), 0.0, 1.0)
            x = np.column_stack([np.minimum(u, turn) / turn + 0.5 * np.sin(0.5 * np.pi * up),
                                 0.8 * (1 - np.cos(0.5 * np.pi * up))])
            x = x * rng.uniform(0.9, 1.1) + rng.normal(0.0, 0.003, x.shape)
            out.append(Sample(label, t, x, f'{label}:{len(out)}'))
    return out


def test_a_beginning_goes_to_the_letter_it_covers_more_of():
    """Issue 24: 40-60 % of a 'long' letter is its straight first stroke, as the first 30 % of a 'short' one; the
    early curve (point by point, as a node's partials) gives it to 'long' more often than not, and the 'short'
    ones stay right once they turn. Before the length prior (and with the 10/15 % beginnings) the 'long' ones
    went mostly to 'short': 76 of 180 read-outs right at 40, 50 and 60 % (42 %; now 112, 62 %)."""
    rec = DmpRecognizer('default').fit_samples(_long_or_short(0, 6))
    longs, shorts = [], []
    for seed in (1, 2, 3):
        test = _long_or_short(seed, 20)
        longs.append(early_curve(rec, [s for s in test if s.label == 'long'], fractions=(0.4, 0.5, 0.6)))
        shorts.append(early_curve(rec, [s for s in test if s.label == 'short'], fractions=(0.4, 0.5, 0.6)))
    assert np.mean([v for c in longs for v in c.values()]) >= 0.55
    assert np.mean([v for c in shorts for v in c.values()]) >= 0.9


def test_prefix_length_weights_favour_longer_beginnings():
    w = prefix_length_weights(np.array([0.25, 0.5, 1.0]), 0.5)
    np.testing.assert_allclose(w, [2.0, np.sqrt(2.0), 1.0])
    np.testing.assert_array_equal(prefix_length_weights(np.array([0.2, 1.0]), 0.0), [1.0, 1.0])
    with pytest.raises(ValueError):
        prefix_length_weights(np.array([0.0, 1.0]), 0.25)
    with pytest.raises(ValueError):
        prefix_length_weights(np.array([0.5]), -1.0)
    for bad in ({'prefix_length_prior': -0.1}, {'prefix_length_prior': float('nan')}, {'prefix_fractions': [0.0]}):
        with pytest.raises(ValueError):
            DmpRecognizer('default', **bad)


def test_equally_near_beginnings_go_to_the_longer_one(data):
    """The partial's decision between two classes whose beginnings are exactly as near to a movement in progress:
    the one that is more of its letter wins (without the prior the two tie). Every beginning keeps its fraction
    in the model file; a file made before has none and weighs every beginning 1, as it did."""
    train, _ = data
    rec = DmpRecognizer('default').fit_samples(train)
    query = rec._prefix_templates[0]
    short, long_ = rec.class_names.index('Angle'), rec.class_names.index('GShape')
    # One template per class: Angle's a fifth of its letter, GShape's half of it, both at the same distance.
    arrays = rec.get_arrays()
    offset = np.zeros_like(query)
    offset[0] = 0.1
    arrays['prefix_templates'] = np.array([query + offset if k in (short, long_) else query + 10.0
                                           for k in range(len(rec.class_names))])
    arrays['prefix_class'] = np.arange(len(rec.class_names))
    arrays['prefix_fraction'] = np.array([0.2 if k == short else 0.5 for k in range(len(rec.class_names))])
    rec.set_arrays(arrays)
    linear = rec._linear_map()
    x = np.linalg.lstsq(linear, query.reshape(rec.n_dims, -1).T, rcond=None)[0]  # a trajectory with these features
    np.testing.assert_allclose(rec.features(x), query, atol=1e-6)
    scores = rec.partial_class_scores(x)
    assert int(np.argmax(scores)) == long_ and scores[long_] > scores[short]
    del arrays['prefix_fraction']
    rec.set_arrays(arrays)
    scores = rec.partial_class_scores(x)
    assert scores[long_] == pytest.approx(scores[short])
