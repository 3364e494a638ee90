"""``movrec launch --namespace kitchen``: the whole graph in /kitchen, its letters on /kitchen/recognized_letter
and none on /recognized_letter (as ``ros2 launch ... namespace:=kitchen``)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from movrec.errors import CommandError
from movrec.launch.graph import check_namespace

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'
LISTENER = ROOT / 'tests' / 'graph_helpers' / 'letter_listener.py'


def test_namespaces_are_checked_and_made_absolute():
    assert check_namespace('kitchen') == '/kitchen' and check_namespace('/house/hall/') == '/house/hall'
    assert check_namespace('') == '' and check_namespace('/') == ''
    for bad in ('living room', '2nd', 'a//b', 'x__y'):
        with pytest.raises(CommandError, match='no ROS namespace'):
            check_namespace(bad)


@pytest.mark.ros
def test_the_graph_runs_in_the_namespace(tmp_path, procs):
    if not (ROOT / 'ros2_ws' / 'models' / 'dmp_default.npz').is_file():
        pytest.skip('needs the default models (bash ros2_ws/setup.sh)')
    logs = {ns: tmp_path / f'listener{ns.replace("/", "_")}.log' for ns in ('/kitchen', '/')}
    listeners = [procs.popen([sys.executable, str(LISTENER), '--ros-args', '-r', f'__ns:={ns}'],
                             stdout=open(log, 'w'), stderr=subprocess.STDOUT)
                 for ns, log in logs.items()]
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not all('listening' in log.read_text() for log in logs.values()):
            time.sleep(0.1)
        run = procs.run([sys.executable, '-m', 'movrec.cli', 'launch', '--bag', str(BAG), '--rate', '10',
                         '--namespace', 'kitchen', '--no-respawn', '--node-timeout', '130'], timeout=150)
        time.sleep(1.0)
    finally:
        for p in listeners:
            procs.stop(p, timeout=10)
    assert run.returncode == 0, run.stdout[-3000:]
    assert 'namespace=/kitchen' in run.stdout
    kitchen = [ln for ln in logs['/kitchen'].read_text().splitlines() if ln.startswith('letter ')]
    assert len(kitchen) >= 5, run.stdout[-3000:]
    assert [ln for ln in logs['/'].read_text().splitlines() if ln.startswith('letter ')] == []
