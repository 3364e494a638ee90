"""Actions: any movement of the hands, arms, head or legs relative to the torso (the ``actions`` profile).

The ``letters`` profile follows one joint, the right hand, through a virtual pen in a writing plane: right for
letters written in the air, wrong for what people do in a house (drinking, brushing hair with the left hand,
sitting down, picking something up). Here every frame gives, for each of a few joints of both sides
(:func:`action_joints`: both hands, both elbows, the head, both knees) in the person frame
(:mod:`motion_detector.person_frame`, origin between the shoulders), its displacement over the last
``window_s`` divided by the time it took; the *activity* is the largest of them. A displacement over a window,
like the letters' averaged velocity, lets sensor jitter cancel while a movement keeps its direction; the
largest joint makes either hand, or the legs, count on their own instead of being diluted by the still ones.

The activity goes through the letters' own :class:`~motion_detector.detection.MotionSegmenter` (automatic
threshold from the noise floor, hysteresis, merging, minimum and maximum duration, bridging, boundary
refinement at the slowest instant): the segmenter is handed a point moving along a line at the activity's
speed (its position is the activity integrated over time), with its own velocity averaging off, so its
filtered speed *is* the activity. Nothing of the letters path changes. Each movement's trajectory, for the
recognizers and the export, is the right hand in the person frame over the movement's span.

The person frame is not frozen during an action: an action may move the torso itself (sitting down, bending to
pick something up), and the frame follows it.

:class:`ActionSegmenter` is fed one frame at a time (the node); :func:`detect_actions` runs the same over a
whole recording with the activity as array operations and the segmenter's idle stretches vectorised
(:meth:`MotionSegmenter.advance_idle`), equal to the frame-by-frame loop.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from movement_common.layouts import Layout

from .changes import FLAT, UP, Splitter, fill_gaps
from .detection import IDLE, DetectorConfig, Event, MotionSegmenter, Segment, keep_revision
from .kinds import KindCuts, arm_raise
from .person_frame import torso_point

#: Joints whose movement relative to the torso is an action, by role; the first name a layout has is used.
ACTION_ROLES: tuple[tuple[str, ...], ...] = (
    ('HandRight', 'HAND_RIGHT'), ('HandLeft', 'HAND_LEFT'),
    ('ElbowRight', 'ELBOW_RIGHT'), ('ElbowLeft', 'ELBOW_LEFT'),
    ('Head', 'HEAD'),
    ('KneeRight', 'KNEE_RIGHT'), ('KneeLeft', 'KNEE_LEFT'),
)
#: The segmenter's own velocity average covers only the current frame: the activity is already a windowed one.
INNER_WINDOW_S = 1e-6
#: Offline, an idle block of the activity line ends after this many frames that may start a movement, those
#: whose activity is above ``LOWEST_START`` times the lowest threshold (a margin for the line's rounding): a
#: block's length changes only the work, never the result (:meth:`MotionSegmenter.advance_idle`).
IDLE_CANDIDATES, LOWEST_START = 4, 0.999


def action_joints(layout: Layout) -> list[str]:
    """The joints of ``layout`` whose movement relative to the torso is an action (see :data:`ACTION_ROLES`)."""
    names = set(layout.joints)
    out = []
    for role in ACTION_ROLES:
        found = next((n for n in role if n in names), None)
        if found is not None:
            out.append(found)
    return out


def inner_config(cfg: DetectorConfig) -> DetectorConfig:
    """The segmenter's settings on the activity line: no pen, no plane, no averaging of its own."""
    return replace(cfg, window_s=INNER_WINDOW_S, plane_only=False, pen_depth_m=0.0, max_depth_ratio=0.0)


def activity_many(t: np.ndarray, points: np.ndarray, window_s: float, max_gap_s: float) -> np.ndarray:
    """Activity per frame: the largest joint displacement over ``window_s`` per second (m/s).

    ``t`` (N,) increasing, ``points`` (N, K, 3) person frame, NaN where a joint is untracked. The reference of
    frame k is the last frame at or before ``t_k - window_s``; it must be at most ``window_s + max_gap_s`` back.
    NaN where no joint is tracked in the frame; 0 where no reference exists yet.
    """
    t = np.asarray(t, float)
    p = np.asarray(points, float)
    n = t.size
    out = np.full(n, np.nan)
    if n == 0:
        return out
    tracked = np.any(np.all(np.isfinite(p), axis=2), axis=1)
    ref = np.searchsorted(t, t - window_s, side='right') - 1
    has = (ref >= 0) & (t - t[np.maximum(ref, 0)] <= window_s + max_gap_s)
    r = np.maximum(ref, 0)
    with np.errstate(invalid='ignore', divide='ignore'):
        disp = np.sqrt(np.add.reduce((p - p[r]) ** 2, axis=2)) / (t - t[r])[:, None]
    disp = np.where(has[:, None] & np.isfinite(disp), disp, -np.inf)
    best = disp.max(axis=1) if p.shape[1] else np.full(n, -np.inf)
    out[tracked] = np.maximum(best[tracked], 0.0)
    return out


def torso_streams(t: np.ndarray, torso: np.ndarray, window_s: float, max_gap_s: float) -> np.ndarray:
    """(N, 2) the torso's horizontal and vertical speed per frame (``torso`` (N, 3) common axes, y up, NaN where
    untracked), each a displacement over ``window_s`` per second as the activity (:func:`activity_many`)."""
    torso = np.asarray(torso, float).reshape(-1, 3)
    return np.column_stack([activity_many(t, (torso * FLAT)[:, None], window_s, max_gap_s),
                            activity_many(t, (torso * UP)[:, None], window_s, max_gap_s)])


class ActivitySignal:
    """:func:`activity_many` one frame at a time (the same arithmetic)."""

    def __init__(self, window_s: float, max_gap_s: float) -> None:
        self.window_s, self.max_gap_s = window_s, max_gap_s
        self._hist: deque[tuple[float, np.ndarray]] = deque()

    def reset(self) -> None:
        self._hist.clear()

    def push(self, t: float, points: np.ndarray) -> float | None:
        """Activity of frame ``t`` (None when no joint is tracked: the frame is untracked)."""
        p = np.asarray(points, float)
        self._hist.append((t, p))
        while len(self._hist) > 1 and self._hist[1][0] <= t - self.window_s:
            self._hist.popleft()
        if not np.any(np.all(np.isfinite(p), axis=1)):
            return None
        t0, p0 = self._hist[0]
        if not (t0 <= t - self.window_s and t - t0 <= self.window_s + self.max_gap_s):
            return 0.0
        with np.errstate(invalid='ignore', divide='ignore'):
            disp = np.sqrt(np.add.reduce((p - p0) ** 2, axis=1)) / (t - t0)
        disp = disp[np.isfinite(disp)]
        return max(float(disp.max()), 0.0) if disp.size else 0.0


def hand_segment(seg: Segment, t: np.ndarray, hand: np.ndarray) -> Segment | None:
    """The movement ``seg`` (found on the activity line) as the right hand's trajectory over its span, the hand's
    gaps bridged; None when the hand is tracked in fewer than two of its frames."""
    sel = np.flatnonzero((t >= seg.start - 1e-9) & (t <= seg.end + 1e-9))
    ts, hs = t[sel], hand[sel]
    ok = np.all(np.isfinite(hs), axis=1)
    if ok.sum() < 2:
        return None
    lo, hi = np.flatnonzero(ok)[[0, -1]]
    ts, hs, ok = ts[lo:hi + 1], hs[lo:hi + 1], ok[lo:hi + 1]
    x = np.column_stack([np.interp(ts, ts[ok], hs[ok, k]) for k in range(3)])
    return Segment(ts, x, int((~ok).sum()), seg.cut)


def hand_piece(t: np.ndarray, hand: np.ndarray, start: float, end: float, at: float) -> Event:
    """The ``end`` event of the right hand's trajectory over [``start``, ``end``] (a piece of a movement), or the
    ``drop`` that says why there is none; ``at`` is the event's time."""
    seg = hand_segment(Segment(np.array([start, end]), np.zeros((2, 3))), t, hand)
    if seg is None:
        return Event('drop', at, reason='right hand not tracked during the action', span=(start, end))
    return Event('end', at, segment=seg, span=(start, end))


def stream_start_s(cfg: DetectorConfig) -> float:
    """How close to a stream's first frame a movement's start must be for it to start at that frame.

    The activity of a frame needs a reference ``window_s`` back, so nothing moves for the first ``window_s`` of a
    stream, and a movement already in progress when the stream begins (a clip cut in the action, a body that
    comes into view moving) was found ``window_s`` late, plus what the boundary refinement may move
    (``refine_s``, its speeds averaged over ``refine_window_s``). MSR Action3D's clips: starts a median 0.47 s
    late, 65 of 543 by more than 0.5 s; at the first frame, 92.9 % of the clips have both boundaries within 0.5 s
    (84.1 % before)."""
    return cfg.window_s + cfg.refine_s + cfg.refine_window_s / 2


def make_splitter(cfg: DetectorConfig) -> Splitter:
    """The splitter of a profile's movements: near pauses (:mod:`motion_detector.kinds`), then change points
    (:mod:`motion_detector.changes`)."""
    return Splitter(cfg.split_penalty, cfg.min_duration_s, KindCuts.of(cfg))


class ActionSegmenter:
    """The node's segmenter for the ``actions`` profile: push each frame's action joints and right hand."""

    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.cfg = config or DetectorConfig()
        self.inner = MotionSegmenter(inner_config(self.cfg))
        self.signal = ActivitySignal(self.cfg.window_s, self.cfg.max_bridge_s)
        self.walk = ActivitySignal(self.cfg.window_s, self.cfg.max_bridge_s)
        self.rise = ActivitySignal(self.cfg.window_s, self.cfg.max_bridge_s)
        self.splitter = make_splitter(self.cfg)
        self._line = 0.0
        self._line_t: float | None = None
        self._hand_t: deque[float] = deque()
        self._hand: deque[np.ndarray] = deque()
        self._kind: deque[np.ndarray] = deque()
        self._first_t: float | None = None

    @property
    def cfg(self) -> DetectorConfig:
        return self._cfg

    @cfg.setter
    def cfg(self, cfg: DetectorConfig) -> None:
        """New settings at run time (the node's ``ros2 param set``): the segmenter's and the signal's."""
        self._cfg = cfg
        if hasattr(self, 'inner'):
            self.inner.cfg = inner_config(cfg)
            for sig in (self.signal, self.walk, self.rise):
                sig.window_s, sig.max_gap_s = cfg.window_s, cfg.max_bridge_s
            self.splitter.penalty, self.splitter.min_len_s = cfg.split_penalty, cfg.min_duration_s
            self.splitter.cuts = KindCuts.of(cfg)

    def reset(self) -> None:
        self.inner.reset()
        for sig in (self.signal, self.walk, self.rise):
            sig.reset()
        self.splitter.reset()
        self._line, self._line_t = 0.0, None
        self._hand_t.clear()
        self._hand.clear()
        self._kind.clear()
        self._first_t = None

    @property
    def state(self) -> str:
        return self.inner.state

    @property
    def in_movement(self) -> bool:
        return self.inner.in_movement

    @property
    def last_t(self) -> float | None:
        return self.inner.last_t

    def push(self, t: float, points: np.ndarray | None, hand: np.ndarray | None,
             torso: np.ndarray | None = None) -> list[Event]:
        """Feed one frame: ``points`` (K, 3) the :func:`action_joints` in the person frame (NaN rows untracked,
        None when nothing is), ``hand`` (3,) the right hand there (None when untracked), ``torso`` (3,) the body's
        position in common axes (:func:`motion_detector.person_frame.torso_point`; None when untracked)."""
        if self.inner.last_t is not None and t <= self.inner.last_t:
            raise ValueError(f'time must increase ({t} after {self.inner.last_t})')
        if self._first_t is None:
            self._first_t = t
        events = self._gap(t)
        a = None if points is None else self.signal.push(t, points)
        if a is not None:
            if self._line_t is not None:
                self._line += a * (t - self._line_t)
            self._line_t = t
        self._hand_t.append(t)
        self._hand.append(np.full(3, np.nan) if hand is None else np.asarray(hand, float).reshape(3))
        body = np.full(3, np.nan) if torso is None else np.asarray(torso, float).reshape(3)
        walk, rise = self.walk.push(t, (body * FLAT)[None]), self.rise.push(t, (body * UP)[None])
        raised = np.nan if points is None else float(arm_raise(np.asarray(points, float)[None])[0])
        self._kind.append(np.array([np.nan if v is None else v for v in (walk, rise, a)] + [raised]))
        events += self.inner.push(t, None if a is None else np.array([self._line, 0.0, 0.0]))
        out = self._pieces(events)
        if self.inner.state == IDLE:
            keep = self.cfg.pad_s + self.cfg.refine_s + 1.0
            while self._hand_t and self._hand_t[0] < t - keep:
                self._hand_t.popleft()
                self._hand.popleft()
                self._kind.popleft()
        return out

    def finish(self) -> list[Event]:
        return self._pieces(self.inner.finish())

    def _gap(self, t: float) -> list[Event]:
        """No frame for longer than ``max_bridge_s`` (the recording or the tracker paused): an action in progress
        ends at the last frame before the gap instead of being dropped as untracked."""
        return ends_at_gap(self.inner, t)

    def _pieces(self, events: list[Event]) -> list[Event]:
        """The segmenter's events with each movement split at its change points, each piece the right hand's."""
        if not any(e.kind == 'end' for e in events):
            return events
        t = np.asarray(self._hand_t)
        hand = np.asarray(self._hand).reshape(-1, 3)
        kind = np.asarray(self._kind).reshape(-1, 4)

        def stream(lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
            sel = (t >= lo - 1e-9) & (t <= hi + 1e-9)
            return t[sel], fill_gaps(kind[sel])

        out: list[Event] = []
        for ev in events:
            out += self.splitter.split(ev, stream, lambda a, b, at=ev.t: hand_piece(t, hand, a, b, at),
                                       self._first_t, stream_start_s(self.cfg))
        return out


def keep_events(segments: list[Segment], drops: list[Event], events: list[Event]) -> None:
    """Offline: the segments (each movement its last revision) and the drops of :class:`ActionSegmenter` events."""
    for ev in events:
        if ev.kind == 'end':
            keep_revision(segments, ev.segment, ev.revision)
        elif ev.kind == 'drop':
            drops.append(ev)


def make_segmenter(cfg: DetectorConfig) -> MotionSegmenter | ActionSegmenter:
    """The segmenter of a profile's signal: the letters' on the hand, or the actions' on the body."""
    return ActionSegmenter(cfg) if cfg.signal == 'body' else MotionSegmenter(cfg)


def ends_at_gap(inner: MotionSegmenter, t: float) -> list[Event]:
    """:meth:`ActionSegmenter._gap` on the segmenter of the activity line."""
    if inner.in_movement and inner.last_t is not None and t - inner.last_t > inner.cfg.max_bridge_s:
        return inner.finish()
    return []


def line_positions(t: np.ndarray, activity: np.ndarray) -> np.ndarray:
    """(N, 3) points on the activity line (NaN rows where the activity is): :meth:`ActionSegmenter.push`'s."""
    valid = np.isfinite(activity)
    vi = np.flatnonzero(valid)
    steps = np.zeros(vi.size)
    if vi.size > 1:
        steps[1:] = activity[vi[1:]] * (t[vi[1:]] - t[vi[:-1]])
    out = np.full((t.size, 3), np.nan)
    out[vi, 0] = np.cumsum(steps)
    out[vi, 1:] = 0.0
    return out


# --- a whole recording ---------------------------------------------------------------------------------------

def body_joints(layout: Layout) -> list[str]:
    """Joints to read for either profile: the letters' (right hand, torso), then the :func:`action_joints`."""
    from .skeleton_input import detector_joints

    first = detector_joints(layout)
    return first + [j for j in action_joints(layout) if j not in first]


#: Frames taken into the person frame together: the arrays of a block (rotations, smoothing, joints, activity)
#: stay in the cache instead of being allocated, page-faulted and freed for the whole recording at once.
PERSON_BLOCK = 8192


def person_frames(t: np.ndarray, torso: np.ndarray, torso_ok: np.ndarray, frame_tau_s: float,
                  block: int = PERSON_BLOCK) -> Iterator[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]]:
    """``(lo, hi, rotations, origins, have)`` of frames ``lo:hi``: the person frame of every frame, never frozen
    (as the node's for actions), one :class:`PersonFrame` through :meth:`PersonFrame.update_many` block after
    block, its smoothing carried across."""
    from .person_frame import PersonFrame

    frame = PersonFrame(frame_tau_s)
    for lo in range(0, t.size, block):
        hi = min(t.size, lo + block)
        yield lo, hi, *frame.update_many(t[lo:hi], torso[lo:hi], torso_ok[lo:hi])


def to_person_points(points: np.ndarray, rotations: np.ndarray, origins: np.ndarray, have: np.ndarray) -> np.ndarray:
    """(M, K, 3) camera points in each frame's person frame: :func:`motion_detector.person_frame.to_person_many`
    for every joint at once, ``(p - origin) @ R^T`` per frame (the identity where no frame exists yet)."""
    if have.all():  # the usual block: a frame exists at every frame; no copies of the selected frames
        return np.matmul(points - origins[:, None, :], np.swapaxes(rotations, 1, 2))
    out = points.copy()
    out[have] = np.matmul(points[have] - origins[have][:, None, :], np.swapaxes(rotations[have], 1, 2))
    return out


def person_points(t: np.ndarray, points: np.ndarray, torso: np.ndarray, torso_ok: np.ndarray,
                  frame_tau_s: float, block: int = PERSON_BLOCK) -> np.ndarray:
    """(N, K, 3) camera points in the person frame of every frame (:func:`person_frames`)."""
    t, p = np.asarray(t, float), np.asarray(points, float)
    out = np.empty_like(p)
    for lo, hi, rots, origins, have in person_frames(t, torso, torso_ok, frame_tau_s, block):
        out[lo:hi] = to_person_points(p[lo:hi], rots, origins, have)
    return out


def person_activity(t: np.ndarray, points: np.ndarray, hand: np.ndarray, torso: np.ndarray, torso_ok: np.ndarray,
                    frame_tau_s: float, window_s: float, max_gap_s: float, block: int = PERSON_BLOCK,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The activity (:func:`activity_many`) of the action ``points`` (N, K, 3) in the person frame, the right
    ``hand`` (N, 3) there and the arms' raise (:func:`motion_detector.kinds.arm_raise`, for the near pause): the
    values of :func:`activity_many` over :func:`person_points` of ``points`` and ``hand`` together, a block of
    :func:`person_frames` at a time, never an (N, K, 3) array of the recording.

    A frame's reference lies at most ``window_s + max_gap_s`` back, so each block's activity is computed with
    the person points of the frames that far (twice, against rounding) before it in front."""
    n = t.size
    activity, hand_p, raised = np.empty(n), np.empty((n, 3)), np.empty(n)
    back = 2.0 * (window_s + max_gap_s)
    start, kept = 0, np.empty((0, points.shape[1], 3))  # the frames start:lo the next block refers back to
    for lo, hi, rots, origins, have in person_frames(t, torso, torso_ok, frame_tau_s, block):
        person = to_person_points(np.concatenate([points[lo:hi], hand[lo:hi, None]], axis=1), rots, origins, have)
        hand_p[lo:hi] = person[:, -1]
        raised[lo:hi] = arm_raise(person[:, :-1])
        joints = np.concatenate([kept, person[:, :-1]])
        activity[lo:hi] = activity_many(t[start:hi], joints, window_s, max_gap_s)[lo - start:]
        if hi < n:
            after = max(start, int(np.searchsorted(t, t[hi] - back, side='left')))
            start, kept = after, joints[after - start:]
    return activity, hand_p, raised


def body_point(torso: np.ndarray, torso_ok: np.ndarray) -> np.ndarray:
    """(N, 3) the body's position per frame (:func:`motion_detector.person_frame.torso_point` of the torso joints that
    :func:`motion_detector.skeleton_input.hand_and_torso` gives), NaN where the torso is unusable."""
    out = torso_point(np.asarray(torso, float)[:, 2], np.asarray(torso, float)[:, 3])
    out[~np.asarray(torso_ok, bool)] = np.nan
    return out


def detect_actions(t: np.ndarray, points: np.ndarray, hand: np.ndarray, torso: np.ndarray, torso_ok: np.ndarray,
                   config: DetectorConfig, frame_tau_s: float = 1.0, per_frame: bool = False,
                   progress=None, cancelled=None):
    """The ``actions`` detection of one body's recording: :class:`ActionSegmenter`'s segments.

    ``points`` (N, K, 3) the :func:`action_joints` and ``hand`` (N, 3) the right hand, common axes, NaN where
    untracked; ``torso``/``torso_ok`` as :func:`motion_detector.skeleton_input.hand_and_torso` gives. The
    activity is computed as array operations; the segmenter runs idle stretches through
    :meth:`MotionSegmenter.advance_idle` and movements frame by frame (``per_frame``: every frame through
    :meth:`ActionSegmenter.push`, the reference). Returns a :class:`motion_detector.batch.RecordingDetection`.
    """
    import time

    from .batch import FIRST_BLOCK, MAX_BLOCK, RecordingDetection, _check

    began = time.perf_counter()
    t = np.asarray(t, float)
    n = t.size
    hand = np.asarray(hand, float)
    segments: list[Segment] = []
    drops: list[Event] = []

    splitter = make_splitter(config)
    reach = config.window_s + config.max_bridge_s + 1.0  # frames before a span its torso speeds can look back to

    def stream(lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
        """The kind stream over [lo, hi], computed on that stretch only (movements are a few % of a house)."""
        r, a = np.searchsorted(t, [lo - reach, lo - 1e-9])
        b = np.searchsorted(t, hi + 1e-9, side='right')
        body = body_point(torso[r:b], torso_ok[r:b])
        speeds = torso_streams(t[r:b], body, config.window_s, config.max_bridge_s)[a - r:]
        return t[a:b], fill_gaps(np.column_stack([speeds, activity[a:b], raised[a:b]]))

    def take(events: list[Event]) -> None:
        for ev in events:
            for piece in splitter.split(ev, stream, lambda a, b, at=ev.t: hand_piece(t, hand_p, a, b, at),
                                        float(t[0]), stream_start_s(config)):
                if piece.kind == 'end':
                    keep_revision(segments, piece.segment, piece.revision)
                elif piece.kind == 'drop':
                    drops.append(piece)

    if per_frame:
        pts = person_points(t, np.concatenate([points, hand[:, None]], axis=1), torso, torso_ok, frame_tau_s)
        joints_p, hand_p = pts[:, :-1], pts[:, -1]
        seg = ActionSegmenter(config)
        body = body_point(torso, torso_ok)
        for k in range(n):
            if k % 2000 == 0:
                _check(n, k, progress, cancelled)
            h = hand_p[k] if np.all(np.isfinite(hand_p[k])) else None
            events = seg.push(float(t[k]), joints_p[k], h, body[k] if np.all(np.isfinite(body[k])) else None)
            keep_events(segments, drops, events)
        keep_events(segments, drops, seg.finish())
    else:
        activity, hand_p, raised = person_activity(t, points, hand, torso, torso_ok, frame_tau_s, config.window_s,
                                           config.max_bridge_s)
        line = line_positions(t, activity)
        on_line = np.isfinite(line[:, 0]).tolist()  # the frames with an activity (the others are untracked)
        inner = MotionSegmenter(inner_config(config))
        # Frames whose activity may start a movement (none below the lowest threshold the segmenter can have).
        may_start = np.flatnonzero(activity > LOWEST_START * min(config.min_threshold, config.threshold))
        k, block = 0, FIRST_BLOCK
        while k < n:
            if inner.state == IDLE:
                _check(n, k, progress, cancelled)
                b1 = min(n, k + block)
                # A block ends a few frames past the first that may start a movement: usually one of the first
                # does, and advance_idle's work on the frames after it would be thrown away (it was 60 % of it).
                c = int(np.searchsorted(may_start, k)) + IDLE_CANDIDATES
                if c < may_start.size:
                    b1 = min(b1, int(may_start[c]) + 1)
                m = inner.advance_idle(t[k:b1], line[k:b1])
                if m == b1 - k:
                    k, block = b1, min(2 * block, MAX_BLOCK)
                    continue
                k, block = k + m, FIRST_BLOCK  # frame k starts a movement: push() it
            x, tk = line[k], float(t[k])
            if inner.in_movement:  # ends_at_gap's own first test, without the call on every frame
                take(ends_at_gap(inner, tk))
            events = inner.push(tk, x if on_line[k] else None)
            if events:
                take(events)
            k += 1
        take(inner.finish())
    if progress is not None:
        progress(1.0)
    return RecordingDetection(segments, drops, hand_p, time.perf_counter() - began, vars(config).copy())


def detect_stream(layout: Layout, positions: np.ndarray, confidence: np.ndarray, joints, t: np.ndarray,
                  config: DetectorConfig, frame_tau_s: float = 1.0, per_frame: bool = False,
                  progress=None, cancelled=None):
    """One body's detection with the profile's signal: the letters' (right hand) or the actions' (body).

    ``positions`` (N, J, 3) common axes and ``confidence`` (N, J) of the ``joints`` named (None: all of the
    layout's); for ``body`` they must include :func:`body_joints`.
    """
    from .batch import detect_per_frame, detect_recording
    from .skeleton_input import NOT_TRACKED, hand_and_torso

    hand, torso, ok = hand_and_torso(layout, positions, confidence, joints)
    if config.signal != 'body':
        detect = detect_per_frame if per_frame else detect_recording
        return detect(t, hand, torso, ok, config, frame_tau_s, progress, cancelled)
    names = list(joints) if joints is not None else list(layout.joints)
    cols = [names.index(j) for j in action_joints(layout)]
    pts = np.asarray(positions[:, cols], dtype=float)  # a fresh array already (fancy indexing): no second copy
    pts[(confidence[:, cols] == NOT_TRACKED) | ~np.all(np.isfinite(pts), axis=2)] = np.nan
    return detect_actions(t, pts, hand, torso, ok, config, frame_tau_s, per_frame, progress, cancelled)
