"""First start of an install tree without models: a recognizer node with ``auto_train`` trains its default model
where the next start finds it (movement_ros/model_paths.py), and without it stops at start with exit 78."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from movement_common.model_io import load_model
from movement_ros import model_paths

pytestmark = pytest.mark.ros


def _start(procs, models: Path, log: Path, *ros_args: str) -> subprocess.Popen:
    return procs.popen([sys.executable, '-m', 'dmp_recognizer.node', '--ros-args', '-r', '__ns:=/auto_train_test',
                        *ros_args], env=dict(procs.env, MOVREC_MODELS_DIR=str(models)), stdout=open(log, 'w'),
                       stderr=subprocess.STDOUT)


def _wait_ready(proc: subprocess.Popen, log: Path, timeout: float = 200.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if '; ready' in log.read_text():
            proc.terminate()
            proc.wait(timeout=30)
            return log.read_text()
        time.sleep(0.2)
    proc.kill()
    raise AssertionError(f'not ready (exit {proc.poll()}):\n{log.read_text()}')


def test_without_auto_train_a_missing_model_stops_the_node_at_start(tmp_path, procs):
    log = tmp_path / 'no_model.log'
    proc = _start(procs, tmp_path / 'empty', log)
    assert proc.wait(timeout=120) == 78, log.read_text()   # EX_CONFIG: the launch file ends the launch on it
    text = log.read_text()
    assert 'cannot start' in text and 'dmp_default.npz' in text and 'Traceback' not in text


def test_auto_train_trains_the_default_model_once_and_the_next_start_loads_it(tmp_path, procs):
    models = tmp_path / 'models'
    first = _wait_ready(_start(procs, models, tmp_path / 'first.log', '-p', 'auto_train:=true'),
                        tmp_path / 'first.log')
    trained = models / 'dmp_default.npz'
    assert 'auto_train: training it' in first and 'trained the default dmp model' in first, first
    assert load_model(trained).kind == 'dmp'
    assert [p.name for p in models.iterdir()] == ['dmp_default.npz']   # no partial file left behind
    stamp = trained.stat().st_mtime_ns
    second = _wait_ready(_start(procs, models, tmp_path / 'second.log', '-p', 'auto_train:=true'),
                         tmp_path / 'second.log')
    assert 'training' not in second and str(trained) in second, second
    assert trained.stat().st_mtime_ns == stamp


def test_the_user_cache_is_the_last_place_looked_at_and_where_auto_train_writes(tmp_path, monkeypatch):
    monkeypatch.delenv(model_paths.MODELS_DIR_ENV, raising=False)
    monkeypatch.delenv(model_paths.CACHE_DIR_ENV, raising=False)
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'xdg'))
    cache = tmp_path / 'xdg' / 'movrec' / 'models'
    assert model_paths.model_candidates('hmm')[-1] == cache / 'hmm_default.npz'
    assert model_paths.auto_train_target('hmm') == cache / 'hmm_default.npz'
    monkeypatch.setenv(model_paths.CACHE_DIR_ENV, str(tmp_path / 'mine'))
    assert model_paths.auto_train_target('dmp') == tmp_path / 'mine' / 'dmp_default.npz'
    monkeypatch.setenv(model_paths.MODELS_DIR_ENV, str(tmp_path / 'only'))
    assert model_paths.auto_train_target('dmp') == tmp_path / 'only' / 'dmp_default.npz'
