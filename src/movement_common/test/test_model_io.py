import json

import numpy as np
import pytest

from movement_common.model_io import FORMAT_VERSION, ModelFile, ModelFileError, load_model, save_model


def _model():
    return ModelFile('dmp', {'k': 1}, ['a', 'b'], {'w': np.arange(6.0).reshape(2, 3)}, {'n_train': 2})


def test_round_trip(tmp_path):
    path = save_model(tmp_path / 'm.npz', _model())
    loaded = load_model(path, kind='dmp')
    assert loaded.class_names == ['a', 'b'] and loaded.config == {'k': 1}
    np.testing.assert_array_equal(loaded.arrays['w'], np.arange(6.0).reshape(2, 3))
    assert loaded.format_version == FORMAT_VERSION


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match='not found'):
        load_model(tmp_path / 'nope.npz')


def test_truncated_file(tmp_path):
    path = save_model(tmp_path / 'm.npz', _model())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match='truncated or not a model file'):
        load_model(path)


def test_foreign_files(tmp_path):
    text = tmp_path / 'notes.npz'
    text.write_text('hello')
    with pytest.raises(ModelFileError, match='truncated or not a model file'):
        load_model(text)
    plain = tmp_path / 'plain.npz'
    np.savez(plain, a=np.zeros(3))
    with pytest.raises(ModelFileError, match='no metadata'):
        load_model(plain)


def _rewrite_meta(path, change):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays['__meta__'].tobytes())
    change(meta)
    arrays['__meta__'] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(path, **arrays)


def test_newer_version_and_wrong_magic_and_kind(tmp_path):
    path = save_model(tmp_path / 'm.npz', _model())
    _rewrite_meta(path, lambda m: m.update(format_version=FORMAT_VERSION + 1))
    with pytest.raises(ModelFileError, match='newer than this software'):
        load_model(path)
    path = save_model(tmp_path / 'm2.npz', _model())
    _rewrite_meta(path, lambda m: m.update(magic='other'))
    with pytest.raises(ModelFileError, match='wrong magic'):
        load_model(path)
    path = save_model(tmp_path / 'm3.npz', _model())
    with pytest.raises(ModelFileError, match="expected 'hmm'"):
        load_model(path, kind='hmm')


def test_object_arrays_are_refused(tmp_path):
    bad = ModelFile('dmp', {}, ['a'], {'o': np.array([object()], dtype=object)})
    with pytest.raises(ValueError, match='cannot be stored'):
        save_model(tmp_path / 'o.npz', bad)
    assert not list(tmp_path.iterdir())
