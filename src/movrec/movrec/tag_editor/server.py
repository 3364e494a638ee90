"""The tag editor's local web server: the page, its static files and a small JSON API, on 127.0.0.1 only.

Routes (nothing else is served; no route takes a file path, so no request can read another file):

- ``GET /`` the page; ``GET /static/<name>`` one of the files shipped in ``static/``;
- ``GET /api/state`` bag summary, tags, detected movements, detector parameters and status, revision;
- ``GET /api/overview`` the decimated timeline (hand speed and tracking per 0.5 s bin);
- ``GET /api/frames?start=S&end=S`` skeleton frames of a window (bag-relative seconds, at most ~40 s);
- ``POST /api/op`` a tag operation (:meth:`TagModel.apply`; times bag-relative), or ``adopt`` (tags := detections);
- ``POST /api/detect`` new detector parameters: re-detection in the background;
- ``POST /api/save`` tags to ``<tags>.xml`` and ``<tags>.csv`` (atomic, previous files kept as ``<tags>.bak.xml/.csv``);
- ``POST /api/export`` the right-hand trajectory of every labelled tag into the export directory.

POST bodies must be ``application/json`` and the ``Host`` must be this server's loopback address, so another
web site open in the browser cannot drive the editor. A bag or tag file that cannot be read leaves the server
in an error state: every page is an HTML error page with the reason (no traceback), every API call a JSON error.
"""

from __future__ import annotations

import contextlib
import fcntl
import html
import json
import os
import shutil
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from movement_common.bags import BagError
from movement_common.tags import Tag, TagError, check_tags_within, read_tags, write_tags

from .model import DETECTED_LABEL, StaleRevision, TagEditError, TagModel
from .recording import Cancelled, Detection, Recording, load_recording, run_detection

STATIC_DIR = Path(__file__).resolve().parent / 'static'
#: Detector parameters the page can change, with their bounds (same ranges as the node's parameters).
PAGE_PARAMS: dict[str, tuple[type, float, float]] = {
    'threshold': (float, 0.001, 10.0), 'auto_threshold': (bool, 0, 1), 'noise_factor': (float, 1.0, 100.0),
    'min_duration_s': (float, 0.0, 60.0), 'merge_gap_s': (float, 0.0, 10.0), 'max_duration_s': (float, 0.1, 600.0),
}
MAX_WINDOW_S = 40.0
MAX_BODY = 1 << 20
from ..export import EXPORT_MARKER  # noqa: E402,F401  (re-exported: the marker of an export directory)


class EditorError(Exception):
    """An expected failure of an API call, with the HTTP status to answer."""

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


def tag_paths(tags: Path) -> tuple[Path, Path]:
    """The XML and CSV files a save writes: the named file and its sibling of the other format."""
    return tags.with_suffix('.xml'), tags.with_suffix('.csv')


class EditorSession:
    """Everything one editor serves: the recording, its detection, the tags being edited, saving and export."""

    def __init__(self, bag: str | os.PathLike, tags: str | os.PathLike | None = None,
                 export_dir: str | os.PathLike | None = None, detector: dict | None = None) -> None:
        self.bag = Path(bag)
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
        self.overview: dict = {}
        self.params: dict[str, Any] = {}
        self.detection: Detection | None = None
        self.detect_status = {'state': 'idle', 'progress': 0.0, 'seconds': 0.0, 'error': ''}
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None
        self.open_s = 0.0
        began = time.perf_counter()
        try:
            self.rec = load_recording(self.bag)
            self.overview = self.rec.overview()
            self._load_tags()
        except (BagError, TagError, OSError) as exc:
            self.error = str(exc)
            return
        from motion_detector.detection import DetectorConfig

        self.params = {k: getattr(DetectorConfig(), k) for k in PAGE_PARAMS}
        self.params.update(self._checked_params(detector or {}))
        if not self._detection_from_index():
            self.start_detection(self.params)
        self.open_s = time.perf_counter() - began

    # -- loading ----------------------------------------------------------------------------------
    @property
    def t0(self) -> float:
        return self.rec.start_ns * 1e-9 if self.rec else 0.0

    def _load_tags(self) -> None:
        start, end = self.rec.start_ns * 1e-9, self.rec.end_ns * 1e-9
        tags: list[Tag] = []
        if self.tags_path.exists():
            tags = read_tags(self.tags_path)
            check_tags_within(tags, start, end, str(self.tags_path))
            self.tags_existed = True
        self.model = TagModel(tags, start, end)

    # -- detection ----------------------------------------------------------------------------------
    def _detection_from_index(self) -> bool:
        """Autotag's stored movements of this body, if made with these parameters: no detection to wait for."""
        from ..autotag import stored_movements

        moves = stored_movements(self.bag, self.params)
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
        from motion_detector.detection import DetectorConfig

        with self.lock:
            merged = {**self.params, **self._checked_params(params)}
            try:
                DetectorConfig(**merged)
            except ValueError as exc:
                raise EditorError(str(exc)) from None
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
            result = run_detection(self.rec, params, progress=progress, cancelled=cancel)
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
                'params': dict(self.params), 'detection': dict(self.detect_status),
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
        with self.save_lock:
            lock_path = self.tags_path.with_name(f'.{self.tags_path.name}.lock')
            lock_path.parent.mkdir(parents=True, exist_ok=True)
            with open(lock_path, 'a') as fh:
                fcntl.flock(fh, fcntl.LOCK_EX)
                try:
                    yield
                finally:
                    fcntl.flock(fh, fcntl.LOCK_UN)

    def save(self, body: dict | None = None) -> dict:
        body = body or {}
        with self.lock:
            if 'rev' in body and body['rev'] != self.model.rev:
                raise EditorError('the tags changed meanwhile; reload', 409)
            tags, rev = list(self.model.tags), self.model.rev
        written, backups = [], []
        with self._file_lock():
            for path in tag_paths(self.tags_path):
                if path.exists():
                    bak = path.with_name(f'{path.stem}.bak{path.suffix}')  # still readable as a tag file
                    tmp = path.with_name(f'.{bak.name}.tmp{os.getpid()}')
                    shutil.copy2(path, tmp)
                    os.replace(tmp, bak)
                    backups.append(str(bak))
                write_tags(path, tags)
                written.append(str(path))
        with self.lock:
            self.saved_rev = rev
            self.tags_existed = True
        return {'saved': written, 'backups': backups, 'n_tags': len(tags), 'rev': rev}

    def export(self) -> dict:
        """Right-hand trajectories (person frame, as the node hands them on) of labelled tags, one CSV each."""
        from ..export import ExportError, tag_samples, write_export

        with self.lock:
            if self.detect_status['state'] != 'done' or self.detection is None:
                raise EditorError('detection is still running; export when it is done', 409)
            tags = list(self.model.tags)
            hand, t = self.detection.hand_person, self.rec.t_s
        if hand is None:  # opened from autotag's index: the trajectories are computed now (seconds for an hour)
            hand = run_detection(self.rec, self.params).hand_person
        samples, skipped = tag_samples(tags, t, hand, str(self.bag), self.t0)
        try:
            with self._file_lock():
                files = write_export(samples, self.export_dir, f'bag {self.bag}\ntags {self.tags_path}')
        except ExportError as exc:
            raise EditorError(str(exc), 409 if 'not replacing' in str(exc) else 400) from None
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


class Handler(BaseHTTPRequestHandler):
    server: EditorServer
    protocol_version = 'HTTP/1.1'

    def log_message(self, fmt: str, *args: Any) -> None:
        if self.server.verbose:
            sys.stderr.write('tag-editor: ' + fmt % args + '\n')

    # -- answers ------------------------------------------------------------------------------------
    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header('Content-Type', ctype)
        self.send_header('Content-Length', str(len(body)))
        self.send_header('Cache-Control', 'no-store')
        self.send_header('X-Content-Type-Options', 'nosniff')
        self.send_header('Content-Security-Policy', "default-src 'self'; img-src 'self' data:; "
                                                    "frame-ancestors 'none'")
        self.end_headers()
        if self.command != 'HEAD':
            self.wfile.write(body)

    def _json(self, status: int, data: Any) -> None:
        self._send(status, json.dumps(data, separators=(',', ':')).encode(), 'application/json')

    def _error(self, status: int, message: str) -> None:
        if self.path.startswith('/api/'):
            self._json(status, {'error': message})
        else:
            page = ERROR_PAGE.format(message=html.escape(message))
            self._send(status, page.encode(), 'text/html; charset=utf-8')

    def _host_ok(self) -> bool:
        port = self.server.server_address[1]
        return self.headers.get('Host', '') in (f'127.0.0.1:{port}', f'localhost:{port}')

    # -- routes ---------------------------------------------------------------------------------------
    def do_HEAD(self) -> None:
        self.do_GET()

    def do_GET(self) -> None:
        self._route('GET')

    def do_POST(self) -> None:
        self._route('POST')

    def _route(self, method: str) -> None:
        try:
            self._dispatch(method)
        except EditorError as exc:
            self._error(exc.status, str(exc))
        except (BrokenPipeError, ConnectionResetError):
            pass
        except Exception as exc:  # never a traceback to the page; the terminal gets the detail
            sys.stderr.write(f'tag-editor: internal error on {method} {self.path}: {type(exc).__name__}: {exc}\n')
            self._error(500, f'internal error: {type(exc).__name__}: {exc}')

    def _dispatch(self, method: str) -> None:
        url = urlsplit(self.path)
        path = url.path
        if not self._host_ok():
            raise EditorError('requests must be addressed to 127.0.0.1 or localhost', 403)
        session = self.server.session
        if method == 'GET' and path.startswith('/static/'):
            name = path[len('/static/'):]
            if name not in self.server.static:
                raise EditorError('not found', 404)
            self._send(200, *self.server.static[name])
            return
        if session.error is not None:
            raise EditorError(session.error, 500)
        if method == 'GET':
            if path in ('/', '/index.html'):
                self._send(200, *self.server.static['index.html'])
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
        body = self._body()
        if path == '/api/op':
            self._json(200, session.op(body))
        elif path == '/api/detect':
            session.start_detection(body)
            self._json(200, session.state())
        elif path == '/api/save':
            self._json(200, session.save(body))
        elif path == '/api/export':
            self._json(200, session.export())
        else:
            raise EditorError('not found', 404)

    def _body(self) -> Any:
        if self.headers.get('Content-Type', '').split(';')[0].strip() != 'application/json':
            raise EditorError('POST bodies must be application/json', 415)
        try:
            n = int(self.headers.get('Content-Length', '0'))
        except ValueError:
            raise EditorError('bad Content-Length') from None
        if not 0 <= n <= MAX_BODY:
            raise EditorError('request body too large', 413)
        raw = self.rfile.read(n) if n else b'{}'
        try:
            return json.loads(raw or b'{}')
        except (ValueError, UnicodeDecodeError):
            raise EditorError('request body is not JSON') from None


class EditorServer(ThreadingHTTPServer):
    """A :class:`ThreadingHTTPServer` on 127.0.0.1 serving one :class:`EditorSession`."""

    daemon_threads = True

    def __init__(self, session: EditorSession, port: int = 0, verbose: bool = False) -> None:
        self.session = session
        self.verbose = verbose
        self.static = _static_files()
        if 'index.html' not in self.static:
            raise OSError(f'{STATIC_DIR}: the tag editor page is missing (package data not installed?)')
        super().__init__(('127.0.0.1', port), Handler)

    @property
    def url(self) -> str:
        return f'http://127.0.0.1:{self.server_address[1]}/'

    def start(self) -> threading.Thread:
        """Serve in a background thread (tests); :meth:`shutdown` stops it."""
        thread = threading.Thread(target=self.serve_forever, daemon=True, name='tag-editor-http')
        thread.start()
        return thread


__all__ = ['EditorError', 'EditorServer', 'EditorSession', 'tag_paths']
