"""A skeleton bag held in NumPy arrays for the tag editor, and the motion detector run over it.

Why arrays: the page asks for frame windows, an overview and re-detections many
times; a 1-hour 30 Hz bag is ~108 000 frames and decoding each message through
the rosbags typestore costs ~250 µs (half a minute for an hour). So
:func:`load_recording` decodes this project's fixed-size ``Skeleton`` messages
in one vectorised pass (every message of one topic and layout has the same
byte length and the same strings; only stamp, body id, positions and confidence
vary) and checks what :class:`~movement_common.bags.SkeletonBagReader` checks.
Anything else (MarkerArray bags, varying strings, a failed check) goes through
``SkeletonBagReader``, which also gives the precise :class:`BagError`.

Detection is the node's own path (:mod:`motion_detector.batch`, tested equal to the
node's per-frame loop): per frame the torso updates the :class:`PersonFrame`, the hand
goes into the person frame and into :class:`MotionSegmenter`, the frame frozen from a
movement's start event to its end; idle stretches are computed as array operations.
"""

from __future__ import annotations

import os
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion_detector.batch import Cancelled  # noqa: F401 (raised by run_detection; the server catches it)
from movement_common.bags import (
    SKELETON_TYPE,
    TRACKED,
    BagError,
    SkeletonBagReader,
    _open_reader,
    bag_info,
)
from movement_common.layouts import LAYOUTS, Layout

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
    #: The body shown (the first one seen in the bag).
    body_id: int = -1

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

def _cdr_string(buf: bytes, off: int) -> tuple[str, int]:
    off = (off + 3) & ~3
    (n,) = struct.unpack_from('<I', buf, off)
    return buf[off + 4:off + 4 + n - 1].decode('utf-8', 'replace'), off + 4 + n


def _skeleton_offsets(buf: bytes) -> dict | None:
    """Byte offsets of the varying fields of one little-endian CDR ``Skeleton``; None if it is not one."""
    if len(buf) < 16 or buf[0:2] != b'\x00\x01':
        return None
    try:
        body = buf[4:]  # CDR alignment counts from after the 4-byte encapsulation header
        off = 8  # stamp sec, nanosec
        _, off = _cdr_string(body, off)  # frame_id
        off = (off + 3) & ~3
        body_off = off
        off += 4
        layout, off = _cdr_string(body, off)
        off = (off + 3) & ~3
        (n_names,) = struct.unpack_from('<I', body, off)
        off += 4
        names = []
        for _ in range(n_names):
            name, off = _cdr_string(body, off)
            names.append(name)
        off = (off + 3) & ~3
        (n_pos,) = struct.unpack_from('<I', body, off)
        off += 4
        off = (off + 7) & ~7
        pos_off = off
        off += 24 * n_pos
        (n_conf,) = struct.unpack_from('<I', body, off)
        conf_off = off + 4
        if conf_off + n_conf != len(body) and (conf_off + n_conf + 3) & ~3 != len(body):
            return None
    except (struct.error, IndexError):
        return None
    return {'layout': layout, 'names': names, 'n': n_pos, 'n_conf': n_conf, 'body': 4 + body_off,
            'pos': 4 + pos_off, 'conf': 4 + conf_off}


def _fast_arrays(path: Path) -> tuple[Layout, np.ndarray, np.ndarray, np.ndarray, int] | None:
    """Vectorised decoding of one-topic, one-body, fixed-size ``Skeleton`` bags that pass every check, else None."""
    reader = _open_reader(path)
    try:
        conns = [c for c in reader.connections if c.msgtype == SKELETON_TYPE]
        if len(conns) != 1 or len(reader.connections) != 1:
            return None
        blobs = [bytes(raw) for _, _, raw in reader.messages(conns)]
    except Exception:
        return None  # the reader gives the precise error
    finally:
        reader.close()
    if not blobs or len({len(b) for b in blobs}) != 1:
        return None
    o = _skeleton_offsets(blobs[0])
    if o is None or o['layout'] not in LAYOUTS:
        return None
    layout = LAYOUTS[o['layout']]
    n = o['n']
    if n != layout.n_joints or o['n_conf'] != n or (o['names'] and tuple(o['names']) != layout.joints):
        return None
    arr = np.frombuffer(b''.join(blobs), dtype=np.uint8).reshape(len(blobs), -1)
    varying = np.zeros(arr.shape[1], dtype=bool)
    varying[4:12] = True
    varying[o['body']:o['body'] + 4] = True
    varying[o['pos']:o['pos'] + 24 * n] = True
    varying[o['conf']:o['conf'] + n] = True
    if not np.all(arr[:, ~varying] == arr[0, ~varying]):
        return None
    body = np.ascontiguousarray(arr[:, o['body']:o['body'] + 4]).view('<u4').ravel()
    if np.any(body != body[0]):
        return None  # several bodies: the reader path picks the first
    sec = np.ascontiguousarray(arr[:, 4:8]).view('<i4').ravel().astype(np.int64)
    nsec = np.ascontiguousarray(arr[:, 8:12]).view('<u4').ravel().astype(np.int64)
    t_ns = sec * 1_000_000_000 + nsec
    pos = np.ascontiguousarray(arr[:, o['pos']:o['pos'] + 24 * n]).view('<f8').reshape(len(blobs), n, 3)
    conf = np.ascontiguousarray(arr[:, o['conf']:o['conf'] + n])
    if not np.all(np.isfinite(pos)) or int(conf.max()) > TRACKED or np.any(np.diff(t_ns) <= 0):
        return None
    return layout, t_ns, layout.to_common(pos), conf, int(body[0])


def load_recording(path: str | os.PathLike) -> Recording:
    """The first body of a bag's skeleton stream in arrays; :class:`BagError` for an unusable bag."""
    import time

    path = Path(path)
    start = time.perf_counter()
    info = bag_info(path, scan=False)
    fast = _fast_arrays(path)
    if fast is not None:
        layout, t_ns, pos, conf, body = fast
    else:
        with SkeletonBagReader(path) as reader:
            frames = []
            body = None
            for f in reader.frames():
                body = f.body_id if body is None else body
                if f.body_id == body:
                    frames.append(f)
        if not frames:
            raise BagError(f'{path}: no skeleton frames')
        layout = frames[0].layout
        if any(f.layout is not layout for f in frames):
            raise BagError(f'{path}: the skeleton layout changes within the bag')
        t_ns = np.array([f.stamp_ns for f in frames], dtype=np.int64)
        pos = np.stack([f.common() for f in frames])
        conf = np.stack([f.confidence for f in frames]).astype(np.uint8)
    if t_ns.size == 0:
        raise BagError(f'{path}: no skeleton frames')
    start_ns = int(min(t_ns[0], info.start_ns or t_ns[0]))
    end_ns = int(max(t_ns[-1], info.end_ns))
    return Recording(path, layout, t_ns, pos, conf, start_ns, end_ns, time.perf_counter() - start, fast is not None,
                     int(body))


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


def run_detection(rec: Recording, config: dict, frame_tau_s: float = 1.0,
                  progress: Callable[[float], None] | None = None,
                  cancelled: threading.Event | None = None, per_frame: bool = False) -> Detection:
    """The motion detector node's path over the whole recording (:mod:`motion_detector.batch`: the node's code,
    idle stretches as array operations; ``per_frame`` runs the node's loop frame by frame instead)."""
    from motion_detector.batch import detect_per_frame, detect_recording
    from motion_detector.detection import DetectorConfig

    hand, torso, torso_ok = rec.hand_and_torso()
    detect = detect_per_frame if per_frame else detect_recording
    result = detect(rec.t_s, hand, torso, torso_ok, DetectorConfig(**config), frame_tau_s, progress, cancelled)
    return Detection(result.spans, [(float(d.span[0]), float(d.span[1]), d.reason) for d in result.drops],
                     result.hand_person, dict(config), result.seconds)
