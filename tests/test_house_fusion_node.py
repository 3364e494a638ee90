"""The house_fusion node over DDS: one letter per real movement, non-letters and bad input logged, not published.

Each ROS process runs under ``timeout -s KILL``; DDS on loopback, the run's ROS_DOMAIN_ID.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
DOMAIN = os.environ.get('ROS_DOMAIN_ID', '57')


def test_house_fusion_publishes_each_letter_once_and_rejects_the_rest(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=DOMAIN,
               ROS_LOG_DIR=str(tmp_path / 'log'), PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    log = tmp_path / 'fusion.log'
    node = subprocess.Popen(['timeout', '-s', 'KILL', '60', PY, '-m', 'movement_ros.house_fusion',
                             '--ros-args', '-p', 'hold_s:=0.3'],
                            env=env, stdout=open(log, 'w'), stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        feed = subprocess.run(['timeout', '-s', 'KILL', '50', PY, str(ROOT / 'tests' / 'graph_helpers' /
                                                                        'feed_house_fusion.py'), '4.0'],
                              env=env, capture_output=True, text=True, timeout=60)
        assert feed.returncode == 0, feed.stderr
        got = json.loads(feed.stdout.strip().splitlines()[-1])
    finally:
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
    text = log.read_text()
    assert got['labels'] == ['A', 'C'], text
    first, second = got['letters']
    assert first['label'] == 'A' and first['cams'] == ['front', 'side'] and first['n'] == 4
    assert second == {'label': 'C', 'body': 'b1', 'camera': 'side', 'n': 2, 'cams': ['side']}
    assert 'no letter (confidence' in text
    assert 'unusable recognition' in text and 'no class scores' in text
    assert node.returncode in (0, -2, 130), text
