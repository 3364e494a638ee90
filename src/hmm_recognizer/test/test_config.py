"""The HMM's typed configuration (hmm_recognizer.config) and named learned state (hmm_recognizer.state)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hmm_recognizer.config import PRESETS, ConfigError, HmmConfig, OnlineConfig
from hmm_recognizer.recognizer import HmmRecognizer
from hmm_recognizer.state import GaussianHmms, HmmState
from movement_common.datasets import load_lasa
from movement_common.hyperparameters import Hyperparameters
from movement_common.model_io import ModelFile, ModelFileError, load_model, save_model
from movement_common.trajectory import preprocess_sample

#: The configurations as the dict code had them: every key and value a model file written before the typed
#: configuration holds (its ``config``, with config_name, reject_below and n_dims beside them).
OLD_CONFIGS = {
    'thesis': {
        'n_states': 5, 'topology': 'ergodic', 'covariance_type': 'full',
        'smooth': 0.0, 'velocity_scale': 0.0, 'covar_floor': 1e-4, 'covars_prior': 1e-2,
        'n_iter': 100, 'tol': 1e-3, 'n_restarts': 1, 'max_attempts': 5, 'seed': 0,
        'noise_compensation': False, 'outlier_prob': 0.0, 'end_states': 0,
        'augment_copies': 0, 'augment_snr_db': [10.0, 40.0], 'temperature': None, 'em_implementation': 'scaling',
        'forward': 'log', 'prefix_fractions': [], 'smooth_s': 0.0, 'online': None,
        'translate': 'start', 'scale': 'range', 'resample': 'time', 'augment_writers': 0, 'writer_degrees': 30.0,
    },
    'default': {
        'n_states': 12, 'topology': 'left-right', 'covariance_type': 'diag',
        'smooth': 5.0, 'velocity_scale': 0.2, 'covar_floor': 1e-4, 'covars_prior': 1e-2,
        'n_iter': 20, 'tol': 1e-2, 'n_restarts': 1, 'max_attempts': 3, 'seed': 0,
        'noise_compensation': True, 'outlier_prob': 1e-3, 'end_states': 0,
        'augment_copies': 0, 'augment_snr_db': [10.0, 40.0], 'temperature': None, 'em_implementation': 'scaling',
        'forward': 'scaled', 'prefix_fractions': [0.3, 0.45, 0.6, 0.75, 0.9], 'smooth_s': 0.05,
        'translate': 'start', 'scale': 'range', 'resample': 'time', 'augment_writers': 0, 'writer_degrees': 30.0,
        'online': {'rate_hz': 20.0, 'lag': 3, 'speed_floor': 0.3, 'log_speed': True, 'position': 0.5,
                   'n_states': 20, 'jitter_copies': 2, 'jitter': 0.02},
    },
}
#: The model file's array names (the file format: they must not drift).
ARRAYS = {'startprob', 'transmat', 'means', 'covars', 'bg_mean', 'bg_cov', 'noise_baseline', 'temperature',
          'prefix_startprob', 'prefix_transmat', 'prefix_means', 'prefix_covars', 'prefix_class'}
ONLINE_ARRAYS = {'online_startprob', 'online_transmat', 'online_means', 'online_vars', 'online_bg_mean',
                 'online_bg_var', 'online_temperature'}
SHAPES = ['Angle', 'GShape', 'WShape']


@pytest.fixture(scope='module')
def data():
    return load_lasa((1, 2, 3), SHAPES), load_lasa((4, 5), SHAPES)


@pytest.fixture(scope='module')
def fitted(data):
    return HmmRecognizer('default', prefix_fractions=[0.5], online={'jitter_copies': 0}).fit_samples(data[0])


# -- configuration -----------------------------------------------------------------------------------------
def test_the_named_configurations_are_those_of_the_dict_code():
    for name, old in OLD_CONFIGS.items():
        config = HmmRecognizer(name).config
        assert isinstance(config, HmmConfig)
        assert config.get_params() == old
        assert dict(config) == old  # the mapping view the recognizer base and model files read
    assert HmmConfig() == PRESETS['default'] and HmmRecognizer('auto').config == PRESETS['default']
    assert set(HmmConfig.field_docs()) == set(OLD_CONFIGS['default'])
    assert all(len(doc) > 10 for doc in HmmConfig.field_docs().values())


def test_the_configuration_is_typed_and_frozen():
    config = HmmRecognizer('default', n_states=6.0, smooth=2, prefix_fractions=[0.5]).config
    assert config.n_states == 6 and isinstance(config.n_states, int)
    assert config.smooth == 2.0 and isinstance(config.smooth, float)
    assert config.prefix_fractions == (0.5,) and isinstance(config.online, OnlineConfig)
    with pytest.raises(AttributeError):
        config.n_states = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        config['n_states'] = 3  # type: ignore[index]


def test_round_trip_through_the_json_form():
    for config in [*PRESETS.values(), PRESETS['default'].replace(n_states=30, online={'lag': 2}, temperature=0.5)]:
        params = json.loads(json.dumps(config.get_params()))
        assert HmmConfig.from_params(params) == config
    changed = PRESETS['default'].replace(online={'lag': 2})
    assert changed.online == OnlineConfig(lag=2)  # a partial sub-configuration changes only what it names
    assert PRESETS['thesis'].replace(online={'lag': 2}).online == OnlineConfig(lag=2)
    assert PRESETS['default'].replace(online=None).online is None


@pytest.mark.parametrize('overrides, name', [
    ({'n_stats': 3}, 'n_stats'),
    ({'n_states': '12'}, 'n_states'),
    ({'n_states': True}, 'n_states'),
    ({'n_states': 2.5}, 'n_states'),
    ({'n_states': 0}, 'n_states'),
    ({'topology': 'ring'}, 'topology'),
    ({'covariance_type': 'spherical'}, 'covariance_type'),
    ({'noise_compensation': 'yes'}, 'noise_compensation'),
    ({'outlier_prob': 1.0}, 'outlier_prob'),
    ({'smooth': float('nan')}, 'smooth'),
    ({'temperature': 0.0}, 'temperature'),
    ({'prefix_fractions': [0.5, 1.5]}, 'prefix_fractions'),
    ({'prefix_fractions': 0.5}, 'prefix_fractions'),
    ({'augment_snr_db': [40.0, 10.0]}, 'augment_snr_db'),
    ({'augment_snr_db': [10.0]}, 'augment_snr_db'),
    ({'end_states': 13}, 'end_states'),
    ({'scale': 'log'}, 'scale'),
    ({'online': {'lagg': 2}}, 'online.lagg'),
    ({'online': {'lag': 0}}, 'online.lag'),
    ({'online': 'on'}, 'online'),
])
def test_a_wrong_setting_is_one_clear_error_naming_it(overrides, name):
    with pytest.raises(ConfigError) as caught:
        HmmRecognizer('default', **overrides)
    assert caught.value.name == name
    assert name.split('.')[-1] in str(caught.value)
    assert isinstance(caught.value, ValueError)  # what callers caught before


def test_every_selection_alternative_is_a_valid_setting_in_its_json_form():
    """The selection compares candidates with the base configuration in the JSON form (``clean``): each
    alternative must be a setting, and read back as written."""
    base = HmmRecognizer.make_config('default')
    alternatives = [alt for _, stage in HmmRecognizer.selection_grid() for alt in stage]
    for alt in [*alternatives, HmmRecognizer.cv_overrides, HmmRecognizer.auto_prefer]:
        config = HmmRecognizer.make_config('default', **alt)
        assert {k: config[k] for k in alt} == alt
        assert HmmConfig.from_params({**base.get_params(), **alt}) == config


def test_a_plain_dict_configuration_keeps_working_for_other_recognizers():
    from movement_common.hyperparameters import as_params, restore

    assert restore({'a': 1, 'b': 2}, {'b': 3}) == {'a': 1, 'b': 3}
    assert as_params(PRESETS['thesis']) == OLD_CONFIGS['thesis']
    assert isinstance(PRESETS['thesis'], Hyperparameters)


# -- model files -------------------------------------------------------------------------------------------
def _rewrite(path, tmp_path, name: str, config: dict, drop: str | None = None):
    """The model file at ``path`` with another ``config`` (and without the arrays whose names start ``drop``)."""
    model = load_model(path)
    out = tmp_path / name
    arrays = {k: v for k, v in model.arrays.items() if drop is None or not k.startswith(drop)}
    save_model(out, ModelFile(model.kind, config, model.class_names, arrays, model.summary))
    return out


def test_a_model_file_of_the_dict_layout_loads_and_scores_the_same(fitted, data, tmp_path):
    path = tmp_path / 'new.npz'
    fitted.save(path)
    stored = load_model(path).config
    old = {**OLD_CONFIGS['default'], 'prefix_fractions': [0.5], 'config_name': 'default', 'reject_below': 0.0,
           'n_dims': 2, 'online': {**OLD_CONFIGS['default']['online'], 'jitter_copies': 0}}
    assert stored == old  # today's files are the dict layout, key for key
    loaded = HmmRecognizer.load(_rewrite(path, tmp_path, 'old.npz', old))
    assert loaded.config == fitted.config
    for s in data[1]:
        x = preprocess_sample(s)
        np.testing.assert_array_equal(loaded.class_scores(x), fitted.class_scores(x))
        np.testing.assert_array_equal(loaded.partial_class_scores(x), fitted.partial_class_scores(x))


def test_older_model_files_take_what_their_settings_meant(fitted, tmp_path):
    path = tmp_path / 'new.npz'
    fitted.save(path)
    stored = load_model(path).config
    later = ('translate', 'scale', 'augment_writers', 'writer_degrees', 'smooth_s')  # settings added over time
    older = {k: v for k, v in stored.items() if k not in later}
    older['online'] = {k: v for k, v in stored['online'].items() if k != 'position'}
    loaded = HmmRecognizer.load(_rewrite(path, tmp_path, 'older.npz', older, drop='online_'))
    assert all(loaded.config[k] == PRESETS['default'][k] for k in later)
    assert loaded.config.online.position == 0.0  # files before the position features had none


@pytest.mark.parametrize('change, name', [({'n_stats': 3}, 'n_stats'), ({'n_states': 'many'}, 'n_states'),
                                          ({'online': {'lag': -1}}, 'lag')])
def test_a_model_file_with_a_wrong_setting_is_refused_naming_it(fitted, tmp_path, change, name):
    path = tmp_path / 'new.npz'
    fitted.save(path)
    bad = _rewrite(path, tmp_path, 'bad.npz', {**load_model(path).config, **change})
    with pytest.raises(ModelFileError, match=rf'bad.npz: bad hmm configuration .*{name}'):
        HmmRecognizer.load(bad)


# -- learned state -----------------------------------------------------------------------------------------
def test_the_named_state_is_the_model_files_arrays(fitted, tmp_path):
    state = fitted.state
    c, k, d = len(SHAPES), fitted.config.n_states, fitted.n_features
    assert state.classes.start.shape == (c, k) and state.classes.covars.shape == (c, k, d, d)
    assert state.prefixes.n_models == len(state.prefix_class) == c  # one beginning model per class
    assert state.online is not None and state.online.models.variances.shape[0] == c
    arrays = state.to_arrays()
    assert set(arrays) == ARRAYS | ONLINE_ARRAYS
    again = HmmState.from_arrays(arrays, c)
    for a, b in zip(again.to_arrays().values(), arrays.values(), strict=True):
        np.testing.assert_array_equal(a, b)
    path = tmp_path / 'hmm.npz'
    fitted.save(path)
    loaded = HmmRecognizer.load(path).state
    np.testing.assert_array_equal(loaded.classes.means, state.classes.means)
    np.testing.assert_array_equal(loaded.online.models.trans, state.online.models.trans)
    assert loaded.temperature == state.temperature and loaded.online.temperature == state.online.temperature
    one = state.classes.model(1)
    assert isinstance(one, GaussianHmms) and one.means.shape == (k, d)


def test_a_state_that_does_not_fit_its_classes_is_refused(fitted):
    arrays = fitted.state.to_arrays()
    with pytest.raises(ValueError, match='class models'):
        HmmState.from_arrays(arrays, len(SHAPES) + 1)
    with pytest.raises(ValueError, match='prefix models of unknown classes'):
        HmmState.from_arrays({**arrays, 'prefix_class': arrays['prefix_class'] + len(SHAPES)}, len(SHAPES))
    without = {k: v for k, v in arrays.items() if not k.startswith(('prefix_', 'online_'))}
    older = HmmState.from_arrays(without, len(SHAPES))  # files before the beginning and online models
    assert older.prefixes.n_models == 0 and older.online is None


def test_the_settings_page_lists_every_setting_with_its_doc():
    page = (Path(__file__).resolve().parents[3] / 'docs' / 'hmm_config.md').read_text()
    for cls in (HmmConfig, OnlineConfig):
        for name, doc in cls.field_docs().items():
            assert f'| `{name}` |' in page and doc in page, name


@pytest.mark.parametrize('online, why', [(None, 'online models without online settings'),
                                         ({'position': 0.0}, 'online models of 5 features, their settings make 3')])
def test_online_models_that_do_not_fit_their_settings_are_refused_at_load(fitted, tmp_path, online, why):
    """Loading classifies whole movements only (its probe); online models that their settings cannot feed would
    fail at the first movement in progress instead."""
    path = tmp_path / 'new.npz'
    fitted.save(path)
    bad = _rewrite(path, tmp_path, 'bad.npz', {**load_model(path).config, 'online': online})
    with pytest.raises(ModelFileError, match=why):
        HmmRecognizer.load(bad)
