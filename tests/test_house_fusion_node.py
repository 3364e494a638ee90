"""The house_fusion node over DDS: one letter per real movement, non-letters and bad input logged, not published.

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
    node = procs.popen([PY, '-m', 'movement_ros.house_fusion', '--ros-args', '-p', 'hold_s:=0.3'],
                       stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    try:
        assert not ready_watch.wait(['house_fusion'], 60.0), log.read_text()
        feed = procs.run([PY, str(ROOT / 'tests' / 'graph_helpers' / 'feed_house_fusion.py'), '4.0'], timeout=60)
        assert feed.returncode == 0, feed.stderr
        got = json.loads(feed.stdout.strip().splitlines()[-1])
    finally:
        procs.stop(node, timeout=15)
    text = log.read_text()
    assert got['labels'] == ['A', 'C'], text
    first, second = got['letters']
    assert first['label'] == 'A' and first['cams'] == ['front', 'side'] and first['n'] == 4
    assert second == {'label': 'C', 'body': 'b1', 'camera': 'side', 'n': 2, 'cams': ['side']}
    assert 'no letter (confidence' in text
    assert 'unusable recognition' in text and 'no class scores' in text
    assert node.returncode in (0, -2, 130), text
