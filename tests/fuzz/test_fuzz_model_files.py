"""Fuzzed model files: bit flips, truncation, inserted bytes, crafted array headers and huge declared shapes.

Property: loading gives a :class:`ModelFileError` naming the file, or a recognizer with the original's class
names; never another exception.
"""

import functools
import io
import json
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from movement_common.model_io import ModelFileError, load_model
from movement_common.trajectory import Sample
from movrec.registry import load_recognizer, recognizer_class

WORK = Path(tempfile.mkdtemp(prefix='movrec-fuzz-model.'))


@functools.cache
def model_bytes(kind: str) -> bytes:
    """A small trained model (three shapes, three letters each) as file bytes."""
    s = np.linspace(0, 1, 40)
    shapes = {'a': np.column_stack([np.cos(6.3 * s), np.sin(6.3 * s)]), 'b': np.column_stack([s, 0.5 * s]),
              'c': np.column_stack([s, np.abs(np.sin(9.4 * s))])}
    rng = np.random.default_rng(0)
    samples = [Sample(lab, 2 * s, x + rng.normal(0, 0.01, x.shape)) for lab, x in shapes.items() for _ in range(3)]
    rec = recognizer_class(kind)('default').fit_samples(samples)
    path = WORK / f'{kind}.npz'
    rec.save(path)
    return path.read_bytes()


def check_load(data: bytes, kind: str) -> None:
    """The file level first (cheap), the recognizer (arrays fitted and probed) only for an archive that reads."""
    path = WORK / 'case.npz'
    path.write_bytes(data)
    try:
        model = load_model(path)
        if data == model_bytes(kind):
            return
        rec = load_recognizer(path)
    except ModelFileError as exc:
        assert str(path) in str(exc)
    else:
        assert model.kind in ('dmp', 'hmm') and rec.class_names == ['a', 'b', 'c']


KINDS = st.sampled_from(['dmp', 'hmm'])


@given(KINDS, st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(0, 7)), min_size=1, max_size=4))
def test_bit_flips(kind, flips):
    data = bytearray(model_bytes(kind))
    for where, bit in flips:
        data[int(where * len(data))] ^= 1 << bit
    check_load(bytes(data), kind)


@given(KINDS, st.floats(0, 1, exclude_max=True), st.binary(max_size=64))
def test_truncation_and_inserted_bytes(kind, where, extra):
    data = model_bytes(kind)
    cut = int(where * len(data))
    check_load(data[:cut] + extra + (data[cut:] if extra else b''), kind)


DESCR = st.sampled_from(['<f8', '>f8', '<i8', '|u1', '|b1', '<U5', '|S3', '|O', '<M8[s]', '|V8', '<c16', 'f8',
                         "[('a', '<f8')]", '<f2'])
SHAPE = st.lists(st.one_of(st.integers(0, 8), st.integers(0, 10 ** 18), st.just(-1)), max_size=4)


def _npy_header(text: str) -> bytes:
    body = text.encode('latin1', 'replace')
    body += b' ' * ((64 - (10 + len(body) + 1) % 64) % 64) + b'\n'
    return b'\x93NUMPY\x01\x00' + (len(body) & 0xFFFF).to_bytes(2, 'little') + body


@st.composite
def crafted_headers(draw) -> str:
    if draw(st.booleans()):
        shape = draw(SHAPE)
        shape_text = '(' + ''.join(f'{n}, ' for n in shape) + ')'
        fortran = draw(st.sampled_from(['False', 'True', '0', 'None']))
        descr = draw(DESCR)
        descr_text = descr if descr.startswith('[') else repr(descr)
        text = f"{{'descr': {descr_text}, 'fortran_order': {fortran}, 'shape': {shape_text}, }}"
        if draw(st.booleans()):
            cut = draw(st.integers(0, len(text)))
            text = text[:cut] + draw(st.text(max_size=8)) + text[cut:]
        return text
    return draw(st.text(max_size=200))


@given(crafted_headers(), st.binary(max_size=256), st.booleans())
def test_crafted_array_headers(header, payload, stored):
    """One array member with a crafted header, next to valid metadata: refused before allocating, or loaded."""
    meta = {'magic': 'movrec-model', 'format_version': 1, 'kind': 'dmp', 'config': {}, 'class_names': ['a', 'b'],
            'summary': {}, 'arrays': ['w']}
    raw = json.dumps(meta).encode()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, 'w', zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED) as zf:
        zf.writestr('w.npy', _npy_header(header) + payload)
        mh = io.BytesIO()
        np.lib.format.write_array_header_1_0(mh, np.lib.format.header_data_from_array_1_0(
            np.frombuffer(raw, np.uint8)))
        zf.writestr('__meta__.npy', mh.getvalue() + raw)
    path = WORK / 'crafted.npz'
    path.write_bytes(buf.getvalue())
    try:
        model = load_model(path)
    except ModelFileError as exc:
        assert str(path) in str(exc)
    else:
        w = model.arrays['w']
        assert w.dtype.kind in 'biufcUS' and w.nbytes <= len(payload)


@given(st.dictionaries(st.sampled_from(['magic', 'format_version', 'kind', 'config', 'class_names', 'summary',
                                        'arrays']),
                       st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                                    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=3), c,
                                                                                        max_size=3), max_leaves=8)))
def test_crafted_metadata(changes):
    """Metadata of a real model with fields replaced by random JSON values."""
    base = WORK / 'meta_base.npz'
    base.write_bytes(model_bytes('dmp'))
    m = load_model(base)
    meta = {'magic': 'movrec-model', 'format_version': 1, 'kind': m.kind, 'config': m.config,
            'class_names': m.class_names, 'summary': m.summary, 'arrays': sorted(m.arrays), **changes}
    buf = io.BytesIO()
    np.savez(buf, **m.arrays, __meta__=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    path = WORK / 'meta.npz'
    path.write_bytes(buf.getvalue())
    try:
        rec = load_recognizer(path)
    except ModelFileError as exc:
        assert str(path) in str(exc)
    else:
        assert len(rec.class_names) == 3
