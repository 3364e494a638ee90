"""Test conditions applied to the replayed joint stream (ROS-free, so it is unit-tested alone).

``movrec replay-eval`` measures the graph under the thesis's test-data
modifications (section 4.1.1, :mod:`movement_common.corruption`). Offline they act
on a preprocessed letter; here they act on the skeleton stream *before* the motion
detector sees it, one tagged movement at a time (the tag file is the ground truth
of where the letters are):

- ``broken-pen``: inside each tag, the frames of two randomly placed, disjoint runs
  of 5 % of the movement's frames are not published (the placement is
  :func:`movement_common.corruption.broken_pen`'s). The stream then jumps, as the
  thesis's pen that stops writing for a moment; the detector sees a time gap.
- ``snr:DB``: inside each tag, every tracked joint gets Gaussian white noise whose
  variance per camera axis is the power of the movement's hand trajectory relative
  to its own start (mean square of ``hand - hand[0]``, the thesis's preprocessed
  letter starts at the origin) divided by 10^(DB/10). Frames outside tags stay
  clean, so the condition tests recognition, not an idle stream full of noise.
- ``broken-pen+snr:DB``: both.

Everything is seeded per tag (``seed``, tag index), so a slice of a bag
(``start_offset``/``duration``) corrupts its letters exactly as the full replay does.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from movement_common.bags import NOT_TRACKED, SkeletonFrame
from movement_common.corruption import Condition, broken_pen, parse_condition, signal_power
from movement_common.tags import Tag


@dataclass
class _TagPlan:
    tag: Tag
    stamps: list[int] = field(default_factory=list)
    hand: list[np.ndarray] = field(default_factory=list)
    dropped: set[int] = field(default_factory=set)
    sigma: np.ndarray | None = None
    rng: np.random.Generator | None = None


class StreamCondition:
    """Decides, frame by frame, whether a frame is published and with which joint positions."""

    def __init__(self, condition: Condition | str, tags: Sequence[Tag], seed: int = 0):
        self.condition = parse_condition(condition) if isinstance(condition, str) else condition
        self.tags = sorted(tags, key=lambda t: t.start_s)
        self.seed = int(seed)
        self._starts = [t.start_s for t in self.tags]
        self._plans = [_TagPlan(t) for t in self.tags]
        self.n_dropped = 0
        self.n_noisy = 0
        self._planned = self.is_original

    @property
    def is_original(self) -> bool:
        return not self.condition.broken_pen and self.condition.snr_db is None

    def _tag_index(self, t_s: float) -> int | None:
        k = bisect.bisect_right(self._starts, t_s + 1e-6) - 1
        return k if k >= 0 and self.tags[k].contains(t_s) else None

    def plan(self, frames: Iterable[SkeletonFrame]) -> StreamCondition:
        """One pass over the bag's frames: which frames each tag holds and its hand trajectory."""
        for f in frames:
            k = self._tag_index(f.stamp_s)
            if k is None:
                continue
            p = self._plans[k]
            p.stamps.append(int(f.stamp_ns))
            _, conf = f.right_hand()
            if conf != NOT_TRACKED:
                p.hand.append(f.positions[f.layout.index(f.layout.right_hand)].astype(float))
        for k, p in enumerate(self._plans):
            rng = np.random.default_rng([self.seed, k])
            n = len(p.stamps)
            if self.condition.broken_pen and n >= 3:
                _, deleted = broken_pen(np.arange(n, dtype=float)[:, None], rng)
                p.dropped = {s for s, d in zip(p.stamps, deleted) if d}
            if self.condition.snr_db is not None and len(p.hand) >= 2:
                h = np.asarray(p.hand)
                p.sigma = np.sqrt(signal_power(h - h[0]) / 10.0 ** (self.condition.snr_db / 10.0))
            p.rng = rng
            p.hand = []
        self._planned = True
        return self

    def apply(self, frame: SkeletonFrame) -> SkeletonFrame | None:
        """The frame to publish (the same object when unchanged), or None when the condition drops it."""
        if self.is_original:
            return frame
        if not self._planned:
            raise RuntimeError('StreamCondition.plan() must see the bag before apply()')
        k = self._tag_index(frame.stamp_s)
        if k is None:
            return frame
        p = self._plans[k]
        if int(frame.stamp_ns) in p.dropped:
            self.n_dropped += 1
            return None
        if p.sigma is None:
            return frame
        tracked = np.asarray(frame.confidence) != NOT_TRACKED
        noise = p.rng.standard_normal(frame.positions.shape) * p.sigma
        positions = np.where(tracked[:, None], frame.positions + noise, frame.positions)
        self.n_noisy += 1
        return replace(frame, positions=positions.astype(np.float32).astype(float), raw=None)
