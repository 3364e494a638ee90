from pathlib import Path

import numpy as np
import pytest

from movement_common.datasets import (
    DataError,
    load_labelled_dir,
    load_lasa,
    load_lasa_split,
    random_split,
    read_trajectory_csv,
    write_labelled_dir,
)
from movement_common.trajectory import Sample


def test_lasa_canonical_split():
    train, test = load_lasa_split('train'), load_lasa_split('test')
    assert len(train) == 90 and len(test) == 120
    assert {s.meta['demo'] for s in train} == {1, 2, 3}
    assert {s.meta['demo'] for s in test} == {4, 5, 6, 7}
    assert len({s.label for s in train}) == 30
    assert train[0].x.shape == (1000, 2)


def test_random_split_is_seeded_and_per_class():
    samples = load_lasa(shapes=['GShape', 'Sine'])
    a_train, a_test = random_split(samples, 3, seed=1)
    b_train, _ = random_split(samples, 3, seed=1)
    c_train, _ = random_split(samples, 3, seed=2)
    assert [s.source for s in a_train] == [s.source for s in b_train]
    assert [s.source for s in a_train] != [s.source for s in c_train]
    assert len(a_train) == 6 and len(a_test) == 8


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_round_trip_of_the_directory_format(tmp_path):
    t = np.linspace(0, 1, 5)
    samples = [Sample('a', t, np.column_stack([t, t ** 2])), Sample('b', t, np.column_stack([-t, t]))]
    write_labelled_dir(samples, tmp_path, columns=['x', 'y'])
    loaded = load_labelled_dir(tmp_path)
    assert [s.label for s in loaded] == ['a', 'b']
    np.testing.assert_allclose(loaded[0].x, samples[0].x, atol=1e-6)


@pytest.mark.parametrize('text, message', [
    ('', ':1: empty file'),
    ('x,y\n0,1\n1,2\n', ':1: expected a header'),
    ('t,x\n0,1\n0.5,abc\n', ':3: non-numeric cell'),
    ('t,x\n0,1\n', '1 data rows, at least 2'),
    ('t,x\n0,1\n1,2\n1,3\n', ':4: time 1 does not increase'),
    ('t,x\n0,1\n1,nan\n', ':3: NaN or infinite'),
    ('t,x\n0,1\n1,2,3\n', ':3: 3 columns, header has 2'),
])
def test_bad_csv_names_file_and_line(tmp_path, text, message):
    path = _write(tmp_path / 'bad.csv', text)
    with pytest.raises(DataError, match=message) as err:
        read_trajectory_csv(path)
    assert str(path) in str(err.value)


def test_directory_without_data_says_so(tmp_path):
    (tmp_path / 'a').mkdir()
    with pytest.raises(DataError, match='no usable data'):
        load_labelled_dir(tmp_path)
    with pytest.raises(DataError, match='not a directory'):
        load_labelled_dir(tmp_path / 'missing')
