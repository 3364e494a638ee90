"""A recognizer killed with SIGKILL in the middle of a replay comes back and recognizes what follows.

``movrec demo`` on lasa_short (10 letters) with respawn on; after the third letter the test kills the HMM
recognizer's process group with SIGKILL. The launcher must log the death and the respawn, the graph must go
on, the letters after the restart must get HMM recognitions again, and every movement must either have one or
be listed as lost: nothing silently dropped.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'
MODELS = [ROOT / 'ros2_ws' / 'models' / f'{k}_default.npz' for k in ('dmp', 'hmm')]
MOVEMENT_LINE = re.compile(r'^\s*\d+\.\d+s\s')


@pytest.mark.parametrize('victim', ['hmm_recognizer', 'motion_detector'])
def test_a_killed_node_is_respawned_and_the_following_letters_are_recognized(tmp_path, procs, victim):
    """The HMM recognizer, or the detector that every recognizer depends on: the others survive its restart."""
    if not BAG.is_dir() or not all(m.is_file() for m in MODELS):
        pytest.skip('needs bags/lasa_short and the default models (bash ros2_ws/setup.sh)')
    out = tmp_path / 'summary.json'
    proc = procs.popen([sys.executable, '-m', 'movrec.cli', 'demo', '--bag', str(BAG), '--rate', '2', '--verbose',
                        '--respawn', '--respawn-delay', '0.5', '--node-timeout', '160', '--json', str(out)],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(ln.rstrip('\n') for ln in proc.stdout), daemon=True)
    reader.start()
    killed_at = None
    deadline = time.monotonic() + 170
    while proc.poll() is None and time.monotonic() < deadline:
        movements = [s for s in list(lines) if MOVEMENT_LINE.match(s)]
        if killed_at is None and len(movements) >= 3:
            pid = next(int(m.group(1)) for s in list(lines)
                       if (m := re.search(rf'\[launch\] started {victim} \(pid (\d+)\)', s)))
            os.killpg(pid, signal.SIGKILL)
            killed_at = len(movements)
        time.sleep(0.1)
    if proc.poll() is None:
        procs.stop(proc)
    reader.join(timeout=5)
    text = '\n'.join(lines)
    assert killed_at is not None, text[-3000:]
    assert proc.returncode == 0, text[-3000:]
    assert re.search(rf'\[launch\] {victim} died \(exit status -9\).*respawning in 0\.5 s', text), text[-3000:]
    assert f'[launch] {victim} respawned (pid' in text
    summary = json.loads(out.read_text())
    assert summary['restarts'] == {victim: 1}
    letters = summary['letters']
    for name in ('dmp', 'hmm'):
        st = summary['recognizers'][name]
        # Nothing silently dropped: every movement has a recognition or is listed as lost.
        assert st['n_recognitions'] + len(st['lost']) == len(letters), (name, st)
    if victim == 'hmm_recognizer':
        assert len(letters) == 10 and summary['recognizers']['dmp']['n_recognitions'] == 10
        # The graph is whole again: every letter the detector closed once the new HMM process was connected is
        # recognized by it. (Not "the last four": the replay does not wait for a restarting recognizer, and
        # beside the suite and two CPU hogs its model load took 33 s, the replay of letters 2 to 8.)
        back = _stamp_of(lines, r'\[hmm_recognizer\] .*inputs connected', after=f'[launch] {victim} respawned')
        closed_after = {float(m.group(2)) for s in lines
                        if (m := re.search(r'^\[motion_detector\] \[INFO\] \[([\d.]+)\].*: movement ([\d.]+)-', s))
                        and float(m.group(1)) > back}
        owed = [m for m in letters if any(abs(m['start'] - a) < 0.006 for a in closed_after)]  # (printed to 0.01 s)
        assert owed and all('hmm' in m for m in owed), (back, letters)
    else:
        # The graph is whole again: the last four letters (the kill came after the third line) are recognized.
        for name in ('dmp', 'hmm'):
            assert all(name in m for m in letters[-4:]), letters[-4:]
        # The source holds the replay while the detector is away (max_lag_frames), so at most the letter in
        # progress at the kill is cut short.
        assert len(letters) >= 9, letters


def _stamp_of(lines: list[str], pattern: str, after: str) -> float:
    """The log stamp (wall time, s) of the first line matching ``pattern`` after the line containing ``after``."""
    start = next(i for i, s in enumerate(lines) if after in s)
    line = next(s for s in lines[start:] if re.search(pattern, s))
    return float(re.search(r'\[(\d+\.\d+)\]', line).group(1))
