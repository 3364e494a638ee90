"""The shared node runner (movement_ros/runner.py): the executor parameter, timers, and a clean stop on a signal.

rclpy's ``EventsExecutor.spin()`` fired no timers on this machine and ignored SIGTERM, busy at 100 % CPU;
the runner spins it in ``spin_once`` steps. A detector and a DMP recognizer run in a namespace of their own:
the recognizer says ``inputs connected`` only from a steady-clock timer (its InputWatch), so the line proves
that timers fire; then each stops on SIGINT or SIGTERM with exit 0 and its closing line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / 'ros2_ws' / 'models' / 'dmp_default.npz'
NS = '/runner_test'


def _env(tmp: Path) -> dict[str, str]:
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '57'), ROS_LOG_DIR=str(tmp / 'log'),
                PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')


def _node(module: str, args: list[str], ros_args: list[str], env: dict, log: Path) -> subprocess.Popen:
    return subprocess.Popen(['timeout', '-s', 'KILL', '60', sys.executable, '-m', module, *args, '--ros-args',
                             '-r', f'__ns:={NS}', *ros_args],
                            env=env, stdout=open(log, 'w'), stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)


def _wait_for(log: Path, text: str, timeout: float = 40.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in log.read_text():
            return
        time.sleep(0.1)
    raise AssertionError(f'{text!r} not in {log}:\n{log.read_text()}')


@pytest.mark.parametrize('executor, stop', [('events', signal.SIGINT), ('events', signal.SIGTERM),
                                            ('single', signal.SIGINT)])
def test_timers_fire_and_a_signal_stops_the_node_cleanly(tmp_path, executor, stop):
    if not MODEL.is_file():
        pytest.skip('needs the default models (bash ros2_ws/setup.sh)')
    env = _env(tmp_path)
    exe = ['-p', f'executor:={executor}']
    det_log, rec_log = tmp_path / 'detector.log', tmp_path / 'recognizer.log'
    det = _node('motion_detector.node', [], exe, env, det_log)
    rec = _node('movement_ros.recognizer_node', ['dmp', 'dmp_recognizer.recognizer:DmpRecognizer'], exe, env,
                rec_log)
    try:
        _wait_for(rec_log, 'inputs connected')
        for proc in (rec, det):
            # timeout(1) forwards the signal to the node; a node that ignores it would be killed at 60 s.
            proc.send_signal(stop)
            started = time.monotonic()
            assert proc.wait(timeout=20) == 0, (rec_log.read_text(), det_log.read_text())
            assert time.monotonic() - started < 10.0
    finally:
        for proc in (rec, det):
            if proc.poll() is None:
                proc.kill()
    assert 'final and 0 partial recognitions' in rec_log.read_text()
    assert 'input messages' in det_log.read_text()   # the detector's closing line


def test_an_unknown_executor_stops_the_node_at_start_with_one_line(tmp_path):
    log = tmp_path / 'detector.log'
    proc = _node('motion_detector.node', [], ['-p', 'executor:=threads'], _env(tmp_path), log)
    assert proc.wait(timeout=60) == 78   # EX_CONFIG: a restart would repeat it (runner.START_FAILURE)
    text = log.read_text()
    assert 'cannot start' in text and 'executor' in text and 'Traceback' not in text
