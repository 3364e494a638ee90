"""The tag editor's local web server: the page, its static files and a small JSON API, on 127.0.0.1 only.

Routes (nothing else is served; no route takes a file path, so no request can read another file):

- ``GET /`` the page; ``GET /static/<name>`` one of the files shipped in ``static/``;
- ``GET /api/state`` bag summary, tags, detected movements, detector parameters and status, revision;
- ``GET /api/overview`` the decimated timeline (hand speed and tracking per 0.5 s bin);
- ``GET /api/frames?start=S&end=S`` skeleton frames of a window (bag-relative seconds, at most ~40 s);
- ``POST /api/op`` a tag operation (:meth:`TagModel.apply`; times bag-relative), or ``adopt`` (tags := detections);
- ``POST /api/detect`` new detector parameters: re-detection in the background;
- ``POST /api/save`` tags to ``<tags>.xml`` and ``<tags>.csv`` (atomic, previous files kept as ``<tags>.bak.xml/.csv``);
  if another editor saved the file meanwhile, its changes are merged with ours or the save is refused (409);
- ``POST /api/reload`` the tag file as it is on disk now replaces the tags (undoable);
- ``POST /api/export`` the right-hand trajectory of every labelled tag into the export directory.

Another web site open in the same browser must not be able to drive the editor (docs/tag_editor.md, "Security
model"): every request names this server in exactly one ``Host``; every POST is ``application/json``, comes from
the editor's own origin (``Origin``, ``Sec-Fetch-Site``) and carries the session's random token
(``X-Movrec-Token``, embedded in the page); a request body is read (bounded) before the answer or the connection
is closed, so a body is never parsed as a request; JSON nesting and number sizes are bounded; stalled requests
and idle connections time out and the number of connections is bounded. A bag or tag file that cannot be read
leaves the server in an error state: every page is an HTML error page with the reason (no traceback), every API
call a JSON error.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import html
import json
import os
import re
import secrets
import socket
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from movement_common.bags import BagError
from movement_common.house import HouseModel
from movement_common.inputs import FileTooLarge, NotARegularFile, read_bytes_bounded
from movement_common.outputs import OutputError, copy_file
from movement_common.tags import (
    MAX_TAG_FILE_BYTES,
    Tag,
    TagError,
    check_tags_within,
    read_tags,
    tag_file_lock,
    tag_lock_path,
    tag_paths,
    tags_text,
    write_tag_files,
)

from .model import DETECTED_LABEL, MergeConflict, StaleRevision, TagEditError, TagModel, merge_tags
from .recording import Cancelled, Detection, Recording, load_recording, run_detection

STATIC_DIR = Path(__file__).resolve().parent / 'static'
#: Detector parameters the page can change, with their bounds (same ranges as the node's parameters).
PAGE_PARAMS: dict[str, tuple[type, float, float]] = {
    'threshold': (float, 0.001, 10.0), 'auto_threshold': (bool, 0, 1), 'noise_factor': (float, 1.0, 100.0),
    'min_duration_s': (float, 0.0, 60.0), 'merge_gap_s': (float, 0.0, 10.0), 'max_duration_s': (float, 0.1, 600.0),
}
MAX_WINDOW_S = 40.0
GRAPH_PROFILE = 'letters'
from ..export import EXPORT_MARKER  # noqa: E402,F401  (re-exported: the marker of an export directory)

# Limits of one request. The page's own requests are far below each of them (bodies of a few hundred bytes,
# depth 3, numbers of ~20 characters); they bound what a broken or hostile client can make the server do.
MAX_BODY = 1 << 20
MAX_JSON_DEPTH = 32
MAX_NUMBER_CHARS = 40
#: From the end of the previous answer (or the connection's start) to the end of the next request's headers:
#: the idle keep-alive time-out and the header time-out in one.
HEADER_TIMEOUT_S = 20.0
#: To receive a request body of at most MAX_BODY (over loopback that takes milliseconds).
BODY_TIMEOUT_S = 20.0
#: Connections served at once (a browser opens about 6 per server); more are answered 503 and closed.
MAX_CONNECTIONS = 32
TOKEN_HEADER = 'X-Movrec-Token'
POST_ROUTES = ('/api/op', '/api/detect', '/api/save', '/api/reload', '/api/export')
TOKEN_PLACEHOLDER = '{{MOVREC_TOKEN}}'


class EditorError(Exception):
    """An expected failure of an API call, with the HTTP status to answer."""

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


class EditorSession:
    """Everything one editor serves: the recording, its detection, the tags being edited, saving and export."""

    def __init__(self, bag: str | os.PathLike, tags: str | os.PathLike | None = None,
                 export_dir: str | os.PathLike | None = None, detector: dict | None = None,
                 body: str | int | None = None, house: HouseModel | None = None,
                 profile: str | None = None) -> None:
        """``profile``: the detection profile (:data:`motion_detector.detection.PROFILES`); None = the one
        ``movrec autotag`` used on this bag, else ``letters``."""
        self.bag = Path(bag)
        self.profile = profile
        #: The house file's cameras by the frame of their skeletons: which camera and room each body is seen by;
        #: a frame the file does not name falls back to the camera named as the bag's directory (a scene's layout).
        self.house_frames = {c.frame_id: c for c in house.cameras.values()} if house is not None else {}
        self.house_camera = house.cameras.get(self.bag.resolve().name) if house is not None else None
        self.tags_path = Path(tags) if tags else self.bag / 'tags.xml'
        if self.tags_path.suffix.lower() not in ('.xml', '.csv'):
            raise TagError(f'{self.tags_path}: unknown tag file type (use .xml or .csv)')
        self.export_dir = Path(export_dir) if export_dir else self.tags_path.with_name(
            f'{self.tags_path.stem}_trajectories')
        self.error: str | None = None
        self.lock = threading.RLock()        # tags, detection state
        self.save_lock = threading.Lock()    # one save or export at a time in this process
        self.rec: Recording | None = None
        self.model = TagModel([], 0.0, 0.0)
        self.saved_rev = 0
        self.tags_existed = False
        # The tag files as this editor last read or wrote them: what its edits are made against. A save finds
        # out from the files' content hashes whether another editor saved since, and then merges or refuses.
        self.base: list[Tag] = []
        self.base_sig: tuple[str | None, ...] = (None, None)
        self.overview: dict = {}
        self.params: dict[str, Any] = {}
        self.detection: Detection | None = None
        self.detect_status = {'state': 'idle', 'progress': 0.0, 'seconds': 0.0, 'error': ''}
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None
        self.open_s = 0.0
        began = time.perf_counter()
        try:
            self.rec = load_recording(self.bag, body)
            self.overview = self._overview()
            self._load_tags()
        except (BagError, TagError, OSError) as exc:
            self.error = str(exc)
            return
        from ..autotagger import stored_profile

        if self.profile is None:
            stored = stored_profile(self.bag)
            self.profile = stored[0] if stored else GRAPH_PROFILE
        try:
            self.params = self._profile_params(self.profile)
        except EditorError as exc:
            self.error = str(exc)
            return
        self.params.update(self._checked_params(detector or {}))
        if not self._detection_from_index():
            self.start_detection(self.params)
        self.open_s = time.perf_counter() - began

    # -- loading ----------------------------------------------------------------------------------
    def _overview(self) -> dict:
        """The chosen body's hand speed per bin, and which bodies are seen in which bins (presence rows)."""
        return {**self.rec.overview(), 'body': self.rec.body.key if self.rec.body else '',
                'bodies': [self._body_json(b) for b in self.rec.bodies], 'presence': self.rec.presence}

    def _body_json(self, b) -> dict:
        t0 = self.t0
        cam = self.house_frames.get(b.frame_id, self.house_camera)
        return {'key': b.key, 'topic': b.topic, 'frame_id': b.frame_id, 'body_id': b.body_id,
                'start': round(b.first_ns * 1e-9 - t0, 3), 'end': round(b.last_ns * 1e-9 - t0, 3),
                'n_frames': b.n_frames, 'camera': cam.name if cam else '', 'room': cam.room if cam else ''}

    def choose_body(self, body: object) -> None:
        """Show and detect on another body (``topic#id`` as the page lists them); the tags stay as they are."""
        if not isinstance(body, (str, int)) or isinstance(body, bool):
            raise EditorError('body must be one of the keys the page lists (topic#id)')
        with self.lock:
            if self.rec is not None and self.rec.body is not None and str(body) == self.rec.body.key:
                return
            try:
                rec = load_recording(self.bag, body)
            except BagError as exc:
                raise EditorError(str(exc)) from None
            self._cancel.set()
            self.rec, self.detection = rec, None
            self.overview = self._overview()

    @property
    def t0(self) -> float:
        return self.rec.start_ns * 1e-9 if self.rec else 0.0

    def _load_tags(self) -> None:
        sig, tags = self._read_disk()
        self.tags_existed = tags is not None
        self.base, self.base_sig = list(tags or []), sig
        self.model = TagModel(self.base, *self._bag_span())

    def _bag_span(self) -> tuple[float, float]:
        return self.rec.start_ns * 1e-9, self.rec.end_ns * 1e-9

    def _signature(self) -> tuple[str | None, ...]:
        """Content hashes of the tag file and its twin (None: absent): changed when anyone saved them."""
        out = []
        for path in tag_paths(self.tags_path):
            try:  # the tag files' own opener: a FIFO or /dev/zero planted there is refused, never read
                out.append(hashlib.sha256(read_bytes_bounded(path, MAX_TAG_FILE_BYTES)).hexdigest())
            except FileNotFoundError:
                out.append(None)
            except NotARegularFile:
                raise TagError(f'{path}: not a regular file') from None
            except FileTooLarge as exc:
                raise TagError(f'{path}: {exc.size} bytes, more than a tag file holds ({MAX_TAG_FILE_BYTES})') \
                    from None
            except OSError as exc:
                raise TagError(f'{path}: cannot read: {exc}') from None
        return tuple(out)

    def _read_disk(self) -> tuple[tuple[str | None, ...], list[Tag] | None]:
        """The tag files' signature and the tags of the edited file (None: no file), read consistently."""
        for _ in range(5):
            sig = self._signature()
            tags = read_tags(self.tags_path) if self.tags_path.exists() else None
            if tags is not None:
                check_tags_within(tags, *self._bag_span(), str(self.tags_path))
            if self._signature() == sig:  # nobody replaced the file while it was read
                return sig, tags
        raise TagError(f'{self.tags_path}: keeps changing while being read')

    # -- detection ----------------------------------------------------------------------------------
    def _detection_from_index(self) -> bool:
        """Autotag's stored movements of this body, if made with these parameters: no detection to wait for."""
        from ..autotagger import stored_movements

        moves = stored_movements(self.bag, self.params, profile=self.profile)
        if moves is None:
            return False
        mine = sorted((m for m in moves if int(m.get('body', -1)) == self.rec.body_id), key=lambda m: m['start'])
        self.detection = Detection([(float(m['start']), float(m['end'])) for m in mine], [], None, dict(self.params),
                                   0.0, [(m.get('suggested', ''), float(m.get('confidence', 0.0))) for m in mine],
                                   'index')
        self.detect_status = {'state': 'done', 'progress': 1.0, 'seconds': 0.0, 'error': '', 'source': 'index'}
        if not self.tags_existed and not self.model.tags:
            self.model.replace_all(self._detected_tags())
            self.saved_rev = -1
        return True

    @staticmethod
    def _profile_params(profile: object) -> dict:
        """The page's parameters as the profile sets them."""
        from motion_detector.detection import PROFILES, profile_settings

        if not isinstance(profile, str) or profile not in PROFILES:
            raise EditorError(f'unknown detection profile {profile!r} (known: {", ".join(PROFILES)})')
        base = profile_settings(profile)
        return {k: base[k] for k in PAGE_PARAMS}

    @staticmethod
    def _checked_params(params: object) -> dict:
        if not isinstance(params, dict):
            raise EditorError('detector parameters must be a JSON object')
        out = {}
        for key, value in params.items():
            if key not in PAGE_PARAMS:
                raise EditorError(f'unknown detector parameter {key!r}; the page sets {", ".join(PAGE_PARAMS)}')
            kind, lo, hi = PAGE_PARAMS[key]
            if kind is bool:
                if not isinstance(value, bool):
                    raise EditorError(f'{key} must be true or false')
                out[key] = value
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= float(value) <= hi:
                raise EditorError(f'{key} must be a number in [{lo:g}, {hi:g}]')
            out[key] = float(value)
        return out

    def start_detection(self, params: dict) -> None:
        """Run the detector in the background with ``params``; a newer run cancels an older one."""
        from motion_detector.detection import profile_config

        if isinstance(params, dict) and 'body' in params:
            params = dict(params)
            self.choose_body(params.pop('body'))
        profile = self.profile
        if isinstance(params, dict) and 'profile' in params:  # another profile: its settings, then the page's
            params = dict(params)
            profile = params.pop('profile')
            base = self._profile_params(profile)
        with self.lock:
            merged = {**(base if profile != self.profile else self.params), **self._checked_params(params)}
            try:
                profile_config(profile, merged)
            except ValueError as exc:
                raise EditorError(str(exc)) from None
            self.profile = profile
            self._cancel.set()
            self._cancel = cancel = threading.Event()
            self.params = merged
            self.detect_status = {'state': 'running', 'progress': 0.0, 'seconds': 0.0, 'error': ''}
            thread = threading.Thread(target=self._detect, args=(dict(merged), cancel), daemon=True,
                                      name='tag-editor-detection')
            self._thread = thread
        thread.start()

    def _detect(self, params: dict, cancel: threading.Event) -> None:
        def progress(p: float) -> None:
            with self.lock:
                if not cancel.is_set():
                    self.detect_status['progress'] = round(p, 3)

        try:
            result = run_detection(self.rec, params, progress=progress, cancelled=cancel, profile=self.profile)
        except Cancelled:
            return
        except Exception as exc:  # a detector bug must not kill the editor: show it
            with self.lock:
                if not cancel.is_set():
                    self.detect_status = {'state': 'error', 'progress': 0.0, 'seconds': 0.0,
                                          'error': f'{type(exc).__name__}: {exc}'}
            return
        with self.lock:
            if cancel.is_set():
                return
            self.detection = result
            self.detect_status = {'state': 'done', 'progress': 1.0, 'seconds': round(result.seconds, 2), 'error': ''}
            if not self.tags_existed and self.model.rev == 0 and not self.model.tags:
                # A new tag file starts from what the detector found, as Autotag did (undoable).
                self.model.replace_all(self._detected_tags())
                self.saved_rev = -1

    def wait_detection(self, timeout: float = 60.0) -> None:
        """Block until the current detection has finished (tests, command-line export)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if self.detect_status['state'] in ('done', 'error'):
                    return
            time.sleep(0.02)
        raise TimeoutError('detection did not finish')

    def _detected_tags(self) -> list[Tag]:
        segs = self.detection.segments if self.detection else []
        sugg = self.detection.suggestions if self.detection else []
        return [Tag(DETECTED_LABEL, a, b, 'motion_detector', *(sugg[k] if k < len(sugg) else ('', 0.0)))
                for k, (a, b) in enumerate(segs)]

    # -- state ----------------------------------------------------------------------------------------
    def state(self) -> dict:
        with self.lock:
            rec, t0 = self.rec, self.t0
            det = self.detection
            return {
                'bag': str(self.bag), 'tag_file': str(self.tags_path), 'export_dir': str(self.export_dir),
                'layout': rec.layout.name, 'joints': list(rec.layout.joints), 'bones': rec.bones(),
                'n_frames': rec.n_frames, 'duration': round((rec.end_ns - rec.start_ns) * 1e-9, 6), 't0': t0,
                'rev': self.model.rev, 'dirty': self.model.rev != self.saved_rev,
                'can_undo': self.model.can_undo, 'can_redo': self.model.can_redo,
                'tags': [{'label': t.label, 'start': round(t.start_s - t0, 6), 'end': round(t.end_s - t0, 6),
                          'source': t.source, 'suggested': t.suggested, 'confidence': round(t.confidence, 4)}
                         for t in self.model.tags],
                'detected': [[round(a - t0, 4), round(b - t0, 4)] for a, b in (det.segments if det else [])],
                'params': dict(self.params), 'profile': self.profile, 'detection': dict(self.detect_status),
                'body': rec.body.key if rec.body else '', 'bodies': [self._body_json(b) for b in rec.bodies],
            }

    def frames(self, start: float, end: float) -> dict:
        if not (np.isfinite(start) and np.isfinite(end)) or end < start:
            raise EditorError('start and end must be finite, start <= end')
        return self.rec.window(start, min(end, start + MAX_WINDOW_S))

    # -- operations -----------------------------------------------------------------------------------
    def op(self, body: dict) -> dict:
        if not isinstance(body, dict):
            raise EditorError('an operation is a JSON object')
        with self.lock:
            if body.get('op') == 'adopt':
                if 'rev' in body and body['rev'] != self.model.rev:
                    raise EditorError('the tags changed meanwhile; reload', 409)
                if self.detect_status['state'] != 'done':
                    raise EditorError('detection is still running', 409)
                self.model.replace_all(self._detected_tags())
            else:
                op = dict(body)
                for key in ('start', 'end', 'at'):  # the page speaks bag-relative seconds
                    if isinstance(op.get(key), (int, float)) and not isinstance(op.get(key), bool):
                        op[key] = self.t0 + float(op[key])
                try:
                    self.model.apply(op)
                except StaleRevision as exc:
                    raise EditorError(str(exc), 409) from None
                except TagEditError as exc:
                    raise EditorError(str(exc)) from None
            return self.state()

    @contextlib.contextmanager
    def _file_lock(self) -> Any:
        """In-process and inter-process exclusion around writing the tag files (two editors on one file)."""
        with self.save_lock, contextlib.ExitStack() as stack:
            try:
                stack.enter_context(tag_file_lock(self.tags_path))  # the one lock Autotag takes too
            except (OSError, OutputError) as exc:
                raise EditorError(f'cannot lock {tag_lock_path(self.tags_path)}: {exc}', 500) from None
            yield

    def save(self, body: object = None) -> dict:
        """Write the tags, unless another editor saved meanwhile: then merge its changes or refuse (409).

        Under the tag file's lock (shared by every editor process on that file) the files' content is compared
        with what this editor last read or wrote. Unchanged: our tags are written. Changed: our edits since then
        are merged into the file's tags when they touch different tags (the merged set is written and becomes
        the editor's state, undoable); otherwise nothing is written and the answer is a 409 conflict: the edits
        stay in the editor, and the page offers to reload the file.
        """
        body = {} if body is None else body
        if not isinstance(body, dict):
            raise EditorError('a save is a JSON object')
        with self.lock:  # held through the write: no operation slips in between merging and saving
            if 'rev' in body and body['rev'] != self.model.rev:
                raise EditorError('the tags changed meanwhile; reload', 409)
            ours = list(self.model.tags)
            with self._file_lock():
                try:
                    sig, theirs = self._read_disk()
                except TagError as exc:
                    raise EditorError(f'not saved: {exc}; fix or move the file, or start the editor again', 409) \
                        from None
                merged = sig != self.base_sig
                tags = ours
                if merged:
                    tags = self._merge(sig, theirs, ours)
                try:
                    written, backups = self._write(tags)
                    self.base, self.base_sig = list(tags), self._signature()
                except (OSError, TagError, OutputError) as exc:
                    raise EditorError(f'not saved: {exc}', 500) from None
            if merged and tags != ours:
                self.model.replace_all(tags)
            self.saved_rev, self.tags_existed = self.model.rev, True
            return {'saved': written, 'backups': backups, 'n_tags': len(tags), 'rev': self.model.rev,
                    'merged': merged}

    def _merge(self, sig: tuple[str | None, ...], theirs: list[Tag] | None, ours: list[Tag]) -> list[Tag]:
        own = 0 if self.tags_path.suffix.lower() == '.xml' else 1  # index of the edited file in tag_paths()
        if sig[own] == self.base_sig[own]:
            twin = tag_paths(self.tags_path)[1 - own]
            raise EditorError(f'not saved: {twin} was changed outside this editor since it was opened (its twin '
                              f'{self.tags_path} was not); your edits are kept here. Look at both files, then '
                              'reload or save again after removing the changed one', 409)
        try:
            return merge_tags(self.base, ours, theirs or [], self.t0)
        except MergeConflict as exc:
            raise EditorError(f'not saved: another editor saved {self.tags_path} since you opened it, and its '
                              f'changes touch yours ({exc}). Your edits are kept here; reload the file to see the '
                              'other version (Undo then brings yours back)', 409) from None

    def _write(self, tags: list[Tag]) -> tuple[list[str], list[str]]:
        """Both tag files as one change (both or neither), after copying the previous ones to ``<tags>.bak.*``
        (under the lock)."""
        paths = tag_paths(self.tags_path)
        for p in paths:
            tags_text(p, tags)  # the files' own checks (labels, times) before any backup is made
        backups = []
        for path in paths:
            if os.path.lexists(path):
                bak = path.with_name(f'{path.stem}.bak{path.suffix}')  # still readable as a tag file
                copy_file(path, bak, 'tag file backup')  # O_EXCL temporary, unpredictable name, renamed
                backups.append(str(bak))
        # Both files or neither: a full disk while writing the second must not leave the twins different (the
        # next save would take that for another editor's work and refuse with a 409).
        write_tag_files(paths, tags)
        return [str(p) for p in paths], backups

    def reload(self) -> dict:
        """The tag file as it is on disk now becomes the tags (one undoable step) and the base of the next save."""
        with self.lock, self._file_lock():
            try:
                sig, tags = self._read_disk()
            except TagError as exc:
                raise EditorError(f'cannot reload: {exc}', 409) from None
            if tags is None:
                raise EditorError(f'{self.tags_path} does not exist (nothing saved yet)', 409)
            self.model.replace_all(tags)
            self.base, self.base_sig = list(tags), sig
            self.saved_rev, self.tags_existed = self.model.rev, True
            return self.state()

    def export(self) -> dict:
        """Right-hand trajectories (person frame, as the node hands them on) of labelled tags, one CSV each."""
        from ..export import ExportError, ExportRefused, tag_samples, write_export

        with self.lock:
            if self.detect_status['state'] != 'done' or self.detection is None:
                raise EditorError('detection is still running; export when it is done', 409)
            tags = list(self.model.tags)
            hand, t = self.detection.hand_person, self.rec.t_s
        if hand is None:  # opened from autotag's index: the trajectories are computed now (seconds for an hour)
            hand = run_detection(self.rec, self.params, profile=self.profile).hand_person
        samples, skipped = tag_samples(tags, t, hand, str(self.bag), self.t0)
        try:
            with self._file_lock():
                files = write_export(samples, self.export_dir, f'bag {self.bag}\ntags {self.tags_path}')
        except ExportError as exc:
            raise EditorError(str(exc), 409 if isinstance(exc, ExportRefused) else 400) from None
        labels = sorted({s.label for s in samples})
        return {'dir': str(self.export_dir), 'n_files': len(files), 'labels': labels, 'skipped': skipped}

    def close(self) -> None:
        self._cancel.set()


# --- HTTP --------------------------------------------------------------------------------------------------

ERROR_PAGE = """<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>movrec tag editor: error</title><link rel="icon" href="data:,"><link rel="stylesheet" href="/static/style.css">
</head><body class="error-page"><h1>The tag editor cannot open this recording</h1><p id="error">{message}</p>
<p>Fix the file and start <code>movrec tag-editor</code> again.</p></body></html>
"""


def _static_files() -> dict[str, tuple[bytes, str]]:
    kinds = {'.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
             '.css': 'text/css; charset=utf-8', '.png': 'image/png', '.svg': 'image/svg+xml'}
    out = {}
    for p in sorted(STATIC_DIR.iterdir()) if STATIC_DIR.is_dir() else []:
        if p.is_file() and p.suffix in kinds:
            out[p.name] = (p.read_bytes(), kinds[p.suffix])
    return out


class _NumberTooBig(ValueError):
    pass


def _int(text: str) -> int:
    if len(text) > MAX_NUMBER_CHARS:
        raise _NumberTooBig(f'a number of {len(text)} digits (at most {MAX_NUMBER_CHARS})')
    return int(text)


def _float(text: str) -> float:
    value = float(text) if len(text) <= MAX_NUMBER_CHARS else None
    if value is None or value in (float('inf'), float('-inf')):
        raise _NumberTooBig(f'the number {text[:20]}{"..." if len(text) > 20 else ""} is too long or too large')
    return value


def _constant(text: str) -> float:
    raise _NumberTooBig(f'{text} is not a JSON number')


def _json_depth(text: str) -> int:
    """The deepest nesting of arrays and objects (brackets inside strings do not count); linear time."""
    from movement_common.inputs import json_depth

    return json_depth(text)


def parse_json_body(raw: bytes) -> Any:
    """A request body as JSON (empty: ``{}``), or :class:`EditorError` 400 saying what is wrong with it.

    Bounded: nesting deeper than :data:`MAX_JSON_DEPTH` (the parser would recurse until it fails), numbers
    longer than :data:`MAX_NUMBER_CHARS` characters or beyond float range, and NaN/Infinity are refused.
    """
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError:
        raise EditorError('request body is not UTF-8') from None
    if not text.strip():
        return {}
    if _json_depth(text) > MAX_JSON_DEPTH:
        raise EditorError(f'request body nests deeper than {MAX_JSON_DEPTH} levels')
    try:
        return json.loads(text, parse_int=_int, parse_float=_float, parse_constant=_constant)
    except _NumberTooBig as exc:
        raise EditorError(f'request body: {exc}') from None
    except (ValueError, RecursionError):
        raise EditorError('request body is not JSON') from None


class _Drop(Exception):
    """The request cannot be answered (the client stalled or went away): close the connection without a word."""


class ConnectionWatch:
    """Closes connections whose current phase (headers, body) outlives its deadline.

    A socket time-out alone bounds each wait for a packet, not a request: a client sending one byte every few
    seconds would hold its thread for hours. Here each phase has a deadline; a watcher thread shuts the socket
    down when it passes, which wakes the blocked read.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._deadlines: dict[Handler, float] = {}
        self._waiting: dict[Handler, float] = {}  # handlers waiting for a request, since when
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name='tag-editor-watch')
        self._thread.start()

    def arm(self, handler: Handler, seconds: float, waiting: bool = False) -> None:
        """Give ``handler``'s current phase ``seconds``; ``waiting``: it waits for a request (idle, or its
        request line and headers), and may be closed early by :meth:`evict_waiting` when connections run out."""
        with self._lock:
            now = time.monotonic()
            self._deadlines[handler] = now + seconds
            if waiting:
                self._waiting[handler] = now
            else:
                self._waiting.pop(handler, None)

    def disarm(self, handler: Handler) -> None:
        with self._lock:
            self._deadlines.pop(handler, None)
            self._waiting.pop(handler, None)

    def evict_waiting(self) -> bool:
        """Close the connection that has waited longest without a complete request: connections opened and left
        silent (half-open, or a slow client) must not lock the real user out until their time-out. Whether one
        was closed."""
        with self._lock:
            if not self._waiting:
                return False
            handler = min(self._waiting, key=self._waiting.__getitem__)
            del self._waiting[handler]
            self._deadlines.pop(handler, None)
        handler.timed_out = True
        with contextlib.suppress(OSError):
            handler.connection.shutdown(socket.SHUT_RDWR)
        return True

    def _run(self) -> None:
        while not self._stop.wait(0.1):
            now = time.monotonic()
            with self._lock:
                late = [h for h, deadline in self._deadlines.items() if deadline < now]
                for h in late:
                    del self._deadlines[h]
                    self._waiting.pop(h, None)
            for h in late:
                h.timed_out = True
                with contextlib.suppress(OSError):
                    h.connection.shutdown(socket.SHUT_RDWR)

    def stop(self) -> None:
        self._stop.set()


class Handler(BaseHTTPRequestHandler):
    server: EditorServer
    protocol_version = 'HTTP/1.1'
    timeout = HEADER_TIMEOUT_S + BODY_TIMEOUT_S  # every socket wait, a backstop below the watcher's deadlines
    timed_out = False
    disable_nagle_algorithm = True  # headers and body leave at once, not 40 ms apart (delayed ACK)

    def log_message(self, fmt: str, *args: Any) -> None:
        if self.server.verbose:
            sys.stderr.write('tag-editor: ' + fmt % args + '\n')

    def parse_request(self) -> bool:
        """The standard parsing, but an HTTP/0.9 request (``GET /`` without a version) is refused with a full
        HTTP/1.0 answer: HTTP/0.9 has no headers, so its answer would carry none of the security headers."""
        if not super().parse_request():
            return False
        if self.request_version == 'HTTP/0.9':
            self.request_version = 'HTTP/1.0'
            self._error(505, 'HTTP/0.9 is not served; use HTTP/1.0 or later')
            return False
        return True

    def handle_one_request(self) -> None:
        self.server.watch.arm(self, HEADER_TIMEOUT_S, waiting=True)  # idle, then the request line and headers
        try:
            super().handle_one_request()
        except OSError:  # the watcher shut the socket down, or the client went away
            self.close_connection = True
        finally:
            self.server.watch.disarm(self)
        if self.timed_out:
            self.close_connection = True

    # -- answers ------------------------------------------------------------------------------------
    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header('Content-Type', ctype)
        self.send_header('Content-Length', str(len(body)))
        self.send_header('Cache-Control', 'no-store')
        self.send_header('X-Content-Type-Options', 'nosniff')
        self.send_header('X-Frame-Options', 'DENY')
        self.send_header('Cross-Origin-Resource-Policy', 'same-origin')
        self.send_header('Content-Security-Policy', "default-src 'self'; img-src 'self' data:; "
                                                    "frame-ancestors 'none'")
        if self.close_connection:
            self.send_header('Connection', 'close')
        self.end_headers()
        if self.command != 'HEAD':
            self.wfile.write(body)

    def _json(self, status: int, data: Any) -> None:
        self._send(status, json.dumps(data, separators=(',', ':')).encode(), 'application/json')

    def _error(self, status: int, message: str) -> None:
        self.close_connection = True  # after any error, nothing more is read from this connection
        if self.path.startswith('/api/'):
            self._json(status, {'error': message})
        else:
            page = ERROR_PAGE.format(message=html.escape(message))
            self._send(status, page.encode(), 'text/html; charset=utf-8')

    # -- what every request must satisfy -----------------------------------------------------------
    def _read_body(self) -> bytes:
        """The request's body, read to its end before anything is answered, so it can never pass for a request.

        A body whose length is unknown (chunked, several or a bad ``Content-Length``) or too large is not read:
        the answer then closes the connection, which is the other way of not parsing it as a request.
        """
        if self.headers.get_all('Transfer-Encoding'):
            raise EditorError('chunked request bodies are not supported; send Content-Length', 501)
        lengths = self.headers.get_all('Content-Length') or []
        if len(lengths) > 1 or (lengths and not re.fullmatch(r'[0-9]{1,10}', lengths[0].strip())):
            raise EditorError('bad Content-Length')
        n = int(lengths[0]) if lengths else 0
        if n > MAX_BODY:
            raise EditorError(f'request body too large ({n} bytes; at most {MAX_BODY})', 413)
        if not n:
            return b''
        self.server.watch.arm(self, BODY_TIMEOUT_S)
        try:
            raw = self.rfile.read(n)
        except OSError:
            raise _Drop from None
        finally:
            self.server.watch.disarm(self)
        if len(raw) < n or self.timed_out:
            raise _Drop
        return raw

    def _check_host(self) -> None:
        hosts = self.headers.get_all('Host') or []
        if len(hosts) != 1 or hosts[0].strip().lower() not in self.server.hosts:
            raise EditorError('requests must be addressed to 127.0.0.1 or localhost (one Host header)', 403)

    def _check_origin(self) -> None:
        """Where the browser says it sent the request from (when it says so): the editor's own origin only."""
        origins = self.headers.get_all('Origin') or []
        if len(origins) > 1 or (origins and origins[0].strip().lower() not in self.server.origins):
            raise EditorError(f'cross-origin request refused (Origin {", ".join(origins)})', 403)
        for site in self.headers.get_all('Sec-Fetch-Site') or []:
            if site.strip().lower() not in ('same-origin', 'none'):
                raise EditorError(f'cross-site request refused (Sec-Fetch-Site {site})', 403)

    def _check_post(self) -> None:
        """A state-changing request: from the editor's own page (origin and token), with a JSON body."""
        self._check_origin()
        tokens = self.headers.get_all(TOKEN_HEADER) or []
        if len(tokens) != 1 or not hmac.compare_digest(tokens[0].strip().encode('latin-1', 'replace'),
                                                       self.server.token.encode()):
            raise EditorError(f'missing or wrong {TOKEN_HEADER}: only the editor\'s own page can change tags '
                              '(reload the page)', 403)
        if self.headers.get('Content-Type', '').split(';')[0].strip().lower() != 'application/json':
            raise EditorError('POST bodies must be application/json', 415)

    # -- routes ---------------------------------------------------------------------------------------
    def do_HEAD(self) -> None:
        self._route('GET')

    def do_GET(self) -> None:
        self._route('GET')

    def do_POST(self) -> None:
        self._route('POST')

    def _route(self, method: str) -> None:
        self.server.watch.disarm(self)  # the headers are in; the body has a deadline of its own
        try:
            raw = self._read_body()
            # Only the origin form (``/path?query``): an absolute form (``http://host/api/...``) names its route
            # in a way the checks below would not see as one of the API's (http.server reduces ``//`` itself).
            if not self.path.startswith('/'):
                raise EditorError('the request target must be a path starting with /', 400)
            self._check_host()
            if method == 'POST':
                self._check_post()
            elif urlsplit(self.path).path.startswith('/api/'):  # reads cost work (frames): the page's own only
                self._check_origin()
            self._dispatch(method, raw)
        except _Drop:
            self.close_connection = True
        except EditorError as exc:
            self._error(exc.status, str(exc))
        except OSError:  # BrokenPipe, ConnectionReset, a shut-down socket: the client is gone
            self.close_connection = True
        except Exception as exc:  # never a traceback to the page; the terminal gets the detail
            sys.stderr.write(f'tag-editor: internal error on {method} {self.path}: {type(exc).__name__}: {exc}\n')
            self._error(500, f'internal error: {type(exc).__name__}: {exc}')

    def _dispatch(self, method: str, raw: bytes) -> None:
        url = urlsplit(self.path)
        path = url.path
        session = self.server.session
        if method == 'GET' and path.startswith('/static/'):
            name = path[len('/static/'):]
            if name not in self.server.static or name == 'index.html':
                raise EditorError('not found', 404)
            self._send(200, *self.server.static[name])
            return
        if session.error is not None:
            raise EditorError(session.error, 500)
        if method == 'GET':
            if path in ('/', '/index.html'):
                self._send(200, self.server.page, 'text/html; charset=utf-8')
            elif path == '/api/state':
                self._json(200, session.state())
            elif path == '/api/overview':
                self._json(200, session.overview)
            elif path == '/api/frames':
                q = parse_qs(url.query)
                try:
                    start, end = float(q['start'][0]), float(q['end'][0])
                except (KeyError, ValueError, IndexError):
                    raise EditorError('frames needs numeric start and end') from None
                self._json(200, session.frames(start, end))
            else:
                raise EditorError('not found', 404)
            return
        if path not in POST_ROUTES:
            raise EditorError('not found', 404)
        body = parse_json_body(raw)
        if path == '/api/op':
            self._json(200, session.op(body))
        elif path == '/api/detect':
            session.start_detection(body)
            self._json(200, session.state())
        elif path == '/api/save':
            self._json(200, session.save(body))
        elif path == '/api/reload':
            self._json(200, session.reload())
        else:
            self._json(200, session.export())


class _Slot:
    """One connection's hold on the server's connection semaphore, given back exactly once."""

    def __init__(self, slots: threading.BoundedSemaphore) -> None:
        self._slots = slots
        self._lock = threading.Lock()
        self._held = True

    def give_back(self) -> None:
        with self._lock:
            if self._held:
                self._held = False
                self._slots.release()


class EditorServer(ThreadingHTTPServer):
    """A :class:`ThreadingHTTPServer` on 127.0.0.1 serving one :class:`EditorSession`, at most
    ``max_connections`` connections at a time, with a random token for this run embedded in the page."""

    daemon_threads = True

    def __init__(self, session: EditorSession, port: int = 0, verbose: bool = False,
                 max_connections: int = MAX_CONNECTIONS) -> None:
        self.session = session
        self.verbose = verbose
        self.static = _static_files()
        if 'index.html' not in self.static:
            raise OSError(f'{STATIC_DIR}: the tag editor page is missing (package data not installed?)')
        self.token = secrets.token_urlsafe(32)
        self.page = self.static['index.html'][0].replace(TOKEN_PLACEHOLDER.encode(), self.token.encode())
        self._slots = threading.BoundedSemaphore(max_connections)
        super().__init__(('127.0.0.1', port), Handler)
        port = self.server_address[1]
        self.hosts = {f'127.0.0.1:{port}', f'localhost:{port}'}
        self.origins = {f'http://{h}' for h in self.hosts}
        self.watch = ConnectionWatch()

    @property
    def url(self) -> str:
        return f'http://127.0.0.1:{self.server_address[1]}/'

    def process_request(self, request: socket.socket, client_address: Any) -> None:
        if not self._slots.acquire(blocking=False):
            # Every slot taken: the connection waiting longest for a request gives its slot up (silent
            # connections cannot lock the user out); only when every one is busy answering is this one refused.
            if not (self.watch.evict_waiting() and self._slots.acquire(timeout=2.0)):
                self._refuse(request)
                return
        slot = _Slot(self._slots)
        thread = threading.Thread(target=self._serve_in_thread, args=(request, client_address, slot),
                                  daemon=True, name='tag-editor-request')
        try:
            thread.start()
        except BaseException:
            # The thread could not start, or a signal (Ctrl-C, SIGTERM) interrupted ``start`` after it did:
            # give the slot back once (the thread's own give-back is then a no-op) and let the signal through.
            slot.give_back()
            raise

    def _serve_in_thread(self, request: socket.socket, client_address: Any, slot: _Slot) -> None:
        try:
            self.process_request_thread(request, client_address)
        finally:
            slot.give_back()

    def _refuse(self, request: socket.socket) -> None:
        """503 and close, without a thread: the connections being served keep theirs."""
        body = json.dumps({'error': 'too many connections to the tag editor; try again'}).encode()
        head = (f'HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\n'
                f'Content-Length: {len(body)}\r\nRetry-After: 1\r\nConnection: close\r\n\r\n')
        with contextlib.suppress(OSError):
            request.settimeout(0.5)
            request.sendall(head.encode() + body)
        self.shutdown_request(request)

    def server_close(self) -> None:
        self.watch.stop()
        super().server_close()

    def start(self) -> threading.Thread:
        """Serve in a background thread (tests); :meth:`shutdown` stops it."""
        thread = threading.Thread(target=self.serve_forever, daemon=True, name='tag-editor-http')
        thread.start()
        return thread


__all__ = ['EditorError', 'EditorServer', 'EditorSession', 'parse_json_body', 'tag_paths']
