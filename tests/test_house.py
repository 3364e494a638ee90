"""The house model file: poses into the house frame, shared views, and one clear error for a bad file."""

from pathlib import Path

import numpy as np
import pytest

from movement_common.house import (
    HouseError,
    HouseModel,
    load_house,
    make_camera,
    parse_house,
    quaternion_matrix,
    write_house,
)
from movement_common.layouts import AZURE_KINECT, KINECT_V1
from movement_synthesis.scene import Camera

EXAMPLE = Path(__file__).resolve().parents[1] / 'src' / 'movrec_bringup' / 'config' / 'houses' / 'example_house.yaml'


def doc(**over):
    d = {'merge_distance_m': 0.5, 'cameras': [
        {'name': 'front', 'room': 'living', 'position': [0, 0, 0.9], 'rpy_deg': [0, 0, 0]},
        {'name': 'side', 'room': 'living', 'position': [0.9, -1.6, 1.1], 'rpy_deg': [0, 6, 62]},
        {'name': 'kitchen', 'position': [8, 3, 1.2], 'rpy_deg': [0, 10, 180], 'layout': 'azure_kinect'}],
        'shared_views': [['front', 'side']]}
    d.update(over)
    return d


def test_the_installed_example_loads():
    house = load_house(EXAMPLE)
    assert house.shares_view('living_room', 'living_room_side')
    assert not house.shares_view('living_room', 'kitchen')
    assert house.room_of('living_room_side') == 'living_room'
    assert house.cameras['kitchen'].frame_id == 'kitchen_depth_camera_link'
    assert house.cameras['living_room'].frame_id == 'living_room_skeleton_frame'


def test_a_point_in_front_of_a_camera_lands_in_front_of_it_in_the_house():
    house = parse_house(doc())
    # 2 m straight in front of the front camera (skeleton space: z towards the person) is x = 2 in the house.
    np.testing.assert_allclose(house.to_house('front', [0.0, 0.0, 2.0]), [2.0, 0.0, 0.9], atol=1e-9)
    # Skeleton x is the sensor's left: house +y for a camera looking along +x.
    np.testing.assert_allclose(house.to_house('front', [0.5, 0.0, 2.0]), [2.0, 0.5, 0.9], atol=1e-9)
    # The kitchen camera looks back along -x, tilted 10 degrees down; Azure axes: x right, y down, z forward.
    p = house.to_house('kitchen', [0.0, 0.0, 2.0])
    np.testing.assert_allclose(p, [8 - 2 * np.cos(np.radians(10)), 3.0, 1.2 - 2 * np.sin(np.radians(10))],
                               atol=1e-9)
    up = [-np.sin(np.radians(10)), 0, np.cos(np.radians(10))]   # the tilted camera's up, Azure's -y
    np.testing.assert_allclose(house.to_house('kitchen', [0.0, -1.0, 2.0]) - p, up, atol=1e-9)
    assert house.to_house('nowhere', [0, 0, 1]) is None
    assert house.to_house('front', [np.nan, 0, 1]) is None


def test_it_agrees_with_the_synthesised_scene_cameras():
    """A scene camera (yaw, pitch) and its house entry put every point at the same house position."""
    for cam in (Camera('a', 0.9, -1.6, 1.1, 62.0, pitch_deg=6.0), Camera('b', 1, 2, 1.3, -140.0, 15.0, AZURE_KINECT)):
        hc = make_camera(cam.name, (cam.x_m, cam.y_m, cam.z_m), (0.0, cam.pitch_deg, cam.yaw_deg),
                         layout=cam.layout)
        pts = np.random.default_rng(1).normal(size=(20, 3)) + np.array([0.0, 0.0, 2.0])
        np.testing.assert_allclose(hc.to_house(pts), cam.to_house(cam.layout.to_common(pts)), atol=1e-9)
        np.testing.assert_allclose(hc.from_house(hc.to_house(pts)), pts, atol=1e-9)


def test_static_transforms_match_to_house():
    house = load_house(EXAMPLE)
    for tf in house.static_transforms():
        cam = next(c for c in house.cameras.values() if c.frame_id == tf.child)
        assert tf.parent == 'house'
        r = quaternion_matrix(tf.rotation_xyzw)
        p = np.array([0.3, -0.2, 2.0])
        np.testing.assert_allclose(r @ p + tf.translation, cam.to_house(p), atol=1e-9)


def test_a_file_written_reads_back_the_same(tmp_path):
    house = parse_house(doc(cameras=doc()['cameras'] + [
        {'name': 'hall', 'position': [3, 6, 1], 'orientation_xyzw': [0, 0, -0.7071068, 0.7071068],
         'layout': 'kinect_v1', 'frame_id': 'hall_frame'}]))
    back = load_house(write_house(tmp_path / 'h.yaml', house, 'a test house'))
    assert back.shared == house.shared and back.merge_distance_m == 0.5
    for name, cam in house.cameras.items():
        assert back.cameras[name].frame_id == cam.frame_id and back.cameras[name].layout == cam.layout
        np.testing.assert_allclose(back.cameras[name].sensor_rotation, cam.sensor_rotation, atol=1e-6)
    assert back.cameras['hall'].layout == KINECT_V1


@pytest.mark.parametrize('change, message', [
    (lambda d: d['shared_views'].append(['front', 'garage']), "names camera(s) ['garage']"),
    (lambda d: d['cameras'].append(dict(d['cameras'][0])), "camera 'front' is named twice"),
    (lambda d: d['cameras'][1].update(position=[0.9, float('nan'), 1.1]), 'position must be three finite'),
    (lambda d: d['cameras'][1].update(rpy_deg=[0, float('inf'), 0]), 'rpy_deg must be 3 finite numbers'),
    (lambda d: d['cameras'][0].pop('rpy_deg'), "camera 'front': no orientation"),
    (lambda d: d['cameras'][0].update(orientation_xyzw=[0, 0, 0, 1]), 'give one orientation'),
    (lambda d: d['cameras'][0].update(orientation_xyzw=[0, 0, 0, 3]) or d['cameras'][0].pop('rpy_deg'),
     'not a unit quaternion'),
    (lambda d: d['cameras'][2].update(layout='kinect_v3'), "layout 'kinect_v3' is none of"),
    (lambda d: d['cameras'][2].update(name='the kitchen'), 'name must be a ROS name token'),
    (lambda d: d['cameras'][2].update(pose=[1, 2]), "unknown key(s) ['pose']"),
    (lambda d: d.update(merge_distance_m=-1), 'merge_distance_m must be a positive'),
    (lambda d: d.update(cameras=[]), 'cameras must be a non-empty list'),
])
def test_a_bad_house_file_is_one_clear_error(tmp_path, change, message):
    d = doc()
    change(d)
    import yaml
    path = tmp_path / 'house.yaml'
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(HouseError) as err:
        load_house(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_every_problem_of_a_file_in_one_error():
    d = doc()
    d['cameras'][0]['position'] = [0, 0, float('nan')]
    d['shared_views'] = [['front', 'attic']]
    with pytest.raises(HouseError) as err:
        parse_house(d, 'h.yaml')
    assert 'position' in str(err.value) and "['attic']" in str(err.value)


def test_not_yaml_or_no_file_is_a_house_error(tmp_path):
    (tmp_path / 'bad.yaml').write_text('cameras: [unclosed\n')
    for path in (tmp_path / 'bad.yaml', tmp_path / 'missing.yaml'):
        with pytest.raises(HouseError, match=str(path.name)):
            load_house(path)


def test_cameras_missing_from_the_file_and_no_file_at_all_are_their_own_rooms():
    house = parse_house(doc())
    assert house.unknown(['front', 'garage', 'side']) == ['garage']
    assert house.room_of('garage') == 'garage' and not house.shares_view('garage', 'front')
    empty = HouseModel.empty()
    assert empty.room_of('front') == 'front' and empty.room_of('') == ''
    assert not empty.shares_view('front', 'side') and empty.to_house('front', [0, 0, 1]) is None
    assert empty.unknown(['', 'front']) == ['front']


def test_a_scene_house_model_puts_the_cameras_where_their_extrinsics_say():
    from movement_synthesis.scene import TWO_CAMERAS, house_model

    house = house_model(TWO_CAMERAS, {'cam_front': 'living', 'cam_side': 'living'}, [['cam_front', 'cam_side']])
    assert house.shares_view('cam_front', 'cam_side') and house.room_of('cam_side') == 'living'
    for cam, tf in zip(TWO_CAMERAS, house.static_transforms(), strict=True):
        e = cam.extrinsics()
        assert tf.child == e['frame_id'] == house.cameras[cam.name].frame_id
        np.testing.assert_allclose(tf.translation, e['translation_m'])
        np.testing.assert_allclose(quaternion_matrix(tf.rotation_xyzw), quaternion_matrix(e['rotation_xyzw']),
                                   atol=1e-6)
