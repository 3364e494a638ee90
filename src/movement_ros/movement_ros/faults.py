"""Count bad inputs and log each kind once, with its count, instead of once per message.

A node fed a broken stream at 30 Hz must neither die nor flood its log. The
first occurrence of each kind is logged at once (with why); later ones are
only counted, and :meth:`FaultLog.summary` (called from a slow timer and at
shutdown) logs the kinds whose count changed since the last summary.
"""

from __future__ import annotations

from collections.abc import Callable


class FaultLog:
    """Per-kind counters with log-once semantics; ROS-free (takes a log function)."""

    def __init__(self, warn: Callable[[str], None]):
        self._warn = warn
        self.counts: dict[str, int] = {}
        self._reported: dict[str, int] = {}

    def report(self, kind: str, detail: str = '') -> None:
        """Count one fault of ``kind``; log it only the first time."""
        n = self.counts.get(kind, 0) + 1
        self.counts[kind] = n
        if n == 1:
            self._reported[kind] = 1
            extra = f': {detail}' if detail else ''
            self._warn(f'bad input [{kind}]{extra} (ignored; further ones are counted, not logged)')

    def summary(self, final: bool = False) -> str | None:
        """Log and return one line with every kind whose count grew since the last summary."""
        changed = {k: n for k, n in sorted(self.counts.items()) if final or n != self._reported.get(k)}
        if not changed or (final and not self.counts):
            return None
        self._reported.update(changed)
        line = ('bad input totals: ' if final else 'bad input so far: ') + ', '.join(
            f'{k} x{n}' for k, n in changed.items())
        self._warn(line)
        return line
