"""The one output writer: what it refuses to replace, what it leaves behind, the mode it gives, CSV cells."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from movement_common.outputs import (
    OutputError,
    check_output,
    check_output_dir,
    csv_cell_value,
    csv_safe_cell,
    open_atomic,
    write_text,
)


def test_a_symlink_is_refused_and_its_target_kept(tmp_path):
    target = tmp_path / 'precious.txt'
    target.write_text('keep me')
    link = tmp_path / 'out.npz'
    link.symlink_to(target)
    with pytest.raises(OutputError, match=r'out\.npz: is a symbolic link; refusing to replace it'):
        write_text(link, 'new')
    assert link.is_symlink() and target.read_text() == 'keep me'


@pytest.mark.parametrize(('path', 'pattern'), [
    ('/dev/null', r'/dev/null: is a character device; refusing to replace it'),
    ('/proc/self/movrec.json', r'refusing to write the output file into /proc'),
])
def test_devices_and_kernel_paths_are_refused(path, pattern):
    with pytest.raises(OutputError, match=pattern):
        check_output(path)
    assert not os.path.isfile('/dev/null')


def test_a_directory_or_a_file_as_parent_is_refused(tmp_path):
    (tmp_path / 'dir').mkdir()
    with pytest.raises(OutputError, match=r'dir: is a directory; refusing to replace it'):
        check_output(tmp_path / 'dir')
    (tmp_path / 'file').write_text('x')
    with pytest.raises(OutputError, match=r'file/x\.npz: cannot write the model file: a parent of it is a file'):
        check_output(tmp_path / 'file' / 'x.npz', 'model file')
    with pytest.raises(OutputError, match=r'file/a/b\.json: cannot write'):
        check_output(tmp_path / 'file' / 'a' / 'b.json')
    with pytest.raises(OutputError, match=r'is a file, not a directory'):
        check_output_dir(tmp_path / 'file')
    check_output(tmp_path / 'new' / 'deeper' / 'x.npz')  # missing directories are fine: they are created


@pytest.mark.parametrize('umask', [0o022, 0o027, 0o002])
def test_the_mode_follows_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        write_text(tmp_path / 'm.txt', 'x')
    finally:
        os.umask(old)
    assert (tmp_path / 'm.txt').stat().st_mode & 0o777 == 0o666 & ~umask


def test_an_error_midway_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / 'r.json'
    path.write_text('old')
    with pytest.raises(RuntimeError), open_atomic(path) as fh:
        fh.write('half')
        raise RuntimeError('disk gone')
    assert path.read_text() == 'old' and sorted(p.name for p in tmp_path.iterdir()) == ['r.json']


def test_sigterm_cleans_up_like_ctrl_c(tmp_path):
    """A process killed by SIGTERM while writing leaves neither its temporary file nor a destination."""
    script = textwrap.dedent(f'''
        import sys, time
        from movement_common.outputs import exit_on_sigterm, open_atomic
        exit_on_sigterm()
        try:
            with open_atomic({str(tmp_path / 'big.bin')!r}, 'wb') as fh:
                fh.write(b'x' * 1000)
                print('writing', flush=True)
                time.sleep(60)
        except KeyboardInterrupt:
            sys.exit(143)
    ''')
    proc = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'writing'
    assert any(p.name.startswith('.big.bin.') for p in tmp_path.iterdir())
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 143
    time.sleep(0.1)
    assert list(tmp_path.iterdir()) == []


def test_a_second_sigterm_ends_a_process_whose_first_was_swallowed():
    """Code that catches too much (here: every KeyboardInterrupt) must not make the process deaf to SIGTERM."""
    script = textwrap.dedent('''
        import time
        from movement_common.outputs import exit_on_sigterm
        exit_on_sigterm()
        try:
            print('ready', flush=True)
            time.sleep(60)
        except KeyboardInterrupt:
            print('swallowed', flush=True)
        time.sleep(60)
    ''')
    proc = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'ready'
        proc.send_signal(signal.SIGTERM)
        assert proc.stdout.readline().strip() == 'swallowed'
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == -signal.SIGTERM
    finally:
        proc.kill()
        proc.wait()


def test_exit_on_sigterm_gives_the_previous_handler_back():
    from movement_common.outputs import exit_on_sigterm

    before = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        restore = exit_on_sigterm()
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        restore()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a user's nohup-like choice is kept
        exit_on_sigterm()()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, before)


@pytest.mark.parametrize('text', ['=1+2', '+cmd', '-2+3', '@SUM(A1)', '\tx', '\rx', "'=x", "'", "''x", 'a=b',
                                  'plain', "it's"])
def test_csv_cells_a_spreadsheet_would_run_are_neutralised_and_read_back(text):
    cell = csv_safe_cell(text)
    assert not cell.startswith(('=', '+', '-', '@', '\t', '\r'))
    assert csv_cell_value(cell) == text


def test_a_full_disk_is_one_error_and_the_old_file_stays(tmp_path, monkeypatch):
    import errno

    path = tmp_path / 'r.json'
    path.write_text('old')

    def full(_fd):
        raise OSError(errno.ENOSPC, 'No space left on device')

    monkeypatch.setattr(os, 'fsync', full)
    with pytest.raises(OutputError, match=r'r\.json: cannot write the output file: No space left on device'):
        write_text(path, 'new')
    assert path.read_text() == 'old' and sorted(p.name for p in tmp_path.iterdir()) == ['r.json']


def test_a_bag_is_never_written_through_a_symlink(tmp_path):
    from movement_common.bags import BagError, SkeletonBagWriter

    (tmp_path / 'elsewhere').mkdir()
    (tmp_path / 'bag').symlink_to(tmp_path / 'elsewhere')
    with pytest.raises(BagError, match=r'bag: is a symbolic link, not a directory'):
        SkeletonBagWriter(tmp_path / 'bag', overwrite=True)


# --- several files as one change (issue 20: a tag file and its twin) -----------------------------------------

@pytest.mark.parametrize('no_hard_links', [False, True])
def test_write_together_puts_every_file_back_when_a_rename_fails(tmp_path, monkeypatch, no_hard_links):
    import errno

    from movement_common import outputs

    a, b = tmp_path / 'a.xml', tmp_path / 'a.csv'
    a.write_text('old a')
    b.write_text('old b')
    if no_hard_links:  # FAT, exFAT: the previous content is copied aside instead
        def no_link(*_a, **_k):
            raise OSError(errno.EPERM, 'Operation not permitted')

        monkeypatch.setattr(outputs.os, 'link', no_link)
    real_replace = os.replace

    def second_fails(src, dst):
        if str(dst) == str(b):
            raise OSError(errno.EIO, 'Input/output error')
        return real_replace(src, dst)

    monkeypatch.setattr(outputs.os, 'replace', second_fails)
    with pytest.raises(outputs.OutputError, match='none of them was changed'):
        outputs.write_together([(a, b'new a'), (b, b'new b')])
    assert (a.read_text(), b.read_text()) == ('old a', 'old b')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.csv', 'a.xml']
    monkeypatch.setattr(outputs.os, 'replace', real_replace)
    outputs.write_together([(a, b'new a'), (b, b'new b')])
    assert (a.read_text(), b.read_text()) == ('new a', 'new b')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.csv', 'a.xml']


def test_open_lock_never_follows_a_link_or_opens_a_fifo(tmp_path):
    from movement_common.outputs import OutputError, open_lock

    (tmp_path / 'dangling.lock').symlink_to(tmp_path / 'target')
    with pytest.raises(OutputError, match='symbolic link'):
        open_lock(tmp_path / 'dangling.lock')
    assert not (tmp_path / 'target').exists()
    os.mkfifo(tmp_path / 'fifo.lock')
    with pytest.raises(OutputError, match='FIFO'):
        open_lock(tmp_path / 'fifo.lock')
    with open_lock(tmp_path / 'new.lock') as fh:
        assert os.fstat(fh.fileno()).st_size == 0


def test_replace_dir_refuses_what_is_not_ours_with_its_own_type(tmp_path):
    from movement_common.outputs import NotReplacing, replace_dir, staging_dir

    (tmp_path / 'theirs').mkdir()
    staged = staging_dir(tmp_path / 'theirs')
    with pytest.raises(NotReplacing, match='not replacing it'):
        replace_dir(staged, tmp_path / 'theirs', lambda d: False, 'bag')


def test_a_signal_right_after_the_staging_directory_is_made_leaves_nothing(tmp_path, monkeypatch):
    """A SIGTERM (``Terminated``, a KeyboardInterrupt) between ``mkdtemp`` and the caller's ``try`` left a
    ``.NAME.partial-*`` directory behind under load (the make-bag SIGTERM test, beside two CPU hogs)."""
    from movement_common import outputs
    from movement_common.bags import SkeletonBagWriter

    def interrupted(*_args, **_kwargs):
        raise outputs.Terminated()

    monkeypatch.setattr(outputs.os, 'chmod', interrupted)
    with pytest.raises(outputs.Terminated):
        outputs.staging_dir(tmp_path / 'out')
    with pytest.raises(outputs.Terminated), SkeletonBagWriter(tmp_path / 'bag'):
        pass
    assert list(tmp_path.iterdir()) == []


def test_a_sigterm_while_the_staging_directory_is_made_waits_until_it_is_recorded(tmp_path, monkeypatch):
    """The signal is held while ``mkdtemp`` runs and the name is recorded, so whatever instruction it then lands
    on, :func:`remove_unfinished` (the command line's clean-up after an interrupt) finds the directory. Without
    the hold the handler ran inside ``mkdtemp`` and the directory was nobody's (CI, the make-bag SIGTERM test)."""
    import signal
    import tempfile

    from movement_common import outputs

    real_mkdtemp = tempfile.mkdtemp

    def signalled_mkdtemp(*args, **kwargs):
        name = real_mkdtemp(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)
        sum(range(1000))  # instructions on which an unheld handler would raise, before mkdtemp returns
        return name

    monkeypatch.setattr(outputs.tempfile, 'mkdtemp', signalled_mkdtemp)
    previous = signal.signal(signal.SIGTERM, outputs._raise_terminated)
    try:
        with pytest.raises(outputs.Terminated):
            outputs.staging_dir(tmp_path / 'out')
            sum(range(1000))  # a handler delivered after the return lands here, before any caller's try
    finally:
        signal.signal(signal.SIGTERM, previous)
    outputs.remove_unfinished()
    assert list(tmp_path.iterdir()) == []
    assert not any(name.startswith(str(tmp_path)) for name in outputs._unfinished)


def test_finished_outputs_leave_nothing_recorded(tmp_path):
    """Each temporary name is forgotten once renamed into place or removed: a long-running node that writes
    many files keeps no growing list, and :func:`remove_unfinished` can never touch a finished output."""
    from movement_common import outputs
    from movement_common.bags import SkeletonBagWriter

    before = set(outputs._unfinished)  # what earlier tests in this process left recorded on purpose
    outputs.write_text(tmp_path / 'a.txt', 'a')
    outputs.write_together([(tmp_path / 'a.txt', b'b'), (tmp_path / 'c.txt', b'c')])
    with SkeletonBagWriter(tmp_path / 'bag'):
        pass
    assert outputs._unfinished == before
    outputs.remove_unfinished()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.txt', 'bag', 'c.txt']
