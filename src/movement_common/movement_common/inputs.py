"""The one way this project opens an input file it did not write: a regular file only, with a size bound.

Bag metadata, tag files, trajectory CSVs and model files come from users and from other machines. A FIFO
would block ``open()`` for ever, a device (``/dev/zero``) never ends, a directory is no file; so the path is
opened without blocking, judged on the open descriptor (no window between a ``stat`` and the ``open`` in which
the path could be swapped), and only then read. :func:`read_text_bounded` also never reads more than its bound
plus one byte, whatever the file grows to while it is read.
"""

from __future__ import annotations

import json
import os
import re
import stat
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

#: Longest time span accepted from a file: a recording's (first to last frame of one body) and a tag's. A week;
#: one far-future stamp in a bag otherwise makes an "hour" of 215 235 h, and a tag editor overview of gigabytes.
MAX_SPAN_S = 7 * 24 * 3600.0


class NotARegularFile(OSError):
    """The path is a directory, FIFO, socket or device."""


#: Longest line of a CSV file read (characters): a Kinect v2 row is about 2 kB. Checked before the line is split,
#: so one 60 MB line never becomes millions of cell strings (1.5 GB) before its width is looked at.
MAX_CSV_LINE = 1 << 20


class LineTooLong(ValueError):
    """A line of a text file longer than its reader accepts; ``line`` is its number (1-based)."""

    def __init__(self, line: int, limit: int):
        super().__init__(f'line {line} is longer than {limit} characters')
        self.line, self.limit = line, limit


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
    return _read_bounded(path, limit).decode(encoding)


def read_text_as(path: str | os.PathLike, limit: int, error: type[Exception], what: str, missing: str = '',
                 encoding: str = 'utf-8-sig') -> str:
    """:func:`read_text_bounded`, its failures as one ``error`` naming ``path``: the loaders of the project's own
    small files (tag files, sources files) say the same things the same way. ``what`` is the file's kind ("a tag
    file"); ``missing``, if given, what an absent file is (else it cannot be read, as any OSError)."""
    try:
        return read_text_bounded(path, limit, encoding=encoding)
    except NotARegularFile:
        raise error(f'{path}: not a regular file') from None
    except FileTooLarge as exc:
        raise error(f'{path}: {exc.size} bytes, more than {what} holds ({limit})') from None
    except FileNotFoundError as exc:
        raise error(f'{path}: {missing}' if missing else f'{path}: cannot read: {exc}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f'{path}: cannot read: {exc}') from None


def _read_bounded(path: str | os.PathLike, limit: int) -> bytes:
    """At most ``limit`` bytes of a regular file; a buffer of the file's size, not of the bound, is allocated
    (``read(limit + 1)`` would take the whole bound, 64 MiB for a tag file, whatever the file holds)."""
    with open_regular(path) as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > limit:
            raise FileTooLarge(Path(path), size, limit)
        data = fh.read(size + 1)
        if len(data) > size:  # it grew while being read: on to the bound, no further
            data += fh.read(limit + 1 - len(data))
    if len(data) > limit:
        raise FileTooLarge(Path(path), len(data), limit)
    return data


def bounded_lines(fh: Iterable[str] | IO[str], limit: int = MAX_CSV_LINE) -> Iterator[str]:
    """The lines of a text file object (for ``csv.reader``), each read at most ``limit + 1`` characters at a time:
    :class:`LineTooLong` for the first longer one, before anything splits it."""
    readline = getattr(fh, 'readline', None)
    if readline is None:
        source = iter(fh)

        def readline(_n: int) -> str:
            return next(source, '')
    number = 0
    while True:
        line = readline(limit + 1)
        if not line:
            return
        number += 1
        if len(line) > limit and not (len(line) == limit + 1 and line.endswith('\n')):
            raise LineTooLong(number, limit)
        yield line


def read_bytes_bounded(path: str | os.PathLike, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; :class:`FileTooLarge` past it (never more than
    ``limit + 1`` bytes are read), :class:`NotARegularFile`, ``FileNotFoundError``/``OSError``."""
    return _read_bounded(path, limit)


def check_regular(path: str | os.PathLike) -> int:
    """Raise :class:`NotARegularFile` (or ``OSError``) unless ``path`` opens as a regular file; its size.

    For paths handed to a library that opens them itself (rosbags' storage files): a FIFO there would block
    its ``open()`` for ever and a ``/dev/zero`` link would be read without end."""
    with open_regular(path) as fh:
        return os.fstat(fh.fileno()).st_size


def read_json_bounded(path: str | os.PathLike, limit: int) -> object:
    """A JSON document of a regular file of at most ``limit`` bytes (nesting bounded by
    :func:`check_json_nesting`); ``ValueError`` (bad JSON, too deep), :class:`FileTooLarge`,
    :class:`NotARegularFile`, ``OSError``."""
    text = read_text_bounded(path, limit)
    check_json_nesting(text, MAX_JSON_DEPTH)
    return json.loads(text)


#: Deepest nesting of arrays and objects accepted in a JSON document read from a file or a request.
MAX_JSON_DEPTH = 32


def json_depth(text: str) -> int:
    """The deepest nesting of JSON arrays and objects in ``text``, brackets inside strings not counted.

    One pass over the text, linear whatever it holds: a regular expression for strings that backtracks
    (``"(?:[^"\\]|\\.)*"`` on a body of escaped quotes) takes time quadratic in its length."""
    depth = deepest = 0
    in_string = False
    # Only the characters that change the state matter; the rest are skipped a run at a time (one character class).
    i, n = 0, len(text)
    while i < n:
        if in_string:
            j = _next_of(text, i, '"\\')
            if j < 0:
                break
            if text[j] == '\\':
                i = j + 2
                continue
            in_string, i = False, j + 1
            continue
        j = _next_of(text, i, '"[]{}')
        if j < 0:
            break
        c = text[j]
        if c == '"':
            in_string = True
        elif c in '[{':
            depth += 1
            deepest = max(deepest, depth)
        else:
            depth -= 1
        i = j + 1
    return deepest


def _next_of(text: str, start: int, chars: str) -> int:
    """Index of the first of ``chars`` at or after ``start`` (-1: none); linear in the distance scanned."""
    m = _CHAR_CLASSES[chars].search(text, start)
    return m.start() if m else -1


def check_json_nesting(text: str, limit: int = MAX_JSON_DEPTH) -> None:
    """``ValueError`` when JSON ``text`` nests deeper than ``limit`` (json's parser would recurse until it fails)."""
    if json_depth(text) > limit:
        raise ValueError(f'JSON nested deeper than {limit} levels')


_CHAR_CLASSES = {chars: re.compile('[' + re.escape(chars) + ']') for chars in ('"\\', '"[]{}')}
