"""ROS-free bag I/O on ``rosbags``: skeleton frames in and out of rosbag2 bags (mcap or sqlite3).

Two kinds of skeleton topics are read, by the same :class:`SkeletonBagReader`:

- this project's ``movement_interfaces/msg/Skeleton`` (one body per message;
  any layout of :mod:`movement_common.layouts`);
- the Azure Kinect ROS driver's ``body_tracking_data`` topic,
  ``visualization_msgs/msg/MarkerArray``: one SPHERE marker per joint, marker
  id = body_id * 100 + joint index (K4ABT order), positions in metres in
  ``depth_camera_link``; all markers of one body share the header stamp.
  One :class:`SkeletonFrame` per body per message. The driver publishes no
  per-joint confidence, so every joint it sends is ``TRACKED``.

Frames come in bag time order with the message's own stamp, layout, positions
in the layout's camera frame (use :meth:`SkeletonFrame.common` for the common
axes) and the raw message and connection, so a replay node can republish the
original bytes or a converted ``Skeleton``. Anything unusable (missing
``metadata.yaml``, truncated storage file, unknown storage plugin, no skeleton
topic, a joint count no layout has, non-finite coordinates, stamps that do not
increase) raises :class:`BagError` naming the bag and, for a message, its topic
and 0-based index on that topic.

The project's message types are registered in a rosbags typestore from the
``.msg`` files of ``movement_interfaces`` (installed ``share/movement_interfaces/msg``
first, else the source tree), so the ``.msg`` files stay the one source of truth.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .inputs import MAX_SPAN_S
from .layouts import LAYOUTS, Layout, get_layout, layout_for_joint_count
from .outputs import OutputError, check_output_dir, replace_dir, staging_dir, write_text

SKELETON_TYPE = 'movement_interfaces/msg/Skeleton'
MARKER_ARRAY_TYPE = 'visualization_msgs/msg/MarkerArray'
INTERFACE_TYPES = ('ClassHypothesis', 'Skeleton', 'Recognition', 'MotionSample', 'MovementSegment',
                   'LetterEvent')  # dependency order
DEFAULT_TOPIC = '/skeleton'
#: Last name segment of the Azure Kinect ROS driver's body topic.
AZURE_TOPIC_NAME = 'body_tracking_data'
STORAGES = ('mcap', 'sqlite3')
NOT_TRACKED, INFERRED, TRACKED = 0, 1, 2
#: Names of the files of tags stored inside a bag directory (see :mod:`movement_common.tags`).
TAG_FILES = ('tags.xml', 'tags.csv')
_MARKER_DELETE, _MARKER_DELETEALL = 2, 3
#: Largest ``metadata.yaml`` read: a bag of thousands of files and topics has some hundred kB.
MAX_METADATA_BYTES = 4 << 20
#: A token of a ROS 2 name (rmw's rules for fully qualified topic names).
_NAME_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
MAX_TOPIC_LENGTH = 255
#: Deepest nesting (brackets, or indentation in spaces) a ``metadata.yaml`` may have; rosbag2's has 3 levels.
#: PyYAML's scanner takes time quadratic in the depth of flow collections: 4 MB of ``[`` would take hours.
MAX_METADATA_NESTING = 64
MAX_METADATA_INDENT = 256
#: Types of the metadata fields rosbags relies on (a wrong one would surface deep inside it).
_METADATA_TYPES: dict[str, type | tuple[type, ...]] = {
    'version': int, 'storage_identifier': str, 'relative_file_paths': list, 'files': list,
    'topics_with_message_count': list, 'custom_data': dict, 'duration': dict, 'starting_time': dict,
    'message_count': int, 'compression_format': str, 'compression_mode': str, 'ros_distro': str}


class BagError(ValueError):
    """An unusable bag; the message names the bag (and the topic and message index)."""


class StorageError(BagError):
    """A storage file that is corrupt or hostile in a way no other reader should be tried on (a decompression
    bomb, a chunk index that lies): the lean reader's fallback to rosbags' reader is not taken."""


def check_topic_name(name: object) -> str:
    """Return ``name`` if it is a fully qualified ROS 2 topic name (``/a/b_c``), else raise :class:`BagError`.

    The rules of ``rmw_validate_full_topic_name``: starts with ``/``, tokens of letters, digits and ``_``
    separated by single ``/``, no token starting with a digit, no trailing ``/``.
    """
    if not isinstance(name, str) or not name:
        raise BagError('topic name is empty')
    shown = repr(name[:80])
    if len(name) > MAX_TOPIC_LENGTH:
        raise BagError(f'topic name {shown}... is longer than {MAX_TOPIC_LENGTH} characters')
    if not name.startswith('/'):
        raise BagError(f'topic name {shown} is not fully qualified; a bag stores names such as /{name.lstrip("~")}')
    tokens = name[1:].split('/')
    for token in tokens:
        if not _NAME_TOKEN.fullmatch(token):
            why = ('has an empty part (// or a trailing /)' if not token else
                   f'has the part {token!r}, which starts with a digit' if token[0].isdigit() else
                   f'has the part {token!r}: only letters, digits and _ are allowed')
            raise BagError(f'topic name {shown} {why}')
    return name


def _load_yaml_without_aliases(text: str) -> Any:
    """Safe-load YAML (libyaml when present), refusing any alias and nesting deeper than
    :data:`MAX_METADATA_NESTING`: both are checked on the parser's event stream before anything is built,
    and the stream stops at the first level too deep, so a hostile text costs the parse of its beginning.

    The parser's own events, not a pre-check of the text: what counts as a quoted string or a bracket is
    what the parser says (a regular expression for quoted strings took time quadratic in a line of escaped
    quotes, and any mismatch between its idea of a string and the parser's could hide nesting)."""
    import yaml

    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
    depth = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_METADATA_NESTING:
                mark = event.start_mark
                where = f' (line {mark.line + 1})' if mark is not None else ''
                raise _TooDeep(f'nested more than {MAX_METADATA_NESTING} levels deep{where}, more than a bag\'s '
                               f'metadata (at most {MAX_METADATA_NESTING} levels)')
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1
        elif isinstance(event, yaml.AliasEvent):
            mark = event.start_mark
            where = f' (line {mark.line + 1})' if mark is not None else ''
            raise ValueError(f'YAML aliases are not allowed in a bag\'s metadata{where}')
    return yaml.load(text, Loader=loader)


class _TooDeep(ValueError):
    """YAML nested deeper than a bag's metadata is."""


def _check_nesting(text: str, meta: Path) -> None:
    """Refuse deep indentation before parsing (one linear pass over the lines; bracket nesting is counted on
    the parser's events by :func:`_load_yaml_without_aliases`)."""
    indent = max((len(ln) - len(ln.lstrip(' -')) for ln in text.splitlines()), default=0)
    if indent > MAX_METADATA_INDENT:
        raise BagError(f'{meta}: indented {indent} columns deep, more than a bag\'s metadata '
                       f'(at most {MAX_METADATA_NESTING} levels, {MAX_METADATA_INDENT} columns of indentation)')


def read_metadata(path: str | os.PathLike) -> dict:
    """The ``rosbag2_bagfile_information`` of a bag's ``metadata.yaml``, read with bounds: at most
    :data:`MAX_METADATA_BYTES`, no YAML aliases (an alias bomb would grow to gigabytes), no deep nesting."""
    import yaml

    from .inputs import FileTooLarge, NotARegularFile, read_text_bounded

    meta = Path(path) / 'metadata.yaml'
    try:
        text = read_text_bounded(meta, MAX_METADATA_BYTES)
        _check_nesting(text, meta)
        doc = _load_yaml_without_aliases(text)
    except NotARegularFile:
        raise BagError(f'{meta}: not a regular file') from None
    except FileTooLarge as exc:
        raise BagError(f'{meta}: {exc.size} bytes, more than a bag\'s metadata holds ({MAX_METADATA_BYTES})') from None
    except FileNotFoundError:
        raise BagError(f'{meta}: missing metadata.yaml, not a rosbag2 bag') from None
    except _TooDeep as exc:
        raise BagError(f'{meta}: {exc}') from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError, RecursionError, ValueError, TypeError) as exc:
        text = str(exc).strip().replace('\n', ' ')[:300] or type(exc).__name__
        raise BagError(f'{meta}: cannot read: {text}') from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{meta}: no rosbag2_bagfile_information mapping, not a rosbag2 bag')
    for key, kind in _METADATA_TYPES.items():
        if info.get(key) is not None and not isinstance(info[key], kind):
            raise BagError(f'{meta}: {key} is a {type(info[key]).__name__}, expected a '
                           f'{kind.__name__ if isinstance(kind, type) else kind[0].__name__}')
    return info


# --- message types -------------------------------------------------------------------------------------

def interface_msg_dir() -> Path:
    """Where the ``movement_interfaces`` ``.msg`` files are: an installed prefix, else the source tree."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        d = Path(prefix) / 'share' / 'movement_interfaces' / 'msg'
        if (d / 'Skeleton.msg').is_file():
            return d
    d = Path(__file__).resolve().parents[2] / 'movement_interfaces' / 'msg'
    if (d / 'Skeleton.msg').is_file():
        return d
    raise BagError('movement_interfaces .msg files not found (neither installed nor in the source tree); '
                   'run the README set-up')


@functools.cache
def typestore() -> Any:
    """A rosbags typestore (ROS 2 Jazzy common messages) with the ``movement_interfaces`` types registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    directory = interface_msg_dir()
    types: dict = {}
    for name in INTERFACE_TYPES:
        types.update(get_types_from_msg((directory / f'{name}.msg').read_text(), f'movement_interfaces/msg/{name}'))
    store.register(types)
    return store


def _store_for(conn: Any) -> Any:
    """Our typestore, or one built from the bag's own definition when the bag's type hash differs from ours."""
    msgdef = getattr(conn, 'msgdef', None)
    return _store_for_type(conn.msgtype, getattr(conn, 'digest', '') or '', msgdef.data if msgdef else '')


@functools.lru_cache(maxsize=64)
def _store_for_type(msgtype: str, digest: str, msgdef: str) -> Any:
    store = typestore()
    if not digest.startswith('RIHS01_') or not msgdef:
        return store
    try:
        if store.hash_rihs01(msgtype) == digest:
            return store
    except Exception:  # type unknown to our store
        pass
    return _foreign_store(msgtype, msgdef)


@functools.lru_cache(maxsize=16)
def _foreign_store(msgtype: str, msgdef: str) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_msg(msgdef, msgtype))
    except Exception:
        return typestore()
    return store


# --- frames ---------------------------------------------------------------------------------------------

@dataclass
class SkeletonFrame:
    """One body at one instant, as a bag holds it.

    ``positions`` (J, 3) are metres in the layout's own camera frame ``frame_id``;
    ``confidence`` (J,) holds NOT_TRACKED (0), INFERRED (1) or TRACKED (2) per joint.
    """

    stamp_ns: int
    body_id: int
    layout: Layout
    positions: np.ndarray
    confidence: np.ndarray
    frame_id: str = ''
    topic: str = ''
    #: 0-based index of the message on its topic (bag time order).
    index: int = -1
    #: Bag (receive) timestamp of the message.
    log_time_ns: int = 0
    msgtype: str = SKELETON_TYPE
    #: The serialised message the frame came from (a MarkerArray may hold several bodies) and its connection.
    raw: bytes | None = field(default=None, repr=False)
    connection: Any = field(default=None, repr=False)

    @property
    def stamp_s(self) -> float:
        return self.stamp_ns * 1e-9

    def common(self) -> np.ndarray:
        """Positions in the common Kinect skeleton-space axes (x person's right, y up, z sensor to person)."""
        return self.layout.to_common(self.positions)

    def joint(self, name: str, common: bool = True) -> np.ndarray:
        """Position of one joint (common axes unless ``common=False``)."""
        p = self.positions[self.layout.index(name)]
        return self.layout.to_common(p) if common else p.copy()

    def right_hand(self) -> tuple[np.ndarray, int]:
        """The right hand in common axes and its confidence: what the recognizers follow."""
        k = self.layout.index(self.layout.right_hand)
        return self.layout.to_common(self.positions[k]), int(self.confidence[k])


def format_ns(ns: int) -> str:
    """Nanoseconds as exact decimal seconds (floats would blur the last digits of epoch times)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return f'{sec}.{nsec:09d}'


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def skeleton_message(frame: SkeletonFrame) -> Any:
    """A rosbags ``movement_interfaces/msg/Skeleton`` for ``frame``."""
    store = typestore()
    types = store.types
    time_cls, header_cls = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    point_cls, skel_cls = types['geometry_msgs/msg/Point'], types[SKELETON_TYPE]
    sec, nsec = divmod(int(frame.stamp_ns), 1_000_000_000)
    pos = np.asarray(frame.positions, dtype=float)
    return skel_cls(
        header=header_cls(stamp=time_cls(sec=sec, nanosec=nsec), frame_id=frame.frame_id or frame.layout.frame_id),
        body_id=int(frame.body_id), layout=frame.layout.name, joint_names=list(frame.layout.joints),
        positions=[point_cls(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pos],
        confidence=np.asarray(frame.confidence, dtype=np.uint8))


def serialize_skeleton(frame: SkeletonFrame) -> bytes:
    """CDR bytes of the ``Skeleton`` message of ``frame`` (rclpy publishers accept them as is)."""
    return bytes(typestore().serialize_cdr(skeleton_message(frame), SKELETON_TYPE))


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
    from .inputs import NotARegularFile, check_regular
    from .mcap_chunks import ChunkError, check_chunk_index, install_bounded_decompressors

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


# --- writing --------------------------------------------------------------------------------------------

class SkeletonBagWriter:
    """Write skeleton frames (and extra files such as tags) to a new bag, atomically.

    Everything goes to a temporary directory beside ``path``; only a clean exit
    of the ``with`` block moves the finished bag into place (replacing an old one
    when ``overwrite``). On any error the temporary directory is removed, so a
    failed write leaves nothing behind. mcap bags use zstd chunk compression.
    """

    def __init__(self, path: str | os.PathLike, storage: str = 'mcap', topic: str = DEFAULT_TOPIC,
                 custom_data: Mapping[str, str] | None = None, overwrite: bool = False) -> None:
        if storage not in STORAGES:
            raise BagError(f'unknown storage plugin {storage!r}; use one of {", ".join(STORAGES)}')
        check_topic_name(topic)
        self.path = Path(path)
        try:
            check_output_dir(self.path, 'bag directory')
        except OutputError as exc:
            raise BagError(str(exc)) from None
        if self.path.exists() and not overwrite:
            raise BagError(f'{self.path}: exists already (use --force to replace it)')
        if self.path.exists() and not _is_bag(self.path):
            raise BagError(f'{self.path}: exists and is not a bag; not replacing it')
        self.storage, self.topic, self.overwrite = storage, topic, overwrite
        self.custom_data = dict(custom_data or {})
        self.count = 0
        self._tmp_parent: Path | None = None
        self._writer: Any = None
        self._conn: Any = None
        self._extra: dict[str, str] = {}

    def __enter__(self) -> SkeletonBagWriter:
        from rosbags.rosbag2 import Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

        self._tmp_parent = staging_dir(self.path)
        plugin = StoragePlugin.MCAP if self.storage == 'mcap' else StoragePlugin.SQLITE3
        try:
            self._writer = Writer(self._tmp_parent / self.path.name, version=9, storage_plugin=plugin)
            if self.storage == 'mcap':
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in sorted(self.custom_data.items()):
                self._writer.set_custom_data(key, str(value))
            self._writer.open()
            self._conn = self._writer.add_connection(self.topic, SKELETON_TYPE, typestore=typestore())
        except BaseException:
            self._cleanup()
            raise
        return self

    def write(self, frame: SkeletonFrame, log_time_ns: int | None = None) -> None:
        """Append one frame; the bag timestamp is the frame's stamp unless ``log_time_ns`` is given."""
        t = frame.stamp_ns if log_time_ns is None else log_time_ns
        self._writer.write(self._conn, int(t), serialize_skeleton(frame))
        self.count += 1

    def add_file(self, name: str, text: str) -> None:
        """A file to store inside the bag directory (e.g. ``tags.xml``), written on commit."""
        if Path(name).name != name or name in ('metadata.yaml',) or name.endswith(('.mcap', '.db3')):
            raise BagError(f'{name!r} cannot be stored inside a bag directory')
        self._extra[name] = text

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is not None:
            try:
                if self._writer is not None and self._writer.storage is not None:
                    self._writer.abort()
            finally:
                self._cleanup()
            return
        try:
            self._writer.close()
            staged = self._tmp_parent / self.path.name
            for name, text in self._extra.items():
                write_text(staged / name, text)
            try:
                replace_dir(staged, self.path, _is_bag, 'bag')
            except OutputError as exc:
                raise BagError(str(exc)) from None
        finally:
            self._cleanup()

    def _cleanup(self) -> None:
        if self._tmp_parent is not None:
            shutil.rmtree(self._tmp_parent, ignore_errors=True)
            self._tmp_parent = None


def _is_bag(path: Path) -> bool:
    return (path / 'metadata.yaml').is_file()


def find_tag_file(bag: str | os.PathLike) -> Path | None:
    """The tag file stored with a bag (``tags.xml``, else ``tags.csv`` inside its directory), if any."""
    for name in TAG_FILES:
        p = Path(bag) / name
        if p.is_file():
            return p
    return None


# --- lean reading: only the fields the detector needs, straight from the CDR bytes ------------------------

_CDR_SIZES = {'bool': 1, 'byte': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'octet': 1, 'int16': 2, 'uint16': 2,
              'int32': 4, 'uint32': 4, 'float32': 4, 'int64': 8, 'uint64': 8, 'float64': 8}
_CDR_DTYPES = {'bool': '<u1', 'byte': '<u1', 'char': '<u1', 'int8': '<i1', 'uint8': '<u1', 'octet': '<u1',
               'int16': '<i2', 'uint16': '<u2', 'int32': '<i4', 'uint32': '<u4', 'float32': '<f4',
               'int64': '<i8', 'uint64': '<u8', 'float64': '<f8'}


class _CdrLayout:
    """Where each field of one little-endian CDR message lies: the offsets of its scalars and strings,
    and of every length field (string lengths, sequence counts).

    Two messages of one type whose length fields hold the same values have every field at the same
    offset (the walk reads each length where the previous ones put it), so one walk of one message
    locates the fields of every message that :meth:`matches` it.
    """

    def __init__(self, store: Any, msgtype: str, buf: bytes) -> None:
        import struct

        self._unpack = struct.unpack_from
        self.store, self.buf = store, buf
        self.lengths: list[int] = []
        self._length_paths: list[str] = []
        self.fields: dict[str, tuple[int, str]] = {}
        self.strings: dict[str, tuple[int, int]] = {}
        self.sequences: dict[str, tuple[int, int]] = {}
        self.end = self._walk(msgtype, 4, '')
        # The length fields kind by kind (every marker's ``ns`` length, then every marker's frame id ...):
        # equally spaced, so a few strided reads check them all.
        kind = [re.sub(r'\.\d+(?=\.|$)', '', p) for p in self._length_paths]
        by_kind = sorted(range(len(self.lengths)), key=lambda i: (kind[i], self.lengths[i]))
        self._length_cols = _Offsets([self.lengths[i] for i in by_kind])
        self._length_values = np.array([self._unpack('<I', buf, self.lengths[i])[0] for i in by_kind], dtype='<u4')
        #: Derived offsets (e.g. every marker's id), built once per layout by their users.
        self.derived: dict[str, Any] = {}

    @staticmethod
    def _align(off: int, size: int) -> int:
        return 4 + ((off - 4 + size - 1) & ~(size - 1))

    def _count(self, off: int, path: str) -> tuple[int, int]:
        off = self._align(off, 4)
        self.lengths.append(off)
        self._length_paths.append(path)
        return self._unpack('<I', self.buf, off)[0], off + 4

    def _walk(self, msgtype: str, off: int, path: str) -> int:
        for name, desc in self.store.fielddefs[msgtype][1]:
            off = self._field(desc, off, f'{path}{name}')
        return off

    def _field(self, desc: Any, off: int, path: str) -> int:
        kind, arg = desc
        kind = int(kind)
        if kind == 1:  # base type
            typ = arg[0]
            if typ in ('string', 'wstring'):
                n, off = self._count(off, path)
                self.strings[path] = (off, n)
                return off + n
            size = _CDR_SIZES[typ]
            off = self._align(off, size)
            self.fields[path] = (off, typ)
            return off + size
        if kind == 2:  # a message type
            return self._walk(arg, off, path + '.')
        inner, length = arg
        if kind == 4:  # sequence
            length, off = self._count(off, path)
        if int(inner[0]) == 1 and inner[1][0] not in ('string', 'wstring'):
            size = _CDR_SIZES[inner[1][0]]
            off = self._align(off, size) if length else off
            self.sequences[path] = (off, length)
            return off + size * length
        for k in range(length):
            off = self._field(inner, off, f'{path}.{k}')
        return off

    def matches(self, rows: _Rows) -> np.ndarray:
        """Which of ``rows`` (messages of one byte length) have this message's length fields."""
        if rows.length != len(self.buf):
            return np.zeros(len(rows), dtype=bool)
        if not self.lengths:
            return np.ones(len(rows), dtype=bool)
        return np.all(rows.columns(self._length_cols, 'uint32') == self._length_values, axis=1)


class _Offsets:
    """Byte offsets of K fields of one type, as runs of equally spaced offsets (one strided read per run)."""

    def __init__(self, offsets: Sequence[int] | np.ndarray) -> None:
        self.offsets = np.asarray(offsets, dtype=np.int64)
        self.runs: list[tuple[int, int, int, int]] = []  # (first column, count, first offset, step)
        k, n = 0, self.offsets.size
        while k < n:
            j = k + 1
            step = int(self.offsets[j] - self.offsets[k]) if j < n else 0
            while j < n and step > 0 and self.offsets[j] - self.offsets[j - 1] == step:
                j += 1
            self.runs.append((k, j - k, int(self.offsets[k]), step))
            k = j
        self.low = int(self.offsets.min()) if n else 0
        self.high = int(self.offsets.max()) if n else 0
        self._blocks: dict[int, list[tuple]] = {}

    @property
    def size(self) -> int:
        return int(self.offsets.size)

    def blocks(self, itemsize: int) -> list[tuple]:
        """The runs as strided reads for scalars of ``itemsize`` bytes: runs of the same count and step whose
        first offsets are a whole number of scalars apart (the same field of every marker) are one
        read, ``('block', base, count, step, span, picks, columns)``: the view (count, span) from ``base``
        with strides (step, itemsize), ``picks`` of its last axis, into ``columns``; others are
        ``('run', first column, count, offset, step)``."""
        got = self._blocks.get(itemsize)
        if got is not None:
            return got
        by_shape: dict[tuple[int, int, int], list[tuple[int, int, int, int]]] = {}
        for run in self.runs:
            by_shape.setdefault((run[1], run[3], run[2] % itemsize), []).append(run)
        got = []
        for (count, step, _phase), runs in by_shape.items():
            if len(runs) < 2 or count < 2:
                got += [('run', *run) for run in runs]
                continue
            firsts = np.array([r[2] for r in runs], dtype=np.int64)
            base = int(firsts.min())
            picks = (firsts - base) // itemsize
            columns = (np.array([r[0] for r in runs])[None, :] + np.arange(count)[:, None]).ravel()
            got.append(('block', base, count, step, int(picks.max()) + 1, picks, columns))
        self._blocks[itemsize] = got
        return got


class _Rows:
    """M messages of L bytes each lying at equal distances in one buffer (a decompressed mcap chunk, or
    the messages joined): ``row(i) = buf[start + i * stride : ... + length]``. Fields are read through
    strided views of ``buf`` (:meth:`columns`), never copied message by message."""

    __slots__ = ('_array', 'buf', 'count', 'length', 'start', 'stride')

    def __init__(self, buf: bytes | np.ndarray, start: int, stride: int, count: int, length: int) -> None:
        if count and (start < 0 or start + (count - 1) * stride + length > len(buf) or stride < length):
            raise ValueError('messages outside their buffer')
        self.buf, self.start, self.stride, self.count, self.length = buf, start, stride, count, length
        self._array: np.ndarray | None = None

    @classmethod
    def joined(cls, blobs: Sequence[bytes | memoryview]) -> _Rows:
        """Messages of one length, copied into one buffer."""
        length = len(blobs[0]) if blobs else 0
        return cls(b''.join(blobs), 0, length, len(blobs), length)

    @property
    def array(self) -> np.ndarray:
        """(M, L) uint8 view of the messages."""
        if self._array is None:
            self._array = np.ndarray((self.count, self.length), dtype=np.uint8, buffer=self.buf, offset=self.start,
                                     strides=(self.stride, 1))
        return self._array

    def __len__(self) -> int:
        return self.count

    def first(self, i: int = 0) -> bytes:
        at = self.start + i * self.stride
        return bytes(self.buf[at:at + self.length])

    def subset(self, sel: np.ndarray) -> _Rows:
        """The rows ``sel`` (indices or a mask) as their own contiguous buffer."""
        picked = np.ascontiguousarray(self.array[sel])
        return _Rows(picked.reshape(-1), 0, self.length, len(picked), self.length)

    def columns(self, offsets: _Offsets | Sequence[int] | np.ndarray, typ: str) -> np.ndarray:
        """Scalars of type ``typ`` at every offset of ``offsets`` (K) in each message: (M, K).

        Every run of equally spaced offsets (the markers of a MarkerArray are) is one strided
        (unaligned) view of the buffer, copied once.
        """
        cols = offsets if isinstance(offsets, _Offsets) else _Offsets(offsets)
        dt = np.dtype(_CDR_DTYPES[typ])
        out = np.empty((self.count, cols.size), dtype=dt)
        if not self.count or not cols.size:
            return out
        for where, values in self._views(cols, dt):
            out[:, where] = values
        return out

    def column(self, off: int, typ: str) -> np.ndarray:
        return self.columns(_Offsets([off]), typ)[:, 0]

    def equal(self, offsets: _Offsets, typ: str, expected: np.ndarray) -> bool:
        """Whether every message holds ``expected`` (K) at ``offsets``: :meth:`columns` without building them."""
        if not offsets.size:
            return True
        return all((values == expected[where]).all()
                   for where, values in self._views(offsets, np.dtype(_CDR_DTYPES[typ])))

    def _views(self, offsets: _Offsets, dt: np.dtype) -> Iterator[tuple[slice | np.ndarray, np.ndarray]]:
        """(columns of ``offsets``, (M, k) values there) per block of :meth:`_Offsets.blocks`: a strided view of
        the buffer for a run of equally spaced offsets, the picked fields of a strided view otherwise."""
        if offsets.low < 0 or offsets.high + dt.itemsize > self.length:
            raise ValueError('field outside the message bytes')
        for read in offsets.blocks(dt.itemsize):
            if read[0] == 'run':
                _, first, count, off, step = read
                yield slice(first, first + count), np.ndarray(
                    (self.count, count), dtype=dt, buffer=self.buf, offset=self.start + off,
                    strides=(self.stride, step or dt.itemsize))
            else:
                _, base, count, step, span, picks, columns = read
                view = np.ndarray((self.count, count, span), dtype=dt, buffer=self.buf, offset=self.start + base,
                                  strides=(self.stride, step, dt.itemsize))
                yield columns, view[:, :, picks].reshape(self.count, -1)


#: Messages decoded together from rosbags' reader (sqlite3 bags; bounds the memory of a long bag's bytes).
LEAN_CHUNK = 2048
#: Field layouts remembered per topic and message length (bodies coming and going change a few lengths).
_LAYOUT_CACHE = 32


def _groups(rows: _Rows, store: Any, msgtype: str, known: list[_CdrLayout]
            ) -> Iterator[tuple[_CdrLayout, np.ndarray, _Rows]]:
    """(layout, row indices, those rows) for the groups of ``rows`` (messages of one byte length) that share
    every field offset. Layouts in ``known`` are tried first; new ones are added to it."""
    todo, sub = np.arange(len(rows)), rows
    for layout in known:
        same = layout.matches(sub)
        if same.all():
            yield layout, todo, sub
            return
        if same.any():
            yield layout, todo[same], sub.subset(same)
            todo, sub = todo[~same], sub.subset(~same)
    while todo.size:
        first = sub.first()
        if len(first) < 4 or first[:2] != b'\x00\x01':
            raise ValueError('not little-endian CDR')
        layout = _CdrLayout(store, msgtype, first)
        if len(known) < _LAYOUT_CACHE:
            known.append(layout)
        same = layout.matches(sub)
        if same.all():
            yield layout, todo, sub
            return
        yield layout, todo[same], sub.subset(same)
        todo, sub = todo[~same], sub.subset(~same)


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

    Indexed, chunked mcap bags are read a chunk at a time (:mod:`movement_common.mcap_chunks`): the
    rows lie in the decompressed chunk where the messages are at equal distances (one topic's messages
    of one length), else are a copy of just those messages. Other bags go through rosbags' reader,
    :data:`LEAN_CHUNK` messages at a time. The numbers are the messages' arrival order; the last item
    is ``(None, rank, None)`` with ``rank[number]`` the message's position in the bag's order.
    """
    from . import mcap_chunks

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
    from .mcap_chunks import ChunkError

    path = Path(path)
    reader = SkeletonBagReader(path, topics=topics, check=False)
    pieces: dict[int, list[_Piece]] = {}
    fallback: set[int] = set()
    rank = np.zeros(0, dtype=np.int64)
    try:
        conns = reader.connections
        known: dict[tuple[int, int], list[_CdrLayout]] = {}
        plans: dict[int, _MarkerPlan] = {}  # per topic, the last one used: most chunks need nothing else
        stores = {c.id: _store_for(c) for c in conns}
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
            t_ns = np.concatenate([p[3] for p in parts])[order]
            pos = np.concatenate([p[4] for p in parts])[order]
            conf = np.concatenate([p[5] for p in parts])[order]
            streams.append(BodyStream(conn.topic, body, layout, tuple(layout.joints[c] for c in cols), t_ns, pos, conf,
                                      layout.frame_id))
    return _bounded(streams, path)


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
    import warnings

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


def marker_array_message(frames: Sequence[SkeletonFrame], deleteall: bool = True) -> Any:
    """The Azure Kinect ROS driver's ``MarkerArray`` for the bodies of one instant (rosbags message).

    One SPHERE marker per joint, id = body_id * 100 + joint, positions in the layout's camera frame,
    after a DELETEALL marker as the driver sends; the first frame's stamp and frame id.
    """
    store = typestore()
    T = store.types
    sec, nsec = divmod(int(frames[0].stamp_ns), 1_000_000_000)
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                      frame_id=frames[0].frame_id or frames[0].layout.frame_id)

    def marker(mid: int, pos: Sequence[float], action: int = 0) -> Any:
        return T['visualization_msgs/msg/Marker'](
            header=header, ns='', id=mid, type=2, action=action,
            pose=T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=float(pos[0]), y=float(pos[1]),
                                                                                   z=float(pos[2])),
                                             orientation=T['geometry_msgs/msg/Quaternion'](x=0, y=0, z=0, w=1)),
            scale=T['geometry_msgs/msg/Vector3'](x=0.05, y=0.05, z=0.05),
            color=T['std_msgs/msg/ColorRGBA'](r=0.0, g=0.5, b=1.0, a=1.0),
            lifetime=T['builtin_interfaces/msg/Duration'](sec=0, nanosec=250_000_000), frame_locked=False,
            points=[], colors=[], texture_resource='',
            texture=T['sensor_msgs/msg/CompressedImage'](header=header, format='', data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text='', mesh_resource='',
            mesh_file=T['visualization_msgs/msg/MeshFile'](filename='', data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    markers = [marker(0, (0.0, 0.0, 0.0), action=_MARKER_DELETEALL)] if deleteall else []
    for f in frames:
        markers += [marker(f.body_id * 100 + j, p) for j, p in enumerate(f.positions)]
    return T[MARKER_ARRAY_TYPE](markers=markers)


def write_marker_bag(path: str | os.PathLike, instants: Iterable[Sequence[SkeletonFrame]],
                     topic: str = f'/{AZURE_TOPIC_NAME}', storage: str = 'mcap',
                     files: Mapping[str, str] | None = None) -> int:
    """A bag as the Azure Kinect driver records it: one ``MarkerArray`` per instant with every body seen then.

    Fast for long synthesised recordings: one message per set of bodies is serialised by rosbags;
    the others are that message's bytes with their stamps and positions written in (the field
    offsets of :class:`_CdrLayout`). Written atomically like :class:`SkeletonBagWriter`; ``files``
    (e.g. ``tags.xml``) are stored in the bag directory. Returns the number of messages.
    """
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

    path = Path(path)
    store = typestore()
    tmp = staging_dir(path)
    templates: dict[tuple, tuple[bytearray, list, list]] = {}
    count = 0
    try:
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        writer = Writer(tmp / path.name, version=9, storage_plugin=plugin)
        if storage == 'mcap':
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        conn = writer.add_connection(topic, MARKER_ARRAY_TYPE, typestore=store)
        for frames in instants:
            if not frames:
                continue
            key = tuple((f.body_id, f.layout.n_joints) for f in frames)
            if key not in templates:
                raw = bytes(store.serialize_cdr(marker_array_message(frames), MARKER_ARRAY_TYPE))
                lay = _CdrLayout(store, MARKER_ARRAY_TYPE, raw)
                k = sum(f.layout.n_joints for f in frames) + 1
                stamps = [(lay.fields[f'markers.{i}.header.stamp.sec'][0],
                           lay.fields[f'markers.{i}.header.stamp.nanosec'][0]) for i in range(k)]
                pos = [lay.fields[f'markers.{i}.pose.position.x'][0] for i in range(1, k)]
                templates[key] = (bytearray(raw), stamps, pos)
            buf, stamps, pos = templates[key]
            sec, nsec = divmod(int(frames[0].stamp_ns), 1_000_000_000)
            stamp = np.array([sec], '<i4').tobytes() + np.array([nsec], '<u4').tobytes()
            for a, _b in stamps:
                buf[a:a + 8] = stamp  # sec then nanosec, adjacent
            xyz = np.concatenate([np.asarray(f.positions, '<f8') for f in frames])
            for off, p in zip(pos, xyz, strict=True):
                buf[off:off + 24] = p.tobytes()
            writer.write(conn, int(frames[0].stamp_ns), bytes(buf))
            count += 1
        writer.close()
        for name, text in (files or {}).items():
            (tmp / path.name / name).write_text(text, encoding='utf-8')
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp / path.name, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return count
