"""The nodes' ROS interfaces as a robot integrator meets them (issue 14, issue 9's bodies).

A motion_detector and a dmp_recognizer with their default parameters (live: no sim time, sensor-data input
QoS) are probed by tests/graph_helpers/probe_interfaces.py: two bodies with the writer second, a best-effort
skeleton publisher, a late joiner on ``recognized_letter``, parameters changed at run time, the tag-writing
service and ``/diagnostics``. Every ROS process runs in a process group that dies with the test, in a domain
of its own (conftest.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from movement_common.tags import read_tags

pytestmark = [pytest.mark.ros, pytest.mark.timeout(600)]

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
MODEL = ROOT / 'ros2_ws' / 'models' / 'dmp_default.npz'


@pytest.fixture(scope='module')
def probe(tmp_path_factory, procs_module):
    if not MODEL.is_file():
        pytest.skip('needs the default DMP model (bash ros2_ws/setup.sh)')
    tmp = tmp_path_factory.mktemp('interfaces')
    logs = {name: open(tmp / f'{name}.log', 'w') for name in ('md', 'rec')}
    nodes = [procs_module.popen([PY, '-m', 'motion_detector.node'], stdout=logs['md'], stderr=subprocess.STDOUT),
             # open_set off at start: the probe's made-up stroke (a circle) is in no vocabulary; the probe turns
             # it on at run time.
             procs_module.popen([PY, '-m', 'dmp_recognizer.node', '--ros-args', '-p', f'model_path:={MODEL}',
                                 '-p', 'open_set:=false'], stdout=logs['rec'], stderr=subprocess.STDOUT)]
    tag_file = tmp / 'tags.xml'
    try:
        proc = procs_module.run([PY, str(ROOT / 'tests' / 'graph_helpers' / 'probe_interfaces.py'), str(tag_file)],
                                timeout=110)
    finally:
        codes = [procs_module.stop(n, timeout=15) for n in nodes]
        for fh in logs.values():
            fh.close()
    text = '\n'.join((tmp / f'{name}.log').read_text() for name in logs)
    assert proc.returncode == 0, proc.stdout + proc.stderr + text
    checks = {}
    for line in proc.stdout.splitlines():
        if line.startswith('{'):
            rec = json.loads(line)
            checks[rec.pop('check')] = rec
    assert checks.get('ready', {}).get('ok'), proc.stdout + text
    return checks, tag_file, codes, text


def test_best_effort_publisher_and_two_bodies_writer_second(probe):
    checks, _, _, _ = probe
    two = checks['two bodies']
    # Both bodies followed (samples from each), the movement is the second body's, and so is its letter.
    assert len(two['samples']) == 2 and all(b.startswith(('1_', '2_')) for b in two['samples']), two
    assert len(two['segments']) == 1 and two['segments'][0].startswith('2_'), two
    assert len(two['finals']) == 1 and two['finals'][0]['body_id'] == two['segments'][0], two
    assert two['finals'][0]['movement_id'] == 1 and two['letters'] == [two['finals'][0]['label']], two


def test_two_people_writing_at_once_are_both_recognized_each_as_its_own(probe):
    checks, _, _, _ = probe
    two = checks['two writers']
    assert sorted(b.split('_')[0] for b in two['segments']) == ['1', '2'], two
    assert sorted(f['body_id'] for f in two['finals']) == sorted(two['segments']), two
    first = checks['two bodies']['finals'][0]['label']
    assert [f['label'] for f in two['finals']] == [first, first], two  # the same circle, in each person's frame


def test_late_joiner_gets_no_old_letter_but_the_next_one(probe):
    checks, _, _, _ = probe
    assert checks['late joiner before a new letter']['letters'] == [], checks['late joiner before a new letter']
    after = checks['after reject_below 1.0']
    assert len(after['late_letters']) == 1, after


def test_reject_below_changed_at_run_time_takes_effect(probe):
    checks, _, _, _ = probe
    assert checks['set reject_below'] == {'refused': [True], 'accepted': [True]}
    first = checks['two bodies']['finals'][0]
    assert first['label'] != 'unknown' and first['confidence'] < 1.0, first
    after = checks['after reject_below 1.0']
    assert [f['label'] for f in after['finals']] == ['unknown'] and after['late_letters'] == ['unknown'], after


def test_open_set_turned_on_at_run_time_makes_the_circle_unknown_with_its_scores(probe):
    checks, _, _, _ = probe
    on = checks['after open_set true']
    assert on['accepted'] == [True, True] and len(on['finals']) == 1, on
    final = on['finals'][0]
    assert final['label'] == 'unknown' and final['n_results'] == 30 and abs(final['score_sum'] - 1.0) < 1e-6, on


def test_detector_threshold_changed_at_run_time_takes_effect(probe):
    checks, _, _, _ = probe
    assert checks['threshold 5.0'] == {'accepted': [True, True], 'new_segments': []}


def test_tag_writing_service(probe):
    checks, tag_file, _, _ = probe
    assert checks['write_tags without tag_file']['success'] is False
    assert checks['write_tags']['success'] is True, checks['write_tags']
    tags = read_tags(tag_file)
    # Every movement detected (one, two at once, one, one), each with the body that made it.
    assert sorted(t.source.split(':')[1].split('_')[0] for t in tags) == ['1', '2', '2', '2', '2'], tags


def test_diagnostics_say_rate_lag_and_faults_per_node(probe):
    checks, _, codes, text = probe
    st = checks['diagnostics']['statuses']
    md, rec = st.get('motion_detector'), st.get('dmp_recognizer')
    assert md is not None and rec is not None, st
    assert float(md['skeleton rate (Hz)']) > 0 or int(md['skeleton messages']) > 0, md
    # Bodies unseen for body_timeout_s (1 s, while the probe sets parameters) come back as new bodies.
    assert int(md['bodies seen']) >= 2 and int(md['movements']) == 5 and int(md['bad inputs']) == 0, md
    # The lag is a number (its size depends on the machine's load); a WARN says why.
    float(md['lag (s)'])
    assert md['level'] == 0 or md['message'] != 'ok', md
    assert int(rec['final recognitions']) == 5 and 'motion/samples rate (Hz)' in rec and 'lag (s)' in rec, rec
    assert codes == [0, 0] and 'Traceback' not in text, text


def test_the_replay_waits_for_the_ready_topics(tmp_path, procs):
    """As under ``ros2 launch`` (no launcher that waits): the source holds the first frame until every
    ``wait_for_ready`` topic is true."""
    bag = ROOT / 'bags' / 'lasa_short'
    log = tmp_path / 'source.log'
    with open(log, 'w') as fh:
        source = procs.popen([PY, '-m', 'skeleton_source.node', '--ros-args', '-p', f"bags:=['{bag}']",
                              '-p', 'rate:=10.0', '-p', 'duration:=1.0', '-p', "wait_for_ready:=['probe/ready']",
                              '-p', 'wait_for_subscribers:=1', '-p', 'wait_timeout_s:=30.0'],
                             stdout=fh, stderr=subprocess.STDOUT)
        gate = procs.run([PY, str(ROOT / 'tests' / 'graph_helpers' / 'ready_gate.py')], timeout=50)
        assert source.wait(timeout=40) == 0
    text = log.read_text()
    times = json.loads(gate.stdout.strip().splitlines()[-1])
    assert times['ready_at'] is not None and times['first_frame_at'] is not None, (times, text)
    assert times['first_frame_at'] > times['ready_at'], (times, text)
    assert 'ready: probe/ready' in text and 'not ready' not in text, text
