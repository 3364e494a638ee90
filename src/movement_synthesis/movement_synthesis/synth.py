"""Synthesised Kinect recordings: a simulated person writes 2-D demonstrations (LASA letters) in the air.

Why: the project has no real Kinect recordings of letters, but the graph
(skeleton source -> motion detector -> recognizers) needs skeleton streams with
known ground truth. This module places human handwriting demonstrations on a
simulated skeleton, ROS-free and deterministic for a seed.

The person stands about 2 m in front of the camera, facing it. Everything is
built in the common axes of :mod:`movement_common.layouts` (x the person's
right, y up, z from the sensor to the person; the sensor is ``sensor_height_m``
above the floor) and converted to the chosen layout's camera frame at the end.
Per letter: the right hand rises from the rest pose (minimum-jerk) to the
letter's first point, writes the letter in a vertical plane in front of the
right shoulder at the demonstration's own timing, is held there ``hold_s`` (none by
default), lowers back to rest, and the person pauses 1-3 s. The letter is scaled to a height of 0.35-0.5 m (less for
flat shapes, which are at most 0.55 m wide) and keeps the writer's orientation: the
demonstration's x runs to the person's right, y up. The arms follow by two-link
inverse kinematics, so the hand is always within reach of the shoulder.

On top: body sway (slow, larger higher up the body), Kinect-like white jitter
(larger on the hands and in depth), runs of INFERRED hand frames (with an
offset, as the sensor guesses), short NOT_TRACKED runs (position 0, 0, 0:
consumers must look at the confidence), and dropped frames. Positions are
rounded to float32, as the SDKs deliver them.

Ground truth: one :class:`~movement_common.tags.Tag` per letter whose start and
end are exactly the stamps of the first and last frame of its writing period
(those frames are never dropped).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from movement_common.bags import INFERRED, NOT_TRACKED, TRACKED, SkeletonFrame
from movement_common.layouts import AZURE_KINECT, KINECT_V1, KINECT_V2, Layout
from movement_common.tags import Tag
from movement_common.trajectory import Sample

#: 2013-07-01 00:00:00 UTC (the thesis's Autotag summer at ATR): stamp of the first frame of a synthesised bag.
DEFAULT_START_NS = 1_372_636_800 * 1_000_000_000

#: Longest letter (seconds of its own timing) and longest recording synthesised: a letter's times in the wrong
#: unit (scaled by 1e12) would otherwise ask for terabytes of frames.
MAX_LETTER_S = 600.0
MAX_RECORDING_S = 4 * 3600.0

#: Canonical joints of the simulated body; each layout picks its joints from these.
CANON = (
    'pelvis', 'spine_mid', 'spine_chest', 'spine_shoulder', 'neck', 'head', 'nose',
    'eye_l', 'eye_r', 'ear_l', 'ear_r', 'clavicle_l', 'clavicle_r',
    'shoulder_l', 'elbow_l', 'wrist_l', 'hand_l', 'handtip_l', 'thumb_l',
    'shoulder_r', 'elbow_r', 'wrist_r', 'hand_r', 'handtip_r', 'thumb_r',
    'hip_l', 'knee_l', 'ankle_l', 'foot_l', 'hip_r', 'knee_r', 'ankle_r', 'foot_r',
)
_CI = {name: k for k, name in enumerate(CANON)}

_SIDE = {'Left': 'l', 'Right': 'r', 'LEFT': 'l', 'RIGHT': 'r'}

#: Layout joint name -> canonical joint (data, checked by the tests for every layout).
CANON_OF: dict[str, dict[str, str]] = {
    KINECT_V1.name: {
        'HipCenter': 'pelvis', 'Spine': 'spine_mid', 'ShoulderCenter': 'spine_shoulder', 'Head': 'head',
        **{f'{part}{side}': f'{canon}_{_SIDE[side]}' for side in ('Left', 'Right') for part, canon in (
            ('Shoulder', 'shoulder'), ('Elbow', 'elbow'), ('Wrist', 'wrist'), ('Hand', 'hand'),
            ('Hip', 'hip'), ('Knee', 'knee'), ('Ankle', 'ankle'), ('Foot', 'foot'))},
    },
    KINECT_V2.name: {
        'SpineBase': 'pelvis', 'SpineMid': 'spine_mid', 'Neck': 'neck', 'Head': 'head',
        'SpineShoulder': 'spine_shoulder',
        **{f'{part}{side}': f'{canon}_{_SIDE[side]}' for side in ('Left', 'Right') for part, canon in (
            ('Shoulder', 'shoulder'), ('Elbow', 'elbow'), ('Wrist', 'wrist'), ('Hand', 'hand'),
            ('Hip', 'hip'), ('Knee', 'knee'), ('Ankle', 'ankle'), ('Foot', 'foot'),
            ('HandTip', 'handtip'), ('Thumb', 'thumb'))},
    },
    AZURE_KINECT.name: {
        'PELVIS': 'pelvis', 'SPINE_NAVEL': 'spine_mid', 'SPINE_CHEST': 'spine_chest', 'NECK': 'neck',
        'HEAD': 'head', 'NOSE': 'nose',
        **{f'{part}_{side}': f'{canon}_{_SIDE[side]}' for side in ('LEFT', 'RIGHT') for part, canon in (
            ('CLAVICLE', 'clavicle'), ('SHOULDER', 'shoulder'), ('ELBOW', 'elbow'), ('WRIST', 'wrist'),
            ('HAND', 'hand'), ('HANDTIP', 'handtip'), ('THUMB', 'thumb'), ('HIP', 'hip'), ('KNEE', 'knee'),
            ('ANKLE', 'ankle'), ('FOOT', 'foot'), ('EYE', 'eye'), ('EAR', 'ear'))},
    },
}

#: Joints whose tracking is noisier and that go INFERRED / NOT_TRACKED with the right hand.
_RIGHT_HAND_GROUP = ('wrist_r', 'hand_r', 'handtip_r', 'thumb_r')
_HAND_JOINTS = {'wrist_l', 'hand_l', 'handtip_l', 'thumb_l', *_RIGHT_HAND_GROUP}
_ARM_JOINTS = {'elbow_l', 'elbow_r'}


@dataclass(frozen=True)
class Person:
    """Body dimensions (metres) and where the person stands."""

    distance_m: float = 2.0
    sensor_height_m: float = 0.9
    upper_arm_m: float = 0.29
    forearm_m: float = 0.25
    hand_m: float = 0.08
    shoulder_half_width_m: float = 0.18

    @property
    def reach_m(self) -> float:
        """Shoulder to hand centre, arm straight."""
        return self.upper_arm_m + self.forearm_m + self.hand_m


@dataclass(frozen=True)
class SynthConfig:
    """Timing, size and sensor-imperfection parameters; ranges are drawn uniformly per letter."""

    rate_hz: float = 30.0
    start_ns: int = DEFAULT_START_NS
    lead_in_s: float = 1.5
    tail_s: float = 1.0
    rise_s: tuple[float, float] = (0.7, 1.1)
    lower_s: tuple[float, float] = (0.7, 1.1)
    #: The hand held still in the writing plane after the letter before the arm is lowered (0: lowered at once).
    hold_s: tuple[float, float] = (0.0, 0.0)
    pause_s: tuple[float, float] = (1.0, 3.0)
    #: Letter height, unless that would make it wider than ``max_width_m`` (flat shapes end up lower).
    letter_height_m: tuple[float, float] = (0.35, 0.5)
    max_width_m: float = 0.55
    #: Writing plane: this far in front of the right shoulder, letter centre offset (person's right, up).
    plane_ahead_m: float = 0.35
    centre_offset_m: tuple[float, float] = (0.05, -0.05)
    centre_jitter_m: float = 0.03
    sway_m: float = 0.012
    body_jitter_m: float = 0.003
    arm_jitter_m: float = 0.005
    hand_jitter_m: float = 0.009
    depth_jitter_factor: float = 1.5
    inferred_start_p: float = 0.006
    inferred_len: tuple[int, int] = (3, 10)
    inferred_offset_m: float = 0.03
    untracked_start_p: float = 0.0015
    untracked_len: tuple[int, int] = (2, 6)
    drop_p: float = 0.004
    shuffle: bool = True
    person: Person = field(default_factory=Person)


@dataclass
class Recording:
    """A synthesised recording: the frames to write, their ground-truth tags and what produced them."""

    frames: list[SkeletonFrame]
    tags: list[Tag]
    layout: Layout
    seed: int
    n_frames_total: int
    sources: list[str]

    @property
    def start_ns(self) -> int:
        return self.frames[0].stamp_ns

    @property
    def end_ns(self) -> int:
        return self.frames[-1].stamp_ns


def _rest_body(person: Person) -> np.ndarray:
    """The standing body (without arms below the shoulders) in common axes, (len(CANON), 3)."""
    z = person.distance_m
    floor = -person.sensor_height_m
    w = person.shoulder_half_width_m
    p = {
        'pelvis': (0.0, 1.00, 0.0), 'spine_mid': (0.0, 1.20, 0.01), 'spine_chest': (0.0, 1.35, 0.0),
        'spine_shoulder': (0.0, 1.45, 0.0), 'neck': (0.0, 1.52, 0.0), 'head': (0.0, 1.65, -0.01),
        'nose': (0.0, 1.63, -0.10), 'eye_l': (-0.03, 1.68, -0.08), 'eye_r': (0.03, 1.68, -0.08),
        'ear_l': (-0.075, 1.66, 0.0), 'ear_r': (0.075, 1.66, 0.0),
        'clavicle_l': (-0.05, 1.46, -0.01), 'clavicle_r': (0.05, 1.46, -0.01),
        'shoulder_l': (-w, 1.43, 0.0), 'shoulder_r': (w, 1.43, 0.0),
        'hip_l': (-0.09, 0.95, 0.0), 'hip_r': (0.09, 0.95, 0.0),
        'knee_l': (-0.10, 0.52, -0.02), 'knee_r': (0.10, 0.52, -0.02),
        'ankle_l': (-0.11, 0.09, 0.02), 'ankle_r': (0.11, 0.09, 0.02),
        'foot_l': (-0.12, 0.03, -0.10), 'foot_r': (0.12, 0.03, -0.10),
    }
    out = np.zeros((len(CANON), 3))
    for name, (x, y, dz) in p.items():
        out[_CI[name]] = (x, floor + y, z + dz)
    return out


def rest_hand(person: Person, side: int) -> np.ndarray:
    """Offset of the resting hand from its shoulder (common axes): hanging, slightly in front and outwards."""
    return np.array([side * 0.07, -0.58, -0.10])


def arm_ik(shoulder: np.ndarray, hand: np.ndarray, person: Person, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and wrist (N, 3) for hand targets (N, 3): two-link IK, elbow down, outwards and slightly back.

    Targets beyond reach are pulled back onto the reach sphere (the synthesiser never asks for them).
    """
    l1, l2 = person.upper_arm_m, person.forearm_m + person.hand_m
    v = hand - shoulder
    d = np.linalg.norm(v, axis=-1, keepdims=True)
    d_ok = np.clip(d, abs(l1 - l2) + 1e-6, (l1 + l2) * (1 - 1e-9))
    u = v / np.maximum(d, 1e-9)
    hand = shoulder + u * d_ok
    a = (l1 ** 2 - l2 ** 2 + d_ok ** 2) / (2 * d_ok)
    h = np.sqrt(np.maximum(l1 ** 2 - a ** 2, 0.0))
    pole = np.array([side * 0.5, -1.0, 0.3])
    pole = pole / np.linalg.norm(pole)
    perp = pole - np.sum(pole * u, axis=-1, keepdims=True) * u
    perp /= np.maximum(np.linalg.norm(perp, axis=-1, keepdims=True), 1e-9)
    elbow = shoulder + a * u + h * perp
    wrist = elbow + (hand - elbow) * (person.forearm_m / l2)
    return elbow, wrist


def _min_jerk(p0: np.ndarray, p1: np.ndarray, n: int) -> np.ndarray:
    """``n`` positions from just after ``p0`` to just before ``p1`` on a minimum-jerk profile."""
    s = np.arange(1, n + 1) / (n + 1)
    s = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    return p0 + s[:, None] * (p1 - p0)


def _letter_points(sample: Sample, rate_hz: float) -> np.ndarray:
    """The demonstration's 2-D positions at the frame times of its own timing (first sample at time 0)."""
    t = np.asarray(sample.t, dtype=float)
    x = np.asarray(sample.x, dtype=float)[:, :2]
    t = t - t[0]
    tq = np.arange(0, int(np.floor(t[-1] * rate_hz + 1e-9)) + 1) / rate_hz
    return np.column_stack([np.interp(tq, t, x[:, k]) for k in range(2)])


def letter_path(sample: Sample, rng: np.random.Generator, cfg: SynthConfig, shoulder_r: np.ndarray,
                rest_r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rise, letter, lowering and pause of the right hand (common axes) for one demonstration."""
    pts = _letter_points(sample, cfg.rate_hz)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    width, height = (float(v) for v in hi - lo)
    if not max(width, height) > 0:
        raise ValueError(f'{sample.source or sample.label}: the trajectory does not move')
    scale = min(rng.uniform(*cfg.letter_height_m) / max(height, 1e-12), cfg.max_width_m / max(width, 1e-12))
    centre = shoulder_r + np.array([cfg.centre_offset_m[0], cfg.centre_offset_m[1], -cfg.plane_ahead_m])
    centre[:2] += rng.normal(0.0, cfg.centre_jitter_m, 2)
    letter = np.empty((len(pts), 3))
    letter[:, :2] = centre[:2] + (pts - (lo + hi) / 2) * scale
    letter[:, 2] = centre[2]
    rise = _min_jerk(rest_r, letter[0], max(2, round(rng.uniform(*cfg.rise_s) * cfg.rate_hz)))
    lower = _min_jerk(letter[-1], rest_r, max(2, round(rng.uniform(*cfg.lower_s) * cfg.rate_hz)))
    if cfg.hold_s[1] > 0:
        hold = np.repeat(letter[-1:], round(rng.uniform(*cfg.hold_s) * cfg.rate_hz), axis=0)
        lower = np.concatenate([hold, lower])
    pause = np.repeat(rest_r[None], max(1, round(rng.uniform(*cfg.pause_s) * cfg.rate_hz)), axis=0)
    return rise, letter, lower, pause


def body_motion(hand_r: np.ndarray, rng: np.random.Generator, cfg: SynthConfig,
                hand_l: np.ndarray | None = None) -> np.ndarray:
    """Every joint per frame (n, len(CANON), 3), common axes, for a right-hand path: sway, arms by IK.

    ``hand_l`` (n, 3), if given, is the left hand's path before sway; else it rests.
    """
    person = cfg.person
    body = _rest_body(person)
    n = len(hand_r)
    t = np.arange(n) / cfg.rate_hz
    pts = np.repeat(body[None], n, axis=0)
    height = np.clip((body[:, 1] + person.sensor_height_m) / 1.65, 0.0, 1.0)
    sway = np.zeros((n, 3))
    for axis, amp in ((0, cfg.sway_m), (2, cfg.sway_m * 0.8)):
        for period in rng.uniform(4.0, 9.0, 2):
            sway[:, axis] += amp / 2 * np.sin(2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
    pts += sway[:, None, :] * height[None, :, None]
    hand_r = hand_r + sway * height[_CI['shoulder_r']]
    rest_l = (body[_CI['shoulder_l']] + rest_hand(person, -1))[None]
    hand_l = (rest_l if hand_l is None else hand_l) + sway * height[_CI['shoulder_l']]
    for side, hand, tag in ((+1, hand_r, 'r'), (-1, hand_l, 'l')):
        shoulder = pts[:, _CI[f'shoulder_{tag}']]
        elbow, wrist = arm_ik(shoulder, hand, person, side)
        direction = (hand - elbow) / np.linalg.norm(hand - elbow, axis=1, keepdims=True)
        pts[:, _CI[f'elbow_{tag}']] = elbow
        pts[:, _CI[f'wrist_{tag}']] = wrist
        pts[:, _CI[f'hand_{tag}']] = hand
        pts[:, _CI[f'handtip_{tag}']] = hand + 0.07 * direction
        thumb_dir = np.array([-side * 0.8, 0.4, -0.45])
        pts[:, _CI[f'thumb_{tag}']] = hand + 0.02 * direction + 0.045 * thumb_dir / np.linalg.norm(thumb_dir)
    return pts


def sensor_frames(pts: np.ndarray, rng: np.random.Generator, cfg: SynthConfig, layout: Layout,
                  keep_frames: Sequence[int] = (), body_id: int = 1, frame_id: str = '',
                  stamps_ns: np.ndarray | None = None) -> list[SkeletonFrame]:
    """What a sensor makes of true joints ``pts`` (n, len(CANON), 3; its common axes): jitter, tracking states, drops.

    ``keep_frames`` are never dropped (the first and last writing frames, which the tags point at).
    """
    n = len(pts)
    pts = pts.copy()
    std = np.array([cfg.hand_jitter_m if c in _HAND_JOINTS else cfg.arm_jitter_m if c in _ARM_JOINTS
                    else cfg.body_jitter_m for c in CANON])
    noise = rng.normal(0.0, 1.0, pts.shape) * std[None, :, None]
    noise[:, :, 2] *= cfg.depth_jitter_factor
    pts += noise
    conf = np.full((n, len(CANON)), TRACKED, dtype=np.uint8)
    group = [_CI[c] for c in _RIGHT_HAND_GROUP]
    starts_inf = np.flatnonzero(rng.random(n) < cfg.inferred_start_p)
    lens_inf = rng.integers(cfg.inferred_len[0], cfg.inferred_len[1] + 1, len(starts_inf))
    offsets = rng.normal(0.0, cfg.inferred_offset_m, (len(starts_inf), 3))
    for s0, ln, off in zip(starts_inf, lens_inf, offsets, strict=True):
        sl = slice(int(s0), int(min(n, s0 + ln)))
        conf[sl, group] = INFERRED
        pts[sl, group] += off
    untracked = np.zeros(n, dtype=bool)
    starts_nt = np.flatnonzero(rng.random(n) < cfg.untracked_start_p)
    lens_nt = rng.integers(cfg.untracked_len[0], cfg.untracked_len[1] + 1, len(starts_nt))
    for s0, ln in zip(starts_nt, lens_nt, strict=True):
        untracked[int(s0):int(min(n, s0 + ln))] = True
    keep = rng.random(n) >= cfg.drop_p
    keep[list(keep_frames)] = True

    index = [_CI[CANON_OF[layout.name][j]] for j in layout.joints]
    sel = pts[:, index]
    conf = conf[:, index]
    in_group = np.isin(index, group)
    conf[np.ix_(untracked, in_group)] = NOT_TRACKED
    cam = layout.from_common(sel).astype(np.float32).astype(np.float64)
    cam[np.ix_(untracked, in_group)] = 0.0
    if stamps_ns is None:
        stamps_ns = cfg.start_ns + np.round(np.arange(n) * (1e9 / cfg.rate_hz)).astype(np.int64)
    return [SkeletonFrame(stamp_ns=int(stamps_ns[k]), body_id=body_id, layout=layout, positions=cam[k],
                          confidence=conf[k], frame_id=frame_id or layout.frame_id) for k in np.flatnonzero(keep)]


def frame_stamps(cfg: SynthConfig, n: int) -> np.ndarray:
    """Sensor stamps (ns) of ``n`` frames at ``cfg.rate_hz`` from ``cfg.start_ns``."""
    return cfg.start_ns + np.round(np.arange(n) * (1e9 / cfg.rate_hz)).astype(np.int64)


def synthesize(samples: Sequence[Sample], layout: Layout = KINECT_V1, seed: int = 0,
               config: SynthConfig | None = None, body_id: int = 1) -> Recording:
    """A recording of the person writing ``samples`` (2-D trajectories, any unit) one after the other."""
    cfg = config or SynthConfig()
    person = cfg.person
    if not samples:
        raise ValueError('no trajectories to synthesise')
    total_s = 0.0
    for s in samples:
        if s.x.ndim != 2 or s.x.shape[1] < 2 or len(s.t) < 2:
            raise ValueError(f'{s.source or s.label}: need a 2-D trajectory with at least two points')
        span = float(s.t[-1] - s.t[0])
        if not 0 < span <= MAX_LETTER_S:
            raise ValueError(f'{s.source or s.label}: the letter lasts {span:.3g} s; make-bag writes letters of '
                             f'at most {MAX_LETTER_S:g} s (are its times in seconds?)')
        total_s += span
    if total_s > MAX_RECORDING_S:
        raise ValueError(f'{len(samples)} letters of {total_s:.0f} s in all: more than the {MAX_RECORDING_S:g} s a '
                         'synthesised recording may hold; use --select or fewer letters')
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(samples)) if cfg.shuffle else np.arange(len(samples))
    body = _rest_body(person)
    sh_r = body[_CI['shoulder_r']]
    rest_r = sh_r + rest_hand(person, +1)

    # Right-hand path, frame by frame, and the writing periods as frame indices.
    segments: list[np.ndarray] = [np.repeat(rest_r[None], max(1, round(cfg.lead_in_s * cfg.rate_hz)), axis=0)]
    n = len(segments[0])
    periods: list[tuple[int, int, Sample]] = []
    for k in order:
        sample = samples[int(k)]
        rise, letter, lower, pause = letter_path(sample, rng, cfg, sh_r, rest_r)
        start = n + len(rise)
        periods.append((start, start + len(letter) - 1, sample))
        segments += [rise, letter, lower, pause]
        n += len(rise) + len(letter) + len(lower) + len(pause)
    segments.append(np.repeat(rest_r[None], max(1, round(cfg.tail_s * cfg.rate_hz)), axis=0))
    hand_r = np.concatenate(segments)
    n = len(hand_r)
    pts = body_motion(hand_r, rng, cfg)
    stamps = frame_stamps(cfg, n)
    frames = sensor_frames(pts, rng, cfg, layout, [i for a, b, _ in periods for i in (a, b)], body_id,
                           layout.frame_id, stamps)
    tags = [Tag(s.label, int(stamps[a]) * 1e-9, int(stamps[b]) * 1e-9, s.source) for a, b, s in periods]
    return Recording(frames=frames, tags=tags, layout=layout, seed=seed, n_frames_total=n,
                     sources=[samples[int(k)].source for k in order])


def stall_and_catch_up(stamps_ns: np.ndarray, rng: np.random.Generator, every_s: tuple[float, float] = (1.5, 4.0),
                       stall_s: float = 0.22, gap_ms: tuple[float, float] = (4.0, 8.0)) -> np.ndarray:
    """Stamps of a live driver that stalls and catches up, as a reviewer's Azure Kinect driver did.

    Every ``every_s`` (drawn per stall) the driver sends nothing for ``stall_s``, then the frames it held, and
    the ones that follow until it has caught up, ``gap_ms`` apart (drawn per frame), each stamped on arrival
    (wall-clock stamps). The frames' contents are unchanged: the sensor sampled them at its own rate. Returns the
    new stamps (ns, increasing) for ``stamps_ns`` (increasing)."""
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    out = np.empty_like(stamps)
    next_stall = stamps[0] + int(rng.uniform(*every_s) * 1e9) if stamps.size else 0
    resume = -1
    clock = -1
    for k, s in enumerate(stamps):
        if s >= next_stall and resume < s:
            resume = next_stall + int(stall_s * 1e9)
            next_stall = resume + int(rng.uniform(*every_s) * 1e9)
        gap = int(rng.uniform(*gap_ms) * 1e6)
        if s < resume:  # held back by the stall: sent when it ends, bunched
            out[k] = max(resume, clock + gap)
        else:           # after it: bunched until the driver has caught up with its own clock
            out[k] = max(int(s), clock + gap) if clock >= 0 else int(s)
        clock = int(out[k])
    return out
