"""Change points inside continuous activity: where the kind of movement changes (the ``actions`` profile).

A stillness-based segmenter ends an action only when the body rests. Real people often do not (UTKinect-Action3D:
they walk to the chair, sit down, stand up, pick something up, carry it away; several actions touch), so one
movement of the segmenter may hold several actions. Within each movement the kind of movement is described by a
small stream of speeds per frame (:data:`CHANNELS`), each a displacement over the activity's window per second,
as the activity itself:

- the torso's horizontal translation (walking, carrying),
- the torso's vertical movement (sitting down, standing up, bending to pick something up),
- the activity: the largest movement of the hands, elbows, head and knees relative to the torso (arm and hand
  work, posture).

The movement is split where the mean of that stream changes: binary segmentation (Scott and Knott 1974) of a
piecewise-constant mean with the squared error integrated over time, so the cost is in (m/s)^2 s whatever the
frame rate, and a split is kept only when it lowers the cost by more than ``split_penalty`` and leaves pieces of at
least ``min_duration_s``. One penalty for every recording: a movement whose kind does not change (a letter,
jumping in place) is not split.

The split is applied to each published movement as it is published (:class:`Splitter`): every piece but the last
is published for good; when the segmenter extends the movement (a revision) only the last piece and what follows
it are split again, so published pieces never change: the node's stream and the offline detection agree.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np

from .detection import Event, Segment

#: The kind stream's channels: the torso's horizontal and vertical speed
#: (:func:`motion_detector.actions.torso_streams`), the activity.
CHANNELS = ('walk', 'rise', 'activity')
#: The kind stream's columns: the speeds of :data:`CHANNELS`, then the arms' raise
#: (:func:`motion_detector.kinds.arm_raise`), which only the near pause reads.
SPEEDS = len(CHANNELS)
FLAT, UP = np.array([1.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])


def _weighted_cumsums(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Prefix sums of the frame weights (time each frame stands for), of w*x and of w*|x|^2."""
    n = t.size
    w = np.empty(n)
    if n == 1:
        w[:] = 1.0
    else:
        d = np.diff(t)
        w[0], w[-1] = d[0] / 2, d[-1] / 2
        w[1:-1] = (d[:-1] + d[1:]) / 2
    w = np.maximum(w, 1e-9)
    cw = np.concatenate([[0.0], np.cumsum(w)])
    cx = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(w[:, None] * x, axis=0)])
    cq = np.concatenate([[0.0], np.cumsum(w * np.einsum('ij,ij->i', x, x))])
    return cw, cx, cq


def split_points(t: np.ndarray, x: np.ndarray, penalty: float, min_len_s: float, max_splits: int = 32) -> list[int]:
    """Indices (into ``t``) where a new piece starts, by binary segmentation of a piecewise-constant mean.

    ``t`` (N,) increasing seconds, ``x`` (N, C) the stream (no NaN). The cost of a piece is its squared deviation
    from its mean, each frame weighted by the time it stands for; a split is kept when it lowers the cost by more
    than ``penalty`` and both pieces last at least ``min_len_s``.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float).reshape(t.size, -1)
    if penalty <= 0 or t.size < 4 or t[-1] - t[0] < 2 * min_len_s:
        return []
    cw, cx, cq = _weighted_cumsums(t, x)

    def cost(a: np.ndarray | int, b: np.ndarray | int) -> np.ndarray:
        w = cw[b] - cw[a]
        s = cx[b] - cx[a]
        return cq[b] - cq[a] - np.einsum('...j,...j->...', s, s) / w

    out: list[int] = []
    todo = [(0, t.size)]
    while todo and len(out) < max_splits:
        a, b = todo.pop()
        ks = np.arange(a + 1, b)
        ok = (t[ks] - t[a] >= min_len_s) & (t[b - 1] - t[ks] >= min_len_s)
        ks = ks[ok]
        if not ks.size:
            continue
        gain = cost(a, b) - cost(a, ks) - cost(ks, b)
        best = int(np.argmax(gain))
        if gain[best] <= penalty:
            continue
        k = int(ks[best])
        out.append(k)
        todo += [(a, k), (k, b)]
    return sorted(out)


def fill_gaps(x: np.ndarray) -> np.ndarray:
    """Untracked rows (NaN) take the last tracked value before them (the first tracked one at the start); 0
    where a channel is never tracked."""
    x = np.array(x, float)
    for c in range(x.shape[1]):
        col = x[:, c]
        ok = np.isfinite(col)
        if not ok.any():
            col[:] = 0.0
            continue
        idx = np.where(ok, np.arange(col.size), -1)
        idx = np.maximum.accumulate(idx)
        first = int(np.flatnonzero(ok)[0])
        idx[idx < 0] = first
        x[:, c] = col[idx]
    return x


class Splitter:
    """Splits each published movement of the activity segmenter at its change points (the module docstring).

    ``piece(start, end)`` turns a span into the event of one piece (the right hand's segment, or a drop); ``stream``
    gives the times and kind stream of the frames over a span. ``cuts(t, x)`` (default: :func:`split_points` with
    this penalty) gives the indices where pieces start, e.g. :class:`motion_detector.kinds.KindCuts`."""

    def __init__(self, penalty: float, min_len_s: float, cuts=None) -> None:
        self.penalty, self.min_len_s = penalty, min_len_s
        self.cuts = cuts
        self.reset()

    def reset(self) -> None:
        self._last_start: float | None = None
        """Start of the movement's last published piece (the one a revision extends); None: no movement yet."""
        self._last_edge: float | None = None
        """Where that piece was published to start (earlier than ``_last_start`` at a stream's first frame)."""
        self._last_revision = -1

    def split(self, ev: Event, stream, piece, first_t: float | None = None, early_s: float = 0.0) -> list[Event]:
        """The pieces of the segmenter's ``end`` event ``ev`` (any other event is returned as it is).

        A new movement that starts within ``early_s`` of the stream's first frame ``first_t`` starts at that frame
        (:func:`motion_detector.actions.stream_start_s`)."""
        if ev.kind != 'end' or ev.segment is None:
            return [ev]
        seg: Segment = ev.segment
        revising = ev.revision > 0 and self._last_start is not None
        lo = self._last_start if revising else seg.start
        if revising:
            first = self._last_edge
        elif first_t is not None and first_t <= lo <= first_t + early_s:
            first = first_t
        else:
            first = lo
        cuts: list[float] = []
        active = self.penalty > 0 if self.cuts is None else self.cuts.active
        if active and seg.end - lo >= 2 * self.min_len_s:
            t, x = stream(lo, seg.end)
            found = (split_points(t, x[:, :SPEEDS], self.penalty, self.min_len_s) if self.cuts is None
                     else self.cuts(t, x))
            cuts = [float(t[k]) for k in found]
        edges = [first, *cuts, seg.end]  # the kind stream is judged from lo, where the activity is measured
        out = []
        for i, (a, b) in enumerate(pairwise(edges)):
            last = i == len(edges) - 2
            revision = self._last_revision + 1 if (i == 0 and revising) else 0
            e = piece(a, b)
            if e.kind == 'end':
                e.segment.cut = seg.cut and last
                e.segment.decided, e.segment.first_decided = seg.decided, seg.first_decided
                e = Event('end', ev.t, segment=e.segment, span=(a, b), revision=revision,
                          final=ev.final if last else True)
                self._last_start, self._last_edge, self._last_revision = (lo if i == 0 else a), a, revision
            out.append(e)
        if ev.final:
            self.reset()
        return out
