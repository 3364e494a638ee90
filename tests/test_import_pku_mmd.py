"""PKU-MMD (Kinect v2, two people, continuous actions) as bags with their actions, and real_eval per body."""

import numpy as np
import pytest

from movement_common.bags import BagError, read_frames
from movement_common.layouts import KINECT_V2
from movement_common.tags import Tag, read_tags
from movrec.cli import main
from movrec.lab.real_eval import match_actions
from movrec.real_formats import PKU_ACTIONS, read_pku_mmd, read_pku_mmd_labels


def _pku_lines(frames: int, second_from: int | None = None) -> str:
    """A PKU_Skeleton_Renew text: 150 values a line, body 1's joint k at x = 0.01 k, y = 0.1 k, z = 2 (its
    right hand moving 1 cm a frame); body 2 (x + 1 m) only from frame ``second_from`` on, else all 0."""
    lines = []
    for f in range(frames):
        one = np.column_stack([0.01 * np.arange(25), 0.1 * np.arange(25), np.full(25, 2.0)])
        one[KINECT_V2.index('HandRight'), 0] += 0.01 * f
        two = one + np.array([1.0, 0.0, 0.0]) if second_from is not None and f >= second_from else np.zeros((25, 3))
        lines.append(' '.join(f'{v:.6f}' for v in np.concatenate([one.ravel(), two.ravel()])))
    return '\n'.join(lines) + '\n'


def test_pku_mmd_files_become_kinect_v2_frames_of_each_body_with_their_actions(tmp_path):
    (tmp_path / '0002-M.txt').write_text(_pku_lines(12, second_from=10))
    (tmp_path / 'labels.txt').write_text('14,2,6,2\n 1, 7, 9, 1\n')
    labels = read_pku_mmd_labels(tmp_path / 'labels.txt')
    assert labels == [('handshaking', 2, 6, 2), ('bow', 7, 9, 1)]
    rec = read_pku_mmd(tmp_path / '0002-M.txt', labels)
    assert rec.name == '0002-M' and rec.frames[0].layout is KINECT_V2
    one = [f for f in rec.frames if f.body_id == 1]
    two = [f for f in rec.frames if f.body_id == 2]
    assert len(one) == 12 and [f.stamp_ns for f in one[:2]] == [33_333_333, 66_666_667]  # line k at k / 30 s
    assert [f.stamp_ns for f in two] == [one[10].stamp_ns, one[11].stamp_ns]  # an all-0 body is no body
    assert one[3].positions[KINECT_V2.index('HandRight')].tolist() == pytest.approx([0.11 + 0.03, 1.1, 2.0])
    assert two[0].positions[KINECT_V2.index('Head')].tolist() == pytest.approx([1.03, 0.3, 2.0])
    assert np.all(one[0].confidence == 2)
    assert [(tg.label, tg.start_s, tg.end_s) for tg in rec.tags] == [('handshaking', 2 / 30, 6 / 30),
                                                                      ('bow', 7 / 30, 9 / 30)]
    assert rec.notes == ['bodies 1, 2 (12, 2 frames)']
    assert len(PKU_ACTIONS) == 51 and PKU_ACTIONS[26] == 'pushing_other_person'


@pytest.mark.parametrize('text, why', [
    ('1 2 3\n', r'0002-L.txt:1: 3 values; expected 150'),
    (_pku_lines(1) + _pku_lines(1).replace('0.100000', 'x', 1), r":2: 'x' is not a number"),
    (_pku_lines(2) + _pku_lines(1).split(' ', 75)[-1], r':3: 75 values; expected 150'),
    ('\n'.join([' '.join(['0'] * 150)] * 5) + '\n', 'every coordinate is 0'),
    (_pku_lines(2).replace('0.100000', 'nan', 1), r':1: NaN or infinite'),
    ('', 'no skeleton lines'),
])
def test_bad_pku_mmd_files_say_why(tmp_path, text, why):
    (tmp_path / '0002-L.txt').write_text(text)
    with pytest.raises(BagError, match=why):
        read_pku_mmd(tmp_path / '0002-L.txt')


@pytest.mark.parametrize('text, why', [
    ('14,2,6\n', r':1: expected "label,first,last,confidence"'),
    ('14,2,b,2\n', r':1: .* are not integers'),
    ('52,2,6,2\n', r':1: action 52; PKU-MMD has actions 1-51'),
    ('14,6,6,2\n', r':1: action 14 from frame 6 to 6'),
])
def test_bad_pku_mmd_label_files_say_which_line(tmp_path, text, why):
    (tmp_path / '0002-L.txt').write_text(text)
    with pytest.raises(BagError, match=why):
        read_pku_mmd_labels(tmp_path / '0002-L.txt')


def test_import_pku_mmd_finds_the_set_s_label_folder_and_writes_one_failed_line_per_bad_file(tmp_path, capsys):
    data = tmp_path / 'Data' / 'PKU_Skeleton_Renew'  # as the set unpacks: Data/..., Label/Train_Label_PKU_final
    data.mkdir(parents=True)
    (data / '0002-L.txt').write_text(_pku_lines(60, second_from=0))
    (data / '0002-M.txt').write_text('garbage\n')
    (data / '0003-R.txt').write_text(_pku_lines(30))
    labels = tmp_path / 'Label' / 'Train_Label_PKU_final'
    labels.mkdir(parents=True)
    (labels / '0002-L.txt').write_text('27,10,40,2\n')
    code = main(['import-pku-mmd', str(data), '--out', str(tmp_path / 'bags'), '--annotations', 'truth'])
    out, err = capsys.readouterr()
    err = err.strip().splitlines()
    assert code == 1 and len(err) == 1 and err[0].startswith('failed: ') and '0002-M.txt:1' in err[0]
    bag = tmp_path / 'bags' / '0002-L'
    assert [tg.label for tg in read_tags(bag / 'truth.xml')] == ['pushing_other_person']
    assert not (bag / 'tags.xml').exists()
    assert sorted({f.body_id for f in read_frames(bag)}) == [1, 2]
    assert 'no label file' in out and not (tmp_path / 'bags' / '0003-R' / 'truth.xml').exists()
    code = main(['import-pku-mmd', str(data / '0003-R.txt'), '--out', str(tmp_path / 'more'), '--labels',
                 str(labels)])  # given a folder without its label file: that file is a failed line
    assert code == 1 and '0003-R.txt' in capsys.readouterr().err


def test_an_interaction_with_one_movement_of_each_person_is_its_own_tag():
    truth = [Tag('handshaking', 10.0, 13.0), Tag('hugging', 20.0, 24.0)]
    spans = [(9.8, 13.2), (10.1, 13.4), (19.0, 30.0), (20.1, 23.9), (23.5, 25.0)]
    bodies = [1, 2, 1, 2, 2]  # body 2 has two movements over the hugging, body 1 one that is 6 s too long
    rows = match_actions(truth, spans, True, 0.5, bodies)['actions']
    assert [(r['found'], r['own'], r['bounded']) for r in rows] == [(True, True, True), (True, True, False)]
    one_body = match_actions(truth, spans, True, 0.5)['actions']  # everything one body's: nothing is its own
    assert [(r['own'], r['bounded']) for r in one_body] == [(False, False), (False, False)]
