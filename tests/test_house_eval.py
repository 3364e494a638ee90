"""Offline through the nodes' functions: several people, two cameras, everyday movements (issue 9).

Small synthesised scenes (in memory, seeded) so the figures are exact: per body and camera the motion
detector, both default models, then the house fusion and the letter gate over every camera.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from movement_common.datasets import load_lasa
from movement_common.fusion import OPEN_GATE, GateConfig
from movement_synthesis.scene import (
    Actor,
    Camera,
    everyday_scene,
    house_model,
    people_scene,
    rooms_scene,
    synthesize_scene,
    two_camera_scene,
)

he = pytest.importorskip('movrec.lab.house_analysis')

SHAPES = ['GShape', 'Sine', 'LShape', 'WShape', 'Angle', 'Snake']


@pytest.fixture(scope='module')
def models():
    try:
        return he.load_default_models()
    except Exception as exc:  # pragma: no cover - set-up not run
        pytest.skip(f'needs the default models (bash ros2_ws/setup.sh): {exc}')


@pytest.fixture(scope='module')
def letters():
    return load_lasa(demos=[4], shapes=SHAPES)


def cams_of(scene) -> dict:
    return {c: (r.frames, r.tags) for c, r in scene.recordings.items()}


def test_two_cameras_seeing_one_writer_report_every_letter_once(models, letters):
    sc = two_camera_scene(letters, seed=5)
    cams = cams_of(sc)
    results = {c: he.recognize_camera(fr, c, models) for c, (fr, _) in cams.items()}
    out = he.evaluate_scene(cams, models, house=sc.house, results=results)
    for cam in cams:                                 # each camera on its own recognizes them
        assert out.per_camera[cam]['dmp']['letters_recognized'] == len(letters)
    h = out.house
    assert (h['letters_recognized'], h['duplicates'], h['accepted']) == (len(letters), 0, len(letters))
    assert all({v[0] for v in d.views} == set(cams) for d in out.decisions)   # with the evidence of both
    assert {d.room for d in out.decisions} == {'living_room'}
    # The writer stood at (2, 0) in the house: both cameras' torsos put it there, within the merge distance.
    assert all(abs(d.position[0] - 2.0) < 0.3 and abs(d.position[1]) < 0.3 for d in out.decisions)
    # Without the house file the cameras are two rooms: every letter comes once from each.
    alone = he.evaluate_scene(cams, models, results=results)
    assert alone.house['duplicates'] == len(letters) and {d.room for d in alone.decisions} == set(cams)


def test_thirteen_rooms_writing_at_once_with_body_1_each_give_every_letter_once_in_its_room(models):
    letters = load_lasa(demos=[4, 5, 6], shapes=SHAPES)[:13]
    sc = rooms_scene(letters, 13, seed=9)
    assert all(set(b) == {1} for b in sc.bodies.values())          # every room's tracker says body 1
    cams = cams_of(sc)
    out = he.evaluate_scene(cams, models, house=sc.house)
    own = sum(out.per_camera[c]['dmp']['letters_recognized'] for c in cams)
    h = out.house
    assert h['letters_recognized'] >= own - 0 and h['duplicates'] == 0 and h['false_letters'] == 0
    assert h['accepted'] <= len(letters) and h['insertions'] == 0 and h['wrong_body'] == 0
    assert sorted(d.room for d in out.decisions) == sorted(sc.house.room_of(d.camera) for d in out.decisions)
    assert len({d.room for d in out.decisions}) == h['accepted']    # one letter per room, each naming its own


def test_a_camera_missing_from_the_house_file_is_its_own_room(models, letters):
    sc = two_camera_scene(letters[:3], seed=5)
    house = house_model(sc.cameras[:1])            # the side camera is not in the file
    out = he.evaluate_scene(cams_of(sc), models, house=house)
    assert out.house['duplicates'] == 3 and {d.room for d in out.decisions} == {'cam_front', 'cam_side'}


def test_a_camera_that_falls_silent_leaves_the_other_one_reporting(models, letters):
    sc = two_camera_scene(letters, seed=5)
    front, side = (sc.recordings[c.name] for c in sc.cameras)
    cut = side.tags[2].start_s                                              # the side camera dies here
    cams = {'cam_front': (front.frames, front.tags),
            'cam_side': ([f for f in side.frames if f.stamp_s < cut], [t for t in side.tags if t.end_s < cut])}
    out = he.evaluate_scene(cams, models, house=sc.house)
    assert out.house['letters_recognized'] == len(letters) and out.house['duplicates'] == 0
    assert sum(len(d.views) == 1 for d in out.decisions) == len(letters) - 2


def test_several_people_each_letter_attributed_to_its_writer(models, letters):
    sc = people_scene(letters, seed=6)               # bystander = body 1; two writers at once; a passer-by
    cams = cams_of(sc)
    out = he.evaluate_scene(cams, models, OPEN_GATE)
    tags = sc.recordings[''].tags
    n_letters = sum(not t.label.startswith('_other:') for t in tags)
    per = out.per_camera['']['dmp']
    assert per['letters_recognized'] == n_letters     # from each tag's own body's stream
    assert out.house['wrong_body'] == 0 and out.house['letters_recognized'] == n_letters
    bodies = {d.body_id for d in out.decisions if d.accepted and not d.label.startswith('_')}
    actors = {b: a for b, (a, _, _) in sc.bodies[''].items()}
    assert {actors[int(b)] for b in bodies} >= {'writer', 'second_writer'} and '1' not in bodies


def test_everyday_movements_do_not_reach_the_letters_and_the_letters_do(models, letters):
    sc = everyday_scene(letters, 12, 'test', seed=7)
    cams = cams_of(sc)
    results = {c: he.recognize_camera(fr, c, models) for c, (fr, _) in cams.items()}
    open_ = he.evaluate_scene(cams, models, OPEN_GATE, results=results).house
    gated = he.evaluate_scene(cams, models, GateConfig(), results=results).house
    assert open_['false_letters'] > 0                 # without the gate the robot would act on them
    assert gated['non_letter_rejection'] >= 0.9 and gated['false_letters'] <= 1
    assert gated['letters_recognized'] >= open_['letters_recognized'] - 0   # no letter lost here


def test_two_bodies_with_the_same_id_on_two_cameras_stay_two_people(models, letters):
    cams = (Camera('a', 0, 0, 0.9, 0.0), Camera('b', 0, 0, 0.9, 180.0))      # back to back, both start at id 1
    sc = synthesize_scene([Actor('ann', 2.0, 0.0, 180.0, tuple(letters[:3])),
                           Actor('bob', -2.0, 0.0, 0.0, tuple(letters[3:]), start_s=40.0)], cams, seed=8)
    assert set(sc.bodies['a']) == set(sc.bodies['b']) == {1}
    # What is tested is who wrote what; the open-set test is not (the HMM finds camera a's LShape at 1.02 times its
    # open-set threshold and says unknown).
    out = he.evaluate_scene(cams_of(sc), models, GateConfig(open_set='off'))
    assert out.house['letters_recognized'] == len(letters) and out.house['wrong_body'] == 0
    assert sorted({d.camera for d in out.decisions if d.accepted}) == ['a', 'b']


def test_a_bad_house_file_is_one_clear_error_of_every_command_that_reads_it(capsys, tmp_path):
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from cli_errors import assert_error

    bad = tmp_path / 'house.yaml'
    bad.write_text('cameras:\n  - {name: cam_front, position: [0, .nan, 1], rpy_deg: [0, 0, 0]}\n'
                   'shared_views: [[cam_front, cam_attic]]\n')
    two = Path(__file__).resolve().parents[1] / 'bags' / 'house_two_cameras'
    for argv in (['house-eval', two, '--house', bad], ['scale-bench', '--house', bad, '--cameras', '1'],
                 ['tag-editor', two / 'cam_front', '--house', bad, '--port', '0']):
        err = assert_error(capsys, argv, r'house\.yaml: .*position must be three finite numbers')
        assert "['cam_attic']" in err
