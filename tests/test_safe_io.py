"""Issue 13 (files and parsers): every output through the one writer, bounded parsing, no silent data.

Each test here failed on the code before the fix (see the issue's numbered items in the test names); the
module imports only names that existed then, so each test fails for its own reason there.
"""

import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from movement_common.bags import SkeletonBagWriter
from movement_common.datasets import load_labelled_dir, read_trajectory_csv, write_labelled_dir
from movement_common.layouts import KINECT_V1
from movement_common.metrics import wilson_interval
from movement_common.model_io import ModelFileError, load_model
from movement_common.tags import Tag, TagError, parse_tags_csv, parse_tags_xml, read_tags, write_tags
from movement_common.trajectory import Sample
from movement_synthesis.synth import synthesize
from movrec.registry import load_recognizer, recognizer_class

sys.path.insert(0, str(Path(__file__).parent))
from cli_errors import assert_error as _assert_error
from cli_errors import run


def assert_error(capsys, argv, pattern):
    """One clear error line; the warnings some of these inputs give first are allowed."""
    return _assert_error(capsys, argv, pattern, warnings_allowed=True)


VENV_BIN = Path(sys.executable).parent


def shape(label: str, k: int, n: int = 40, dims: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A small letter of one of three shapes, a little different for each ``k``."""
    s = np.linspace(0, 1, n)
    rng = np.random.default_rng(k)
    if label == 'a':
        x = np.column_stack([np.cos(2 * np.pi * s), np.sin(2 * np.pi * s)])
    elif label == 'b':
        x = np.column_stack([s, 0.5 * s])
    else:
        x = np.column_stack([s, np.abs(np.sin(3 * np.pi * s))])
    x = x + rng.normal(0, 0.01, x.shape)
    return 2.0 * s, x[:, :dims]


def write_dataset(root: Path, labels=('a', 'b', 'c'), per_class=3, dims=2) -> Path:
    for label in labels:
        (root / label).mkdir(parents=True, exist_ok=True)
        for k in range(per_class):
            t, x = shape(label, k, dims=dims)
            cols = ['x', 'y'][:dims]
            rows = ['t,' + ','.join(cols)] + [','.join(f'{v:.6f}' for v in (ti, *xi)) for ti, xi in zip(t, x)]
            (root / label / f'{label}{k}.csv').write_text('\n'.join(rows) + '\n')
    return root


@pytest.fixture(scope='module')
def dataset(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp('data'))


@pytest.fixture(scope='module')
def models(tmp_path_factory, dataset):
    """A DMP and an HMM model trained on the small data set (a few seconds)."""
    out = tmp_path_factory.mktemp('models')
    samples = load_labelled_dir(dataset)
    paths = {}
    for kind in ('dmp', 'hmm'):
        rec = recognizer_class(kind)('default').fit_samples(samples)
        rec.save(out / f'{kind}.npz')
        paths[kind] = out / f'{kind}.npz'
    return paths


# --- item 2: the destination checked first, never anything but a regular file replaced ----------------------

@pytest.fixture
def no_training(monkeypatch):
    """Fail the test if the command gets as far as training or evaluating."""
    import movrec.commands.evaluate as ev
    from movement_common import recognizer

    def boom(*_a, **_k):
        raise AssertionError('the long work started before the destination was checked')

    monkeypatch.setattr(recognizer.Recognizer, 'fit_samples', boom)
    monkeypatch.setattr(ev, 'evaluate', boom)


def _symlink(d: Path) -> Path:
    (d / 'real.npz').write_text('x')
    (d / 'out.npz').symlink_to(d / 'real.npz')
    return d / 'out.npz'


def _directory(d: Path) -> Path:
    (d / 'dir.npz').mkdir()
    return d / 'dir.npz'


def _under_a_file(d: Path) -> Path:
    (d / 'file').write_text('x')
    return d / 'file' / 'x.npz'


@pytest.mark.parametrize(('make', 'pattern'), [
    (_symlink, r'out\.npz: is a symbolic link; refusing to replace it with the model file'),
    (lambda d: Path('/dev/null'), r'/dev/null: is a character device; refusing to replace it'),
    (_directory, r'dir\.npz: is a directory'),
    (lambda d: Path('/proc/self/x.npz'), r'refusing to write the model file into /proc'),
    (_under_a_file, r'file/x\.npz: .*a parent of it is a file'),
])
def test_item2_train_out_is_checked_before_training(capsys, tmp_path, dataset, no_training, make, pattern):
    out = make(tmp_path)
    assert_error(capsys, ['train', '--recognizer', 'dmp', '--data', dataset, '--out', out], pattern)
    assert Path('/dev/null').is_char_device()
    if (tmp_path / 'real.npz').exists():
        assert (tmp_path / 'real.npz').read_text() == 'x'


def test_item2_evaluate_json_dir_is_checked_before_evaluating(capsys, tmp_path, dataset, models, no_training):
    (tmp_path / 'res').mkdir()
    assert_error(capsys, ['evaluate', '--model', models['dmp'], '--data', dataset, '--json', tmp_path / 'res'],
                 r'res: is a directory; refusing to replace it with the JSON result')


def test_item2_model_files_follow_the_umask(capsys, tmp_path, dataset):
    old = os.umask(0o022)
    try:
        code, _, err = run(capsys, 'train', '--recognizer', 'dmp', '--data', dataset, '--split', 'all',
                             '--out', tmp_path / 'm.npz')
    finally:
        os.umask(old)
    assert code == 0, err
    assert (tmp_path / 'm.npz').stat().st_mode & 0o777 == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ['m.npz']


# --- item 3: import-csv stamps and topic --------------------------------------------------------------------

def _kinect_rows(stamps):
    rows = []
    for k, t in enumerate(stamps):
        cells = [t]
        for j in range(KINECT_V1.n_joints):
            cells += [f'{0.01 * j:.3f}', f'{0.5 + 0.01 * k:.3f}', '2.000', '2']
        rows.append(','.join(cells))
    return '\n'.join(rows) + '\n'


def test_item3_nanosecond_stamps_are_guessed_and_kept_exact(capsys, tmp_path):
    stamps = [str(1_372_636_800_000_000_001 + k * 33_333_333) for k in range(5)]
    (tmp_path / 'k.csv').write_text(_kinect_rows(stamps))
    code, _, err = run(capsys, 'import-csv', tmp_path / 'k.csv', '--out', tmp_path / 'bag')
    assert code == 0, err
    from movement_common.bags import read_frames
    assert [f.stamp_ns for f in read_frames(tmp_path / 'bag')] == [int(s) for s in stamps]


@pytest.mark.parametrize(('stamps', 'unit', 'pattern'), [
    ([str(1_372_636_800_000_000_000 + k * 33_333_333) for k in range(3)], 's',
     r'k\.csv:1: timestamp 1372636800000000000 s is outside what a ROS time holds .*wrong --time-unit\?'),
    (['-1.0', '-0.966', '-0.933'], 's', r'k\.csv:1: timestamp -1\.0 s is outside .*negative'),
    (['1e300', '2e300', '3e300'], 's', r'k\.csv:1: timestamp 1e300 s is outside'),
    (['-1.0', '-0.966', '-0.933'], 'auto', r'k\.csv: cannot tell the unit of the timestamps'),
    (['1e300', '2e300', '3e300'], 'auto', r'k\.csv: cannot tell the unit of the timestamps'),
])
def test_item3_out_of_range_stamps_are_refused_with_the_reason(capsys, tmp_path, stamps, unit, pattern):
    (tmp_path / 'k.csv').write_text(_kinect_rows(stamps))
    assert_error(capsys, ['import-csv', tmp_path / 'k.csv', '--out', tmp_path / 'bag', '--time-unit', unit],
                 pattern)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['k.csv']


@pytest.mark.parametrize('topic', ['bad topic!', 'skeleton', '/a//b', '/a/', '/1abc', ''])
def test_item3_topic_names_follow_the_ros_rules(capsys, tmp_path, dataset, topic):
    (tmp_path / 'k.csv').write_text(_kinect_rows(['1.0', '1.033']))
    assert_error(capsys, ['import-csv', tmp_path / 'k.csv', '--out', tmp_path / 'bag', '--topic', topic],
                 r'topic name')
    assert_error(capsys, ['make-bag', '--data', dataset, '--out', tmp_path / 'bag2', '--topic', topic],
                 r'topic name')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['k.csv']


# --- item 4: YAML alias bomb ---------------------------------------------------------------------------------

def _small_bag(path: Path) -> Path:
    samples = [Sample(lab, *shape(lab, 0), source=lab) for lab in ('a', 'b')]
    rec = synthesize(samples, seed=0)
    with SkeletonBagWriter(path) as w:
        for f in rec.frames[:30]:
            w.write(f)
    return path


def test_item4_a_yaml_alias_bomb_in_metadata_is_refused(capsys, tmp_path):
    bag = _small_bag(tmp_path / 'bag')
    meta = (bag / 'metadata.yaml').read_text()
    bomb = 'x0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]\n'
    for k in range(1, 7):
        bomb += f'x{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * 10) + ']\n'
    meta = meta.replace('  custom_data:', '  bomb:\n' + ''.join('    ' + ln + '\n' for ln in bomb.splitlines())
                        + '  custom_data:') if '  custom_data:' in meta else meta + \
        ''.join('  ' + ln + '\n' for ln in bomb.splitlines())
    (bag / 'metadata.yaml').write_text(meta)
    assert_error(capsys, ['bag', 'info', bag], r'metadata\.yaml: cannot read: .*aliases are not allowed')


def test_item4_an_oversized_metadata_file_is_refused(capsys, tmp_path):
    bag = _small_bag(tmp_path / 'bag')
    with open(bag / 'metadata.yaml', 'a') as fh:
        fh.write('#' * (5 << 20) + '\n')
    assert_error(capsys, ['bag', 'info', bag], r'metadata\.yaml: \d+ bytes, more than a bag\'s metadata holds')


# --- item 6: make-bag ----------------------------------------------------------------------------------------

def test_item6_select_above_the_class_count_cycles(capsys, tmp_path, dataset):
    code, _, err = run(capsys, 'make-bag', '--data', dataset, '--split', 'all', '--select', '11',
                         '--out', tmp_path / 'bag')
    assert code == 0, err
    tags = read_tags(tmp_path / 'bag' / 'tags.xml')
    assert len(tags) == 11
    counts = {lab: sum(t.label == lab for t in tags) for lab in 'abc'}
    assert sorted(counts.values()) == [3, 4, 4]  # one per class per round


def test_item6_absurd_time_scaling_is_refused_with_the_bound(capsys, tmp_path):
    root = write_dataset(tmp_path / 'd', per_class=1)
    p = root / 'a' / 'a0.csv'
    lines = p.read_text().splitlines()
    p.write_text('\n'.join([lines[0]] + [f'{float(ln.split(",")[0]) * 1e12:.6g},' + ln.split(',', 1)[1]
                                         for ln in lines[1:]]) + '\n')
    assert_error(capsys, ['make-bag', '--data', root, '--split', 'all', '--out', tmp_path / 'bag'],
                 r'a0\.csv: the letter lasts 2e\+12 s; make-bag writes letters of at most 600 s')


@pytest.mark.slow
def test_item6_sigterm_leaves_no_partial_bag(tmp_path):
    out = tmp_path / 'bag'
    proc = subprocess.Popen([str(VENV_BIN / 'movrec'), 'make-bag', '--data', 'lasa', '--split', 'all',
                             '--out', str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if any(p.name.startswith('.bag.partial-') for p in tmp_path.iterdir()):
            break
        time.sleep(0.01)
    assert proc.poll() is None, 'make-bag ended before its bag was being written'
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert 'Traceback' not in err and 'movrec: terminated' in err
    assert list(tmp_path.iterdir()) == []


# --- item 7: model files ---------------------------------------------------------------------------------------

@pytest.mark.parametrize('kind', ['dmp', 'hmm'])
def test_item7_bit_flips_give_a_clean_error_or_the_same_model(tmp_path, models, kind):
    data = models[kind].read_bytes()
    original = load_model(models[kind])
    rng = np.random.default_rng(7)
    outcomes = {'refused': 0, 'same': 0}
    for k in range(150):
        pos, bit = int(rng.integers(len(data))), int(rng.integers(8))
        flipped = bytearray(data)
        flipped[pos] ^= 1 << bit
        path = tmp_path / f'f{k}.npz'
        path.write_bytes(bytes(flipped))
        try:
            rec = load_recognizer(path)
        except ModelFileError as exc:
            assert str(path) in str(exc)
            outcomes['refused'] += 1
        else:
            assert rec.class_names == original.class_names
            outcomes['same'] += 1
        path.unlink()
    assert outcomes['refused'] > 100


def _npz_with(path: Path, header: bytes, data: bytes, meta: dict | None = None) -> Path:
    """An archive with one array member of a given raw ``.npy`` header and data (and valid metadata)."""
    meta = meta or {'magic': 'movrec-model', 'format_version': 1, 'kind': 'dmp', 'config': {},
                    'class_names': ['a', 'b'], 'summary': {}, 'arrays': ['w']}
    raw = json.dumps(meta).encode()
    with zipfile.ZipFile(path, 'w', zipfile.ZIP_DEFLATED) as zf:
        zf.writestr('w.npy', header + data)
        meta_header = np.lib.format.header_data_from_array_1_0(np.frombuffer(raw, np.uint8))
        buf = __import__('io').BytesIO()
        np.lib.format.write_array_header_1_0(buf, meta_header)
        zf.writestr('__meta__.npy', buf.getvalue() + raw)
    return path


def _npy_header(text: str) -> bytes:
    body = text.encode('latin1')
    pad = 64 - (10 + len(body) + 1) % 64
    body += b' ' * pad + b'\n'
    return b'\x93NUMPY\x01\x00' + len(body).to_bytes(2, 'little') + body


@pytest.mark.parametrize(('header', 'pattern'), [
    ("{'descr': '<f8', 'fortran_order': False, 'shape': (3,", r'damaged array header'),
    ("{'descr': '<f8', 'fortran_order': False, 'shape': (10000000000000,), }", r'declares shape \(10000000000000,\)'),
    ("{'descr': '|O', 'fortran_order': False, 'shape': (3,), }", r'(not allowed|damaged array header)'),
    ('"""', r'damaged array header'),
])
def test_item7_crafted_headers_are_refused_before_allocating(tmp_path, header, pattern):
    path = _npz_with(tmp_path / 'm.npz', _npy_header(header), np.zeros(3).tobytes())
    with pytest.raises(ModelFileError, match=pattern):
        load_model(path)


def test_item7_a_small_file_declaring_gigabytes_is_refused_without_the_memory(tmp_path):
    n = 16 << 20  # 128 MiB of float64 zeros: compresses to about 130 kB
    path = tmp_path / 'bomb.npz'
    with zipfile.ZipFile(path, 'w', zipfile.ZIP_DEFLATED) as zf, zf.open('w.npy', 'w', force_zip64=True) as fh:
        fh.write(_npy_header(f"{{'descr': '<f8', 'fortran_order': False, 'shape': ({n},), }}"))
        chunk = bytes(16 << 20)
        for _ in range(n * 8 // len(chunk)):
            fh.write(chunk)
    assert path.stat().st_size < 2 << 20
    tracemalloc.start()
    try:
        with pytest.raises(ModelFileError, match=r'declares \d+ bytes of data for a file of'):
            load_model(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 << 20


def test_item7_class_names_shorter_than_the_model_are_refused(tmp_path, models):
    m = load_model(models['dmp'])
    from movement_common.model_io import save_model
    m.class_names = m.class_names[:-1]
    save_model(tmp_path / 'short.npz', m)
    with pytest.raises(ModelFileError, match=r'short\.npz: inconsistent dmp model'):
        load_recognizer(tmp_path / 'short.npz')


@pytest.mark.parametrize('kind', ['dmp', 'hmm'])
def test_item8_a_model_full_of_nan_is_refused(capsys, tmp_path, models, dataset, kind):
    m = load_model(models[kind])
    arrays = {k: (np.full(v.shape, np.nan) if v.dtype.kind == 'f' else v) for k, v in m.arrays.items()}
    meta = {'magic': 'movrec-model', 'format_version': 1, 'kind': m.kind, 'config': m.config,
            'class_names': m.class_names, 'summary': m.summary, 'arrays': sorted(arrays)}
    np.savez_compressed(tmp_path / 'nan.npz', **arrays,
                        __meta__=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
    assert_error(capsys, ['evaluate', '--model', tmp_path / 'nan.npz', '--data', dataset],
                 r'nan\.npz: array .* holds NaN or infinite values')


# --- item 8: silence becomes a warning or an error ----------------------------------------------------------

def test_item8_class_folders_without_csv_are_warned_by_name(tmp_path):
    root = write_dataset(tmp_path / 'd', labels=('a', 'b'))
    (root / 'empty').mkdir()
    (root / 'upper').mkdir()
    (root / 'upper' / 'x.CSV').write_text('t,x\n0,0\n1,1\n')
    with pytest.warns(UserWarning) as record:
        samples = load_labelled_dir(root)
    text = ' '.join(str(w.message) for w in record)
    assert 'empty: no *.csv file (it is empty)' in text
    assert "upper: no *.csv file (1 file(s) like 'x.CSV', but the suffix must be lower-case .csv)" in text
    assert {s.label for s in samples} == {'a', 'b'}


@pytest.mark.skipif(os.geteuid() == 0, reason='root reads every folder')
def test_item8_unreadable_class_folder_is_warned(tmp_path):
    root = write_dataset(tmp_path / 'd', labels=('a', 'b'))
    (root / 'locked').mkdir()
    (root / 'locked').chmod(0)
    try:
        with pytest.warns(UserWarning, match='locked: cannot read the folder'):
            load_labelled_dir(root)
    finally:
        (root / 'locked').chmod(0o755)


def test_item8_one_class_is_an_error(capsys, tmp_path):
    root = write_dataset(tmp_path / 'd', labels=('a',))
    assert_error(capsys, ['train', '--recognizer', 'dmp', '--data', root, '--split', 'all',
                          '--out', tmp_path / 'm.npz'], r"one class \('a'.*at least two classes")
    assert not (tmp_path / 'm.npz').exists()


def test_item8_no_test_files_is_an_error_and_unseen_labels_a_warning(capsys, tmp_path, models):
    root = write_dataset(tmp_path / 'd', per_class=1)
    # A plain directory is used whole; only --split cuts it, and a class of one example is all train.
    assert_error(capsys, ['evaluate', '--model', models['dmp'], '--data', root, '--split', 'test'],
                 r'no test trajectories to evaluate')
    other = write_dataset(tmp_path / 'e', labels=('a', 'b', 'zz'), per_class=1)
    code, _, err = run(capsys, 'evaluate', '--model', models['dmp'], '--data', other, '--split', 'all')
    assert code == 0
    assert "movrec: warning: 1 trajectories have labels the model never saw, they count as wrong: 'zz'" in err


def test_item8_huge_values_and_wrong_dimensions_name_the_file(capsys, tmp_path, models):
    root = write_dataset(tmp_path / 'd')
    bad = root / 'b' / 'b1.csv'
    lines = bad.read_text().splitlines()
    lines[5] = '0.2,1e308,0.1'
    bad.write_text('\n'.join(lines) + '\n')
    assert_error(capsys, ['train', '--recognizer', 'dmp', '--data', root, '--split', 'all',
                          '--out', tmp_path / 'm.npz'], r'b/b1\.csv: .*time or coordinate')
    one_d = write_dataset(tmp_path / 'one', dims=1)
    assert_error(capsys, ['evaluate', '--model', models['dmp'], '--data', one_d, '--split', 'all'],
                 r'one/a/a0\.csv: 1-D trajectory, the model was trained on 2-D ones')


# --- item 9: labels, CSV cells, export folders ----------------------------------------------------------------

@pytest.mark.parametrize('label', ['a\rb', 'a\nb', 'a\u2028b', 'a\u2029b', 'a\u0085b', ' a', 'a ', 'x' * 65,
                                   'a\u200bb'])
def test_item9_bad_labels_are_refused_in_xml_csv_and_on_writing(tmp_path, label):
    from xml.sax.saxutils import quoteattr
    esc = quoteattr(label).replace('\r', '&#13;').replace('\n', '&#10;')
    xml = f'<tags version="1" time_base="sensor_time_s"><tag label={esc} start="1" end="2"/></tags>'
    with pytest.raises(TagError, match=r'label'):
        parse_tags_xml(xml, 't.xml')
    import csv
    import io
    buf = io.StringIO()
    csv.writer(buf).writerows([['label', 'start', 'end'], [label, '1', '2']])
    with pytest.raises(TagError, match=r'label'):
        parse_tags_csv(buf.getvalue(), 't.csv')
    for name in ('t.xml', 't.csv'):
        with pytest.raises(TagError, match=r'label'):
            write_tags(tmp_path / name, [Tag(label, 1.0, 2.0)])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('source', ['\x1f', '\x1c', 'a\rb', ' x'])
def test_item9_sources_follow_the_same_rule(tmp_path, source):
    """Found by the long fuzz run: a source of one control character that str.strip() removes was written
    into tags.xml as a character XML cannot hold, so the file written could not be read."""
    with pytest.raises(TagError, match=r'source'):
        write_tags(tmp_path / 'tags.xml', [Tag('a', 1.0, 2.0, source=source)])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('label', ['=HYPERLINK("http://x")', '+1', '-2', '@SUM(A1)', "'quoted", 'ok'])
def test_item9_formula_labels_are_neutralised_in_the_csv_and_read_back(tmp_path, label):
    write_tags(tmp_path / 'tags.csv', [Tag(label, 1.0, 2.0, source='=cmd|x')])
    import csv
    cells = list(csv.reader((tmp_path / 'tags.csv').read_text().splitlines()))[1]
    assert not cells[0].startswith(('=', '+', '-', '@')) and not cells[3].startswith('=')
    back = read_tags(tmp_path / 'tags.csv')[0]
    assert back.label == label and back.source == '=cmd|x'


def test_item9_export_keeps_distinct_labels_in_distinct_folders(tmp_path):
    labels = ['a/b', 'a_b', 'a b', 'a%2Fb', '.hidden', 'ä']
    samples = [Sample(lab, *shape('a', k)) for k, lab in enumerate(labels)]
    write_labelled_dir(samples, tmp_path / 'out')
    assert len([p for p in (tmp_path / 'out').iterdir()]) == len(labels)
    assert sorted(s.label for s in load_labelled_dir(tmp_path / 'out')) == sorted(labels)


# --- item 11: a big CSV in bounded memory ---------------------------------------------------------------------

@pytest.mark.slow
def test_item11_a_big_csv_is_read_in_a_few_times_its_size(tmp_path):
    n = 60_000
    t = np.arange(n) / 30.0
    path = tmp_path / 'big.csv'
    with open(path, 'w') as fh:
        fh.write('t,x,y\n')
        for k in range(0, n, 20_000):
            block = np.column_stack([t[k:k + 20_000], np.sin(t[k:k + 20_000]), np.cos(t[k:k + 20_000])])
            fh.write('\n'.join(f'{a:.6f},{b:.6f},{c:.6f}' for a, b, c in block) + '\n')
    size = path.stat().st_size
    tracemalloc.start()
    try:
        ts, xs, cols = read_trajectory_csv(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert ts.shape == (n,) and xs.shape == (n, 2) and cols == ['x', 'y'] and ts.dtype == np.float64
    assert peak < 3 * size, f'peak {peak / 1e6:.1f} MB for a {size / 1e6:.1f} MB file'


# --- item 12: the replay report ------------------------------------------------------------------------------------

def _report(correct: int, n: int) -> dict:
    lo, hi = wilson_interval(correct, n)
    st = {'accuracy': correct / n, 'accuracy_ci95': [lo, hi], 'early_curve': {'0.5': 1.0, '1': 1.0},
          'confusion': [[correct, n - correct]], 'confusion_columns': ['A', 'unknown'], 'labels': ['A']}
    return {'results': {'original': {'recognizers': {'dmp': st}}}, 'recognizers': ['dmp']}


@pytest.mark.slow
def test_item12_six_of_six_plots_its_interval(tmp_path):
    from movrec.lab.replay_report import write_plots
    lo, hi = wilson_interval(6, 6)
    assert lo <= 1.0 <= hi
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        files = write_plots(_report(6, 6), {}, tmp_path)
    assert not [w for w in caught if 'not written' in str(w.message)], [str(w.message) for w in caught]
    assert str(tmp_path / 'accuracy_by_condition.png') in files


def test_item12_a_failing_plot_is_a_warning_and_the_json_comes_first(tmp_path, monkeypatch):
    from movrec.lab import replay_report
    report = _report(5, 6)
    report['results']['original']['recognizers']['dmp']['confusion'] = 'not a matrix'
    report.update({'bags': ['b'], 'rate': 1.0, 'seed': 0, 'conditions': ['original'], 'runs': []})
    monkeypatch.setattr(replay_report, 'write_report', lambda *a, **k: None)
    with pytest.warns(UserWarning, match='plot confusion_dmp not written'):
        files = replay_report.write_all(report, {}, tmp_path)
    assert json.loads((tmp_path / 'report.json').read_text())['results']['original']
    assert str(tmp_path / 'early_curve.png') in files and not (tmp_path / 'confusion_dmp.png').exists()
