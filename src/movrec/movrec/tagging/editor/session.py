"""The tag editor's editing state, without HTTP: one recording, its detection, the tags being edited, saving
(merged with another editor's save, or refused), reload and export. :mod:`.server` serves it to the page.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
import time
from pathlib import Path
from typing import Any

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

from ..autotagger import stored_movements, stored_profile
from ..export import ExportError, ExportRefused, recording_group, tag_samples, write_export
from .model import DETECTED_LABEL, MergeConflict, StaleRevision, TagEditError, TagModel, merge_tags
from .recording import Cancelled, Detection, Recording, load_recording, run_detection

#: Detector parameters the page can change, with their bounds (same ranges as the node's parameters).
PAGE_PARAMS: dict[str, tuple[type, float, float]] = {
    'threshold': (float, 0.001, 10.0), 'auto_threshold': (bool, 0, 1), 'noise_factor': (float, 1.0, 100.0),
    'min_duration_s': (float, 0.0, 60.0), 'merge_gap_s': (float, 0.0, 10.0), 'max_duration_s': (float, 0.1, 600.0),
}
MAX_WINDOW_S = 40.0
GRAPH_PROFILE = 'letters'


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
        with self.lock:
            if self.detect_status['state'] != 'done' or self.detection is None:
                raise EditorError('detection is still running; export when it is done', 409)
            tags = list(self.model.tags)
            hand, t = self.detection.hand_person, self.rec.t_s
        if hand is None:  # opened from autotag's index: the trajectories are computed now (seconds for an hour)
            hand = run_detection(self.rec, self.params, profile=self.profile).hand_person
        samples, skipped = tag_samples(tags, t, hand, str(self.bag), self.t0, group=recording_group(self.bag))
        try:
            with self._file_lock():
                files = write_export(samples, self.export_dir, f'bag {self.bag}\ntags {self.tags_path}')
        except ExportError as exc:
            raise EditorError(str(exc), 409 if isinstance(exc, ExportRefused) else 400) from None
        labels = sorted({s.label for s in samples})
        return {'dir': str(self.export_dir), 'n_files': len(files), 'labels': labels, 'skipped': skipped}

    def close(self) -> None:
        self._cancel.set()

