"""Reading skeleton frames and body streams out of a bag, and its summary (``movrec bag info``)."""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..inputs import MAX_SPAN_S, NotARegularFile, check_regular
from ..layouts import LAYOUTS, Layout, get_layout, layout_for_joint_count
from . import mcap_chunks
from .cdr import _LAYOUT_CACHE, _CdrLayout, _groups, _Offsets, _Rows
from .frames import TRACKED, SkeletonFrame, _stamp_ns, format_ns
from .markers import _MARKER_DELETE, _MARKER_DELETEALL
from .mcap_chunks import ChunkError, check_chunk_index, install_bounded_decompressors
from .metadata import AZURE_TOPIC_NAME, STORAGES, BagError, StorageError, read_metadata
from .typestore import MARKER_ARRAY_TYPE, SKELETON_TYPE, _store_for, layout_store_for

#: Messages decoded together from rosbags' reader (sqlite3 bags; bounds the memory of a long bag's bytes).
LEAN_CHUNK = 2048


# --- bag summary ----------------------------------------------------------------------------------------

@dataclass
class TopicInfo:
    name: str
    msgtype: str
    count: int
    serialization_format: str = 'cdr'
    first_ns: int = 0
    last_ns: int = 0
    #: Median interval between consecutive messages, seconds (0 with fewer than two messages).
    median_interval_s: float = 0.0

    @property
    def rate_hz(self) -> float:
        """Mean rate over the topic's own time span: (count - 1) / span."""
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass
class BagInfo:
    path: Path
    storage: str
    version: int
    files: list[tuple[str, int]]
    start_ns: int
    end_ns: int
    message_count: int
    topics: list[TopicInfo]
    ros_distro: str = ''
    compression: str = ''
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    @property
    def size_bytes(self) -> int:
        return sum(size for _, size in self.files)


def _open_reader(path: Path) -> Any:
    """An open rosbags Reader, or :class:`BagError` saying what is wrong with the bag."""
    return _open_reader_and_metadata(path)[0]


def _open_reader_and_metadata(path: Path) -> tuple[Any, dict]:
    """An open rosbags Reader and the bag's checked metadata, or :class:`BagError` saying what is wrong."""
    from rosbags.rosbag2.reader import DirectoryReader

    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not path.is_dir():
        raise BagError(f'{path}: not a bag directory (expected a directory with metadata.yaml)')

    info = read_metadata(path)  # bounded and alias-free before rosbags parses it again
    sizes = {}
    for rel in info.get('relative_file_paths') or []:
        # rosbags opens these itself: a FIFO would block its open() for ever, a /dev/zero link never end.
        storage_file = path / Path(str(rel)).name
        try:
            sizes[storage_file.name] = check_regular(storage_file)
        except NotARegularFile:
            raise BagError(f'{storage_file}: not a regular file') from None
        except FileNotFoundError:
            continue  # rosbags names the missing file
        except OSError as exc:
            raise BagError(f'{storage_file}: cannot read: {exc.strerror or exc}') from None
    install_bounded_decompressors()
    try:
        reader = DirectoryReader(path)
        reader.open()
    except ChunkError as exc:
        raise StorageError(f'{path}: {exc} (truncated or corrupt storage file?)') from None
    except Exception as exc:
        text = _explain(exc)
        if any(word in text for word in ('metadata', 'Storage plugin', 'YAML', 'missing', 'version', 'Compression')):
            raise BagError(f'{path}: cannot open bag: {text}') from None
        files = ', '.join(str(f) for f in _storage_files(path)) or str(path)
        raise BagError(f'{files}: cannot read the storage file, truncated or corrupt? ({text})') from None
    try:
        for storage in getattr(reader, 'storages', []):
            name = getattr(getattr(storage, 'path', None), 'name', '')
            if name in sizes:
                check_chunk_index(storage, sizes[name])
    except ChunkError as exc:
        _close(reader)
        raise StorageError(f'{path}: {exc}') from None
    return reader, info


def _storage_files(path: Path) -> list[Path]:
    try:
        return [path / Path(str(p)).name for p in read_metadata(path)['relative_file_paths']]
    except (BagError, KeyError, TypeError):
        return []


def _explain(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    if 'Storage plugin' in text and 'not supported' in text:
        text = text.replace('; please report issue.', '') + f' (supported: {", ".join(STORAGES)})'
    return text


def bag_info(path: str | os.PathLike, scan: bool = True) -> BagInfo:
    """What ``ros2 bag info`` prints, plus per-topic rates (``scan`` reads every timestamp for them)."""
    path = Path(path)
    reader, info = _open_reader_and_metadata(path)
    try:
        meta = reader.metadata
        storage = ''
        try:
            storage = str(info.get('storage_identifier', ''))
            version = int(info.get('version', 0))
            rel = [Path(str(p)).name for p in info.get('relative_file_paths', [])]
            files = [(name, (path / name).stat().st_size) for name in rel]
        except (KeyError, TypeError, ValueError, AttributeError, OSError) as exc:
            raise BagError(f'{path / "metadata.yaml"}: cannot read: {exc}') from None
        topics = {c.id: TopicInfo(c.topic, c.msgtype, c.msgcount, c.ext.serialization_format)
                  for c in reader.connections}
        if scan:
            stamps: dict[int, list[int]] = {cid: [] for cid in topics}
            try:
                for conn, t_ns, _raw in reader.messages(reader.connections):
                    stamps[conn.id].append(t_ns)
            except Exception as exc:
                raise BagError(f'{path}: cannot read messages: {_explain(exc)}') from None
            for cid, ts in stamps.items():
                topic = topics[cid]
                topic.count = len(ts)
                if ts:
                    arr = np.asarray(ts, dtype=np.int64)
                    topic.first_ns, topic.last_ns = int(arr.min()), int(arr.max())
                    if len(arr) > 1:
                        topic.median_interval_s = float(np.median(np.diff(np.sort(arr)))) * 1e-9
        chunk_codecs = {c.compression for st in reader.storages for c in getattr(st, 'chunks', [])}
        compression = meta.compression_mode or ''
        if compression:
            compression = f'{compression} ({meta.compression_format})'
        elif chunk_codecs - {''}:
            compression = f'mcap chunks ({", ".join(sorted(chunk_codecs - {""}))})'
        count = sum(t.count for t in topics.values()) if scan else meta.message_count
        start = meta.start_time if meta.message_count else 0
        end = (meta.end_time - 1) if meta.message_count else 0  # rosbags reports end exclusive
        return BagInfo(path=path, storage=storage, version=version, files=files, start_ns=start, end_ns=end,
                       message_count=count, topics=list(topics.values()), ros_distro=meta.ros_distro or '',
                       compression=compression,
                       custom_data=dict(meta.custom) if isinstance(meta.custom, dict) else {})
    finally:
        _close(reader)


def _close(reader: Any) -> None:
    """Close a rosbags reader; a reader of odd metadata may fail even at that, which must not hide the error."""
    try:
        reader.close()
    except Exception:
        pass


# --- reading skeleton frames ------------------------------------------------------------------------------

def is_skeleton_topic(topic: str, msgtype: str) -> bool:
    """Skeleton topics found without being named: any ``Skeleton``, and MarkerArray on ``.../body_tracking_data``."""
    return msgtype == SKELETON_TYPE or (msgtype == MARKER_ARRAY_TYPE and topic.rstrip('/').split('/')[-1]
                                        == AZURE_TOPIC_NAME)


class SkeletonBagReader:
    """Skeleton frames of a bag in bag time order; see the module docstring.

    ``topics`` selects topics (default: every skeleton topic found), ``body_ids``
    bodies (default: all). With ``check`` (default) a malformed frame raises
    :class:`BagError` instead of being yielded. Use as a context manager or call
    :meth:`close`.
    """

    def __init__(self, path: str | os.PathLike, topics: Sequence[str] | None = None,
                 body_ids: Iterable[int] | None = None, check: bool = True) -> None:
        self.path = Path(path)
        self.check = check
        self.body_ids = None if body_ids is None else {int(b) for b in body_ids}
        self._reader = _open_reader(self.path)
        try:
            conns = list(self._reader.connections)
            if topics:
                chosen = []
                for name in topics:
                    found = [c for c in conns if c.topic == name]
                    if not found:
                        raise BagError(f'{self.path}: no topic {name!r}; topics: {_topic_list(conns)}')
                    for c in found:
                        if c.msgtype not in (SKELETON_TYPE, MARKER_ARRAY_TYPE):
                            raise BagError(f'{self.path}: topic {name} has type {c.msgtype}, not a skeleton type '
                                           f'({SKELETON_TYPE} or {MARKER_ARRAY_TYPE})')
                    chosen += found
            else:
                chosen = [c for c in conns if is_skeleton_topic(c.topic, c.msgtype)]
            if not chosen:
                raise BagError(f'{self.path}: no skeleton topic ({SKELETON_TYPE}, or {MARKER_ARRAY_TYPE} on '
                               f'.../{AZURE_TOPIC_NAME}); topics: {_topic_list(conns)}')
            self.connections = chosen
        except BaseException:
            self._reader.close()
            raise

    @property
    def topics(self) -> list[str]:
        return sorted({c.topic for c in self.connections})

    def close(self) -> None:
        _close(self._reader)

    def __enter__(self) -> SkeletonBagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[SkeletonFrame]:
        return self.frames()

    def frames(self, start_ns: int | None = None, stop_ns: int | None = None) -> Iterator[SkeletonFrame]:
        """Every selected frame in bag time order; ``start_ns``/``stop_ns`` limit the bag time (stop exclusive).

        With a time window, message indices count from the window's first message.
        """
        counters: dict[str, int] = {}
        last_stamp: dict[tuple[str, int], int] = {}
        it = self._reader.messages(self.connections, start_ns, stop_ns)
        while True:
            try:
                item = next(it)
            except StopIteration:
                return
            except Exception as exc:
                topic = self.connections[0].topic if len(self.connections) == 1 else 'its topics'
                n = sum(counters.values())
                raise BagError(f'{self.path}: cannot read message {n} ({topic}): {_explain(exc)} '
                               '(truncated or corrupt storage file?)') from None
            conn, t_ns, raw = item
            index = counters.get(conn.topic, 0)
            counters[conn.topic] = index + 1
            where = f'{self.path}: message {index} on {conn.topic}'
            try:
                msg = _store_for(conn).deserialize_cdr(raw, conn.msgtype)
            except Exception as exc:
                raise BagError(f'{where}: cannot decode {conn.msgtype}: {_explain(exc)}') from None
            if conn.msgtype == SKELETON_TYPE:
                frames = [_frame_from_skeleton(msg, where, self.check)]
            else:
                frames = _frames_from_markers(msg, where, self.check)
            for frame in frames:
                if self.body_ids is not None and frame.body_id not in self.body_ids:
                    continue
                frame.topic, frame.index, frame.log_time_ns, frame.msgtype = conn.topic, index, t_ns, conn.msgtype
                frame.raw, frame.connection = bytes(raw), conn
                if self.check:
                    key = (conn.topic, frame.body_id)
                    prev = last_stamp.get(key)
                    if prev is not None and frame.stamp_ns <= prev:
                        raise BagError(f'{where}: stamp {format_ns(frame.stamp_ns)} s of body {frame.body_id} does '
                                       f'not increase (previous {format_ns(prev)} s)')
                    last_stamp[key] = frame.stamp_ns
                yield frame


def _topic_list(conns: Sequence[Any]) -> str:
    return ', '.join(f'{c.topic} [{c.msgtype}]' for c in conns) or 'none'


def _known_counts() -> str:
    return ', '.join(f'{lay.name} {lay.n_joints}' for lay in LAYOUTS.values())


def _check_positions(pos: np.ndarray, layout: Layout, where: str) -> None:
    bad = ~np.all(np.isfinite(pos), axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise BagError(f'{where}: NaN or infinite coordinates at joint {k} ({layout.joints[k]})')


def _frame_from_skeleton(msg: Any, where: str, check: bool) -> SkeletonFrame:
    n = len(msg.positions)
    name = getattr(msg, 'layout', '')  # absent in bags of older Skeleton definitions
    if name:
        if name not in LAYOUTS:
            raise BagError(f'{where}: unknown layout {name!r}; known: {", ".join(LAYOUTS)}')
        layout = get_layout(name)
        if n != layout.n_joints:
            raise BagError(f'{where}: {n} joints, layout {layout.name} has {layout.n_joints}')
    else:
        found = layout_for_joint_count(n)
        if found is None:
            raise BagError(f'{where}: {n} joints; no layout has {n} ({_known_counts()})')
        layout = found
    conf = np.asarray(msg.confidence, dtype=np.uint8)
    if len(conf) != n:
        raise BagError(f'{where}: {len(conf)} confidence values for {n} joints')
    if getattr(msg, 'joint_names', None) and tuple(msg.joint_names) != layout.joints:
        names = list(msg.joint_names)
        k = next((i for i, (a, b) in enumerate(zip(names, layout.joints, strict=False)) if a != b), min(len(names), n))
        got = names[k] if k < len(names) else '(none)'
        raise BagError(f'{where}: joint {k} is {got!r}, layout {layout.name} has '
                       f'{layout.joints[k] if k < n else "(none)"!r}')
    pos = np.array([(p.x, p.y, p.z) for p in msg.positions], dtype=float).reshape(n, 3)
    if check:
        _check_positions(pos, layout, where)
        if conf.size and int(conf.max()) > TRACKED:
            raise BagError(f'{where}: confidence {int(conf.max())} is not NOT_TRACKED/INFERRED/TRACKED (0/1/2)')
    return SkeletonFrame(stamp_ns=_stamp_ns(msg.header.stamp), body_id=int(msg.body_id), layout=layout,
                         positions=pos, confidence=conf, frame_id=msg.header.frame_id)


def _frames_from_markers(msg: Any, where: str, check: bool) -> list[SkeletonFrame]:
    """The bag reader's view of :func:`frames_from_markers`: the first unusable body stops the bag."""
    frames, problems = frames_from_markers(msg, check)
    if problems:
        raise BagError(f'{where}: {problems[0][1]}')
    return frames


def frames_from_markers(msg: Any, check: bool = True) -> tuple[list[SkeletonFrame], list[tuple[str, str]]]:
    """One Azure Kinect driver ``body_tracking_data`` MarkerArray (rosbags or rclpy message) as one frame per
    body, and ``(kind, why)`` for every body that could not be read (the others are still returned).

    Marker id = body id * 100 + joint index (K4ABT order); positions in metres in the marker's frame. Used by
    the bag reader and by the motion detector's live input, so a bag and a live driver read the same way.
    Kinds: ``duplicate joint marker``, ``missing joints`` (count no layout has, or holes in the ids),
    ``non-finite coordinates`` (with ``check``).
    """
    bodies: dict[int, dict[int, Any]] = {}
    problems: list[tuple[str, str]] = []
    duplicated: set[int] = set()
    for m in msg.markers:
        if m.action in (_MARKER_DELETE, _MARKER_DELETEALL):
            continue
        body, joint = divmod(int(m.id), 100)
        joints = bodies.setdefault(body, {})
        if joint in joints and body not in duplicated:
            duplicated.add(body)
            problems.append(('duplicate joint marker', f'marker id {m.id} appears twice (body {body}, joint {joint})'))
        joints[joint] = m
    frames = []
    for body, joints in bodies.items():
        if body in duplicated:
            continue
        n = len(joints)
        layout = layout_for_joint_count(n)
        if layout is None:
            problems.append(('missing joints', f'body {body} has {n} joint markers; no layout has {n} '
                                               f'({_known_counts()})'))
            continue
        if sorted(joints) != list(range(n)):
            missing = sorted(set(range(n)) - set(joints))
            problems.append(('missing joints', f'body {body}: joint markers {missing} missing '
                                               '(marker id = body_id*100 + joint)'))
            continue
        markers = [joints[k] for k in range(n)]
        pos = np.array([(m.pose.position.x, m.pose.position.y, m.pose.position.z) for m in markers], dtype=float)
        if check:
            bad = ~np.all(np.isfinite(pos), axis=1)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                problems.append(('non-finite coordinates',
                                 f'body {body}: NaN or infinite coordinates at joint {k} ({layout.joints[k]})'))
                continue
        first = markers[0]
        frames.append(SkeletonFrame(stamp_ns=_stamp_ns(first.header.stamp), body_id=body, layout=layout,
                                    positions=pos, confidence=np.full(n, TRACKED, dtype=np.uint8),
                                    frame_id=first.header.frame_id, msgtype=MARKER_ARRAY_TYPE))
    return frames, problems


def read_frames(path: str | os.PathLike, topics: Sequence[str] | None = None,
                body_ids: Iterable[int] | None = None) -> list[SkeletonFrame]:
    """All (checked) skeleton frames of a bag, in bag time order."""
    with SkeletonBagReader(path, topics=topics, body_ids=body_ids) as reader:
        return list(reader.frames())


@dataclass
class BodyStream:
    """One body on one skeleton topic of a bag, as arrays: what batch detection needs, nothing built per message.

    ``positions`` (N, J, 3) metres in the layout's camera frame for the ``joints`` asked (layout order
    otherwise), ``confidence`` (N, J); ``t_ns`` the header stamps in bag order (not checked to increase).
    """

    topic: str
    body_id: int
    layout: Layout
    joints: tuple[str, ...]
    t_ns: np.ndarray
    positions: np.ndarray
    confidence: np.ndarray
    frame_id: str = ''
    #: What was dropped on reading (frames too far in time: :func:`bound_span`), one sentence each.
    warnings: list[str] = field(default_factory=list)

    def common(self) -> np.ndarray:
        return self.layout.to_common(self.positions)

    @property
    def n_frames(self) -> int:
        return int(self.t_ns.size)


def _stamp_columns(rows: _Rows, layout: _CdrLayout, prefix: str) -> np.ndarray:
    sec = rows.column(layout.fields[f'{prefix}stamp.sec'][0], 'int32').astype(np.int64)
    nsec = rows.column(layout.fields[f'{prefix}stamp.nanosec'][0], 'uint32').astype(np.int64)
    return sec * 1_000_000_000 + nsec


#: A piece of one body's stream: (row indices, body id, layout, stamps, positions (M, J, 3), confidence (M, J)).
_Piece = tuple[np.ndarray, int, Layout, np.ndarray, np.ndarray, np.ndarray]
JointChoice = Sequence[str] | Callable[[Layout], Sequence[str]] | None


def _joint_columns(layout: Layout, joints: JointChoice) -> list[int]:
    names = joints(layout) if callable(joints) else joints
    return [layout.index(j) for j in names] if names else list(range(layout.n_joints))


def _lean_skeletons(rows: _Rows, lay: _CdrLayout, joints: JointChoice) -> list[_Piece]:
    """The pieces of ``Skeleton`` messages of one field layout."""
    first = lay.buf
    name_off, name_len = lay.strings['layout']
    name = first[name_off:name_off + max(0, name_len - 1)].decode('utf-8', 'replace')
    pos_off = lay.fields['positions.0.x'][0] if 'positions.0.x' in lay.fields else 0
    n = sum(1 for k in lay.fields if k.startswith('positions.') and k.endswith('.x'))
    layout = LAYOUTS.get(name) if name else layout_for_joint_count(n)
    names = [first[o:o + ln - 1].decode('utf-8', 'replace') for p, (o, ln) in sorted(
        lay.strings.items(), key=lambda kv: kv[1][0]) if p.startswith('joint_names.')]
    conf_off, n_conf = lay.sequences['confidence']
    if layout is None or n != layout.n_joints or n_conf != n or (names and tuple(names) != layout.joints):
        raise ValueError('not a layout this project knows')
    # The strings (layout, joint names) must be the layout's own message's in every message of the group.
    string_bytes = [np.arange(o, o + ln) for p, (o, ln) in lay.strings.items()
                    if p == 'layout' or p.startswith('joint_names.')]
    if string_bytes:
        cols = np.concatenate(string_bytes)
        if not np.all(rows.array[:, cols] == np.frombuffer(first, dtype=np.uint8)[cols]):
            raise ValueError('joint names or layout differ between messages')
    body = rows.column(lay.fields['body_id'][0], 'uint32').astype(np.int64)
    t_ns = _stamp_columns(rows, lay, 'header.')
    keep = _joint_columns(layout, joints)
    pos = rows.columns(pos_off + 8 * np.arange(3 * n), 'float64').reshape(len(rows), n, 3)[:, keep]
    conf = rows.array[:, conf_off:conf_off + n][:, keep]
    out = []
    for b in np.unique(body):
        sel = body == b
        out.append((np.flatnonzero(sel), int(b), layout, t_ns[sel], pos[sel], conf[sel]))
    return out


_MARKER_FIELDS = ('id', 'action', 'pose.position.x', 'header.stamp.sec', 'header.stamp.nanosec')


def _marker_offsets(lay: _CdrLayout) -> dict[str, _Offsets]:
    """Every marker's offsets of the fields :func:`_lean_markers` reads (once per layout)."""
    got = lay.derived.get('markers')
    if got is None:
        k = 0
        while f'markers.{k}.id' in lay.fields:
            k += 1
        got = {f: _Offsets([lay.fields[f'markers.{i}.{f}'][0] for i in range(k)]) for f in _MARKER_FIELDS}
        for a, shift in (('y', 8), ('z', 16)):  # a Point's y and z follow its x
            if any(lay.fields[f'markers.{i}.pose.position.{a}'][0] != lay.fields[f'markers.{i}.pose.position.x'][0]
                   + shift for i in range(k)):
                raise ValueError('unexpected Point layout')
        lay.derived['markers'] = got
    return got


def _lean_markers(rows: _Rows, lay: _CdrLayout, joints: JointChoice) -> list[_Piece]:
    """The pieces of Azure Kinect ``MarkerArray`` messages of one field layout (marker id = body_id * 100 + joint).

    Where every message of the group has the same marker ids and actions (the driver's steady state: the
    same bodies), the markers of each body are found once and only the joints asked are read.
    """
    off = _marker_offsets(lay)
    k, m = off['id'].size, len(rows)
    if k == 0 or not m:
        return []
    ids = rows.columns(off['id'], 'int32')
    action = rows.columns(off['action'], 'int32')
    if np.all(ids == ids[0]) and np.all(action == action[0]):
        return _marker_plan(lay, ids[0], action[0], joints).extract(rows)
    ids = ids.astype(np.int64)
    keep = (action != _MARKER_DELETE) & (action != _MARKER_DELETEALL)
    body, joint = np.divmod(ids, 100)
    xyz = rows.columns((off['pose.position.x'].offsets[:, None] + np.array([0, 8, 16])).ravel(),
                       'float64').reshape(m, k, 3)
    stamp = (rows.columns(off['header.stamp.sec'], 'int32').astype(np.int64) * 1_000_000_000
             + rows.columns(off['header.stamp.nanosec'], 'uint32').astype(np.int64))
    out = []
    for b in np.unique(body[keep]):
        mine = keep & (body == b)
        per_row = mine.sum(axis=1)
        present = per_row > 0
        n = int(per_row[present][0])
        layout = layout_for_joint_count(n)
        if layout is None or np.any(per_row[present] != n):
            raise ValueError('joint count varies or is unknown')
        r = np.flatnonzero(present)
        jj = np.where(mine[r], joint[r], 1 << 30)
        order = np.argsort(jj, axis=1, kind='stable')[:, :n]
        if not np.all(np.take_along_axis(jj, order, axis=1) == np.arange(n)):
            raise ValueError('joint markers missing or repeated')
        cols = _joint_columns(layout, joints)
        pos = np.take_along_axis(xyz[r], order[:, cols, None], axis=1)
        t_ns = np.take_along_axis(stamp[r], order[:, :1], axis=1).ravel()
        out.append((r, int(b), layout, t_ns, pos, np.full((len(r), len(cols)), TRACKED, dtype=np.uint8)))
    return out


class _MarkerPlan:
    """How to read the asked joints of every body from MarkerArray messages of one field layout and one set of
    marker ids and actions: the offsets of their positions and stamps, and a signature (every length field,
    every marker id and action) that says whether a message is one of them."""

    def __init__(self, lay: _CdrLayout, ids: np.ndarray, action: np.ndarray, joints: JointChoice) -> None:
        off = _marker_offsets(lay)
        self.length = len(lay.buf)
        self.signature = _Offsets(np.concatenate([lay._length_cols.offsets, off['id'].offsets,
                                                  off['action'].offsets]))
        self.expected = np.concatenate([lay._length_values, ids.astype('<i4').view('<u4'),
                                        action.astype('<i4').view('<u4')])
        keep = (action != _MARKER_DELETE) & (action != _MARKER_DELETEALL)
        body, joint = np.divmod(ids.astype(np.int64), 100)
        self.bodies: list[tuple[int, Layout, int]] = []  # (body id, layout, number of joints read)
        xyz, stamps, chosen_all, stamp_markers = [], [], [], []
        for b in np.unique(body[keep]):
            mine = np.flatnonzero(keep & (body == b))
            layout = layout_for_joint_count(mine.size)
            order = mine[np.argsort(joint[mine], kind='stable')]
            if layout is None or not np.array_equal(joint[order], np.arange(mine.size)):
                raise ValueError('joint markers missing, repeated or of an unknown count')
            chosen = order[_joint_columns(layout, joints)]
            self.bodies.append((int(b), layout, chosen.size))
            chosen_all.append(chosen)
            stamp_markers.append(order[0])
            xyz.append((off['pose.position.x'].offsets[chosen, None] + np.array([0, 8, 16])).ravel())
            stamps += [off['header.stamp.sec'].offsets[order[0]], off['header.stamp.nanosec'].offsets[order[0]]]
        self.xyz = _Offsets(np.concatenate(xyz) if xyz else np.zeros(0, np.int64))
        self.stamps = _Offsets(stamps)
        # Markers of one size one after the other (the driver's): every marker's position and stamp is one
        # (M, markers, 3) view, and the asked ones are picked from it.
        x, sec, nsec = (off[f].offsets for f in ('pose.position.x', 'header.stamp.sec', 'header.stamp.nanosec'))
        step = np.diff(x)
        uniform = step.size and np.all(step == step[0]) and np.array_equal(np.diff(sec), step)
        self.marker_step = int(step[0]) if uniform \
            and np.array_equal(nsec - sec, np.full(sec.size, 4)) and step[0] >= 24 else 0
        self.first_x, self.first_sec, self.n_markers = int(x[0]), int(sec[0]), int(x.size)
        self.chosen = np.concatenate(chosen_all) if chosen_all else np.zeros(0, np.int64)
        self.stamp_markers = np.array(stamp_markers, dtype=np.int64)

    def read(self, rows: _Rows) -> list[_Piece] | None:
        """The pieces of ``rows`` if every one of them has this plan's signature, else None."""
        if rows.length != self.length or not rows.equal(self.signature, 'uint32', self.expected):
            return None
        return self.extract(rows)

    def extract(self, rows: _Rows) -> list[_Piece]:
        m = len(rows)
        if self.marker_step and m:
            at, k = rows.start, self.n_markers
            xyz = np.ndarray((m, k, 3), dtype='<f8', buffer=rows.buf, offset=at + self.first_x,
                             strides=(rows.stride, self.marker_step, 8))[:, self.chosen].reshape(m, -1)
            stamp = np.ndarray((m, k, 2), dtype='<u4', buffer=rows.buf, offset=at + self.first_sec,
                               strides=(rows.stride, self.marker_step, 4))[:, self.stamp_markers].reshape(m, -1)
        else:
            xyz = rows.columns(self.xyz, 'float64')
            stamp = rows.columns(self.stamps, 'uint32')
        t_ns = stamp.view('<i4')[:, 0::2].astype(np.int64) * 1_000_000_000 + stamp[:, 1::2]
        out, col = [], 0
        for i, (body, layout, n) in enumerate(self.bodies):
            pos = xyz[:, col:col + 3 * n].reshape(m, n, 3)
            col += 3 * n
            out.append((np.arange(m), body, layout, t_ns[:, i], pos, np.full((m, n), TRACKED, np.uint8)))
        return out


def _marker_plan(lay: _CdrLayout, ids: np.ndarray, action: np.ndarray, joints: JointChoice) -> _MarkerPlan:
    """The :class:`_MarkerPlan` of these marker ids and actions (remembered per layout: the same bodies come
    chunk after chunk)."""
    cache = lay.derived.setdefault('plans', {})
    key = (ids.tobytes(), action.tobytes())
    plan = cache.get(key)
    if plan is None:
        plan = _MarkerPlan(lay, ids, action, joints)
        if len(cache) < _LAYOUT_CACHE:
            cache[key] = plan
    lay.derived['last plan'] = plan
    return plan


def _message_rows(reader: Any, conns: Sequence[Any]) -> Iterator[tuple[Any, np.ndarray, _Rows | None]]:
    """(connection, message numbers, M messages of one length) for every message of ``conns``.

    Indexed, chunked mcap bags are read a chunk at a time (:mod:`movement_common.bags.mcap_chunks`): the
    rows lie in the decompressed chunk where the messages are at equal distances (one topic's messages
    of one length), else are a copy of just those messages. Other bags go through rosbags' reader,
    :data:`LEAN_CHUNK` messages at a time. The numbers are the messages' arrival order; the last item
    is ``(None, rank, None)`` with ``rank[number]`` the message's position in the bag's order.
    """
    if mcap_chunks.chunked_storages(reader):
        order = mcap_chunks.MessageOrder()
        for got in mcap_chunks.chunk_messages(reader, conns, order):
            one_length = got.length.min() == got.length.max()
            for length in (got.length[:1] if one_length else np.unique(got.length)):
                sel = slice(None) if one_length else np.flatnonzero(got.length == length)
                start, number, length = got.offset[sel], got.arrival[sel], int(length)
                step = int(start[1] - start[0]) if start.size > 1 else length
                if start.size == 1 or (step >= length and np.all(np.diff(start) == step)):
                    rows = _Rows(got.data, int(start[0]), step, start.size, length)
                else:
                    rows = _Rows.joined([got.data[a:a + length] for a in start.tolist()])
                yield got.conn, number, rows
        yield None, order.rank(), None
        return
    blobs: dict[int, list[bytes]] = {c.id: [] for c in conns}
    numbers: dict[int, list[int]] = {c.id: [] for c in conns}
    by_id = {c.id: c for c in conns}
    count = 0

    def flush(cid: int) -> Iterator[tuple[Any, np.ndarray, _Rows]]:
        chunk, num = blobs[cid], np.array(numbers[cid], dtype=np.int64)
        blobs[cid], numbers[cid] = [], []
        lengths = np.fromiter((len(b) for b in chunk), dtype=np.int64, count=len(chunk))
        for length in np.unique(lengths):
            sel = np.flatnonzero(lengths == length)
            yield by_id[cid], num[sel], _Rows.joined([chunk[i] for i in sel])

    for conn, _t, raw in reader.messages(conns):
        blobs[conn.id].append(raw)
        numbers[conn.id].append(count)
        count += 1
        if len(blobs[conn.id]) >= LEAN_CHUNK:
            yield from flush(conn.id)
    for cid in blobs:
        yield from flush(cid)
    yield None, np.arange(count, dtype=np.int64), None


def read_body_streams(path: str | os.PathLike, joints: JointChoice = None,
                      topics: Sequence[str] | None = None) -> list[BodyStream]:
    """Every body on every skeleton topic of a bag as :class:`BodyStream` arrays, reading only what is needed.

    The raw CDR bytes of each message are located once per group of messages with the same field
    offsets (:class:`_CdrLayout`) and the stamps, body ids, positions and confidences are picked out
    of all of them at once; nothing is deserialised per message, and mcap chunks are read without a
    Python object per message (:func:`_message_rows`). ``joints`` keeps only those joints (names, or a
    function of the layout giving them: e.g. the right hand and the torso). Messages the lean path
    does not understand (a foreign definition, big-endian CDR, a layout it does not know, joint
    markers missing) are read with :class:`SkeletonBagReader`, which names what is wrong. Frames are
    not checked here (NaN, stamps that do not increase): batch detection treats them as the node does.
    """
    path = Path(path)
    reader = SkeletonBagReader(path, topics=topics, check=False)
    pieces: dict[int, list[_Piece]] = {}
    fallback: set[int] = set()
    rank = np.zeros(0, dtype=np.int64)
    try:
        conns = reader.connections
        known: dict[tuple[int, int], list[_CdrLayout]] = {}
        plans: dict[int, _MarkerPlan] = {}  # per topic, the last one used: most chunks need nothing else
        stores = {c.id: layout_store_for(c) for c in conns}  # only to locate fields: see layout_store_for
        try:
            for conn, number, rows in _message_rows(reader._reader, conns):
                if conn is None:
                    rank = number
                    continue
                if conn.id in fallback:
                    continue
                lean = _lean_skeletons if conn.msgtype == SKELETON_TYPE else _lean_markers
                plan = plans.get(conn.id)
                got = plan.read(rows) if plan is not None else None
                if got is not None:
                    pieces.setdefault(conn.id, []).extend((number, *piece[1:]) for piece in got)
                    continue
                try:
                    for lay, sel, sub in _groups(rows, stores[conn.id], conn.msgtype,
                                                 known.setdefault((conn.id, rows.length), [])):
                        pieces.setdefault(conn.id, []).extend(
                            (number[sel][idx], body, layout, t, pos, conf)
                            for idx, body, layout, t, pos, conf in lean(sub, lay, joints))
                        if 'last plan' in lay.derived:
                            plans[conn.id] = lay.derived['last plan']
                except (ValueError, KeyError, IndexError):
                    fallback.add(conn.id)
        except ChunkError as exc:
            raise StorageError(f'{path}: {exc} (truncated or corrupt storage file?)') from None
        except Exception as exc:
            raise BagError(f'{path}: cannot read the messages: {_explain(exc)} (truncated or corrupt storage file?)'
                           ) from None
    finally:
        reader.close()
    streams: list[BodyStream] = []
    for conn in conns:
        if conn.id in fallback:
            streams += _streams_from_reader(path, conn.topic, joints)
            continue
        by_body: dict[int, list] = {}
        for piece in pieces.get(conn.id, []):
            by_body.setdefault(piece[1], []).append(piece)
        for body, parts in sorted(by_body.items()):
            layouts = {p[2].name for p in parts}
            if len(layouts) != 1:
                raise BagError(f'{path}: body {body} on {conn.topic} changes skeleton layout')
            layout = parts[0][2]
            order = np.argsort(rank[np.concatenate([p[0] for p in parts])], kind='stable')
            cols = _joint_columns(layout, joints)
            t_ns, pos, conf = (_joined([p[k] for p in parts], order) for k in (3, 4, 5))
            streams.append(BodyStream(conn.topic, body, layout, tuple(layout.joints[c] for c in cols), t_ns, pos, conf,
                                      layout.frame_id))
    return _bounded(streams, path)


def _joined(pieces: Sequence[np.ndarray], order: np.ndarray) -> np.ndarray:
    """The pieces one after the other, in ``order``: when, as usual, they were read in the bag's order already,
    without a second copy of every joint of the recording."""
    joined = np.concatenate(pieces)
    return joined if bool(np.all(order[1:] > order[:-1])) else joined[order]


class SpanWarning(UserWarning):
    """Frames dropped because their stamps lie too far from the rest of the recording (:func:`bound_span`)."""


def bound_span(t_ns: np.ndarray, where: str, limit_s: float = MAX_SPAN_S) -> tuple[np.ndarray, str]:
    """Which frames to keep so that one body's recording spans at most ``limit_s`` (:data:`MAX_SPAN_S`): those
    in the window of that length holding the most frames. Returns the mask and a warning naming the first frame
    dropped ('' when none is): one far-future stamp must not make a recording of 215 235 hours."""
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size < 2 or int(t.max()) - int(t.min()) <= limit_s * 1e9:
        return np.ones(t.size, dtype=bool), ''
    width = int(limit_s * 1e9)
    ts = np.sort(t)
    ends = np.searchsorted(ts, ts + np.minimum(width, np.iinfo(np.int64).max - ts), 'right')
    lo = int(ts[int(np.argmax(ends - np.arange(ts.size)))])
    keep = (t >= lo) & (t - lo <= width)
    first = int(np.flatnonzero(~keep)[0])
    warning = (f'{where}: {int((~keep).sum())} frame(s) dropped whose stamps lie more than {limit_s:.0f} s from '
               f'the rest of the recording, the first frame {first} (stamp {format_ns(int(t[first]))})')
    return keep, warning


def _bounded(streams: list[BodyStream], path: Path) -> list[BodyStream]:
    """Every stream cut to :data:`MAX_SPAN_S` by :func:`bound_span`, each cut warned about (:class:`SpanWarning`)."""
    out = []
    for s in streams:
        keep, warning = bound_span(s.t_ns, f'{path}: {s.topic} body {s.body_id}')
        if warning:
            warnings.warn(warning, SpanWarning, stacklevel=3)
            s = BodyStream(s.topic, s.body_id, s.layout, s.joints, s.t_ns[keep], s.positions[keep],
                           s.confidence[keep], s.frame_id, [*s.warnings, warning])
        out.append(s)
    return out


def _streams_from_reader(path: Path, topic: str, joints: JointChoice) -> list[BodyStream]:
    """:func:`read_body_streams` through full deserialisation (the fallback; raises the reader's BagError)."""
    bodies: dict[int, list[SkeletonFrame]] = {}
    with SkeletonBagReader(path, topics=[topic], check=True) as reader:
        for f in reader.frames():
            bodies.setdefault(f.body_id, []).append(f)
    out = []
    for body, frames in sorted(bodies.items()):
        layout = frames[0].layout
        if any(f.layout is not layout for f in frames):
            raise BagError(f'{path}: body {body} on {topic} changes skeleton layout')
        cols = _joint_columns(layout, joints)
        out.append(BodyStream(topic, body, layout, tuple(layout.joints[c] for c in cols),
                              np.array([f.stamp_ns for f in frames], dtype=np.int64),
                              np.stack([f.positions[cols] for f in frames]),
                              np.stack([f.confidence[cols] for f in frames]).astype(np.uint8),
                              frames[0].frame_id))
    return out
