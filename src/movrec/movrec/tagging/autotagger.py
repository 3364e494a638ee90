"""Autotag for a house's recordings (thesis chapter II): the batch work of ``movrec autotag``, ROS-free.

A smart house with many cameras records far more than anyone can tag by hand, mostly nobody
moving. For every bag under the given folders (rosbag2, mcap or sqlite3) and every skeleton
topic (camera) and body in it, this runs the motion detector node's own code
(:func:`motion_detector.batch.detect_recording`, tested equal to the node's per-frame loop) on
the fields it needs (:func:`movement_common.bags.read_body_streams`), optionally suggests a
label per movement with the recognizers' own ``recognize`` on the person-frame right-hand
trajectory (as the graph's recognizer nodes do), and writes

- each bag's tag file ``BAG/tags.xml`` + ``BAG/tags.csv`` (what ``movrec tag-editor BAG`` opens);
- each bag's detection record ``BAG/autotag.json`` (written last: a bag is done when it exists
  and is newer than the bag's files), from which the index is rebuilt and the tag editor opens
  the bag without detecting again;
- the index of the whole tree (``autotag_index.csv`` / ``.json``), a short report
  (``autotag_report.md``, ``autotag_report.png``: movements per hour per camera).

Safety. Every file is replaced atomically, so an interrupted run leaves finished bags complete
and no half-written file. Tags written by autotag have ``source="autotag:<topic>:<body>"`` and
the label ``movement``; any other tag (a person's label, the tag editor's, a generator's) is
kept as it is: detection only adds movements where no such tag lies and attaches its
suggestion (never its label) to the kept tag it overlaps. A bag that cannot be read, has no
skeleton topic or a tag file that cannot be parsed is one line of the report and of the
index, and the run goes on.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import io
import json
import multiprocessing
import os
import re
import signal
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

import numpy as np

from movement_common.bags import (
    MAX_SPAN_S,
    STORAGE_SUFFIXES,
    TAG_FILES,
    BagError,
    BodyStream,
    SpanWarning,
    is_bag_dir,
    read_body_streams,
)
from movement_common.inputs import read_json_bounded
from movement_common.intervals import most_overlapping, overlap
from movement_common.outputs import csv_safe_cell, write_text, write_with
from movement_common.recognizer import require_segment_model
from movement_common.tags import Tag, TagError, read_tags, tag_file_lock, tag_paths, write_tag_files

from ..registry import load_recognizer
from .export import DETECTED_LABEL, ExportError, recording_group, tag_samples, write_export

FORMAT_VERSION = 1
SIDECAR = 'autotag.json'
SOURCE = 'autotag'
INDEX_COLUMNS = ('bag', 'camera', 'topic', 'body', 'start', 'end', 'duration', 'suggested', 'confidence', 'label',
                 'error')
#: A stamp this far back is a clock jump (a looping recording): detection restarts, as the node does.
CLOCK_JUMP_S = 1.0


# --- finding bags ------------------------------------------------------------------------------------

def find_bags(paths: Iterable[str | os.PathLike]) -> tuple[list[Path], list[tuple[Path, str]]]:
    """Every bag directory under ``paths`` (recursively), and the paths that could not be searched, with why.

    A bag is a directory with ``metadata.yaml``, or with ``.mcap``/``.db3`` files (whose missing
    metadata is then reported when it is read). Hidden directories (partial writes, exports) are
    not entered.
    """
    bags: list[Path] = []
    problems: list[tuple[Path, str]] = []
    for p in map(Path, paths):
        if not p.exists():
            problems.append((p, 'no such file or directory'))
            continue
        if is_bag_dir(p):
            bags.append(p)
            continue
        if not p.is_dir():
            problems.append((p, 'not a bag directory or a folder'))
            continue

        def onerror(exc: OSError, p: Path = p) -> None:
            problems.append((Path(exc.filename or p), f'cannot read folder: {exc.strerror or exc}'))

        for dirpath, dirnames, _files in os.walk(p, onerror=onerror):
            d = Path(dirpath)
            if d != p and is_bag_dir(d):
                bags.append(d)
                dirnames[:] = []
                continue
            dirnames[:] = sorted(n for n in dirnames if not n.startswith('.'))
            if d == p and is_bag_dir(d):
                bags.append(d)
                dirnames[:] = []
    return sorted(set(bags)), problems


def bag_mtime_ns(bag: Path) -> int:
    """Newest modification time of the bag's own files (metadata and storage files)."""
    times = [f.stat().st_mtime_ns for f in bag.iterdir() if f.name == 'metadata.yaml' or f.suffix in STORAGE_SUFFIXES]
    return max(times, default=0)


# --- settings ------------------------------------------------------------------------------------------

@dataclass
class Settings:
    """What a bag's result depends on: a stored result made with other settings is redone."""

    detector: dict = field(default_factory=dict)
    """Detector parameters on top of the profile's (``--params FILE``)."""
    frame_tau_s: float = 1.0
    models: list[str] = field(default_factory=list)
    profile: str = 'actions'
    """Detection profile (:data:`motion_detector.detection.PROFILES`): Autotag's default finds every action."""

    def config(self) -> Any:
        from motion_detector.detection import profile_config

        return profile_config(self.profile, self.detector)

    def signature(self) -> dict:
        models = []
        for m in self.models:
            st = Path(m).stat()
            models.append({'path': str(Path(m).resolve()), 'size': st.st_size, 'mtime_ns': st.st_mtime_ns})
        return {'format': FORMAT_VERSION, 'profile': self.profile, 'detector': asdict(self.config()),
                'frame_tau_s': self.frame_tau_s, 'models': models}


def camera_of(bag: Path, topic: str) -> str:
    """The camera a topic records: its namespace (``/kitchen/body_tracking_data``: kitchen), else the bag's folder."""
    parts = [p for p in topic.split('/') if p]
    return '/'.join(parts[:-1]) if len(parts) > 1 else bag.parent.name or bag.name


# --- one body ------------------------------------------------------------------------------------------

def node_parts(t_ns: np.ndarray) -> list[np.ndarray]:
    """Frame indices the node would use, as parts detected afresh: duplicate and out-of-order stamps are
    dropped, a jump back by more than :data:`CLOCK_JUMP_S` starts a new part (the node's clock-jump restart)."""
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size == 0:
        return []
    runmax = np.maximum.accumulate(t)
    jump = np.flatnonzero(t[1:] < runmax[:-1] - int(CLOCK_JUMP_S * 1e9)) + 1
    parts = []
    for lo, hi in zip([0, *jump.tolist()], [*jump.tolist(), t.size], strict=True):
        seg = t[lo:hi]
        prev = np.concatenate([[np.iinfo(np.int64).min], np.maximum.accumulate(seg)[:-1]])
        parts.append(lo + np.flatnonzero(seg > prev))
    return parts


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """Frame indices as a slice when they are one run (a recording without dropped stamps: the usual case), so
    that selecting them is a view, not a copy of every joint of the recording."""
    if idx.size and int(idx[-1]) - int(idx[0]) == idx.size - 1:
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


@dataclass
class Movement:
    camera: str
    topic: str
    body: int
    start: float
    end: float
    suggested: str = ''
    confidence: float = 0.0
    scores: dict = field(default_factory=dict)
    label: str = DETECTED_LABEL

    @property
    def duration(self) -> float:
        return self.end - self.start


def suggest(recognizers: Sequence[Any], t: np.ndarray, x: np.ndarray) -> tuple[str, float, dict]:
    """Each recognizer's label and confidence on one person-frame trajectory; the first one's is the suggestion."""
    from movement_common.recognizer import check_segment
    from movement_common.trajectory import TrajectoryError

    out: dict[str, list] = {}
    for rec in recognizers:
        try:
            ts, xs = check_segment(t, x[:, :int(rec.n_dims or 2)])
            r = rec.recognize(ts, xs)
        except (TrajectoryError, ValueError):
            continue
        out[rec.kind] = [r.label, round(float(r.confidence), 4)]
    if not out:
        return '', 0.0, out
    label, conf = next(iter(out.values()))
    return label, float(conf), out


def detect_body(stream: BodyStream, settings: Settings, recognizers: Sequence[Any] = (),
                per_frame: bool = False, camera: str = '') -> tuple[list[Movement], np.ndarray, np.ndarray]:
    """The node's detection on one body's stream: movements, the person-frame hand per frame, times (s)."""
    from motion_detector.actions import detect_stream

    common = stream.common()
    t = stream.t_ns * 1e-9
    moves: list[Movement] = []
    hand_person = np.full((t.size, 3), np.nan)
    cfg = settings.config()
    for part in node_parts(stream.t_ns):
        idx = _as_slice(part)
        det = detect_stream(stream.layout, common[idx], stream.confidence[idx], stream.joints, t[idx], cfg,
                            settings.frame_tau_s, per_frame)
        hand_person[idx] = det.hand_person
        for seg in det.segments:
            label, conf, scores = suggest(recognizers, seg.t, seg.x) if recognizers else ('', 0.0, {})
            moves.append(Movement(camera, stream.topic, stream.body_id, seg.start, seg.end, label, conf, scores))
    return moves, hand_person, t


# --- tag files -----------------------------------------------------------------------------------------

def is_autotag_tag(tag: Tag) -> bool:
    """A tag autotag wrote and nobody changed: autotag's source and the detector's label."""
    return tag.source.split(':')[0] == SOURCE and tag.label == DETECTED_LABEL


def merge_tags(existing: Sequence[Tag], detected: Sequence[Tag]) -> tuple[list[Tag], int]:
    """Detected tags merged into a tag file's: every tag that is not autotag's own is kept as it is
    (a suggestion is attached to the one a detection overlaps most, its label untouched); detections
    where no kept tag lies are added. Returns the tags and how many were kept."""
    kept = [t for t in existing if not is_autotag_tag(t)]
    out = list(kept)
    for d in detected:
        best = most_overlapping(d.start_s, d.end_s, ((t.start_s, t.end_s) for t in out[:len(kept)]))
        if best is None:
            out.append(d)
        elif d.suggested:
            out[best] = replace(out[best], suggested=d.suggested, confidence=d.confidence)
    return sorted(out, key=lambda t: (t.start_s, t.end_s)), len(kept)


def _atomic_text(path: Path, text: str) -> None:
    """Through the project's one writer: an unpredictable ``O_EXCL`` temporary name, never written through a link."""
    write_text(path, text, what=path.name)


#: Largest ``autotag.json`` read: a day of one camera's movements is some hundred kB.
MAX_SIDECAR_BYTES = 64 << 20


def _is_num(x: object, lo: float = -float('inf'), hi: float = float('inf')) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and lo <= x <= hi and x == x


def _is_int(x: object, lo: int = 0, hi: int = 2 ** 62) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and lo <= x <= hi


def _is_text(x: object, limit: int = 4096) -> bool:
    return isinstance(x, str) and len(x) <= limit


def sidecar_problem(data: object) -> str | None:
    """What makes ``data`` not an ``autotag.json`` this version wrote (None: it is one). Every field the index,
    the report and the tag editor use is checked for its type and range, so a forged or damaged file means
    "detect again", never a ``KeyError`` deep in the run."""
    if not isinstance(data, dict) or data.get('format') != FORMAT_VERSION:
        return 'not an autotag.json of this version'
    if not isinstance(data.get('settings'), dict):
        return 'settings missing'
    if not _is_num(data.get('hours'), 0.0, MAX_SPAN_S / 3600.0) or not _is_int(data.get('frames')):
        return 'hours or frames missing or out of range'
    streams, moves = data.get('streams'), data.get('movements')
    if not isinstance(streams, list) or not isinstance(moves, list):
        return 'streams or movements missing'
    for s in streams:
        if not (isinstance(s, dict) and _is_text(s.get('camera')) and _is_text(s.get('topic'))
                and _is_int(s.get('body'), -2 ** 63, 2 ** 63) and _is_text(s.get('layout', ''))
                and _is_int(s.get('frames')) and _is_num(s.get('hours'), 0.0, MAX_SPAN_S / 3600.0)):
            return 'a stream entry is malformed'
    for m in moves:
        if not (isinstance(m, dict) and _is_text(m.get('camera')) and _is_text(m.get('topic'))
                and _is_int(m.get('body'), -2 ** 63, 2 ** 63) and _is_num(m.get('start'), 0.0, 1e10)
                and _is_num(m.get('end'), 0.0, 1e10) and m['start'] <= m['end']
                and m['end'] - m['start'] <= MAX_SPAN_S and _is_num(m.get('duration', 0.0), 0.0, MAX_SPAN_S)
                and _is_text(m.get('suggested', '')) and _is_num(m.get('confidence', 0.0), 0.0, 1.0)
                and _is_text(m.get('label', DETECTED_LABEL)) and isinstance(m.get('scores', {}), dict)):
            return 'a movement entry is malformed'
    return None


def read_sidecar(bag: Path) -> dict | None:
    """``BAG/autotag.json`` if it is one this version wrote (:func:`sidecar_problem`), read through the bounded,
    regular-file-only opener; anything else (a FIFO, a device, a forged or truncated file) is None: detect again."""
    try:
        data = read_json_bounded(bag / SIDECAR, MAX_SIDECAR_BYTES)
    except (OSError, ValueError, RecursionError):
        return None
    return data if sidecar_problem(data) is None else None  # type: ignore[return-value]


def newer_sidecar(bag: Path) -> dict | None:
    """The stored result of ``bag`` if it is readable and newer than the bag's own files (the one freshness
    check of autotag's skip and of the tag editor's stored movements)."""
    data = read_sidecar(bag)
    try:
        fresh = data is not None and (bag / SIDECAR).stat().st_mtime_ns >= bag_mtime_ns(bag)
    except OSError:
        return None
    return data if fresh else None


def sidecar_fresh(bag: Path, signature: dict) -> dict | None:
    """The stored result of ``bag`` if it is newer than the bag's files and made with the same settings."""
    data = newer_sidecar(bag)
    return data if data is not None and data.get('settings') == signature else None


def stored_profile(bag: Path) -> tuple[str, dict] | None:
    """The profile and detector settings autotag used on ``bag`` (None if it has no readable result)."""
    data = read_sidecar(bag)
    settings = data.get('settings', {}) if data else {}
    if not isinstance(settings.get('detector'), dict):
        return None
    return str(settings.get('profile', 'letters')), settings['detector']


def stored_movements(bag: Path, detector: dict, frame_tau_s: float = 1.0, profile: str = 'letters',
                     ) -> list[dict] | None:
    """The movements autotag stored for ``bag`` if they are newer than the bag's files and were detected with
    ``detector`` (DetectorConfig fields) on top of ``profile``: what the tag editor shows at once instead of
    detecting again."""
    from motion_detector.detection import profile_config

    data = newer_sidecar(bag)
    if data is None:
        return None
    settings = data.get('settings', {})
    wanted = asdict(profile_config(profile, detector))
    if settings.get('detector') != wanted or settings.get('frame_tau_s') != frame_tau_s:
        return None
    return list(data.get('movements', []))


# --- one bag -------------------------------------------------------------------------------------------

@dataclass
class BagResult:
    bag: str
    status: str  # done, skipped, failed
    error: str = ''
    movements: list[dict] = field(default_factory=list)
    streams: list[dict] = field(default_factory=list)
    hours: float = 0.0
    frames: int = 0
    seconds: float = 0.0
    note: str = ''
    samples: list = field(default_factory=list)
    #: What reading dropped (frames too far in time), one sentence each: printed as ``warning:`` lines.
    warnings: list = field(default_factory=list)


def _labels_from_tags(movements: list[dict], tags: Sequence[Tag]) -> None:
    for m in movements:
        best = most_overlapping(m['start'], m['end'], ((t.start_s, t.end_s) for t in tags))
        m['label'] = DETECTED_LABEL if best is None else tags[best].label


def process_bag(bag: Path, settings: Settings, recognizers: Sequence[Any] = (), force: bool = False,
                export: str = '', per_frame: bool = False) -> BagResult:
    """Detect, suggest and tag one bag (see the module docstring); never raises for a bad bag."""
    began = time.perf_counter()
    signature = settings.signature()
    tags_path = bag / TAG_FILES[0]
    stored = None if force or export else sidecar_fresh(bag, signature)
    if stored is not None:
        res = BagResult(str(bag), 'skipped', movements=stored['movements'], streams=stored['streams'],
                        hours=stored['hours'], frames=stored['frames'], note='up to date')
        try:
            _labels_from_tags(res.movements, read_tags(tags_path) if tags_path.exists() else [])
        except TagError:
            pass
        res.seconds = time.perf_counter() - began
        return res
    try:
        from motion_detector.actions import body_joints
        from motion_detector.skeleton_input import detector_joints

        wanted = body_joints if settings.config().signal == 'body' else detector_joints
        with warnings.catch_warnings():  # reported once, as the result's warning: lines
            warnings.simplefilter('ignore', SpanWarning)
            streams = read_body_streams(bag, joints=None if export in ('all', 'hands') else wanted)
        if not streams:
            raise BagError(f'{bag}: no skeleton frames')
        movements: list[Movement] = []
        infos, samples = [], []
        existing = read_tags(tags_path) if tags_path.exists() else []
        per_stream = []
        for s in streams:
            camera = camera_of(bag, s.topic)
            moves, hand_person, t = detect_body(s, settings, recognizers, per_frame, camera)
            movements += moves
            per_stream.append((s, moves, hand_person, t))
            span = (int(s.t_ns.max()) - int(s.t_ns.min())) * 1e-9 if s.n_frames else 0.0
            infos.append({'camera': camera, 'topic': s.topic, 'body': s.body_id, 'layout': s.layout.name,
                          'frames': s.n_frames, 'hours': span / 3600.0})
        if export:
            samples = _export_samples(bag, per_stream, existing, export, settings.frame_tau_s)
        detected = [Tag(DETECTED_LABEL, m.start, m.end, f'{SOURCE}:{m.topic}:{m.body}', m.suggested, m.confidence)
                    for m in movements]
        with tag_file_lock(tags_path):
            existing = read_tags(tags_path) if tags_path.exists() else []
            merged, kept = merge_tags(existing, detected)
            write_tag_files(tag_paths(tags_path), merged)
        rows = [{**asdict(m), 'duration': m.duration} for m in movements]
        _labels_from_tags(rows, merged)
        hours = max((i['hours'] for i in infos), default=0.0)
        frames = sum(i['frames'] for i in infos)
        _atomic_text(bag / SIDECAR, json.dumps({
            'format': FORMAT_VERSION, 'settings': signature, 'streams': infos, 'movements': rows, 'hours': hours,
            'frames': frames}, indent=1) + '\n')
        note = f'{kept} tags of a person kept, suggestions added' if kept else ''
        return BagResult(str(bag), 'done', movements=rows, streams=infos, hours=hours, frames=frames,
                         seconds=time.perf_counter() - began, note=note, samples=samples,
                         warnings=[w for st in streams for w in st.warnings])
    except (BagError, TagError, OSError, ValueError) as exc:
        return BagResult(str(bag), 'failed', error=str(exc), seconds=time.perf_counter() - began)


def _export_samples(bag: Path, per_stream: Sequence[tuple], tags: Sequence[Tag], export: str,
                    frame_tau_s: float) -> list:
    """Each labelled tag's trajectory from the body whose detected movements overlap it most (else the first):
    ``export`` ``hand`` (the right hand in the person frame), ``hands`` (then the left one beside it) or ``all``
    (every joint in common axes)."""
    samples = []
    group = recording_group(bag) if tags else ''
    for tag in tags:
        def tag_overlap(item: tuple, tag: Tag = tag) -> float:
            return sum(overlap(m.start, m.end, tag.start_s, tag.end_s) for m in item[1])

        s, _moves, hand_person, t = max(per_stream, key=tag_overlap)
        if export == 'all':
            points, columns = s.common().reshape(s.n_frames, -1), [f'{j}_{a}' for j in s.joints for a in 'xyz']
        elif export == 'hands':
            points = np.hstack([hand_person, left_hand_person(s, t, frame_tau_s)])
            columns = [f'{side}_{a}' for side in ('right', 'left') for a in 'xyz']
        else:
            points, columns = hand_person, ['x', 'y', 'z']
        got, _skipped = tag_samples([tag], t, points, f'{bag}:{s.topic}:{s.body_id}', group=group)
        for g in got:
            g.meta['columns'] = columns
        samples += got
    return samples


def left_hand_person(stream: BodyStream, t: np.ndarray, frame_tau_s: float) -> np.ndarray:
    """(N, 3) left hand in the person frame the detector puts the right hand in (NaN where untracked): two-handed
    actions (a clap, a two-hand wave) differ from one-handed ones there. The frame follows the torso at every frame,
    as the actions profile's does (the letters profile holds its frame still during a letter: there the two hands'
    frames differ by the torso's drift over the letter). A stream without a left hand is a
    :class:`BagError` (the bag fails with that line), not a silently empty export."""
    from motion_detector.actions import ACTION_ROLES, person_points
    from motion_detector.skeleton_input import NOT_TRACKED, hand_and_torso

    out = np.full((t.size, 3), np.nan)
    name = next((n for n in ACTION_ROLES[1] if n in stream.joints), None)
    if name is None:
        raise BagError(f'{stream.topic}: body {stream.body_id} has no left hand to export (--both-hands)')
    common = stream.common()
    k = stream.joints.index(name)
    for part in node_parts(stream.t_ns):
        idx = _as_slice(part)
        _, torso, torso_ok = hand_and_torso(stream.layout, common[idx], stream.confidence[idx], stream.joints)
        hand = np.array(common[idx][:, k], dtype=float)
        hand[(stream.confidence[idx][:, k] == NOT_TRACKED) | ~np.all(np.isfinite(hand), axis=1)] = np.nan
        out[idx] = person_points(t[idx], hand[:, None], torso, torso_ok, frame_tau_s)[:, 0]
    return out


# --- the run -------------------------------------------------------------------------------------------

_WORKER: dict = {}
#: How many times a bag whose worker process died (killed by the kernel for memory, a crash) is tried.
WORKER_ATTEMPTS = 2


def _work(bag: str, force: bool, export: str) -> BagResult:
    return process_bag(Path(bag), _WORKER['settings'], _WORKER['recognizers'], force, export)


def _die_with_parent(parent: int) -> None:
    """Ask Linux to send this worker SIGTERM when its parent dies (``prctl(PR_SET_PDEATHSIG)``): a killed
    ``autotag`` must not leave workers running. Its SIGTERM handler unwinds, so temporary files are removed."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _exit_143(_signum: int, _frame: object) -> None:
    raise SystemExit(143)  # unwinds: open_atomic's clean-up removes a temporary file being written


def _worker_main(conn: Any, parent: int, settings: Settings, force: bool, export: str) -> None:
    """One worker: bags in by the pipe, results out, until the pipe closes (the parent gone) or says stop."""
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops the workers
    signal.signal(signal.SIGTERM, _exit_143)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    try:
        _WORKER['settings'] = settings
        _WORKER['recognizers'] = load_recognizers(settings.models)
        while True:
            try:
                bag = conn.recv()
            except (EOFError, OSError):
                return
            if bag is None:
                return
            conn.send(_work(bag, force, export))
    except (BrokenPipeError, EOFError, SystemExit):
        return


class _Pool:
    """Worker processes that each hold one bag at a time, so that a worker which dies (the kernel's OOM killer, a
    crash in a library) costs that bag alone: it is tried again once in a fresh worker, then reported as failed.
    Workers die with their parent (:func:`_die_with_parent`, and their pipe's end)."""

    def __init__(self, jobs: int, settings: Settings, force: bool, export: str) -> None:
        self.ctx = multiprocessing.get_context('fork')
        self.jobs, self.args = jobs, (os.getpid(), settings, force, export)
        self.idle: list[tuple[Any, Any]] = []
        self.busy: dict[Any, tuple[Any, str]] = {}  # conn -> (process, bag)

    def _start(self) -> tuple[Any, Any]:
        mine, theirs = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker_main, args=(theirs, *self.args), daemon=True)
        proc.start()
        theirs.close()
        return proc, mine

    def run(self, bags: Sequence[str], take: Callable[[BagResult], None]) -> None:
        queue = [(b, 1) for b in bags]
        tries: dict[str, int] = {}
        try:
            while queue or self.busy:
                while queue and len(self.busy) < self.jobs:
                    bag, attempt = queue.pop(0)
                    proc, conn = self.idle.pop() if self.idle else self._start()
                    try:
                        conn.send(bag)
                    except OSError:  # died while idle: a fresh one
                        proc, conn = self._start()
                        conn.send(bag)
                    tries[bag] = attempt
                    self.busy[conn] = (proc, bag)
                ready = set(wait([*self.busy, *(p.sentinel for p, _b in self.busy.values())]))
                for conn, (proc, bag) in list(self.busy.items()):
                    if conn not in ready and proc.sentinel not in ready:
                        continue
                    res = None
                    with contextlib.suppress(EOFError, OSError):
                        if conn.poll():
                            res = conn.recv()
                    if res is None:
                        proc.join(0.1)
                        if proc.is_alive():
                            continue
                    del self.busy[conn]
                    if res is not None:
                        self.idle.append((proc, conn))
                        take(res)
                        continue
                    conn.close()
                    why = _death(proc.exitcode)
                    if tries[bag] < WORKER_ATTEMPTS:
                        queue.insert(0, (bag, tries[bag] + 1))
                    else:
                        take(BagResult(bag, 'failed', error=f'{bag}: the worker reading it died ({why}), '
                                                            f'{WORKER_ATTEMPTS} times; bag skipped'))
        finally:
            self.close()

    def close(self) -> None:
        workers = [*self.idle, *((p, c) for c, (p, _b) in self.busy.items())]
        for _proc, conn in workers:
            with contextlib.suppress(OSError):
                conn.send(None)
            conn.close()
        for proc, _conn in workers:
            proc.join(2.0)
            if proc.is_alive():
                proc.terminate()
                proc.join(2.0)
        self.idle.clear()
        self.busy.clear()


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        with contextlib.suppress(ValueError):
            name = signal.Signals(-exitcode).name
            return f'{name}{", probably out of memory" if name == "SIGKILL" else ""}'
        return f'signal {-exitcode}'
    return f'exit status {exitcode}'


def load_recognizers(models: Sequence[str]) -> list[Any]:
    """The suggesting recognizers; each must take a movement's right-hand trajectory (a clear error otherwise)."""
    return [require_segment_model(load_recognizer(m), m) for m in models]


class Progress:
    """One line on the terminal: bags done, hours of recording processed, the rate against real time."""

    def __init__(self, total: int, stream: Any, jobs: int) -> None:
        self.total, self.stream, self.jobs = total, stream, jobs
        self.done = self.failed = self.skipped = 0
        self.hours = 0.0
        self.began = time.perf_counter()
        self.tty = bool(getattr(stream, 'isatty', lambda: False)())
        self._last = -1.0

    def update(self, res: BagResult) -> None:
        self.done += 1
        self.failed += res.status == 'failed'
        self.skipped += res.status == 'skipped'
        if res.status == 'done':
            self.hours += res.hours
        if res.status == 'failed':
            self._print_line(f'failed: {res.error}')
        for warning in res.warnings:
            self._print_line(f'warning: {warning}')
        self.show()

    def _print_line(self, text: str) -> None:
        if self.stream is None:
            return
        self.stream.write(('\r\x1b[K' if self.tty else '') + text + '\n')
        self.stream.flush()

    def line(self) -> str:
        wall = max(time.perf_counter() - self.began, 1e-9)
        rate = self.hours * 3600.0 / wall
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        return (f'[{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} bags, {self.hours:.2f} h of '
                f'recording, {rate:,.0f}x real time ({rate / self.jobs:,.0f}x per process), '
                f'{self.skipped} up to date, {self.failed} failed')

    def show(self, final: bool = False) -> None:
        if self.stream is None:
            return
        now = time.perf_counter()
        if self.tty:
            self.stream.write('\r\x1b[K' + self.line() + ('\n' if final else ''))
            self.stream.flush()
        elif final or now - self._last >= 5.0:
            self._last = now
            self.stream.write(self.line() + '\n')
            self.stream.flush()


def run(paths: Sequence[str], settings: Settings, out: Path, jobs: int = 0, force: bool = False,
        export_dir: str = '', all_joints: bool = False, stream: Any = None, both_hands: bool = False,
        on_result: Callable[[BagResult], None] | None = None) -> dict:
    """Autotag every bag under ``paths``; write the index and the report into ``out``; return the summary."""
    began = time.perf_counter()
    bags, problems = find_bags(paths)
    recognizers = load_recognizers(settings.models)  # a bad model file fails here, once, before any work
    jobs = jobs or os.cpu_count() or 1
    jobs = max(1, min(jobs, len(bags) or 1))
    export = ('all' if all_joints else 'hands' if both_hands else 'hand') if export_dir else ''
    progress = Progress(len(bags), stream, jobs)
    results: list[BagResult] = []
    for p, why in problems:
        results.append(BagResult(str(p), 'failed', error=f'{p}: {why}'))
        progress._print_line(f'failed: {p}: {why}')
    progress.show()

    def take(res: BagResult) -> None:
        results.append(res)
        progress.update(res)
        if on_result is not None:
            on_result(res)

    if jobs == 1:
        _WORKER.update(settings=settings, recognizers=recognizers)
        for bag in bags:
            take(_work(str(bag), force, export))
    else:
        _Pool(jobs, settings, force, export).run([str(b) for b in bags], take)
    progress.show(final=True)
    wall = time.perf_counter() - began
    summary = write_index(results, out, paths, wall, jobs, settings)
    if export_dir:
        summary['export'] = _write_export(results, Path(export_dir), all_joints)
    return summary


def _write_export(results: Sequence[BagResult], out: Path, all_joints: bool) -> dict:
    samples = [s for r in results for s in r.samples]
    if not samples:
        return {'dir': str(out), 'n_files': 0, 'error': 'no labelled tag to export'}
    try:
        files = write_export(samples, out, f'movrec autotag export of {len({r.bag for r in results})} bags',
                             columns=None)
    except ExportError as exc:
        return {'dir': str(out), 'n_files': 0, 'error': str(exc)}
    return {'dir': str(out), 'n_files': len(files), 'labels': sorted({s.label for s in samples})}


# --- index and report ----------------------------------------------------------------------------------

def _rel(bag: str, roots: Sequence[str]) -> str:
    for r in roots:
        with contextlib.suppress(ValueError):
            rel = Path(bag).resolve().relative_to(Path(r).resolve())
            return str(Path(Path(r).name) / rel) if str(rel) != '.' else Path(r).name
    return bag


def write_index(results: Sequence[BagResult], out: Path, roots: Sequence[str], wall_s: float, jobs: int,
                settings: Settings | None = None) -> dict:
    """``autotag_index.csv``/``.json``, ``autotag_report.md``/``.png`` in ``out``; the summary as a dict."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    for r in sorted(results, key=lambda r: r.bag):
        bag = _rel(r.bag, roots)
        if r.status == 'failed':
            rows.append({'bag': bag, 'error': r.error})
            continue
        for m in sorted(r.movements, key=lambda m: (m['camera'], m['body'], m['start'])):
            rows.append({'bag': bag, 'camera': m['camera'], 'topic': m['topic'], 'body': m['body'],
                         'start': round(m['start'], 6), 'end': round(m['end'], 6),
                         'duration': round(m['duration'], 3), 'suggested': m.get('suggested', ''),
                         'confidence': round(float(m.get('confidence', 0.0)), 4), 'label': m.get('label', ''),
                         'scores': m.get('scores', {}), 'error': ''})
    per_camera: dict[str, dict] = {}
    for r in results:
        if r.status == 'failed':
            continue
        seen = set()
        for s in r.streams:
            c = per_camera.setdefault(s['camera'], {'hours': 0.0, 'movements': 0, 'bags': 0})
            if s['camera'] not in seen:  # bodies of one camera share its hours
                c['hours'] += max(x['hours'] for x in r.streams if x['camera'] == s['camera'])
                c['bags'] += 1
                seen.add(s['camera'])
        for m in r.movements:
            per_camera.setdefault(m['camera'], {'hours': 0.0, 'movements': 0, 'bags': 0})['movements'] += 1
    for c in per_camera.values():
        c['per_hour'] = c['movements'] / c['hours'] if c['hours'] > 0 else 0.0
    done = [r for r in results if r.status != 'failed']
    hours = sum(r.hours for r in done if r.status == 'done')
    summary = {
        'bags': len(results),
        'done': sum(r.status == 'done' for r in results), 'skipped': sum(r.status == 'skipped' for r in results),
        'failed': [{'bag': _rel(r.bag, roots), 'error': r.error} for r in results if r.status == 'failed'],
        'movements': sum(len(r.movements) for r in done), 'hours': sum(r.hours for r in done),
        'hours_processed': hours, 'wall_s': round(wall_s, 3), 'jobs': jobs,
        'real_time_factor': hours * 3600.0 / wall_s if wall_s > 0 else 0.0,
        'per_camera': per_camera,
    }
    if settings is not None:
        from motion_detector.detection import profile_settings

        base = profile_settings(settings.profile)
        summary['profile'] = settings.profile
        summary['detector'] = asdict(settings.config())
        summary['detector_changes'] = {k: v for k, v in summary['detector'].items() if base[k] != v}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(INDEX_COLUMNS)
    for row in rows:
        # Folder names, topics and labels come from the recordings tree: a cell a spreadsheet would run as a
        # formula (``=HYPERLINK(...)``) is written as text.
        w.writerow([csv_safe_cell(v) if isinstance(v, str) else v for v in (row.get(k, '') for k in INDEX_COLUMNS)])
    _atomic_text(out / 'autotag_index.csv', buf.getvalue())
    _atomic_text(out / 'autotag_index.json', json.dumps({'summary': summary, 'movements': rows}, indent=1) + '\n')
    _write_report(summary, out)
    return summary


def _md_text(text: object) -> str:
    """A name from the recordings tree as one inert piece of a Markdown line or table cell: control characters
    (a newline would start a new line of the report) shown as ``\\xNN``; ``|``, ``<``, brackets and backquotes
    escaped; a leading formula character guarded as in the CSV (the table is often pasted into a spreadsheet)."""
    shown = ''.join(c if c.isprintable() else f'\\x{ord(c):02x}' for c in str(text))
    return csv_safe_cell(re.sub(r'([\\`|<>\[\]])', r'\\\1', shown))


def _write_report(summary: dict, out: Path) -> None:
    lines = ['# Autotag report', '',
             f'{summary["done"] + summary["skipped"]} bags ({summary["skipped"]} up to date), '
             f'{len(summary["failed"])} failed; {summary["hours"]:.2f} h of recording, {summary["movements"]} '
             f'movements; {summary["hours_processed"]:.2f} h processed in {summary["wall_s"]:.1f} s with '
             f'{summary["jobs"]} processes ({summary["real_time_factor"]:,.0f}x real time).', '',
             '| camera | bags | hours | movements | per hour |', '|---|---|---|---|---|']
    if 'profile' in summary:
        changes = summary['detector_changes']
        lines[3:3] = [f'Detection profile **{summary["profile"]}**' + (
            ', with ' + ', '.join(f'{k} = {v}' for k, v in sorted(changes.items())) if changes
            else ', its own settings') + ' (all of them: autotag_index.json, summary.detector).', '']
    for cam, c in sorted(summary['per_camera'].items()):
        lines.append(f'| {_md_text(cam)} | {c["bags"]} | {c["hours"]:.2f} | {c["movements"]} | {c["per_hour"]:.1f} |')
    if summary['failed']:
        lines += ['', '## Failed', ''] + [f'- {_md_text(f["bag"])}: {_md_text(f["error"])}' for f in summary['failed']]
    lines += ['', '![movements per hour per camera](autotag_report.png)', '']
    _atomic_text(out / 'autotag_report.md', '\n'.join(lines))
    _write_plot(summary, out)


def _write_plot(summary: dict, out: Path) -> None:
    """``autotag_report.png``: movements per hour per camera (nothing when matplotlib is missing)."""
    try:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return
    cams = sorted(summary['per_camera'])
    fig, ax = plt.subplots(figsize=(max(4.0, 0.6 * len(cams) + 2), 3.2))
    ax.bar(range(len(cams)), [summary['per_camera'][c]['per_hour'] for c in cams], color='#3b7dd8')
    ax.set_xticks(range(len(cams)), cams, rotation=30, ha='right')
    ax.set_ylabel('movements per hour')
    ax.set_title(f'Autotag: {summary["movements"]} movements in {summary["hours"]:.1f} h')
    fig.tight_layout()
    try:
        write_with(out / 'autotag_report.png', lambda fh: fig.savefig(fh, format='png', dpi=110), 'report plot')
    finally:
        plt.close(fig)
