"""Running ``movrec`` in-process and checking that a bad input gives exactly one clear error line (test helper)."""

from __future__ import annotations

import re

from movrec.cli import main


def run(capsys, *argv) -> tuple[int, str, str]:
    """``movrec ARGV...`` in this process: exit code, stdout, stderr."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_error(capsys, argv, pattern: str, warnings_allowed: bool = False) -> str:
    """Exit 2 with exactly one ``movrec: error: ...`` line matching ``pattern`` and no traceback; with
    ``warnings_allowed``, ``movrec: warning:`` lines may come before it. Returns stderr."""
    code, _, err = run(capsys, *argv)
    assert code == 2, err
    assert 'Traceback' not in err
    lines = err.strip().splitlines()
    if warnings_allowed:
        lines = [ln for ln in lines if not ln.startswith('movrec: warning:')]
    assert len(lines) == 1 and lines[0].startswith('movrec: error: '), err
    assert re.search(pattern, lines[0]), lines[0]
    return err
