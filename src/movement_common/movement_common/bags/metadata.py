"""A bag's ``metadata.yaml`` read safely, its names and limits, and the bag errors."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from ..inputs import FileTooLarge, NotARegularFile, read_text_bounded

DEFAULT_TOPIC = '/skeleton'
#: Last name segment of the Azure Kinect ROS driver's body topic.
AZURE_TOPIC_NAME = 'body_tracking_data'
STORAGES = ('mcap', 'sqlite3')
#: Names of the files of tags stored inside a bag directory (see :mod:`movement_common.tags`).
TAG_FILES = ('tags.xml', 'tags.csv')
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

#: Storage files of a rosbag2 bag (the mcap and sqlite3 plugins).
STORAGE_SUFFIXES = ('.mcap', '.db3')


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


def is_bag_dir(path: Path) -> bool:
    """A directory that is a bag: its ``metadata.yaml``, or storage files without one (a bag whose metadata was
    lost or never written). The one rule of Autotag's search and of what the writer may replace."""
    try:
        if (path / 'metadata.yaml').is_file():
            return True
        return path.is_dir() and any(f.suffix in STORAGE_SUFFIXES for f in path.iterdir())
    except OSError:
        return False
