"""The recognition-core commands as a user runs them: train, evaluate, experiment (quick), and their errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from movement_common.datasets import load_lasa, write_labelled_dir
from movement_common.model_io import load_model
from movrec.cli import main

MOVREC = [sys.executable, '-m', 'movrec.cli']


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*MOVREC, *args], capture_output=True, text=True, timeout=540)


@pytest.fixture(scope='module')
def small_dir(tmp_path_factory):
    """Five LASA shapes in the user CSV directory format."""
    root = tmp_path_factory.mktemp('data')
    shapes = ['GShape', 'Sine', 'Zshape', 'WShape', 'Angle']
    write_labelled_dir(load_lasa(shapes=shapes), root, columns=['x', 'y'])
    return root


@pytest.mark.slow
def test_train_and_evaluate_on_a_user_directory(small_dir, tmp_path):
    model = tmp_path / 'dmp.npz'
    assert main(['train', '--recognizer', 'dmp', '--data', str(small_dir), '--split', 'train',
                 '--out', str(model)]) == 0
    out = tmp_path / 'eval.json'
    assert main(['evaluate', '--model', str(model), '--data', str(small_dir), '--split', 'test',
                 '--condition', 'snr:20', '--early', '--json', str(out)]) == 0
    result = json.loads(out.read_text())
    assert result['n'] == 20 and result['accuracy'] >= 0.9  # 4 of the 7 demos of each class test
    curve = result['early_curve']
    assert list(curve) == ['0.2', '0.3', '0.4', '0.5', '0.6', '0.7', '0.8', '0.9', '1'] and curve['1'] >= 0.8
    assert curve['0.5'] >= 0.5  # half of a letter already says which of the 5 it is, mostly
    assert set(result) >= {'accuracy', 'n', 'per_class', 'confusion', 'records'}
    record = result['records'][0]
    assert set(record) == {'source', 'true', 'predicted', 'scores'}
    assert abs(sum(record['scores'].values()) - 1.0) < 1e-4


def test_a_train_and_a_test_folder_are_the_split(tmp_path, capsys):
    """A user's train/ and test/ folders: train uses all of train/, evaluate all of test/, and both say so."""
    shapes = ['GShape', 'Sine', 'Zshape', 'WShape', 'Angle']
    write_labelled_dir(load_lasa(demos=[1, 2, 3], shapes=shapes), tmp_path / 'data' / 'train', columns=['x', 'y'])
    write_labelled_dir(load_lasa(demos=[4, 5, 6, 7], shapes=shapes), tmp_path / 'data' / 'test', columns=['x', 'y'])
    model, out = tmp_path / 'dmp.npz', tmp_path / 'eval.json'
    assert main(['train', '--recognizer', 'dmp', '--config', 'default', '--data', str(tmp_path / 'data'),
                 '--out', str(model)]) == 0
    assert 'data: 15 of 35 trajectories' in capsys.readouterr().out
    assert load_model(model).summary['n_train'] == 15
    assert main(['evaluate', '--model', str(model), '--data', str(tmp_path / 'data'), '--json', str(out)]) == 0
    assert 'data: 20 of 35 trajectories' in capsys.readouterr().out
    result = json.loads(out.read_text())
    assert result['n'] == 20 and result['accuracy'] >= 0.9
    assert {Path(r['source']).parent.parent.name for r in result['records']} == {'test'}


def test_a_plain_directory_is_used_whole(small_dir, tmp_path, capsys):
    """No split in the data and no --split: train and evaluate take every trajectory and say why."""
    model = tmp_path / 'dmp.npz'
    assert main(['train', '--recognizer', 'dmp', '--config', 'default', '--data', str(small_dir),
                 '--out', str(model)]) == 0
    printed = capsys.readouterr().out
    assert 'data: 35 of 35 trajectories' in printed and 'used whole' in printed
    assert load_model(model).summary['n_train'] == 35
    out = tmp_path / 'eval.json'
    assert main(['evaluate', '--model', str(model), '--data', str(small_dir), '--json', str(out)]) == 0
    assert json.loads(out.read_text())['n'] == 35
    assert main(['evaluate', '--model', str(model), '--data', str(small_dir), '--split', 'test']) == 0
    printed = capsys.readouterr().out
    assert 'data: 20 of 35 trajectories' in printed and 'seeded per-class split' in printed


def test_thesis_dmp_trains_and_evaluates_on_lasa(tmp_path):
    model = tmp_path / 'thesis.npz'
    assert main(['train', '--recognizer', 'dmp', '--config', 'thesis', '--data', 'lasa', '--out', str(model)]) == 0
    out = tmp_path / 'e.json'
    assert main(['evaluate', '--model', str(model), '--data', 'lasa', '--json', str(out)]) == 0
    result = json.loads(out.read_text())
    assert result['n'] == 120
    assert 0.3 < result['accuracy'] < 0.7  # the thesis method as written is weak on real handwriting


@pytest.mark.parametrize('args, message', [
    (['evaluate', '--model', '/nonexistent/m.npz', '--data', 'lasa'], 'model file not found'),
    (['train', '--recognizer', 'dmp', '--data', '/nonexistent/dir', '--out', 'x.npz'], 'not a directory'),
    (['train', '--recognizer', 'dmp', '--config', 'best', '--data', 'lasa', '--out', 'x.npz'],
     'unknown dmp configuration'),
    (['evaluate', '--model', 'MODEL', '--data', 'lasa', '--condition', 'fog'], 'unknown condition'),
])
def test_errors_are_one_line_without_traceback(tmp_path, args, message):
    model = tmp_path / 'm.npz'
    if 'MODEL' in args:
        assert main(['train', '--recognizer', 'dmp', '--config', 'thesis', '--data', 'lasa', '--out', str(model)]) == 0
        args = [str(model) if a == 'MODEL' else a for a in args]
    proc = run(*args)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr
    assert proc.stderr.startswith('movrec: error:') and message in proc.stderr


def test_bad_csv_in_a_directory_names_the_file(tmp_path):
    bad = tmp_path / 'a' / 'one.csv'
    bad.parent.mkdir()
    bad.write_text('t,x\n0,1\n1,oops\n')
    proc = run('train', '--recognizer', 'dmp', '--data', str(tmp_path), '--out', str(tmp_path / 'm.npz'))
    assert proc.returncode == 2 and f'{bad}:3: non-numeric cell' in proc.stderr


@pytest.mark.slow
@pytest.mark.timeout(900)   # CPU-bound: 300 s ran out with three suites on the two loaded cores
def test_quick_thesis_experiment_writes_report_and_plots(tmp_path):
    proc = run('experiment', 'thesis', '--quick', '--out', str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = (tmp_path / 'report.md').read_text()
    for heading in ('Table 1', 'Table 2', 'Tables 3 and 4', 'Figure 71', 'figure 60', 'figure 66', 'figure 64'):
        assert heading in report
    data = json.loads((tmp_path / 'report.json').read_text())
    assert set(data['accuracy']) == {'DMP thesis', 'DMP default', 'HMM thesis', 'HMM default', 'DTW-1NN'}
    assert data['accuracy']['DMP default']['original']['canonical'] >= 0.9
    for png in ('tables_2_4.png', 'fig71_snr.png', 'fig60_hmm_states.png', 'fig64_reproduction_error.png',
                'fig66_dmp_gaussians.png'):
        assert (tmp_path / png).stat().st_size > 10_000
    assert '[' in proc.stderr and '/20]' in proc.stderr  # progress lines
    assert Path(tmp_path / 'report.md').exists()


def test_the_command_table_names_what_each_module_registers():
    import argparse
    import importlib

    from movrec.cli import COMMAND_MODULES, COMMANDS

    registered = {}
    for name in COMMAND_MODULES:
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(name).register(sub)
        registered.update(dict.fromkeys(sub.choices, name))
    assert registered == COMMANDS


def test_a_command_imports_only_its_own_module():
    """``movrec autotag`` builds the parser of autotag alone: no training, datasets or other commands' imports
    before it runs (a fresh interpreter, so nothing was imported by other tests); ``movrec --help`` lists all."""
    code = ('import sys; from movrec.cli import build_parser; p = build_parser(["autotag", "x"]); '
            'print(sorted(m for m in sys.modules if m.startswith("movrec.commands.")), '
            '"movement_common.datasets" in sys.modules, "numpy" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == ["['movrec.commands.autotag']", 'False', 'False']
    helped = run('--help')
    assert helped.returncode == 0 and 'autotag' in helped.stdout and 'train' in helped.stdout
    assert run('autotag', '--help').returncode == 0
