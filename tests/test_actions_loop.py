"""The loop a house runs, on real people: autotag, name in the tag editor, export, train, suggestions accepted."""

import shutil
from pathlib import Path

import pytest

from movement_common.tags import read_tags
from movrec.cli import main
from movrec.lab.real_eval import name_actions
from movrec.tagging import autotagger as autotag

REAL = Path('/work/shared/real-recordings')
pytestmark = pytest.mark.skipif(not (REAL / 'BerkeleyMHAD.config.json').is_file(),
                                reason=f'the real recordings are not on this machine ({REAL})')


def test_real_actions_taught_through_autotag_the_editor_export_and_train_come_back_as_suggestions(tmp_path):
    from movrec.tagging.editor.server import EditorSession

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
