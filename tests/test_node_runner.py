"""The shared node runner (movement_ros/runner.py): the executor parameter, timers, and a clean stop on a signal.

rclpy's ``EventsExecutor.spin()`` fired no timers on this machine and ignored SIGTERM, busy at 100 % CPU;
the runner spins it in ``spin_once`` steps. A detector and a DMP recognizer run in a namespace of their own:
the recognizer's latched ``~/ready`` turns true only from a steady-clock timer (its InputWatch), so it proves
that timers fire; then each stops on SIGINT or SIGTERM with exit 0 and its closing line. Each runs in a process
group that dies with the test, in a domain of the test's own (conftest.py).
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / 'ros2_ws' / 'models' / 'dmp_default.npz'
NS = '/runner_test'


def _node(procs, module: str, args: list[str], ros_args: list[str], log: Path) -> subprocess.Popen:
    return procs.popen([sys.executable, '-m', module, *args, '--ros-args', '-r', f'__ns:={NS}', *ros_args],
                       stdout=open(log, 'w'), stderr=subprocess.STDOUT)


@pytest.mark.parametrize('executor, stop', [('events', signal.SIGINT), ('events', signal.SIGTERM),
                                            ('single', signal.SIGINT)])
def test_timers_fire_and_a_signal_stops_the_node_cleanly(tmp_path, procs, ready_watch, executor, stop):
    if not MODEL.is_file():
        pytest.skip('needs the default models (bash ros2_ws/setup.sh)')
    exe = ['-p', f'executor:={executor}']
    det_log, rec_log = tmp_path / 'detector.log', tmp_path / 'recognizer.log'
    det = _node(procs, 'motion_detector.node', [], exe, det_log)
    rec = _node(procs, 'movement_ros.recognizer_node', ['dmp', 'dmp_recognizer.recognizer:DmpRecognizer'], exe,
                rec_log)
    late = ready_watch.wait([f'{NS[1:]}/dmp_recognizer', f'{NS[1:]}/motion_detector'], 60.0)
    assert not late, (late, rec_log.read_text(), det_log.read_text())
    assert 'inputs connected' in rec_log.read_text()
    for proc in (rec, det):
        proc.send_signal(stop)  # to the node itself; a node that ignores it is killed at teardown
        try:
            code = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            code = None
        assert code == 0, (rec_log.read_text(), det_log.read_text())
    assert 'final and 0 partial recognitions' in rec_log.read_text()
    assert 'input messages' in det_log.read_text()   # the detector's closing line


def test_an_unknown_executor_stops_the_node_at_start_with_one_line(tmp_path, procs):
    log = tmp_path / 'detector.log'
    proc = _node(procs, 'motion_detector.node', [], ['-p', 'executor:=threads'], log)
    assert proc.wait(timeout=60) == 78   # EX_CONFIG: a restart would repeat it (runner.START_FAILURE)
    text = log.read_text()
    assert 'cannot start' in text and 'executor' in text and 'Traceback' not in text
