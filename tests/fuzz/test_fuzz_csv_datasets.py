"""Fuzzed CSV datasets: trajectory files, Kinect skeleton exports, and labelled directories written and read back.

Property: a :class:`DataError`/:class:`BagError` naming the file, or data that obey the format's rules
(finite, strictly increasing time, consistent widths); a directory written from any labels either is
refused with a clean error, leaving no file behind, or reads back with exactly those labels.
"""

import itertools
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from movement_common.bags import BagError
from movement_common.bags.kinect_csv import read_kinect_csv
from movement_common.datasets import DataError, load_labelled_dir, read_trajectory_csv, write_labelled_dir
from movement_common.outputs import OutputError
from movement_common.trajectory import Sample, TrajectoryError, preprocess_sample

WORK = Path(tempfile.mkdtemp(prefix='movrec-fuzz-csv.'))

NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10 ** 30, 10 ** 30).map(str),
    st.sampled_from(['', ' ', 'nan', 'inf', '-inf', '1e308', '-1e308', '1e-320', '0x10', '1_0', '١', '"1"',
                     '"1,2"', 'abc', '\x00', '1e400', '+1', '--1']),
)


@st.composite
def trajectory_csv(draw) -> bytes:
    """Text near the format (a header, rows of cells), sometimes raw bytes or odd line ends."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=300))
    header = draw(st.sampled_from(['t,x,y', 'T, x , y', 't,x', 't', 'time,x,y', 't,,y', '', 't,x,y,z',
                                   '\ufefft,x,y', '"t","x","y"']))
    width = draw(st.integers(1, 4))
    rows = []
    t = draw(st.floats(-1e6, 1e6, allow_nan=False))
    for _ in range(draw(st.integers(0, 12))):
        if draw(st.booleans()):
            t += draw(st.floats(-1, 10, allow_nan=False))
            cells = [repr(t)] + [draw(NUMBER_TEXT) if draw(st.integers(0, 5)) == 0 else
                                 repr(draw(st.floats(-1e3, 1e3))) for _ in range(width - 1)]
        else:
            cells = draw(st.lists(NUMBER_TEXT, max_size=5))
        rows.append(','.join(cells))
    end = draw(st.sampled_from(['\n', '\r\n', '\r', '\n\n']))
    return (header + end + end.join(rows) + end).encode('utf-8', 'surrogatepass')


@given(trajectory_csv())
def test_trajectory_files(data):
    path = WORK / 'lab' / 'case.csv'
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(data)
    try:
        t, x, cols = read_trajectory_csv(path)
    except DataError as exc:
        assert str(path) in str(exc)
        return
    assert t.dtype == np.float64 and x.shape == (len(t), len(cols)) and len(t) >= 2
    assert np.isfinite(t).all() and np.isfinite(x).all() and (np.diff(t) > 0).all()
    try:
        xp = preprocess_sample(Sample('lab', t, x, source=str(path)))
    except TrajectoryError as exc:
        assert str(path) in str(exc)
    else:
        assert np.isfinite(xp).all()


KINECT_CELLS = st.one_of(st.sampled_from(['0', '1', '2', '3', '-0.5', '1.25', 'nan', '', 'x', '2.0']), NUMBER_TEXT)


@st.composite
def kinect_csv(draw) -> bytes:
    n_cols = draw(st.sampled_from([81, 101, 80, 5]))
    rows = []
    if draw(st.booleans()):
        rows.append('# exported')
    stamp = draw(st.one_of(st.floats(-1e20, 1e20, allow_nan=False), st.integers(-2 ** 70, 2 ** 70)))
    step = draw(st.sampled_from([1 / 30, 33, 33333, 33333333, 0, -1, 1e12]))
    for k in range(draw(st.integers(0, 5))):
        cells = [repr(stamp + k * step) if draw(st.integers(0, 7)) else draw(NUMBER_TEXT)]
        for _ in range((n_cols - 1) // 4):
            cells += ['0.1', '0.2', '2.0', '2'] if draw(st.integers(0, 9)) else [draw(KINECT_CELLS) for _ in range(4)]
        rows.append(','.join(cells))
    return ('\n'.join(rows) + '\n').encode()


@given(kinect_csv(), st.sampled_from(['auto', 's', 'ms', 'us', 'ns']))
def test_kinect_exports(data, unit):
    path = WORK / 'kinect.csv'
    path.write_bytes(data)
    try:
        frames = read_kinect_csv(path, 'auto', unit)
    except BagError as exc:
        assert str(path) in str(exc)
        return
    stamps = [f.stamp_ns for f in frames]
    assert all(0 <= s < 2 ** 63 for s in stamps) and all(b > a for a, b in itertools.pairwise(stamps))
    assert all(np.isfinite(f.positions).all() and f.confidence.max() <= 2 for f in frames)


@given(st.lists(st.text(max_size=12), min_size=1, max_size=4))
def test_labelled_directories_keep_their_labels(labels):
    root = WORK / 'export'
    shutil.rmtree(root, ignore_errors=True)
    t = np.linspace(0, 1, 5)
    samples = [Sample(label, t, np.column_stack([t, t * k])) for k, label in enumerate(labels)]
    try:
        write_labelled_dir(samples, root)
    except (ValueError, OutputError):
        assert not root.exists() or not [p for p in root.rglob('*') if p.is_file() and p.suffix != '.csv']
        return
    back = load_labelled_dir(root)
    assert sorted(s.label for s in back) == sorted(labels)
    assert all(p.suffix == '.csv' for p in root.rglob('*') if p.is_file())


FILE_NAMES = st.sampled_from(['a.csv', 'b.csv', 'A.CSV', '.hidden.csv', 'notes.txt', 'x.csv.tmp', 'c.csv'])


@given(st.dictionaries(st.sampled_from(['a', 'b', 'a%2Fb', '.git', 'c d', '%', 'empty']),
                       st.dictionaries(FILE_NAMES, trajectory_csv(), max_size=3), max_size=4))
def test_labelled_directories(tree):
    """A directory of class folders with any files: samples with consistent columns, or a clean error."""
    import warnings

    root = WORK / 'tree'
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir()
    for folder, files in tree.items():
        (root / folder).mkdir()
        for name, data in files.items():
            (root / folder / name).write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        try:
            samples = load_labelled_dir(root)
        except DataError as exc:
            assert str(root) in str(exc)
            return
    assert samples and len({tuple(s.meta['columns']) for s in samples}) == 1
    assert all(s.source.endswith('.csv') and not Path(s.source).name.startswith('.') for s in samples)
