"""Fuzzing the tag editor's HTTP/JSON API with hypothesis (issue 13): a clean 4xx or a correct result, never a 500.

Targets, each a property over generated input:

- ``json_body``: any text as a request body -> a JSON value within the limits, or a 400 (never an exception);
- ``api_body``: any body (bytes, JSON values, operation-like objects) to any POST route of a running editor ->
  2xx or 4xx with a JSON ``error``, never 5xx or a traceback; the tag files on disk always read back, the XML and
  CSV twins equal, no temporary file left (never a half-written file);
- ``op_sequence``: sequences of plausible operations, then a save -> every answer 200/400/409, the model keeps
  its rules (sorted, inside the recording, valid labels) and the saved files equal the editor's tags;
- ``raw_http``: raw requests (random methods, duplicate or bad headers, bodies carrying a smuggled save) without
  the token -> a well-formed answer or a closed connection, nothing changed, the server still answers;
- ``merge``: two editors' random edits of one tag set -> a merge keeping every change of both sides, or a
  conflict; never a lost change.

CI runs a fixed, derandomized set of examples (well under a minute in all); ``tests/fuzz/long_run_editor_api.py``
runs at least 20 000 cases per target and prints cases, time and failures (also ``MOVREC_FUZZ_EXAMPLES=N``).
"""

from __future__ import annotations

import contextlib
import http.client
import itertools
import json
import os
import re
import shutil
import socket
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from movement_common.tags import MAX_LABEL, TIME_TOLERANCE_S, Tag, read_tags, write_tags
from movrec.tagging.editor.model import MergeConflict, check_label, merge_tags
from movrec.tagging.editor.server import MAX_JSON_DEPTH, EditorServer, parse_json_body
from movrec.tagging.editor.session import EditorError, EditorSession

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / 'bags' / 'lasa_short'
CASES: Counter = Counter()  # examples run per target (the long run reports them)
settings.register_profile('long', max_examples=20_000, derandomize=False, database=None, deadline=None)


def _examples(ci: int) -> int:
    """CI's fixed number, or the long run's (``MOVREC_FUZZ_EXAMPLES``, or a loaded profile asking for more)."""
    if os.environ.get('MOVREC_FUZZ_EXAMPLES'):
        return int(os.environ['MOVREC_FUZZ_EXAMPLES'])
    return max(ci, settings.default.max_examples) if settings.default.max_examples >= 1000 else ci


def fuzz(ci: int):
    # Derandomized (CI's fixed cases) unless the long run gives a seed, so runs of several seeds add up.
    return settings(max_examples=_examples(ci), derandomize=not os.environ.get('MOVREC_FUZZ_SEED'), database=None,
                    deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# --- one running editor for the whole module -------------------------------------------------------------------

class Editor:
    """A served editor on a copy of the short bag's tags, and a bare HTTP client for it."""

    def __init__(self) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix='movrec-fuzz-editor-'))
        self.tags = self.dir / 'tags.xml'
        write_tags(self.tags, read_tags(SHORT / 'tags.xml'))
        self.session = EditorSession(SHORT, self.tags, self.dir / 'export')
        assert self.session.error is None, self.session.error
        self.session.wait_detection()
        self.server = EditorServer(self.session, 0)
        self.server.start()
        self.port = self.server.server_address[1]

    def post(self, path: str, body: bytes, headers: dict | None = None) -> tuple[int, bytes]:
        conn = http.client.HTTPConnection('127.0.0.1', self.port, timeout=30)
        hdrs = {'Content-Type': 'application/json', 'X-Movrec-Token': self.server.token,
                'Origin': f'http://127.0.0.1:{self.port}'}
        hdrs.update(headers or {})
        try:
            conn.request('POST', path, body=body, headers=hdrs)
            res = conn.getresponse()
            return res.status, res.read()
        finally:
            conn.close()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.session.close()
        shutil.rmtree(self.dir, ignore_errors=True)


_EDITOR: list[Editor] = []


def editor() -> Editor:
    if not _EDITOR:
        _EDITOR.append(Editor())
    return _EDITOR[0]


@pytest.fixture(scope='module', autouse=True)
def _close_editor():
    yield
    while _EDITOR:
        _EDITOR.pop().close()


def check_answer(status: int, body: bytes) -> dict:
    """A clean answer: never 5xx, always JSON, an ``error`` text on every 4xx, no traceback."""
    assert status < 500, (status, body[:300])
    assert b'Traceback' not in body and b'File "' not in body
    data = json.loads(body)
    if status >= 400:
        assert isinstance(data.get('error'), str) and data['error'], data
    return data


def check_files(ed: Editor) -> None:
    """What is on disk is a whole save: both twins read back and agree; no temporary file is left."""
    xml, csv = ed.tags, ed.tags.with_suffix('.csv')
    if csv.exists():
        assert read_tags(xml) == read_tags(csv)
    assert not [p.name for p in ed.dir.iterdir() if '.tmp' in p.name or '.partial-' in p.name]


def check_model(ed: Editor) -> None:
    model = ed.session.model
    tags = model.tags
    assert list(tags) == sorted(tags, key=lambda t: (t.start_s, t.end_s))
    for t in tags:
        assert model.start_s - TIME_TOLERANCE_S <= t.start_s < t.end_s <= model.end_s + TIME_TOLERANCE_S
        assert check_label(t.label) == t.label


# --- strategies --------------------------------------------------------------------------------------------

numbers = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=False, allow_infinity=False),
                    st.floats(-5, 100), st.integers(-3, 12))
labels = st.one_of(st.text(max_size=MAX_LABEL + 8), st.sampled_from(['a', 'Zshape', ' x ', 'movement', '', '\u2028']))
json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=20)),
    lambda inner: st.one_of(st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=5)),
    max_leaves=20)
OPS = ['delete', 'merge', 'split', 'create', 'retime', 'rename', 'undo', 'redo', 'adopt', 'bogus']
indices = st.one_of(st.lists(st.integers(-2, 14), max_size=4), st.integers(-2, 14), json_values)
operations = st.fixed_dictionaries(
    {'op': st.one_of(st.sampled_from(OPS), json_values)},
    optional={'indices': indices, 'index': indices, 'start': numbers, 'end': numbers, 'at': numbers,
              'label': labels, 'rev': st.one_of(st.integers(-1, 400), json_values), 'extra': json_values})
detector_params = st.dictionaries(
    st.sampled_from(['threshold', 'auto_threshold', 'noise_factor', 'min_duration_s', 'merge_gap_s',
                     'max_duration_s', 'window_s']), st.one_of(numbers, st.booleans(), json_values), max_size=3)


def _hostile_text() -> st.SearchStrategy[str]:
    deep = st.integers(1, 3 * MAX_JSON_DEPTH).map(lambda n: '[' * n + ']' * n)
    digits = st.integers(1, 500).map(lambda n: '{"op":"split","index":0,"at":' + '7' * n + '}')
    exponent = st.integers(0, 5000).map(lambda e: f'{{"min_duration_s":1e{e}}}')
    return st.one_of(deep, digits, exponent, st.sampled_from(['NaN', '{"a":Infinity}', '-Infinity', '"\\ud800"',
                                                              '{"a":1,"a":2}', '[1,]', '\ufeff{}', '{}' * 3]))


bodies = st.one_of(
    st.binary(max_size=300),
    st.text(max_size=200).map(str.encode),
    _hostile_text().map(str.encode),
    json_values.map(lambda v: json.dumps(v).encode()),
    operations.map(lambda v: json.dumps(v).encode()),
    detector_params.map(lambda v: json.dumps(v).encode()),
)
routes = st.sampled_from(['/api/op'] * 6 + ['/api/save'] * 2 + ['/api/detect', '/api/export', '/api/reload',
                                                                 '/api/nothing', '/'])


# --- properties --------------------------------------------------------------------------------------------

@fuzz(400)
@given(st.one_of(st.text(max_size=300), _hostile_text(), json_values.map(json.dumps)))
def test_json_body_parses_within_limits_or_answers_400(text):
    CASES['json_body'] += 1
    try:
        value = parse_json_body(text.encode('utf-8', 'surrogatepass'))
    except EditorError as exc:
        assert exc.status == 400 and str(exc)
        return
    if text.strip():
        assert value == json.loads(text)  # what is accepted is parsed as any JSON parser would


@fuzz(150)
@given(routes, bodies)
def test_any_body_to_any_route_gets_a_clean_answer(path, body):
    CASES['api_body'] += 1
    ed = editor()
    status, answer = ed.post(path, body)
    if path == '/':
        assert status == 404
    else:
        check_answer(status, answer)
    check_files(ed)
    check_model(ed)


@fuzz(60)
@given(st.lists(st.one_of(operations, operations.map(lambda o: {**o, 'op': 'rename'}),
                          operations.map(lambda o: {**o, 'op': 'create'})), min_size=1, max_size=8))
def test_operation_sequences_keep_the_rules_and_save_what_the_editor_shows(ops):
    CASES['op_sequence'] += 1
    ed = editor()
    for op in ops:
        rev = ed.session.model.rev
        status, answer = ed.post('/api/op', json.dumps(op).encode())
        data = check_answer(status, answer)
        assert status in (200, 400, 409), (status, data)
        if status == 200:
            assert data['rev'] == ed.session.model.rev and data['rev'] > rev
        else:
            assert ed.session.model.rev == rev  # a refused operation changes nothing
        check_model(ed)
    status, answer = ed.post('/api/save', b'{}')
    data = check_answer(status, answer)
    assert status == 200, data
    assert read_tags(ed.tags) == [Tag(t.label, float(f'{t.start_s:.6f}'), float(f'{t.end_s:.6f}'), t.source)
                                  for t in ed.session.model.tags]
    check_files(ed)


header_lines = st.lists(st.one_of(
    st.sampled_from(['Host: 127.0.0.1:{port}', 'Host: evil.example', 'Content-Type: application/json',
                     'Content-Type: text/plain', 'Transfer-Encoding: chunked', 'Content-Length: 5',
                     'Content-Length: -1', 'Content-Length: 99999999999', 'Content-Length: 1, 2', 'Origin: null',
                     'Origin: http://evil.example', 'Sec-Fetch-Site: cross-site', 'Expect: 100-continue',
                     'Connection: keep-alive', 'X-Movrec-Token: guess', 'Host: localhost:{port}']),
    st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=40)), max_size=6)


@fuzz(120)
@given(st.sampled_from(['POST', 'GET', 'HEAD', 'PUT', 'OPTIONS', 'DELETE', 'post', 'GET /x']),
       st.sampled_from(['/api/op', '/api/save', '/api/state', '/', '/static/app.js', '*', 'http://x/api/save']),
       header_lines, st.one_of(st.binary(max_size=200), bodies), st.booleans())
def test_raw_requests_without_the_token_change_nothing(method, path, headers, body, smuggle):
    CASES['raw_http'] += 1
    ed = editor()
    host = f'127.0.0.1:{ed.port}'
    if smuggle:  # the body carries a save with the right token: it must never run as a request
        save = f'POST /api/save HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n' \
               f'X-Movrec-Token: {ed.server.token}\r\nContent-Length: 2\r\n\r\n{{}}'
        body = body + save.encode()
    before = ed.session.model.rev, ed.tags.read_bytes()
    head = '\r\n'.join([f'{method} {path} HTTP/1.1', *(h.replace('{port}', str(ed.port)) for h in headers)])
    if not any(h.lower().startswith('content-length') for h in headers):
        head += f'\r\nContent-Length: {len(body)}'
    with socket.create_connection(('127.0.0.1', ed.port), timeout=10) as sock:
        with contextlib.suppress(OSError):
            sock.sendall(head.encode() + b'\r\n\r\n' + body)
            sock.shutdown(socket.SHUT_WR)
        answer = b''
        with contextlib.suppress(OSError):
            while chunk := sock.recv(65536):
                answer += chunk
    for status in re.findall(rb'^HTTP/1\.[01] (\d{3}) ', answer, re.MULTILINE):
        assert int(status) < 500 or int(status) in (501, 503), answer[:300]
    assert b'Traceback' not in answer
    assert (ed.session.model.rev, ed.tags.read_bytes()) == before
    status, _ = ed.post('/api/op', b'{"op":"bogus"}')
    assert status == 400  # the server still answers


# --- merging two editors' edits (pure) ---------------------------------------------------------------------

T0 = 1_000_000.0


@st.composite
def edited(draw, base: list[Tag]) -> list[Tag]:
    """``base`` after a few random edits of one editor (rename, delete, re-time, create in a free slot)."""
    tags = list(base)
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(['rename', 'delete', 'retime', 'create']))
        if kind == 'create':
            slot = draw(st.integers(0, 19))
            new = Tag(draw(st.sampled_from('abc')), T0 + 10 * slot + 7, T0 + 10 * slot + 9)
            if not any(t.start_s < new.end_s and new.start_s < t.end_s for t in tags):
                tags.append(new)
            continue
        if not tags:
            continue
        i = draw(st.integers(0, len(tags) - 1))
        t = tags[i]
        if kind == 'rename':
            tags[i] = Tag(draw(st.sampled_from(['x', 'y', 'movement'])), t.start_s, t.end_s)
        elif kind == 'delete':
            del tags[i]
        else:  # the editor refuses a re-time onto another tag, so does this
            moved = Tag(t.label, t.start_s, t.end_s + draw(st.sampled_from([-0.5, 0.5, 1.5])))
            if not any(o.start_s < moved.end_s and moved.start_s < o.end_s for k, o in enumerate(tags) if k != i):
                tags[i] = moved
    return sorted(tags, key=lambda t: (t.start_s, t.end_s))


@st.composite
def two_editors(draw):
    slots = draw(st.lists(st.integers(0, 19), unique=True, max_size=8))
    base = sorted((Tag('movement', T0 + 10 * s, T0 + 10 * s + 5) for s in slots), key=lambda t: t.start_s)
    return base, draw(edited(base)), draw(edited(base))


def _keys(tags):
    return Counter((t.label, round(t.start_s, 6), round(t.end_s, 6)) for t in tags)


@fuzz(500)
@given(two_editors())
def test_a_merge_keeps_every_change_of_both_editors_or_is_a_conflict(editors):
    CASES['merge'] += 1
    base, ours, theirs = editors
    try:
        merged = merge_tags(base, ours, theirs, T0)
    except MergeConflict:
        return
    b, o, t, m = _keys(base), _keys(ours), _keys(theirs), _keys(merged)
    for added in (o - b, t - b):  # every tag either side made is there
        assert not added - m, (added, m)
    for removed in (b - o, b - t):  # every tag either side removed (deleted, renamed, re-timed) is gone
        assert not removed & m, (removed, m)
    assert not (m - b) - (o - b) - (t - b)  # nothing else appears
    for x, y in itertools.pairwise(merged):  # and the result keeps the no-overlap rule
        assert x.end_s <= y.start_s + TIME_TOLERANCE_S, merged
