"""``movrec replay-eval`` end to end on ``bags/lasa_short`` (10 letters whose truth is known).

Runs: the whole bag at rate 10 under ``original`` and ``broken-pen``; the first three letters (a 24.5 s slice)
at rate 1. Checks zero dropped frames, the same final labels at rate 1 and rate 10, and the fields of
report.json. The command runs in a process group that dies with the module, in a domain of its own
(conftest.py); the launcher bounds each node (``--node-timeout``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'
MODELS = [ROOT / 'ros2_ws' / 'models' / f'{k}_default.npz' for k in ('dmp', 'hmm')]
SLICE_S = 24.5  # Leaf_1, Khamesh, JShape


def replay_eval(procs, tmp: Path, name: str, *args: str) -> tuple[dict, str]:
    out = tmp / name
    # A generous limit, not a timing: beside two CPU hogs and the suite, two rate-10 replays took 180 s (each held
    # about 20 s for the detector, and waits at the end until the detector has every frame).
    proc = procs.run([sys.executable, '-m', 'movrec.cli', 'replay-eval', str(BAG), '--out', str(out),
                      '--node-timeout', '120', *args], timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads((out / 'report.json').read_text()), proc.stdout


@pytest.fixture(scope='module')
def fast(tmp_path_factory, procs_module):
    if not BAG.is_dir() or not all(m.is_file() for m in MODELS):
        pytest.skip('needs bags/lasa_short and the default models (bash ros2_ws/setup.sh)')
    tmp = tmp_path_factory.mktemp('replay_eval')
    return (*replay_eval(procs_module, tmp, 'rate10', '--rate', '10', '--conditions', 'original,broken-pen'), tmp)


@pytest.fixture(scope='module')
def slow_slice(fast, procs_module):
    return replay_eval(procs_module, fast[2], 'rate1', '--rate', '1', '--conditions', 'original',
                       '--duration', str(SLICE_S), '--no-plots', '--no-offline')[0]


def test_zero_dropped_frames_at_rate_10(fast):
    report = fast[0]
    assert len(report['runs']) == 2
    for run in report['runs']:
        assert run['published_frames'] > 2000 and run['dropped_frames'] == 0, run
    pen = next(r for r in report['runs'] if r['condition'] == 'broken-pen')
    assert pen['withheld_by_condition'] > 0  # the condition acted on the stream, before the detector
    assert pen['published_frames'] + pen['withheld_by_condition'] == report['runs'][0]['published_frames']


def test_same_final_labels_at_rate_1_and_rate_10(fast, slow_slice):
    r10 = next(r for r in fast[0]['runs'] if r['condition'] == 'original')
    r1 = slow_slice['runs'][0]
    assert r1['n_tags'] == 3 and r1['dropped_frames'] == 0
    for name in ('dmp', 'hmm'):
        assert None not in r1['final_labels'][name]
        assert r1['final_labels'][name] == r10['final_labels'][name][:3], name


def test_report_json_fields_against_the_known_truth(fast):
    report = fast[0]
    for cond in ('original', 'broken-pen'):
        res = report['results'][cond]
        for name in ('dmp', 'hmm'):
            st = res['recognizers'][name]
            assert st['n'] == 10 and st['misses'] == 0 and st['insertions'] == 0, (cond, name, st)
            assert 0.0 <= st['accuracy_ci95'][0] <= st['accuracy'] <= st['accuracy_ci95'][1] <= 1.0
            lat = st['latency_ms']
            assert 0 < lat['p50'] <= lat['p95'] <= lat['p99'] < 5000, lat
            assert set(st['early_curve']) == {f'{0.1 * k:.1f}' for k in range(1, 11)}
            assert all(v is None or 0.0 <= v <= 1.0 for v in st['early_curve'].values())
        det = res['detector']
        assert det['segmentation_f1'] >= 0.9, det
        assert abs(det['onset_error_ms']['median']) < 300 and abs(det['offset_error_ms']['median']) < 300, det
    orig = report['results']['original']['recognizers']
    for name in ('dmp', 'hmm'):  # the graph agrees with movrec evaluate's path on the same letters
        assert abs(orig[name]['accuracy'] - orig[name]['offline_accuracy']) <= 0.1 + 1e-9, orig[name]
    assert report['results']['original']['agreement']['n'] == 10


def test_report_files_and_headline_on_screen(fast):
    _, stdout, tmp = fast
    out = tmp / 'rate10'
    text = (out / 'report.md').read_text()
    assert text.startswith('# Replay evaluation') and '## Headline' in text
    assert {'accuracy_by_condition.png', 'early_curve.png', 'confusion_dmp.png', 'gallery.png'} <= {
        p.name for p in out.glob('*.png')}
    assert '| original | dmp |' in stdout and '| broken-pen | hmm |' in stdout
    assert (out / 'runs' / 'lasa_short__original' / 'record' / 'metadata.yaml').is_file()
