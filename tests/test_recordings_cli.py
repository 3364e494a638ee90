"""movrec make-bag / import-csv / bag info / bag validate: results, bundled bags, and every bad input's message."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_typestore

from movement_common.bags import SKELETON_TYPE, SkeletonBagReader, SkeletonBagWriter, SkeletonFrame, typestore
from movement_common.datasets import load_lasa
from movement_common.layouts import KINECT_V1, KINECT_V2
from movement_common.tags import Tag, read_tags, write_tags
from movement_synthesis.testing import driver_marker_array
from movrec.cli import main

sys.path.insert(0, str(Path(__file__).parent))
from cli_errors import assert_error, run

ROOT = Path(__file__).resolve().parents[1]
BAGS = ROOT / 'bags'
T0 = 1_372_636_800 * 10**9


def _frames(n=10, layout=KINECT_V1):
    pos = np.tile([0.0, 0.0, 2.0], (layout.n_joints, 1))
    return [SkeletonFrame(T0 + k * 33_333_333, 1, layout, pos + 0.01 * k, np.full(layout.n_joints, 2, np.uint8))
            for k in range(n)]


def _write(path, frames, **kw):
    with SkeletonBagWriter(path, **kw) as w:
        for f in frames:
            w.write(f)
    return path


# --- make-bag -------------------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('mk') / 'two'
    assert main(['make-bag', '--data', 'lasa', '--split', 'test', '--select', '2', '--seed', '3',
                 '--out', str(out)]) == 0
    return out


def test_make_bag_reads_back_with_rosbags(small_bag):
    files = sorted(p.name for p in small_bag.iterdir())
    assert files == ['README.md', 'metadata.yaml', 'tags.csv', 'tags.xml', 'two.mcap']
    store = typestore()
    with Reader(small_bag) as r:
        msgs = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in r.messages()]
        assert {c.msgtype for c in r.connections} == {SKELETON_TYPE}
    with SkeletonBagReader(small_bag) as reader:
        frames = list(reader)
    assert len(msgs) == len(frames) > 200
    for msg, f in zip(msgs, frames, strict=True):
        assert np.array_equal([(p.x, p.y, p.z) for p in msg.positions], f.positions)
        assert np.array_equal(msg.confidence, f.confidence) and msg.layout == 'kinect_v1'
    # ... and they are exactly what the synthesiser made for that selection and seed.
    from movement_common.datasets import load_data
    from movement_synthesis.synth import synthesize
    from movrec.commands.recordings import select_samples

    rec = synthesize(select_samples(load_data('lasa', 'test'), 2, 3), layout=KINECT_V1, seed=3)
    assert [f.stamp_ns for f in rec.frames] == [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
    assert all(np.array_equal([(p.x, p.y, p.z) for p in m.positions], f.positions)
               for m, f in zip(msgs, rec.frames, strict=True))
    text = (small_bag / 'README.md').read_text() + (small_bag / 'metadata.yaml').read_text()
    assert 'SYNTHESISED, not a real Kinect recording' in text and 'LASA' in text
    tags = read_tags(small_bag / 'tags.xml')
    assert tags == read_tags(small_bag / 'tags.csv') and len(tags) == 2


def test_same_seed_same_bag(tmp_path, small_bag):
    again = tmp_path / 'two'
    assert main(['make-bag', '--data', 'lasa', '--split', 'test', '--select', '2', '--seed', '3',
                 '--out', str(again)]) == 0
    for name in ('two.mcap', 'metadata.yaml', 'tags.xml', 'tags.csv', 'README.md'):
        assert (again / name).read_bytes() == (small_bag / name).read_bytes(), name
    other = tmp_path / 'other'
    assert main(['make-bag', '--data', 'lasa', '--select', '2', '--seed', '4', '--out', str(other)]) == 0
    assert (other / 'other.mcap').read_bytes() != (small_bag / 'two.mcap').read_bytes()


def test_make_bag_from_a_directory_in_sqlite3(tmp_path, capsys):
    data = tmp_path / 'data'
    for label, k in (('circle', 0), ('line', 1)):
        (data / label).mkdir(parents=True)
        t = np.linspace(0, 2, 40)
        xy = np.column_stack([np.cos(t * 3), np.sin(t * 3)]) if k == 0 else np.column_stack([t, 0.5 * t])
        rows = '\n'.join(f'{a:.4f},{b:.4f},{c:.4f}' for a, (b, c) in zip(t, xy, strict=True))
        (data / label / 'a.csv').write_text('t,x,y\n' + rows + '\n')
    code, out, _ = run(capsys, 'make-bag', '--data', data, '--split', 'all', '--out', tmp_path / 'b',
                       '--storage', 'sqlite3', '--layout', 'kinect_v2')
    assert code == 0 and 'wrote' in out and (tmp_path / 'b' / 'b.db3').is_file()
    code, out, _ = run(capsys, 'bag', 'validate', tmp_path / 'b')
    assert code == 0 and 'kinect_v2' in out and '2 tags' in out


def test_failed_make_bag_leaves_nothing(tmp_path, capsys, monkeypatch):
    import movement_common.bags.writer as bags  # where the writer looks serialize_skeleton up

    real = bags.serialize_skeleton
    calls = {'n': 0}

    def failing(frame):
        calls['n'] += 1
        if calls['n'] == 50:
            raise bags.BagError('disk full (simulated)')
        return real(frame)

    monkeypatch.setattr(bags, 'serialize_skeleton', failing)
    assert_error(capsys, ['make-bag', '--data', 'lasa', '--select', '1', '--out', tmp_path / 'x'], 'disk full')
    assert list(tmp_path.iterdir()) == []
    assert_error(capsys, ['make-bag', '--data', tmp_path / 'none', '--out', tmp_path / 'y'], 'none: not a directory')
    assert list(tmp_path.iterdir()) == []


def test_make_bag_refuses_to_overwrite(tmp_path, capsys, small_bag):
    assert_error(capsys, ['make-bag', '--data', 'lasa', '--select', '1', '--out', small_bag],
                 r'two: exists already \(use --force')


# --- bundled bags -----------------------------------------------------------------------------------------------

def test_bundled_bags_exist_and_fit():
    total = sum(p.stat().st_size for p in BAGS.rglob('*') if p.is_file())
    assert total <= 30 * 2**20
    for name in ('lasa_demo', 'lasa_train', 'lasa_short', 'house_everyday', 'house_people'):
        assert (BAGS / name / 'metadata.yaml').is_file() and (BAGS / name / f'{name}.mcap').is_file()
    for cam in ('cam_front', 'cam_side'):
        assert (BAGS / 'house_two_cameras' / cam / f'{cam}.mcap').is_file()
    assert (BAGS / 'house_two_cameras' / 'cameras.yaml').is_file()
    assert 'synthesised' in (BAGS / 'README.md').read_text().lower()


@pytest.mark.parametrize(('name', 'demos'), [('lasa_demo', (4, 5, 6, 7)), ('lasa_train', (1, 2, 3))])
def test_bundled_tags_are_every_letter_of_the_split(name, demos):
    tags = read_tags(BAGS / name / 'tags.xml')
    assert tags == read_tags(BAGS / name / 'tags.csv')
    shapes = sorted({s.label for s in load_lasa(demos=[1])})
    assert sorted(t.source for t in tags) == sorted(f'lasa:{s}:{d}' for s in shapes for d in demos)
    assert all(t.label == t.source.split(':')[1] for t in tags)


@pytest.mark.slow
def test_bundled_demo_bag_info_and_validate(capsys):
    code, out, _ = run(capsys, 'bag', 'info', BAGS / 'lasa_demo')
    assert code == 0
    rate = float(re.search(r'Topic: /skeleton \| Type: movement_interfaces/msg/Skeleton \| Count: \d+ \| '
                           r'Serialization Format: cdr \| Rate: ([\d.]+) Hz', out).group(1))
    assert 29.5 < rate <= 30.0
    assert 'Storage id:        mcap' in out and 'Tags:              120 in' in out and '(30 labels)' in out
    code, out, _ = run(capsys, 'bag', 'validate', BAGS / 'lasa_demo')
    assert code == 0 and out.strip().endswith('OK') and '120 tags, all inside' in out


def test_bundled_short_bag_tags_match_the_letters_written():
    """In every tag window the right hand traces the tagged LASA demonstration (scaled), not another letter."""
    tags = read_tags(BAGS / 'lasa_short' / 'tags.xml')
    assert len(tags) == 10 and len({t.label for t in tags}) == 10
    demos = {s.source: s for s in load_lasa(demos=[4, 5, 6, 7])}
    with SkeletonBagReader(BAGS / 'lasa_short') as reader:
        frames = [f for f in reader if f.right_hand()[1] == 2]
    t = np.array([f.stamp_s for f in frames])
    hand = np.array([f.right_hand()[0] for f in frames])
    for tag in tags:
        m = (t >= tag.start_s - 1e-6) & (t <= tag.end_s + 1e-6)
        demo = demos[tag.source]
        tq = t[m] - tag.start_s
        ref = np.column_stack([np.interp(tq, demo.t, demo.x[:, k]) for k in range(2)])
        for k in range(2):
            if np.ptp(ref[:, k]) > 0.3 * np.ptp(demo.x, axis=0).max():
                assert np.corrcoef(hand[m, k], ref[:, k])[0, 1] > 0.95, (tag, k)
        # Just before the tag the hand is still rising: off the writing plane (farther from the camera).
        before = (t < tag.start_s - 0.3) & (t > tag.start_s - 0.6)
        assert hand[before, 2].mean() > hand[m, 2].mean() + 0.05


@pytest.mark.slow
def test_regenerating_the_short_bundled_bag_is_identical(tmp_path, capsys, monkeypatch):
    import movrec.commands.recordings as rc

    monkeypatch.setattr(rc, 'BUNDLED', tuple(b for b in rc.BUNDLED if b.name == 'lasa_short'))
    code, _, _ = run(capsys, 'make-bag', '--bundled', '--bags-dir', tmp_path)
    assert code == 0
    for name in ('lasa_short.mcap', 'metadata.yaml', 'tags.xml', 'tags.csv', 'README.md'):
        assert (tmp_path / 'lasa_short' / name).read_bytes() == (BAGS / 'lasa_short' / name).read_bytes(), name


def test_regenerating_a_house_bag_is_identical(tmp_path, capsys, monkeypatch):
    """The two-camera scene: both cameras' bags, their tags, cameras.yaml and house.yaml, byte for byte."""
    import movrec.commands.recordings as rc

    monkeypatch.setattr(rc, 'BUNDLED', ())
    monkeypatch.setattr(rc, 'BUNDLED_SCENES', tuple(b for b in rc.BUNDLED_SCENES if b.name == 'house_two_cameras'))
    code, out, _ = run(capsys, 'make-bag', '--bundled', '--bags-dir', tmp_path)
    assert code == 0 and 'cam_side' in out
    base = BAGS / 'house_two_cameras'
    for rel in ('cameras.yaml', 'house.yaml', 'README.md', *(f'{c}/{n}' for c in ('cam_front', 'cam_side')
                                              for n in (f'{c}.mcap', 'metadata.yaml', 'tags.xml', 'tags.csv'))):
        assert (tmp_path / 'house_two_cameras' / rel).read_bytes() == (base / rel).read_bytes(), rel


def test_make_bag_scene_writes_bodies_and_non_letter_tags(tmp_path, capsys):
    from movement_common.tags import read_tags
    from movement_synthesis.scene import tag_source_fields

    out = tmp_path / 'people'
    code, text, _ = run(capsys, 'make-bag', '--data', 'lasa', '--split', 'test', '--select', '4', '--scene',
                        'people', '--seed', '3', '--out', out)
    assert code == 0 and '4 bodies' in text
    tags = read_tags(out / 'tags.xml')
    assert any(t.label.startswith('_other:') for t in tags)
    assert {tag_source_fields(t.source)['actor'] for t in tags if not t.label.startswith('_')} == {
        'writer', 'second_writer'}
    code, _, err = run(capsys, 'make-bag', '--data', 'lasa', '--split', 'test', '--select', '4', '--scene',
                       'two_cameras', '--out', out)
    assert code != 0 and 'exists already' in err              # a scene never overwrites without --force


def test_make_bag_rooms_scene_writes_thirteen_cameras_with_body_1_and_their_house_file(tmp_path, capsys):
    from movement_common.house import load_house
    from movement_common.tags import read_tags

    out = tmp_path / 'rooms'
    code, _, _ = run(capsys, 'make-bag', '--data', 'lasa', '--split', 'test', '--select', '13', '--scene',
                        'rooms', '--seed', '3', '--out', out)
    assert code == 0
    house = load_house(out / 'house.yaml')
    cams = sorted(p.name for p in out.iterdir() if (p / 'metadata.yaml').is_file())
    assert cams == sorted(house.cameras) and len(cams) == 13 and not house.shared
    assert len({house.room_of(c) for c in cams}) == 13
    assert all('body=1' in t.source for c in cams for t in read_tags(out / c / 'tags.xml'))


# --- import-csv and the Azure Kinect convention ------------------------------------------------------------------

def _csv_rows(layout, n=6, t0=100.0):
    rows = []
    for k in range(n):
        cells = [f'{t0 + k / 30:.6f}']
        for j in range(layout.n_joints):
            state = 1 if (j == layout.index(layout.right_hand) and k == 2) else 2
            cells += [f'{0.01 * j:.3f}', f'{0.5 - 0.02 * j + 0.01 * k:.3f}', f'{2.0 + 0.001 * j:.3f}', str(state)]
        rows.append(','.join(cells))
    return rows


def _header(layout):
    return ','.join(['timestamp'] + [f'{j}_{c}' for j in layout.joints for c in ('x', 'y', 'z', 'state')])


def test_import_csv_v1_with_header_and_v2_without(tmp_path, capsys):
    (tmp_path / 'v1.csv').write_text('# exported by hand\n' + _header(KINECT_V1) + '\n' +
                                     '\n'.join(_csv_rows(KINECT_V1)) + '\n')
    write_tags(tmp_path / 't.csv', [Tag('wave', 100.03, 100.1)])
    code, out, _ = run(capsys, 'import-csv', tmp_path / 'v1.csv', '--out', tmp_path / 'b1',
                       '--tags', tmp_path / 't.csv')
    assert code == 0 and '6 kinect_v1 frames' in out and '1 tags' in out
    with SkeletonBagReader(tmp_path / 'b1') as reader:
        frames = list(reader)
    assert len(frames) == 6 and frames[0].layout is KINECT_V1 and frames[0].stamp_ns == 100 * 10**9
    assert frames[1].positions[3].tolist() == [0.03, 0.45, 2.003]  # joint 3, row 2: 0.5 - 0.02 * 3 + 0.01
    assert frames[2].right_hand()[1] == 1 and frames[0].right_hand()[1] == 2
    assert read_tags(tmp_path / 'b1' / 'tags.xml')[0].label == 'wave'
    (tmp_path / 'v2.csv').write_text('\n'.join(_csv_rows(KINECT_V2, t0=5000.0)) + '\n')
    code, out, _ = run(capsys, 'import-csv', tmp_path / 'v2.csv', '--out', tmp_path / 'b2', '--time-unit', 'ms')
    assert code == 0 and 'kinect_v2' in out
    code, out, _ = run(capsys, 'bag', 'validate', tmp_path / 'b2')
    assert code == 0 and 'no tag file' in out


def test_azure_and_csv_bags_replay_through_the_same_reader(tmp_path):
    """The same person in a MarkerArray bag (driver convention) and an imported CSV bag: same common-frame hand."""
    store = get_typestore(Stores.ROS2_JAZZY)
    hand_common = np.array([[0.30 + 0.01 * k, 0.20 - 0.01 * k, 1.7] for k in range(5)])
    # Kinect v1 CSV: skeleton space is already the common frame.
    rows = []
    for k in range(5):
        cells = [f'{10 + k / 30:.6f}']
        for j in range(20):
            p = hand_common[k] if j == KINECT_V1.index('HandRight') else (0.0, 0.1, 2.0)
            cells += [f'{p[0]:.4f}', f'{p[1]:.4f}', f'{p[2]:.4f}', '2']
        rows.append(','.join(cells))
    (tmp_path / 'k.csv').write_text('\n'.join(rows) + '\n')
    assert main(['import-csv', str(tmp_path / 'k.csv'), '--out', str(tmp_path / 'csvbag')]) == 0
    # Azure Kinect driver: depth camera frame (x right, y down as the camera looks), id = body*100 + joint.
    with Writer(tmp_path / 'azure', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/body_tracking_data', 'visualization_msgs/msg/MarkerArray', typestore=store)
        for k in range(5):
            stamp = round(float(f'{10 + k / 30:.6f}') * 1e9)  # the CSV's microseconds
            joints = [hand_common[k] if j == 15 else (0.0, 0.1, 2.0) for j in range(32)]
            msg = driver_marker_array(store, [(7, [(-x, -y, z) for x, y, z in joints])], stamp)
            w.write(c, stamp, bytes(store.serialize_cdr(msg, 'visualization_msgs/msg/MarkerArray')))
    tracks = {}
    for name in ('csvbag', 'azure'):
        with SkeletonBagReader(tmp_path / name) as reader:
            frames = list(reader)
        tracks[name] = (np.array([f.right_hand()[0] for f in frames]), [f.stamp_ns for f in frames])
    assert np.allclose(tracks['csvbag'][0], hand_common, atol=1e-4)
    assert np.allclose(tracks['azure'][0], hand_common, atol=1e-9)
    assert tracks['csvbag'][1] == tracks['azure'][1]


# --- bad input: one clear message naming the file (and message index or line), exit 2, nothing left behind --------

@pytest.fixture
def good_bag(tmp_path):
    return _write(tmp_path / 'good', _frames())


def test_bad_missing_metadata(capsys, good_bag):
    (good_bag / 'metadata.yaml').unlink()
    assert_error(capsys, ['bag', 'validate', good_bag], r'good/metadata\.yaml: missing metadata\.yaml, not a rosbag2')
    assert_error(capsys, ['bag', 'info', good_bag], r'good/metadata\.yaml: missing metadata\.yaml')


def test_bad_no_such_bag(capsys, tmp_path):
    assert_error(capsys, ['bag', 'validate', tmp_path / 'nope'], r'nope: no such bag')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bad_truncated_storage_file(capsys, tmp_path, storage):
    bag = _write(tmp_path / 'cut', _frames(200), storage=storage)
    data = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    os.truncate(data, data.stat().st_size // 2)
    assert_error(capsys, ['bag', 'validate', bag], rf'cut/cut\.{data.suffix[1:]}: cannot read the storage file, '
                                                  r'truncated or corrupt\?')
    assert_error(capsys, ['bag', 'info', bag], rf'cut\.{data.suffix[1:]}: cannot read the storage file')


def test_bad_unknown_storage_plugin(capsys, good_bag):
    meta = good_bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('storage_identifier: mcap', 'storage_identifier: rosbag_v3'))
    assert_error(capsys, ['bag', 'validate', good_bag],
                 r"good: cannot open bag: Storage plugin 'rosbag_v3' not supported \(supported: mcap, sqlite3\)")


def test_bad_no_skeleton_topic(capsys, tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(tmp_path / 'chat', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        w.write(c, T0, bytes(store.serialize_cdr(store.types['std_msgs/msg/String'](data='hi'), 'std_msgs/msg/String')))
    assert_error(capsys, ['bag', 'validate', tmp_path / 'chat'],
                 r'chat: no skeleton topic .*; topics: /chatter \[std_msgs/msg/String\]')


def _raw_skeleton_bag(path, messages):
    """Write Skeleton messages built field by field (to make ones the project's writer never would)."""
    store = typestore()
    T = store.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/skeleton', SKELETON_TYPE, typestore=store)
        for k, (layout, n) in enumerate(messages):
            stamp = T0 + k * 33_333_333
            msg = T[SKELETON_TYPE](
                header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=stamp // 10**9,
                                                                                    nanosec=stamp % 10**9),
                                                frame_id='cam'),
                body_id=1, layout=layout, joint_names=[],
                positions=[T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=2.0)] * n,
                confidence=np.full(n, 2, np.uint8))
            w.write(c, stamp, bytes(store.serialize_cdr(msg, SKELETON_TYPE)))
    return path


def test_bad_joint_count(capsys, tmp_path):
    bag = _raw_skeleton_bag(tmp_path / 'j', [('', 20), ('', 25), ('', 21)])
    assert_error(capsys, ['bag', 'validate', bag],
                 r'j: message 2 on /skeleton: 21 joints; no layout has 21 '
                 r'\(kinect_v1 20, kinect_v2 25, azure_kinect 32\)')
    bag = _raw_skeleton_bag(tmp_path / 'k', [('kinect_v1', 25)])
    assert_error(capsys, ['bag', 'validate', bag], r'k: message 0 on /skeleton: 25 joints, layout kinect_v1 has 20')


@pytest.mark.parametrize('value', [np.nan, np.inf, -np.inf])
def test_bad_non_finite_coordinates(capsys, tmp_path, value):
    frames = _frames()
    frames[4].positions = frames[4].positions.copy()
    frames[4].positions[11, 1] = value
    bag = _write(tmp_path / 'nan', frames)
    assert_error(capsys, ['bag', 'validate', bag],
                 r'nan: message 4 on /skeleton: NaN or infinite coordinates at joint 11 \(HandRight\)')


def test_bad_non_increasing_stamps(capsys, tmp_path):
    frames = _frames()
    frames[6].stamp_ns = frames[5].stamp_ns
    with SkeletonBagWriter(tmp_path / 'st') as w:
        for k, f in enumerate(frames):
            w.write(f, log_time_ns=T0 + k * 33_333_333)
    assert_error(capsys, ['bag', 'validate', tmp_path / 'st'],
                 r'st: message 6 on /skeleton: stamp 1372636800\.166666665 s of body 1 does not increase')


def test_bad_tag_file_that_does_not_parse(capsys, good_bag):
    (good_bag / 'tags.xml').write_text('<tags>\n  <tag label="A" start="1" end="2">\n</tags>\n')
    assert_error(capsys, ['bag', 'validate', good_bag], r'good/tags\.xml:3: not well-formed XML')
    assert_error(capsys, ['bag', 'info', good_bag], r'good/tags\.xml:3: not well-formed XML')
    (good_bag / 'tags.xml').unlink()
    (good_bag / 'tags.csv').write_text('label,start,end\nA,1372636800.0,oops\n')
    assert_error(capsys, ['bag', 'validate', good_bag], r"good/tags\.csv:2: end 'oops' is not a number")


def test_bad_tags_outside_the_bag(capsys, good_bag, tmp_path):
    write_tags(good_bag / 'tags.xml', [Tag('A', 1372636800.05, 1372636800.2), Tag('B', 1372636800.1, 1372636900.0)])
    assert_error(capsys, ['bag', 'validate', good_bag],
                 r"good/tags\.xml:4: tag 2 \('B', .*\) lies outside the bag's time range")
    write_tags(tmp_path / 'elsewhere.csv', [Tag('A', 1.0, 2.0)])
    assert_error(capsys, ['bag', 'validate', good_bag, '--tags', tmp_path / 'elsewhere.csv'],
                 r"elsewhere\.csv:2: tag 1 \('A', .*\) lies outside")


@pytest.mark.parametrize(('content', 'pattern'), [
    (lambda: ','.join(['1.0'] + ['0'] * 10), r'k\.csv:1: 11 columns; expected timestamp then x,y,z,state per joint: '
                                              r'81 \(Kinect v1\) or 101 \(Kinect v2\)'),
    (lambda: '\n'.join([*_csv_rows(KINECT_V1)[:2], _csv_rows(KINECT_V1)[2].replace('0.010', 'nan', 1)]),
     r'k\.csv:3: NaN or infinite value in column'),
    (lambda: '\n'.join([*_csv_rows(KINECT_V1)[:2], _csv_rows(KINECT_V1)[0]]),
     r'k\.csv:3: timestamp 100\.000000 does not increase'),
    (lambda: '\n'.join([*_csv_rows(KINECT_V1)[:1], _csv_rows(KINECT_V1)[1].rsplit(',', 1)[0] + ',7']),
     r'k\.csv:2: state 7 of joint FootRight is not 0, 1 or 2'),
    (lambda: _header(KINECT_V1).replace('HandRight_x', 'HandR_x') + '\n' + _csv_rows(KINECT_V1)[0],
     r"k\.csv:1: header column 46 is 'HandR_x', expected 'HandRight_x' \(kinect_v1 order\)"),
    (lambda: '\n'.join([*_csv_rows(KINECT_V1)[:1], _csv_rows(KINECT_V1)[1].replace('2.000', 'abc', 1)]),
     r"k\.csv:2: non-numeric cell 'abc'"),
    (lambda: '# nothing\n', r'k\.csv: no data rows'),
])
def test_bad_csv_import_names_the_line_and_leaves_nothing(capsys, tmp_path, content, pattern):
    (tmp_path / 'k.csv').write_text(content() + '\n')
    assert_error(capsys, ['import-csv', tmp_path / 'k.csv', '--out', tmp_path / 'out'], pattern)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['k.csv']


def test_bad_csv_layout_mismatch_and_tags(capsys, tmp_path):
    (tmp_path / 'k.csv').write_text('\n'.join(_csv_rows(KINECT_V1)) + '\n')
    assert_error(capsys, ['import-csv', tmp_path / 'k.csv', '--out', tmp_path / 'out', '--layout', 'kinect_v2'],
                 r'k\.csv:1: 20 joints, but --layout kinect_v2 has 25')
    write_tags(tmp_path / 't.xml', [Tag('A', 50.0, 60.0)])
    assert_error(capsys, ['import-csv', tmp_path / 'k.csv', '--out', tmp_path / 'out', '--tags', tmp_path / 't.xml'],
                 r"t\.xml:3: tag 1 \('A', .*\) lies outside")
    assert not (tmp_path / 'out').exists()
