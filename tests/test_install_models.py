"""Default-model lookup (movement_ros.model_paths) and ``movrec install-models``, on fake ament prefixes."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from movement_ros import model_paths

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / 'ros2_ws' / 'models'
MOVREC = [sys.executable, '-m', 'movrec.cli']


def fake_prefix(root: Path, package: str) -> Path:
    """An ament prefix holding ``package`` (its resource-index marker and share/ directory)."""
    (root / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True, exist_ok=True)
    (root / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).touch()
    (root / 'share' / package).mkdir(parents=True, exist_ok=True)
    return root


def needs_models():
    if not all((MODELS / f'{k}_default.npz').is_file() for k in ('dmp', 'hmm')):
        pytest.skip('default models not trained (run bash ros2_ws/setup.sh)')


def test_lookup_order_env_then_share_then_source_tree(tmp_path, monkeypatch):
    monkeypatch.delenv(model_paths.MODELS_DIR_ENV, raising=False)
    prefix = fake_prefix(tmp_path / 'install', 'dmp_recognizer')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    monkeypatch.chdir(tmp_path)
    share_model = prefix / 'share' / 'dmp_recognizer' / 'models' / 'dmp_default.npz'
    # Nothing installed: the share path is named (where install-models puts it), then the source tree.
    assert model_paths.model_candidates('dmp')[0] == share_model
    if (MODELS / 'dmp_default.npz').is_file():
        assert model_paths.default_model_path('dmp') == MODELS / 'dmp_default.npz'  # the editable venv's
    share_model.parent.mkdir(parents=True)
    share_model.write_bytes(b'x')
    assert model_paths.default_model_path('dmp') == share_model
    monkeypatch.setenv(model_paths.MODELS_DIR_ENV, str(tmp_path / 'mine'))
    assert model_paths.default_model_path('dmp') == tmp_path / 'mine' / 'dmp_default.npz'


def test_no_ament_index_is_no_error(monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    monkeypatch.delenv(model_paths.MODELS_DIR_ENV, raising=False)
    assert model_paths.installed_models_dir('dmp') is None
    assert model_paths.default_model_path('dmp').name == 'dmp_default.npz'


def run_movrec(args, env_prefix: Path | None, cwd: Path) -> subprocess.CompletedProcess:
    import os
    env = dict(os.environ)
    env.pop(model_paths.MODELS_DIR_ENV, None)
    if env_prefix is None:
        env.pop('AMENT_PREFIX_PATH', None)
    else:
        env['AMENT_PREFIX_PATH'] = str(env_prefix)
    return subprocess.run([*MOVREC, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_install_models_copies_into_the_share_directories_found_through_the_index(tmp_path):
    needs_models()
    prefix = tmp_path / 'install'
    for kind in ('dmp', 'hmm'):
        fake_prefix(prefix, f'{kind}_recognizer')
    done = run_movrec(['install-models', '--from', str(MODELS)], prefix, tmp_path)
    assert done.returncode == 0, done.stderr
    for kind in ('dmp', 'hmm'):
        installed = prefix / 'share' / f'{kind}_recognizer' / 'models' / f'{kind}_default.npz'
        assert installed.read_bytes() == (MODELS / f'{kind}_default.npz').read_bytes()
    assert not list(prefix.rglob('*.part'))


def test_install_models_refuses_a_foreign_model_and_a_missing_index(tmp_path):
    needs_models()
    wrong = tmp_path / 'wrong'
    wrong.mkdir()
    shutil.copyfile(MODELS / 'hmm_default.npz', wrong / 'dmp_default.npz')
    done = run_movrec(['install-models', '--recognizer', 'dmp', '--from', str(wrong), '--dir', str(tmp_path / 'o')],
                      None, tmp_path)
    assert done.returncode == 2 and "holds a 'hmm' model" in done.stderr, done.stderr
    assert not (tmp_path / 'o' / 'dmp_default.npz').exists()
    done = run_movrec(['install-models', '--recognizer', 'dmp', '--from', str(MODELS)], None, tmp_path)
    assert done.returncode == 2 and 'not in the ament index' in done.stderr and 'Traceback' not in done.stderr


def test_params_file_from_the_checkout_else_from_the_installed_share(tmp_path, monkeypatch):
    from movrec.launch import graph

    assert graph.default_params_file() == ROOT / 'src' / 'movrec_bringup' / 'config' / 'recognition.yaml'
    prefix = fake_prefix(tmp_path / 'install', 'movrec_bringup')
    installed = prefix / 'share' / 'movrec_bringup' / 'config' / 'recognition.yaml'
    installed.parent.mkdir(parents=True)
    installed.write_text('/**:\n  ros__parameters: {}\n')
    monkeypatch.setattr(graph, 'repo_root', lambda: None)   # an install tree used outside the checkout
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    assert graph.default_params_file() == installed
    monkeypatch.delenv('AMENT_PREFIX_PATH')
    assert graph.default_params_file() is None
