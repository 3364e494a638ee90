"""The house_fusion node over DDS: one letter per real movement and room, typed events (movement ended, letter,
correction) with one event id, a dead recognizer no obstacle, non-letters and bad input logged, not published.

Each ROS process runs in a process group that dies with the test, in a domain of the test's own (conftest.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def test_house_fusion_publishes_each_letter_once_and_rejects_the_rest(tmp_path, procs, ready_watch):
    log = tmp_path / 'fusion.log'
    house = tmp_path / 'house.yaml'
    house.write_text(HOUSE)
    node = procs.popen([PY, '-m', 'movement_ros.house_fusion', '--ros-args', '-p', f'house_file:={house}'],
                       stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    try:
        assert not ready_watch.wait(['house_fusion'], 60.0), log.read_text()
        feed = procs.run([PY, str(ROOT / 'tests' / 'graph_helpers' / 'feed_house_fusion.py'), '4.0'], timeout=60)
        assert feed.returncode == 0, feed.stderr
        got = json.loads(feed.stdout.strip().splitlines()[-1])
    finally:
        procs.stop(node, timeout=15)
    text = log.read_text()
    events = got['letters']
    # recognized_letter: the label of every LETTER and CORRECTION (the lone camera's A, then its correction B)
    assert sorted(got['labels']) == sorted(e['label'] for e in events if e['kind'] in (0, 1)), text
    # What a robot keeps: per event the last LETTER/CORRECTION unless retracted. On a loaded machine a view whose
    # segment came after the wait may have sent a letter of its own, retracted once it joins the other camera's.
    kept: dict = {}
    for e in events:
        if e['kind'] in (0, 1):
            kept[e['id']] = e
        elif e['kind'] == 2:
            kept.pop(e['id'], None)
    assert sorted(e['label'] for e in kept.values()) == ['A', 'B', 'B', 'C'], events
    letters = [e for e in events if e['kind'] == 0 and e['id'] in kept]
    # One letter for the writer seen by both cameras.
    (a,) = [e for e in letters if e['camera'] in ('front', 'side') and e['label'] == 'A']
    assert set(a['cams']) <= {'front', 'side'} and a['n'] >= 1 and a['room'] == 'living' and a['frame'] == 'house'
    assert all(abs(v - w) < 0.06 for v, w in zip(a['position'], (2.0, 0.0, 1.0), strict=True)), a
    kitchen = next(e for e in letters if e['camera'] == 'kitchen')
    assert kitchen['label'] == 'B' and kitchen['room'] == 'kitchen' and kitchen['position'][0] != kitchen['position'][0]
    c = next(e for e in letters if e['label'] == 'C')
    assert c['camera'] == 'side' and c['body'] == 'b1' and c['n'] == 1        # the HMM never answered
    lone = [e for e in events if e['camera'] == '']
    assert sorted(e['kind'] for e in lone) == [0, 1, 3] and len({e['id'] for e in lone}) == 1
    assert [(e['label'], e['revision']) for e in lone if e['kind'] != 3] == [('A', 0), ('B', 1)]
    ended = [e for e in events if e['kind'] == 3]
    assert len(ended) == 4 and all(e['label'] == '' for e in ended)         # one per movement with a segment
    assert {e['id'] for e in letters} <= {e['id'] for e in ended}           # every letter's movement ended
    assert 'no letter (confidence' in text
    assert "camera 'kitchen' is not in the house file" in text
    assert 'unusable recognition' in text and 'no class scores' in text
    assert node.returncode in (0, -2, 130), text


HOUSE = """
cameras:
  - {name: front, room: living, position: [0, 0, 1], rpy_deg: [0, 0, 0]}
  - {name: side, room: living, position: [2, -2, 1], rpy_deg: [0, 0, 90]}
shared_views: [[front, side]]
"""


def test_house_fusion_refuses_a_bad_house_file_with_one_line(tmp_path, procs):
    house = tmp_path / 'house.yaml'
    house.write_text(HOUSE.replace('[[front, side]]', '[[front, garage]]'))
    run = procs.run([PY, '-m', 'movement_ros.house_fusion', '--ros-args', '-p', f'house_file:={house}'], timeout=70)
    assert run.returncode == 78   # EX_CONFIG (runner.START_FAILURE): a restart would fail again
    out = run.stdout + run.stderr
    assert 'cannot start' in out and "names camera(s) ['garage']" in out and 'Traceback' not in out, out
