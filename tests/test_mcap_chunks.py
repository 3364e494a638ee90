"""The chunk-at-a-time lean reader gives exactly what rosbags' full deserialisation gives, or a BagError.

Azure Kinect MarkerArray bags whose field layout varies from message to message (strings of other lengths,
bodies coming and going, markers in any order), several topics in one chunk, chunks out of time order,
compressed and uncompressed mcap and sqlite3; and corrupt chunks, which must never give a wrong position.
"""

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

import movement_common.bags as bags
import movement_common.bags.mcap_chunks as mcap_chunks
import movement_common.bags.reader as bag_reader
from movement_common.bags import (
    MARKER_ARRAY_TYPE,
    SkeletonBagReader,
    marker_array_message,
    read_body_streams,
    typestore,
)
from movement_common.layouts import AZURE_KINECT
from movement_synthesis.synth import SynthConfig, synthesize

BAGS = Path(__file__).resolve().parents[1] / 'bags'
JOINTS = (AZURE_KINECT.right_hand, AZURE_KINECT.left_shoulder, AZURE_KINECT.spine_base)


def _instants(n_seconds: float = 40.0):
    """Two bodies, each seen for part of the time, as lists of frames per instant."""
    from movement_common.datasets import load_lasa

    samples = load_lasa(demos=[1], shapes=['GShape', 'Angle', 'Sine'])
    cfg = SynthConfig(pause_s=(1.0, 2.0), drop_p=0.02)
    a = synthesize(samples[:2], AZURE_KINECT, seed=1, config=cfg, body_id=3)
    b = synthesize(samples[2:], AZURE_KINECT, seed=2, config=cfg, body_id=7)
    by_stamp: dict[int, list] = {}
    for f in a.frames + b.frames:
        by_stamp.setdefault(f.stamp_ns, []).append(f)
    first = min(by_stamp)
    return [by_stamp[k] for k in sorted(by_stamp) if k - first < n_seconds * 1e9]


def _vary(msg, k: int):
    """Message ``k`` with strings of other lengths and its markers in another order every few messages."""
    markers = list(msg.markers)
    if k % 5 == 1:
        for m in markers:
            m.ns = 'body' * (k % 3 + 1)
    if k % 7 == 2:
        for m in markers:
            m.header.frame_id = 'depth_camera_link' + '_x' * (k % 4)
    if k % 11 == 3:
        markers = markers[::-1]
    if k % 13 == 4:
        markers = [m for m in markers if m.action != 3]  # no DELETEALL
    msg.markers = markers
    return msg


def _write(path: Path, topics: dict[str, list], storage: str = 'mcap', compression: str = 'zstd',
           log_times: dict[str, list[int]] | None = None) -> None:
    """A bag with these MarkerArray messages per topic, interleaved by log time."""
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

    store = typestore()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3)
    if storage == 'mcap' and compression:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat[compression.upper()])
    writer.open()
    items = []
    for topic, msgs in topics.items():
        conn = writer.add_connection(topic, MARKER_ARRAY_TYPE, typestore=store)
        times = (log_times or {}).get(topic) or [int(m.markers[-1].header.stamp.sec) * 1_000_000_000
                                                  + int(m.markers[-1].header.stamp.nanosec) for m in msgs]
        items += [(t, i, conn, m) for i, (t, m) in enumerate(zip(times, msgs, strict=True))]
    if log_times is None:
        items.sort(key=lambda x: (x[0], x[1]))
    for t, _i, conn, m in items:
        writer.write(conn, t, bytes(store.serialize_cdr(m, MARKER_ARRAY_TYPE)))
    writer.close()


def _full(path: Path) -> dict[tuple[str, int], list]:
    out: dict[tuple[str, int], list] = {}
    with SkeletonBagReader(path, check=False) as r:
        for f in r.frames():
            out.setdefault((f.topic, f.body_id), []).append(f)
    return out


def _assert_same(path: Path, monkeypatch) -> list:
    """The lean reader's streams equal the full deserialisation's, without falling back to it."""
    full = _full(path)
    with monkeypatch.context() as m:
        m.setattr(bag_reader, '_streams_from_reader', lambda *a: pytest.fail('fell back to full deserialisation'))
        streams = read_body_streams(path, joints=JOINTS)
    assert sorted((s.topic, s.body_id) for s in streams) == sorted(full)
    for s in streams:
        frames = full[(s.topic, s.body_id)]
        cols = [AZURE_KINECT.index(j) for j in JOINTS]
        assert s.joints == JOINTS
        assert np.array_equal(s.t_ns, [f.stamp_ns for f in frames])
        assert np.array_equal(s.positions, np.stack([f.positions[cols] for f in frames]))
    return streams


def _messages(instants, vary: bool = True) -> list:
    return [_vary(marker_array_message(fr), k) if vary else marker_array_message(fr) for k, fr in enumerate(instants)]


@pytest.mark.parametrize(('storage', 'compression'), [('mcap', 'zstd'), ('mcap', ''),
                                                      ('sqlite3', '')])
@pytest.mark.slow
def test_layouts_varying_from_message_to_message(tmp_path, monkeypatch, storage, compression):
    _write(tmp_path / 'bag', {'/body_tracking_data': _messages(_instants())}, storage, compression)
    streams = _assert_same(tmp_path / 'bag', monkeypatch)
    assert sorted(s.body_id for s in streams) == [3, 7] and all(s.n_frames > 300 for s in streams)


def test_the_chunk_reader_is_used_for_mcap(tmp_path, monkeypatch):
    """Chunked mcap goes through mcap_chunks, not through rosbags' per-message iteration."""
    _write(tmp_path / 'bag', {'/body_tracking_data': _messages(_instants(10.0), vary=False)})
    calls = []
    original = mcap_chunks.chunk_messages
    monkeypatch.setattr(mcap_chunks, 'chunk_messages', lambda *a: calls.append(1) or original(*a))
    _assert_same(tmp_path / 'bag', monkeypatch)
    assert calls


@pytest.mark.slow
def test_several_cameras_interleaved_in_one_chunk(tmp_path, monkeypatch):
    instants = _instants(20.0)
    _write(tmp_path / 'bag', {'/kitchen/body_tracking_data': _messages(instants),
                              '/hall/body_tracking_data': _messages(instants[::2], vary=False)})
    streams = _assert_same(tmp_path / 'bag', monkeypatch)
    assert {s.topic for s in streams} == {'/kitchen/body_tracking_data', '/hall/body_tracking_data'}


@pytest.mark.slow
def test_messages_written_out_of_log_time_order(tmp_path, monkeypatch):
    """Chunks overlapping in time: the order is rosbags' merge of the chunks, not the order in the file."""
    msgs = _messages(_instants(30.0))
    rng = np.random.default_rng(4)
    base = 1_372_636_800_000_000_000
    times = (base + np.arange(len(msgs)) * 33_000_000 + rng.integers(-2_000_000_000, 2_000_000_000, len(msgs)))
    _write(tmp_path / 'bag', {'/body_tracking_data': msgs}, log_times={'/body_tracking_data': times.tolist()})
    _assert_same(tmp_path / 'bag', monkeypatch)


def _chunks(path: Path) -> list:
    reader = bag_reader._open_reader(path)
    try:
        return list(reader.storages[0].chunks)
    finally:
        reader.close()


def _with_crc(path: Path) -> Path:
    """Write each chunk's CRC-32 into the bag (rosbags' writer leaves it 0, ``ros2 bag record`` fills it in)."""
    data = next(path.glob('*.mcap'))
    raw = bytearray(data.read_bytes())
    for c in _chunks(path):
        body = raw[c.chunk_start_offset + 9 + 40 + len(c.compression):][:c.compressed_size]
        plain = mcap_chunks._decompress(bytes(body), c.compression, c.uncompressed_size, 0, 'test')
        struct.pack_into('<I', raw, c.chunk_start_offset + 9 + 24, zlib.crc32(plain))
    data.write_bytes(bytes(raw))
    return data


@pytest.mark.slow
def test_chunk_crcs_are_checked_and_a_corrupt_position_is_an_error(tmp_path, monkeypatch):
    _write(tmp_path / 'bag', {'/body_tracking_data': _messages(_instants(10.0), vary=False)}, compression='')
    data = _with_crc(tmp_path / 'bag')
    _assert_same(tmp_path / 'bag', monkeypatch)  # the right CRCs pass
    # One byte of a position in the middle of the first chunk: the CRC says so, no wrong position comes out.
    c = _chunks(tmp_path / 'bag')[0]
    raw = bytearray(data.read_bytes())
    raw[c.chunk_start_offset + 9 + 40 + c.compressed_size // 2] ^= 0x40
    data.write_bytes(bytes(raw))
    with pytest.raises(bags.BagError, match=r'bag.*CRC mismatch'):
        read_body_streams(tmp_path / 'bag', joints=JOINTS)


@pytest.mark.parametrize('damage', ['zstd bytes', 'chunk length'])
def test_a_damaged_zstd_chunk_is_a_bag_error(tmp_path, damage):
    _write(tmp_path / 'bag', {'/body_tracking_data': _messages(_instants(10.0), vary=False)})
    data = next((tmp_path / 'bag').glob('*.mcap'))
    c = _chunks(tmp_path / 'bag')[1]
    raw = bytearray(data.read_bytes())
    if damage == 'zstd bytes':
        start = c.chunk_start_offset + 9 + 40 + len(c.compression)
        raw[start:start + c.compressed_size] = bytes(c.compressed_size)  # zeros: not a zstd frame
    else:  # the chunk record says it is shorter than its data: truncated
        struct.pack_into('<Q', raw, c.chunk_start_offset + 9 + 40 + len(c.compression) - 8, c.compressed_size + 10**6)
    data.write_bytes(bytes(raw))
    with pytest.raises(bags.BagError, match='bag'):
        read_body_streams(tmp_path / 'bag', joints=JOINTS)


def test_bundled_skeleton_bags_through_the_chunk_reader():
    """The bundled Skeleton bags (mcap): the same frames as the full reader."""
    for bag in ('lasa_short', 'house_two_cameras/cam_front', 'house_two_cameras/cam_side'):
        full: dict = {}
        with SkeletonBagReader(BAGS / bag, check=False) as r:
            for f in r.frames():
                full.setdefault((f.topic, f.body_id), []).append(f)
        streams = read_body_streams(BAGS / bag)
        assert sorted((s.topic, s.body_id) for s in streams) == sorted(full)
        for s in streams:
            frames = full[(s.topic, s.body_id)]
            assert np.array_equal(s.t_ns, [f.stamp_ns for f in frames])
            assert np.array_equal(s.positions, np.stack([f.positions for f in frames]))
            assert np.array_equal(s.confidence, np.stack([f.confidence for f in frames]))
