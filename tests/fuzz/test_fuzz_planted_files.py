"""Fuzzed files planted in a recordings tree (issue 20): escaped-quote bodies, FIFOs, devices and links at every
name the project opens or creates, decompression bombs and forged chunk fields, forged sidecars, far stamps.

Property, every case under :func:`conftest.case_limits` (a time limit, peak RSS at most 1 GiB): a clear error of
the project's own types or a correct result; never another exception, never a hang, never a message lost
without a word, never a byte written outside the tree or through a link.
"""

import dataclasses
import functools
import json
import os
import shutil
import struct
import tempfile
import warnings
from pathlib import Path
from unittest import mock

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from movement_common.bags import (
    MAX_SPAN_S,
    BagError,
    SkeletonBagWriter,
    SpanWarning,
    bag_info,
    bound_span,
    read_body_streams,
    read_frames,
    read_metadata,
)
from movement_common.bags.mcap_chunks import ChunkError, bounded_decompress
from movement_common.inputs import json_depth
from movement_common.outputs import OutputError
from movement_common.tags import TagError, read_tags
from movement_common.trajectory import Sample
from movement_synthesis.synth import synthesize
from movrec.tagging import autotagger as autotag

from .conftest import case_limits, ci_cases

WORK = Path(tempfile.mkdtemp(prefix='movrec-fuzz-planted.'))
MCAP = 'bag.mcap'


@functools.cache
def tiny_bag() -> Path:
    """A 60-frame one-body bag (two short movements), its tags, and an autotag result of it."""
    s = np.linspace(0, 1, 30)
    samples = [Sample('a', 2 * s, np.column_stack([s, s ** 2]), source='a'),
               Sample('b', 2 * s, np.column_stack([s, 1 - s]), source='b')]
    rec = synthesize(samples, seed=0)
    path = WORK / 'tiny' / 'bag'
    with SkeletonBagWriter(path) as w:
        for f in rec.frames[:60]:
            w.write(f)
    autotag.process_bag(path, autotag.Settings())
    return path


@functools.cache
def tiny_frames() -> int:
    return sum(s.n_frames for s in read_body_streams(tiny_bag()))


def _no_plot(summary: dict, out: Path) -> None:
    """The report's plot left out (matplotlib's 0.3 s a case): what is fuzzed is the data, not the drawing."""


def fresh_copy() -> tuple[Path, Path, Path]:
    """A copy of the tiny bag in a new tree; the tree, the bag and a file outside the tree."""
    root = Path(tempfile.mkdtemp(dir=WORK))
    tree = root / 'tree'
    bag = tree / 'bag'
    shutil.copytree(tiny_bag(), bag)
    outside = root / 'outside.txt'
    outside.write_text('precious\n')
    return tree, bag, outside


# --- FIFOs, devices and links at every name -------------------------------------------------------------

BAG_NAMES = ['metadata.yaml', MCAP, 'tags.xml', 'tags.csv', 'autotag.json', '.tags.xml.lock', 'tags.bak.xml',
             'tags.bak.csv']
OUT_NAMES = ['autotag_index.csv', 'autotag_index.json', 'autotag_report.md', 'autotag_report.png']
KINDS = ['fifo', 'dev-zero', 'dev-null', 'dangling', 'outside-file', 'directory', 'sparse']


def plant(path: Path, kind: str, outside: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif os.path.lexists(path):
        path.unlink()
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == 'fifo':
        os.mkfifo(path)
    elif kind == 'dev-zero':
        path.symlink_to('/dev/zero')
    elif kind == 'dev-null':
        path.symlink_to('/dev/null')
    elif kind == 'dangling':
        path.symlink_to(outside.with_name('created-through-a-link'))
    elif kind == 'outside-file':
        path.symlink_to(outside)
    elif kind == 'directory':
        path.mkdir()
    else:
        with open(path, 'wb') as fh:  # 8 GB of nothing
            fh.truncate(8 << 30)


@ci_cases(8)
@given(st.sampled_from(BAG_NAMES + OUT_NAMES), st.sampled_from(KINDS), st.sampled_from(['autotag', 'editor', 'info']))
def test_special_files_at_every_name(name, kind, operation):
    tree, bag, outside = fresh_copy()
    out = tree.parent / 'out'
    plant((out if name in OUT_NAMES else bag) / name, kind, outside)
    with case_limits(), warnings.catch_warnings():
        warnings.simplefilter('ignore')
        if operation == 'autotag':
            res = autotag.process_bag(bag, autotag.Settings(), force=True)
            assert res.status in ('done', 'failed')
            plot = autotag._write_plot if name == 'autotag_report.png' else _no_plot  # the plot costs 0.3 s
            with mock.patch.object(autotag, '_write_plot', plot):
                try:
                    autotag.write_index([res], out, [str(tree)], 1.0, 1)
                except OutputError as exc:
                    assert str(out) in str(exc)
        elif operation == 'editor':
            from movrec.tagging.editor.session import EditorError, EditorSession

            session = EditorSession(bag)
            try:
                if session.error is None:
                    session.wait_detection(20)
                    try:
                        session.save()
                    except EditorError as exc:
                        assert exc.status in (409, 500) and str(exc)
            finally:
                session.close()
        else:
            try:
                bag_info(bag)
                read_body_streams(bag)
                read_tags(bag / 'tags.xml')
            except (BagError, TagError) as exc:
                assert str(exc)
    assert outside.read_text() == 'precious\n'
    assert not outside.with_name('created-through-a-link').exists()
    shutil.rmtree(tree.parent, ignore_errors=True)


# --- escaped-quote bodies ------------------------------------------------------------------------------------

UNITS = st.sampled_from(['\\"', '"', '\\\\', '\\', '[', ']', '{', '}', "'", "''", ' ', ',', ':', 'a', '\n', '#'])
BODIES = st.one_of(st.lists(UNITS, max_size=200).map(''.join),
                   st.tuples(UNITS, UNITS, st.integers(0, 60_000)).map(lambda t: t[0] + t[1] * t[2]))


def _reference_depth(value: object) -> int:
    if isinstance(value, dict):
        return 1 + max(map(_reference_depth, value.values()), default=0)
    if isinstance(value, list):
        return 1 + max(map(_reference_depth, value), default=0)
    return 0


@ci_cases(30)
@given(BODIES, st.sampled_from(['yaml value', 'yaml key', 'json body']))
def test_escaped_quote_bodies(body, where):
    from movrec.tagging.editor.server import parse_json_body
    from movrec.tagging.editor.session import EditorError

    with case_limits():
        if where == 'json body':
            if not body.strip():
                return
            depth = json_depth(body)
            try:
                value = parse_json_body(body.encode())
            except EditorError as exc:
                assert exc.status == 400
            else:
                assert _reference_depth(value) == depth
            return
        _tree, bag, _outside = fresh_copy()
        text = (bag / 'metadata.yaml').read_text()
        extra = f'  x: "{body}"\n' if where == 'yaml value' else f'  {body}: 1\n'
        (bag / 'metadata.yaml').write_text(text + extra)
        try:
            read_metadata(bag)
        except BagError as exc:
            assert str(bag) in str(exc)
        shutil.rmtree(bag.parents[1], ignore_errors=True)


# --- decompression bombs and forged chunk fields --------------------------------------------------------------

def _compress(codec: str, payload: bytes) -> bytes:
    if codec == 'zstd':
        from rosbags.rosbag2.storage_mcap import zstd

        return zstd.compress(payload, level=1)
    if codec == 'lz4':
        from lz4.frame import compress

        return compress(payload)
    return payload


@ci_cases(10)
@given(st.sampled_from(['zstd', 'lz4', '']), st.integers(0, 64 << 20), st.booleans(),
       st.sampled_from(['true', 'one less', 'one more', 'small', 'huge']), st.booleans())
def test_decompression_bombs(codec, n, zeros, declared, cut):
    payload = bytes(n) if zeros else np.random.default_rng(n).bytes(min(n, 1 << 16))
    data = _compress(codec, payload)
    if cut and data:
        data = data[:len(data) // 2]
    size = {'true': len(payload), 'one less': len(payload) - 1, 'one more': len(payload) + 1, 'small': 100,
            'huge': 1 << 40}[declared]
    with case_limits():
        try:
            raw = bounded_decompress(data, codec, size)
        except ChunkError as exc:
            assert str(exc)
        else:
            assert len(raw) <= max(size, 0)
            if not cut and size >= len(payload):
                assert raw == payload
        del data, payload


def _chunk_fields() -> list[tuple[str, int]]:
    """(field, byte offset in the file) of the first chunk's record and its index entry in the tiny bag."""
    from rosbags.rosbag2.storage_mcap import McapReader

    mcap = tiny_bag() / MCAP
    reader = McapReader(mcap)
    reader.open()
    chunk = reader.chunks[0]
    reader.close()
    data = mcap.read_bytes()
    at = data.find(struct.pack('<QQQ', chunk.message_start_time, chunk.message_end_time, chunk.chunk_start_offset))
    c, codec = chunk.chunk_start_offset, len(chunk.compression)
    after_map = at + 32 + 4 + struct.unpack_from('<I', data, at + 32)[0]  # message index offsets: a sized map
    index_sizes = after_map + 8 + 4 + codec
    return [('record start', c + 9), ('record end', c + 17), ('record uncompressed', c + 25), ('record crc', c + 33),
            ('record compressed size', c + 41 + codec), ('index start', at), ('index end', at + 8),
            ('index offset', at + 16), ('index length', at + 24), ('index compressed', index_sizes),
            ('index uncompressed', index_sizes + 8), ('record data', c + 49 + codec)]


@ci_cases(12)
@given(st.integers(0, 11), st.one_of(st.integers(0, 2 ** 64 - 1), st.integers(-3, 3)), st.booleans())
def test_forged_chunk_fields(field, value, relative):
    _tree, bag, _outside = fresh_copy()
    name, offset = _chunk_fields()[field]
    mcap = bag / MCAP
    data = bytearray(mcap.read_bytes())
    old = struct.unpack_from('<Q', data, offset)[0]
    struct.pack_into('<Q', data, offset, (old + value) % 2 ** 64 if relative else value % 2 ** 64)
    mcap.write_bytes(bytes(data))
    with case_limits(), warnings.catch_warnings():
        warnings.simplefilter('ignore', SpanWarning)
        try:
            bag_info(bag)
        except BagError as exc:
            assert str(bag) in str(exc)
        try:
            streams = read_body_streams(bag)
        except BagError as exc:
            assert str(bag) in str(exc)
        else:  # read: then every message, none dropped without a word (the data themselves may be forged)
            if name not in ('record data', 'record crc'):
                assert sum(s.n_frames for s in streams) == tiny_frames(), name
    shutil.rmtree(bag.parents[1], ignore_errors=True)


# --- forged sidecars ----------------------------------------------------------------------------------------------

JSON = st.recursive(st.none() | st.booleans() | st.integers(-2 ** 65, 2 ** 65) | st.floats() | st.text(max_size=6),
                    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                    max_leaves=6)


def _paths(value: object, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _paths(v, (*prefix, i))
    return out


@ci_cases(6)
@given(st.data(), st.sampled_from(['replace', 'delete', 'raw text']), JSON, st.binary(max_size=64))
def test_forged_sidecars(data, how, value, raw):
    _tree, bag, _outside = fresh_copy()
    side = json.loads((bag / autotag.SIDECAR).read_text())
    if how == 'raw text':
        text = raw.decode('latin-1')
    else:
        path = data.draw(st.sampled_from(_paths(side)[1:]))
        parent = functools.reduce(lambda v, k: v[k], path[:-1], side)
        if how == 'delete':
            del parent[path[-1]]
        else:
            parent[path[-1]] = value
        text = json.dumps(side)
    (bag / autotag.SIDECAR).write_text(text, encoding='utf-8', errors='surrogatepass')  # newer: "fresh"
    with case_limits():
        got = autotag.read_sidecar(bag)
        assert got is None or autotag.sidecar_problem(got) is None
        res = autotag.process_bag(bag, autotag.Settings())
        assert res.status in ('done', 'skipped'), res.error
        with mock.patch.object(autotag, '_write_plot', _no_plot):
            autotag.write_index([res], bag.parents[1] / 'out', [str(bag.parent)], 1.0, 1)
        (bag / autotag.SIDECAR).write_text(text, encoding='utf-8', errors='surrogatepass')
        from motion_detector.detection import DetectorConfig

        moves = autotag.stored_movements(bag, dataclasses.asdict(DetectorConfig()))  # what the tag editor opens
        assert moves is None or all(m['start'] <= m['end'] for m in moves)
    shutil.rmtree(bag.parents[1], ignore_errors=True)


# --- far stamps -------------------------------------------------------------------------------------------------

LAST_STAMP = 2 ** 31 * 10 ** 9 - 1  # a ROS time's seconds are an int32


@ci_cases(5)
@given(st.lists(st.integers(-LAST_STAMP, LAST_STAMP), max_size=6), st.lists(st.integers(0, 59), max_size=6),
       st.integers(0, LAST_STAMP // 2))
def test_far_stamps(offsets, where, base):
    frames = read_frames(tiny_bag())
    stamps = [base + (f.stamp_ns - frames[0].stamp_ns) for f in frames]
    for k, off in zip(where, offsets):
        stamps[k] = min(max(stamps[k] + off, 0), LAST_STAMP)
    keep, warning = bound_span(np.array(stamps, dtype=np.int64), 'bag')
    kept = np.array(stamps)[keep]
    assert kept.size and int(kept.max()) - int(kept.min()) <= MAX_SPAN_S * 1e9
    assert bool(warning) == (not keep.all())
    assert keep.sum() >= len(stamps) - len(where)  # only planted stamps are dropped
    root = Path(tempfile.mkdtemp(dir=WORK))
    bag = root / 'tree' / 'bag'
    with SkeletonBagWriter(bag) as w:
        for f, t in zip(frames, stamps):
            w.write(dataclasses.replace(f, stamp_ns=t), log_time_ns=f.stamp_ns)
    with case_limits(), warnings.catch_warnings():
        warnings.simplefilter('ignore', SpanWarning)
        res = autotag.process_bag(bag, autotag.Settings())
        assert res.status in ('done', 'failed') and res.hours <= MAX_SPAN_S / 3600.0
        assert bool(res.warnings) == (not keep.all()) or res.status == 'failed'
        from movrec.tagging.editor.recording import load_recording

        try:
            rec = load_recording(bag)
        except BagError:
            pass
        else:
            assert (rec.end_ns - rec.start_ns) <= MAX_SPAN_S * 1e9
    shutil.rmtree(root, ignore_errors=True)


def teardown_module() -> None:
    shutil.rmtree(WORK, ignore_errors=True)
