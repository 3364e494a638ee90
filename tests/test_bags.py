"""Bag I/O: typestore from the .msg files, round trips, the Azure Kinect MarkerArray convention, atomic writes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_typestore

from movement_common.bags import (
    MARKER_ARRAY_TYPE,
    SKELETON_TYPE,
    TRACKED,
    BagError,
    SkeletonBagReader,
    SkeletonBagWriter,
    SkeletonFrame,
    bag_info,
    interface_msg_dir,
    read_frames,
    typestore,
)
from movement_common.layouts import AZURE_KINECT, KINECT_V1, KINECT_V2
from movement_synthesis.testing import driver_marker_array

T0 = 1_700_000_000 * 10**9


def _frames(layout=KINECT_V1, n=20, body_id=1, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        pos = (rng.normal(0, 0.3, (layout.n_joints, 3)) + np.array([0, 0, 2.0])).astype(np.float32).astype(float)
        conf = rng.integers(0, 3, layout.n_joints).astype(np.uint8)
        out.append(SkeletonFrame(T0 + k * 33_333_333, body_id, layout, pos, conf, frame_id=layout.frame_id))
    return out


def test_typestore_hashes_equal_the_rosidl_generated_ones():
    store = typestore()
    for name in ('Skeleton', 'Recognition', 'ClassHypothesis'):
        assert (interface_msg_dir() / f'{name}.msg').is_file()
        installed = Path(sys.prefix) / 'share' / 'movement_interfaces' / 'msg' / f'{name}.json'
        if not installed.is_file():
            pytest.skip('movement_interfaces is not installed (run the README set-up)')
        hashes = json.loads(installed.read_text())['type_hashes']
        want = next(h['hash_string'] for h in hashes if h['type_name'] == f'movement_interfaces/msg/{name}')
        assert store.hash_rihs01(f'movement_interfaces/msg/{name}') == want


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('layout', [KINECT_V1, KINECT_V2, AZURE_KINECT], ids=lambda lay: lay.name)
def test_round_trip_through_plain_rosbags(tmp_path, storage, layout):
    frames = _frames(layout)
    with SkeletonBagWriter(tmp_path / 'bag', storage=storage, custom_data={'k': 'v'}) as w:
        for f in frames:
            w.write(f)
    # Read back with rosbags alone: the decoded messages are what was written.
    store = get_typestore(Stores.ROS2_JAZZY)
    from rosbags.typesys import get_types_from_msg

    for name in ('ClassHypothesis', 'Skeleton', 'Recognition'):
        store.register(get_types_from_msg((interface_msg_dir() / f'{name}.msg').read_text(),
                                          f'movement_interfaces/msg/{name}'))
    with Reader(tmp_path / 'bag') as r:
        msgs = [(t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in r.messages()]
        assert r.connections[0].msgtype == SKELETON_TYPE
    assert len(msgs) == len(frames)
    for (t, msg), f in zip(msgs, frames, strict=True):
        assert t == f.stamp_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert msg.layout == layout.name and tuple(msg.joint_names) == layout.joints and msg.body_id == 1
        assert np.array_equal([(p.x, p.y, p.z) for p in msg.positions], f.positions)
        assert np.array_equal(msg.confidence, f.confidence) and msg.header.frame_id == layout.frame_id
    # ... and through the project's reader.
    back = read_frames(tmp_path / 'bag')
    assert [b.index for b in back] == list(range(len(frames)))
    assert all(np.array_equal(a.positions, b.positions) for a, b in zip(frames, back, strict=True))
    info = bag_info(tmp_path / 'bag')
    assert info.storage == storage and info.custom_data == {'k': 'v'} and info.topics[0].count == len(frames)
    assert info.topics[0].rate_hz == pytest.approx(30.0, rel=1e-6)


_marker_array = driver_marker_array


def write_marker_bag(path, messages, topic='/body_tracking_data'):
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(topic, MARKER_ARRAY_TYPE, typestore=store)
        for stamp_ns, bodies in messages:
            w.write(c, stamp_ns, bytes(store.serialize_cdr(_marker_array(store, bodies, stamp_ns, deleteall=True),
                                                           MARKER_ARRAY_TYPE)))


def test_azure_kinect_marker_array_bag_is_read_directly(tmp_path):
    rng = np.random.default_rng(1)
    body = rng.normal(0, 0.2, (32, 3)) + np.array([0, 0, 2.0])
    # The person's right hand, raised and to the person's right: in the driver's depth-camera frame that is
    # to the camera's left (x < 0) and up (y < 0).
    body[AZURE_KINECT.index('HAND_RIGHT')] = (-0.35, -0.25, 1.7)
    messages = [(T0 + k * 33_333_333, [(1, body + 0.001 * k), (2, body + 0.5)]) for k in range(5)]
    write_marker_bag(tmp_path / 'azure', messages)
    with SkeletonBagReader(tmp_path / 'azure') as reader:
        assert reader.topics == ['/body_tracking_data']
        frames = list(reader)
    assert [(f.index, f.body_id) for f in frames] == [(k, b) for k in range(5) for b in (1, 2)]
    f = frames[2]
    assert f.layout is AZURE_KINECT and f.frame_id == 'depth_camera_link' and f.msgtype == MARKER_ARRAY_TYPE
    assert f.stamp_ns == T0 + 33_333_333 and np.all(f.confidence == TRACKED)
    assert np.allclose(f.positions, body + 0.001)
    hand, conf = f.right_hand()
    assert np.allclose(hand, (0.35, 0.25, 1.7), atol=0.002) and conf == TRACKED  # person's right, up
    assert f.raw is not None and f.connection.topic == '/body_tracking_data'
    with SkeletonBagReader(tmp_path / 'azure', body_ids=[2]) as reader:
        assert {g.body_id for g in reader} == {2}
    with SkeletonBagReader(tmp_path / 'azure') as reader:
        window = list(reader.frames(start_ns=T0 + 2 * 33_333_333, stop_ns=T0 + 4 * 33_333_333))
    assert [g.stamp_ns for g in window[::2]] == [T0 + 2 * 33_333_333, T0 + 3 * 33_333_333]


def test_azure_marker_errors_name_the_message(tmp_path):
    body = np.zeros((32, 3)) + np.array([0, 0, 2.0])
    write_marker_bag(tmp_path / 'partial', [(T0, [(1, body)]), (T0 + 10**7, [(1, body[:31])])])
    with pytest.raises(BagError, match=r'partial: message 1 on /body_tracking_data: body 1 has 31 joint markers; '
                                       r'no layout has 31'):
        read_frames(tmp_path / 'partial')


def test_skeleton_topic_selection(tmp_path):
    with SkeletonBagWriter(tmp_path / 'b', topic='/kinect/skeleton') as w:
        for f in _frames():
            w.write(f)
    with pytest.raises(BagError, match=r"b: no topic '/other'; topics: /kinect/skeleton \[movement_interfaces"):
        SkeletonBagReader(tmp_path / 'b', topics=['/other'])
    assert len(read_frames(tmp_path / 'b', topics=['/kinect/skeleton'])) == 20


def test_failed_write_leaves_nothing(tmp_path):
    out = tmp_path / 'bag'
    with pytest.raises(RuntimeError), SkeletonBagWriter(out) as w:
        w.write(_frames()[0])
        raise RuntimeError('boom')
    assert list(tmp_path.iterdir()) == []
    with SkeletonBagWriter(out) as w:
        w.write(_frames()[0])
    with pytest.raises(BagError, match=r'bag: exists already \(use --force'):
        SkeletonBagWriter(out)
    with SkeletonBagWriter(out, overwrite=True) as w:  # replacing keeps the old bag until the new one is done
        for f in _frames():
            w.write(f)
    assert len(read_frames(out)) == 20 and sorted(p.name for p in tmp_path.iterdir()) == ['bag']


def test_bag_with_a_foreign_skeleton_definition_uses_the_bags_own(tmp_path):
    """A bag written with an older Skeleton definition (no layout field) still decodes, by its own msgdef."""
    from rosbags.typesys import get_types_from_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    old = ('std_msgs/Header header\nuint32 body_id\nstring[] joint_names\ngeometry_msgs/Point[] positions\n'
           'uint8[] confidence\n')
    store.register(get_types_from_msg(old, SKELETON_TYPE))
    T = store.types
    with Writer(tmp_path / 'old', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/skeleton', SKELETON_TYPE, typestore=store)
        msg = T[SKELETON_TYPE](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=5, nanosec=0), frame_id='k'),
            body_id=3, joint_names=list(KINECT_V2.joints),
            positions=[T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=2.0)] * 25, confidence=np.full(25, 2, np.uint8))
        w.write(c, 5 * 10**9, bytes(store.serialize_cdr(msg, SKELETON_TYPE)))
    assert store.hash_rihs01(SKELETON_TYPE) != typestore().hash_rihs01(SKELETON_TYPE)
    (frame,) = read_frames(tmp_path / 'old')
    assert frame.layout is KINECT_V2 and frame.body_id == 3 and frame.stamp_ns == 5 * 10**9


@pytest.mark.parametrize('msgtype', [MARKER_ARRAY_TYPE, SKELETON_TYPE])
def test_fields_are_located_with_the_bags_own_definition_when_it_is_the_same_type(msgtype):
    """The lean reader locates fields with a store of the bag's own definition when that hashes to the bag's type
    hash (not the typestore of every ROS 2 message, 0.16 s to load), and falls back to the shared store when it
    does not: a definition that is not what the hash says is not trusted."""
    from types import SimpleNamespace

    from movement_common.bags.typestore import layout_store_for

    ours = typestore()
    text, _ = ours.generate_msgdef(msgtype)
    digest = ours.hash_rihs01(msgtype)
    own = layout_store_for(SimpleNamespace(msgtype=msgtype, digest=digest, msgdef=SimpleNamespace(data=text)))
    assert own is not ours and own.hash_rihs01(msgtype) == digest
    assert own.fielddefs[msgtype] == ours.fielddefs[msgtype]
    older = 'std_msgs/Header header\nuint32 body_id\n'  # a definition that does not hash to the digest
    assert layout_store_for(SimpleNamespace(msgtype=msgtype, digest=digest, msgdef=SimpleNamespace(data=older))) is ours
    assert layout_store_for(SimpleNamespace(msgtype=msgtype, digest='', msgdef=None)) is ours


def test_markers_of_a_broken_body_are_reported_and_the_others_read():
    from types import SimpleNamespace

    from movement_common.bags import frames_from_markers

    def marker(mid):
        stamp = SimpleNamespace(sec=1, nanosec=0)
        return SimpleNamespace(id=mid, action=0, header=SimpleNamespace(stamp=stamp, frame_id='depth_camera_link'),
                               pose=SimpleNamespace(position=SimpleNamespace(x=0.1, y=0.2, z=2.0)))

    msg = SimpleNamespace(markers=[marker(100 + j) for j in range(31)] + [marker(200 + j) for j in range(32)])
    frames, problems = frames_from_markers(msg)
    assert [f.body_id for f in frames] == [2] and frames[0].layout is AZURE_KINECT
    assert [k for k, _ in problems] == ['missing joints'] and 'body 1' in problems[0][1]
