"""End to end: the real nodes, each its own process, on the short bag (10 letters), through ``movrec demo``.

``movrec demo`` starts skeleton_source, motion_detector, dmp_recognizer, hmm_recognizer and a
recognition recorder (each bounded by ``--node-timeout``; the command runs in a process group that dies with
the module, in a domain of its own: conftest.py) and writes what the graph produced as JSON.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'
MODELS = [ROOT / 'ros2_ws' / 'models' / f'{k}_default.npz' for k in ('dmp', 'hmm')]


@pytest.fixture(scope='module')
def run(tmp_path_factory, procs_module):
    if not BAG.is_dir() or not all(m.is_file() for m in MODELS):
        pytest.skip('needs bags/lasa_short and the default models (bash ros2_ws/setup.sh)')
    tmp = tmp_path_factory.mktemp('e2e')
    out = tmp / 'summary.json'
    # Rate 5, not 10: the HMM's partial recognitions (~30 ms each) are limited to 20 % of wall time, so on two
    # loaded cores at rate 10 a 3.6 s letter (0.36 s of wall time) could end before its second partial.
    proc = procs_module.run([sys.executable, '-m', 'movrec.cli', 'demo', '--bag', str(BAG), '--rate', '5',
                             '--node-timeout', '140', '--json', str(out)], timeout=160)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(out.read_text()), proc.stdout


def test_one_final_recognition_per_tagged_letter_from_each_recognizer(run):
    summary, _ = run
    for name in ('dmp', 'hmm'):
        st = summary['recognizers'][name]
        assert st['n_recognitions'] == summary['n_tags'] == 10, (name, st)


def test_gated_letters_on_recognized_letter(run):
    """house_fusion publishes one letter per movement that DMP and HMM agree on, in order, and nothing else."""
    summary, _ = run
    agreed = iter([m['dmp']['label'] for m in summary['letters'] if m['dmp']['label'] == m['hmm']['label']])
    letters = summary['recognized_letters']
    assert len(letters) >= len(summary['letters']) - 1, letters
    assert all(any(label == a for a in agreed) for label in letters), (letters, summary['letters'])


def test_accuracy_at_least_offline_minus_one_letter(run):
    summary, _ = run
    for name in ('dmp', 'hmm'):
        st = summary['recognizers'][name]
        assert st['correct'] >= round(st['offline_accuracy'] * st['offline_n']) - 1, (name, st)


def test_partial_recognitions_before_most_finals(run):
    """Each recognizer gave early results before the final of most letters. (Not every letter: a loaded
    recognizer takes a movement's segment before the hand samples queued behind it, so a final never waits, and
    skips the partials it is then late for. Alone every letter gets 12-46 from each; beside the suite and two CPU
    hogs one letter in ten had none from the HMM, and in another run two letters none from either.)"""
    summary, _ = run
    letters = summary['letters']
    for name in ('dmp', 'hmm'):
        assert sum(m[name]['partials_before'] >= 1 for m in letters) >= 0.5 * len(letters), (name, letters)


def test_segments_match_the_tags(run):
    summary, _ = run
    assert summary['segment_f1'] >= 0.95, summary


def test_clean_shutdown(run):
    """Every node ends on the launcher's SIGINT: none had to be killed after the stop timeout (5 s), none died."""
    summary, stdout = run
    assert summary['shutdown_s'] is not None, summary
    assert 'died' not in stdout and 'did not stop' not in stdout and 'ended with exit status' not in stdout
