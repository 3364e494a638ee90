"""The tag editor on a bag with several people: choose the body (and camera) whose hand it shows and detects on."""

from __future__ import annotations

from pathlib import Path

import pytest

from movement_common.bags import BagError
from movrec.tagging.editor.recording import body_presence, choose_body, load_recording
from movrec.tagging.editor.session import EditorError, EditorSession

ROOT = Path(__file__).resolve().parents[1]
PEOPLE = ROOT / 'bags' / 'house_people'
TWO = ROOT / 'bags' / 'house_two_cameras'

pytestmark = pytest.mark.skipif(not (PEOPLE / 'metadata.yaml').is_file(), reason='needs bags/house_people')


def test_the_first_body_is_the_default_and_every_body_is_listed_with_its_presence():
    rec = load_recording(PEOPLE)
    assert [b.body_id for b in rec.bodies] == [1, 2, 3, 4] and rec.body.body_id == 1
    assert rec.bodies[3].first_ns > rec.bodies[0].first_ns and rec.bodies[3].last_ns < rec.bodies[0].last_ns
    bins = rec.presence
    assert len(bins['/skeleton#4']) < len(bins['/skeleton#1'])   # the passer-by walks in and out


def test_choosing_the_writer_detects_its_movements_not_the_bystanders():
    from movrec.tagging.editor.recording import run_detection

    idle = run_detection(load_recording(PEOPLE), {})
    writer = run_detection(load_recording(PEOPLE, '/skeleton#2'), {})
    assert len(idle.segments) == 0          # the bystander stands still: what the old editor showed
    assert len(writer.segments) >= 8        # the writer's letters (and a few everyday movements)
    assert load_recording(PEOPLE, 2).body.body_id == 2


def test_a_body_the_bag_does_not_have_is_refused_with_the_list():
    with pytest.raises(BagError, match=r'no body .*7.*/skeleton#1'):
        load_recording(PEOPLE, 7)


def test_the_same_body_id_on_two_cameras_must_be_named_with_its_camera():
    f1 = type('F', (), {'topic': '/a/skeleton', 'body_id': 1, 'frame_id': 'a', 'stamp_ns': 0})()
    f2 = type('F', (), {'topic': '/b/skeleton', 'body_id': 1, 'frame_id': 'b', 'stamp_ns': 5})()
    bodies, _ = body_presence([f1, f2])
    with pytest.raises(BagError, match='seen by 2 cameras'):
        choose_body(bodies, 1)
    assert choose_body(bodies, '/b/skeleton#1').frame_id == 'b'


def test_the_editor_session_switches_body_and_lists_bodies_in_its_state():
    session = EditorSession(PEOPLE, tags=None)
    try:
        assert session.error is None
        st = session.state()
        assert st['body'] == '/skeleton#1' and len(st['bodies']) == 4
        assert set(session.overview['presence']) == {b['key'] for b in st['bodies']}
        session.start_detection({'body': '/skeleton#2'})
        session.wait_detection()
        assert session.state()['body'] == '/skeleton#2' and len(session.state()['detected']) >= 8
        with pytest.raises(EditorError, match='no body'):
            session.start_detection({'body': '/skeleton#9'})
        assert session.state()['body'] == '/skeleton#2'      # a bad choice changes nothing
    finally:
        session.close()


def test_each_camera_of_a_two_camera_recording_is_a_bag_of_its_own():
    for cam in ('cam_front', 'cam_side'):
        rec = load_recording(TWO / cam)
        assert rec.n_frames > 2000 and len(rec.bodies) == 1


def test_a_one_body_bag_lists_its_one_body():
    rec = load_recording(ROOT / 'bags' / 'lasa_short')
    assert rec.fast_path and [b.key for b in rec.bodies] == ['/skeleton#1'] and rec.body.body_id == 1


@pytest.mark.slow
def test_the_lean_arrays_of_every_body_equal_the_checked_readers(monkeypatch):
    import numpy as np

    import movrec.tagging.editor.recording as recording

    for body in ('/skeleton#1', '/skeleton#2', '/skeleton#4'):
        lean = load_recording(PEOPLE, body)
        with monkeypatch.context() as m:
            m.setattr(recording, '_lean_streams', lambda path: None)
            checked = load_recording(PEOPLE, body)
        assert lean.fast_path and not checked.fast_path
        assert np.array_equal(lean.t_ns, checked.t_ns) and np.array_equal(lean.confidence, checked.confidence)
        assert np.array_equal(lean.positions, checked.positions)
        assert [b.key for b in lean.bodies] == [b.key for b in checked.bodies]
        assert lean.body.frame_id == checked.body.frame_id and lean.body.n_frames == checked.body.n_frames


def test_a_frame_the_reader_refuses_is_refused_with_the_readers_words(tmp_path):
    import numpy as np

    from movement_common.bags import SkeletonBagWriter, read_frames

    frames = read_frames(ROOT / 'bags' / 'lasa_short')[:200]
    bad = frames[120].positions.copy()
    bad[3, 1] = np.nan
    frames[120] = type(frames[120])(**{**frames[120].__dict__, 'positions': bad})
    with SkeletonBagWriter(tmp_path / 'nan') as w:
        for f in frames:
            w.write(f)
    with pytest.raises(BagError, match=r'message 120 on /skeleton: NaN or infinite coordinates at joint 3'):
        load_recording(tmp_path / 'nan')


def test_with_the_house_file_the_body_menu_names_each_bodys_camera_and_room():
    from movement_common.house import load_house

    house = load_house(TWO / 'house.yaml')
    session = EditorSession(TWO / 'cam_side', tags=None, house=house)
    try:
        (body,) = session.state()['bodies']
        assert (body['camera'], body['room']) == ('cam_side', 'living_room')
    finally:
        session.close()
    session = EditorSession(TWO / 'cam_side', tags=None)
    try:
        assert session.state()['bodies'][0]['room'] == ''     # without a house file: no room
    finally:
        session.close()
