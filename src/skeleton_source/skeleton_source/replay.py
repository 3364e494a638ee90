"""When to publish what: the replay schedule of one or more bags, ROS-free so it can be tested alone.

By default bags play one after the other in the order given (our bags share one
time base, so merging two recordings of one camera would interleave them). With
``together`` they play at once, merged by time on one sensor clock as
``ros2 bag play a b`` does: several cameras of one house recorded at the same
time, each bag one camera. Within a bag, frames keep their bag timestamps; the
schedule maps bag time to wall time through ``rate``. A loop or the next bag
starts again at its first frame, so bag time jumps back as with
``ros2 bag play --loop``.
"""

from __future__ import annotations

import heapq
import os
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from movement_common.bags import BagError, SkeletonBagReader, SkeletonFrame, bag_info


@dataclass
class Scheduled:
    frame: SkeletonFrame
    bag_index: int
    loop: int
    bag_time_s: float
    """Bag time of the frame (its log time), seconds: what /clock carries."""
    offset_s: float
    """Bag time since the first played frame of this pass, seconds."""


def check_bags(paths: Sequence[str | os.PathLike]) -> list[float]:
    """Fail early (BagError naming the bag) for a missing or unreadable bag; return each bag's duration (s)."""
    if not paths:
        raise BagError('no bag given (parameter bags)')
    return [bag_info(p, scan=False).duration_ns * 1e-9 for p in paths]


def schedule(paths: Sequence[str | os.PathLike], start_offset_s: float = 0.0, loop: bool = False,
             topics: Sequence[str] | None = None, body_ids: Sequence[int] | None = None,
             max_loops: int | None = None, duration_s: float = 0.0, together: bool = False) -> Iterator[Scheduled]:
    """Frames to publish, in order, with the bag time they belong to (frames before ``start_offset_s`` skipped,
    and after ``start_offset_s + duration_s`` when ``duration_s`` > 0: a slice of a bag, e.g. for quick tests).
    ``together``: every bag at once, merged by log time; offsets count from the earliest bag's first frame."""
    n = 0
    while True:
        if together:
            first = min(_first_log_time_s(p, topics, body_ids) for p in paths)
            passes = [_frames(p, k, n, topics, body_ids, first) for k, p in enumerate(paths)]
            yield from _sliced(heapq.merge(*passes, key=lambda s: s.bag_time_s), start_offset_s, duration_s)
        else:
            for k, path in enumerate(paths):
                yield from _sliced(_frames(path, k, n, topics, body_ids), start_offset_s, duration_s)
        n += 1
        if not loop or (max_loops is not None and n >= max_loops):
            return


def _sliced(items: Iterator[Scheduled], start_offset_s: float, duration_s: float) -> Iterator[Scheduled]:
    """The items from ``start_offset_s`` on (for ``duration_s`` when > 0), their offsets counted from there."""
    for item in items:
        if item.offset_s < start_offset_s:
            continue
        if duration_s > 0 and item.offset_s - start_offset_s > duration_s:
            break
        item.offset_s -= start_offset_s
        yield item


def _reader(path: str | os.PathLike, topics: Sequence[str] | None,
            body_ids: Sequence[int] | None) -> SkeletonBagReader:
    return SkeletonBagReader(path, topics=list(topics) if topics else None,
                             body_ids=list(body_ids) if body_ids else None, check=False)


def _first_log_time_s(path: str | os.PathLike, topics: Sequence[str] | None,
                      body_ids: Sequence[int] | None) -> float:
    with _reader(path, topics, body_ids) as reader:
        for frame in reader.frames():
            return frame.log_time_ns * 1e-9
    return float('inf')


def _frames(path: str | os.PathLike, k: int, loop: int, topics: Sequence[str] | None,
            body_ids: Sequence[int] | None, first: float | None = None) -> Iterator[Scheduled]:
    """One pass over one bag; offsets from ``first`` (default: the bag's own first frame)."""
    with _reader(path, topics, body_ids) as reader:
        for frame in reader.frames():
            t = frame.log_time_ns * 1e-9
            if first is None:
                first = t
            yield Scheduled(frame, k, loop, t, t - first)


class Pacer:
    """Maps bag time to wall time at ``rate``; restarts its origin at every jump back (loop, next bag)."""

    def __init__(self, rate: float):
        if rate <= 0:
            raise ValueError('rate must be positive')
        self.rate = rate
        self._origin: tuple[float, float] | None = None  # (wall, bag)
        self._last_bag: float | None = None

    def delay(self, seconds: float) -> None:
        """Shift every later frame by ``seconds`` of wall time (the replay was held back), so it does not burst."""
        if self._origin is not None:
            self._origin = (self._origin[0] + seconds, self._origin[1])

    def due(self, bag_t: float, wall_now: float) -> float:
        """Wall time at which the frame of bag time ``bag_t`` is due."""
        if self._origin is None or (self._last_bag is not None and bag_t < self._last_bag):
            self._origin = (wall_now, bag_t)
        self._last_bag = bag_t
        wall0, bag0 = self._origin
        return wall0 + (bag_t - bag0) / self.rate


class Lateness:
    """How late frames went out against their due time (wall ms), in 1 ms bins up to ``max_ms`` (bounded memory for
    a replay of any length): a replay that sends late is not real time, whatever the graph made of it."""

    def __init__(self, max_ms: int = 2000):
        self.bins = [0] * (int(max_ms) + 1)
        self.n = 0
        self.max_ms = 0.0

    def add(self, late_s: float) -> None:
        ms = max(0.0, 1000.0 * late_s)
        self.bins[min(len(self.bins) - 1, int(ms))] += 1
        self.n += 1
        self.max_ms = max(self.max_ms, ms)

    def percentile(self, q: float) -> float | None:
        """Upper edge of the bin holding the ``q`` percentile (ms), None before the first frame."""
        if not self.n:
            return None
        want, seen = q / 100.0 * self.n, 0
        for k, c in enumerate(self.bins):
            seen += c
            if seen >= want and c:
                return self.max_ms if k == len(self.bins) - 1 else float(k + 1)
        return self.max_ms

    def summary(self) -> dict[str, float | None]:
        return {'late_ms_p50': self.percentile(50), 'late_ms_p99': self.percentile(99),
                'late_ms_max': round(self.max_ms, 1)}


def restamp_cdr(raw: bytes, stamp_ns: int) -> bytes:
    """A message's CDR bytes with its leading ``std_msgs/Header`` stamp replaced (``Skeleton``: the header is its
    first field, so sec and nanosec are the 8 bytes after the 4-byte encapsulation). Cheap enough for every frame
    of 13 cameras, unlike deserialising and serialising again. Little-endian CDR only (what rclpy and the bag
    writers produce); ValueError for anything else."""
    if len(raw) < 12 or raw[0] != 0 or raw[1] not in (1, 3):
        raise ValueError('not a little-endian CDR message with a header')
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return b''.join((raw[:4], struct.pack('<iI', sec, nsec), raw[12:]))
