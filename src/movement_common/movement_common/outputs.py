"""The one way this project writes an output file: checked first, written aside, renamed into place.

Every file the project writes (model files, JSON results, tag files, bags, exports, reports) goes
through here, so that a typo or a hostile path can never destroy something else:

- only a regular file (or nothing) is ever replaced: a symlink, a device node (``/dev/null``), a FIFO,
  a directory, anything under ``/proc``, ``/sys`` or ``/dev``, or a path whose parent is a file is
  refused with :class:`OutputError` naming the path;
- :func:`check_output` does that check on its own, so commands call it on ``--out``/``--json`` before
  the long work (training, evaluation, a replay) starts, not after;
- the data go to a temporary file in the same directory, flushed to disk, then renamed over the
  destination (atomic on POSIX): a reader sees the old file or the new one, never half of one;
- the new file's mode follows the umask (0666 & ~umask, as ``open()`` would make it), not
  ``mkstemp``'s 0600;
- the temporary file is removed on any exception, ``KeyboardInterrupt`` and ``SystemExit``
  included; :func:`exit_on_sigterm` turns SIGTERM into a ``KeyboardInterrupt`` so ``finally`` blocks (and
  these clean-ups) run on ``kill`` as on Ctrl-C.

Directories (a bag, an export) are built in a hidden staging directory beside the destination and
swapped in by :func:`replace_dir`. CSV cells that a spreadsheet would execute as a formula are
neutralised by :func:`csv_safe_cell` (OWASP "CSV injection") and read back by :func:`csv_cell_value`.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

from .inputs import open_regular

#: Trees that hold no user data: kernel interfaces and devices. Nothing is written there.
FORBIDDEN_ROOTS = ('/proc', '/sys', '/dev')
#: First characters that make a spreadsheet evaluate a cell (OWASP CSV injection), plus the quote we add.
CSV_FORMULA_CHARS = ('=', '+', '-', '@', '\t', '\r')


class OutputError(ValueError):
    """An output path that must not be written (not a regular file, no usable parent directory)."""


class NotReplacing(OutputError):
    """The destination exists and is not one of ours: refused (the caller may say so as a conflict), not failed."""


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, 'a symbolic link'), (stat.S_ISDIR, 'a directory'),
                       (stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
                       (stat.S_ISFIFO, 'a FIFO'), (stat.S_ISSOCK, 'a socket')):
        if test(mode):
            return name
    return 'not a regular file'


def _forbidden_root(path: Path) -> str | None:
    resolved = str(path.resolve(strict=False))
    return next((root for root in FORBIDDEN_ROOTS if resolved == root or resolved.startswith(root + '/')), None)


def _check_parent(path: Path, what: str) -> None:
    """The nearest existing ancestor must be a writable directory (missing ones are created later)."""
    parent = path.parent
    while True:
        try:
            st = parent.stat()
        except FileNotFoundError:
            if parent == parent.parent:
                return
            parent = parent.parent
            continue
        except NotADirectoryError:
            raise OutputError(f'{path}: cannot write the {what}: a parent of it is a file') from None
        except OSError as exc:
            raise OutputError(f'{path}: cannot write the {what}: {parent}: {exc.strerror}') from None
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(f'{path}: cannot write the {what}: {parent} is a file, not a directory')
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f'{path}: cannot write the {what}: no permission to write in {parent}')
        return


def _lstat_or_none(path: Path, cannot: str) -> os.stat_result | None:
    """``path.lstat()``, None when nothing is there yet; an :class:`OutputError` saying ``cannot`` otherwise."""
    try:
        return path.lstat()
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        raise OutputError(f'{path}: {cannot}: a parent of it is a file') from None
    except OSError as exc:
        raise OutputError(f'{path}: {cannot}: {exc.strerror}') from None


def check_output(path: str | os.PathLike, what: str = 'output file') -> Path:
    """Raise :class:`OutputError` unless ``path`` can be written as a regular file; return it as a Path.

    Call it before long work so a bad ``--out`` fails in a second, not after an hour.
    """
    path = Path(path)
    if not str(path) or path.name in ('', '.', '..'):
        raise OutputError(f'{path}: not a file name for the {what}')
    st = _lstat_or_none(path, f'cannot write the {what}')
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(f'{path}: is {_kind(st.st_mode)}; refusing to replace it with the {what}')
    root = _forbidden_root(path)
    if root:
        raise OutputError(f'{path}: refusing to write the {what} into {root}')
    _check_parent(path, what)
    return path


def check_output_dir(path: str | os.PathLike, what: str = 'output directory') -> Path:
    """Raise :class:`OutputError` unless ``path`` is a real directory or can be created as one."""
    path = Path(path)
    root = _forbidden_root(path)
    if root:
        raise OutputError(f'{path}: refusing to write the {what} into {root}')
    st = _lstat_or_none(path, f'cannot make the {what}')
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise OutputError(f'{path}: is {_kind(st.st_mode) if not stat.S_ISREG(st.st_mode) else "a file"}, '
                          f'not a directory; cannot use it as the {what}')
    if st is None:
        _check_parent(path, what)
    elif not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f'{path}: no permission to write in the {what}')
    return path


def current_umask() -> int:
    """The process umask, read without changing it where Linux tells it (``/proc/self/status``)."""
    try:
        for line in Path('/proc/self/status').read_text().splitlines():
            if line.startswith('Umask:'):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # fallback: briefly set and restore
    os.umask(mask)
    return mask


#: Temporary files and staging directories made here and not yet renamed into place or removed. A signal can
#: land between their creation and the caller's ``try`` (or its assignment); the command line removes what is
#: left here when it stops on Ctrl-C or SIGTERM (:func:`remove_unfinished`).
_unfinished: set[str] = set()


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait while a temporary name is made and recorded, so none of them exists unrecorded;
    a signal that came meanwhile is acted on (its previous handler called) right after. Held at Python level:
    ``pthread_sigmask`` would not do, the kernel hands a process signal to any thread that does not block it
    (numpy's and DDS's threads) and Python then runs the handler in the main thread all the same. Only the main
    thread runs signal handlers; elsewhere nothing needs holding."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous: dict[int, Any] = {}
    try:
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, lambda n, _frame: pending.append(n))
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        for signum in pending:
            handler = previous.get(signum)
            if callable(handler):
                handler(signum, None)
            elif handler in (signal.SIG_DFL, None):
                signal.raise_signal(signum)


def _mkstemp_recorded(directory: Path, prefix: str, suffix: str) -> tuple[int, str]:
    with _signals_held():
        fd, name = tempfile.mkstemp(dir=directory, prefix=prefix, suffix=suffix)
        _unfinished.add(name)
    return fd, name


def _finished(name: str | os.PathLike) -> None:
    """``name`` was renamed into place or removed: no longer a leftover."""
    _unfinished.discard(os.fspath(name))


def _remove_temp(name: str | os.PathLike) -> None:
    with contextlib.suppress(OSError):
        os.unlink(name)
    _finished(name)


def remove_unfinished() -> None:
    """Remove every temporary file and staging directory this process made and did not finish: called by the
    command line after an interrupt, for the few instructions where the callers' own clean-up cannot see them."""
    for name in sorted(_unfinished):
        if os.path.isdir(name) and not os.path.islink(name):
            shutil.rmtree(name, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                os.unlink(name)
        _finished(name)


def _temp_beside(path: Path, what: str) -> tuple[int, str]:
    """A new temporary file in ``path``'s directory (O_EXCL, an unpredictable name), made with its parents."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return _mkstemp_recorded(path.parent, f'.{path.name}.', '.tmp')
    except OSError as exc:
        raise OutputError(f'{path}: cannot write the {what}: {exc.strerror or exc}') from None


@contextlib.contextmanager
def open_atomic(path: str | os.PathLike, mode: str = 'w', what: str = 'output file',
                encoding: str | None = 'utf-8', newline: str | None = None) -> Iterator[IO[Any]]:
    """A file object for writing ``path`` atomically (see the module docstring); ``mode`` is ``'w'`` or ``'wb'``.

    The destination appears only when the ``with`` block ends without an exception.
    """
    if mode not in ('w', 'wb'):
        raise ValueError(f'open_atomic: mode {mode!r}, use "w" or "wb"')
    path = check_output(path, what)
    fd, tmp = _temp_beside(path, what)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
        if mode == 'wb':
            fh = os.fdopen(fd, 'wb')
        else:
            fh = os.fdopen(fd, 'w', encoding=encoding, newline=newline)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        check_output(path, what)  # nothing swapped in meanwhile (a symlink planted during the work)
        os.replace(tmp, path)
        _finished(tmp)
    except BaseException as exc:
        _remove_temp(tmp)
        if isinstance(exc, OSError):  # a full disk, a quota, an I/O error: one line, the old file intact
            raise OutputError(f'{path}: cannot write the {what}: {exc.strerror or exc}') from None
        raise


def write_bytes(path: str | os.PathLike, data: bytes, what: str = 'output file') -> Path:
    with open_atomic(path, 'wb', what) as fh:
        fh.write(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str, what: str = 'output file') -> Path:
    with open_atomic(path, 'w', what) as fh:
        fh.write(text)
    return Path(path)


def write_json(path: str | os.PathLike, data: Any, what: str = 'JSON file', indent: int | None = 1) -> Path:
    """JSON written atomically (NaN is written as Python's ``json`` does: a result is never lost over it)."""
    return write_text(path, json.dumps(data, indent=indent) + '\n', what)


def write_with(path: str | os.PathLike, writer: Callable[[IO[bytes]], None], what: str = 'output file') -> Path:
    """Let ``writer(fh)`` fill a binary file (``np.savez``, ``fig.savefig``) that is then renamed into place."""
    with open_atomic(path, 'wb', what) as fh:
        writer(fh)
    return Path(path)


def copy_file(src: str | os.PathLike, dst: str | os.PathLike, what: str = 'copy') -> Path:
    """Copy a regular file's bytes to ``dst`` atomically (a backup before a save); a FIFO or device as ``src``
    is refused (:class:`~movement_common.inputs.NotARegularFile`), never read."""
    with open_regular(src) as fin, open_atomic(dst, 'wb', what) as fout:
        shutil.copyfileobj(fin, fout)
    return Path(dst)


def write_together(files: Sequence[tuple[str | os.PathLike, bytes]], what: str = 'output file') -> list[Path]:
    """Several files replaced as one: every one is written and flushed aside first, then all are renamed into
    place; if any cannot be written (a full disk), none is replaced. Should a rename fail half way, the ones
    already renamed get their previous content back (kept as a hard link meanwhile), so the files never
    disagree (a tag file and its twin)."""
    staged: list[tuple[Path, str]] = []
    kept: list[tuple[Path, str | None]] = []
    try:
        for dest, data in files:
            dest = check_output(dest, what)
            fd, tmp = _temp_beside(dest, what)
            staged.append((dest, tmp))
            try:
                os.fchmod(fd, 0o666 & ~current_umask())
                with os.fdopen(fd, 'wb') as fh:
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as exc:
                raise OutputError(f'{dest}: cannot write the {what}: {exc.strerror or exc}') from None
        for dest, _tmp in staged:
            check_output(dest, what)
            old = None
            if dest.exists():
                old = _link_aside(dest)
            kept.append((dest, old))
        for dest, tmp in staged:
            os.replace(tmp, dest)
            _finished(tmp)
    except BaseException as exc:
        done = {d for d, t in staged if not os.path.lexists(t)}
        for dest, old in kept:
            if dest in done:
                with contextlib.suppress(OSError):
                    if old is not None:
                        os.replace(old, dest)
                    else:
                        os.unlink(dest)
        for _dest, tmp in staged:
            _remove_temp(tmp)
        for _dest, old in kept:
            if old is not None:
                _remove_temp(old)
        if isinstance(exc, OSError):
            raise OutputError(f'cannot write the {what}s: {exc.strerror or exc}; none of them was changed') from None
        raise
    for _dest, old in kept:
        if old is not None:
            _remove_temp(old)
    return [Path(d) for d, _ in staged]


def _link_aside(path: Path) -> str:
    """``path``'s previous content kept beside it under an unpredictable name while a group of files is replaced:
    a hard link (``link`` never follows or replaces what is at the new name), or where the file system has none
    (FAT, exFAT: a USB stick) a copy into an ``O_EXCL`` temporary file."""
    for _ in range(8):
        aside = str(path.with_name(f'.{path.name}.{secrets.token_hex(8)}.old'))
        try:
            with _signals_held():
                os.link(path, aside, follow_symlinks=False)
                _unfinished.add(aside)
            return aside
        except FileExistsError:
            continue
        except OSError as exc:
            if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EMLINK, errno.EXDEV):
                raise
            fd, aside = _mkstemp_recorded(path.parent, f'.{path.name}.', '.old')
            try:
                with open_regular(path) as fin, os.fdopen(fd, 'wb') as fout:
                    shutil.copyfileobj(fin, fout)
            except BaseException:
                _remove_temp(aside)
                raise
            return aside
    raise OutputError(f'{path}: cannot keep the previous file aside')


def open_lock(path: str | os.PathLike) -> IO[bytes]:
    """A lock file opened (created if missing) for ``flock``: never through a symbolic link (``O_NOFOLLOW``: a
    dangling link would create its target, anywhere), without blocking (a FIFO), and only a regular file;
    :class:`OutputError` otherwise. Nothing is written into it."""
    path = Path(path)
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0)
    try:
        fd = os.open(path, flags, 0o666 & ~current_umask())
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(f'{path}: is a symbolic link; refusing to use it as a lock file') from None
        raise OutputError(f'{path}: cannot open the lock file: {exc.strerror or exc}') from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f'{path}: is {_kind(st.st_mode)}; refusing to use it as a lock file')
        os.set_blocking(fd, True)
        return os.fdopen(fd, 'rb')
    except BaseException:
        os.close(fd)
        raise


def staging_dir(dest: str | os.PathLike) -> Path:
    """A fresh hidden directory beside ``dest`` to build a directory output in (``.NAME.partial-XXXXXXXX``: made
    by ``mkdtemp``, an unpredictable name that nothing planted can be at; mode as ``mkdir`` gives it)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with _signals_held():  # a SIGTERM between mkdtemp and the caller's try left the directory behind under load
        name = tempfile.mkdtemp(dir=dest.parent, prefix=f'.{dest.name}.partial-')
        _unfinished.add(name)
    staging = Path(name)
    try:
        os.chmod(staging, 0o777 & ~current_umask())
    except BaseException:
        discard_staging(staging)
        raise
    return staging


def discard_staging(staging: str | os.PathLike) -> None:
    """Remove a staging directory from :func:`staging_dir` (what is left of it once its content was moved)."""
    shutil.rmtree(staging, ignore_errors=True)
    _finished(staging)


def replace_dir(staged: str | os.PathLike, dest: str | os.PathLike, may_replace: Callable[[Path], bool],
                what: str = 'output directory') -> Path:
    """Move the finished directory ``staged`` to ``dest``; an existing ``dest`` is replaced only when it is a
    real directory and ``may_replace(dest)`` says it is one of ours (a bag, an earlier export)."""
    staged, dest = Path(staged), Path(dest)
    check_output_dir(dest, what)
    old = None
    if dest.exists():
        if not may_replace(dest):
            raise NotReplacing(f'{dest}: exists and is not a {what} this program wrote; not replacing it')
        old = dest.parent / f'.{dest.name}.old-{secrets.token_hex(8)}'  # unpredictable: nothing planted there
        os.replace(dest, old)
    try:
        os.replace(staged, dest)
    except BaseException:
        if old is not None:
            os.replace(old, dest)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return dest


class Terminated(KeyboardInterrupt):
    """Raised by the SIGTERM handler of :func:`exit_on_sigterm`: unwinds exactly like Ctrl-C (every handler of
    ``KeyboardInterrupt`` stops its work cleanly); the command line then exits with 143 (128 + SIGTERM)."""


def _raise_terminated(_signum: int, _frame: object) -> None:
    # A second TERM ends the process at once (as a second Ctrl-C would): if the first one's clean-up hangs, or
    # code that catches too much swallowed it, the process must still be stoppable without SIGKILL.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    raise Terminated()


def exit_on_sigterm() -> Callable[[], None]:
    """SIGTERM raises :class:`Terminated` (a ``KeyboardInterrupt``) in the main thread, so ``finally`` blocks run
    and temporary files and ``.partial`` directories are removed, as on Ctrl-C. Returns a function that puts
    the previous handler back (a caller that runs a command in-process, such as a test, keeps its own)."""
    previous = signal.getsignal(signal.SIGTERM)
    if previous in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _raise_terminated)
        return lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return lambda: None


def csv_safe_cell(text: str) -> str:
    """A text cell a spreadsheet shows as text: one ``'`` before a leading ``= + - @``, tab, CR or ``'``."""
    return "'" + text if text.startswith((*CSV_FORMULA_CHARS, "'")) else text


def csv_cell_value(cell: str) -> str:
    """Undo :func:`csv_safe_cell`: the quote is dropped only where it was added."""
    if cell.startswith("'") and cell[1:2] and cell[1] in (*CSV_FORMULA_CHARS, "'"):
        return cell[1:]
    return cell
