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
import hmac
import html
import json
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

from movement_common.tags import tag_paths

from .session import EditorError, EditorSession

STATIC_DIR = Path(__file__).resolve().parent / 'static'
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


__all__ = ['EditorServer', 'parse_json_body', 'tag_paths']
