"""Near pauses: where a continuous movement of the ``actions`` profile holds several actions, cut it between them.

The segmenter ends a movement only when the activity (:func:`motion_detector.actions.activity_many`) falls below
its off threshold for a while. People who go from one action to the next rarely do that: between two
interactions of PKU-MMD they step back to their marks and shuffle, the activity sinking from 0.5-1 m/s in the
action to 0.1-0.25 m/s for a few seconds, above the off threshold (0.07-0.15 m/s), so the two actions and the
steps between them were one movement (366 of the 501 actions without a tag of their own).

A *near pause* is a stretch of at least ``near_pause_s`` in which the body's movement (the largest of the kind
stream's speeds, :data:`motion_detector.changes.CHANNELS`: the limbs relative to the torso and the torso's own
translation, so a body that travels, jumping forward or walking, is not pausing) stays below ``near_pause_ratio``
times the movement's own high value of it (its 90th percentile, :data:`HIGH_QUANTILE`): low for this movement,
whatever the person's or the tracker's scale. The movement is cut at the stretch's slowest frame, provided the
pieces on either side last at least ``min_duration_s`` and each holds at least ``near_pause_active_s`` of frames
at or above that level: an action on either side, not only the raising or lowering of an arm (a letter written
in the air is a quick raise, seconds of slow writing, a quick lowering: without that condition the writing was
cut from its raise: 17 of the generated Azure house's 40 letters had a tag of their own instead of 33; with
1.2 s, 33 again); each piece then goes through the
change-point split of :mod:`motion_detector.changes` (which judges a change of the kind of movement, not a
pause). The level is the movement's own, so a movement whose activity never sinks for long relative to itself
(jumping in place, a skip) is not cut, and a short slowing inside an action (the turn of a wave, a hand at rest
for half a second) is not a pause.

A pure function of the kind stream over the span it is given, so the node (a revision re-splits only the last
published piece, :class:`motion_detector.changes.Splitter`), the per-frame path and the vectorised one cut at
the same frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from .changes import split_points

#: The movement's high activity, the reference of a near pause: this percentile of its frames' activity.
HIGH_QUANTILE = 90.0


def near_pauses(t: np.ndarray, motion: np.ndarray, ratio: float, hold_s: float, min_len_s: float,
                active_s: float = 0.0) -> list[int]:
    """Indices (into ``t``) where a near pause cuts the movement (see the module docstring); [] when ``ratio`` is 0.

    ``t`` (N,) increasing seconds, ``motion`` (N,) the body's movement per frame, m/s (no NaN); each piece a cut
    leaves lasts at least ``min_len_s`` and holds at least ``active_s`` of frames at or above the pause's level."""
    t = np.asarray(t, float)
    a = np.asarray(motion, float).reshape(-1)
    if ratio <= 0 or a.size < 4 or t[-1] - t[0] < 2 * min_len_s:
        return []
    level = ratio * float(np.percentile(a, HIGH_QUANTILE))
    dt = np.diff(t, prepend=t[0])
    high = np.concatenate([[0.0], np.cumsum(np.where(a >= level, dt, 0.0))])
    low = np.concatenate([[0], (a < level).astype(np.int8), [0]])
    edges = np.flatnonzero(np.diff(low))
    out: list[int] = []
    last, lastk = t[0], 0
    for s, e in zip(edges[::2], edges[1::2], strict=True):
        if t[e - 1] - t[s] < hold_s:
            continue
        k = s + int(np.argmin(a[s:e]))
        if (t[k] - last >= min_len_s and t[-1] - t[k] >= min_len_s
                and high[k] - high[lastk] >= active_s and high[-1] - high[k] >= active_s):
            out.append(k)
            last, lastk = t[k], k
    return out


@dataclass
class KindCuts:
    """Where a movement is cut: its near pauses, then each piece's change points (``split_penalty``)."""

    penalty: float
    min_len_s: float
    near_ratio: float = 0.0
    near_hold_s: float = 1.2
    near_active_s: float = 1.2

    @classmethod
    def of(cls, cfg) -> KindCuts:
        """The cuts a :class:`motion_detector.detection.DetectorConfig` asks for."""
        return cls(cfg.split_penalty, cfg.min_duration_s, cfg.near_pause_ratio, cfg.near_pause_s,
                   cfg.near_pause_active_s)

    @property
    def active(self) -> bool:
        return self.penalty > 0 or self.near_ratio > 0

    def __call__(self, t: np.ndarray, x: np.ndarray) -> list[int]:
        """Indices (into ``t``) where a new piece starts; ``x`` (N, 3) the kind stream
        (:data:`motion_detector.changes.CHANNELS`)."""
        t = np.asarray(t, float)
        x = np.asarray(x, float).reshape(t.size, -1)
        cuts = near_pauses(t, x.max(axis=1), self.near_ratio, self.near_hold_s, self.min_len_s, self.near_active_s)
        edges = [0, *cuts, t.size]
        out = list(cuts)
        for a, b in pairwise(edges):
            out += [a + k for k in split_points(t[a:b], x[a:b], self.penalty, self.min_len_s)]
        return sorted(out)
