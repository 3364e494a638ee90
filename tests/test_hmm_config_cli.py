"""A model file whose HMM settings are wrong is refused by the command line with one line naming the setting."""

from __future__ import annotations

import pytest

from hmm_recognizer.recognizer import HmmRecognizer
from movement_common.datasets import load_lasa
from movement_common.model_io import ModelFile, load_model, save_model
from movrec.cli import main


@pytest.fixture(scope='module')
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp('hmm') / 'hmm.npz'
    rec = HmmRecognizer('default', prefix_fractions=[], online=None, n_iter=3, temperature=1.0)
    rec.fit_samples(load_lasa((1, 2), ['Angle', 'GShape'])).save(path)
    return path


@pytest.mark.parametrize('change, named', [({'n_stats': 4}, "unknown hmm option 'n_stats'"),
                                           ({'covariance_type': 7}, 'covariance_type must be a text'),
                                           ({'online': {'lag': 'three'}}, 'online: lag must be an integer')])
def test_evaluate_refuses_a_model_with_a_wrong_setting_naming_it(model, tmp_path, capsys, change, named):
    m = load_model(model)
    bad = tmp_path / 'bad.npz'
    save_model(bad, ModelFile(m.kind, {**m.config, **change}, m.class_names, m.arrays, m.summary))
    assert main(['evaluate', '--model', str(model), '--data', 'lasa']) == 0
    capsys.readouterr()
    assert main(['evaluate', '--model', str(bad), '--data', 'lasa']) == 2
    err = capsys.readouterr().err
    assert 'bad hmm configuration in the model file' in err and named in err
    assert 'Traceback' not in err
