"""The lean reader gives what full rosbags deserialisation gives, for every body of Skeleton and MarkerArray bags."""

from pathlib import Path

import numpy as np
import pytest

import movement_common.bags as bags
import movement_common.bags.reader as bag_reader
from movement_common.bags import (
    SkeletonBagReader,
    SkeletonBagWriter,
    read_body_streams,
    write_marker_bag,
)
from movement_common.datasets import load_lasa
from movement_common.layouts import AZURE_KINECT, KINECT_V1, KINECT_V2
from movement_synthesis.synth import SynthConfig, synthesize

BAGS = Path(__file__).resolve().parents[1] / 'bags'


def _two_bodies(layout, drop_p=0.004):
    samples = load_lasa(demos=[1], shapes=['GShape', 'Angle', 'Sine'])
    cfg = SynthConfig(pause_s=(1.0, 2.0), drop_p=drop_p)
    a = synthesize(samples[:2], layout, seed=1, config=cfg, body_id=3)
    b = synthesize(samples[2:], layout, seed=2, config=cfg, body_id=7)
    by_stamp: dict[int, list] = {}
    for f in a.frames + b.frames:
        by_stamp.setdefault(f.stamp_ns, []).append(f)
    return [by_stamp[k] for k in sorted(by_stamp)]


def _full(path):
    out: dict[int, list] = {}
    with SkeletonBagReader(path, check=False) as r:
        for f in r.frames():
            out.setdefault(f.body_id, []).append(f)
    return out


def _assert_same(streams, full, joints=None):
    assert sorted(s.body_id for s in streams) == sorted(full)
    for s in streams:
        frames = full[s.body_id]
        cols = [frames[0].layout.index(j) for j in joints] if joints else slice(None)
        assert s.layout is frames[0].layout
        assert np.array_equal(s.t_ns, [f.stamp_ns for f in frames])
        assert np.array_equal(s.positions, np.stack([f.positions[cols] for f in frames]))
        assert np.array_equal(s.confidence, np.stack([f.confidence[cols] for f in frames]))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('layout', [KINECT_V1, KINECT_V2])
def test_skeleton_bags_with_two_bodies(tmp_path, storage, layout):
    with SkeletonBagWriter(tmp_path / 'bag', storage=storage) as w:
        for group in _two_bodies(layout):
            for f in group:
                w.write(f)
    _assert_same(read_body_streams(tmp_path / 'bag'), _full(tmp_path / 'bag'))
    joints = [layout.right_hand, layout.spine_base]
    _assert_same(read_body_streams(tmp_path / 'bag', joints=joints), _full(tmp_path / 'bag'), joints)


def test_azure_marker_bags_with_bodies_coming_and_going(tmp_path, monkeypatch):
    monkeypatch.setattr(bag_reader, 'LEAN_CHUNK', 97)  # groups split across chunks too
    write_marker_bag(tmp_path / 'azure', _two_bodies(AZURE_KINECT, drop_p=0.02))
    streams = read_body_streams(tmp_path / 'azure', joints=lambda lay: [lay.right_hand, lay.left_shoulder])
    full = _full(tmp_path / 'azure')
    assert len(full) == 2 and all(len(v) > 300 for v in full.values())
    _assert_same(streams, full, [AZURE_KINECT.right_hand, AZURE_KINECT.left_shoulder])


def test_bundled_bag_and_fallback_to_full_deserialisation(monkeypatch):
    (lean,) = read_body_streams(BAGS / 'lasa_short')
    monkeypatch.setattr(bag_reader, '_lean_skeletons', lambda *a: (_ for _ in ()).throw(ValueError('foreign')))
    (slow,) = read_body_streams(BAGS / 'lasa_short')
    assert np.array_equal(lean.t_ns, slow.t_ns) and np.array_equal(lean.positions, slow.positions)
    _assert_same([lean], _full(BAGS / 'lasa_short'))


def test_a_truncated_bag_is_a_bag_error(tmp_path):
    import shutil

    shutil.copytree(BAGS / 'lasa_short', tmp_path / 'bag')
    data = tmp_path / 'bag' / 'lasa_short.mcap'
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    with pytest.raises(bags.BagError, match='lasa_short'):
        read_body_streams(tmp_path / 'bag')


def test_pieces_are_joined_in_the_bags_order_whether_or_not_they_were_read_in_it():
    pieces = [np.array([[1.0], [2.0]]), np.array([[3.0]]), np.array([[4.0], [5.0]])]
    in_order = bag_reader._joined(pieces, np.arange(5))
    assert in_order.tolist() == [[1.0], [2.0], [3.0], [4.0], [5.0]]
    # Chunks out of time order: the third piece's messages came first in the bag.
    order = np.array([3, 4, 0, 1, 2])
    assert bag_reader._joined(pieces, order).ravel().tolist() == [4.0, 5.0, 1.0, 2.0, 3.0]
