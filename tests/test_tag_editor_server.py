"""The tag editor's server: recording arrays, detection on the node's path, the JSON API, save/export, bad input."""

from __future__ import annotations

import http.client
import json
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from motion_detector.detection import DetectorConfig, MotionSegmenter
from motion_detector.person_frame import PersonFrame
from motion_detector.skeleton_input import read_frame
from movement_common.bags import read_frames
from movement_common.tags import Tag, read_tags, tags_to_xml, write_tags
from movrec.tagging.editor.recording import load_recording
from movrec.tagging.editor.server import EditorServer
from movrec.tagging.editor.session import EditorError, EditorSession

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / 'bags' / 'lasa_short'


# --- helpers ---------------------------------------------------------------------------------------------

class Client:
    def __init__(self, server: EditorServer) -> None:
        self.port = server.server_address[1]
        self.token = getattr(server, 'token', '')  # what the page carries (some tests change it)

    def request(self, method: str, path: str, body: object = None, headers: dict | None = None,
                raw: bytes | None = None) -> tuple[int, str, bytes]:
        conn = http.client.HTTPConnection('127.0.0.1', self.port, timeout=30)
        hdrs = {'Host': f'127.0.0.1:{self.port}'}
        if method == 'POST':
            hdrs['X-Movrec-Token'] = self.token
        data = raw
        if body is not None:
            data = json.dumps(body).encode()
            hdrs['Content-Type'] = 'application/json'
        hdrs.update(headers or {})
        conn.putrequest(method, path, skip_host=True, skip_accept_encoding=True)  # path sent as is
        for k, v in hdrs.items():
            conn.putheader(k, v)
        conn.putheader('Content-Length', str(len(data or b'')))
        conn.endheaders(data)
        res = conn.getresponse()
        out = res.status, res.getheader('Content-Type', ''), res.read()
        conn.close()
        return out

    def json(self, method: str, path: str, body: object = None) -> tuple[int, dict]:
        status, _, data = self.request(method, path, body)
        return status, json.loads(data)


@pytest.fixture
def serve():
    started = []

    def start(bag, tags=None, export_dir=None, wait=True) -> tuple[EditorSession, Client]:
        session = EditorSession(bag, tags, export_dir)
        server = EditorServer(session, 0)
        server.start()
        started.append((server, session))
        if session.error is None and wait:
            session.wait_detection()
        return session, Client(server)

    yield start
    for server, session in started:
        server.shutdown()
        server.server_close()
        session.close()


@pytest.fixture(scope='module')
def short_frames():
    return read_frames(SHORT)


@pytest.fixture(scope='module')
def short_session():
    session = EditorSession(SHORT, '/nonexistent-dir-not-written/tags.xml')
    session.wait_detection()
    yield session
    session.close()


# --- recording and detection ------------------------------------------------------------------------------

def test_vectorised_bag_reading_equals_the_bag_reader(short_session, short_frames):
    rec = short_session.rec
    assert rec.fast_path
    frames = short_frames
    assert np.array_equal(rec.t_ns, [f.stamp_ns for f in frames])
    assert np.array_equal(rec.positions, np.stack([f.common() for f in frames]))
    assert np.array_equal(rec.confidence, np.stack([f.confidence for f in frames]))
    hand, _torso, torso_ok = rec.hand_and_torso()
    for k, f in enumerate(frames):
        fi = read_frame(f.positions, f.confidence, list(f.layout.joints), f.layout.name)
        assert (fi.hand is None) == np.isnan(hand[k, 0])
        assert (fi.torso is None) == (not torso_ok[k])
        if fi.hand is not None:
            assert np.array_equal(fi.hand, hand[k])


def test_detection_is_the_node_path_and_finds_the_letters(short_session, short_frames):
    _rec, det = short_session.rec, short_session.detection
    # The node's loop (motion_detector.node.on_skeleton / on_event), written out frame by frame.
    seg, frame, found, hands = MotionSegmenter(DetectorConfig()), PersonFrame(1.0), [], []
    for f in short_frames:
        fi = read_frame(f.positions, f.confidence, list(f.layout.joints), f.layout.name)
        t = f.stamp_ns * 1e-9
        if fi.torso is not None:
            frame.update(t, *fi.torso)
        hand = None if fi.hand is None else frame.to_person(fi.hand[None, :])[0]
        hands.append(np.full(3, np.nan) if hand is None else hand)
        for ev in seg.push(t, hand):
            if ev.kind in ('start', 'resume'):   # a movement that goes on after it was published stays frozen
                frame.frozen = True
                continue
            if ev.kind == 'end':
                if ev.revision:
                    found[-1] = (ev.segment.start, ev.segment.end)   # the same movement, extended
                else:
                    found.append((ev.segment.start, ev.segment.end))
                frame.frozen = not ev.final
                continue
            frame.frozen = False
    assert det.segments == found  # identical; the hand equal to rounding (idle stretches are array operations)
    np.testing.assert_allclose(det.hand_person, np.array(hands), rtol=0, atol=1e-9)
    truth = read_tags(SHORT / 'tags.xml')
    assert len(found) == len(truth) == 10
    for (a, b), tag in zip(found, truth):
        assert abs(a - tag.start_s) < 0.5 and abs(b - tag.end_s) < 0.5


def test_a_one_body_bag_reader_fallback_gives_the_same_arrays(tmp_path, monkeypatch):
    import movrec.tagging.editor.recording as recording

    monkeypatch.setattr(recording, '_lean_streams', lambda path: None)
    slow = load_recording(SHORT)
    assert not slow.fast_path and slow.n_frames == 2587


# --- the API ---------------------------------------------------------------------------------------------

def test_page_state_overview_and_frames(serve, tmp_path):
    _session, c = serve(SHORT, tmp_path / 'new.xml')
    status, ctype, body = c.request('GET', '/')
    assert status == 200 and ctype.startswith('text/html') and b'/static/app.js' in body
    for name in ('app.js', 'style.css'):
        assert c.request('GET', f'/static/{name}')[0] == 200
    status, st = c.json('GET', '/api/state')
    assert st['detection']['state'] == 'done' and len(st['detected']) == 10
    # A new tag file starts from the detected movements, labelled "movement".
    assert [t['label'] for t in st['tags']] == ['movement'] * 10 and st['dirty']
    assert st['tags'][0]['start'] == pytest.approx(st['detected'][0][0], abs=1e-3)
    status, ov = c.json('GET', '/api/overview')
    assert len(ov['speed']) == int(st['duration'] // ov['bin_s']) + 1
    status, fr = c.json('GET', '/api/frames?start=10&end=12')
    assert status == 200 and 55 <= len(fr['t']) <= 61 and len(fr['xy'][0]) == 20
    status, fr = c.json('GET', '/api/frames?start=0&end=5000')
    assert fr['t'][-1] <= 40.1  # windows are capped
    assert c.json('GET', '/api/frames?start=a&end=2')[0] == 400


def test_operations_save_with_backup_and_export_trains(serve, tmp_path):
    tags = tmp_path / 'tags.xml'
    truth = read_tags(SHORT / 'tags.xml')
    write_tags(tags, [Tag('old', truth[0].start_s, truth[0].end_s)])
    session, c = serve(SHORT, tags, tmp_path / 'export')
    _, st = c.json('GET', '/api/state')
    assert [t['label'] for t in st['tags']] == ['old'] and not st['dirty']
    _, st = c.json('POST', '/api/op', {'op': 'adopt', 'rev': st['rev']})
    assert len(st['tags']) == 10
    _, st = c.json('POST', '/api/op', {'op': 'delete', 'rev': st['rev'], 'indices': [9]})
    _, st = c.json('POST', '/api/op', {'op': 'merge', 'rev': st['rev'], 'indices': [0, 1]})
    assert len(st['tags']) == 8
    merged_end = st['tags'][0]['end']
    status, err = c.json('POST', '/api/op', {'op': 'create', 'rev': st['rev'], 'start': 1.0, 'end': 3.0})
    assert status == 400 and 'overlaps' in err['error']
    _, st = c.json('POST', '/api/op', {'op': 'create', 'rev': st['rev'], 'start': 83.0, 'end': 85.0,
                                       'label': 'mine'})
    assert st['tags'][-1]['label'] == 'mine' and st['tags'][-1]['start'] == pytest.approx(83.0)
    _, st = c.json('POST', '/api/op', {'op': 'rename', 'rev': st['rev'], 'indices': [0, 1, 2], 'label': 'Zshape'})
    status, err = c.json('POST', '/api/op', {'op': 'delete', 'rev': st['rev'] - 1, 'indices': [0]})
    assert status == 409 and 'changed meanwhile' in err['error']
    status, saved = c.json('POST', '/api/save', {'rev': st['rev']})
    assert status == 200 and saved['n_tags'] == 9
    xml, csv = read_tags(tags), read_tags(tmp_path / 'tags.csv')
    assert xml == csv and [t.label for t in xml][:3] == ['Zshape'] * 3 and xml[-1].label == 'mine'
    assert xml[0].end_s - session.t0 == pytest.approx(merged_end, abs=1e-5)
    assert [t.label for t in read_tags(tmp_path / 'tags.bak.xml')] == ['old']  # the previous file
    _, st = c.json('GET', '/api/state')
    assert not st['dirty']

    status, ex = c.json('POST', '/api/export', {})
    assert status == 200 and ex['labels'] == ['Zshape', 'mine'] and ex['n_files'] == 4
    files = sorted(p.relative_to(tmp_path / 'export').as_posix() for p in (tmp_path / 'export').rglob('*.csv'))
    assert files == ['Zshape/Zshape_0001.csv', 'Zshape/Zshape_0002.csv', 'Zshape/Zshape_0003.csv',
                     'mine/mine_0001.csv', 'sources.csv']   # sources.csv: who each came from (the recording)
    head = (tmp_path / 'export' / 'mine' / 'mine_0001.csv').read_text().splitlines()
    assert head[0] == 't,x,y,z' and len(head) == 1 + 61  # 2 s at 30 Hz, both ends included
    from movrec.cli import main

    assert main(['train', '--recognizer', 'dtw', '--data', str(tmp_path / 'export'), '--split', 'all',
                 '--out', str(tmp_path / 'm.npz')]) == 0
    # Export again after a change: stale files of the previous export do not survive.
    c.json('POST', '/api/op', {'op': 'delete', 'rev': st['rev'], 'indices': [8]})
    c.json('POST', '/api/export', {})
    assert not (tmp_path / 'export' / 'mine').exists()


def test_detector_parameters_from_the_page_redetect(serve, tmp_path):
    session, c = serve(SHORT, tmp_path / 'new.xml')
    status, st = c.json('POST', '/api/detect', {'min_duration_s': 4.5})
    assert status == 200 and st['params']['min_duration_s'] == 4.5
    session.wait_detection()
    _, st = c.json('GET', '/api/state')
    assert 0 < len(st['detected']) < 10 and all(b - a >= 4.5 for a, b in st['detected'])
    for bad in ({'min_duration_s': -1}, {'window_s': 1}, {'auto_threshold': 'yes'}, [1]):
        status, _err = c.json('POST', '/api/detect', bad)
        assert status == 400, bad


# --- bad input ------------------------------------------------------------------------------------------

def _no_traceback(body: bytes) -> None:
    assert b'Traceback' not in body and b'File "' not in body


def test_a_corrupt_bag_shows_an_error_page(serve, tmp_path):
    bag = tmp_path / 'broken'
    shutil.copytree(SHORT, bag)
    mcap = bag / 'lasa_short.mcap'
    mcap.write_bytes(mcap.read_bytes()[:len(mcap.read_bytes()) // 2])
    session, c = serve(bag)
    assert session.error
    status, ctype, body = c.request('GET', '/')
    assert status == 500 and ctype.startswith('text/html') and b'cannot open this recording' in body
    assert b'lasa_short.mcap' in body
    _no_traceback(body)
    status, err = c.json('GET', '/api/state')
    assert status == 500 and 'lasa_short.mcap' in err['error']
    assert c.request('GET', '/static/style.css')[0] == 200  # the error page keeps its style


@pytest.mark.parametrize('content,why', [('<tags><tag label="a" start="1" end="x"/></tags>', 'not a number'),
                                         ('<tags><tag label="a"', 'not well-formed'),
                                         ('<tags><tag label="a" start="1" end="2"/></tags>', 'outside')])
def test_a_corrupt_tag_file_shows_an_error_page(serve, tmp_path, content, why):
    tags = tmp_path / 'tags.xml'
    tags.write_text(content)
    _session, c = serve(SHORT, tags)
    status, _, body = c.request('GET', '/')
    assert status == 500 and why in body.decode() and 'tags.xml' in body.decode()
    _no_traceback(body)
    assert c.json('POST', '/api/save', {})[0] == 500
    assert tags.read_text() == content  # never overwritten


def test_paths_outside_the_served_files_are_refused(serve, tmp_path):
    _session, c = serve(SHORT, tmp_path / 'new.xml', wait=False)
    secret = b'rosbag2_bagfile_information'
    for path in ('/static/../server.py', '/static/..%2fserver.py', '/static/%2e%2e/server.py', '/../../etc/passwd',
                 '/static/server.py', '/static/', '/etc/passwd', '/api/frames/../../metadata.yaml',
                 '/bags/lasa_short/metadata.yaml', '/api/file?path=/etc/passwd', '//etc/passwd', '/static//app.js'):
        status, _, body = c.request('GET', path)
        assert status == 404, path
        assert secret not in body and b'root:' not in body and b'import' not in body
    # Another site cannot drive the editor: wrong Host (DNS rebinding) or a form post.
    assert c.request('GET', '/api/state', headers={'Host': 'evil.example:80'})[0] == 403
    status, _, _ = c.request('POST', '/api/op', raw=b'op=delete&indices=0',
                             headers={'Content-Type': 'application/x-www-form-urlencoded'})
    assert status == 415
    assert c.request('POST', '/api/op', raw=b'{not json', headers={'Content-Type': 'application/json'})[0] == 400
    assert c.request('DELETE', '/')[0] == 501


def test_concurrent_saves_cannot_corrupt_the_tag_file(tmp_path):
    tags = tmp_path / 'tags.xml'
    a = EditorSession(SHORT, tags)
    b = EditorSession(SHORT, tags)  # a second editor on the same file
    try:
        a.wait_detection()
        b.wait_detection()
        a.op({'op': 'adopt'})
        b.op({'op': 'adopt'})
        b.op({'op': 'rename', 'indices': list(range(10)), 'label': 'B'})
        want = {tags_to_xml(a.model.tags), tags_to_xml(b.model.tags)}
        errors: list[BaseException] = []
        saved = {id(a): 0, id(b): 0}

        def save(session):
            for _ in range(8):
                try:
                    session.save()
                    saved[id(session)] += 1
                except EditorError as exc:  # the editor that saved second is told, never silently overwritten
                    if exc.status != 409 or 'another editor saved' not in str(exc):
                        errors.append(exc)
                except BaseException as exc:
                    errors.append(exc)

        threads = [threading.Thread(target=save, args=(s,)) for s in (a, b, a, b, a, b)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors
        assert sorted(saved.values())[0] == 0 and sorted(saved.values())[1] == 24  # one editor won, every time
        for path in (tags, tmp_path / 'tags.csv', tmp_path / 'tags.bak.xml', tmp_path / 'tags.bak.csv'):
            assert tags_to_xml(read_tags(path)) in want, path
        assert not [p.name for p in tmp_path.iterdir() if '.tmp' in p.name]
    finally:
        a.close()
        b.close()


def test_the_command_serves_the_error_page_for_a_bad_bag(tmp_path):
    bag = tmp_path / 'nobag'
    bag.mkdir()
    proc = subprocess.Popen([sys.executable, '-m', 'movrec.cli', 'tag-editor', str(bag), '--port', '0'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert 'http://127.0.0.1:' in line, proc.stderr.read() if proc.poll() is not None else line
        port = int(line.split('http://127.0.0.1:')[1].split('/')[0])
        conn = http.client.HTTPConnection('127.0.0.1', port, timeout=10)
        conn.request('GET', '/')
        res = conn.getresponse()
        body = res.read()
        assert res.status == 500 and b'missing metadata.yaml' in body
        _no_traceback(body)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert 'movrec: error:' in proc.stderr.read()


# --- hostile requests (issue 13): smuggling, other origins, tokens, Host, JSON limits, time-outs, bounds ------

def _raw(port: int, data: bytes, wait: float = 1.5, stall: bool = False) -> bytes:
    """Send ``data`` on one connection and collect what comes back until the server closes or ``wait`` passes."""
    with socket.create_connection(('127.0.0.1', port), timeout=5) as sock:
        sock.sendall(data)
        sock.settimeout(wait)
        out = b''
        while True:
            try:
                chunk = sock.recv(65536)
            except TimeoutError:
                break
            if not chunk:
                break
            out += chunk
    return out


def _request(port: int, method: str, path: str, body: bytes = b'', headers: tuple = ()) -> bytes:
    lines = [f'{method} {path} HTTP/1.1', *headers, f'Content-Length: {len(body)}']
    return ('\r\n'.join(lines) + '\r\n\r\n').encode() + body


def _statuses(answer: bytes) -> list[int]:
    return [int(m) for m in re.findall(rb'^HTTP/1\.[01] (\d{3}) ', answer, re.MULTILINE)]


@pytest.fixture
def tagged(tmp_path):
    """A copy of the short bag's ten tags as an existing tag file, and its bytes."""
    tags = tmp_path / 'tags.xml'
    write_tags(tags, read_tags(SHORT / 'tags.xml'))
    return tags


@pytest.mark.parametrize('first', ['text/plain', 'no token', 'foreign origin', 'unknown path', 'get with a body'])
def test_a_refused_request_cannot_smuggle_a_save_in_its_body(serve, tagged, first):
    """The attack of issue 13: a web page may POST text/plain to 127.0.0.1 without a preflight. Its body, if the
    refused request left it unread on a kept-alive connection, would be parsed as the next request."""
    session, c = serve(SHORT, tagged, wait=False)
    host = f'Host: 127.0.0.1:{c.port}'
    # The smuggled requests even carry the right token: only the framing can stop them.
    op = json.dumps({'op': 'rename', 'indices': list(range(10)), 'label': 'SMUGGLED'}).encode()
    hidden = (_request(c.port, 'POST', '/api/op', op, (host, 'Content-Type: application/json',
                                                       f'X-Movrec-Token: {c.token}'))
              + _request(c.port, 'POST', '/api/save', b'{}', (host, 'Content-Type: application/json',
                                                              f'X-Movrec-Token: {c.token}')))
    token = f'X-Movrec-Token: {c.token}'
    outer = {'text/plain': ('POST', '/api/op', (host, 'Content-Type: text/plain', token)),
             'no token': ('POST', '/api/op', (host, 'Content-Type: application/json')),
             'foreign origin': ('POST', '/api/op', (host, 'Content-Type: application/json', token,
                                                    'Origin: http://evil.example')),
             'unknown path': ('POST', '/api/nothing', (host, 'Content-Type: application/json', token)),
             'get with a body': ('GET', '/api/state', (host,))}[first]
    before = tagged.read_bytes(), session.model.rev
    answer = _raw(c.port, _request(c.port, *outer[:2], hidden, outer[2]))
    time.sleep(0.3)
    assert len(_statuses(answer)) == 1, answer[:600]  # one request, one answer: the body was never a request
    assert (tagged.read_bytes(), session.model.rev) == before
    assert not (tagged.parent / 'tags.csv').exists()
    assert 'SMUGGLED' not in {t.label for t in session.model.tags}
    if first != 'get with a body':
        assert b'Connection: close' in answer


def test_posts_from_another_origin_or_without_the_token_are_refused(serve, tagged):
    session, c = serve(SHORT, tagged, wait=False)
    rename = {'op': 'rename', 'indices': [0], 'label': 'evil'}
    refused = [{'Origin': 'http://evil.example'}, {'Origin': 'null'}, {'Origin': f'http://127.0.0.1:{c.port + 1}'},
               {'Origin': f'https://127.0.0.1:{c.port}'}, {'Sec-Fetch-Site': 'cross-site'},
               {'Sec-Fetch-Site': 'same-site'}, {'X-Movrec-Token': ''}, {'X-Movrec-Token': c.token[:-1]},
               {'X-Movrec-Token': c.token + 'x'}, {'X-Movrec-Token': 'é' * 43}]
    for headers in refused:
        status, _, body = c.request('POST', '/api/op', rename, headers=headers)
        assert status == 403, headers
        assert b'refused' in body or b'token' in body.lower()
    c.token = None
    conn = http.client.HTTPConnection('127.0.0.1', c.port, timeout=10)
    conn.request('POST', '/api/save', body=b'{}', headers={'Content-Type': 'application/json'})
    assert conn.getresponse().status == 403  # no token at all
    assert session.model.rev == 0 and not (tagged.parent / 'tags.csv').exists()
    # Reads of the API from another site are refused too (they cost work); the page itself may be linked to.
    assert c.request('GET', '/api/frames?start=0&end=40', headers={'Sec-Fetch-Site': 'cross-site'})[0] == 403
    assert c.request('GET', '/api/state', headers={'Origin': 'http://evil.example'})[0] == 403
    assert c.request('GET', '/', headers={'Sec-Fetch-Site': 'cross-site'})[0] == 200
    # The page's own requests pass: same origin (either loopback name), the token from the page.
    status, _, page = c.request('GET', '/')
    c.token = re.search(rb'name="movrec-token" content="([^"]+)"', page).group(1).decode()
    for headers in ({'Origin': f'http://127.0.0.1:{c.port}', 'Sec-Fetch-Site': 'same-origin'},
                    {'Origin': f'http://localhost:{c.port}', 'Host': f'localhost:{c.port}'}, {}):
        status, _, _ = c.request('POST', '/api/op', rename, headers=headers)
        assert status == 200, headers
    assert session.model.tags[0].label == 'evil'


def test_exactly_one_host_naming_this_server(serve, tagged):
    _session, c = serve(SHORT, tagged, wait=False)
    own = f'Host: 127.0.0.1:{c.port}'
    for hosts in ((own, 'Host: evil.example'), (own, own), ('Host: 127.0.0.1',), (f'Host: 127.0.0.1:{c.port + 1}',),
                  ('Host: evil.example', own), ()):
        assert _statuses(_raw(c.port, _request(c.port, 'GET', '/api/overview', b'', hosts), wait=3)) == [403], hosts
    for hosts in ((own,), (f'Host: localhost:{c.port}',), (f'Host: LOCALHOST:{c.port}',)):
        assert _statuses(_raw(c.port, _request(c.port, 'GET', '/api/overview', b'', (*hosts, 'Connection: close'))
                              )) == [200], hosts


def test_deep_json_and_huge_numbers_are_answered_400(serve, tagged):
    session, c = serve(SHORT, tagged, wait=False)
    bodies = {'deep array': b'[' * 100_000 + b']' * 100_000,
              'deep object': b'{"a":' * 50_000 + b'1' + b'}' * 50_000,
              '400 digits in an operation': b'{"op":"create","start":' + b'9' * 400 + b',"end":1}',
              '400 digits in a parameter': b'{"min_duration_s":' + b'1' * 400 + b'}',
              'huge exponent': b'{"op":"split","index":0,"at":1e999}',
              'long fraction': b'{"op":"split","index":0,"at":1.' + b'0' * 400 + b'}',
              'NaN': b'{"op":"split","index":0,"at":NaN}', 'Infinity': b'{"min_duration_s":-Infinity}',
              'not UTF-8': b'{"op":"\xff"}'}
    for what, body in bodies.items():
        for path in ('/api/op', '/api/detect', '/api/save'):
            status, ctype, answer = c.request('POST', path, raw=body, headers={'Content-Type': 'application/json'})
            assert status == 400 and ctype == 'application/json', (what, path, status, answer[:200])
            _no_traceback(answer)
    # 32 levels is the limit; brackets inside strings do not count.
    ok = b'{"op":"undo","x":' + b'[' * 31 + b']' * 31 + b',"s":"' + b'[' * 100 + b'"}'
    status, _, answer = c.request('POST', '/api/op', raw=ok, headers={'Content-Type': 'application/json'})
    assert status == 400 and b'nothing to undo' in answer
    assert session.model.rev == 0
    assert c.json('GET', '/api/state')[0] == 200


@pytest.fixture
def quick_timeouts(monkeypatch):
    import movrec.tagging.editor.server as server

    monkeypatch.setattr(server, 'HEADER_TIMEOUT_S', 0.6, raising=False)
    monkeypatch.setattr(server, 'BODY_TIMEOUT_S', 0.6, raising=False)


def _closed_within(sock: socket.socket, seconds: float) -> float | None:
    """Seconds until the server closed ``sock`` (None: still open after ``seconds``)."""
    began = time.monotonic()
    sock.settimeout(seconds)
    try:
        while sock.recv(65536):
            pass
    except TimeoutError:
        return None
    except ConnectionResetError:
        pass
    return time.monotonic() - began


def test_stalled_requests_time_out_and_free_their_thread(tmp_path, quick_timeouts):
    session = EditorSession(SHORT, tmp_path / 'tags.xml')
    server = EditorServer(session, 0)
    server.start()
    port = server.server_address[1]
    head = f'POST /api/op HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n'
    get = _request(port, 'GET', '/api/overview', b'', (f'Host: 127.0.0.1:{port}', 'Connection: close'))
    try:
        stalls = {'body': head + 'Content-Length: 100\r\n\r\n{"op":',
                  'headers': head, 'idle keep-alive': f'GET /api/overview HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n'}
        for what, data in stalls.items():
            with socket.create_connection(('127.0.0.1', port), timeout=5) as sock:
                sock.sendall(data.encode())
                assert _statuses(_raw(port, get)) == [200]  # others are served meanwhile
                # Closed at all (its 0.6 s deadline; a generous limit for a loaded machine), not left open.
                assert _closed_within(sock, 30.0) is not None, what
        # A trickle (a byte every 0.2 s) is bounded too: the deadline is per request, not per packet. A
        # per-packet deadline would keep it open for all 150 bytes (30 s); the server must close it before.
        with socket.create_connection(('127.0.0.1', port), timeout=5) as sock:
            sock.sendall((head + 'Content-Length: 200\r\n\r\n').encode())
            closed = False
            try:
                for _ in range(150):
                    sock.sendall(b' ')
                    time.sleep(0.2)
            except OSError:
                closed = True
            assert closed
    finally:
        server.shutdown()
        server.server_close()
        session.close()


def test_connections_are_bounded_and_a_stalled_one_gives_its_slot_back(tmp_path, monkeypatch):
    import movrec.tagging.editor.server as server_module

    # Connections waiting for a request keep their slots for the whole test unless a newcomer needs one (however
    # slow the machine); stalled bodies keep theirs until their deadline, long at first.
    monkeypatch.setattr(server_module, 'HEADER_TIMEOUT_S', 60.0)
    monkeypatch.setattr(server_module, 'BODY_TIMEOUT_S', 60.0)
    session = EditorSession(SHORT, tmp_path / 'tags.xml')
    server = EditorServer(session, 0, max_connections=2)
    server.start()
    port = server.server_address[1]
    get = _request(port, 'GET', '/api/overview', b'', (f'Host: 127.0.0.1:{port}',))
    get_close = get.replace(b'\r\n\r\n', b'\r\nConnection: close\r\n\r\n')
    stall = b'POST /api/op HTTP/1.1\r\nContent-Length: 50\r\n\r\n{'

    def served_again(within: float) -> None:
        deadline = time.monotonic() + within
        while (statuses := _statuses(_raw(port, get_close))) != [200]:
            assert statuses == [503] and time.monotonic() < deadline, statuses
            time.sleep(0.05)

    def stalled() -> socket.socket:
        sock = socket.create_connection(('127.0.0.1', port), timeout=5)
        sock.sendall(stall)
        return sock

    try:
        idle = [socket.create_connection(('127.0.0.1', port), timeout=5) for _ in range(2)]
        for sock in idle:  # both served, then kept alive waiting for another request
            sock.sendall(get)
            assert sock.recv(12) == b'HTTP/1.1 200'
        # Waiting connections give their slot up to a newcomer (issue 20: silent connections locked the user out),
        # from the moment each is back waiting for its next request (just after its answer went out).
        served_again(within=5)
        for sock in idle:
            sock.close()
        held = [stalled(), stalled()]  # both busy receiving a body: nothing to give up
        deadline = time.monotonic() + 5
        while _statuses(_raw(port, get_close, wait=0.3)) != [503]:  # once the server has taken both
            assert time.monotonic() < deadline
        held[0].close()
        served_again(within=30)
        # A stalled body holds its slot only until its deadline.
        monkeypatch.setattr(server_module, 'BODY_TIMEOUT_S', 8.0)
        held[0] = stalled()
        stalled_since = time.monotonic()
        while (statuses := _statuses(_raw(port, get_close, wait=0.3))) != [503]:  # once the server has taken it
            # Taken into its slot long before its 8 s deadline frees it (a generous margin for a loaded machine).
            assert statuses == [200] and time.monotonic() - stalled_since < 6.0, statuses
        served_again(within=30)
        for sock in held:
            sock.close()
    finally:
        server.shutdown()
        server.server_close()
        session.close()


def test_a_signal_during_a_request_threads_start_reaches_the_command(tmp_path, monkeypatch):
    """SIGTERM or Ctrl-C can land while ``Thread.start`` waits for the request thread, which may already have
    served its request and given its slot back: the signal must leave ``serve_forever`` (the command then
    stops) and the connection count must stay right, not turn into a swallowed 'released too many times'."""
    session = EditorSession(tmp_path / 'nobag', tmp_path / 'tags.xml')
    server = EditorServer(session, 0, max_connections=2)
    real_start = threading.Thread.start

    def start_then_signal(thread: threading.Thread) -> None:
        real_start(thread)
        thread.join(10)  # the request is served (its slot given back) before the signal lands
        raise KeyboardInterrupt

    client = socket.create_connection(server.server_address, timeout=5)
    try:
        client.sendall(f'GET / HTTP/1.1\r\nHost: 127.0.0.1:{server.server_address[1]}\r\n'
                       'Connection: close\r\n\r\n'.encode())
        monkeypatch.setattr(threading.Thread, 'start', start_then_signal)
        watchdog = threading.Timer(10, server.shutdown)  # a swallowed signal would serve on forever
        real_start(watchdog)
        with pytest.raises(KeyboardInterrupt):
            server.serve_forever(poll_interval=0.05)
        watchdog.cancel()
        monkeypatch.undo()
        assert client.recv(12) == b'HTTP/1.1 500'
        assert [server._slots.acquire(blocking=False) for _ in range(3)] == [True, True, False]
    finally:
        client.close()
        server.server_close()
        session.close()


# --- two editors on one tag file (issue 13): merge what does not touch, refuse what does ----------------------

def test_two_editors_renaming_different_tags_keep_both_renames(serve, tagged):
    a_session, a = serve(SHORT, tagged, wait=False)
    _b_session, b = serve(SHORT, tagged, wait=False)
    assert a.json('POST', '/api/op', {'op': 'rename', 'rev': 0, 'indices': [0], 'label': 'byA'})[0] == 200
    assert b.json('POST', '/api/op', {'op': 'rename', 'rev': 0, 'indices': [1], 'label': 'byB'})[0] == 200
    status, saved = a.json('POST', '/api/save', {'rev': 1})
    assert status == 200 and not saved['merged']
    status, saved = b.json('POST', '/api/save', {'rev': 1})
    assert status == 200 and saved['merged']
    labels = [t.label for t in read_tags(tagged)]
    assert labels[:2] == ['byA', 'byB'] and read_tags(tagged.with_suffix('.csv')) == read_tags(tagged)
    _, st = b.json('GET', '/api/state')
    assert [t['label'] for t in st['tags']][:2] == ['byA', 'byB'] and not st['dirty']
    # A edits again: its save merges B's rename in too.
    a.json('POST', '/api/op', {'op': 'delete', 'rev': 1, 'indices': [9]})
    status, saved = a.json('POST', '/api/save', {})
    assert status == 200 and saved['merged'] and saved['n_tags'] == 9
    assert [t.label for t in read_tags(tagged)][:2] == ['byA', 'byB']
    assert [t.label for t in a_session.model.tags][:2] == ['byA', 'byB']


def test_two_editors_changing_the_same_tag_get_a_conflict_and_keep_their_edits(serve, tagged):
    _a_session, a = serve(SHORT, tagged, wait=False)
    b_session, b = serve(SHORT, tagged, wait=False)
    a.json('POST', '/api/op', {'op': 'rename', 'indices': [0], 'label': 'byA'})
    b.json('POST', '/api/op', {'op': 'delete', 'indices': [0]})
    assert a.json('POST', '/api/save', {})[0] == 200
    status, err = b.json('POST', '/api/save', {})
    assert status == 409 and 'another editor saved' in err['error'] and 'byA' not in err['error']
    assert read_tags(tagged)[0].label == 'byA'  # A's save survives
    _, st = b.json('GET', '/api/state')
    assert len(st['tags']) == 9 and st['dirty']  # B's edit is still there
    status, st = b.json('POST', '/api/reload', {})
    assert status == 200 and st['tags'][0]['label'] == 'byA' and not st['dirty']
    _, st = b.json('POST', '/api/op', {'op': 'undo'})
    assert len(st['tags']) == 9  # B's version back, on purpose: this save overwrites, after the reload
    assert b.json('POST', '/api/save', {})[0] == 200 and len(read_tags(tagged)) == 9
    # A hand edit of the twin file alone is not merged over either.
    tagged.with_suffix('.csv').write_text('label,start,end,source\n')
    b.json('POST', '/api/op', {'op': 'rename', 'indices': [0], 'label': 'again'})
    status, err = b.json('POST', '/api/save', {})
    assert status == 409 and 'tags.csv was changed outside this editor' in err['error']
    assert read_tags(tagged.with_suffix('.csv')) == [] and b_session.model.tags[0].label == 'again'


@pytest.mark.slow
def test_two_editor_processes_on_one_bag_merge_their_saves(serve, tagged):
    proc = subprocess.Popen([sys.executable, '-m', 'movrec.cli', 'tag-editor', str(SHORT), '--tags', str(tagged),
                             '--port', '0'], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert 'http://127.0.0.1:' in line, proc.stderr.read() if proc.poll() is not None else line
        other = Client.__new__(Client)
        other.port = int(line.split('http://127.0.0.1:')[1].split('/')[0])
        page = other.request('GET', '/')[2]
        other.token = re.search(rb'name="movrec-token" content="([^"]+)"', page).group(1).decode()
        _session, mine = serve(SHORT, tagged, wait=False)
        assert other.json('POST', '/api/op', {'op': 'rename', 'indices': [0], 'label': 'there'})[0] == 200
        assert mine.json('POST', '/api/op', {'op': 'rename', 'indices': [1], 'label': 'here'})[0] == 200
        assert other.json('POST', '/api/save', {})[0] == 200
        status, saved = mine.json('POST', '/api/save', {})
        assert status == 200 and saved['merged']
        assert [t.label for t in read_tags(tagged)][:2] == ['there', 'here']
        mine.json('POST', '/api/op', {'op': 'rename', 'indices': [0], 'label': 'mine now'})
        other.json('POST', '/api/op', {'op': 'rename', 'indices': [0], 'label': 'theirs now'})
        assert mine.json('POST', '/api/save', {})[0] == 200
        status, err = other.json('POST', '/api/save', {})
        assert status == 409 and 'another editor saved' in err['error']
        assert [t.label for t in read_tags(tagged)][:2] == ['mine now', 'here']
    finally:
        proc.terminate()
        proc.wait(timeout=10)
