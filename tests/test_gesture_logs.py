"""Other people's gesture logs ($1-style XML) as movements outside the vocabulary: reading, refusing bad files,
the scene's choice of them, and the gate's verdict the judged figures count. The logs are written here (small
made-up strokes in the logs' format); the real ones are never in the repository."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from movement_common.fusion import GateConfig, LetterGate
from movement_common.recognizer import UNKNOWN, Recognition
from movement_common.tags import is_letter_label
from movement_synthesis.novel_shapes import novel_movements
from movrec.gesture_logs import GestureLogError, gesture_family, is_near_vocabulary, load_gesture_logs, parse_gesture
from movrec.lab.open_set_eval import gate_passes


def gesture_xml(name: str, subject: int, speed: str, pts) -> bytes:
    body = ''.join(f'  <Point X="{x}" Y="{y}" T="{t}" />\n' for x, y, t in pts)
    return (f'\ufeff<?xml version="1.0" encoding="utf-8" standalone="yes"?>\n<Gesture Name="{name}" '
            f'Subject="{subject}" Speed="{speed}" Number="1" NumPts="{len(pts)}">\n{body}</Gesture>\n').encode()


def circle_points(t0: int = 1000, n: int = 40, ms: int = 25, radius: float = 50.0):
    a = np.linspace(0, 2 * np.pi, n)
    return [(round(100 + radius * np.cos(v)), round(100 + radius * np.sin(v)), t0 + k * ms) for k, v in enumerate(a)]


def write_logs(root: Path) -> None:
    for subject in (1, 2, 3):
        for speed in ('slow', 'fast'):
            d = root / f's{subject:02d}' / speed
            d.mkdir(parents=True)
            (d / 'circle01.xml').write_bytes(gesture_xml('circle01', subject, speed, circle_points()))
            (d / 'check01.xml').write_bytes(gesture_xml('check01', subject, speed,
                                                        [(0, 50, 0), (20, 80, 200), (80, 0, 600)]))
    junk = root / 's02' / 'slow' / '.ipynb_checkpoints'
    junk.mkdir()
    (junk / 'circle01-checkpoint.xml').write_bytes(b'not xml at all')


def test_a_gesture_becomes_a_mid_air_movement_in_metres_at_30_hz(tmp_path):
    write_logs(tmp_path)
    shapes = load_gesture_logs(tmp_path, speeds=['slow'])
    # the pilot (subject 1), the fast ones and the editor's checkpoint copy are left out
    assert sorted(s.source for s in shapes) == ['dollar1:s2/slow/check01', 'dollar1:s2/slow/circle01',
                                                'dollar1:s3/slow/check01', 'dollar1:s3/slow/circle01']
    circle = next(s for s in shapes if s.label == '_novel:circle')
    assert circle.t[0] == 0 and np.allclose(np.diff(circle.t), 1 / 30)
    assert circle.t[-1] == pytest.approx(39 * 0.025, abs=1 / 30)   # the person's own timing
    assert np.ptp(circle.x, axis=0).max() == pytest.approx(0.3) and np.allclose(circle.x.mean(axis=0), 0, atol=0.02)
    check = next(s for s in shapes if s.label == '_novel:check')
    # y is flipped: the stroke's end (screen y 0, the top) is the highest point
    assert check.x[-1, 1] == pytest.approx(check.x[:, 1].max()) and is_near_vocabulary(check)
    assert not is_near_vocabulary(circle)
    assert len(load_gesture_logs(tmp_path, exclude_subjects=())) == 12


def test_logs_load_from_a_zip_and_repeated_stamps_are_dropped(tmp_path):
    pts = circle_points()
    pts.insert(5, (pts[4][0] + 1, pts[4][1], pts[4][2]))   # the same T twice
    archive = tmp_path / 'logs.zip'
    with zipfile.ZipFile(archive, 'w') as zf:
        zf.writestr('xml_logs/s05/medium/circle03.xml', gesture_xml('circle03', 5, 'medium', pts))
        zf.writestr('__MACOSX/xml_logs/s05/medium/._circle03.xml', b'\x00\x05\x16\x07')
    [s] = load_gesture_logs(archive, rate_hz=None)
    assert s.source == 'dollar1:s5/medium/circle03' and len(s.t) == len(pts) - 1 and np.all(np.diff(s.t) > 0)


@pytest.mark.parametrize('data, why', [
    (b'<Gesture Name="x"><Point X="1" Y="2"/></Gesture>', 'lacks a numeric'),
    (b'<Gestures/>', 'expected <Gesture>'),
    (b'<Gesture', 'not XML'),
    (b'<!DOCTYPE g [<!ENTITY a "aaaa">]><Gesture Name="x">&a;</Gesture>', 'DTD'),
    (b'<Gesture Name="x"><Point X="nan" Y="2" T="3"/></Gesture>', 'non-finite'),
])
def test_a_bad_file_is_one_clear_error_naming_it(data, why):
    with pytest.raises(GestureLogError, match=why) as info:
        parse_gesture(data, 'logs/s02/fast/x01.xml')
    assert 'logs/s02/fast/x01.xml' in str(info.value)


def test_a_stroke_too_short_or_still_and_an_empty_folder_are_refused(tmp_path):
    (tmp_path / 'a').mkdir()
    (tmp_path / 'a' / 'dot01.xml').write_bytes(gesture_xml('dot01', 2, 'fast', [(5, 5, t) for t in (0, 10, 20, 30)]))
    with pytest.raises(GestureLogError, match='does not move'):
        load_gesture_logs(tmp_path)
    (tmp_path / 'a' / 'dot01.xml').unlink()
    with pytest.raises(GestureLogError, match='no gesture logs'):
        load_gesture_logs(tmp_path)
    with pytest.raises(GestureLogError, match='no such file'):
        load_gesture_logs(tmp_path / 'missing')


def test_gesture_names_lose_their_number():
    assert gesture_family('left_sq_bracket10') == 'left_sq_bracket' and gesture_family('star01') == 'star'
    assert gesture_family('arrow~03') == 'arrow' and gesture_family('x') == 'x'


def test_the_novel_scene_takes_other_peoples_shapes_family_by_family(tmp_path):
    write_logs(tmp_path)
    shapes = load_gesture_logs(tmp_path)
    moves = novel_movements(5, seed=3, shapes=shapes)
    assert not any(is_letter_label(m.label) for m in moves)
    assert [m.label for m in moves].count('_other:novel_circle') in (2, 3)
    assert {m.label for m in moves} == {'_other:novel_circle', '_other:novel_check'}
    assert all(m.source.startswith('dollar1:') for m in moves)
    assert len({m.source for m in moves}) == 5   # no example twice while its family has others
    again = novel_movements(5, seed=3, shapes=shapes)
    assert [m.source for m in again] == [m.source for m in moves]


def recognition(label: str, scores) -> Recognition:
    scores = np.asarray(scores, dtype=float)
    names = ['Angle', 'GShape', 'Sshape']
    best = names[int(np.argmax(scores))]
    return Recognition(label, best, float(scores.max()), scores, names)


def test_the_judged_gate_counts_a_shape_any_recognizer_calls_unknown_as_no_letter():
    sure = [0.9, 0.05, 0.05]
    seen = {'dmp': recognition('Angle', sure), 'hmm': recognition(UNKNOWN, sure)}
    assert not gate_passes(seen, LetterGate(GateConfig(open_set='any')))
    assert gate_passes(seen, LetterGate(GateConfig(open_set='all')))
    assert gate_passes(seen, LetterGate(GateConfig(open_set='off')))
    both = {'dmp': recognition('Angle', sure), 'hmm': recognition('Angle', sure)}
    assert gate_passes(both, LetterGate(GateConfig()))
    unsure = {'dmp': recognition('Angle', [0.4, 0.35, 0.25]), 'hmm': recognition('Angle', [0.4, 0.35, 0.25])}
    assert not gate_passes(unsure, LetterGate(GateConfig()))


def test_judge_counts_unknowns_gate_and_letters_per_recognizer(tmp_path):
    from movement_common.datasets import load_lasa
    from movrec.lab.house_analysis import load_default_models
    from movrec.lab.open_set_eval import judge, judge_report

    write_logs(tmp_path)
    shapes = load_gesture_logs(tmp_path)
    letters = load_lasa(demos=[4], shapes=['GShape', 'Sshape'])
    models = load_default_models()
    res = judge(shapes, letters, models, is_near_vocabulary)
    assert res['n_shapes'] == 8 and res['n_near'] == 4 and res['families'] == ['check', 'circle']
    for kind, r in res['recognizers'].items():
        assert models[kind].use_open_set   # left as it was found
        unknown = [models[kind].recognize(s.t, s.x).label == UNKNOWN for s in shapes]
        assert r['unknown_all'] == pytest.approx(np.mean(unknown))
        assert r['letters_right'] == 1.0 and r['letters_right_without_open_set'] == 1.0
    # the gate never sends more letters with the open set than without it
    assert res['gate']['any']['letter_all'] <= res['gate']['all']['letter_all'] <= res['gate']['off']['letter_all']
    text = judge_report(res, 'logs')
    assert '| circle |' in text and '| dmp |' in text and '| any |' in text


def test_the_novel_scene_bag_holds_other_peoples_shapes_and_bad_logs_are_one_line(tmp_path, capsys):
    from movement_common.tags import read_tags
    from movrec.cli import main

    write_logs(tmp_path / 'logs')
    out = tmp_path / 'bag'
    assert main(['make-bag', '--data', 'lasa', '--split', 'test', '--select', '3', '--seed', '2', '--scene', 'novel',
                 '--novel', str(tmp_path / 'logs'), '--out', str(out)]) == 0
    tags = read_tags(out / 'tags.xml')
    shapes = [t for t in tags if not is_letter_label(t.label)]
    assert len(tags) == 6 and len(shapes) == 3 and all('dollar1:' in t.source for t in shapes)
    capsys.readouterr()
    assert main(['make-bag', '--data', 'lasa', '--select', '2', '--scene', 'novel', '--novel',
                 str(tmp_path / 'missing'), '--out', str(tmp_path / 'b2')]) != 0
    assert 'missing: no such file or directory' in capsys.readouterr().err
    assert main(['make-bag', '--data', 'lasa', '--select', '2', '--scene', 'rooms', '--novel',
                 str(tmp_path / 'logs'), '--out', str(tmp_path / 'b3')]) != 0
    assert '--novel goes with --scene novel' in capsys.readouterr().err
    (tmp_path / 'logs' / 's02' / 'fast' / 'x01.xml').write_bytes(b'<Gesture')
    assert main(['experiment', 'open-set', '--judge', str(tmp_path / 'logs'), '--out', str(tmp_path / 'r')]) != 0
    assert 'x01.xml: not XML' in capsys.readouterr().err and not (tmp_path / 'r' / 'judged.md').exists()
