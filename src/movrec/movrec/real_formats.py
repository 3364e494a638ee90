"""Public real skeleton recordings as this project's frames and tags (ROS-free; ``movrec import-*`` writes bags).

Two formats:

- **UTKinect-Action3D** (Xia, Chen and Aggarwal, CVPR workshops 2012; Kinect v1, 10 people x 2 sequences,
  10 actions each with their start and end frame): ``joints_sXX_eYY.txt`` has one line per skeleton, the
  depth frame number then x, y, z of the 20 Kinect v1 joints in SDK order (metres, skeleton space), and
  ``actionLabel.txt`` gives per sequence ``label: first last`` frame numbers (``NaN`` where an action is
  missing). Frame numbers count the 30 Hz depth stream; several skeletons may carry one frame number (the
  first is kept) and many frames have none.
- **Joint-position CSV of motion capture** (the BVH conversions of CMU, SFU and Berkeley MHAD recordings in
  ``shared/real-recordings``): ``time`` (s), then ``<joint>.x,<joint>.y,<joint>.z`` per joint, y up, in
  the recording's unit; a joint map ``config.json`` (``Joints: {Name: {x-column, y-column, z-column}}``,
  0-based columns) names which columns are which of the Kinect v2 joints. Joints the map does not have
  are written NOT_TRACKED. One recording is one action: the whole file is one tag named after it.

- **MSR Action3D** (Li, Zhang and Liu, CVPR workshops 2010; a Kinect-like depth camera at 15 Hz, skeletons
  by the tracker of Shotton et al.; 20 actions, 10 people, 2-3 repetitions): ``aXX_sYY_eZZ_skeleton3D.txt``
  (real-world coordinates) has 20 lines per frame, ``x y z c`` of the 20 joints in the dataset's own order
  (:data:`MSR_JOINTS`), metres, y up, z the depth, the axes of Kinect v1 skeleton space. ``c`` is not a
  tracking state (the neck, spine and feet are 0 in almost every frame): every joint is written TRACKED.
  One clip is one action, cut at its start and end by the dataset's authors: the whole clip is one tag
  named after its action (:data:`MSR_ACTIONS`).

- **PKU-MMD** (Liu et al., 2017; Kinect v2, three views of each performance, continuous recordings of
  about 20 actions with rests between them; 51 actions, 11 of them two-person interactions):
  ``PKU_Skeleton_Renew/NNNN-V.txt`` has one line per 30 Hz frame, x y z of the 25 Kinect v2 joints in SDK
  order (metres, camera space) for each of two bodies (150 values; a body that is not there is all 0), and
  ``Train_Label_PKU_final/NNNN-V.txt`` one line per action, ``label,first,last,confidence`` (1-based frame
  numbers, the last one included; :data:`PKU_ACTIONS` names the labels). Frame ``k`` is at ``k / 30`` s.

Every problem is a :class:`movement_common.bags.BagError` naming the file and line.
"""

from __future__ import annotations

import gzip
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from movement_common.bags import BagError, SkeletonFrame
from movement_common.layouts import KINECT_V1, KINECT_V2
from movement_common.tags import Tag

#: UTKinect frame numbers count the depth stream's frames.
UTKINECT_FPS = 30.0
UTKINECT_NAME = re.compile(r'joints_(s\d+_e\d+)\.txt$')
#: Metres per unit of a motion-capture CSV.
UNITS = {'m': 1.0, 'cm': 0.01, 'mm': 0.001, 'in': 0.0254}
#: The joint map's names for the Kinect v2 joints (the others are NOT_TRACKED).
MOCAP_JOINTS = {
    'Head': 'Head', 'Neck': 'Neck', 'LeftShoulder': 'ShoulderLeft', 'RightShoulder': 'ShoulderRight',
    'LeftElbow': 'ElbowLeft', 'RightElbow': 'ElbowRight', 'LeftWrist': 'WristLeft', 'RightWrist': 'WristRight',
    'LeftHand': 'HandLeft', 'RightHand': 'HandRight', 'TopSpine': 'SpineShoulder', 'MidSpine': 'SpineMid',
    'BaseSpine': 'SpineBase', 'LeftHip': 'HipLeft', 'RightHip': 'HipRight', 'LeftKnee': 'KneeLeft',
    'RightKnee': 'KneeRight', 'LeftFoot': 'FootLeft', 'RightFoot': 'FootRight',
}
TRACKED = 2
#: MSR Action3D's joint order (its skeleton files), as Kinect v1 joint names.
MSR_JOINTS = ('ShoulderLeft', 'ShoulderRight', 'ShoulderCenter', 'Spine', 'HipLeft', 'HipRight', 'HipCenter',
              'ElbowLeft', 'ElbowRight', 'WristLeft', 'WristRight', 'HandLeft', 'HandRight', 'KneeLeft',
              'KneeRight', 'AnkleLeft', 'AnkleRight', 'FootLeft', 'FootRight', 'Head')
#: MSR Action3D's actions a01-a20.
MSR_ACTIONS = ('high_arm_wave', 'horizontal_arm_wave', 'hammer', 'hand_catch', 'forward_punch', 'high_throw',
               'draw_x', 'draw_tick', 'draw_circle', 'hand_clap', 'two_hand_wave', 'side_boxing', 'bend',
               'forward_kick', 'side_kick', 'jogging', 'tennis_swing', 'tennis_serve', 'golf_swing',
               'pick_up_and_throw')
MSR_FPS = 15.0
MSR_NAME = re.compile(r'(a(\d+)_s\d+_e\d+)(_skeleton3D)?\.txt$')


@dataclass
class Imported:
    """One recording: its frames, its annotated actions, and what was noticed on the way."""

    name: str
    frames: list[SkeletonFrame]
    tags: list[Tag]
    notes: list[str]
    #: Who performed it, when the set says (its subject, ``s01``): the bag's ``movrec.person``, so that a tag
    #: export groups trajectories by person and selection holds out people (:mod:`movrec.tagging.export`).
    person: str = ''


def _open_text(path: Path):
    try:
        if path.suffix == '.gz':
            return gzip.open(path, 'rt', encoding='utf-8', newline='')
        return open(path, encoding='utf-8', newline='')
    except FileNotFoundError:
        raise BagError(f'{path}: no such file') from None
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None


def _cells(path: Path):
    """(``path:line``, the line's whitespace-separated cells) of each non-blank line of a text file."""
    with _open_text(path) as fh:
        for lineno, line in enumerate(fh, 1):
            cells = line.split()
            if cells:
                yield f'{path}:{lineno}', cells


def _floats(cells: list[str], where: str) -> np.ndarray:
    try:
        v = np.array([float(c) for c in cells])
    except ValueError:
        bad = next(c for c in cells if not _is_float(c))
        raise BagError(f'{where}: {bad!r} is not a number') from None
    if not np.all(np.isfinite(v)):
        raise BagError(f'{where}: NaN or infinite value')
    return v


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# --- UTKinect-Action3D -----------------------------------------------------------------------------------

def read_utkinect_labels(path: Path) -> dict[str, list[tuple[str, int, int]]]:
    """``actionLabel.txt``: per sequence name (``s01_e01``), its actions as (label, first frame, last frame).
    Actions given as NaN are left out."""
    out: dict[str, list[tuple[str, int, int]]] = {}
    current: str | None = None
    with _open_text(path) as fh:
        for lineno, line in enumerate(fh, 1):
            text = line.strip()
            if not text:
                continue
            where = f'{path}:{lineno}'
            if ':' not in text:
                if not re.fullmatch(r's\d+_e\d+', text):
                    raise BagError(f'{where}: expected a sequence name like s01_e01 or "label: first last", '
                                   f'got {text[:40]!r}')
                current = text
                out.setdefault(current, [])
                continue
            if current is None:
                raise BagError(f'{where}: an action before the first sequence name')
            label, _, rest = text.partition(':')
            parts = rest.split()
            if len(parts) != 2:
                raise BagError(f'{where}: expected "label: first last", got {text[:60]!r}')
            if any(p.lower() == 'nan' for p in parts):
                continue
            try:
                first, last = int(parts[0]), int(parts[1])
            except ValueError:
                raise BagError(f'{where}: frame numbers {parts} are not integers') from None
            if last <= first or first < 0:
                raise BagError(f'{where}: action {label.strip()!r} from frame {first} to {last}')
            out[current].append((label.strip(), first, last))
    return out


def read_utkinect(path: Path, labels: dict[str, list[tuple[str, int, int]]] | None = None,
                  body_id: int = 1) -> Imported:
    """One ``joints_sXX_eYY.txt`` (Kinect v1 frames, stamps = frame number / 30 Hz) and its actions' tags."""
    path = Path(path)
    m = UTKINECT_NAME.search(path.name)
    name = m.group(1) if m else path.stem
    frames: list[SkeletonFrame] = []
    notes: list[str] = []
    last_frame, repeated = -1, 0
    n_cols = 1 + 3 * KINECT_V1.n_joints
    conf = np.full(KINECT_V1.n_joints, TRACKED, dtype=np.uint8)
    for where, cells in _cells(path):
        if len(cells) != n_cols:
            raise BagError(f'{where}: {len(cells)} values; expected {n_cols} (frame number, then x y z of the '
                           f'{KINECT_V1.n_joints} Kinect v1 joints)')
        v = _floats(cells, where)
        if v[0] != int(v[0]) or v[0] < 0:
            raise BagError(f'{where}: frame number {cells[0]!r} is not a non-negative integer')
        frame_no = int(v[0])
        if frame_no <= last_frame:
            if frame_no < last_frame:
                raise BagError(f'{where}: frame number {frame_no} after {last_frame}')
            repeated += 1
            continue
        last_frame = frame_no
        stamp_ns = round(frame_no / UTKINECT_FPS * 1e9)
        frames.append(SkeletonFrame(stamp_ns=stamp_ns, body_id=body_id, layout=KINECT_V1,
                                    positions=v[1:].reshape(KINECT_V1.n_joints, 3), confidence=conf.copy(),
                                    frame_id=KINECT_V1.frame_id))
    if not frames:
        raise BagError(f'{path}: no skeleton lines')
    if repeated:
        notes.append(f'{repeated} skeletons with the frame number of the previous one skipped')
    tags: list[Tag] = []
    for label, first, last in (labels or {}).get(name, []):
        tags.append(Tag(label, first / UTKINECT_FPS, last / UTKINECT_FPS, 'UTKinect-Action3D actionLabel.txt'))
    t0, t1 = frames[0].stamp_s, frames[-1].stamp_s
    inside = [tg for tg in tags if tg.start_s >= t0 - 1e-6 and tg.end_s <= t1 + 1e-6]
    if len(inside) < len(tags):
        notes.append(f'{len(tags) - len(inside)} actions outside the recorded frames left out')
    if labels is not None and name not in labels:
        notes.append(f'no actions for {name} in the label file')
    return Imported(name, frames, sorted(inside, key=lambda tg: tg.start_s), notes,
                    person=name.split('_')[0] if m else '')


# --- motion-capture joint-position CSV -------------------------------------------------------------------

def read_joint_map(path: Path) -> dict[str, tuple[int, int, int]]:
    """A ``config.json`` joint map: Kinect v2 joint name -> its (x, y, z) CSV columns."""
    try:
        data = json.loads(Path(path).read_text(encoding='utf-8'))
    except FileNotFoundError:
        raise BagError(f'{path}: no such file') from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise BagError(f'{path}: not a JSON joint map: {exc}') from None
    joints = data.get('Joints') if isinstance(data, dict) else None
    if not isinstance(joints, dict) or not joints:
        raise BagError(f'{path}: no "Joints" object')
    out: dict[str, tuple[int, int, int]] = {}
    for name, spec in joints.items():
        if name not in MOCAP_JOINTS:
            continue
        try:
            cols = tuple(int(spec[f'{a}-column']) for a in 'xyz')
        except (TypeError, KeyError, ValueError):
            raise BagError(f'{path}: joint {name}: needs integer x-column, y-column and z-column') from None
        if min(cols) < 1:
            raise BagError(f'{path}: joint {name}: column {min(cols)} (column 0 is the time)')
        out[MOCAP_JOINTS[name]] = cols  # type: ignore[assignment]
    needed = {'ShoulderLeft', 'ShoulderRight', 'SpineBase', 'SpineShoulder', 'HandRight'}
    if not needed <= set(out):
        raise BagError(f'{path}: the joint map lacks {", ".join(sorted(needed - set(out)))} '
                       f'(as {", ".join(k for k, v in MOCAP_JOINTS.items() if v in needed - set(out))})')
    return out


def read_mocap_csv(path: Path, joint_map: dict[str, tuple[int, int, int]], unit: str = 'cm', label: str = '',
                   rate_hz: float = 0.0, body_id: int = 1) -> Imported:
    """A joint-position CSV as Kinect v2 frames (y up kept; unit to metres). ``rate_hz`` > 0 keeps only frames
    at least 1/rate apart (a 480 Hz capture at a Kinect's 30 Hz). ``label``: the whole recording's action
    (default: the file's name)."""
    path = Path(path)
    name = re.sub(r'(_pos)?\.csv(\.gz)?$', '', path.name)
    scale = UNITS[unit]
    cols = {KINECT_V2.index(j): c for j, c in joint_map.items()}
    need = 1 + max(max(c) for c in joint_map.values())
    frames: list[SkeletonFrame] = []
    conf = np.zeros(KINECT_V2.n_joints, dtype=np.uint8)
    conf[list(cols)] = TRACKED
    idx = np.array(list(cols))
    src = np.array(list(cols.values()))
    last_t, kept_t = -math.inf, -math.inf
    with _open_text(path) as fh:
        for lineno, line in enumerate(fh, 1):
            cells = [c.strip() for c in line.split(',')]
            if not line.strip():
                continue
            where = f'{path}:{lineno}'
            if lineno == 1 and not _is_float(cells[0]):
                if cells[0].lower() != 'time':
                    raise BagError(f'{where}: first column is {cells[0]!r}, expected time')
                if len(cells) < need:
                    raise BagError(f'{where}: {len(cells)} columns, the joint map uses column {need - 1}')
                continue
            if len(cells) < need:
                raise BagError(f'{where}: {len(cells)} columns, the joint map uses column {need - 1}')
            v = _floats(cells[:need], where)
            t = float(v[0])
            if t <= last_t:
                raise BagError(f'{where}: time {cells[0]} does not increase')
            last_t = t
            if rate_hz > 0 and t - kept_t < 1.0 / rate_hz - 1e-3:  # a millisecond: rounded stamps
                continue
            kept_t = t
            pos = np.zeros((KINECT_V2.n_joints, 3))
            pos[idx] = v[src] * scale
            frames.append(SkeletonFrame(stamp_ns=round(t * 1e9), body_id=body_id, layout=KINECT_V2,
                                        positions=pos, confidence=conf.copy(), frame_id=KINECT_V2.frame_id))
    if not frames:
        raise BagError(f'{path}: no data rows')
    shoulders = np.median([np.linalg.norm(f.positions[KINECT_V2.index('ShoulderRight')]
                                          - f.positions[KINECT_V2.index('ShoulderLeft')]) for f in frames[:100]])
    notes = []
    if not 0.15 <= shoulders <= 0.8:
        notes.append(f'shoulders {shoulders:.2f} m apart: wrong --unit {unit}?')
    tags = [Tag(label or name, frames[0].stamp_s, frames[-1].stamp_s, f'file {path.name}')] if len(frames) > 1 else []
    return Imported(name, frames, tags, notes)


# --- MSR Action3D ----------------------------------------------------------------------------------------

def read_msr_action3d(path: Path, body_id: int = 1) -> Imported:
    """One ``aXX_sYY_eZZ_skeleton3D.txt`` as Kinect v1 frames at 15 Hz (stamps from 0) and its action's tag."""
    path = Path(path)
    m = MSR_NAME.search(path.name)
    name = m.group(1) if m else path.stem
    action = int(m.group(2)) if m else 0
    label = MSR_ACTIONS[action - 1] if 1 <= action <= len(MSR_ACTIONS) else name
    order = [KINECT_V1.index(j) for j in MSR_JOINTS]
    rows: list[np.ndarray] = []
    for where, cells in _cells(path):
        if len(cells) != 4:
            raise BagError(f'{where}: {len(cells)} values; expected 4 (x y z c of one joint, 20 lines a frame)')
        rows.append(_floats(cells, where))
    if not rows:
        raise BagError(f'{path}: no joint lines')
    if len(rows) % len(MSR_JOINTS):
        raise BagError(f'{path}: {len(rows)} joint lines, not a whole number of 20-joint frames')
    xyz = np.array(rows)[:, :3].reshape(-1, len(MSR_JOINTS), 3)
    if not np.any(xyz):
        raise BagError(f'{path}: every coordinate is 0 (no skeleton recorded)')
    conf = np.full(KINECT_V1.n_joints, TRACKED, dtype=np.uint8)
    frames = []
    for k, pts in enumerate(xyz):
        pos = np.zeros((KINECT_V1.n_joints, 3))
        pos[order] = pts
        frames.append(SkeletonFrame(stamp_ns=round(k / MSR_FPS * 1e9), body_id=body_id, layout=KINECT_V1,
                                    positions=pos, confidence=conf.copy(), frame_id=KINECT_V1.frame_id))
    tags = [Tag(label, frames[0].stamp_s, frames[-1].stamp_s, f'MSR Action3D clip {path.name}')] \
        if len(frames) > 1 else []
    notes = [] if m else ['not named aXX_sYY_eZZ: the file name is the label']
    return Imported(name, frames, tags, notes, person=name.split('_')[1] if m else '')


# --- PKU-MMD ---------------------------------------------------------------------------------------------

PKU_FPS = 30.0
PKU_NAME = re.compile(r'(\d+-[LMR])\.txt$')
#: PKU-MMD's actions 1-51 (its Actions.xlsx), as tag labels.
PKU_ACTIONS = (
    'bow', 'brushing_hair', 'brushing_teeth', 'check_time', 'cheer_up', 'clapping', 'cross_hands_in_front',
    'drink_water', 'drop', 'eat_meal', 'falling', 'giving_something', 'hand_waving', 'handshaking', 'hopping',
    'hugging', 'jump_up', 'kicking_other_person', 'kicking_something', 'phone_call', 'pat_on_back', 'pickup',
    'playing_with_phone', 'point_finger_at_other_person', 'pointing_to_something', 'punching_other_person',
    'pushing_other_person', 'put_on_hat', 'put_inside_pocket', 'reading', 'rub_two_hands', 'salute',
    'sitting_down', 'standing_up', 'take_off_hat', 'take_off_glasses', 'take_off_jacket',
    'take_out_of_pocket', 'taking_a_selfie', 'tear_up_paper', 'throw', 'touch_back', 'touch_chest',
    'touch_head', 'touch_neck', 'typing', 'use_a_fan', 'wear_jacket', 'wear_glasses', 'wipe_face', 'writing')
PKU_VALUES_PER_BODY = 3 * KINECT_V2.n_joints


def read_pku_mmd_labels(path: Path) -> list[tuple[str, int, int, int]]:
    """A ``Train_Label_PKU_final`` file: (label, first frame, last frame, confidence) per action."""
    out = []
    for where, cells in _cells(Path(path)):
        parts = ''.join(cells).split(',')
        if len(parts) != 4:
            raise BagError(f'{where}: expected "label,first,last,confidence", got {" ".join(cells)[:60]!r}')
        try:
            label, first, last, conf = (int(p) for p in parts)
        except ValueError:
            raise BagError(f'{where}: {parts} are not integers') from None
        if not 1 <= label <= len(PKU_ACTIONS):
            raise BagError(f'{where}: action {label}; PKU-MMD has actions 1-{len(PKU_ACTIONS)}')
        if first < 1 or last <= first:
            raise BagError(f'{where}: action {label} from frame {first} to {last}')
        out.append((PKU_ACTIONS[label - 1], first, last, conf))
    return out


def read_pku_mmd(path: Path, labels: list[tuple[str, int, int, int]] | None = None) -> Imported:
    """One ``PKU_Skeleton_Renew`` file as Kinect v2 frames of body 1 and, where it is there, body 2 (stamps
    ``k / 30`` s for line ``k``), and its actions' tags. Every joint is written TRACKED: the file has no state."""
    path = Path(path)
    m = PKU_NAME.search(path.name)
    name = m.group(1) if m else path.stem
    lines = list(_cells(path))
    if not lines:
        raise BagError(f'{path}: no skeleton lines')
    width = len(lines[0][1])
    for where, cells in lines:
        if len(cells) != width or width % PKU_VALUES_PER_BODY:
            raise BagError(f'{where}: {len(cells)} values; expected {2 * PKU_VALUES_PER_BODY} (x y z of the '
                           f'{KINECT_V2.n_joints} Kinect v2 joints of each of two bodies) on every line')
    try:
        values = np.array([cells for _, cells in lines], dtype=float)
    except ValueError:
        for where, cells in lines:
            _floats(cells, where)  # names the line
        raise
    bad = ~np.isfinite(values).all(axis=1)
    if bad.any():
        raise BagError(f'{lines[int(np.argmax(bad))][0]}: NaN or infinite value')
    bodies = values.reshape(len(values), -1, KINECT_V2.n_joints, 3)
    present = np.any(bodies != 0, axis=(2, 3))
    if not present.any():
        raise BagError(f'{path}: every coordinate is 0 (no skeleton recorded)')
    conf = np.full(KINECT_V2.n_joints, TRACKED, dtype=np.uint8)
    frames = [SkeletonFrame(stamp_ns=round((k + 1) / PKU_FPS * 1e9), body_id=b + 1, layout=KINECT_V2,
                            positions=bodies[k, b].copy(), confidence=conf.copy(), frame_id=KINECT_V2.frame_id)
              for k in range(len(bodies)) for b in range(bodies.shape[1]) if present[k, b]]
    notes = []
    seen = [b + 1 for b in range(bodies.shape[1]) if present[:, b].any()]
    if len(seen) > 1:
        counts = ', '.join(str(int(present[:, b - 1].sum())) for b in seen)
        notes.append(f'bodies {", ".join(map(str, seen))} ({counts} frames)')
    missing = int((~present[:, 0]).sum())
    if missing:
        notes.append(f'body 1 absent from {missing} frames')
    tags = [Tag(label, first / PKU_FPS, last / PKU_FPS, f'PKU-MMD label file (confidence {c})')
            for label, first, last, c in labels or []]
    inside = [tg for tg in tags if tg.end_s <= len(bodies) / PKU_FPS + 1e-6]
    if len(inside) < len(tags):
        notes.append(f'{len(tags) - len(inside)} actions past the last frame left out')
    # The set does not name who performed: the performance stands for its people, so that its cameras' files
    # (``0002-L``, ``-M``, ``-R``) are one group for the export and a selection holding out people.
    return Imported(name, frames, sorted(inside, key=lambda tg: tg.start_s), notes,
                    person=f'performance {m.group(1)[:-2]}' if m else '')
