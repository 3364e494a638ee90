"""The loop a house runs, on real people: autotag, name in the tag editor, export, train, suggestions accepted,
and the graph recognizes the taught action live."""

import json
import shutil
import sys
from pathlib import Path

import pytest

from movement_common.tags import read_tags
from movrec.cli import main
from movrec.lab.real_eval import graph_params, live_labels, name_actions
from movrec.tagging import autotagger as autotag

REAL = Path('/work/shared/real-recordings')
pytestmark = [pytest.mark.skipif(not (REAL / 'BerkeleyMHAD.config.json').is_file(),
                                 reason=f'the real recordings are not on this machine ({REAL})'),
              pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]


def test_real_actions_taught_through_autotag_the_editor_export_and_train_are_suggested_and_recognized_live(
        tmp_path, procs):
    from movrec.tagging.editor.session import EditorSession

    house = tmp_path / 'house'
    # Berkeley MHAD (optical motion capture): one person jumping in place, four repetitions; SFU (Vicon): other
    # jumps and a cartwheel. Their annotation (the action of each file) is kept apart as truth.xml.
    mhad = sorted(str(p) for p in REAL.glob('skl_s01_a01_r0*_pos.csv.gz'))
    assert main(['import-mocap-csv', *mhad, '--config', str(REAL / 'BerkeleyMHAD.config.json'), '--label',
                 'jumping', '--out', str(house / 'mhad'), '--annotations', 'truth']) == 0
    sfu = sorted(str(p) for p in REAL.glob('000*_pos.csv.gz'))
    assert main(['import-mocap-csv', *sfu, '--config', str(REAL / 'SFU-Mocap.config.json'), '--unit', 'in',
                 '--out', str(house / 'sfu'), '--annotations', 'truth']) == 0
    held_out = house / 'mhad' / 'skl_s01_a01_r04'
    later = tmp_path / 'later'
    shutil.move(held_out, later / held_out.name)
    assert main(['autotag', str(house), '--jobs', '1', '--quiet']) == 0
    named = [name_actions(b) for b in sorted(house.glob('*/*')) if (b / 'truth.xml').exists()]
    assert named == [1] * 7  # every recording's action was found, and named in the editor
    assert main(['autotag', str(house), '--jobs', '1', '--quiet', '--export', str(tmp_path / 'vocabulary')]) == 0
    labels = sorted(p.name for p in (tmp_path / 'vocabulary').iterdir() if p.is_dir())
    assert labels == ['0005_2FeetJump001', '0005_JumpRope001', '0005_SideSkip001', '0007_Cartwheel001', 'jumping']
    model = tmp_path / 'dmp.npz'
    assert main(['train', '--recognizer', 'dmp', '--data', str(tmp_path / 'vocabulary'), '--split', 'all',
                 '--out', str(model)]) == 0
    # A new recording of the person: autotag suggests, the person accepts in the editor.
    assert main(['autotag', str(later), '--jobs', '1', '--quiet', '--model', str(model)]) == 0
    session = EditorSession(later / held_out.name)
    assert session.profile == 'actions' and session.state()['detection']['source'] == 'index'
    session.op({'op': 'accept_above', 'confidence': 0.0})
    session.save()
    tags = read_tags(later / held_out.name / 'tags.xml')
    assert [t.label for t in tags] == ['jumping']
    assert autotag.read_sidecar(later / held_out.name)['movements'][0]['suggested'] == 'jumping'
    # Live: the held-out recording replayed at real time through the graph (movrec demo: skeleton_source,
    # the detector in the actions profile, the recognizer on the taught model). The jumping fills the recording,
    # so the movement is still in progress when the replay ends: the detector must close and publish it.
    held = later / held_out.name
    summary = tmp_path / 'live.json'
    proc = procs.run([sys.executable, '-m', 'movrec.cli', 'demo', '--bag', str(held), '--tags',
                      str(held / 'truth.xml'), '--params', str(graph_params(tmp_path / 'graph.yaml', {'dmp': model})),
                      '--rate', '1', '--no-offline', '--no-respawn', '--node-timeout', '200', '--json', str(summary)],
                     timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    movements = json.loads(summary.read_text())['letters']
    rows = live_labels(read_tags(held / 'truth.xml'), movements, ['dmp'])
    assert [(r['label'], r['dmp']) for r in rows] == [('jumping', 'jumping')], (movements, proc.stdout[-3000:])
