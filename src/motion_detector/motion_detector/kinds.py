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

**The arms' rest** (``near_pause_rest``, actions 0.5; 0 = off). The activity alone cannot tell a held posture
from a pause: handshaking, hugging, patting a back hold a contact with the arms raised and nearly still, and were
cut inside (43 of PKU-MMD's even half, 58 more also shared a tag), while between interactions people lower
their arms to their sides. So a frame pauses only with both forearms near rest (:func:`arm_raise`, the forearm's
elevation in the person frame, at most ``near_pause_rest``: about 60 degrees from hanging), the arms raised count
as action for ``near_pause_active_s`` (a gentle handshake is slower than the punch beside it), and a return to
rest between two arm actions (each side of it holds :data:`RAISED_SIDE_S` with the arms raised) is a pause after
the shorter ``near_pause_rest_s`` even while the person steps back (motion up to :data:`REST_LEVEL_RATIO` times
the level): the gaps between PKU-MMD's actions are a median 1.3 s. Legs-only actions (a series of jumps, the
arms at rest throughout) keep the activity's rule.

A pure function of the kind stream over the span it is given, so the node (a revision re-splits only the last
published piece, :class:`motion_detector.changes.Splitter`), the per-frame path and the vectorised one cut at
the same frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from .changes import SPEEDS, split_points

#: The movement's high activity, the reference of a near pause: this percentile of its frames' activity.
HIGH_QUANTILE = 90.0


#: Where the arms' raise (:func:`arm_raise`) comes from among the action joints
#: (:data:`motion_detector.actions.ACTION_ROLES`): (hand, elbow) columns of the right and the left arm.
ARMS = ((0, 2), (1, 3))
#: A return to rest (``near_pause_rest``) may move this many times the near pause's level (people step back to
#: their marks while lowering their arms); chosen on PKU-MMD's even half (1.0-2.0 tried).
REST_LEVEL_RATIO = 1.4
#: A return to rest cuts after ``near_pause_rest_s`` only between arm actions: the movement holds at least this
#: much time (s) with the arms raised on each side of it (a series of jumps, the arms at rest, is not cut).
RAISED_SIDE_S = 0.5


def arm_raise(points: np.ndarray) -> np.ndarray:
    """(N,) how far the forearms are raised from hanging at rest: 1 + the larger of both arms' elevation (the
    hand's height above the elbow over the forearm's length, in the person frame: y up the spine), so 0 hanging
    straight down, 1 level, 2 straight up; NaN where neither arm is tracked. Scale-free, so any person and
    tracker. ``points`` (N, K, 3) the action joints in the person frame (the first four: the hands, the elbows);
    all NaN when ``K < 4``."""
    p = np.asarray(points, float)
    if p.ndim != 3 or p.shape[1] < 4:
        return np.full(p.shape[0] if p.ndim else 0, np.nan)
    out = np.full(p.shape[0], -np.inf)
    for h, e in ARMS:
        d = p[:, h] - p[:, e]
        with np.errstate(invalid='ignore', divide='ignore'):
            out = np.fmax(out, d[:, 1] / np.sqrt(np.einsum('ij,ij->i', d, d)))
    out += 1.0
    out[~np.isfinite(out)] = np.nan
    return out


def _runs(mask: np.ndarray) -> np.ndarray:
    """(M, 2) start and end (exclusive) of each run of True in ``mask``."""
    return np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))).reshape(-1, 2)


def near_pauses(t: np.ndarray, motion: np.ndarray, ratio: float, hold_s: float, min_len_s: float,
                active_s: float = 0.0, raised: np.ndarray | None = None, rest: float = 0.0,
                rest_s: float = 0.0) -> list[int]:
    """Indices (into ``t``) where a near pause cuts the movement (see the module docstring); [] when ``ratio`` is 0.

    ``t`` (N,) increasing seconds, ``motion`` (N,) the body's movement per frame, m/s (no NaN); each piece a cut
    leaves lasts at least ``min_len_s`` and holds at least ``active_s`` of active frames: at or above the pause's
    level, or (with ``rest``) the arms raised. With ``rest`` > 0 and ``raised`` (N,) the arms'
    :func:`arm_raise`, a pause needs the arms near rest (raise at most ``rest``): a held posture (hands together,
    at another person) is no pause; and a return to rest between arm actions (:data:`RAISED_SIDE_S`) is one after
    ``rest_s``, its motion below :data:`REST_LEVEL_RATIO` times the level."""
    t = np.asarray(t, float)
    a = np.asarray(motion, float).reshape(-1)
    if ratio <= 0 or a.size < 4 or t[-1] - t[0] < 2 * min_len_s:
        return []
    level = ratio * float(np.percentile(a, HIGH_QUANTILE))
    dt = np.diff(t, prepend=t[0])
    low = a < level
    regions: list[tuple[int, int]]
    if rest > 0 and raised is not None:
        at_rest = np.asarray(raised, float).reshape(-1) <= rest
        active = ~low | ~at_rest
        up = np.concatenate([[0.0], np.cumsum(np.where(at_rest, 0.0, dt))])
        regions = [(s, e) for s, e in _runs(low & at_rest) if t[e - 1] - t[s] >= hold_s]
        regions += [(s, e) for s, e in _runs((a < REST_LEVEL_RATIO * level) & at_rest)
                    if t[e - 1] - t[s] >= rest_s and min(up[s], up[-1] - up[e]) >= RAISED_SIDE_S]
        regions.sort()
    else:
        active = ~low
        regions = [(s, e) for s, e in _runs(low) if t[e - 1] - t[s] >= hold_s]
    high = np.concatenate([[0.0], np.cumsum(np.where(active, dt, 0.0))])
    merged: list[list[int]] = []
    for s, e in regions:  # a return to rest inside a long low stretch is one pause
        if merged and s < merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], e)
        else:
            merged.append([s, e])
    out: list[int] = []
    last, lastk = t[0], 0
    for s, e in merged:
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
    near_rest: float = 0.0
    near_rest_s: float = 0.6

    @classmethod
    def of(cls, cfg) -> KindCuts:
        """The cuts a :class:`motion_detector.detection.DetectorConfig` asks for."""
        return cls(cfg.split_penalty, cfg.min_duration_s, cfg.near_pause_ratio, cfg.near_pause_s,
                   cfg.near_pause_active_s, cfg.near_pause_rest, cfg.near_pause_rest_s)

    @property
    def active(self) -> bool:
        return self.penalty > 0 or self.near_ratio > 0

    def __call__(self, t: np.ndarray, x: np.ndarray) -> list[int]:
        """Indices (into ``t``) where a new piece starts; ``x`` (N, 3) the kind stream's speeds
        (:data:`motion_detector.changes.CHANNELS`), or (N, 4) with the arms' :func:`arm_raise` after them."""
        t = np.asarray(t, float)
        x = np.asarray(x, float).reshape(t.size, -1)
        speeds = x[:, :SPEEDS]
        raised = x[:, SPEEDS] if x.shape[1] > SPEEDS else None
        cuts = near_pauses(t, speeds.max(axis=1), self.near_ratio, self.near_hold_s, self.min_len_s,
                           self.near_active_s, raised, self.near_rest, self.near_rest_s)
        x = speeds  # the change points judge the kind of movement, not the posture
        edges = [0, *cuts, t.size]
        out = list(cuts)
        for a, b in pairwise(edges):
            out += [a + k for k in split_points(t[a:b], x[a:b], self.penalty, self.min_len_s)]
        return sorted(out)
