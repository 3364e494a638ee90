"""A skeleton bag held in NumPy arrays for the tag editor, and the motion detector run over it.

Why arrays: the page asks for frame windows, an overview and re-detections many
times; a 1-hour 30 Hz bag is ~108 000 frames and decoding each message through
the rosbags typestore costs ~250 µs (half a minute for an hour). So
:func:`load_recording` reads every body of every camera topic into arrays with the lean
reader :func:`~movement_common.bags.read_body_streams` (Skeleton and MarkerArray bags, no
message deserialised) and checks what :class:`~movement_common.bags.SkeletonBagReader`
checks; a bag that fails a check goes through ``SkeletonBagReader``, which gives the
precise :class:`BagError`.

Detection is the node's own path (:mod:`motion_detector.batch`, tested equal to the
node's per-frame loop): per frame the torso updates the :class:`PersonFrame`, the hand
goes into the person frame and into :class:`MotionSegmenter`, the frame frozen from a
movement's start event to its end; idle stretches are computed as array operations.
"""

from __future__ import annotations

import os
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion_detector.batch import Cancelled  # noqa: F401 (raised by run_detection; the server catches it)
from movement_common.bags import (
    MAX_SPAN_S,
    TRACKED,
    BagError,
    SkeletonBagReader,
    SpanWarning,
    StorageError,
    bag_info,
    bound_span,
    format_ns,
    read_body_streams,
)
from movement_common.layouts import Layout

#: Width of an overview bin (s): a 1-hour bag gives 7200 bins, a few hundred kB of JSON.
OVERVIEW_BIN_S = 0.5



@dataclass
class Recording:
    """One body's skeleton stream: ``t_ns`` (N,), ``positions`` (N, J, 3) in common axes, ``confidence`` (N, J)."""

    path: Path
    layout: Layout
    t_ns: np.ndarray
    positions: np.ndarray
    confidence: np.ndarray
    start_ns: int
    end_ns: int
    load_s: float = 0.0
    fast_path: bool = False
    #: The body shown (its sensor id; the first one seen in the bag unless chosen).
    body_id: int = -1
    #: The body shown (camera topic, body id), every body of the bag and the overview bins each is seen in.
    body: BodyPresence | None = None
    bodies: list = field(default_factory=list)
    presence: dict = field(default_factory=dict)

    @property
    def t_s(self) -> np.ndarray:
        return self.t_ns * 1e-9

    @property
    def n_frames(self) -> int:
        return int(self.t_ns.size)

    def hand_and_torso(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What ``read_frame`` picks per frame: hand (N, 3), NaN rows when unusable; torso (N, 4, 3); torso ok (N,)."""
        from motion_detector.skeleton_input import hand_and_torso

        return hand_and_torso(self.layout, self.positions, self.confidence)

    def bones(self) -> list[tuple[int, int]]:
        return self.layout.bones()

    def overview(self, bin_s: float = OVERVIEW_BIN_S) -> dict:
        """Per bin: right-hand speed (m/s, camera x, y; from bin means, so jitter averages out) and tracked fraction."""
        hand, _, _ = self.hand_and_torso()
        t = self.t_s
        t0 = self.start_ns * 1e-9
        n_bins = int((self.end_ns - self.start_ns) * 1e-9 // bin_s) + 1  # [0, duration], both ends
        b = np.minimum(((t - t0) / bin_s).astype(int), n_bins - 1)
        counts = np.bincount(b, minlength=n_bins).astype(float)
        ok = np.isfinite(hand[:, 0])
        n_ok = np.bincount(b[ok], minlength=n_bins).astype(float)
        tracked = np.divide(n_ok, counts, out=np.zeros(n_bins), where=counts > 0)
        mean = np.full((n_bins, 2), np.nan)
        for k in range(2):
            s = np.bincount(b[ok], weights=hand[ok, k], minlength=n_bins)
            np.divide(s, n_ok, out=mean[:, k], where=n_ok > 0)
        step = np.hypot(*(np.diff(mean, axis=0).T)) / bin_s
        speed = np.zeros(n_bins)
        speed[1:] = np.where(np.isfinite(step), step, 0.0)
        return {'bin_s': bin_s, 'speed': np.round(speed, 3).tolist(), 'tracked': np.round(tracked, 2).tolist()}

    def window(self, start_s: float, end_s: float, max_frames: int = 1200) -> dict:
        """Frames with bag-relative time in [start_s, end_s] (at most ``max_frames``): 2-D joints in mm."""
        t = (self.t_ns - self.start_ns) * 1e-9
        lo, hi = np.searchsorted(t, start_s, 'left'), np.searchsorted(t, end_s, 'right')
        hi = min(hi, lo + max_frames)
        xy = self.positions[lo:hi, :, :2]
        conf = self.confidence[lo:hi]
        mm = np.where(np.isfinite(xy), np.round(xy * 1000.0), 0).astype(int)
        return {'t': np.round(t[lo:hi], 4).tolist(), 'xy': mm.tolist(), 'conf': conf.astype(int).tolist(),
                'hand': self.layout.index(self.layout.right_hand)}


# --- loading ----------------------------------------------------------------------------------------------

def _lean_streams(path: Path) -> list | None:
    """Every body of every skeleton topic in arrays (:func:`~movement_common.bags.read_body_streams`), if every
    frame passes what :class:`SkeletonBagReader` checks (finite joints, known confidences, stamps that increase per
    body); else None, and the reader names what is wrong."""
    try:
        streams = read_body_streams(path)
    except StorageError:
        raise  # corrupt or hostile storage: rosbags' reader would not do better (it drops messages silently)
    except BagError:
        return None
    for st in streams:
        if (not st.n_frames or not np.all(np.isfinite(st.positions)) or int(st.confidence.max(initial=0)) > TRACKED
                or np.any(np.diff(st.t_ns) <= 0)):
            return None
    return streams or None


@dataclass(frozen=True)
class BodyPresence:
    """One body of a bag as the tag editor lists it: camera (topic and frame), body id and when it is seen."""

    topic: str
    frame_id: str
    body_id: int
    first_ns: int
    last_ns: int
    n_frames: int

    @property
    def key(self) -> str:
        """What the page sends back to choose it: ``topic#body_id``."""
        return f'{self.topic}#{self.body_id}'


def body_presence(frames, bin_s: float = OVERVIEW_BIN_S, start_ns: int | None = None,
                  ) -> tuple[list[BodyPresence], dict[str, list[int]]]:
    """Every (camera topic, body id) of ``frames``, in order of first appearance, and per body the overview bins
    (``bin_s`` wide from ``start_ns``) in which it is seen: what the page draws as presence bars."""
    seen: dict[tuple[str, int], list] = {}
    for f in frames:
        key = (f.topic, f.body_id)
        if key not in seen:
            seen[key] = [f.frame_id, f.stamp_ns, f.stamp_ns, 0, set()]
        item = seen[key]
        item[2] = f.stamp_ns
        item[3] += 1
        if start_ns is not None:
            item[4].add(int((f.stamp_ns - start_ns) * 1e-9 // bin_s))
    bodies = [BodyPresence(topic, fid, body, first, last, n) for (topic, body), (fid, first, last, n, _) in
              sorted(seen.items(), key=lambda kv: (kv[1][1], kv[0]))]
    bins = {BodyPresence(t, '', b, 0, 0, 0).key: sorted(v[4]) for (t, b), v in seen.items()}
    return bodies, bins


def choose_body(bodies: list[BodyPresence], body: str | int | None) -> BodyPresence:
    """The body asked for (``topic#id``, or an id when it names one body of one camera), default the first seen.

    Raises :class:`BagError` naming the bodies there are when the choice names none of them.
    """
    if not bodies:
        raise BagError('no skeleton frames')
    if body is None or body == '':
        return bodies[0]
    text = str(body)
    match = [b for b in bodies if b.key == text]
    if not match and text.lstrip('-').isdigit():
        match = [b for b in bodies if b.body_id == int(text)]
        if len(match) > 1:
            raise BagError(f'body {text} is seen by {len(match)} cameras ({", ".join(b.topic for b in match)}); '
                           f'choose one of {", ".join(b.key for b in match)}')
    if not match:
        raise BagError(f'no body {text!r}; the bag has {", ".join(b.key for b in bodies)}')
    return match[0]


def frame_arrays(frames) -> tuple[Layout, np.ndarray, np.ndarray, np.ndarray]:
    """Layout, stamps (ns), common-axes positions and confidences of one body's frames."""
    if not frames:
        raise BagError('no skeleton frames')
    layout = frames[0].layout
    if any(f.layout is not layout for f in frames):
        raise BagError('the skeleton layout changes within the bag')
    t_ns = np.array([f.stamp_ns for f in frames], dtype=np.int64)
    pos = np.stack([f.common() for f in frames])
    conf = np.stack([f.confidence for f in frames]).astype(np.uint8)
    return layout, t_ns, pos, conf


def recording_of_frames(frames, path: str | os.PathLike = '') -> Recording:
    """A :class:`Recording` of one body's frames (already selected), e.g. of a synthesised scene."""
    layout, t_ns, pos, conf = frame_arrays(frames)
    return Recording(Path(path), layout, t_ns, pos, conf, int(t_ns[0]), int(t_ns[-1]))


def _bag_start(info, first_ns: int, last_ns: int) -> int:
    """The bag's start (its metadata's, when earlier than the frames and no more than :data:`MAX_SPAN_S` before the
    last of them), else the first frame's."""
    if info.start_ns and last_ns - int(MAX_SPAN_S * 1e9) <= info.start_ns < first_ns:
        return int(info.start_ns)
    return int(first_ns)


def load_recording(path: str | os.PathLike, body: str | int | None = None) -> Recording:
    """One body of a bag's skeleton streams in arrays (``body``: see :func:`choose_body`; default the first seen).

    :class:`BagError` for an unusable bag or a body it does not have. ``Recording.bodies`` lists every body of
    every camera topic and ``Recording.presence`` their overview bins, so the page can offer the others.
    """
    path = Path(path)
    start = time.perf_counter()
    info = bag_info(path, scan=False)
    streams = _lean_streams(path)
    if streams is not None:
        first = min(int(st.t_ns[0]) for st in streams)
        start_ns = _bag_start(info, first, max(int(st.t_ns[-1]) for st in streams))
        order = sorted(streams, key=lambda st: (int(st.t_ns[0]), st.topic, st.body_id))
        bodies = [BodyPresence(st.topic, st.frame_id, st.body_id, int(st.t_ns[0]), int(st.t_ns[-1]), st.n_frames)
                  for st in order]
        presence = {b.key: sorted(set(((st.t_ns - start_ns) * 1e-9 // OVERVIEW_BIN_S).astype(int).tolist()))
                    for b, st in zip(bodies, order)}
        try:
            chosen = choose_body(bodies, body)
        except BagError as exc:
            raise BagError(f'{path}: {exc}') from None
        st = order[bodies.index(chosen)]
        layout, t_ns, pos, conf = st.layout, st.t_ns, st.common(), st.confidence.astype(np.uint8)
    else:
        with SkeletonBagReader(path) as reader:
            every = list(reader.frames())
        if not every:
            raise BagError(f'{path}: no skeleton frames')
        stamps = [f.stamp_ns for f in every]
        bodies, presence = body_presence(every, start_ns=_bag_start(info, min(stamps), max(stamps)))
        try:
            chosen = choose_body(bodies, body)
        except BagError as exc:
            raise BagError(f'{path}: {exc}') from None
        frames = [f for f in every if f.topic == chosen.topic and f.body_id == chosen.body_id]
        try:
            layout, t_ns, pos, conf = frame_arrays(frames)
        except BagError as exc:
            raise BagError(f'{path}: {exc}') from None
        keep, warning = bound_span(t_ns, f'{path}: {chosen.topic} body {chosen.body_id}')
        if warning:
            warnings.warn(warning, SpanWarning, stacklevel=2)
            t_ns, pos, conf = t_ns[keep], pos[keep], conf[keep]
    if t_ns.size == 0:
        raise BagError(f'{path}: no skeleton frames')
    start_ns, end_ns = int(t_ns.min()), int(t_ns.max())
    # The bag's own start and end (its metadata) widen the span only as far as a recording can last: a forged
    # duration must not make an overview of gigabytes.
    limit = int(MAX_SPAN_S * 1e9)
    start_ns = _bag_start(info, start_ns, end_ns)
    if start_ns < info.end_ns <= start_ns + limit and info.end_ns > end_ns:
        end_ns = int(info.end_ns)
    if info.message_count and (info.start_ns < end_ns - limit or info.end_ns > start_ns + limit):
        warnings.warn(f'{path}: metadata.yaml says the bag spans {format_ns(info.start_ns)} to '
                      f'{format_ns(info.end_ns)} s, more than {MAX_SPAN_S:.0f} s around its frames; '
                      'the frames\' span is used', SpanWarning, stacklevel=2)
    rec = Recording(path, layout, t_ns, pos, conf, start_ns, end_ns, time.perf_counter() - start, streams is not None)
    rec.body, rec.bodies, rec.presence = chosen, bodies, presence
    rec.body_id = int(chosen.body_id) if chosen is not None else -1
    return rec


# --- detection over a recording ---------------------------------------------------------------------------

@dataclass
class Detection:
    """The detector's result on a recording: segments (absolute sensor s) and the hand as the node hands it on."""

    segments: list[tuple[float, float]]
    drops: list[tuple[float, float, str]]
    #: (N, 3) right hand in the person frame per frame (NaN where untracked): the node's ``right_hand``.
    hand_person: np.ndarray | None
    config: dict = field(default_factory=dict)
    seconds: float = 0.0
    #: Per segment: (suggested label, confidence) from ``movrec autotag --model``; empty when detected here.
    suggestions: list[tuple[str, float]] = field(default_factory=list)
    #: ``detector`` (run here) or ``index`` (autotag's stored result: ``hand_person`` is computed on demand).
    source: str = 'detector'
    #: Per segment, the detector's (times s, person-frame positions (n, 3)) as the node hands them on.
    trajectories: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    #: Per segment, the sensor time at which the detector published it (its newest revision), when detected here.
    decided: list[float] = field(default_factory=list)


def run_detection(rec: Recording, config: dict, frame_tau_s: float = 1.0,
                  progress: Callable[[float], None] | None = None,
                  cancelled: threading.Event | None = None, per_frame: bool = False,
                  profile: str = 'letters') -> Detection:
    """The motion detector node's path over the whole recording (:mod:`motion_detector.batch`: the node's code,
    idle stretches as array operations; ``per_frame`` runs the node's loop frame by frame instead), with the
    ``profile``'s settings and ``config`` on top."""
    from motion_detector.actions import detect_stream
    from motion_detector.detection import profile_config

    result = detect_stream(rec.layout, rec.positions, rec.confidence, None, rec.t_s, profile_config(profile, config),
                           frame_tau_s, per_frame, progress, cancelled)
    return Detection(result.spans, [(float(d.span[0]), float(d.span[1]), d.reason) for d in result.drops],
                     result.hand_person, dict(config), result.seconds,
                     trajectories=[(seg.t, seg.x) for seg in result.segments],
                     decided=[float(seg.decided) for seg in result.segments])
