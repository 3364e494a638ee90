"""movrec autotag over a tree of synthesised house recordings: index, resume, interruption, kept tags, bad input."""

import csv
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from movement_common.datasets import load_lasa
from movement_common.tags import Tag, read_tags, write_tags
from movement_synthesis.house_synth import TRUTH_FILE, write_house_tree
from movrec.cli import main
from movrec.matching import match_tags
from movrec.tagging import autotagger as autotag

ROOT = Path(__file__).resolve().parents[1]
DMP = ROOT / 'ros2_ws' / 'models' / 'dmp_default.npz'


@pytest.fixture(scope='module')
def house(tmp_path_factory):
    root = tmp_path_factory.mktemp('house') / 'house'
    samples = load_lasa(demos=[4], shapes=['GShape', 'Angle', 'Sine', 'Snake', 'WShape', 'Zshape', 'NShape', 'JShape'])
    write_house_tree(root, samples, cameras=2, bags_per_camera=1, bodies=2, idle_s=(4.0, 8.0), seed=5)
    return root


@pytest.fixture
def tree(house, tmp_path):
    shutil.copytree(house, tmp_path / 'house')
    return tmp_path / 'house'


def _bags(root):
    return sorted(p.parent for p in root.rglob(TRUTH_FILE))


def _run(root, **kw):
    settings = autotag.Settings(models=kw.pop("models", []), profile=kw.pop("profile", "letters"))
    return autotag.run([str(root)], settings, root, jobs=1, **kw)


def test_index_matches_the_generation_tags_for_every_camera_and_body(tree):
    s = _run(tree)
    assert s['done'] == 2 and not s['failed']
    index = json.loads((tree / 'autotag_index.json').read_text())
    rows = index['movements']
    assert {r['camera'] for r in rows} == {'camera_01', 'camera_02'} and {r['body'] for r in rows} == {1, 2}
    n_match = n = 0
    for bag in _bags(tree):
        truth = read_tags(bag / TRUTH_FILE)
        mine = [(r['start'], r['end']) for r in rows if r['bag'] == f'house/{bag.relative_to(tree)}']
        n_match += len(match_tags(mine, truth))
        n += len(mine) + len(truth)
        assert (bag / 'tags.xml').is_file() and (bag / 'tags.csv').is_file() and (bag / autotag.SIDECAR).is_file()
        tags = read_tags(bag / 'tags.xml')
        assert len(tags) == len(mine) and read_tags(bag / 'tags.csv') == tags
    assert 2 * n_match / n >= 0.9
    header = (tree / 'autotag_index.csv').read_text().splitlines()[0]
    assert header == ','.join(autotag.INDEX_COLUMNS)
    assert (tree / 'autotag_report.png').stat().st_size > 1000
    assert '| camera_02 | 1 |' in (tree / 'autotag_report.md').read_text()


def test_a_second_run_skips_done_bags_and_redoes_changed_ones(tree):
    _run(tree)
    first, second = _bags(tree)
    before = {b: (b / 'tags.xml').stat().st_mtime_ns for b in (first, second)}
    s = _run(tree)
    assert s['skipped'] == 2 and s['done'] == 0 and s['movements'] > 0
    assert {b: (b / 'tags.xml').stat().st_mtime_ns for b in (first, second)} == before
    data = next(first.glob('*.mcap'))
    later = (first / autotag.SIDECAR).stat().st_mtime_ns + 10**9
    os.utime(data, ns=(later, later))  # the bag was re-recorded after its tags
    s = _run(tree)
    assert s['done'] == 1 and s['skipped'] == 1
    assert _run(tree, force=True)['done'] == 2


def test_an_interrupted_run_leaves_finished_bags_complete_and_no_half_written_file(tree, monkeypatch):
    real = autotag.write_tag_files
    calls = []

    def write_then_stop(paths, tags):
        calls.append(paths)
        if len(calls) == 2:  # the second bag's tags.xml and tags.csv: the user presses Ctrl-C
            raise KeyboardInterrupt
        return real(paths, tags)

    monkeypatch.setattr(autotag, 'write_tag_files', write_then_stop)
    with pytest.raises(KeyboardInterrupt):
        _run(tree)
    first, second = _bags(tree)
    assert (first / autotag.SIDECAR).is_file() and read_tags(first / 'tags.xml')
    assert not (second / autotag.SIDECAR).exists() and not (second / 'tags.xml').exists()
    assert not [p for p in tree.rglob('*') if '.tmp' in p.name or '.partial' in p.name]
    monkeypatch.setattr(autotag, 'write_tag_files', real)
    s = _run(tree)
    assert s['skipped'] == 1 and s['done'] == 1


@pytest.mark.skipif(not DMP.is_file(), reason='default models not trained (run the README set-up)')
def test_a_persons_tags_are_kept_and_only_get_suggestions(tree):
    bag = _bags(tree)[0]
    truth = read_tags(bag / TRUTH_FILE)
    named = Tag(truth[0].label, truth[0].start_s, truth[0].end_s, 'tag_editor')
    quiet = Tag('wave', truth[0].start_s - 3.0, truth[0].start_s - 2.0, 'tag_editor')
    renamed = Tag('Angle', truth[1].start_s, truth[1].end_s, 'autotag:/skeleton:1')  # detected, then named
    write_tags(bag / 'tags.xml', [quiet, named, renamed])
    s = _run(tree, models=[str(DMP)], force=True)
    assert not s['failed']
    after = read_tags(bag / 'tags.xml')
    for mine in (quiet, named, renamed):
        kept = [t for t in after if (t.label, t.start_s, t.end_s, t.source) == (mine.label, mine.start_s, mine.end_s,
                                                                            mine.source)]
        assert len(kept) == 1, mine
    assert next(t for t in after if t.source == 'tag_editor' and t.label == named.label).suggested
    added = [t for t in after if autotag.is_autotag_tag(t)]
    assert added and all(t.suggested and 0 <= t.confidence <= 1 for t in added)
    assert not any(t.start_s < named.end_s and named.start_s < t.end_s for t in added)  # no duplicate of a tag


def test_bad_inputs_are_one_line_each_in_the_index_and_the_exit_status(tree, tmp_path, monkeypatch, capsys):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    good = _bags(tree)[0]
    shutil.copytree(good, tree / 'broken' / 'truncated')
    data = next((tree / 'broken' / 'truncated').glob('*.mcap'))
    data.write_bytes(data.read_bytes()[:2000])
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(tree / 'broken' / 'no_skeleton', version=9) as w:
        c = w.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        w.write(c, 1, bytes(store.serialize_cdr(store.types['std_msgs/msg/String'](data='hi'), 'std_msgs/msg/String')))
    (tree / 'broken' / 'no_metadata').mkdir()
    (tree / 'broken' / 'no_metadata' / 'x.mcap').write_bytes(b'not a bag')
    locked = tree / 'broken' / 'locked'
    locked.mkdir()
    real_scandir = os.scandir

    def scandir(path='.'):
        if Path(path) == locked:
            raise PermissionError(13, 'Permission denied', str(path))
        return real_scandir(path)

    monkeypatch.setattr(os, 'scandir', scandir)
    (_bags(tree)[1] / 'tags.xml').write_text('<tags><tag label="x" start="1" end="oops"/></tags>')
    assert main(['autotag', str(tree), '--jobs', '1']) == 1
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith('failed:')]
    assert len(err) == 5, err
    for word in ('truncated', 'no_skeleton', 'no_metadata', 'locked', 'oops'):
        assert sum(word in line for line in err) == 1, (word, err)
    index = json.loads((tree / 'autotag_index.json').read_text())
    assert len(index['summary']['failed']) == 5 and index['summary']['done'] == 1
    with (tree / 'autotag_index.csv').open() as fh:
        assert sum(bool(row['error']) for row in csv.DictReader(fh)) == 5


def test_export_writes_labelled_trajectories_from_the_shared_export(tree, tmp_path):
    from movement_common.datasets import load_labelled_dir

    bag = _bags(tree)[0]
    truth = read_tags(bag / TRUTH_FILE)
    write_tags(bag / 'tags.xml', [Tag(t.label, t.start_s, t.end_s, 'person') for t in truth])
    assert main(['autotag', str(tree), '--jobs', '1', '--quiet', '--export', str(tmp_path / 'out')]) == 0
    samples = load_labelled_dir(tmp_path / 'out')
    assert sorted(s.label for s in samples) == sorted(t.label for t in truth)
    assert all(s.dims == 3 and len(s.t) > 20 for s in samples)
    assert main(['autotag', str(tree), '--jobs', '1', '--quiet', '--export', str(tmp_path / 'all'),
                 '--all-joints']) == 0
    wide = load_labelled_dir(tmp_path / 'all')
    assert wide and all(s.dims == 3 * 25 for s in wide)  # Kinect v2: 25 joints
    assert main(['autotag', str(tree), '--jobs', '1', '--quiet', '--export', str(tmp_path / 'hands'),
                 '--both-hands']) == 0
    hands = {Path(s.source).relative_to(tmp_path / 'hands'): s for s in load_labelled_dir(tmp_path / 'hands')}
    right = {Path(s.source).relative_to(tmp_path / 'out'): s for s in samples}
    assert hands.keys() == right.keys()
    for key, s in hands.items():
        assert s.dims == 6 and s.meta['columns'] == ['right_x', 'right_y', 'right_z', 'left_x', 'left_y', 'left_z']
        np.testing.assert_array_equal(s.x[:, :3], right[key].x)  # the right hand as the 3-D export has it
        # the left hand in the same person frame: on the person's other side, at about shoulder width
        across = np.median(s.x[:, 0] - s.x[:, 3])
        assert 0.15 < across < 1.0, across
    assert main(['autotag', str(tree), '--both-hands', '--all-joints', '--export', str(tmp_path / 'x')]) == 2
    assert main(['autotag', str(tree), '--both-hands']) == 2


def test_the_tag_editor_opens_an_autotagged_bag_without_detecting(tmp_path, monkeypatch):
    from movrec.tagging.editor import session as editor_session

    bag = tmp_path / 'lasa_short'
    shutil.copytree(ROOT / 'bags' / 'lasa_short', bag)
    (bag / 'tags.xml').unlink()
    (bag / 'tags.csv').unlink()
    assert main(['autotag', str(bag), '--jobs', '1', '--quiet', '--out', str(tmp_path)]) == 0
    stored = autotag.read_sidecar(bag)['movements']

    def no_detection(*_a, **_k):
        raise AssertionError('detected again')

    monkeypatch.setattr(editor_session.EditorSession, 'start_detection', no_detection)
    session = editor_session.EditorSession(bag)
    st = session.state()
    assert st['detection']['state'] == 'done' and st['detection']['source'] == 'index'
    assert [tuple(d) for d in st['detected']] == [(round(m['start'] - session.t0, 4), round(m['end'] - session.t0, 4))
                                                  for m in stored]
    assert len(st['tags']) == len(stored)
    monkeypatch.undo()
    session.op({'op': 'rename', 'indices': [0], 'label': 'GShape'})
    session.save()
    # A re-detection with other parameters no longer matches the stored result: the editor detects.
    fresh = editor_session.EditorSession(bag, detector={'min_duration_s': 0.8})
    fresh.wait_detection(60)
    assert fresh.state()['detection'].get('source') != 'index'
    np.testing.assert_equal(len(fresh.state()['tags']), len(stored))


def test_vectorised_detection_is_the_node_loop_on_every_body_of_the_house(house):
    from movement_common.bags import read_body_streams

    n = 0
    for bag in _bags(house):
        for stream in read_body_streams(bag):
            fast = autotag.detect_body(stream, autotag.Settings(profile="letters"))[0]
            slow = autotag.detect_body(stream, autotag.Settings(profile="letters"), per_frame=True)[0]
            assert [(m.start, m.end) for m in fast] == [(m.start, m.end) for m in slow]
            n += len(slow)
    assert n >= 7  # 8 letters in the house


def test_ctrl_c_on_a_running_command_leaves_every_file_whole(house, tmp_path):
    import signal
    import subprocess
    import sys
    import time

    root = tmp_path / 'many'
    for k in range(4):
        for bag in _bags(house):
            shutil.copytree(bag, root / f'copy{k}' / bag.parent.name / bag.name)
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = subprocess.Popen([sys.executable, '-m', 'movrec.cli', 'autotag', str(root), '--jobs', '2', '--quiet',
                             '--profile', 'letters'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(root.rglob(autotag.SIDECAR)) and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=120)
    bags = _bags(root)
    done = [b for b in bags if (b / autotag.SIDECAR).exists()]
    assert done, 'no bag finished before the interrupt'
    assert (proc.returncode == 130 and b'interrupted' in err) or len(done) == len(bags)
    for bag in bags:
        for name in ('tags.xml', 'tags.csv'):
            if (bag / name).exists():
                read_tags(bag / name)  # whole, parseable
        if bag in done:
            assert autotag.read_sidecar(bag) is not None and (bag / 'tags.xml').exists()
    assert not [p for p in root.rglob('*') if '.tmp' in p.name or '.partial' in p.name]
    s = _run(root)
    assert s['skipped'] >= len(done) and s['skipped'] + s['done'] == len(bags) and not s['failed']


def test_a_stored_result_counts_only_while_it_is_newer_than_the_bag(tmp_path):
    bag = tmp_path / 'lasa_short'
    shutil.copytree(ROOT / 'bags' / 'lasa_short', bag)
    assert autotag.newer_sidecar(bag) is None  # nothing stored yet
    assert main(['autotag', str(bag), '--jobs', '1', '--quiet', '--out', str(tmp_path)]) == 0
    stored = autotag.newer_sidecar(bag)
    assert stored is not None and stored['movements']
    detector = stored['settings']['detector']
    assert autotag.stored_movements(bag, detector, profile=stored['settings'].get('profile', 'letters'))
    later = (bag / autotag.SIDECAR).stat().st_mtime_ns + 10**9
    os.utime(bag / 'metadata.yaml', ns=(later, later))  # the recording changed after autotag ran
    assert autotag.newer_sidecar(bag) is None
    assert autotag.stored_movements(bag, detector, profile=stored['settings'].get('profile', 'letters')) is None


def test_a_body_is_detected_on_the_node_parts_whether_they_are_one_run_or_not():
    """detect_body takes a part that is one run of frames as a view (no copy of the recording's joints), any other
    by its indices: both give detect_stream's movements on exactly those frames."""
    from motion_detector.actions import body_joints, detect_stream
    from movement_common.bags import BodyStream
    from movement_common.layouts import KINECT_V2
    from movement_synthesis.testing import standing_v2_pose

    assert autotag._as_slice(np.arange(3, 9)) == slice(3, 9)
    assert autotag._as_slice(np.array([0, 1, 3])).tolist() == [0, 1, 3]
    rng = np.random.default_rng(4)
    n = 30 * 30
    t_ns = (10**9 * (50.0 + np.arange(n) / 30.0)).astype(np.int64)
    pos = standing_v2_pose() + 0.003 * rng.standard_normal((n, KINECT_V2.n_joints, 3))
    hand = KINECT_V2.index('HandRight')
    pos[300:360, hand, 1] += 0.4 * np.sin(np.linspace(0, np.pi, 60))  # an action of the right hand
    joints = body_joints(KINECT_V2)
    cols = [KINECT_V2.index(j) for j in joints]
    conf = np.full((n, len(cols)), 2, np.uint8)
    settings = autotag.Settings(profile='actions')
    for stamps in (t_ns, np.insert(t_ns, 200, t_ns[199])[:n]):  # one run; a duplicate stamp (a frame dropped)
        stream = BodyStream('/skeleton', 1, KINECT_V2, tuple(joints), stamps, pos[:, cols], conf)
        moves, _, _ = autotag.detect_body(stream, settings)
        idx = autotag.node_parts(stamps)[0]
        want = detect_stream(KINECT_V2, stream.common()[idx], conf[idx], stream.joints, stamps[idx] * 1e-9,
                             settings.config(), settings.frame_tau_s)
        assert [(m.start, m.end) for m in moves] == want.spans and len(moves) == 1


def test_both_hands_left_hand_in_the_detectors_person_frame_and_a_stream_without_one_is_an_error():
    from movement_common.bags import BagError, BodyStream
    from movement_common.layouts import KINECT_V2

    rng = np.random.default_rng(3)
    n, joints = 90, KINECT_V2.joints
    base = rng.normal(0.0, 0.3, (len(joints), 3)) + np.array([0.0, 0.0, 2.5])
    positions = base + rng.normal(0.0, 0.01, (n, len(joints), 3))
    right, left = joints.index('HandRight'), joints.index('HandLeft')
    positions[:, right] += np.linspace(0.0, 0.4, n)[:, None]  # a movement the person frame must not change
    t_ns = np.arange(n, dtype=np.int64) * 33_000_000
    t = t_ns * 1e-9
    mirrored = positions.copy()
    mirrored[:, left] = positions[:, right]
    stream = BodyStream('/body', 1, KINECT_V2, joints, t_ns, mirrored, np.full((n, len(joints)), 2.0))
    # the left hand where the right one is: the detector's person-frame right hand, exactly in the actions profile
    # (autotag's default: the frame follows the torso at every frame); the letters profile holds its frame still
    # during a letter, so there it differs by the torso's drift over the movement (millimetres here)
    for profile, atol in (('actions', 1e-9), ('letters', 0.01)):
        _moves, hand_person, _t = autotag.detect_body(stream, autotag.Settings(profile=profile))
        have = np.all(np.isfinite(hand_person), axis=1)
        assert have.sum() > n // 2
        np.testing.assert_allclose(autotag.left_hand_person(stream, t, 1.0)[have], hand_person[have], atol=atol)
    keep = [i for i, j in enumerate(joints) if j != 'HandLeft']
    no_left = BodyStream('/body', 1, KINECT_V2, tuple(joints[i] for i in keep), t_ns, positions[:, keep],
                         stream.confidence[:, keep])
    with pytest.raises(BagError, match='no left hand'):
        autotag.left_hand_person(no_left, t, 1.0)


def test_a_model_of_more_coordinates_than_a_movement_segment_is_refused_once_with_what_to_do(tmp_path, capsys):
    """A model taught on a --both-hands export (6 coordinates) cannot suggest from a movement's right hand, nor run
    in the graph: autotag and the recognizer nodes' loader refuse it before any work, naming the fix."""
    from dmp_recognizer.recognizer import DmpRecognizer
    from movement_common.model_io import ModelFileError
    from movement_common.recognizer import load_model_for

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 150)  # preprocessed: the DMP's 150 points
    shapes = {'up': np.column_stack([t] * 6), 'round': np.column_stack([np.sin(3 * t), np.cos(3 * t)] * 3)}
    trajectories, labels = [], []
    for label, x in shapes.items():
        for _ in range(3):
            trajectories.append(x + rng.normal(0, 0.01, x.shape))
            labels.append(label)
    six = tmp_path / 'both_hands.npz'
    DmpRecognizer().fit(trajectories, labels).save(six)
    with pytest.raises(ModelFileError, match=r'6 coordinates.*right hand'):
        load_model_for('dmp', DmpRecognizer, six)
    bag = tmp_path / 'house'
    bag.mkdir()
    assert main(['autotag', str(bag), '--model', str(six), '--quiet']) != 0
    err = capsys.readouterr().err
    assert '6 coordinates' in err and 'movrec autotag --export' in err
