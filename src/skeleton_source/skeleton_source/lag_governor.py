"""The replay's back-pressure: when to hold the replay for a detector that falls behind, and for how long.

ROS-free, with an injected clock, so each rule is a unit test without DDS; the node only turns the detector's
``frames_received`` messages into :meth:`LagGovernor.report` calls and spins while a verdict says hold.

The rules (``max_lag_frames`` = *limit*, ``lag_timeout_s`` = *timeout*):

- **hold when ahead**: once the detector has reported at all, the replay holds while it has sent more than
  *limit* frames the detector has not counted; it goes on as soon as the count comes back within *limit*;
- **timeout**: a hold lasts at most *timeout*; then the replay goes on, and a detector whose count still does not
  move (dead, or its publisher replaced) holds nothing more until it counts again: otherwise every following frame
  would wait the whole timeout. The lag is counted afresh from there;
- **restart**: a count that goes backwards is a restarted detector counting from 0 again; the frames sent while it
  was away are lost, not waiting in its queue, so the lag starts again from there;
- **pacing**: the time held shifts the replay's pacing (the caller delays its :class:`~skeleton_source.replay.Pacer`
  by each released hold's ``held_s``), so the replay slows down instead of bursting; the total is in
  :attr:`LagGovernor.held_s`;
- **end**: after the last frame the replay waits until the detector has counted every frame (a graph stopped at
  the source's end would lose what is still in its queue), at most *timeout*, and at most *end_quiet_s* after the
  count last moved (frames lost while a restarted detector was away never come).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Verdict:
    """Hold or go. While ``hold``, the caller spins (at most ``for_s``) and asks again."""

    hold: bool
    for_s: float = 0.0
    """While holding: seconds left before the timeout releases the hold regardless."""
    held_s: float = 0.0
    """How long this hold (or end wait) lasted, once released; the replay's pacing shifts by it."""
    timed_out: bool = False
    """Released by the timeout (or, at the end, by a count that stopped moving), not by the detector catching up."""
    behind: int = 0
    """Frames sent that the detector has not counted."""


GO = Verdict(hold=False)


class LagGovernor:
    """The replay's flow control against one detector's count of frames received."""

    def __init__(self, max_lag_frames: int, timeout_s: float, end_quiet_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if max_lag_frames < 0:
            raise ValueError(f'max_lag_frames must be >= 0, not {max_lag_frames}')
        if timeout_s <= 0 or end_quiet_s <= 0:
            raise ValueError(f'timeout_s and end_quiet_s must be positive, not {timeout_s} and {end_quiet_s}')
        self.limit = max_lag_frames
        self.timeout_s = timeout_s
        self.end_quiet_s = end_quiet_s
        self.clock = clock
        #: The detector's count in the replay's frame numbering (None until it reports).
        self.received: int | None = None
        #: Total wall seconds held, and how many holds.
        self.held_s = 0.0
        self.n_holds = 0
        #: Wall seconds the end waited for the detector.
        self.end_wait_s = 0.0
        self._base = 0                        # replay frames sent before the detector's count started (restart)
        self._count = 0                       # the detector's last count, as it reported it
        #: The detector's count when a hold last timed out: no new hold until the count moves again.
        self._stalled: int | None = None
        self._moved_at = -float('inf')        # clock when the count last changed
        self._held_from: float | None = None  # clock when the current hold began
        self._end_from: float | None = None   # clock when the end wait began

    @property
    def enabled(self) -> bool:
        return self.limit > 0

    @property
    def stalled(self) -> bool:
        """A hold timed out and the detector has not counted since."""
        return self._stalled is not None

    def behind(self, sent: int) -> int | None:
        """Frames sent that the detector has not counted (None before it reported)."""
        return None if self.received is None else sent - self.received

    def report(self, count: int, sent: int) -> bool:
        """The detector has received ``count`` frames, while ``sent`` were sent. True: it was restarted (its count
        went backwards), the lag is counted afresh."""
        restarted = count < self._count
        if restarted:
            self._base = sent - count
        if count != self._count:
            self._moved_at = self.clock()
        self._count = count
        self.received = self._base + count
        if count != self._stalled:
            self._stalled = None
        return restarted

    def hold(self, sent: int) -> Verdict:
        """Before publishing frame ``sent + 1``: hold (spin, ask again) or go. A released hold says how long it was
        (for pacing) and whether the timeout released it (then nothing holds until the detector counts again)."""
        now = self.clock()
        if self._held_from is None:
            if not self.limit or self.received is None or sent - self.received <= self.limit or self.stalled:
                return GO
            self._held_from = now
            return Verdict(hold=True, for_s=self.timeout_s, behind=sent - self.received)
        behind = sent - self.received
        if behind <= self.limit:
            return self._release(now, timed_out=False, behind=behind)
        if now - self._held_from > self.timeout_s:
            # A detector that stopped counting must not hold every following frame for the whole timeout again;
            # once it counts again the lag starts afresh from here.
            self._stalled = self._count
            self._base = sent - self._count
            self.received = sent
            return self._release(now, timed_out=True, behind=behind)
        return Verdict(hold=True, for_s=self.timeout_s - (now - self._held_from), behind=behind)

    def _release(self, now: float, timed_out: bool, behind: int) -> Verdict:
        held = now - self._held_from
        self._held_from = None
        self.held_s += held
        self.n_holds += 1
        return Verdict(hold=False, held_s=held, timed_out=timed_out, behind=behind)

    def end(self, sent: int) -> Verdict:
        """After the last frame (``sent`` in all): wait until the detector has counted every frame. A verdict that
        goes with ``timed_out`` means frames were lost (``behind`` of them)."""
        if not self.limit or self.received is None or (self._end_from is None and self.stalled):
            return GO
        now = self.clock()
        if self._end_from is None:
            self._end_from = now
        started = self._end_from
        moved = max(started, self._moved_at)
        self.end_wait_s = now - started
        behind = sent - self.received
        if behind <= 0:
            return Verdict(hold=False, held_s=self.end_wait_s, behind=behind)
        if now - started > self.timeout_s or now - moved > self.end_quiet_s:
            return Verdict(hold=False, held_s=self.end_wait_s, timed_out=True, behind=behind)
        return Verdict(hold=True, for_s=min(self.timeout_s - (now - started), self.end_quiet_s - (now - moved)),
                       behind=behind)
