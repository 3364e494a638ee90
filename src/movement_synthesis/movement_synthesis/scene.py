"""A synthesised house scene: several people, each with a script of letters and everyday movements, seen by
several cameras, each with its own pose (extrinsics), frame, tracker ids and sensor noise.

Why: a smart house is not the lab case of :func:`movement_synthesis.synth.synthesize` (one person, one
camera, nothing but letters). To test per-body detection, multi-camera fusion and the rejection of
movements that are not letters, the graph needs recordings where the writer is not the first body,
two people write at once, people walk in and out (and get a new tracker id each time they reappear, as
Kinect and Azure Kinect body ids do), bystanders stand idle, and one movement is seen by two cameras.

Frames. The **house frame** (``house``) is REP-103: x, y on the floor, z up, metres. An :class:`Actor`
stands at a floor point facing ``heading_deg`` (0 = +x, counter-clockwise); a :class:`Camera` is at a
point of the house with its optical axis at ``yaw_deg`` (same convention) tilted down by
``pitch_deg``. Each actor's body is built by :func:`movement_synthesis.synth.body_motion` in the axes of
a virtual camera straight in front of it, moved into the house, then into every camera's common axes
(:mod:`movement_common.layouts`) and converted to the camera's layout. A body is tracked by a camera
only while its pelvis lies within the camera's field of view and depth range; every stretch of
visibility gets the camera's next body id. Occlusions between people are not simulated. Sensor
effects (jitter, INFERRED/NOT_TRACKED runs, dropped frames) are drawn per camera and per body, so two
cameras see one movement with different noise. Camera clocks are one sensor clock; each camera's
frames are shifted by its ``phase_ms`` (cameras are not triggered together).

Ground truth: per camera, one tag per action of every body that camera sees for the whole action.
Letters: label = the LASA shape, start/end = the writing period (as ``synthesize``). Everyday
movements (:mod:`movement_synthesis.everyday`): label ``_other:<kind>``, start/end = from leaving the
rest pose to reaching it again. ``source`` says where it came from and whose it is, as
``<origin>;action=<index in the actor's script>;actor=<name>;body=<body id in this camera>``
(:func:`tag_source_fields` reads it back; origin + action + actor name one real movement).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from movement_common.house import DEFAULT_MERGE_DISTANCE_M, HOUSE_FRAME, HouseModel, make_camera, matrix_quaternion
from movement_common.layouts import KINECT_V1, Layout
from movement_common.tags import Tag
from movement_common.trajectory import Sample

from .everyday import PRESETS, EverydayParams, kind_sequence, movement_path, other_label
from .synth import (
    _CI,
    Recording,
    SynthConfig,
    body_motion,
    frame_stamps,
    letter_path,
    rest_hand,
    sensor_frames,
)


@dataclass(frozen=True)
class Camera:
    """One depth camera of the house: where it is, where it looks, and what it tracks."""

    name: str
    x_m: float = 0.0
    y_m: float = 0.0
    z_m: float = 0.9
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    layout: Layout = KINECT_V1
    #: Horizontal field of view (Kinect v1: 57 degrees) and depth range of its body tracking.
    fov_deg: float = 57.0
    range_m: tuple[float, float] = (0.8, 4.5)
    phase_ms: float = 0.0
    first_body_id: int = 1

    @property
    def frame_id(self) -> str:
        return f'{self.name}_{self.layout.frame_id}' if self.name else self.layout.frame_id

    def axes(self) -> np.ndarray:
        """Rows: the camera's common axes (sensor left, up, forward) as house-frame unit vectors."""
        yaw, pitch = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        fwd = np.array([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)])
        left = np.cross([0.0, 0.0, 1.0], fwd)
        left /= np.linalg.norm(left)
        return np.vstack([left, np.cross(fwd, left), fwd])

    def to_camera(self, house_points: np.ndarray) -> np.ndarray:
        """House points (..., 3) in this camera's common axes."""
        return (np.asarray(house_points, float) - np.array([self.x_m, self.y_m, self.z_m])) @ self.axes().T

    def to_house(self, common_points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_camera`."""
        return np.asarray(common_points, float) @ self.axes() + np.array([self.x_m, self.y_m, self.z_m])

    def extrinsics(self) -> dict:
        """Pose of the frame ``frame_id`` (the layout's own axes) in ``house``: translation and quaternion."""
        rot = (self.axes().T * np.asarray(self.layout.axis_signs)[None, :])  # columns: layout axes in house
        return {'frame_id': self.frame_id, 'parent_frame': HOUSE_FRAME, 'layout': self.layout.name,
                'translation_m': [self.x_m, self.y_m, self.z_m], 'rotation_xyzw': _quaternion(rot),
                'yaw_deg': self.yaw_deg, 'pitch_deg': self.pitch_deg, 'fov_deg': self.fov_deg,
                'range_m': list(self.range_m)}


def _quaternion(r: np.ndarray) -> list[float]:
    """(x, y, z, w) of a rotation matrix, rounded to 9 decimals, w >= 0."""
    return [round(v, 9) + 0.0 for v in matrix_quaternion(r)]


def house_model(cameras: Sequence[Camera], rooms: dict[str, str] | None = None,
                shared_views: Sequence[Sequence[str]] = (), merge_distance_m: float = DEFAULT_MERGE_DISTANCE_M,
                ) -> HouseModel:
    """The house file of a scene's cameras (:mod:`movement_common.house`): each camera's body pose (yaw, pitch)
    and its frame, ``rooms`` (camera -> room; default its own name) and the cameras that share a view."""
    cams = {c.name: make_camera(c.name, (c.x_m, c.y_m, c.z_m), (0.0, c.pitch_deg, c.yaw_deg),
                                (rooms or {}).get(c.name, c.name), c.layout, c.frame_id) for c in cameras}
    shared = frozenset(frozenset((a, b)) for g in shared_views for a in g for b in g if a != b)
    return HouseModel(cams, shared, float(merge_distance_m), HOUSE_FRAME, 'synthesised scene')


@dataclass(frozen=True)
class Actor:
    """One person of the scene and their script: letters (:class:`Sample`) and everyday kinds (``str``)."""

    name: str
    x_m: float = 2.0
    y_m: float = 0.0
    heading_deg: float = 180.0
    actions: tuple = ()
    #: The first action starts this long after the person is in place.
    start_s: float = 1.5
    #: Walks in at this scene time (absent before; None: there from the start) ...
    enter_s: float | None = None
    #: ... and walks out this long after the last action (None: stays to the end).
    leave_after_s: float | None = None
    #: Where the walks start and end, relative to the standing point (m, house frame).
    walk_offset_m: tuple[float, float] = (0.0, 3.5)
    walk_s: float = 2.5
    #: Pause after each action (s, drawn uniformly).
    pause_s: tuple[float, float] = (1.0, 3.0)
    everyday: EverydayParams = PRESETS['tune']


@dataclass
class Scene:
    """What :func:`synthesize_scene` made: per camera a :class:`Recording` (all bodies it tracked, and tags)."""

    recordings: dict[str, Recording]
    cameras: list[Camera]
    actors: list[Actor]
    seed: int
    #: Per camera, per body id: the actor it is and its first and last stamp (ns).
    bodies: dict[str, dict[int, tuple[str, int, int]]] = field(default_factory=dict)
    #: The house file of the scene (rooms, poses, shared views), when it has several cameras.
    house: HouseModel | None = None


def tag_source_fields(source: str) -> dict[str, str]:
    """``origin``, ``action``, ``actor`` and ``body`` of a scene tag's source.

    For example ``lasa:GShape:4;action=3;actor=ann;body=2``.
    """
    head, *rest = source.split(';')
    out = {'origin': head}
    for item in rest:
        key, _, value = item.partition('=')
        out[key.strip()] = value.strip()
    return out


@dataclass
class _Plan:
    hand: np.ndarray          # (n, 3) right hand, actor-local common axes
    floor: np.ndarray         # (n, 2) standing point per frame (house)
    present: np.ndarray       # (n,) bool
    tags: list[tuple[int, int, str, str]]  # (first frame, last frame, label, origin)


def _plan_actor(actor: Actor, cfg: SynthConfig, rng: np.random.Generator, n_min: int = 0) -> _Plan:
    """Right-hand path, floor point and presence of one actor, frame by frame, and their tag periods."""
    person = cfg.person
    sh_r = np.array([person.shoulder_half_width_m, -person.sensor_height_m + 1.43, person.distance_m])
    rest_r = sh_r + rest_hand(person, +1)
    rate = cfg.rate_hz
    enter = 0 if actor.enter_s is None else round(actor.enter_s * rate)
    walk = round(actor.walk_s * rate) if actor.enter_s is not None else 0
    parts = [np.repeat(rest_r[None], enter + walk + max(1, round(actor.start_s * rate)), axis=0)]
    n = len(parts[0])
    tags: list[tuple[int, int, str, str]] = []
    for index, action in enumerate(actor.actions):
        if isinstance(action, Sample):
            rise, letter, lower, _ = letter_path(action, rng, cfg, sh_r, rest_r)
            tags.append((n + len(rise), n + len(rise) + len(letter) - 1, action.label,
                         f'{action.source or action.label};action={index}'))
            seg = [rise, letter, lower]
        else:
            path = sh_r + movement_path(action, rng, actor.everyday, rate)
            tags.append((n, n + len(path) - 1, other_label(action),
                         f'everyday:{action}:{actor.everyday.name};action={index}'))
            seg = [path]
        seg.append(np.repeat(rest_r[None], max(1, round(rng.uniform(*actor.pause_s) * rate)), axis=0))
        parts += seg
        n += sum(len(s) for s in seg)
    leave_at = None
    if actor.leave_after_s is not None:
        leave_at = n + round(actor.leave_after_s * rate)
        parts.append(np.repeat(rest_r[None], leave_at + round(actor.walk_s * rate) - n, axis=0))
        n = len(np.concatenate(parts))
    hand = np.concatenate(parts)
    if len(hand) < n_min:
        hand = np.concatenate([hand, np.repeat(rest_r[None], n_min - len(hand), axis=0)])
    n = len(hand)
    spot = np.array([actor.x_m, actor.y_m])
    off = np.asarray(actor.walk_offset_m, float)
    floor = np.repeat(spot[None], n, axis=0)
    present = np.ones(n, dtype=bool)
    present[:enter] = False
    if walk:
        s = np.arange(walk) / walk
        floor[enter:enter + walk] = spot + off * (1 - s)[:, None]
    if leave_at is not None:
        w = round(actor.walk_s * rate)
        s = np.arange(1, w + 1) / w
        floor[leave_at:leave_at + w] = spot + off * s[:, None]
        present[leave_at + w:] = False
    return _Plan(hand, floor, present, tags)


def _to_house(local: np.ndarray, floor: np.ndarray, actor: Actor, cfg: SynthConfig) -> np.ndarray:
    """Actor-local common-axes joints (n, J, 3) into the house frame, standing at ``floor`` (n, 2)."""
    person = cfg.person
    phi = math.radians(actor.heading_deg)
    g = np.array([math.cos(phi), math.sin(phi), 0.0])      # facing
    r = np.array([math.sin(phi), -math.cos(phi), 0.0])     # the person's right
    up = np.array([0.0, 0.0, 1.0])
    base = np.column_stack([floor, np.zeros(len(floor))])[:, None, :]
    x, y, z = local[..., 0:1], local[..., 1:2], local[..., 2:3]
    return base + (person.distance_m - z) * g + (person.sensor_height_m + y) * up + x * r


def _visible_runs(pelvis_cam: np.ndarray, present: np.ndarray, camera: Camera) -> list[tuple[int, int]]:
    """Frame index runs [a, b) in which the camera tracks the body."""
    z = pelvis_cam[:, 2]
    angle = np.degrees(np.arctan2(np.abs(pelvis_cam[:, 0]), np.maximum(z, 1e-9)))
    ok = present & (z >= camera.range_m[0]) & (z <= camera.range_m[1]) & (angle <= camera.fov_deg / 2)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def synthesize_scene(actors: Sequence[Actor], cameras: Sequence[Camera], seed: int = 0,
                     config: SynthConfig | None = None, tail_s: float = 1.0) -> Scene:
    """Render the actors' scripts into every camera; deterministic for a seed."""
    cfg = config or SynthConfig()
    if not actors or not cameras:
        raise ValueError('a scene needs at least one actor and one camera')
    if len({c.name for c in cameras}) != len(cameras) or len({a.name for a in actors}) != len(actors):
        raise ValueError('camera and actor names must be unique')
    plans = [_plan_actor(a, cfg, np.random.default_rng([seed, 1, k])) for k, a in enumerate(actors)]
    n = max(len(p.hand) for p in plans) + round(tail_s * cfg.rate_hz)
    plans = [_plan_actor(a, cfg, np.random.default_rng([seed, 1, k]), n) for k, a in enumerate(actors)]
    bodies_house = []
    for k, (actor, plan) in enumerate(zip(actors, plans, strict=True)):
        local = body_motion(plan.hand, np.random.default_rng([seed, 2, k]), cfg)
        bodies_house.append(_to_house(local, plan.floor, actor, cfg))
    stamps = frame_stamps(cfg, n)
    recordings: dict[str, Recording] = {}
    bodies: dict[str, dict[int, tuple[str, int, int]]] = {}
    for ci, cam in enumerate(cameras):
        cam_stamps = stamps + round(cam.phase_ms * 1e6)
        runs = []
        for k, (plan, house) in enumerate(zip(plans, bodies_house, strict=True)):
            common = cam.to_camera(house)
            for a, b in _visible_runs(common[:, _CI['pelvis']], plan.present, cam):
                runs.append((a, k, b, common))
        frames, tags = [], []
        bodies[cam.name] = {}
        for body_id, (a, k, b, common) in enumerate(sorted(runs, key=lambda r: (r[0], r[1])), cam.first_body_id):
            actor, plan = actors[k], plans[k]
            inside = [(s, e, lab, src) for s, e, lab, src in plan.tags if a <= s and e < b]
            keep = sorted({i - a for s, e, _, _ in inside for i in (s, e)})
            frames += sensor_frames(common[a:b], np.random.default_rng([seed, 3, ci, k, a]), cfg, cam.layout, keep,
                                    body_id, cam.frame_id, cam_stamps[a:b])
            tags += [Tag(lab, int(cam_stamps[s]) * 1e-9, int(cam_stamps[e]) * 1e-9,
                         f'{src};actor={actor.name};body={body_id}') for s, e, lab, src in inside]
            bodies[cam.name][body_id] = (actor.name, int(cam_stamps[a]), int(cam_stamps[b - 1]))
        if not frames:
            raise ValueError(f'camera {cam.name!r} sees nobody')
        frames.sort(key=lambda f: (f.stamp_ns, f.body_id))
        tags.sort(key=lambda t: (t.start_s, t.end_s))
        sources = [t.source for t in tags]
        recordings[cam.name] = Recording(frames=frames, tags=tags, layout=cam.layout, seed=seed, n_frames_total=n,
                                         sources=sources)
    return Scene(recordings, list(cameras), list(actors), seed, bodies)


# --- the scenes of the bundled bags ------------------------------------------------------------------------

#: The camera of one-camera scenes: at the origin, looking along +x (an actor at (2, 0) facing 180 deg is the
#: lone person 2 m in front of it, as in :func:`movement_synthesis.synth.synthesize`).
FRONT = Camera('')


def _mixed(letters: Sequence[Sample], n_other: int, rng: np.random.Generator) -> tuple:
    acts = list(letters) + kind_sequence(n_other, rng)
    return tuple(acts[int(k)] for k in rng.permutation(len(acts)))


def everyday_scene(letters: Sequence[Sample], n_other: int, preset: str = 'test', seed: int = 0) -> Scene:
    """One person, one camera: ``letters`` and ``n_other`` everyday movements (``preset`` ranges), shuffled."""
    rng = np.random.default_rng([seed, 0])
    actor = Actor('writer', actions=_mixed(letters, n_other, rng), everyday=PRESETS[preset])
    return synthesize_scene([actor], [FRONT], seed)


def people_scene(letters: Sequence[Sample], seed: int = 0) -> Scene:
    """Several people, one camera. A bystander stands idle from the start (body 1); the main writer arrives
    second (body 2) and writes half the letters with a few everyday movements between; a second writer walks
    in and writes the other half at the same time; a third person walks in, does everyday things, walks out.
    """
    rng = np.random.default_rng([seed, 0])
    half = len(letters) // 2
    first, second = list(letters[:half]), list(letters[half:])
    actors = [
        Actor('bystander', 2.6, 1.0, 200.0),
        Actor('writer', 2.0, 0.0, 180.0, _mixed(first, max(1, half // 4), rng), enter_s=0.5),
        Actor('second_writer', 2.4, -0.9, 165.0, tuple(second), enter_s=6.0, walk_offset_m=(0.5, -3.0)),
        Actor('passer_by', 3.4, 0.4, 190.0, _mixed([], 3, rng), enter_s=15.0, leave_after_s=1.0,
              walk_offset_m=(0.0, 3.0), everyday=PRESETS['test']),
    ]
    return synthesize_scene(actors, [FRONT], seed)


#: The two cameras of :func:`two_camera_scene`: one in front of the writer, one on the right, turned to it.
TWO_CAMERAS = (Camera('cam_front', 0.0, 0.0, 0.9, 0.0),
               Camera('cam_side', 0.9, -1.6, 1.1, 62.0, pitch_deg=6.0, phase_ms=13.0, first_body_id=5))


def two_camera_scene(letters: Sequence[Sample], n_other: int = 0, seed: int = 0) -> Scene:
    """One person writing ``letters`` (and ``n_other`` everyday movements) seen by both :data:`TWO_CAMERAS`, which
    share a view of the living room."""
    rng = np.random.default_rng([seed, 0])
    actor = Actor('writer', 2.0, 0.0, 195.0, _mixed(letters, n_other, rng))
    sc = synthesize_scene([actor], TWO_CAMERAS, seed)
    sc.house = house_model(TWO_CAMERAS, {c.name: 'living_room' for c in TWO_CAMERAS}, [[c.name for c in TWO_CAMERAS]])
    return sc


def shared_view_scene(letters: Sequence[Sample], n_other: int = 0, seed: int = 0) -> Scene:
    """Two writers 1.2-1.6 m apart in one living room, writing at overlapping times (``letters`` shared out, and
    ``n_other`` everyday movements), seen by three cameras that share the view: one in front, one on the right
    and one on the left, each turned towards the pair at a seeded angle (the side ones 35-75 degrees off the
    writers' facing), height and tilt, with their own clock phases and tracker ids. Every letter is seen by two
    or three cameras; the two writers must stay two people."""
    rng = np.random.default_rng([seed, 0])
    acts = _mixed(letters, n_other, rng)
    w1 = (2.0 + float(rng.uniform(-0.2, 0.2)), 0.55 + float(rng.uniform(0.0, 0.25)))
    w2 = (2.2 + float(rng.uniform(-0.2, 0.2)), -0.65 - float(rng.uniform(0.0, 0.25)))
    mid = np.array([(w1[0] + w2[0]) / 2, (w1[1] + w2[1]) / 2])

    def towards(name: str, x: float, y: float, **kw) -> Camera:
        yaw = math.degrees(math.atan2(mid[1] - y, mid[0] - x))
        return Camera(name, x, y, float(rng.uniform(0.8, 1.3)), yaw, pitch_deg=float(rng.uniform(0.0, 10.0)),
                      phase_ms=float(rng.uniform(0, 33)), **kw)

    def side(sign: float) -> tuple[float, float]:
        angle = math.radians(sign * float(rng.uniform(35.0, 75.0)))     # off the writers' facing (-x)
        dist = float(rng.uniform(2.0, 2.6))
        return float(mid[0] - dist * math.cos(angle)), float(mid[1] + dist * math.sin(angle))

    cams = [towards('cam_front', 0.0, float(rng.uniform(-0.3, 0.3))),
            towards('cam_right', *side(-1.0), first_body_id=5),
            towards('cam_left', *side(1.0), first_body_id=11)]
    actors = [Actor('writer_a', *w1, float(rng.uniform(170, 195)), tuple(acts[0::2]), start_s=1.5),
              Actor('writer_b', *w2, float(rng.uniform(165, 190)), tuple(acts[1::2]),
                    start_s=2.0 + float(rng.uniform(0.0, 2.0)))]
    sc = synthesize_scene(actors, cams, seed)
    sc.house = house_model(cams, {c.name: 'living_room' for c in cams}, [[c.name for c in cams]])
    return sc


#: Rooms of :func:`rooms_scene` lie this far apart along x: no camera sees another room's writer.
ROOM_SPACING_M = 12.0


def rooms_scene(letters: Sequence[Sample], rooms: int = 13, seed: int = 0) -> Scene:
    """One writer per room, one camera per room, everybody writing at overlapping times, and every room's tracker
    calling its writer body 1 (the ids collide across cameras, as with one tracker per room). ``letters`` are
    shared out between the rooms (room k writes letters k, k + rooms, ...); each room starts within a second
    of the others and pauses 1-3 s between letters, so letters of different rooms overlap in time. The house
    file: each camera its own room, no shared views."""
    if rooms < 1 or len(letters) < rooms:
        raise ValueError(f'a scene of {rooms} rooms needs at least as many letters (got {len(letters)})')
    rng = np.random.default_rng([seed, 0])
    cameras = [Camera(f'room_{k + 1:02d}', ROOM_SPACING_M * k, 0.0, 0.9, 0.0, phase_ms=float(rng.uniform(0, 33)))
               for k in range(rooms)]
    actors = [Actor(f'writer_{k + 1:02d}', ROOM_SPACING_M * k + 2.0, float(rng.uniform(-0.3, 0.3)),
                    float(rng.uniform(170, 190)), tuple(letters[k::rooms]), start_s=1.5 + float(rng.uniform(0, 1)))
              for k in range(rooms)]
    sc = synthesize_scene(actors, cameras, seed)
    sc.house = house_model(cameras, {c.name: c.name.replace('room_', 'room ') for c in cameras})
    return sc
