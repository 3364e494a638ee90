"""Opening input files: regular files only, judged on the open descriptor, never blocking, with a size bound."""

from __future__ import annotations

import os
import threading

import pytest

from movement_common.inputs import FileTooLarge, NotARegularFile, open_regular, read_text_bounded


def _within(seconds: float, fn):
    """Run ``fn`` in a thread; fail if it does not return in time (a blocked open)."""
    out: dict = {}

    def run() -> None:
        try:
            out['value'] = fn()
        except BaseException as exc:   # handed back to the test
            out['error'] = exc

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), 'blocked'
    if 'error' in out:
        raise out['error']
    return out.get('value')


def test_a_fifo_is_refused_at_once_instead_of_blocking(tmp_path):
    fifo = tmp_path / 'tags.xml'
    os.mkfifo(fifo)
    with pytest.raises(NotARegularFile, match='not a regular file'):
        _within(5.0, lambda: read_text_bounded(fifo, 100))


def test_a_directory_and_a_device_are_refused(tmp_path):
    for path in (tmp_path, '/dev/zero'):
        with pytest.raises(NotARegularFile):
            read_text_bounded(path, 100)


def test_a_symlink_to_a_regular_file_is_followed_and_text_is_bounded(tmp_path):
    target = tmp_path / 'real.yaml'
    target.write_text('a: 1\n', encoding='utf-8')
    link = tmp_path / 'link.yaml'
    link.symlink_to(target)
    assert read_text_bounded(link, 5) == 'a: 1\n'
    with pytest.raises(FileTooLarge) as exc:
        read_text_bounded(link, 4)
    assert exc.value.size == 5 and exc.value.limit == 4
    with pytest.raises(FileNotFoundError):
        read_text_bounded(tmp_path / 'missing', 4)


def test_open_regular_reads_text_with_the_asked_encoding_and_only_reads(tmp_path):
    path = tmp_path / 'd.csv'
    path.write_bytes('\ufefft,x\n0,1\n'.encode('utf-8'))
    with open_regular(path, 'r', encoding='utf-8-sig', newline='') as fh:
        assert fh.read() == 't,x\n0,1\n'
    with pytest.raises(ValueError, match='reads only'):
        open_regular(path, 'w')
