"""Issue 20: files planted in a recordings tree must not hang, exhaust memory, crash a run or write outside it.

Each test here failed on the code before the fix (the issue's items in the test names). An attack that hung or
filled memory there runs in a child process (:func:`guarded`) with a time limit far above what it takes now (a
hang, not a speed, is what is measured) and an address-space limit, so a failure is a clear assertion, never a
stuck or swapping test run.
"""

import contextlib
import csv
import dataclasses
import json
import os
import resource
import shutil
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from movement_common.bags import BagError, SkeletonBagWriter, bag_info, read_frames
from movement_common.tags import read_tags
from movrec.tagging import autotagger as autotag

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / 'bags' / 'lasa_short'
#: Far above what any attack below takes now (well under a second each, on a loaded machine a few): what
#: they took before was minutes to hours, or for ever.
HANG_S = 120.0
#: The address space a guarded child may use: a memory attack fails at it instead of swapping the machine.
CHILD_MEMORY = 3 << 30


def guarded(code: str, timeout: float = HANG_S) -> subprocess.CompletedProcess:
    """Run Python ``code`` in a child with a time limit and :data:`CHILD_MEMORY`; a hang is an assertion."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (CHILD_MEMORY, CHILD_MEMORY))

    try:
        return subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True, text=True,
                              timeout=timeout, preexec_fn=limit, cwd=ROOT)
    except subprocess.TimeoutExpired:
        pytest.fail(f'hung: still running after {timeout:.0f} s')


def _copy_short(tmp_path: Path, name: str = 'bag') -> Path:
    bag = tmp_path / name
    shutil.copytree(SHORT, bag)
    return bag


def _settings() -> autotag.Settings:
    return autotag.Settings(models=[])


# --- 1. linear pre-checks ---------------------------------------------------------------------------------

def test_item1_escaped_quote_metadata_and_json_bodies_are_checked_in_linear_time(tmp_path):
    bag = _copy_short(tmp_path)
    meta = (bag / 'metadata.yaml').read_text()
    (bag / 'metadata.yaml').write_text(meta + '  x: "' + '\\"' * 500_000 + '\n')  # 1 MB of escaped quotes
    out = guarded(f'''
        from movement_common.bags import BagError, bag_info
        from movrec.tagging.editor.server import parse_json_body
        from movrec.tagging.editor.session import EditorError
        try:
            bag_info({str(bag)!r})
        except BagError as exc:
            print('bag error:', str(exc)[:200])
        for body in (b'["' + b'\\\\"' * 500_000, b'{{"a": "' + b'\\\\"' * 500_000 + b'"}}'):
            try:
                parse_json_body(body)
                print('json parsed')
            except EditorError as exc:
                print('json refused:', exc)
    ''')
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'bag error:' in out.stdout and str(bag) in out.stdout
    assert out.stdout.count('json refused: request body is not JSON') == 1 and 'json parsed' in out.stdout


def test_item1_nesting_is_still_refused_wherever_quotes_are(tmp_path):
    from movement_common.inputs import json_depth

    bag = _copy_short(tmp_path)
    meta = (bag / 'metadata.yaml').read_text()
    # Brackets hidden from a quote-stripping pre-check by a quote inside a plain scalar, then deep nesting.
    (bag / 'metadata.yaml').write_text(meta + "  custom_data: [a'b, " + '[' * 200 + ']' * 200 + ", 'c]\n")
    with pytest.raises(BagError, match='nested more than 64 levels'):
        bag_info(bag)
    assert json_depth('{"a": "[[[[\\"[[", "b": [[[1]]]}') == 4
    assert json_depth('"\\\\"[[') == 2  # an escaped backslash ends the string before the brackets


# --- 2. temporary names and locks: nothing written through a link ---------------------------------------

def _plant_links(where: Path, names: list[str], target: Path) -> list[Path]:
    links = []
    for name in names:
        link = where / name
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(target)
        links.append(link)
    return links


def test_item2_autotag_never_writes_through_planted_temporary_names(tmp_path):
    bag = _copy_short(tmp_path / 'tree')
    outside = tmp_path / 'outside.txt'
    outside.write_text('precious\n')
    pid = os.getpid()
    _plant_links(bag, [f'.autotag.json.tmp{pid}', f'.tags.xml.tmp{pid}', f'.tags.csv.tmp{pid}'], outside)
    out = tmp_path / 'out'
    _plant_links(out, [f'.autotag_index.csv.tmp{pid}', f'.autotag_index.json.tmp{pid}',
                       f'.autotag_report.md.tmp{pid}', f'.autotag_report.png.tmp{pid}.png'], outside)
    summary = autotag.run([str(tmp_path / 'tree')], _settings(), out, jobs=1)
    assert summary['done'] == 1 and not summary['failed']
    assert outside.read_text() == 'precious\n'
    for f in (bag / autotag.SIDECAR, bag / 'tags.xml', out / 'autotag_index.csv', out / 'autotag_report.md'):
        assert f.is_file() and not f.is_symlink(), f


def test_item2_a_bag_is_never_built_in_a_planted_staging_directory(tmp_path):
    outside = tmp_path / 'outside'
    outside.mkdir()
    (tmp_path / f'.bag.partial-{os.getpid()}').symlink_to(outside)  # the name the writer once used
    frames = read_frames(SHORT)[:20]
    with SkeletonBagWriter(tmp_path / 'bag') as w:
        for f in frames:
            w.write(f)
    assert list(outside.iterdir()) == [] and len(read_frames(tmp_path / 'bag')) == 20
    assert oct((tmp_path / 'bag').stat().st_mode & 0o777) == oct(0o777 & ~_umask())


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_item2_a_dangling_lock_link_is_refused_not_followed(tmp_path):
    bag = _copy_short(tmp_path / 'tree')
    target = tmp_path / 'created-by-autotag'
    (bag / '.tags.xml.lock').symlink_to(target)
    summary = autotag.run([str(tmp_path / 'tree')], _settings(), tmp_path / 'out', jobs=1)
    assert not target.exists()
    assert len(summary['failed']) == 1 and 'symbolic link' in summary['failed'][0]['error']


def test_item2_the_editors_backup_is_never_written_through_a_link(tmp_path):
    from movrec.tagging.editor.session import EditorSession

    bag = _copy_short(tmp_path)
    outside = tmp_path / 'outside.txt'
    outside.write_text('precious\n')
    pid = os.getpid()
    _plant_links(bag, [f'.tags.bak.csv.tmp{pid}', f'.tags.bak.xml.tmp{pid}'], outside)
    session = EditorSession(bag)
    session.wait_detection()
    session.op({'op': 'rename', 'indices': [0], 'label': 'Renamed'})
    session.save()
    session.close()
    assert outside.read_text() == 'precious\n'
    assert read_tags(bag / 'tags.bak.csv') == read_tags(SHORT / 'tags.csv')
    assert read_tags(bag / 'tags.csv')[0].label == 'Renamed'


def test_item2_the_editors_lock_is_never_a_link(tmp_path):
    from movrec.tagging.editor.session import EditorError, EditorSession

    bag = _copy_short(tmp_path)
    target = tmp_path / 'created-by-the-editor'
    (bag / '.tags.xml.lock').symlink_to(target)
    session = EditorSession(bag)
    session.wait_detection()
    with pytest.raises(EditorError, match='symbolic link'):
        session.save()
    session.close()
    assert not target.exists()


# --- 3. FIFOs and devices at every name read ----------------------------------------------------------------

def test_item3_fifos_and_devices_planted_in_a_bag_hang_nothing(tmp_path):
    """autotag, the tag editor and bag info over bags whose files are FIFOs or /dev/zero links, in one child."""
    cases = {}
    for name in ('autotag.json', 'tags.csv', 'tags.xml', '.tags.xml.lock', 'lasa_short.mcap'):
        for kind in ('fifo', 'zero'):
            bag = _copy_short(tmp_path / 'tree', f'{name.strip(".")}-{kind}')
            (bag / name).unlink(missing_ok=True)
            if kind == 'fifo':
                os.mkfifo(bag / name)
            else:
                (bag / name).symlink_to('/dev/zero')
            cases[str(bag)] = name
    out = guarded(f'''
        import json, warnings
        from pathlib import Path
        from movrec.tagging import autotagger as autotag
        from movrec.tagging.editor.session import EditorSession
        from movement_common.bags import BagError, bag_info
        warnings.simplefilter('ignore')
        s = autotag.run([{str(tmp_path / 'tree')!r}], autotag.Settings(), Path({str(tmp_path / 'out')!r}), jobs=1)
        print(json.dumps({{f['bag'].split('/')[-1]: f['error'] for f in s['failed']}}))
        print('done', s['done'])
        for bag in sorted(Path({str(tmp_path / 'tree')!r}).iterdir()):
            session = EditorSession(bag)
            if session.error is None:
                session.wait_detection()
                try:
                    session.save()
                except Exception as exc:
                    print('editor save', bag.name, type(exc).__name__)
            session.close()
            try:
                bag_info(bag)
            except BagError:
                pass
        print('all opened')
    ''', timeout=HANG_S * 2)
    assert out.returncode == 0, out.stderr[-3000:]
    assert 'all opened' in out.stdout and 'Traceback' not in out.stderr
    failed = json.loads(out.stdout.splitlines()[0])
    # The storage file, the tag files and the lock cannot be used: one clear line each. A FIFO or device as
    # autotag.json is no stored result (the bag is detected again) and cannot be replaced: one line too.
    for bag, name in cases.items():
        why = failed.get(Path(bag).name, '')
        assert why and ('not a regular file' in why or 'refusing' in why), (name, why)


def test_item3_import_csv_and_split_json_refuse_fifos_and_devices(tmp_path):
    fifo = tmp_path / 'export.csv'
    os.mkfifo(fifo)
    sets = []
    for kind in ('zero', 'fifo', 'sparse'):
        data = tmp_path / kind
        sets.append(str(data))
        for label in ('a', 'b'):
            (data / label).mkdir(parents=True)
            for k in range(2):
                (data / label / f'{k}.csv').write_text('t,x,y\n0,0,0\n0.5,1,1\n1,2,2\n')
        if kind == 'zero':
            (data / 'split.json').symlink_to('/dev/zero')
        elif kind == 'fifo':
            os.mkfifo(data / 'split.json')
        else:
            with open(data / 'split.json', 'wb') as fh:  # 4 GB of nothing, on no disk space
                fh.truncate(4 << 30)
    out = guarded(f'''
        from movement_common.datasets import DataError, load_data
        from movrec.cli import main
        print('import-csv', main(['import-csv', {str(fifo)!r}, '--out', {str(tmp_path / 'bag')!r}]))
        for data in {sets!r}:
            try:
                load_data(data, 'train')
            except DataError as exc:
                print('split:', exc)
    ''')
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'import-csv 2' in out.stdout and 'not a regular file' in out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith('split:')]
    assert len(lines) == 3 and 'not a regular file' in lines[0] and 'not a regular file' in lines[1]
    assert 'more than a split file holds' in lines[2]


# --- 4. decompression bombs, a lost worker ------------------------------------------------------------------

def _chunks(mcap: Path) -> list:
    from rosbags.rosbag2.storage_mcap import McapReader

    reader = McapReader(mcap)
    reader.open()
    chunks = list(reader.chunks)
    reader.close()
    return chunks


def _bomb_bag(tmp_path: Path, expands_to: int = 1 << 30) -> Path:
    """The short bag with its first chunk's zstd data replaced by a frame of zeros expanding to ``expands_to``
    bytes (padded to the same length with a zstd skippable frame): the chunk still declares its real size."""
    from rosbags.rosbag2.storage_mcap import zstd

    bag = _copy_short(tmp_path, 'bomb')
    mcap = bag / 'lasa_short.mcap'
    chunk = _chunks(mcap)[0]
    assert chunk.compression == 'zstd'
    comp = zstd.ZstdCompressor(level=1)
    block = bytes(1 << 20)
    bomb = b''.join(comp.compress(block) for _ in range(expands_to >> 20)) + comp.flush()
    pad = chunk.compressed_size - len(bomb) - 8
    assert pad >= 0, (len(bomb), chunk.compressed_size)
    bomb += struct.pack('<II', 0x184D2A50, pad) + bytes(pad)  # a skippable frame: what zstd ignores
    start = chunk.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len(chunk.compression) + 8
    with open(mcap, 'r+b') as fh:
        fh.seek(start)
        fh.write(bomb)
    return bag


def test_item4_a_decompression_bomb_is_stopped_at_the_size_the_chunk_declares(tmp_path):
    bag = _bomb_bag(tmp_path)
    out = guarded(f'''
        import resource
        from movement_common.bags import BagError, bag_info, read_body_streams, read_frames
        for read in (read_body_streams, bag_info, read_frames):
            try:
                read({str(bag)!r})
                print(read.__name__, 'read')
            except BagError as exc:
                print(read.__name__, 'refused:', exc)
        print('peak MiB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024)
    ''')
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    assert all('refused' in ln and 'more than the' in ln for ln in lines[:3]), lines
    assert int(lines[-1].split()[-1]) < 600  # the bomb expands to 1 GiB


def test_item4_a_chunk_index_claiming_more_than_the_file_is_refused_before_allocating(tmp_path):
    from movement_common.bags import read_body_streams
    from movement_common.bags.mcap_chunks import MAX_CHUNK_BYTES, ChunkError, bounded_decompress

    bag = _copy_short(tmp_path)
    mcap = bag / 'lasa_short.mcap'
    chunk = _chunks(mcap)[0]
    data = bytearray(mcap.read_bytes())
    key = struct.pack('<QQQ', chunk.message_start_time, chunk.message_end_time, chunk.chunk_start_offset)
    at = data.find(key)  # the chunk index record: start, end, chunk offset, then the chunk's length
    data[at + 24:at + 32] = struct.pack('<Q', 1 << 50)
    mcap.write_bytes(bytes(data))
    tracemalloc.start()
    for read in (read_body_streams, bag_info, read_frames):
        with pytest.raises(BagError, match='past the end of the file'):
            read(bag)
    with pytest.raises(ChunkError, match='more than a chunk holds'):
        bounded_decompress(b'', 'zstd', MAX_CHUNK_BYTES + 1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 64 << 20


def _kill_on(bag_name: str):
    real = autotag.process_bag

    def process_bag(bag, *args, **kwargs):
        if Path(bag).name == bag_name:
            os.kill(os.getpid(), signal.SIGKILL)  # what the kernel's OOM killer does
        return real(bag, *args, **kwargs)

    return process_bag


def test_item4_a_lost_worker_costs_one_bag_retried_once(tmp_path, monkeypatch, capsys):
    for name in ('a_good', 'b_killer', 'c_good'):
        _copy_short(tmp_path / 'tree', name)
    calls = tmp_path / 'calls'
    real = _kill_on('b_killer')

    def counted(bag, *args, **kwargs):
        with open(calls, 'a') as fh:
            fh.write(Path(bag).name + '\n')
        return real(bag, *args, **kwargs)

    monkeypatch.setattr(autotag, 'process_bag', counted)  # the workers are forked: they see it too
    summary = autotag.run([str(tmp_path / 'tree')], _settings(), tmp_path / 'out', jobs=2, stream=sys.stderr)
    assert summary['done'] == 2
    assert [f['bag'] for f in summary['failed']] == ['tree/b_killer']
    assert 'died (SIGKILL' in summary['failed'][0]['error']
    assert calls.read_text().split().count('b_killer') == 2
    assert (tmp_path / 'out' / 'autotag_index.csv').is_file()
    assert 'failed: ' in capsys.readouterr().err


def test_item4_workers_die_with_their_parent(tmp_path):
    for name in ('a', 'b'):
        _copy_short(tmp_path / 'tree', name)
    pids = tmp_path / 'pids'
    pids.mkdir()
    script = textwrap.dedent(f'''
        import os, time
        from pathlib import Path
        from movrec.tagging import autotagger as autotag

        def stuck(bag, *a, **k):
            (Path({str(pids)!r}) / str(os.getpid())).write_text('')
            time.sleep(600)

        autotag.process_bag = stuck
        autotag.run([{str(tmp_path / 'tree')!r}], autotag.Settings(), Path({str(tmp_path / 'out')!r}), jobs=2)
    ''')
    parent = subprocess.Popen([sys.executable, '-c', script], cwd=ROOT)
    try:
        deadline = time.monotonic() + HANG_S
        while len(list(pids.iterdir())) < 2:
            assert time.monotonic() < deadline and parent.poll() is None
            time.sleep(0.1)
        workers = [int(p.name) for p in pids.iterdir()]
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 30
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(pid) for pid in workers)
    finally:
        parent.kill()
        for p in pids.iterdir():
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(p.name), signal.SIGKILL)


def _alive(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != 'Z'


# --- 5. forged sidecars -------------------------------------------------------------------------------------

@pytest.mark.parametrize('forge', ['no end', 'end a string', 'movements a dict', 'hours NaN', 'streams missing'])
def test_item5_a_forged_fresh_sidecar_means_detect_again(tmp_path, forge):
    from movrec.tagging.editor.session import EditorSession

    bag = _copy_short(tmp_path / 'tree')
    out = tmp_path / 'out'
    assert autotag.run([str(tmp_path / 'tree')], _settings(), out, jobs=1)['done'] == 1
    data = json.loads((bag / autotag.SIDECAR).read_text())
    if forge == 'no end':
        del data['movements'][0]['end']
    elif forge == 'end a string':
        data['movements'][0]['end'] = 'later'
    elif forge == 'movements a dict':
        data['movements'] = {'0': data['movements'][0]}
    elif forge == 'hours NaN':
        data['hours'] = float('nan')
    else:
        del data['streams']
    (bag / autotag.SIDECAR).write_text(json.dumps(data))  # newer than the bag: "fresh"
    summary = autotag.run([str(tmp_path / 'tree')], _settings(), out, jobs=1)
    assert summary['done'] == 1 and not summary['failed'] and summary['skipped'] == 0
    assert autotag.read_sidecar(bag) is not None  # written again, valid
    (bag / autotag.SIDECAR).write_text(json.dumps(data))
    session = EditorSession(bag)
    assert session.error is None
    session.wait_detection()
    assert session.state()['detection'].get('source') != 'index'
    session.close()


# --- 6. far stamps ---------------------------------------------------------------------------------------------

def test_item6_one_far_future_stamp_is_dropped_with_a_warning_naming_the_frame(tmp_path, capsys):
    from movrec.tagging.editor.recording import load_recording

    frames = read_frames(SHORT)
    logged = [f.stamp_ns for f in frames]  # the bag's order stays the recording's
    k = len(frames) // 2
    far = frames[k].stamp_ns + int(215_235 * 3600 * 1e9)
    frames[k] = dataclasses.replace(frames[k], stamp_ns=far)
    bag = tmp_path / 'tree' / 'far'
    with SkeletonBagWriter(bag) as w:
        for f, t in zip(frames, logged):
            w.write(f, log_time_ns=t)
    summary = autotag.run([str(tmp_path / 'tree')], _settings(), tmp_path / 'out', jobs=1, stream=sys.stderr)
    assert summary['done'] == 1 and summary['hours'] < 1.0
    err = capsys.readouterr().err
    assert f'frame {k} (stamp {far // 10**9}.' in err and 'warning:' in err
    with pytest.warns(UserWarning, match=f'frame {k} '):
        rec = load_recording(bag)
    assert (rec.end_ns - rec.start_ns) * 1e-9 < 3600 and far not in rec.t_ns


def test_item6_a_first_frame_seconds_ahead_of_the_rest_is_no_traceback(tmp_path):
    """Found by the fuzz suite's far stamps: the frame is a part of its own (a clock jump back follows it), and
    detection on a part without one velocity sample indexed an empty noise history."""
    frames = read_frames(SHORT)
    logged = [f.stamp_ns for f in frames]
    frames[0] = dataclasses.replace(frames[0], stamp_ns=frames[0].stamp_ns + 5 * 10 ** 9)
    bag = tmp_path / 'ahead'
    with SkeletonBagWriter(bag) as w:
        for f, t in zip(frames, logged):
            w.write(f, log_time_ns=t)
    res = autotag.process_bag(bag, _settings())
    assert res.status == 'done' and res.movements


def test_item6_a_tag_lasting_years_is_refused():
    from movement_common.tags import TagError, parse_tags_csv

    with pytest.raises(TagError, match='lasts'):
        parse_tags_csv('label,start,end\na,0,1e12\n', 't.csv')


# --- 7. a save writes both files or neither -----------------------------------------------------------------

def test_item7_a_full_disk_during_save_writes_neither_file_and_the_next_save_succeeds(tmp_path, monkeypatch):
    import errno

    from movement_common import outputs
    from movrec.tagging.editor.session import EditorError, EditorSession

    bag = _copy_short(tmp_path)
    before = (bag / 'tags.xml').read_bytes(), (bag / 'tags.csv').read_bytes()
    session = EditorSession(bag)
    session.wait_detection()
    session.op({'op': 'rename', 'indices': [0], 'label': 'Renamed'})
    real_fsync = os.fsync

    def full_disk(fd):
        name = os.readlink(f'/proc/self/fd/{fd}')
        if '.tags.csv.' in name and 'bak' not in name:
            raise OSError(errno.ENOSPC, 'No space left on device')
        return real_fsync(fd)

    monkeypatch.setattr(outputs.os, 'fsync', full_disk)
    with pytest.raises(EditorError, match='No space left'):
        session.save()
    assert ((bag / 'tags.xml').read_bytes(), (bag / 'tags.csv').read_bytes()) == before
    monkeypatch.undo()
    result = session.save()  # the disk has room again: no 409 blaming another editor
    assert result['merged'] is False
    assert read_tags(bag / 'tags.xml') == read_tags(bag / 'tags.csv') and read_tags(bag / 'tags.xml')[0].label == \
        'Renamed'
    session.close()
    assert not [p for p in bag.iterdir() if p.name.endswith(('.tmp', '.old'))]


# --- 8. formula-guarded cells in every CSV and the report ---------------------------------------------------

def test_item8_folder_names_are_inert_in_the_index_and_the_report(tmp_path):
    camera = '=HYPERLINK("evil.example","x")'
    _copy_short(tmp_path / 'tree' / camera, 'rec')
    broken = tmp_path / 'tree' / '@SUM(1+1)'
    broken.mkdir()
    (broken / 'metadata.yaml').write_text('not: [a bag\n')
    out = tmp_path / 'out'
    autotag.run([str(tmp_path / 'tree')], _settings(), out, jobs=1)
    with open(out / 'autotag_index.csv', newline='') as fh:
        cells = [c for row in csv.reader(fh) for c in row]
    assert any('HYPERLINK' in c for c in cells) and any('SUM' in c for c in cells)
    assert not [c for c in cells if c[:1] in ('=', '+', '-', '@', '\t', '\r')]
    report = (out / 'autotag_report.md').read_text()
    assert '| =HYPERLINK' not in report and "| '=HYPERLINK" in report


def test_item8_column_names_are_guarded_in_written_trajectory_csvs(tmp_path):
    from movement_common.datasets import read_trajectory_csv, write_labelled_dir
    from movement_common.trajectory import Sample

    t = np.linspace(0, 1, 5)
    paths = write_labelled_dir([Sample('a', t, np.column_stack([t, t]), meta={'columns': ['=cmd|x', 'y']})],
                               tmp_path)
    header = paths[0].read_text().splitlines()[0]
    assert header == "t,'=cmd|x,y"
    assert read_trajectory_csv(paths[0])[2] == ['=cmd|x', 'y']


# --- 9. one label rule everywhere -------------------------------------------------------------------------------

def test_item9_class_folder_names_follow_the_label_rule(tmp_path):
    from movement_common.datasets import DataError, load_labelled_dir
    from movement_common.recognizer import Recognizer

    for label in ('good', 'bad\nlabel'):
        (tmp_path / label).mkdir()
        (tmp_path / label / '0.csv').write_text('t,x,y\n0,0,0\n0.5,1,1\n1,2,2\n')
    with pytest.raises(DataError, match='U\\+000A'):
        load_labelled_dir(tmp_path)
    from movrec.registry import recognizer_class

    rec: Recognizer = recognizer_class('dtw')()
    t = np.linspace(0, 1, 20)
    with pytest.raises(ValueError, match='U\\+000A'):
        rec.fit([np.column_stack([t, t])] * 2, ['good', 'bad\nlabel'])


# --- the "also" list ----------------------------------------------------------------------------------------

@pytest.mark.parametrize('reader', ['trajectory', 'kinect', 'tags'])
def test_also_one_huge_csv_line_is_refused_before_it_is_split(tmp_path, reader):
    from movement_common.bags.kinect_csv import read_kinect_csv
    from movement_common.datasets import DataError, read_trajectory_csv
    from movement_common.tags import TagError

    line = '1,' * 2_000_000 + '1\n'  # 4 MB: 2 million cells
    path = tmp_path / ('tags.csv' if reader == 'tags' else 'x.csv')
    header = {'trajectory': 't,x\n', 'kinect': '', 'tags': 'label,start,end\n'}[reader]
    path.write_text(header + line)
    read = {'trajectory': read_trajectory_csv, 'kinect': read_kinect_csv, 'tags': read_tags}[reader]
    tracemalloc.start()
    with pytest.raises((DataError, BagError, TagError), match='longer than'):
        read(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 40 << 20  # the cells as strings were ~120 MB


def _editor(tmp_path, **kw):
    from movrec.tagging.editor.server import EditorServer
    from movrec.tagging.editor.session import EditorSession

    session = EditorSession(SHORT, tmp_path / 'tags.xml')
    server = EditorServer(session, 0, **kw)
    server.start()
    return session, server


def _exchange(port: int, data: bytes, wait: float = 5.0) -> bytes:
    with socket.create_connection(('127.0.0.1', port), timeout=wait) as sock:
        sock.sendall(data)
        out = b''
        with contextlib.suppress(TimeoutError, ConnectionResetError):
            while chunk := sock.recv(65536):
                out += chunk
    return out


def test_also_absolute_form_targets_and_http09_are_refused(tmp_path):
    session, server = _editor(tmp_path)
    port = server.server_address[1]
    host = f'127.0.0.1:{port}'
    try:
        for target in (f'http://{host}/api/state', f'http://{host}/api/frames?start=0&end=1'):
            answer = _exchange(port, f'GET {target} HTTP/1.1\r\nHost: {host}\r\nOrigin: http://evil.example\r\n'
                                     'Connection: close\r\n\r\n'.encode())
            assert answer.startswith(b'HTTP/1.1 400'), answer[:200]
            assert b'"tags"' not in answer
        answer = _exchange(port, b'GET /\r\n\r\n')
        assert answer.startswith(b'HTTP/1.1 505') and b'X-Frame-Options: DENY' in answer, answer[:300]
    finally:
        server.shutdown()
        server.server_close()
        session.close()


def test_also_silent_connections_cannot_lock_the_user_out(tmp_path, monkeypatch):
    import movrec.tagging.editor.server as server_module

    monkeypatch.setattr(server_module, 'HEADER_TIMEOUT_S', 600.0)  # they would hold their slots for ten minutes
    session, server = _editor(tmp_path, max_connections=8)
    port = server.server_address[1]
    silent = [socket.create_connection(('127.0.0.1', port), timeout=5) for _ in range(40)]
    try:
        answer = _exchange(port, f'GET /api/overview HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n'
                                 'Connection: close\r\n\r\n'.encode())
        assert answer.startswith(b'HTTP/1.1 200'), answer[:200]
    finally:
        for s in silent:
            s.close()
        server.shutdown()
        server.server_close()
        session.close()


@pytest.mark.parametrize('record_too', [False, True])
def test_also_a_narrowed_chunk_index_loses_no_message_silently(tmp_path, record_too):
    from movement_common.bags import read_body_streams

    bag = _copy_short(tmp_path)
    mcap = bag / 'lasa_short.mcap'
    chunk = _chunks(mcap)[0]
    data = bytearray(mcap.read_bytes())
    key = struct.pack('<QQQ', chunk.message_start_time, chunk.message_end_time, chunk.chunk_start_offset)
    at = data.find(key)
    assert at > 0 and data.find(key, at + 1) < 0
    narrowed = struct.pack('<Q', chunk.message_start_time + (chunk.message_end_time - chunk.message_start_time) // 10)
    data[at + 8:at + 16] = narrowed  # the chunk index's end time
    if record_too:  # the chunk record's own end time as well: only the messages themselves tell
        data[chunk.chunk_start_offset + 17:chunk.chunk_start_offset + 25] = narrowed
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match='the index is wrong'):
        read_body_streams(bag)
    if not record_too:  # rosbags' own reader (bag info, the frame reader) is refused the bag as well
        for read in (bag_info, read_frames):
            with pytest.raises(BagError, match='the index is wrong'):
                read(bag)
