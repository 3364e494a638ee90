"""Writing skeleton frames to a new bag (mcap or sqlite3), staged and moved into place when complete."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..outputs import OutputError, check_output_dir, discard_staging, replace_dir, staging_dir, write_text
from .frames import SkeletonFrame, serialize_skeleton
from .metadata import DEFAULT_TOPIC, STORAGE_SUFFIXES, STORAGES, TAG_FILES, BagError, check_topic_name, is_bag_dir
from .typestore import SKELETON_TYPE, typestore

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
        if self.path.exists() and not is_bag_dir(self.path):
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

        plugin = StoragePlugin.MCAP if self.storage == 'mcap' else StoragePlugin.SQLITE3
        try:
            # Inside the try: a SIGTERM between the staging directory's creation and the first write must
            # remove it too (__exit__ does not run when __enter__ raises).
            self._tmp_parent = staging_dir(self.path)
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
        if Path(name).name != name or name in ('metadata.yaml',) or name.endswith(STORAGE_SUFFIXES):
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
                replace_dir(staged, self.path, is_bag_dir, 'bag')
            except OutputError as exc:
                raise BagError(str(exc)) from None
        finally:
            self._cleanup()

    def _cleanup(self) -> None:
        if self._tmp_parent is not None:
            discard_staging(self._tmp_parent)
            self._tmp_parent = None


def find_tag_file(bag: str | os.PathLike) -> Path | None:
    """The tag file stored with a bag (``tags.xml``, else ``tags.csv`` inside its directory), if any."""
    for name in TAG_FILES:
        p = Path(bag) / name
        if p.is_file():
            return p
    return None
