"""The motion detector node's detection over a whole recording, fast: the node's own code, not a copy of it.

The node (:mod:`motion_detector.node`) does per frame: the torso updates the
:class:`~motion_detector.person_frame.PersonFrame`, the right hand goes into the
person frame and into :class:`~motion_detector.detection.MotionSegmenter`; the
frame is frozen from a movement's start event to its end or drop event.
:func:`detect_per_frame` is exactly that loop (the reference).

:func:`detect_recording` gives the same segments much faster. A house's
recordings are mostly idle, and while the segmenter is idle the frame is never
frozen, so nothing feeds back: blocks of idle frames go through
:meth:`PersonFrame.update_many` and :meth:`MotionSegmenter.advance_idle` as array
operations (velocities, sliding averages, pen depth, noise floor, threshold). At the
first frame that starts a movement the same objects continue frame by frame with
:meth:`MotionSegmenter.push` (boundary refinement, merging, bridging, freezing: the
node's code) until the segmenter is idle again. Running sums are summed afresh, so
filtered values agree with the loop to rounding (~1e-15 m/s); the tests check that
the segments are identical on the bundled bags and on synthesised multi-body ones.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .completion import Completion
from .detection import IDLE, DetectorConfig, Event, MotionSegmenter, Segment
from .person_frame import PersonFrame, to_person_many

#: First block of idle frames; it doubles while no movement starts, up to MAX_BLOCK.
FIRST_BLOCK, MAX_BLOCK = 256, 32768


class Cancelled(Exception):
    """The caller's ``cancelled`` event was set (a newer detection replaced this one)."""


@dataclass
class RecordingDetection:
    """Segments (absolute sensor time), drops, and the right hand in the person frame as the node hands it on."""

    segments: list[Segment]
    drops: list[Event]
    #: (N, 3) right hand in the person frame per frame (NaN where untracked): the node's ``right_hand``.
    hand_person: np.ndarray
    seconds: float = 0.0
    config: dict = field(default_factory=dict)

    @property
    def spans(self) -> list[tuple[float, float]]:
        return [(s.start, s.end) for s in self.segments]


class NodeLoop:
    """The node's per-frame step: person frame, segmenter, freezing on start, unfreezing on end or drop."""

    def __init__(self, config: DetectorConfig, frame_tau_s: float, completion: Completion | None = None) -> None:
        self.segmenter = MotionSegmenter(config, completion)
        self.frame = PersonFrame(frame_tau_s)
        self.segments: list[Segment] = []
        self.drops: list[Event] = []

    def step(self, t: float, hand: np.ndarray, torso: np.ndarray, torso_ok: bool) -> np.ndarray | None:
        if torso_ok and not self.frame.frozen:  # a frozen frame ignores the torso (update() returns at once)
            self.frame.update(t, *torso)
        h = None if np.isnan(hand[0]) else self.frame.to_person(hand[None, :])[0]
        self._events(self.segmenter.push(t, h))
        return h

    def _events(self, events: list[Event]) -> None:
        for ev in events:
            if ev.kind in ('start', 'resume'):
                self.frame.frozen = True
                continue
            if ev.kind == 'end':
                if ev.revision > 0:
                    self.segments[-1] = ev.segment  # the same movement, extended: offline only its last revision
                else:
                    self.segments.append(ev.segment)
                self.frame.frozen = not ev.final  # it may still go on, in the same frame
                continue
            if ev.kind == 'drop':
                self.drops.append(ev)
            self.frame.frozen = False

    def finish(self) -> None:
        self._events(self.segmenter.finish())


def _check(n: int, k: int, progress: Callable[[float], None] | None, cancelled: threading.Event | None) -> None:
    if cancelled is not None and cancelled.is_set():
        raise Cancelled()
    if progress is not None:
        progress(k / max(n, 1))


def detect_per_frame(t: np.ndarray, hand: np.ndarray, torso: np.ndarray, torso_ok: np.ndarray,
                     config: DetectorConfig | None = None, frame_tau_s: float = 1.0,
                     progress: Callable[[float], None] | None = None,
                     cancelled: threading.Event | None = None) -> RecordingDetection:
    """The node's loop, one frame at a time (the reference :func:`detect_recording` is tested against).

    ``t`` (N,) sensor seconds, increasing; ``hand`` (N, 3) common axes, NaN rows untracked;
    ``torso`` (N, 4, 3) and ``torso_ok`` (N,) as :func:`motion_detector.skeleton_input.hand_and_torso` gives.
    """
    began = time.perf_counter()
    cfg = config or DetectorConfig()
    loop = NodeLoop(cfg, frame_tau_s)
    t = np.asarray(t, float)
    out = np.full((t.size, 3), np.nan)
    for k in range(t.size):
        if k % 2000 == 0:
            _check(t.size, k, progress, cancelled)
        h = loop.step(float(t[k]), hand[k], torso[k], bool(torso_ok[k]))
        if h is not None:
            out[k] = h
    loop.finish()
    if progress is not None:
        progress(1.0)
    return RecordingDetection(loop.segments, loop.drops, out, time.perf_counter() - began, vars(cfg).copy())


def detect_recording(t: np.ndarray, hand: np.ndarray, torso: np.ndarray, torso_ok: np.ndarray,
                     config: DetectorConfig | None = None, frame_tau_s: float = 1.0,
                     progress: Callable[[float], None] | None = None,
                     cancelled: threading.Event | None = None) -> RecordingDetection:
    """:func:`detect_per_frame`'s result, idle stretches as array operations (see the module docstring)."""
    began = time.perf_counter()
    cfg = config or DetectorConfig()
    loop = NodeLoop(cfg, frame_tau_s)
    seg, frame = loop.segmenter, loop.frame
    t = np.asarray(t, float)
    hand = np.asarray(hand, float)
    n = t.size
    out = np.full((n, 3), np.nan)
    k, block = 0, FIRST_BLOCK
    while k < n:
        if seg.state == IDLE:
            _check(n, k, progress, cancelled)
            b1 = min(n, k + block)
            rots, origins, have = frame.update_many(t[k:b1], torso[k:b1], torso_ok[k:b1])
            hp = to_person_many(hand[k:b1], rots, origins, have)
            m = seg.advance_idle(t[k:b1], hp)
            out[k:k + m] = hp[:m]
            if m == b1 - k:
                k, block = b1, min(2 * block, MAX_BLOCK)
                continue
            frame.keep_first(m)  # the frame as it was after frame k + m - 1
            k, block = k + m, FIRST_BLOCK
        h = loop.step(float(t[k]), hand[k], torso[k], bool(torso_ok[k]))
        if h is not None:
            out[k] = h
        k += 1
    loop.finish()
    if progress is not None:
        progress(1.0)
    return RecordingDetection(loop.segments, loop.drops, out, time.perf_counter() - began, vars(cfg).copy())
