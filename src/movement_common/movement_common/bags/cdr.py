"""A private CDR decoder: only the fields the detector needs, straight from the serialized bytes, in bulk."""

from __future__ import annotations

import re
import struct
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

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
