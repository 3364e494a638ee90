"""The house model: which cameras there are, in which room, where they stand and which of them share a view.

Why: fusion must never merge the letters of two people in two rooms just because they wrote at the same
time, and must merge two cameras' views of one person only where those cameras can see the same place and
the bodies they report stand at the same spot. That needs each camera's pose in one house frame and the
list of cameras that see the same space, which only the installer knows: one YAML file, read by the
``house_fusion`` node, ``movrec house-eval``, ``movrec scale-bench`` and the tag editor (ROS-free here).

The file (example: ``movrec_bringup/config/houses/example_house.yaml``)::

    frame: house                  # the house frame (REP-105 style: metres, x forward, y left, z up)
    merge_distance_m: 0.6         # two cameras' bodies closer than this (house frame) are one person
    cameras:
      - name: kitchen             # the detector's ``camera`` parameter (a ROS name token)
        room: kitchen             # any text; default: the camera's name
        layout: kinect_v2         # axes of its skeletons: kinect_v1 / kinect_v2 / azure_kinect
        frame_id: kitchen_skeleton_frame   # frame of its skeletons (default from name and layout)
        position: [4.2, 1.0, 1.1] # metres, in the house frame
        rpy_deg: [0, 10, 180]     # or rpy (radians) or orientation_xyzw
    shared_views:
      - [living_room, living_room_side]   # cameras that can see the same person

A camera's pose is that of its body, ``<name>_link`` in REP-103 axes: x along its viewing direction, y to its
left, z up (roll, pitch, yaw about fixed x, y, z; a positive pitch looks down). Its skeletons come in the
layout's own axes (:mod:`movement_common.layouts`), so a point ``p`` of ``frame_id`` is
``R_link @ SKELETON_TO_REP103 @ layout.to_common(p) + position`` in the house: :meth:`HouseModel.to_house`.

Rules: a camera named twice, a shared view naming a camera the file does not define, a non-finite or missing
position or orientation, an unknown key or layout are one :class:`HouseError` naming the file and every
problem (a node refuses to start). A camera the file does not name is a warning for the caller and is its
own room, merged with nobody. Without a file (:meth:`HouseModel.empty`) every camera is its own room and no
two cameras are ever merged.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .layouts import LAYOUTS, SKELETON_TO_REP103, Layout, camera_frame_id

#: Default house frame name and merge distance (two trackers' torso estimates of one person differ by a
#: few centimetres plus the cameras' calibration error; two people rarely stand closer than this).
HOUSE_FRAME = 'house'
DEFAULT_MERGE_DISTANCE_M = 0.6
#: A camera's name is a detector's ``camera`` parameter, a node name and a topic namespace: one ROS name token.
CAMERA_NAME = re.compile(r'[A-Za-z][A-Za-z0-9_]*')
_TOP_KEYS = {'frame', 'merge_distance_m', 'cameras', 'shared_views'}
_CAMERA_KEYS = {'name', 'room', 'layout', 'frame_id', 'position', 'rpy', 'rpy_deg', 'orientation_xyzw'}


class HouseError(ValueError):
    """A house file that cannot be used; the message names the file and every problem."""


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation of fixed-axis roll (x), pitch (y), yaw (z), REP-103: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, w >= 0 (Shepperd's method)."""
    tr = float(np.trace(r))
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
    if q[3] < 0:
        q = [-v for v in q]
    return tuple(float(v) + 0.0 for v in q)  # type: ignore[return-value]


@dataclass(frozen=True)
class StaticTransform:
    """One transform for /tf_static: ``child`` in ``parent`` (translation m, rotation x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation_xyzw: tuple[float, float, float, float]


@dataclass(frozen=True)
class HouseCamera:
    """One camera of the house file: its room, its body pose in the house frame, its skeletons' frame and axes."""

    name: str
    room: str
    layout: Layout
    frame_id: str
    position: np.ndarray = field(repr=False)
    #: Columns: the camera body's REP-103 axes (forward, left, up) in the house frame.
    rotation: np.ndarray = field(repr=False)

    @property
    def link_frame(self) -> str:
        return f'{self.name}_link'

    @property
    def sensor_rotation(self) -> np.ndarray:
        """Rotation of the skeletons' frame (``frame_id``, the layout's own axes) in the house frame."""
        return self.rotation @ SKELETON_TO_REP103 @ np.diag(self.layout.axis_signs)

    def to_house(self, points: np.ndarray) -> np.ndarray:
        """Points (..., 3) of ``frame_id`` in the house frame."""
        return np.asarray(points, float) @ self.sensor_rotation.T + self.position

    def from_house(self, points: np.ndarray) -> np.ndarray:
        """House points (..., 3) in ``frame_id`` (inverse of :meth:`to_house`)."""
        return (np.asarray(points, float) - self.position) @ self.sensor_rotation


@dataclass(frozen=True)
class HouseModel:
    """The cameras of a house and which of them see the same space (see the module docstring)."""

    cameras: Mapping[str, HouseCamera] = field(default_factory=dict)
    #: Unordered camera pairs that can see the same person.
    shared: frozenset[frozenset[str]] = frozenset()
    merge_distance_m: float = DEFAULT_MERGE_DISTANCE_M
    frame: str = HOUSE_FRAME
    source: str = ''

    @classmethod
    def empty(cls) -> HouseModel:
        """No house file: every camera is its own room and no two cameras are ever merged."""
        return cls(source='')

    def knows(self, camera: str) -> bool:
        return camera in self.cameras

    def room_of(self, camera: str) -> str:
        """The camera's room; a camera the file does not name is its own room (its name; '' for a lone camera)."""
        cam = self.cameras.get(camera)
        return cam.room if cam is not None else camera

    def shares_view(self, a: str, b: str) -> bool:
        """Whether cameras ``a`` and ``b`` (different, both in the file) can see the same person."""
        return a != b and frozenset((a, b)) in self.shared

    def to_house(self, camera: str, point: Sequence[float] | np.ndarray) -> np.ndarray | None:
        """A point of the camera's skeleton frame in the house frame; None for an unknown camera or a
        non-finite point."""
        cam = self.cameras.get(camera)
        p = np.asarray(point, float)
        if cam is None or p.shape != (3,) or not np.all(np.isfinite(p)):
            return None
        return cam.to_house(p)

    def unknown(self, cameras: Iterable[str]) -> list[str]:
        """The cameras of ``cameras`` that the file does not name (for a warning), '' (a lone camera) left out
        when there is no file."""
        return sorted({c for c in cameras if c not in self.cameras and (self.cameras or c)})

    def static_transforms(self) -> list[StaticTransform]:
        """Per camera, its skeletons' frame in the house frame: what /tf_static needs to place its bodies."""
        return [StaticTransform(self.frame, cam.frame_id, tuple(float(v) for v in cam.position),
                                matrix_quaternion(cam.sensor_rotation)) for cam in self.cameras.values()]

    def to_dict(self) -> dict:
        """The file's content (rpy in degrees), e.g. to write a house file for a synthesised scene."""
        cams = []
        for cam in self.cameras.values():
            r = cam.rotation
            pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
            roll, yaw = math.atan2(r[2, 1], r[2, 2]), math.atan2(r[1, 0], r[0, 0])
            cams.append({'name': cam.name, 'room': cam.room, 'layout': cam.layout.name, 'frame_id': cam.frame_id,
                         'position': [round(float(v), 6) for v in cam.position],
                         'rpy_deg': [round(math.degrees(a), 6) + 0.0 for a in (roll, pitch, yaw)]})
        shared = sorted(sorted(p) for p in self.shared)
        return {'frame': self.frame, 'merge_distance_m': self.merge_distance_m, 'cameras': cams,
                'shared_views': shared}


def make_camera(name: str, position: Sequence[float], rpy_deg: Sequence[float] = (0.0, 0.0, 0.0), room: str = '',
                layout: str | Layout = 'kinect_v2', frame_id: str = '') -> HouseCamera:
    """A camera from a pose in code (scenes, tests): the same checks as a file's entry."""
    entry = {'name': name, 'room': room or name, 'position': list(position), 'rpy_deg': list(rpy_deg),
             'layout': layout if isinstance(layout, str) else layout.name}
    if frame_id:
        entry['frame_id'] = frame_id
    problems: list[str] = []
    cam = _camera(entry, 0, problems)
    if cam is None:
        raise HouseError('; '.join(problems))
    return cam


def parse_house(doc: object, source: str = '<house>') -> HouseModel:
    """A house model from a parsed YAML document; every problem at once in one :class:`HouseError`."""
    problems: list[str] = []
    if not isinstance(doc, Mapping):
        raise HouseError(f'{source}: a house file is a mapping with cameras: [...] (got {type(doc).__name__})')
    _unknown_keys(doc, _TOP_KEYS, '', problems)
    frame = doc.get('frame', HOUSE_FRAME)
    if not isinstance(frame, str) or not frame:
        problems.append(f'frame must be a non-empty name, not {frame!r}')
        frame = HOUSE_FRAME
    dist = _number(doc.get('merge_distance_m', DEFAULT_MERGE_DISTANCE_M))
    if dist is None or not dist > 0:
        problems.append(f'merge_distance_m must be a positive number of metres, not {doc.get("merge_distance_m")!r}')
        dist = DEFAULT_MERGE_DISTANCE_M
    entries = doc.get('cameras')
    cameras: dict[str, HouseCamera] = {}
    if not isinstance(entries, list) or not entries:
        problems.append('cameras must be a non-empty list of camera entries')
        entries = []
    for i, entry in enumerate(entries):
        cam = _camera(entry, i, problems)
        if cam is None:
            continue
        if cam.name in cameras:
            problems.append(f'camera {cam.name!r} is named twice')
            continue
        cameras[cam.name] = cam
    named = {str(e.get('name')) for e in entries if isinstance(e, Mapping)}
    frames: dict[str, str] = {}
    for cam in cameras.values():
        if cam.frame_id in frames:
            problems.append(f'cameras {frames[cam.frame_id]!r} and {cam.name!r} have one frame_id {cam.frame_id!r}')
        frames[cam.frame_id] = cam.name
    shared: set[frozenset[str]] = set()
    views = doc.get('shared_views') or []
    if not isinstance(views, list):
        problems.append('shared_views must be a list of lists of camera names')
        views = []
    for i, group in enumerate(views):
        if not isinstance(group, list) or len(group) < 2 or not all(isinstance(c, str) for c in group):
            problems.append(f'shared_views[{i}] must list at least two camera names, not {group!r}')
            continue
        missing = [c for c in group if c not in named]
        if missing:
            problems.append(f'shared_views[{i}] names camera(s) {missing} that cameras does not define')
        if len(set(group)) != len(group):
            problems.append(f'shared_views[{i}] names a camera twice: {group}')
        shared |= {frozenset((a, b)) for a in group for b in group if a != b}
    if problems:
        raise HouseError(f'{source}: ' + '; '.join(problems))
    return HouseModel(cameras, frozenset(shared), float(dist), frame, source)


def load_house(path: str | Path) -> HouseModel:
    """Read and check a house file (YAML); :class:`HouseError` for any problem, with the file's name."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as exc:
        raise HouseError(f'{path}: cannot read the house file: {exc}') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise HouseError(f'{path}: not YAML: {exc}') from None
    return parse_house(doc, str(path))


def write_house(path: str | Path, model: HouseModel, comment: str = '') -> Path:
    """Write ``model`` as a house file (what :func:`load_house` reads back)."""
    import yaml

    path = Path(path)
    head = ''.join(f'# {line}\n' for line in comment.splitlines())
    path.write_text(head + yaml.safe_dump(model.to_dict(), sort_keys=False, default_flow_style=None),
                    encoding='utf-8')
    return path


def _unknown_keys(mapping: Mapping, known: set[str], where: str, problems: list[str]) -> None:
    """A misspelt key is a problem, not silently a default."""
    extra = sorted(set(map(str, mapping)) - known)
    if extra:
        problems.append(f'{where}unknown key(s) {extra} (known: {sorted(known)})')


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def _vector(value: object, n: int) -> np.ndarray | None:
    if not isinstance(value, list | tuple) or len(value) != n:
        return None
    out = [_number(v) for v in value]
    if any(v is None for v in out):
        return None
    return np.array(out, float)


def _camera(entry: object, i: int, problems: list[str]) -> HouseCamera | None:
    """One checked camera entry, or None with its problems appended."""
    if not isinstance(entry, Mapping):
        problems.append(f'cameras[{i}] must be a mapping, not {entry!r}')
        return None
    name = entry.get('name')
    where = f'camera {name!r}' if isinstance(name, str) else f'cameras[{i}]'
    n0 = len(problems)
    if not isinstance(name, str) or not CAMERA_NAME.fullmatch(name):
        problems.append(f'{where}: name must be a ROS name token (a letter, then letters, digits, _), not {name!r}')
    _unknown_keys(entry, _CAMERA_KEYS, f'{where}: ', problems)
    room = entry.get('room', name)
    if not isinstance(room, str) or not room:
        problems.append(f'{where}: room must be a non-empty text, not {room!r}')
    layout_name = entry.get('layout', 'kinect_v2')
    layout = LAYOUTS.get(layout_name) if isinstance(layout_name, str) else None
    if layout is None:
        problems.append(f'{where}: layout {layout_name!r} is none of {sorted(LAYOUTS)}')
    position = _vector(entry.get('position'), 3)
    if position is None or not np.all(np.isfinite(position)):
        problems.append(f'{where}: position must be three finite numbers (metres), not {entry.get("position")!r}')
    given = [k for k in ('rpy', 'rpy_deg', 'orientation_xyzw') if k in entry]
    rotation = None
    if len(given) > 1:
        problems.append(f'{where}: give one orientation, not {given}')
    elif not given:
        problems.append(f'{where}: no orientation (rpy_deg, rpy or orientation_xyzw)')
    else:
        key = given[0]
        v = _vector(entry[key], 4 if key == 'orientation_xyzw' else 3)
        if v is None or not np.all(np.isfinite(v)):
            problems.append(f'{where}: {key} must be {4 if key == "orientation_xyzw" else 3} finite numbers, '
                            f'not {entry[key]!r}')
        elif key == 'orientation_xyzw':
            norm = float(np.linalg.norm(v))
            if not 0.9 < norm < 1.1:
                problems.append(f'{where}: orientation_xyzw {v.tolist()} is not a unit quaternion (norm {norm:.3f})')
            else:
                rotation = quaternion_matrix(v / norm)
        else:
            rotation = rpy_matrix(*(np.radians(v) if key == 'rpy_deg' else v))
    frame_id = entry.get('frame_id')
    if frame_id is not None and (not isinstance(frame_id, str) or not frame_id):
        problems.append(f'{where}: frame_id must be a non-empty frame name, not {frame_id!r}')
    if len(problems) > n0 or layout is None or position is None or rotation is None:
        return None
    return HouseCamera(name, room, layout, frame_id or camera_frame_id(name, layout), position, rotation)
