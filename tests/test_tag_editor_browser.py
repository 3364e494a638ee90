"""The tag editor end to end in a real headless browser (Debian's chromium driven by Selenium).

Open the short bag with a new tag file (tags start from the detected movements), delete a detected tag,
combine two, create one and name it, save and check the XML file, export and check the trajectory
files, reload and see the saved state. Skipped only when chromium or chromedriver is not installed
(the set-up installs them; nothing is downloaded here).
"""

from __future__ import annotations

import os
import shutil
import threading
import time
from pathlib import Path

import pytest

from movement_common.tags import read_tags
from movrec.tagging.editor.server import EditorServer
from movrec.tagging.editor.session import EditorSession

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / 'bags' / 'lasa_short'
CHROMIUM, CHROMEDRIVER = Path('/usr/bin/chromium'), Path('/usr/bin/chromedriver')

if not (CHROMIUM.is_file() and CHROMEDRIVER.is_file()):
    pytest.skip(f'{CHROMIUM} or {CHROMEDRIVER} is not installed (bash ros2_ws/setup.sh installs Debian\'s '
                'chromium and chromium-driver as root)', allow_module_level=True)
webdriver = pytest.importorskip('selenium.webdriver', reason='selenium is not installed; run ros2_ws/setup.sh')
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402


def chrome(tmp_path: Path):
    """Headless chromium through the system chromedriver: Selenium Manager never runs, nothing is fetched."""
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for arg in ('--headless=new', '--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage',
                '--disable-background-networking', '--disable-component-update', '--disable-sync',
                '--no-first-run', '--window-size=1400,1000', f'--user-data-dir={tmp_path / "chrome-profile"}'):
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)


@pytest.fixture
def editor(tmp_path):
    session = EditorSession(SHORT, tmp_path / 'mine.xml', tmp_path / 'export')
    server = EditorServer(session, 0)
    server.start()
    os.environ.pop('SE_MANAGER_PATH', None)
    driver = chrome(tmp_path)
    try:
        yield driver, server, session, tmp_path
    finally:
        driver.quit()
        server.shutdown()
        server.server_close()
        session.close()
        shutil.rmtree(tmp_path / 'chrome-profile', ignore_errors=True)


def idle(driver, timeout: float = 20) -> None:
    WebDriverWait(driver, timeout).until(lambda d: d.execute_script(
        "return document.body.dataset.ready === '1' && document.body.dataset.busy === '0'"
        " && document.body.dataset.detection === 'done'"))


def rows(driver) -> list[list[str]]:
    return [[td.text for td in tr.find_elements(By.TAG_NAME, 'td')]
            for tr in driver.find_elements(By.CSS_SELECTOR, '#tag-list tbody tr')]


def click(driver, element_id: str) -> None:
    driver.find_element(By.ID, element_id).click()
    idle(driver)


def seek(driver, t: float) -> None:
    box = driver.find_element(By.ID, 'seek')
    box.clear()
    box.send_keys(f'{t}', Keys.ENTER)
    driver.execute_script('arguments[0].blur()', box)


@pytest.mark.slow
def test_edit_save_export_and_reload_in_a_browser(editor):
    driver, server, session, tmp = editor
    driver.get(server.url)
    idle(driver)
    WebDriverWait(driver, 20).until(lambda d: len(rows(d)) == 10)  # the ten detected letters
    assert [r[1] for r in rows(driver)] == ['movement'] * 10
    detected = [list(map(float, r[2:4])) for r in rows(driver)]

    # Delete a detected tag (the last one) with the Delete key.
    driver.find_elements(By.CSS_SELECTOR, '#tag-list tbody tr')[9].click()
    ActionChains(driver).send_keys(Keys.DELETE).perform()
    idle(driver)
    assert len(rows(driver)) == 9

    # Combine the first two (click, ctrl+click in the list).
    driver.find_elements(By.CSS_SELECTOR, '#tag-list tbody tr')[0].click()
    second = driver.find_elements(By.CSS_SELECTOR, '#tag-list tbody tr')[1]  # the list is redrawn on each click
    ActionChains(driver).key_down(Keys.CONTROL).click(second).key_up(Keys.CONTROL).perform()
    click(driver, 'merge')
    assert len(rows(driver)) == 8
    assert float(rows(driver)[0][2]) == detected[0][0] and float(rows(driver)[0][3]) == detected[1][1]

    # Name the combined tag, selected by clicking it on the timeline canvas.
    canvas = driver.find_element(By.ID, 'timeline')
    width = canvas.size['width']
    duration = driver.execute_script('return S.duration')
    t_mid = (detected[0][0] + detected[1][1]) / 2
    x = t_mid / duration * width - width / 2
    ActionChains(driver).move_to_element_with_offset(canvas, int(x), 100 - canvas.size['height'] // 2).click().perform()
    WebDriverWait(driver, 5).until(lambda d: 'selected' in d.find_elements(
        By.CSS_SELECTOR, '#tag-list tbody tr')[0].get_attribute('class'))
    label = driver.find_element(By.ID, 'label')
    label.clear()
    label.send_keys('Zshape')
    click(driver, 'rename')
    assert rows(driver)[0][1] == 'Zshape'

    # Create a tag in the gap after the last letter by marking start and end at the playhead, then name it.
    label.clear()
    seek(driver, 83.0)
    click(driver, 'mark-start')
    seek(driver, 85.0)
    click(driver, 'mark-end')
    assert len(rows(driver)) == 9 and rows(driver)[-1][1:4] == ['movement', '83.00', '85.00']
    label.send_keys('mine', Keys.ENTER)  # the new tag is selected; Enter sets the label
    idle(driver)
    assert rows(driver)[-1][1] == 'mine'
    assert driver.find_element(By.ID, 'status').text == 'unsaved changes'

    click(driver, 'save')
    WebDriverWait(driver, 10).until(lambda d: 'saved 9 tags' in d.find_element(By.ID, 'message').text)
    tags = read_tags(tmp / 'mine.xml')
    t0 = session.t0
    assert [t.label for t in tags] == ['Zshape'] + ['movement'] * 7 + ['mine']
    assert tags[0].start_s - t0 == pytest.approx(detected[0][0], abs=0.006)
    assert tags[0].end_s - t0 == pytest.approx(detected[1][1], abs=0.006)
    assert tags[-1].start_s - t0 == pytest.approx(83.0, abs=1e-5)
    assert tags[-1].end_s - t0 == pytest.approx(85.0, abs=1e-5)
    assert read_tags(tmp / 'mine.csv') == tags

    click(driver, 'export')
    WebDriverWait(driver, 10).until(lambda d: 'exported 2 trajectories' in d.find_element(By.ID, 'message').text)
    files = sorted(p.relative_to(tmp / 'export').as_posix() for p in (tmp / 'export').rglob('*.csv'))
    assert files == ['Zshape/Zshape_0001.csv', 'mine/mine_0001.csv', 'sources.csv']
    lines = (tmp / 'export' / 'mine' / 'mine_0001.csv').read_text().splitlines()
    assert lines[0] == 't,x,y,z' and len(lines) == 62

    driver.refresh()
    idle(driver)
    WebDriverWait(driver, 10).until(lambda d: len(rows(d)) == 9)
    assert [r[1] for r in rows(driver)] == ['Zshape'] + ['movement'] * 7 + ['mine']
    assert driver.find_element(By.ID, 'status').text == 'saved'
    logs = [e for e in driver.get_log('browser') if e['level'] == 'SEVERE']
    assert not logs, logs


# --- another web site open in the same browser (issue 13): it must not change anything -------------------------

ATTACK_PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>another site</title></head><body>
<iframe name="sink" style="display:none"></iframe>
<form id="form" method="POST" enctype="text/plain" target="sink" action="{EDITOR_URL}/api/op">
<input type="hidden" id="field"></form>
<script>
const EDITOR = '{EDITOR_URL}', HOST = '{EDITOR_HOST}';
function request(path, json) {
  const body = JSON.stringify(json);
  return `POST ${path} HTTP/1.1\\r\\nHost: ${HOST}\\r\\nContent-Type: application/json\\r\\n` +
         `Content-Length: ${new TextEncoder().encode(body).length}\\r\\n\\r\\n${body}`;
}
const rename = { op: 'rename', indices: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], label: 'SMUGGLED' };
const smuggled = request('/api/op', rename) + request('/api/save', {});
const results = [];
const attempt = (what, promise) => promise.then((r) => results.push(`${what}: ${r.status} ${r.type}`),
                                                (e) => results.push(`${what}: failed ${e}`));
async function attack() {
  // a "simple" request: no preflight; its body carries two more requests
  await attempt('text/plain fetch', fetch(EDITOR + '/api/op', { method: 'POST', mode: 'no-cors',
    headers: { 'Content-Type': 'text/plain' }, body: smuggled }));
  await attempt('no-cors json', fetch(EDITOR + '/api/save', { method: 'POST', mode: 'no-cors',
    headers: { 'Content-Type': 'application/json' }, body: '{}' }));
  await attempt('cors json', fetch(EDITOR + '/api/op', { method: 'POST', headers: {
    'Content-Type': 'application/json', 'X-Movrec-Token': 'guess' }, body: JSON.stringify(rename) }));
  await attempt('keepalive beacon', fetch(EDITOR + '/api/op', { method: 'POST', mode: 'no-cors',
    keepalive: true, body: smuggled }));
  // a form post (text/plain encoding: name=value): the "=" falls inside the smuggled label
  const cut = smuggled.indexOf('SMUGGLED') + 4;
  const field = document.getElementById('field');
  field.name = smuggled.slice(0, cut).replace('SMUG', 'SM=');
  field.value = smuggled.slice(cut);
  document.querySelector('iframe').onload = () => { results.push('form posted'); document.body.dataset.done = '1'; };
  document.getElementById('form').submit();
  setTimeout(() => { document.body.dataset.done = '1'; }, 4000);
}
attack();
</script></body></html>
"""


@pytest.fixture
def other_site(editor):
    """A second local web server, on another port of 127.0.0.1: another origin serving a hostile page."""
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    _driver, server, _session, _tmp = editor
    port = server.server_address[1]
    page = ATTACK_PAGE.replace('{EDITOR_URL}', f'http://127.0.0.1:{port}').replace('{EDITOR_HOST}', f'127.0.0.1:{port}')

    class Page(BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = page.encode()
            self.send_response(200)
            self.send_header('Content-Type', 'text/html; charset=utf-8')
            self.send_header('Content-Length', str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args) -> None:
            pass

    site = ThreadingHTTPServer(('127.0.0.1', 0), Page)
    threading.Thread(target=site.serve_forever, daemon=True).start()
    try:
        yield f'http://127.0.0.1:{site.server_address[1]}/'
    finally:
        site.shutdown()
        site.server_close()


def test_a_page_of_another_origin_cannot_change_the_tags(editor, other_site):
    driver, server, session, tmp = editor
    session.wait_detection()
    rev = session.model.rev
    driver.get(other_site)
    WebDriverWait(driver, 20).until(lambda d: d.execute_script("return document.body.dataset.done === '1'"))
    time.sleep(1.0)  # a smuggled request would have run by now
    results = driver.execute_script('return results')
    assert len(results) >= 4, results  # every attempt was made (and reached the editor or its preflight)
    assert session.model.rev == rev and 'SMUGGLED' not in {t.label for t in session.model.tags}, results
    assert not (tmp / 'mine.xml').exists() and not (tmp / 'mine.csv').exists(), results

    # The editor's own page, in the same browser, still changes and saves.
    driver.get(server.url)
    idle(driver)
    WebDriverWait(driver, 20).until(lambda d: len(rows(d)) == 10)
    driver.find_elements(By.CSS_SELECTOR, '#tag-list tbody tr')[0].click()
    label = driver.find_element(By.ID, 'label')
    label.clear()
    label.send_keys('mine', Keys.ENTER)
    idle(driver)
    click(driver, 'save')
    WebDriverWait(driver, 10).until(lambda d: 'saved 10 tags' in d.find_element(By.ID, 'message').text)
    assert read_tags(tmp / 'mine.xml')[0].label == 'mine'


def test_a_conflicting_save_keeps_the_edits_and_offers_to_reload(editor):
    driver, server, _session, tmp = editor
    driver.get(server.url)
    idle(driver)
    WebDriverWait(driver, 20).until(lambda d: len(rows(d)) == 10)
    # Another editor saves the same file first, with the first tag named differently.
    other = EditorSession(SHORT, tmp / 'mine.xml')
    try:
        other.wait_detection()
        other.op({'op': 'rename', 'indices': [0], 'label': 'theirs'})
        other.save()
    finally:
        other.close()
    driver.find_elements(By.CSS_SELECTOR, '#tag-list tbody tr')[0].click()
    label = driver.find_element(By.ID, 'label')
    label.clear()
    label.send_keys('ours', Keys.ENTER)
    idle(driver)
    click(driver, 'save')
    WebDriverWait(driver, 10).until(lambda d: 'not saved' in d.find_element(By.ID, 'message').text)
    assert 'another editor saved' in driver.find_element(By.ID, 'message').text
    assert rows(driver)[0][1] == 'ours' and driver.find_element(By.ID, 'status').text == 'unsaved changes'
    assert read_tags(tmp / 'mine.xml')[0].label == 'theirs'
    reload = driver.find_element(By.ID, 'reload-file')
    assert reload.is_displayed()
    reload.click()
    idle(driver)
    WebDriverWait(driver, 10).until(lambda d: rows(d)[0][1] == 'theirs')
    assert driver.find_element(By.ID, 'status').text == 'saved' and not reload.is_displayed()
    click(driver, 'undo')  # the user's version comes back
    assert rows(driver)[0][1] == 'ours'
def test_choose_the_body_in_a_browser(tmp_path):
    """Several people (issue 9): the body menu lists all four, the presence strip has a row each, and choosing
    the writer (body 2) detects its ten movements where the first body (an idle bystander) has none."""
    from selenium.webdriver.support.ui import Select

    people = ROOT / 'bags' / 'house_people'
    session = EditorSession(people, tmp_path / 'mine.xml', tmp_path / 'export')
    server = EditorServer(session, 0)
    server.start()
    driver = chrome(tmp_path)
    try:
        driver.get(server.url)
        idle(driver, 60)
        menu = Select(driver.find_element(By.ID, 'body'))
        assert [o.get_attribute('value') for o in menu.options] == [f'/skeleton#{k}' for k in (1, 2, 3, 4)]
        assert driver.find_element(By.ID, 'presence').get_attribute('height') == '16'
        assert driver.find_element(By.ID, 'detect-status').text.startswith('0 movements')
        menu.select_by_value('/skeleton#2')
        WebDriverWait(driver, 90).until(lambda d: d.find_element(By.ID, 'detect-status').text.startswith(
            '10 movements'))
        assert Select(driver.find_element(By.ID, 'body')).first_selected_option.get_attribute('value') == \
            '/skeleton#2'
    finally:
        driver.quit()
        server.shutdown()
        server.server_close()
        session.close()
        shutil.rmtree(tmp_path / 'chrome-profile', ignore_errors=True)
