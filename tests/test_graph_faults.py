"""Bad input and faults: every kind is fed to the running nodes, which stay alive and say why, once.

Each ROS process (the nodes and the feeder) runs in a process group that dies with the test, in a domain of the
test's own (conftest.py); the nodes are fed once their latched ``~/ready`` is true.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(600)]

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
DTW = 'movement_common.baselines:DtwNearestNeighbour'


def _start(procs, cmd: list[str], log: Path) -> subprocess.Popen:
    return procs.popen(cmd, stdout=open(log, 'w'), stderr=subprocess.STDOUT)


def _wait_for(log: Path, text: str, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        content = log.read_text() if log.exists() else ''
        if text in content:
            return content
        time.sleep(0.1)
    raise AssertionError(f'{text!r} not in {log}:\n{log.read_text() if log.exists() else ""}')


@pytest.fixture(scope='module')
def dtw_model():
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'dtw.npz'
        subprocess.run([PY, '-m', 'movrec.cli', 'train', '--recognizer', 'dtw', '--data', 'lasa', '--split',
                        'train', '--out', str(path)], check=True, capture_output=True, timeout=300)
        yield path


def test_nodes_survive_every_bad_input_and_say_why(dtw_model, tmp_path, procs, ready_watch):
    md_log, rec_log, feed_log = tmp_path / 'md.log', tmp_path / 'rec.log', tmp_path / 'feed.log'
    md = _start(procs, [PY, '-m', 'motion_detector.node', '--ros-args', '-p', 'clock_jump_s:=1.0', '-p', 'input:=both',
                        '-p', 'input_qos:=replay', '-p', 'body_timeout_s:=1.0'], md_log)
    rec = _start(procs, [PY, '-m', 'movement_ros.recognizer_node', 'dtw', DTW, '--ros-args',
                         '-r', '__node:=dtw_recognizer', '-p', f'model_path:={dtw_model}',
                         '-p', 'primary_recognizer:=dtw'], rec_log)
    try:
        late = ready_watch.wait(['motion_detector', 'dtw_recognizer'], 60.0)
        assert not late, (late, md_log.read_text(), rec_log.read_text())
        feeder = _start(procs, [PY, str(ROOT / 'tests' / 'graph_helpers' / 'feed_bad_inputs.py')], feed_log)
        assert feeder.wait(timeout=70) == 0, feed_log.read_text()
        assert 'fed good movement' in feed_log.read_text()
        md_text = _wait_for(md_log, 'movement ')  # the good movement after all the bad input
        rec_text = _wait_for(rec_log, 'movement ')
        assert md.poll() is None and rec.poll() is None, 'a node died on bad input'
        for kind in ('non-finite coordinates', 'empty skeleton', 'joint count mismatch', 'hand not tracked',
                     'missing hand joint', 'duplicate stamp', 'stamp out of order', 'clock jump', 'missing joints'):
            assert md_text.count(f'bad input [{kind}]') == 1, (kind, md_text)
        # The house: the complete Azure body beside the broken one was read, the second camera's body 1 is a
        # body of its own, the silent camera's body and the old id expired, the good movement is the new id's.
        assert 'body 8_' in md_text and 'sensor id 1, frame second_camera' in md_text, md_text
        assert md_text.count('body 1_1 gone') == 1, md_text
        assert 'gone (not seen for' in md_text.split('sensor id 1, frame second_camera')[1], md_text
        assert 'of body 3_' in _wait_for(md_log, 'of body 3_'), md_text
        assert 'of body 3_' in _wait_for(rec_log, 'of body 3_'), rec_log.read_text()
        for kind in ('short segment', 'zero-extent segment', 'empty segment'):
            assert rec_text.count(f'bad input [{kind}]') == 1, (kind, rec_text)
    finally:
        codes = (procs.stop(md), procs.stop(rec))
    assert codes == (0, 0)
    md_text = md_log.read_text()
    assert 'bad input totals:' in md_text and 'non-finite coordinates x4' in md_text, md_text
    assert 'Traceback' not in md_text + rec_log.read_text()


@pytest.mark.parametrize('content', [None, b'not a model at all', b'PK\x03\x04truncated'])
def test_missing_or_corrupt_model_stops_the_node_with_one_message(tmp_path, procs, content):
    model = tmp_path / 'model.npz'
    if content is not None:
        model.write_bytes(content)
    log = tmp_path / 'rec.log'
    cmd = [PY, '-m', 'dmp_recognizer.node', '--ros-args', '-p', f'model_path:={model}']
    proc = _start(procs, cmd, log)
    assert proc.wait(timeout=40) == 78   # EX_CONFIG (runner.START_FAILURE)
    text = log.read_text()
    assert text.count('[FATAL]') == 1 and str(model) in text and 'Traceback' not in text, text


def test_out_of_range_parameter_is_refused_with_its_range(tmp_path, procs):
    log = tmp_path / 'md.log'
    proc = _start(procs, [PY, '-m', 'motion_detector.node', '--ros-args', '-p', 'window_s:=100.0'], log)
    assert proc.wait(timeout=40) == 78   # EX_CONFIG (runner.START_FAILURE)
    text = log.read_text()
    assert 'window_s' in text and '[0.02, 5.0]' in text and 'Traceback' not in text, text
