"""One safe model file format for every recognizer: a NumPy ``.npz`` archive without pickles.

The archive holds plain numeric arrays (the learned parameters) and one
``__meta__`` entry: UTF-8 JSON with a magic string, the format version, the
recognizer kind, its configuration, the class names and a training summary.
It is read with ``allow_pickle=False``, so loading a file never runs code.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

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


def save_model(path: str | os.PathLike, model: ModelFile) -> Path:
    """Write atomically (temporary file, then rename) so a crash never leaves half a model."""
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
        if name == _META or np.asarray(arr).dtype == object:
            raise ValueError(f'array {name!r} cannot be stored (reserved name or object dtype)')
    payload = {name: np.asarray(arr) for name, arr in model.arrays.items()}
    payload[_META] = np.frombuffer(json.dumps(meta, sort_keys=True).encode('utf-8'), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + '.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'wb') as fh:
            np.savez_compressed(fh, **payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_model(path: str | os.PathLike, kind: str | None = None) -> ModelFile:
    """Read a model file; raise :class:`ModelFileError` with a clear reason if it is unusable."""
    path = Path(path)
    if not path.exists():
        raise ModelFileError(f'{path}: model file not found')
    if not path.is_file():
        raise ModelFileError(f'{path}: not a file')
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f'{path}: truncated or not a model file (not a complete .npz archive)')
    try:
        with np.load(path, allow_pickle=False) as archive:
            if _META not in archive.files:
                raise ModelFileError(f'{path}: not a movrec model file (no metadata entry)')
            meta = json.loads(archive[_META].tobytes().decode('utf-8'))
            arrays = {name: archive[name] for name in archive.files if name != _META}
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError) as exc:
        raise ModelFileError(f'{path}: truncated or not a model file ({exc})') from None
    except (ValueError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f'{path}: corrupt model file ({exc})') from None
    if not isinstance(meta, dict) or meta.get('magic') != MAGIC:
        raise ModelFileError(f'{path}: not a movrec model file (wrong magic)')
    version = meta.get('format_version')
    if not isinstance(version, int):
        raise ModelFileError(f'{path}: corrupt model file (no format version)')
    if version > FORMAT_VERSION:
        raise ModelFileError(
            f'{path}: model format version {version} is newer than this software reads ({FORMAT_VERSION}); upgrade')
    missing = set(meta.get('arrays', [])) - set(arrays)
    if missing:
        raise ModelFileError(f'{path}: corrupt model file (missing arrays {sorted(missing)})')
    if kind is not None and meta.get('kind') != kind:
        raise ModelFileError(f'{path}: holds a {meta.get("kind")!r} model, expected {kind!r}')
    return ModelFile(
        kind=meta['kind'], config=meta.get('config', {}), class_names=list(meta.get('class_names', [])),
        arrays=arrays, summary=meta.get('summary', {}), format_version=version)
