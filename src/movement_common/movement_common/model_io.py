"""One safe model file format for every recognizer: a NumPy ``.npz`` archive without pickles.

The archive holds plain numeric arrays (the learned parameters) and one
``__meta__`` entry: UTF-8 JSON with a magic string, the format version, the
recognizer kind, its configuration, the class names and a training summary.
Loading never runs code and is bounded: every archive member's declared size
and every array header's shape and dtype are checked against each other and
against the file's own size before anything is allocated, only numeric (and
text) dtypes are accepted, non-finite parameters are refused, and every
decompression or format error becomes one :class:`ModelFileError` naming the
file.
"""

from __future__ import annotations

import json
import math
import os
import struct
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from .inputs import NotARegularFile, open_regular
from .outputs import write_with
from .tags import label_problem

MAGIC = 'movrec-model'
FORMAT_VERSION = 1
_META = '__meta__'


class ModelFileError(ValueError):
    """A model file that is missing, truncated, foreign, of a newer format or inconsistent."""


@dataclass
class ModelFile:
    kind: str
    config: dict
    class_names: list[str]
    arrays: dict[str, np.ndarray]
    summary: dict = field(default_factory=dict)
    format_version: int = FORMAT_VERSION


#: Uncompressed data a model file may hold: at most this many bytes per byte of file beyond
#: :data:`MODEL_SIZE_FLOOR` (deflate of real parameters gains a few times, not 64), never more than
#: :data:`MODEL_SIZE_LIMIT`. A crafted small file that declares gigabytes is refused before reading.
MODEL_EXPANSION_LIMIT = 64
MODEL_SIZE_FLOOR = 64 << 20
MODEL_SIZE_LIMIT = 1 << 30
MAX_MEMBERS = 4096
MAX_META_BYTES = 16 << 20
#: Array dtypes a model file may hold: booleans, integers, floats, complex, fixed-width text.
ARRAY_KINDS = 'biufcUS'
_HEADER_ERRORS = (ValueError, SyntaxError, tokenize.TokenError, TypeError, KeyError, RecursionError,
                  UnicodeDecodeError, struct.error, EOFError, MemoryError, OverflowError)


def save_model(path: str | os.PathLike, model: ModelFile) -> Path:
    """Write through :mod:`movement_common.outputs` (checked path, temporary file, rename), so a crash never
    leaves half a model and a symlink or device at ``path`` is refused, not replaced."""
    path = Path(path)
    meta = {
        'magic': MAGIC,
        'format_version': FORMAT_VERSION,
        'kind': model.kind,
        'config': model.config,
        'class_names': list(model.class_names),
        'summary': model.summary,
        'arrays': sorted(model.arrays),
    }
    for name, arr in model.arrays.items():
        a = np.asarray(arr)
        if name == _META or a.dtype.kind not in ARRAY_KINDS:
            raise ValueError(f'array {name!r} cannot be stored (reserved name or dtype {a.dtype})')
        if a.dtype.kind in 'fc' and not np.isfinite(a).all():
            raise ValueError(f'array {name!r} holds NaN or infinite values; refusing to save a broken model')
    payload = {name: np.asarray(arr) for name, arr in model.arrays.items()}
    payload[_META] = np.frombuffer(json.dumps(meta, sort_keys=True, allow_nan=False).encode('utf-8'),
                                   dtype=np.uint8)
    return write_with(path, lambda fh: np.savez_compressed(fh, **payload), what='model file')


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, where: str) -> np.ndarray:
    """One ``.npy`` member, its header checked against the member's declared size before allocating."""
    with zf.open(info) as fh:
        try:
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
            else:
                raise ValueError(f'.npy format version {version} not supported')
        except _HEADER_ERRORS as exc:
            raise ModelFileError(f'{where}: damaged array header ({type(exc).__name__}: {exc})') from None
        if dtype.hasobject or dtype.kind not in ARRAY_KINDS or dtype.itemsize == 0:
            raise ModelFileError(f'{where}: array dtype {dtype} is not allowed in a model file')
        if not isinstance(shape, tuple) or not all(isinstance(n, int) and n >= 0 for n in shape) or len(shape) > 32:
            raise ModelFileError(f'{where}: bad array shape {shape!r}')
        nbytes = math.prod(shape) * dtype.itemsize
        header = fh.tell()
        if header + nbytes != info.file_size:
            raise ModelFileError(f'{where}: array header declares shape {shape} of {dtype} ({nbytes} bytes), '
                                 f'the archive member holds {info.file_size - header}')
        buf = bytearray(nbytes)
        view, pos = memoryview(buf), 0
        while pos < nbytes:
            chunk = fh.read(min(1 << 20, nbytes - pos))
            if not chunk:
                raise ModelFileError(f'{where}: truncated array data')
            view[pos:pos + len(chunk)] = chunk
            pos += len(chunk)
        if fh.read(1):
            raise ModelFileError(f'{where}: data after the array')
    arr = np.frombuffer(buf, dtype=dtype)
    return arr.reshape(shape[::-1]).T if fortran else arr.reshape(shape)


def _read_archive(path: Path, fh: IO[bytes], file_size: int) -> dict[str, np.ndarray]:
    limit = min(MODEL_SIZE_LIMIT, max(MODEL_SIZE_FLOOR, MODEL_EXPANSION_LIMIT * file_size))
    with zipfile.ZipFile(fh) as zf:
        infos = zf.infolist()
        if len(infos) > MAX_MEMBERS:
            raise ModelFileError(f'{path}: {len(infos)} archive members, not a model file')
        names = [i.filename for i in infos]
        if len(set(names)) != len(names):
            raise ModelFileError(f'{path}: duplicate archive members, corrupt model file')
        total = sum(i.file_size for i in infos)
        if total > limit:
            raise ModelFileError(f'{path}: declares {total} bytes of data for a file of {file_size}, more than '
                                 f'a model file holds ({limit}); corrupt or crafted')
        arrays = {}
        for info in infos:
            if not info.filename.endswith('.npy') or '/' in info.filename:
                raise ModelFileError(f'{path}: foreign archive member {info.filename!r}, not a model file')
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED) or info.flag_bits & 0x1:
                raise ModelFileError(f'{path}: archive member {info.filename!r} uses an unsupported compression '
                                     'or encryption')
            name = info.filename[:-4]
            if name == _META and info.file_size > MAX_META_BYTES:
                raise ModelFileError(f'{path}: metadata of {info.file_size} bytes, corrupt model file')
            arrays[name] = _read_member(zf, info, f'{path}: array {name!r}')
    return arrays


def _check_meta(path: Path, meta: object, arrays: dict[str, np.ndarray]) -> dict:
    if not isinstance(meta, dict) or meta.get('magic') != MAGIC:
        raise ModelFileError(f'{path}: not a movrec model file (wrong magic)')
    version = meta.get('format_version')
    if not isinstance(version, int) or isinstance(version, bool):
        raise ModelFileError(f'{path}: corrupt model file (no format version)')
    if version > FORMAT_VERSION:
        raise ModelFileError(
            f'{path}: model format version {version} is newer than this software reads ({FORMAT_VERSION}); upgrade')
    kinds = {'kind': str, 'config': dict, 'class_names': list, 'summary': dict, 'arrays': list}
    for key, typ in kinds.items():
        if key in meta and not isinstance(meta[key], typ):
            raise ModelFileError(f'{path}: corrupt model file ({key} is a {type(meta[key]).__name__})')
    if not isinstance(meta.get('kind'), str):
        raise ModelFileError(f'{path}: corrupt model file (no recognizer kind)')
    names = meta.get('class_names', [])
    if not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
        raise ModelFileError(f'{path}: corrupt model file (class names must be distinct non-empty texts)')

    problem = next((p for p in map(label_problem, names) if p), None)
    if problem:  # the one label rule: these names become labels in messages and tag files
        raise ModelFileError(f'{path}: corrupt model file (class name: {problem})')
    listed = meta.get('arrays', [])
    if not all(isinstance(n, str) for n in listed):
        raise ModelFileError(f'{path}: corrupt model file (array list)')
    missing = set(listed) - set(arrays)
    if missing:
        raise ModelFileError(f'{path}: corrupt model file (missing arrays {sorted(missing)})')
    for name, arr in arrays.items():
        if arr.dtype.kind in 'fc' and not np.isfinite(arr).all():
            raise ModelFileError(f'{path}: array {name!r} holds NaN or infinite values; the model is broken')
    return meta


def load_model(path: str | os.PathLike, kind: str | None = None) -> ModelFile:
    """Read a model file; raise :class:`ModelFileError` with a clear reason if it is unusable (never a traceback,
    never more memory than the file's size justifies)."""
    path = Path(path)

    try:
        with open_regular(path) as fh:
            st = os.fstat(fh.fileno())
            if not zipfile.is_zipfile(fh):
                raise ModelFileError(f'{path}: truncated or not a model file (not a complete .npz archive)')
            fh.seek(0)
            arrays = _read_archive(path, fh, st.st_size)
    except ModelFileError:
        raise
    except FileNotFoundError:
        raise ModelFileError(f'{path}: model file not found') from None
    except (NotARegularFile, IsADirectoryError, NotADirectoryError):
        raise ModelFileError(f'{path}: not a file') from None
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError, NotImplementedError,
            RuntimeError, struct.error) as exc:
        raise ModelFileError(f'{path}: truncated or corrupt model file ({type(exc).__name__}: {exc})') from None
    except _HEADER_ERRORS as exc:
        raise ModelFileError(f'{path}: corrupt model file ({type(exc).__name__}: {exc})') from None
    raw = arrays.pop(_META, None)
    if raw is None:
        raise ModelFileError(f'{path}: not a movrec model file (no metadata entry)')
    if raw.dtype != np.uint8 or raw.ndim != 1:
        raise ModelFileError(f'{path}: corrupt model file (metadata is not text)')
    try:
        meta = json.loads(raw.tobytes().decode('utf-8'))
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise ModelFileError(f'{path}: corrupt model file (metadata: {exc})') from None
    meta = _check_meta(path, meta, arrays)
    if kind is not None and meta.get('kind') != kind:
        raise ModelFileError(f'{path}: holds a {meta.get("kind")!r} model, expected {kind!r}')
    return ModelFile(
        kind=meta['kind'], config=meta.get('config', {}), class_names=list(meta.get('class_names', [])),
        arrays=arrays, summary=meta.get('summary', {}), format_version=meta['format_version'])
