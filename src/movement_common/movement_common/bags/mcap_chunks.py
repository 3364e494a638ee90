"""The message records of a rosbag2 mcap bag, a chunk at a time, without one Python object per message.

Why: rosbags' reader gives each message as its own ``bytes`` (a copy out of the decompressed chunk,
a ``BytesIO`` and a named tuple per message, a sort and a heap merge): for the Azure Kinect driver's
15 kB MarkerArray messages that is most of the cost of reading a bag. Here each chunk is read and
decompressed once, with rosbags' own checks (its ``decompress``: codec, uncompressed size, CRC), its
message records are located in the decompressed buffer, and the caller gets the buffer with the
offsets, lengths and log times of its messages (NumPy arrays), in the order rosbags yields them.

Only the reading of indexed, chunked mcap files is done here; anything else (sqlite3, unchunked or
per-message compressed bags) is for rosbags' reader (:func:`chunked_storages` says which).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

_OP_MESSAGE, _OP_CHUNK = 0x05, 0x06
#: Message record after its opcode and length: channel id (u16), sequence (u32), log time, publish time (u64).
_MESSAGE_HEADER = 22


class ChunkError(ValueError):
    """A chunk that cannot be read (truncated, corrupt, an unknown codec); the text says which and where."""


@dataclass
class ChunkMessages:
    """The messages of one connection in one chunk: ``data[offset[i]:offset[i] + length[i]]`` is message i.

    ``arrival`` numbers every message read, in the order read; :meth:`MessageOrder.rank` turns those
    numbers into the bag's message order (that of rosbags' ``messages()``).
    """

    conn: Any
    data: np.ndarray
    offset: np.ndarray
    length: np.ndarray
    log_time: np.ndarray
    arrival: np.ndarray


class MessageOrder:
    """The sort keys of the messages :func:`chunk_messages` read, for rosbags' message order afterwards
    (storage files one after the other; within a file by log time, ties by chunk position, then by
    position in the chunk: its heap merge of the chunks, each sorted by log time)."""

    def __init__(self) -> None:
        self._keys: list[tuple[int, np.ndarray, int]] = []
        self.count = 0

    def add(self, storage: int, log_time: np.ndarray, chunk_offset: int) -> np.ndarray:
        """Arrival numbers for the next ``log_time.size`` messages."""
        self._keys.append((storage, log_time, chunk_offset))
        first, self.count = self.count, self.count + log_time.size
        return np.arange(first, self.count, dtype=np.int64)

    def rank(self) -> np.ndarray:
        """``rank[arrival]``: each message's position in rosbags' order."""
        if not self._keys:
            return np.zeros(0, dtype=np.int64)
        t = np.concatenate([k[1] for k in self._keys])
        storage = np.concatenate([np.full(k[1].size, k[0], dtype=np.int64) for k in self._keys])
        chunk = np.concatenate([np.full(k[1].size, k[2], dtype=np.int64) for k in self._keys])
        rank = np.empty(t.size, dtype=np.int64)
        rank[np.lexsort((np.arange(t.size), chunk, t, storage))] = np.arange(t.size)
        return rank


def chunked_storages(reader: Any) -> bool:
    """Whether every storage file of an open rosbags ``DirectoryReader`` is an indexed, chunked mcap file
    whose messages are not compressed one by one (what :func:`chunk_messages` reads)."""
    from rosbags.rosbag2.storage_mcap import McapReader

    if getattr(reader.metadata, 'compression_mode', '') == 'message':
        return False
    return all(isinstance(s, McapReader) and s.chunks and s.bio is not None for s in reader.storages)


def chunk_messages(reader: Any, connections: Sequence[Any], order: MessageOrder) -> Iterator[ChunkMessages]:
    """Every message of ``connections`` in an open ``DirectoryReader`` (see :func:`chunked_storages`),
    one :class:`ChunkMessages` per chunk and connection, chunk after chunk (only one chunk's bytes are
    held at a time by this generator); ``order`` collects what sorts them as rosbags would."""
    for index, storage in enumerate(reader.storages):
        # rosbags' own mapping of a storage file's channels to the bag's connections.
        connmap = {x.id: conn for x in storage.connections
                   for conn in [next((y for y in connections if y.topic == x.topic and y.msgtype == x.msgtype
                                      and y.ext == x.ext and (not x.digest or not y.digest or y.digest == x.digest)),
                                     None)] if conn is not None}
        for chunk in storage.chunks:
            if not any(chunk.channel_count.get(cid, 0) for cid in connmap):
                continue
            data = _read_chunk(storage, chunk)
            channel, offset, length, log_time = _records(data, storage.path.name, chunk.chunk_start_offset)
            outside = (log_time < chunk.message_start_time) | (log_time > chunk.message_end_time)
            if outside.any():  # rosbags would drop them without a word: a narrowed index must not lose messages
                first = int(np.flatnonzero(outside)[0])
                raise ChunkError(f'{storage.path.name}: chunk at byte {chunk.chunk_start_offset}: '
                                 f'{int(outside.sum())} of {outside.size} messages lie outside the time range its '
                                 f'index declares ({chunk.message_start_time} to {chunk.message_end_time} ns; the '
                                 f'first at {int(log_time[first])} ns): the index is wrong, re-index the file')
            sort = np.argsort(log_time, kind='stable')  # rosbags sorts each chunk's messages by log time
            for cid, conn in connmap.items():
                sel = sort[channel[sort] == cid]
                if sel.size:
                    yield ChunkMessages(conn, data, offset[sel], length[sel], log_time[sel],
                                        order.add(index, log_time[sel], chunk.chunk_start_offset))


def _read_chunk(storage: Any, chunk: Any) -> np.ndarray:
    """The decompressed bytes of one chunk record, checked by rosbags' ``decompress`` (size, CRC)."""
    where = f'{storage.path.name}: chunk at byte {chunk.chunk_start_offset}'
    bio = storage.bio
    bio.seek(chunk.chunk_start_offset)
    record = bio.read(chunk.chunk_length)
    head = 9 + 28
    if len(record) != chunk.chunk_length or len(record) < head + 4:
        raise ChunkError(f'{where}: truncated ({len(record)} of {chunk.chunk_length} bytes)')
    op, size, _start, _end, uncompressed, crc, name_len = struct.unpack_from('<BQqqQII', record, 0)
    codec_end = head + 4 + name_len
    if op != _OP_CHUNK or size + 9 != chunk.chunk_length or codec_end + 8 > len(record):
        raise ChunkError(f'{where}: not the chunk record the index describes')
    codec = record[head + 4:codec_end].decode('utf-8', 'replace')
    (compressed,) = struct.unpack_from('<Q', record, codec_end)
    if codec != chunk.compression or codec_end + 8 + compressed > len(record):
        raise ChunkError(f'{where}: compressed data exceeds its chunk record')
    return np.frombuffer(_decompress(record[codec_end + 8:codec_end + 8 + compressed], codec, uncompressed, crc,
                                     where), dtype=np.uint8)


#: Largest chunk decompressed (its declared uncompressed size): rosbag2 writes chunks of about 1 MB. A chunk
#: declaring more is refused before anything is allocated, and no chunk ever yields more than it declares.
MAX_CHUNK_BYTES = 256 << 20


def _decompressor(codec: str) -> Any:
    if codec == 'zstd':
        from rosbags.rosbag2.storage_mcap import zstd  # the zstd rosbags reads with (3.14's, else backports')

        return zstd.ZstdDecompressor()
    if codec == 'lz4':
        from lz4.frame import LZ4FrameDecompressor

        return LZ4FrameDecompressor()
    raise ChunkError(f'unsupported chunk compression {codec!r}')


def bounded_decompress(data: bytes, codec: str, size: int, where: str = 'chunk') -> bytes:
    """``data`` decompressed with ``codec`` ('' none, 'zstd', 'lz4'), at most the ``size`` bytes it declares: a
    declared size over :data:`MAX_CHUNK_BYTES` is refused before any work, and decompression stops one byte past
    ``size`` (a decompression bomb of a 146 kB bag once took 4.25 GB before its size was compared).
    :class:`ChunkError` naming ``where`` for either, and for truncated or corrupt data."""
    if not 0 <= size <= MAX_CHUNK_BYTES:
        raise ChunkError(f'{where}: declares {size} uncompressed bytes, more than a chunk holds '
                         f'(at most {MAX_CHUNK_BYTES})')
    if codec == '':
        if len(data) > size:
            raise ChunkError(f'{where}: holds {len(data)} bytes, more than the {size} bytes it declares')
        return bytes(data)
    pieces, got, rest = [], 0, bytes(data)
    try:
        while rest:  # a chunk may hold several frames one after the other
            dec = _decompressor(codec)
            piece = dec.decompress(rest, max_length=size + 1 - got)
            got += len(piece)
            pieces.append(piece)
            if got > size:
                raise ChunkError(f'{where}: decompresses to more than the {size} bytes it declares')
            if not dec.eof:
                raise ChunkError(f'{where}: compressed data cut off ({codec})')
            rest = dec.unused_data
    except ChunkError:
        raise
    except Exception as exc:
        raise ChunkError(f'{where}: cannot decompress ({codec}): {str(exc).strip() or type(exc).__name__}') from None
    return b''.join(pieces)


def install_bounded_decompressors() -> None:
    """Make rosbags' own chunk decompression (its reader's ``DECOMPRESSORS``, used when it reads a bag itself)
    bounded the same way: by the declared size and :data:`MAX_CHUNK_BYTES`. Idempotent."""
    from rosbags.rosbag2 import storage_mcap

    table = storage_mcap.DECOMPRESSORS
    for codec in ('zstd', 'lz4'):
        if codec in table and not getattr(table[codec], 'bounded', False):
            def bounded(data: bytes, size: int, codec: str = codec) -> bytes:
                return bounded_decompress(data, codec, size)

            bounded.bounded = True  # type: ignore[attr-defined]
            table[codec] = bounded


def check_chunk_index(storage: Any, file_size: int) -> None:
    """The chunk index of an open rosbags ``McapReader`` against its file, before any chunk is read: every chunk
    lies within the file, its compressed data within its record, and declares at most :data:`MAX_CHUNK_BYTES`
    (a forged index must not make a reader allocate what the file cannot hold)."""
    name = storage.path.name
    for chunk in getattr(storage, 'chunks', None) or []:
        where = f'{name}: chunk at byte {chunk.chunk_start_offset}'
        if not (0 <= chunk.chunk_start_offset and 0 <= chunk.chunk_length
                and chunk.chunk_start_offset + chunk.chunk_length <= file_size):
            raise ChunkError(f'{where}: its index says {chunk.chunk_length} bytes, past the end of the file '
                             f'({file_size} bytes)')
        if not 0 <= chunk.compressed_size <= chunk.chunk_length:
            raise ChunkError(f'{where}: {chunk.compressed_size} compressed bytes in a record of {chunk.chunk_length}')
        if not 0 <= chunk.uncompressed_size <= MAX_CHUNK_BYTES:
            raise ChunkError(f'{where}: declares {chunk.uncompressed_size} uncompressed bytes, more than a chunk '
                             f'holds (at most {MAX_CHUNK_BYTES})')
        if chunk.message_end_time < chunk.message_start_time:
            raise ChunkError(f'{where}: its index ends ({chunk.message_end_time}) before it starts '
                             f'({chunk.message_start_time})')
        bio = getattr(storage, 'bio', None)
        if bio is not None:  # the record's own time range: an index narrowed alone would make rosbags drop messages
            bio.seek(chunk.chunk_start_offset)
            head = bio.read(25)
            if len(head) == 25:
                op, _size, start, end = struct.unpack('<BQqq', head)
                if op == _OP_CHUNK and (start, end) != (chunk.message_start_time, chunk.message_end_time):
                    raise ChunkError(f'{where}: its index says messages from {chunk.message_start_time} to '
                                     f'{chunk.message_end_time} ns, the chunk itself {start} to {end}: the index is '
                                     'wrong, re-index the file')


def _decompress(data: bytes, codec: str, size: int, crc: int, where: str) -> bytes:
    """rosbags' ``decompress`` (its codecs; the uncompressed size and the CRC checked), bounded by
    :func:`bounded_decompress`, with a CRC-32 that runs at memory speed: zlib's costs as much as the zstd
    decompression itself on 15 kB MarkerArray messages."""
    if codec not in ('', 'zstd', 'lz4'):
        raise ChunkError(f'{where}: unsupported chunk compression {codec!r}')
    raw = bounded_decompress(data, codec, size, where)
    if len(raw) != size:
        raise ChunkError(f'{where}: {len(raw)} bytes decompressed, the chunk says {size}')
    if crc and _crc32(raw) != crc:
        raise ChunkError(f'{where}: CRC mismatch, the chunk is corrupt')
    return raw


def _crc32(data: bytes) -> int:
    try:
        from zlib_ng.zlib_ng import crc32  # zlib's CRC-32 with SIMD (ros2_ws/requirements.txt)
    except ImportError:  # a platform without its wheel: the same value, slower
        from zlib import crc32
    return crc32(data)


def _records(data: np.ndarray, name: str, chunk_offset: int) -> tuple[np.ndarray, ...]:
    """(channel id, data offset, data length, log time) of every message record of a decompressed chunk."""
    n = data.size
    buf = data.data
    # The usual chunk: nothing but message records of one size, so their offsets are known in advance.
    if n >= 9 + _MESSAGE_HEADER:
        op, size = struct.unpack_from('<BQ', buf, 0)
        step = 9 + size
        if op == _OP_MESSAGE and size >= _MESSAGE_HEADER and n % step == 0:
            starts = np.arange(0, n, step, dtype=np.int64)
            head = np.ndarray((starts.size,), dtype=np.dtype([('op', 'u1'), ('size', '<u8'), ('channel', '<u2'),
                                                              ('seq', '<u4'), ('log', '<i8')]),
                              buffer=buf, offset=0, strides=(step,))
            if np.all(head['op'] == _OP_MESSAGE) and np.all(head['size'] == size):
                return (head['channel'].astype(np.int64), starts + 9 + _MESSAGE_HEADER,
                        np.full(starts.size, size - _MESSAGE_HEADER, dtype=np.int64), head['log'].astype(np.int64))
    channel, offset, length, log_time = [], [], [], []
    unpack = struct.unpack_from
    pos = 0
    while pos < n:
        if pos + 9 > n:
            raise ChunkError(f'{name}: chunk at byte {chunk_offset}: record at {pos} cut off')
        op, size = unpack('<BQ', buf, pos)
        body = pos + 9
        if body + size > n:
            raise ChunkError(f'{name}: chunk at byte {chunk_offset}: record at {pos} runs past the chunk')
        if op == _OP_MESSAGE:
            if size < _MESSAGE_HEADER:
                raise ChunkError(f'{name}: chunk at byte {chunk_offset}: message record of {size} bytes')
            cid, _seq, log = unpack('<HIq', buf, body)
            channel.append(cid)
            offset.append(body + _MESSAGE_HEADER)
            length.append(size - _MESSAGE_HEADER)
            log_time.append(log)
        pos = body + size
    return (np.array(channel, dtype=np.int64), np.array(offset, dtype=np.int64),
            np.array(length, dtype=np.int64), np.array(log_time, dtype=np.int64))
