"""The recognizer's book of movements in progress: which hand points go into which movement, and when a movement
is over. ROS-free (the recognizer node feeds it from ``motion/samples`` and ``motion/segments``), with an
injectable clock, so every case below is a unit test without DDS.

A movement is named as the detector names it: (camera, body id, movement number). The book keeps

- **open** movements: ACTIVE samples are arriving; each has its online recognition state (partials);
- **held** movements: their segment was recognized, but they may still go on (the detector then re-publishes
  them extended, revision + 1): further ACTIVE samples continue the same buffer;
- per body, the newest **closed** number: samples still queued behind a movement's segment (a lagging
  subscriber) open no new buffer, since partials after the final are wasted work.

A body's numbers only grow while one detector runs (MotionSample: "increments at each start, 0 before the
first"). A restarted detector (a respawn) starts again at 0 *with the same body ids* (``1_1`` is the first
appearance of sensor body 1 in that run), so a sample whose number is lower than the newest one seen for that
body means a new detector: the body's whole record is forgotten. Without that, the new run's movement 1 was
taken for the old, already recognized movement 1 (no partials), or continued an old held buffer (partials mixed
with an old letter), and old movements stayed open until evicted. The one case numbers cannot tell is a new
detector whose first sample seen is ACTIVE with the old run's newest number (its idle samples all lost): that
movement then gets no partials; its final never depends on the book (the segment carries the whole path).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Generic, Protocol, TypeVar

#: (camera, body id, movement number): one body's movement, as MotionSample and MovementSegment name it.
MovementKey = tuple[str, str, int]
#: (camera, body id).
BodyKey = tuple[str, str]


class PointSink(Protocol):
    """What a buffer feeds (``movement_common.online.OnlineMovement``): ValueError for a point not after the last."""

    def add(self, t: float, p: Sequence[float]) -> None: ...


M = TypeVar('M', bound=PointSink)


@dataclass
class MovementBuffer(Generic[M]):
    """One body's movement in progress: its online recognition state and when it was last read out."""

    key: MovementKey
    movement: M
    last_partial_t: float = -math.inf
    """Sensor time of the newest point of the last partial read-out (the partial rate counts sensor time)."""
    touched: float = 0.0
    """Book clock time of the last point: the longest untouched buffer goes first when too many are open."""
    last_t: float = -math.inf
    """Sensor time of the last point."""

    def push(self, t: float, p: Sequence[float], now: float) -> bool:
        """Add one point; False (not added) when it is not later than the last one."""
        try:
            self.movement.add(t, p)   # the recognizer's incremental state advances with every point
        except ValueError:
            return False
        self.last_t = t
        self.touched = now
        return True


@dataclass
class SampleResult(Generic[M]):
    """What one sample did: the buffer that took its point (then a partial may be due), or why none did."""

    buffer: MovementBuffer[M] | None = None
    fault: tuple[str, str] | None = None
    """(kind, detail) of a bad sample, for the node's fault log."""
    dropped: list[MovementKey] = field(default_factory=list)
    """Open movements dropped to make room (``max_open``): the node reports them."""
    restarted: bool = False
    """This sample showed the body's detector was restarted (its numbers went back): the body starts afresh."""


class MovementBook(Generic[M]):
    """Open, held and closed movements of every body, fed sample by sample and segment by segment.

    ``new_movement()`` makes the recognition state of a new movement; ``max_open`` bounds the open movements
    (bodies x cameras; the longest untouched by ``clock`` goes first) and the held ones; ``clock`` (seconds,
    default :func:`time.monotonic`) only orders buffers by when they were last touched."""

    def __init__(self, new_movement: Callable[[], M], max_open: int = 64,
                 clock: Callable[[], float] = time.monotonic):
        if max_open < 1:
            raise ValueError(f'max_open must be at least 1, not {max_open}')
        self.new_movement = new_movement
        self.max_open = int(max_open)
        self.clock = clock
        self.open: dict[MovementKey, MovementBuffer[M]] = {}
        #: Movements whose segment was recognized, kept while they may still go on (a revision): newest last.
        self.held: dict[MovementKey, MovementBuffer[M]] = {}
        #: Per body: the newest movement whose segment was recognized (newest body last).
        self.closed: dict[BodyKey, int] = {}
        #: Per body: the newest movement number its samples carried (a lower one means a restarted detector);
        #: the body seen last is last.
        self.newest: dict[BodyKey, int] = {}
        self.n_restarts = 0

    def __len__(self) -> int:
        return len(self.open)

    def __iter__(self) -> Iterator[MovementBuffer[M]]:
        return iter(list(self.open.values()))

    # -- input -------------------------------------------------------------------------------------
    def sample(self, key: MovementKey, active: bool, t: float, p: Sequence[float]) -> SampleResult[M]:
        """One MotionSample: ``active`` (ACTIVE state), sensor time ``t``, hand ``p`` (NaN when untracked)."""
        body, number = key[:2], int(key[2])
        result: SampleResult[M] = SampleResult(restarted=self._note_number(body, number))
        if not active:
            # This body is idle: its movements up to this one are over (their segments may still come).
            for k in [k for k in self.open if k[:2] == body and k[2] <= number]:
                del self.open[k]
            return result
        buf = self.open.get(key)
        if buf is None and key in self.held:
            buf = self.open[key] = self.held.pop(key)  # a published movement goes on: its partials too
        if buf is None:
            if number <= self.closed.get(body, 0):
                return result  # that movement is already recognized (its segment overtook these samples)
            buf, result.dropped = self._open(key)
        if not all(math.isfinite(v) for v in p):
            return result  # the motion detector already reports untracked hands
        if not buf.push(t, p, self.clock()):
            result.fault = ('hand stamp out of order', f'body {key[1]}: {t:.3f} s after {buf.last_t:.3f} s')
            return result
        result.buffer = buf
        return result

    def segment(self, key: MovementKey) -> None:
        """The movement's segment came (it is recognized now): it is over for now, its late samples open nothing,
        and if it goes on (revision + 1) its samples continue its buffer."""
        body, number = key[:2], int(key[2])
        buf = self.open.pop(key, None)
        if buf is not None:
            self.held[key] = buf
            while len(self.held) > self.max_open:
                del self.held[next(iter(self.held))]
        self.closed[body] = max(number, self.closed.pop(body, 0))  # re-inserted: newest last
        while len(self.closed) > 4 * self.max_open:
            del self.closed[next(iter(self.closed))]

    def forget_body(self, body: BodyKey) -> None:
        """Drop everything known of one body (its detector was restarted, or it is gone)."""
        for book in (self.open, self.held):
            for k in [k for k in book if k[:2] == body]:
                del book[k]
        self.closed.pop(body, None)
        self.newest.pop(body, None)

    # -- inside ------------------------------------------------------------------------------------
    def _note_number(self, body: BodyKey, number: int) -> bool:
        """Follow the body's newest number; True (and the body forgotten) when it went back: a new detector."""
        newest = self.newest.get(body)
        restarted = newest is not None and number < newest
        if restarted:
            self.forget_body(body)
            self.n_restarts += 1
        self.newest.pop(body, None)  # re-inserted: the body seen last is last
        self.newest[body] = number if restarted or newest is None else max(newest, number)
        while len(self.newest) > 4 * self.max_open:
            del self.newest[next(iter(self.newest))]
        return restarted

    def _open(self, key: MovementKey) -> tuple[MovementBuffer[M], list[MovementKey]]:
        dropped: list[MovementKey] = []
        while len(self.open) >= self.max_open:
            oldest = min(self.open, key=lambda k: self.open[k].touched)
            dropped.append(oldest)
            del self.open[oldest]
        # Older movements of the same body are over (a lost end sample must not keep them open).
        for book in (self.open, self.held):
            for k in [k for k in book if k[:2] == key[:2] and k[2] < key[2]]:
                del book[k]
        buf = MovementBuffer(key, self.new_movement(), touched=self.clock())
        self.open[key] = buf
        return buf, dropped
