// movrec tag editor: the page. Plain JavaScript, no libraries; everything comes from this server's JSON API.
// Times on the page are seconds from the start of the bag.
'use strict';

const $ = (id) => document.getElementById(id);
let S = null;              // server state (/api/state)
let OV = null;             // overview bins
let view = [0, 1];         // visible time range of the timeline
let playhead = 0;
let playing = false;
let lastTick = 0;
let selection = new Set(); // indices of selected tags
let markStart = null;
let busy = 0;
const frameCache = { start: 1, end: 0, data: null, pending: null };
const LANES = { axis: 16, activity: [18, 46], detected: [52, 72], tags: [78, 136] };

// --- server ----------------------------------------------------------------------------------------
// The server's token for this run, embedded in the page: every POST carries it (another site cannot read it).
const TOKEN = document.querySelector('meta[name="movrec-token"]').content;
async function api(method, path, body) {
  busy++; document.body.dataset.busy = busy;
  try {
    const opts = { method, headers: {}, credentials: 'omit' };
    if (method === 'POST') opts.headers['X-Movrec-Token'] = TOKEN;
    if (body !== undefined) { opts.headers['Content-Type'] = 'application/json'; opts.body = JSON.stringify(body); }
    const res = await fetch(path, opts);
    const data = await res.json().catch(() => ({ error: `HTTP ${res.status}` }));
    if (!res.ok) { const e = new Error(data.error || `HTTP ${res.status}`); e.status = res.status; throw e; }
    return data;
  } finally { busy--; document.body.dataset.busy = busy; }
}

function say(text, ok) { const m = $('message'); m.textContent = text || ''; m.className = ok ? 'ok' : ''; }

function setState(st) {
  const before = S ? S.rev : null;
  S = st;
  document.body.dataset.rev = S.rev;
  document.body.dataset.detection = S.detection.state;
  if (before !== null && before !== S.rev) selection = new Set([...selection].filter((i) => i < S.tags.length));
  renderAll();
}

async function op(body, keepSelection) {
  try {
    const st = await api('POST', '/api/op', { rev: S.rev, ...body });
    if (!keepSelection) selection.clear();
    setState(st);
    say('');
    return true;
  } catch (e) { say(e.message); return false; }
}

let pollTimer = null;
async function refresh() {
  try { setState(await api('GET', '/api/state')); } catch (e) { say(e.message); }
  clearTimeout(pollTimer);
  if (S && S.detection.state === 'running') pollTimer = setTimeout(refresh, 300);
}

// --- geometry ---------------------------------------------------------------------------------------
function tx(t, w) { return (t - view[0]) / (view[1] - view[0]) * w; }
function xt(x, w) { return view[0] + x / w * (view[1] - view[0]); }
function clampView() {
  const d = S.duration, span = Math.min(Math.max(view[1] - view[0], 1), d || 1);
  let a = Math.max(0, Math.min(view[0], d - span));
  view = [a, a + span];
}
function fitCanvas(c) {
  const w = c.clientWidth;
  if (c.width !== w) c.width = w;
  return c.width;
}

// --- drawing ----------------------------------------------------------------------------------------
function renderAll() {
  if (!S) return;
  $('bag-name').textContent = `${S.bag}  (${S.layout}, ${S.n_frames} frames, ${S.duration.toFixed(1)} s) -> ${S.tag_file}`;
  $('status').textContent = S.dirty ? 'unsaved changes' : 'saved';
  $('save').classList.toggle('dirty', S.dirty);
  $('undo').disabled = !S.can_undo; $('redo').disabled = !S.can_redo;
  $('delete').disabled = selection.size === 0;
  $('merge').disabled = selection.size < 2;
  $('split').disabled = $('start-here').disabled = $('end-here').disabled = selection.size !== 1;
  $('rename').disabled = selection.size === 0;
  $('adopt').disabled = S.detection.state !== 'done';
  $('mark-end').disabled = markStart === null;
  const d = S.detection;
  $('detect-status').textContent = d.state === 'running' ? `detecting... ${Math.round(100 * d.progress)} %`
    : d.state === 'error' ? `detection failed: ${d.error}`
      : d.source === 'index' ? `${S.detected.length} movements from the autotag index (no re-detection)`
        : `${S.detected.length} movements detected (${d.seconds} s)`;
  renderParams(); renderList(); renderBodies(); drawOverview(); drawPresence(); drawTimeline(); drawSkeleton();
}

function renderParams() {
  const p = S.params, f = document.activeElement;
  const set = (id, v) => { if ($(id) !== f) $(id).value = v; };
  $('p-auto').checked = p.auto_threshold;
  set('p-threshold', p.threshold); set('p-noise', p.noise_factor); set('p-min', p.min_duration_s); set('p-gap', p.merge_gap_s);
  $('p-threshold').disabled = p.auto_threshold; $('p-noise').disabled = !p.auto_threshold;
}

function renderList() {
  const body = $('tag-list').tBodies[0];
  const rows = S.tags.map((t, i) => `<tr data-index="${i}" class="${selection.has(i) ? 'selected' : ''}"><td>${i}</td>` +
    `<td class="label"></td><td>${t.start.toFixed(2)}</td><td>${t.end.toFixed(2)}</td><td>${(t.end - t.start).toFixed(2)}</td><td class="suggested"></td></tr>`);
  body.innerHTML = rows.join('');
  S.tags.forEach((t, i) => {
    body.rows[i].cells[1].textContent = t.label;
    body.rows[i].cells[5].textContent = t.suggested ? `${t.suggested} (${t.confidence.toFixed(2)})` : '';
  });
  $('tag-count').textContent = `(${S.tags.length}${selection.size ? `, ${selection.size} selected` : ''})`;
}

function drawOverview() {
  const c = $('overview'), w = fitCanvas(c), g = c.getContext('2d'), h = c.height;
  g.clearRect(0, 0, w, h);
  if (!OV) return;
  const n = OV.speed.length, max = Math.max(0.3, ...OV.speed.slice(0, 20000));
  g.fillStyle = '#9aa7b8';
  for (let px = 0; px < w; px++) {  // max of the bins under each pixel: a 1-hour bag stays legible
    const a = Math.floor(px / w * n), b = Math.max(a + 1, Math.floor((px + 1) / w * n));
    let m = 0; for (let k = a; k < b && k < n; k++) m = Math.max(m, OV.speed[k]);
    const bh = Math.min(1, m / max) * (h - 14);
    g.fillRect(px, h - 12 - bh, 1, bh);
  }
  const d = S.duration || 1;
  g.fillStyle = '#3a7bd5';
  for (const t of S.tags) g.fillRect(t.start / d * w, h - 10, Math.max(1, (t.end - t.start) / d * w), 4);
  g.fillStyle = '#2f9e44';
  for (const [a, b] of S.detected) g.fillRect(a / d * w, h - 5, Math.max(1, (b - a) / d * w), 4);
  g.strokeStyle = '#f08c00'; g.lineWidth = 2;
  g.strokeRect(view[0] / d * w, 1, Math.max(2, (view[1] - view[0]) / d * w), h - 2);
  g.fillStyle = '#c92a2a'; g.fillRect(playhead / d * w - 1, 0, 2, h);
}

function renderBodies() {
  const sel = $('body'), bodies = (OV && OV.bodies) || [];
  if (sel.options.length !== bodies.length) {
    sel.innerHTML = '';
    for (const b of bodies) {
      const o = document.createElement('option');
      const room = b.room ? `, ${b.camera} in ${b.room}` : '';
      o.value = b.key; o.textContent = `${b.topic}#${b.body_id} (${b.start.toFixed(0)}-${b.end.toFixed(0)} s${room})`;
      sel.appendChild(o);
    }
  }
  sel.value = OV ? OV.body : '';
  sel.disabled = bodies.length < 2;
}

function drawPresence() {  // one row per body: the bins in which it is seen
  const c = $('presence'), bodies = (OV && OV.bodies) || [];
  c.height = Math.max(4, 4 * bodies.length);
  const w = fitCanvas(c), g = c.getContext('2d'), d = S.duration || 1;
  g.clearRect(0, 0, w, c.height);
  bodies.forEach((b, row) => {
    g.fillStyle = b.key === OV.body ? '#495057' : '#ced4da';
    for (const k of (OV.presence[b.key] || [])) g.fillRect(k * OV.bin_s / d * w, row * 4, Math.max(1, OV.bin_s / d * w), 3);
  });
}

async function chooseBody(key) {
  try {
    await api('POST', '/api/detect', { body: key });
    const [st, ov] = await Promise.all([api('GET', '/api/state'), api('GET', '/api/overview')]);
    OV = ov; Object.assign(frameCache, { start: 1, end: 0, data: null }); setState(st); say(''); refresh();
  } catch (e) { say(e.message); renderBodies(); }
}

let drag = null;
function drawTimeline() {
  const c = $('timeline'), w = fitCanvas(c), g = c.getContext('2d'), h = c.height;
  g.clearRect(0, 0, w, h);
  // time axis
  const span = view[1] - view[0];
  const step = [0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300, 600, 1200].find((s) => span / s < w / 70) || 1800;
  g.fillStyle = '#6b7686'; g.font = '11px sans-serif'; g.strokeStyle = '#e3e7ec';
  for (let t = Math.ceil(view[0] / step) * step; t <= view[1]; t += step) {
    const x = tx(t, w);
    g.beginPath(); g.moveTo(x, LANES.axis); g.lineTo(x, h); g.stroke();
    g.fillText(fmtTime(t), x + 2, 11);
  }
  // activity from the overview bins
  if (OV) {
    const a0 = LANES.activity[0], a1 = LANES.activity[1], bs = OV.bin_s;
    g.fillStyle = '#b8c2cf';
    const k0 = Math.max(0, Math.floor(view[0] / bs)), k1 = Math.min(OV.speed.length, Math.ceil(view[1] / bs));
    for (let k = k0; k < k1; k++) {
      const x = tx(k * bs, w), bw = Math.max(1, tx((k + 1) * bs, w) - x), v = Math.min(1, OV.speed[k] / 0.5);
      g.fillRect(x, a1 - v * (a1 - a0), bw, v * (a1 - a0));
    }
  }
  g.fillStyle = '#6b7686'; g.fillText('hand speed', 4, LANES.activity[0] + 10);
  // detected movements
  const [d0, d1] = LANES.detected;
  g.fillStyle = 'rgba(47,158,68,0.55)';
  for (const [a, b] of S.detected) if (b >= view[0] && a <= view[1]) g.fillRect(tx(a, w), d0, Math.max(1, tx(b, w) - tx(a, w)), d1 - d0);
  g.fillStyle = '#2b8a3e'; g.fillText('detected', 4, d0 + 12);
  // tags
  const [t0, t1] = LANES.tags;
  S.tags.forEach((t, i) => {
    if (t.end < view[0] || t.start > view[1]) return;
    let a = t.start, b = t.end;
    if (drag && drag.kind === 'edge' && drag.index === i) { if (drag.side === 'start') a = drag.t; else b = drag.t; }
    const x = tx(a, w), bw = Math.max(2, tx(b, w) - x), sel = selection.has(i);
    g.fillStyle = sel ? 'rgba(240,140,0,0.85)' : 'rgba(58,123,213,0.75)';
    g.fillRect(x, t0, bw, t1 - t0);
    g.strokeStyle = sel ? '#a35200' : '#1f4f99'; g.lineWidth = sel ? 2 : 1; g.strokeRect(x, t0, bw, t1 - t0);
    if (bw > 24) { g.save(); g.beginPath(); g.rect(x, t0, bw, t1 - t0); g.clip(); g.fillStyle = '#fff'; g.font = '12px sans-serif';
      g.fillText(t.label, x + 3, t0 + 15); g.fillText(String(i), x + 3, t1 - 5); g.restore(); }
  });
  if (markStart !== null) { g.fillStyle = '#7048e8'; g.fillRect(tx(markStart, w) - 1, t0 - 4, 3, t1 - t0 + 8); }
  if (drag && drag.kind === 'range') {
    g.fillStyle = 'rgba(112,72,232,0.15)';
    g.fillRect(Math.min(drag.x0, drag.x1), LANES.axis, Math.abs(drag.x1 - drag.x0), h - LANES.axis);
  }
  const px = tx(playhead, w);
  g.fillStyle = '#c92a2a'; g.fillRect(px - 1, 0, 2, h);
}

function fmtTime(t) { const m = Math.floor(t / 60), s = t - 60 * m; return m ? `${m}:${s.toFixed(1).padStart(4, '0')}` : `${s.toFixed(1)}`; }

// --- skeleton replay ---------------------------------------------------------------------------------
async function ensureFrames(t) {
  if (frameCache.data && t >= frameCache.start && t <= frameCache.end) return;
  if (frameCache.pending) return;
  const a = Math.max(0, t - 3), b = t + 20;
  frameCache.pending = api('GET', `/api/frames?start=${a.toFixed(3)}&end=${b.toFixed(3)}`).then((d) => {
    Object.assign(frameCache, { start: a + 3 * (a > 0), end: b - 2, data: d, pending: null });
    if (a === 0) frameCache.start = 0;
    drawSkeleton();
  }).catch((e) => { frameCache.pending = null; say(e.message); });
}

function frameIndex(d, t) {
  let lo = 0, hi = d.t.length - 1;
  if (hi < 0) return -1;
  while (lo < hi) { const m = (lo + hi + 1) >> 1; if (d.t[m] <= t) lo = m; else hi = m - 1; }
  return lo;
}

function drawSkeleton() {
  const c = $('skeleton'), g = c.getContext('2d'), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  ensureFrames(playhead);
  const d = frameCache.data;
  if (!d || !d.t.length || !S) { g.fillStyle = '#6b7686'; g.fillText('loading frames...', 10, 20); return; }
  const k = frameIndex(d, playhead), xy = d.xy[k], conf = d.conf[k];
  // centre on the shoulders' midpoint region; 2 m across; the person faces us, so their right is our left
  const cx = xy.reduce((s, p) => s + p[0], 0) / xy.length, cy = xy.reduce((s, p) => s + p[1], 0) / xy.length;
  const scale = Math.min(W, H) / 2000;
  const P = (p) => [W / 2 - (p[0] - cx) * scale, H / 2 - (p[1] - cy) * scale];
  g.lineWidth = 3; g.strokeStyle = '#495057';
  for (const [a, b] of S.bones) {
    if (!conf[a] || !conf[b]) continue;
    const [x0, y0] = P(xy[a]), [x1, y1] = P(xy[b]);
    g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
  }
  xy.forEach((p, j) => { const [x, y] = P(p); g.fillStyle = conf[j] === 2 ? '#1d2430' : conf[j] === 1 ? '#f59f00' : 'transparent';
    g.beginPath(); g.arc(x, y, 3.5, 0, 2 * Math.PI); g.fill(); });
  // the right hand's trace over the last 3 s
  g.strokeStyle = '#e8590c'; g.lineWidth = 2; g.beginPath();
  let started = false;
  for (let i = Math.max(0, frameIndex(d, playhead - 3)); i <= k; i++) {
    if (!d.conf[i][d.hand]) { started = false; continue; }
    const [x, y] = P(d.xy[i][d.hand]);
    if (started) g.lineTo(x, y); else { g.moveTo(x, y); started = true; }
  }
  g.stroke();
  const inTag = S.tags.findIndex((t) => playhead >= t.start && playhead <= t.end);
  g.fillStyle = '#1d2430'; g.font = '12px sans-serif';
  g.fillText(`${fmtTime(playhead)} s${inTag >= 0 ? `  tag ${inTag}: ${S.tags[inTag].label}` : ''}`, 8, 16);
  g.fillText('2-D view (camera x, y); orange: right hand, last 3 s', 8, H - 8);
  $('clock').textContent = `${playhead.toFixed(2)} / ${S.duration.toFixed(2)} s`;
  if (document.activeElement !== $('seek')) $('seek').value = playhead.toFixed(2);
}

function seek(t, follow) {
  playhead = Math.max(0, Math.min(S.duration, t));
  if (follow && (playhead < view[0] || playhead > view[1])) {
    const span = view[1] - view[0]; view = [playhead - span * 0.1, playhead + span * 0.9]; clampView();
  }
  drawOverview(); drawTimeline(); drawSkeleton();
}

function tick(now) {
  if (playing) {
    const dt = (now - lastTick) / 1000;
    const next = playhead + dt * parseFloat($('speed').value);
    if (next >= S.duration) { playing = false; $('play').textContent = 'Play'; }
    seek(next, true);
  }
  lastTick = now;
  requestAnimationFrame(tick);
}

// --- interaction -------------------------------------------------------------------------------------
function hitTag(x, y, w) {
  if (y < LANES.tags[0] - 2 || y > LANES.tags[1] + 2) return -1;
  const t = xt(x, w);
  return S.tags.findIndex((tag) => t >= tag.start && t <= tag.end);
}

function hitEdge(x, w) {
  for (const i of selection) {
    const tag = S.tags[i]; if (!tag) continue;
    if (Math.abs(tx(tag.start, w) - x) < 6) return { index: i, side: 'start' };
    if (Math.abs(tx(tag.end, w) - x) < 6) return { index: i, side: 'end' };
  }
  return null;
}

function setupTimeline() {
  const c = $('timeline');
  const pos = (e) => { const r = c.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
  c.addEventListener('mousedown', (e) => {
    const [x, y] = pos(e), w = c.width, edge = hitEdge(x, w);
    drag = edge ? { kind: 'edge', ...edge, t: xt(x, w) } : { kind: 'range', x0: x, x1: x, y0: y, add: e.shiftKey || e.ctrlKey || e.metaKey };
  });
  window.addEventListener('mousemove', (e) => {
    const [x] = pos(e), w = c.width;
    if (!drag) { c.style.cursor = hitEdge(x, w) ? 'ew-resize' : 'crosshair'; return; }
    if (drag.kind === 'edge') drag.t = Math.max(0, Math.min(S.duration, xt(x, w))); else drag.x1 = x;
    drawTimeline();
  });
  window.addEventListener('mouseup', async (e) => {
    if (!drag) return;
    const d = drag, w = c.width; drag = null;
    if (d.kind === 'edge') {
      await op({ op: 'retime', index: d.index, [d.side]: d.t }, false);
      drawTimeline(); return;
    }
    if (Math.abs(d.x1 - d.x0) > 4) {  // a range: select every tag it touches
      const a = xt(Math.min(d.x0, d.x1), w), b = xt(Math.max(d.x0, d.x1), w);
      if (!d.add) selection.clear();
      S.tags.forEach((t, i) => { if (t.end >= a && t.start <= b) selection.add(i); });
    } else {
      const i = hitTag(d.x0, d.y0, w);
      if (i >= 0) {
        if (d.add) { if (selection.has(i)) selection.delete(i); else selection.add(i); } else selection = new Set([i]);
      } else { if (!d.add) selection.clear(); seek(xt(d.x0, w)); }
    }
    renderAll();
  });
  c.addEventListener('wheel', (e) => {
    e.preventDefault();
    const w = c.width, [x] = pos(e), t = xt(x, w), f = e.deltaY > 0 ? 1.25 : 0.8;
    view = [t - (t - view[0]) * f, t + (view[1] - t) * f]; clampView(); drawTimeline(); drawOverview();
  }, { passive: false });
  $('overview').addEventListener('click', (e) => {
    const r = e.target.getBoundingClientRect(), t = (e.clientX - r.left) / r.width * S.duration, span = view[1] - view[0];
    view = [t - span / 2, t + span / 2]; clampView(); seek(t);
  });
}

function zoom(f) { const m = (view[0] + view[1]) / 2, s = (view[1] - view[0]) * f / 2; view = [m - s, m + s]; clampView(); drawTimeline(); drawOverview(); }
function selected() { return [...selection].sort((a, b) => a - b); }

let detectTimer = null;
function paramsChanged() {
  clearTimeout(detectTimer);
  detectTimer = setTimeout(async () => {
    const p = { auto_threshold: $('p-auto').checked };
    for (const [id, key] of [['p-threshold', 'threshold'], ['p-noise', 'noise_factor'], ['p-min', 'min_duration_s'], ['p-gap', 'merge_gap_s']]) {
      const v = parseFloat($(id).value); if (Number.isFinite(v)) p[key] = v;
    }
    try { setState(await api('POST', '/api/detect', p)); say(''); refresh(); } catch (e) { say(e.message); }
  }, 250);
}

function setupControls() {
  $('play').onclick = () => { playing = !playing; $('play').textContent = playing ? 'Pause' : 'Play'; };
  $('seek').addEventListener('change', () => { const v = parseFloat($('seek').value); if (Number.isFinite(v)) seek(v, true); });
  $('zoom-in').onclick = () => zoom(0.5); $('zoom-out').onclick = () => zoom(2);
  $('zoom-all').onclick = () => { view = [0, S.duration]; clampView(); renderAll(); };
  $('delete').onclick = () => op({ op: 'delete', indices: selected() });
  $('merge').onclick = async () => { const first = selected()[0]; if (await op({ op: 'merge', indices: selected() })) selection = new Set([first]), renderAll(); };
  $('split').onclick = () => op({ op: 'split', index: selected()[0], at: playhead });
  $('start-here').onclick = () => op({ op: 'retime', index: selected()[0], start: playhead }, true);
  $('end-here').onclick = () => op({ op: 'retime', index: selected()[0], end: playhead }, true);
  $('mark-start').onclick = () => { markStart = playhead; say(`start marked at ${playhead.toFixed(2)} s; seek to the end and press Mark end`, true); renderAll(); };
  $('mark-end').onclick = async () => {
    const a = markStart, b = playhead, label = $('label').value.trim() || 'movement';
    if (await op({ op: 'create', start: a, end: b, label })) {
      markStart = null;
      const i = S.tags.findIndex((t) => Math.abs(t.start - Math.min(a, b)) < 1e-3);
      selection = new Set(i >= 0 ? [i] : []); renderAll();
    }
  };
  const rename = () => { if (selection.size) op({ op: 'rename', indices: selected(), label: $('label').value }, true); };
  $('rename').onclick = rename;
  $('label').addEventListener('keydown', (e) => { if (e.key === 'Enter') rename(); });
  $('undo').onclick = () => op({ op: 'undo' }); $('redo').onclick = () => op({ op: 'redo' });
  $('adopt').onclick = () => op({ op: 'adopt' });
  $('accept').onclick = () => op({ op: 'accept', indices: selected() }, true);
  $('accept-above').onclick = () => op({ op: 'accept_above', confidence: parseFloat($('accept-min').value) }, true);
  $('save').onclick = async () => {
    $('conflict').hidden = true;
    try {
      const r = await api('POST', '/api/save', { rev: S.rev });
      say(`saved ${r.n_tags} tags to ${r.saved.join(' and ')}${r.merged ? ', merged with the changes another editor saved meanwhile' : ''}`, true);
      await refresh();
    } catch (e) {  // a conflict keeps the edits here; the file can be reloaded (undoable)
      say(e.message);
      if (e.status === 409 && e.message.startsWith('not saved')) $('conflict').hidden = false;
    }
  };
  $('reload-file').onclick = async () => {
    try { setState(await api('POST', '/api/reload', {})); selection.clear(); $('conflict').hidden = true; say(`loaded ${S.tag_file} as saved on disk; Undo brings your version back`, true); }
    catch (e) { say(e.message); }
  };
  $('export').onclick = async () => {
    try { const r = await api('POST', '/api/export', {}); say(`exported ${r.n_files} trajectories of ${r.labels.length} labels to ${r.dir}${r.skipped.length ? `; skipped: ${r.skipped.join('; ')}` : ''}`, true); }
    catch (e) { say(e.message); }
  };
  for (const id of ['p-auto', 'p-threshold', 'p-noise', 'p-min', 'p-gap']) $(id).addEventListener('change', paramsChanged);
  $('tag-list').addEventListener('click', (e) => {
    const row = e.target.closest('tr[data-index]'); if (!row) return;
    const i = Number(row.dataset.index);
    if (e.ctrlKey || e.metaKey || e.shiftKey) { if (selection.has(i)) selection.delete(i); else selection.add(i); } else selection = new Set([i]);
    const t = S.tags[i]; if (t) { $('label').value = t.label; seek(t.start, true); }
    renderAll();
  });
  window.addEventListener('keydown', (e) => {
    if (e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
    if (e.key === ' ') { e.preventDefault(); $('play').click(); }
    else if (e.key === 'Delete' || e.key === 'Backspace') { if (selection.size) $('delete').click(); }
    else if ((e.ctrlKey || e.metaKey) && e.key === 'z') { e.preventDefault(); $('undo').click(); }
    else if ((e.ctrlKey || e.metaKey) && e.key === 'y') { e.preventDefault(); $('redo').click(); }
    else if (e.key === '[') $('mark-start').click();
    else if (e.key === ']' && markStart !== null) $('mark-end').click();
  });
  $('body').addEventListener('change', () => chooseBody($('body').value));
  window.addEventListener('resize', renderAll);
}

async function main() {
  setupTimeline(); setupControls();
  try {
    const [st, ov] = await Promise.all([api('GET', '/api/state'), api('GET', '/api/overview')]);
    OV = ov; S = st; view = [0, Math.min(S.duration, 120)]; clampView();
    setState(st);
    document.body.dataset.ready = '1';
    refresh();
  } catch (e) { say(e.message); }
  requestAnimationFrame((t) => { lastTick = t; tick(t); });
}
main();
