"""The development splits of early recognition (movrec/lab/early_dev.py): never the canonical test letters in the
leave-out splits, seeded random splits, options parsed strictly, curves averaged over the splits."""

import pytest

from movement_common.datasets import LASA_TEST_DEMOS
from movrec.lab.early_dev import development_curves, development_splits, parse_overrides

SHAPES = ['Angle', 'Line', 'Sine']


def test_splits_are_seeded_and_the_leave_out_ones_use_training_demos_only():
    splits = development_splits(seeds=(100, 101), shapes=SHAPES)
    assert [name for name, _, _ in splits] == ['random100', 'random101', 'leave-out-demo1', 'leave-out-demo2',
                                                'leave-out-demo3']
    for name, train, test in splits:
        per_class = 2 if name.startswith('leave') else 3
        assert len(train) == per_class * len(SHAPES) and {s.label for s in train} == set(SHAPES)
        assert not {s.source for s in train} & {s.source for s in test}
        if name.startswith('leave'):
            assert not any(s.meta['demo'] in LASA_TEST_DEMOS for s in train + test)
    again = development_splits(seeds=(100,), shapes=SHAPES)[0]
    assert [s.source for s in again[2]] == [s.source for s in splits[0][2]]
    assert [s.source for s in splits[0][2]] != [s.source for s in splits[1][2]]


def test_options_are_json_values():
    assert parse_overrides(['prefix_length_prior=0.5', 'prefix_fractions=[0.2, 0.5]']) == {
        'prefix_length_prior': 0.5, 'prefix_fractions': [0.2, 0.5]}
    for bad in ('prefix_length_prior', '=1', 'prefix_scale=joint'):
        with pytest.raises(ValueError):
            parse_overrides([bad])


def test_the_mean_curve_weighs_every_split_alike():
    result = development_curves('dmp', overrides={'prefix_copies': 0, 'augment': 0}, seeds=(100,), shapes=SHAPES,
                                log=lambda line: None)
    assert result['letters'] == sum(s['letters'] for s in result['splits'].values()) == 4 * 3 + 3 * 3
    for k, v in result['mean'].items():
        assert v == pytest.approx(sum(s['curve'][k] for s in result['splits'].values()) / 4, abs=0.01)
    assert result['mean']['1'] >= 90.0  # three easy shapes, whole letters
    with pytest.raises(ValueError):
        development_curves('dmp', overrides={'no_such_option': 1}, seeds=(100,), shapes=SHAPES)


def test_the_command_refuses_bad_options_and_outputs_before_training(tmp_path, capsys):
    from movrec import cli

    assert cli.main(['experiment', 'early', '--set', 'prefix_length_prior', '--out', str(tmp_path / 'a')]) == 2
    assert 'KEY=VALUE' in capsys.readouterr().err
    (tmp_path / 'file').write_text('')
    assert cli.main(['experiment', 'early', '--out', str(tmp_path / 'file')]) == 2
    assert 'not a directory' in capsys.readouterr().err
