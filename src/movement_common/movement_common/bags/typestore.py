"""The rosbags typestore with this project's messages (from the ``.msg`` files of ``movement_interfaces``)."""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import Any

from .metadata import BagError

SKELETON_TYPE = 'movement_interfaces/msg/Skeleton'
MARKER_ARRAY_TYPE = 'visualization_msgs/msg/MarkerArray'
INTERFACE_TYPES = ('ClassHypothesis', 'Skeleton', 'Recognition', 'MotionSample', 'MovementSegment',
                   'LetterEvent')  # dependency order
# --- message types -------------------------------------------------------------------------------------

def interface_msg_dir() -> Path:
    """Where the ``movement_interfaces`` ``.msg`` files are: an installed prefix, else the source tree."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        d = Path(prefix) / 'share' / 'movement_interfaces' / 'msg'
        if (d / 'Skeleton.msg').is_file():
            return d
    d = Path(__file__).resolve().parents[3] / 'movement_interfaces' / 'msg'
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


def _foreign_store(msgtype: str, msgdef: str) -> Any:
    store = _definition_store(msgtype, msgdef)
    return typestore() if store is None else store


@functools.lru_cache(maxsize=16)
def _definition_store(msgtype: str, msgdef: str) -> Any:
    """A typestore of just ``msgtype`` and the types it uses, from a bag's own message definition; None when the
    definition does not parse."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_msg(msgdef, msgtype))
    except Exception:
        return None
    return store


def layout_store_for(conn: Any) -> Any:
    """A store whose field definitions of ``conn``'s type are those :func:`_store_for` gives, for locating fields
    in the raw bytes: the bag's own definition when it hashes to the bag's type hash (the same type, so the same
    fields; building it is a fifth of loading the typestore of every ROS 2 message, 0.16 s, which a bag of
    MarkerArray messages then never needs), else :func:`_store_for`'s."""
    msgdef = getattr(conn, 'msgdef', None)
    return _layout_store_for_type(conn.msgtype, getattr(conn, 'digest', '') or '', msgdef.data if msgdef else '')


@functools.lru_cache(maxsize=64)
def _layout_store_for_type(msgtype: str, digest: str, msgdef: str) -> Any:
    if digest.startswith('RIHS01_') and msgdef:
        own = _definition_store(msgtype, msgdef)
        try:
            if own is not None and own.hash_rihs01(msgtype) == digest:
                return own
        except Exception:  # a definition that parses but cannot be hashed: as if it did not parse
            pass
    return _store_for_type(msgtype, digest, msgdef)
