"""The one way this project opens an input file it did not write: a regular file only, with a size bound.

Bag metadata, tag files, trajectory CSVs and model files come from users and from other machines. A FIFO
would block ``open()`` for ever, a device (``/dev/zero``) never ends, a directory is no file; so the path is
opened without blocking, judged on the open descriptor (no window between a ``stat`` and the ``open`` in which
the path could be swapped), and only then read. :func:`read_text_bounded` also never reads more than its bound
plus one byte, whatever the file grows to while it is read.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import IO


class NotARegularFile(OSError):
    """The path is a directory, FIFO, socket or device."""


class FileTooLarge(ValueError):
    """The file holds more than the reader accepts; ``size`` is what it holds (at least the bound plus one)."""

    def __init__(self, path: Path, size: int, limit: int):
        super().__init__(f'{path}: {size} bytes, more than {limit}')
        self.size, self.limit = size, limit


def open_regular(path: str | os.PathLike, mode: str = 'rb', encoding: str | None = None,
                 newline: str | None = None) -> IO:
    """``path`` opened for reading if it is a regular file (symlinks followed); else :class:`NotARegularFile`.
    ``FileNotFoundError`` and other ``OSError`` as ``open()`` raises them."""
    if mode not in ('r', 'rb'):
        raise ValueError(f'open_regular reads only (mode r or rb), not {mode!r}')
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise NotARegularFile(f'{path}: not a regular file')
        os.set_blocking(fd, True)
        return os.fdopen(fd, mode, encoding=encoding, newline=newline)
    except BaseException:
        os.close(fd)
        raise


def read_text_bounded(path: str | os.PathLike, limit: int, encoding: str = 'utf-8') -> str:
    """The text of a regular file of at most ``limit`` bytes; :class:`FileTooLarge` past it,
    :class:`NotARegularFile`, ``FileNotFoundError``/``OSError``, ``UnicodeDecodeError``."""
    with open_regular(path) as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > limit:
            raise FileTooLarge(Path(path), size, limit)
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise FileTooLarge(Path(path), len(data), limit)
    return data.decode(encoding)
